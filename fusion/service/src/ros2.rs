//! The fused state as ROS 2 topics over the process's Zenoh session, the
//! way rmw_zenoh publishes (`softmesh_ros2::rmw`): one ROS node with a
//! liveliness token, one publisher per topic with its own token, GID and
//! sequence numbers, every sample CDR with rmw_zenoh's attachment. A ROS 2
//! node on rmw_zenoh (or any client of its conventions) connected to the
//! same Zenoh network sees the topics in its graph and subscribes as to
//! another node's.

use std::collections::BTreeMap;

use softmesh_fusion::node::Answerable;
use softmesh_ros2::rmw::{self, Node, Qos};
use softmesh_ros2::{to_ros, topics_of, EncodeError, RosTopic};
use softmesh_schema::AnyMessage;
use softmesh_transport::zenoh_bus::{ForeignPublisher, ZenohToken};
use softmesh_transport::{now_ns, TransportError, ZenohTransport};
use tracing::info;

use crate::config::Ros2Config;

/// Why a fused message did not reach its ROS 2 topics.
#[derive(Debug, thiserror::Error)]
pub enum Ros2Error {
    #[error(transparent)]
    Encode(#[from] EncodeError),
    #[error(transparent)]
    Transport(#[from] TransportError),
}

/// One topic's publisher and what rmw_zenoh numbers its samples with.
struct TopicPublisher {
    publisher: ForeignPublisher,
    _token: ZenohToken,
    gid: [u8; 16],
    /// Sequence number of the next sample (from 1, as rmw_zenoh).
    next_sequence: i64,
}

/// The ROS 2 side of the fusion process's output.
pub struct Ros2Output {
    zenoh: ZenohTransport,
    config: Ros2Config,
    node: Node,
    _node_token: ZenohToken,
    topics: BTreeMap<String, TopicPublisher>,
}

impl Ros2Output {
    /// Declares the ROS node and a publisher for every topic the fused
    /// `outputs` appear on, so the ROS graph lists them from the start.
    pub fn open(
        zenoh: &ZenohTransport,
        config: &Ros2Config,
        outputs: &[Answerable],
    ) -> Result<Self, TransportError> {
        let node = Node {
            domain: config.domain_id,
            zid: zenoh.id(),
            id: 0,
            namespace: "/".to_owned(),
            name: config.node_name.clone(),
            distro: config.distro,
        };
        let node_token = zenoh.announce_foreign(&node.token())?;
        let mut out = Self {
            zenoh: zenoh.clone(),
            config: config.clone(),
            node,
            _node_token: node_token,
            topics: BTreeMap::new(),
        };
        for output in outputs {
            for topic in topics_of(&config.naming, &output.device, output.kind) {
                out.declare(&topic)?;
            }
        }
        info!(
            node = %out.node.name,
            domain_id = out.config.domain_id,
            topics = out.topics.len(),
            namespace = %out.config.naming.namespace(),
            "ROS 2 topics declared"
        );
        Ok(out)
    }

    /// The topic's publisher, declared with its token on first use.
    fn declare(&mut self, topic: &RosTopic) -> Result<&mut TopicPublisher, TransportError> {
        if !self.topics.contains_key(&topic.name) {
            // Entity ids: 0 is the node, publishers from 1.
            let entity = self.topics.len() as u32 + 1;
            let key = rmw::topic_key(
                self.config.domain_id,
                &topic.name,
                topic.ros_type,
                self.config.distro,
            );
            let publisher = self.zenoh.foreign_publisher(&key)?;
            let token = self.zenoh.announce_foreign(&self.node.publisher_token(
                entity,
                &topic.name,
                topic.ros_type,
                Qos {
                    depth: self.config.depth,
                },
            ))?;
            self.topics.insert(
                topic.name.clone(),
                TopicPublisher {
                    publisher,
                    _token: token,
                    gid: self.node.gid(entity),
                    next_sequence: 1,
                },
            );
        }
        Ok(self
            .topics
            .get_mut(&topic.name)
            .unwrap_or_else(|| unreachable!("inserted above")))
    }

    /// Publishes `device`'s fused `message` on its ROS 2 topics; how many
    /// samples went out.
    pub fn publish(&mut self, device: &str, message: &AnyMessage) -> Result<usize, Ros2Error> {
        let messages = to_ros(&self.config.naming, device, message)?;
        let sent = messages.len();
        for m in messages {
            let topic = RosTopic {
                name: m.topic,
                ros_type: m.ros_type,
            };
            let publisher = self.declare(&topic)?;
            let attachment = rmw::attachment(
                publisher.next_sequence,
                i64::try_from(now_ns()).unwrap_or(i64::MAX),
                &publisher.gid,
            );
            publisher.next_sequence += 1;
            publisher.publisher.put_with_attachment(m.cdr, attachment)?;
        }
        Ok(sent)
    }
}
