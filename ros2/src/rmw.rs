//! rmw_zenoh's conventions (ros2/rmw_zenoh, `docs/design.md` and
//! `liveliness_utils.cpp`, Jazzy and later), as strings and bytes; the
//! fusion process hands them to the transport.
//!
//! - A topic's data key: `<domain_id>/<topic without its leading />/<DDS
//!   type name>/<type hash>`, e.g.
//!   `0/softmesh/lab/j1/pose/geometry_msgs::msg::dds_::PoseStamped_/RIHS01_10f3…`.
//! - Each sample's attachment: the publication's sequence number (int64),
//!   its source timestamp (int64, ns since the Unix epoch), the length of
//!   the publisher's GID (one byte, 16) and the 16 GID bytes; little endian.
//! - The ROS graph: liveliness tokens, one per node
//!   `@ros2_lv/<domain>/<zid>/<nid>/<nid>/NN/<enclave>/<namespace>/<node>`
//!   and one per publisher
//!   `@ros2_lv/<domain>/<zid>/<nid>/<eid>/MP/<enclave>/<namespace>/<node>/<topic>/<DDS type>/<type hash>/<qos>`,
//!   `/` in names written `%` (an empty namespace or enclave is `%`).
//! - QoS in a token: `<reliability>:<durability>:<history>,<depth>:<deadline s>,<ns>:<lifespan s>,<ns>:<liveliness>,<lease s>,<ns>`,
//!   numbers as rmw's enums, empty for the default.

use sha2::{Digest, Sha256};

use crate::mapping::RosType;

/// The admin space of rmw_zenoh's liveliness tokens.
pub const ADMIN_SPACE: &str = "@ros2_lv";

/// `pkg/msg/Name` as DDS (and rmw_zenoh) names it: `pkg::msg::dds_::Name_`.
pub fn dds_type_name(ros_type: RosType) -> String {
    let mut parts = ros_type.name().splitn(3, '/');
    let (package, kind, name) = (
        parts.next().unwrap_or(""),
        parts.next().unwrap_or(""),
        parts.next().unwrap_or(""),
    );
    format!("{package}::{kind}::dds_::{name}_")
}

/// A name with every `/` written `%` (`%` alone for an empty name or `/`).
pub fn mangle(name: &str) -> String {
    if name.is_empty() || name == "/" {
        "%".to_owned()
    } else {
        name.replace('/', "%")
    }
}

/// Which ROS 2 distribution's rmw_zenoh the keys are for: they differ in
/// the type-hash segment only.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Distro {
    /// Jazzy and later: the type's RIHS01 hash. Default.
    #[default]
    Jazzy,
    /// Humble (no type hashes): `TypeHashNotSupported`.
    Humble,
}

impl Distro {
    /// The type-hash segment of `ros_type`'s keys and tokens.
    pub fn type_hash(self, ros_type: RosType) -> String {
        match self {
            Self::Jazzy => ros_type.hash(),
            Self::Humble => "TypeHashNotSupported".to_owned(),
        }
    }
}

/// The data key of `topic` (a fully qualified name, `/a/b`) in `domain`.
pub fn topic_key(domain: u32, topic: &str, ros_type: RosType, distro: Distro) -> String {
    format!(
        "{domain}/{}/{}/{}",
        topic.trim_start_matches('/'),
        dds_type_name(ros_type),
        distro.type_hash(ros_type)
    )
}

/// The QoS softmesh publishes with: reliable, volatile, keep-last `depth`
/// (deadline, lifespan and liveliness rmw's defaults).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    pub depth: u32,
}

impl Qos {
    /// As rmw_zenoh writes it in a token: `1:2:1,<depth>:,:,:,,` (rmw's
    /// RELIABLE = 1, VOLATILE = 2, KEEP_LAST = 1; each written out, so any
    /// reader's defaults agree).
    pub fn token_text(self) -> String {
        format!("1:2:1,{}:,:,:,,", self.depth)
    }
}

/// One ROS node of a Zenoh session.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Node {
    pub domain: u32,
    /// The Zenoh session id.
    pub zid: String,
    /// The node's id within the session.
    pub id: u32,
    /// Its namespace (`/` for none).
    pub namespace: String,
    pub name: String,
    /// Whose conventions its keys follow.
    pub distro: Distro,
}

impl Node {
    fn prefix(&self, entity: u32, kind: &str) -> String {
        format!(
            "{ADMIN_SPACE}/{}/{}/{}/{entity}/{kind}/%/{}/{}",
            self.domain,
            self.zid,
            self.id,
            mangle(&self.namespace),
            mangle(&self.name)
        )
    }

    /// The node's own liveliness token.
    pub fn token(&self) -> String {
        self.prefix(self.id, "NN")
    }

    /// The liveliness token of its publisher `entity` on `topic`.
    pub fn publisher_token(&self, entity: u32, topic: &str, ros_type: RosType, qos: Qos) -> String {
        format!(
            "{}/{}/{}/{}/{}",
            self.prefix(entity, "MP"),
            mangle(topic),
            dds_type_name(ros_type),
            self.distro.type_hash(ros_type),
            qos.token_text()
        )
    }

    /// A GID for its publisher `entity`: 16 bytes of SHA-256 over the
    /// session id and the entity id (unique per publisher of a session,
    /// stable while it runs).
    pub fn gid(&self, entity: u32) -> [u8; 16] {
        let digest = Sha256::new()
            .chain_update(self.zid.as_bytes())
            .chain_update(entity.to_le_bytes())
            .finalize();
        let mut gid = [0u8; 16];
        gid.copy_from_slice(&digest[..16]);
        gid
    }
}

/// A sample's attachment: `sequence`, `timestamp_ns` and the publisher's
/// `gid`.
pub fn attachment(sequence: i64, timestamp_ns: i64, gid: &[u8; 16]) -> Vec<u8> {
    let mut out = Vec::with_capacity(8 + 8 + 1 + 16);
    out.extend_from_slice(&sequence.to_le_bytes());
    out.extend_from_slice(&timestamp_ns.to_le_bytes());
    out.push(gid.len() as u8);
    out.extend_from_slice(gid);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node() -> Node {
        Node {
            domain: 0,
            zid: "aac3178e146ba6f1fc6e6a4085e77f21".into(),
            id: 0,
            namespace: "/".into(),
            name: "softmesh_fusion".into(),
            distro: Distro::Jazzy,
        }
    }

    #[test]
    fn a_topic_key_is_domain_topic_dds_type_and_hash() {
        assert_eq!(
            topic_key(7, "/softmesh/lab/j1/pose", RosType::PoseStamped, Distro::Jazzy),
            "7/softmesh/lab/j1/pose/geometry_msgs::msg::dds_::PoseStamped_/RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8"
        );
        assert_eq!(
            dds_type_name(RosType::TfMessage),
            "tf2_msgs::msg::dds_::TFMessage_"
        );
    }

    /// The layout of the token `ros2 topic echo` declares on Jazzy, as
    /// rmw_zenoh's sources build it:
    /// `@ros2_lv/0/<zid>/0/4/MS/%/%/_ros2cli_1106/%chatter/std_msgs::msg::dds_::String_/RIHS01_df66…/::,5:,:,:,,`.
    #[test]
    fn tokens_name_domain_session_node_entity_kind_enclave_namespace_node_and_topic() {
        let n = node();
        assert_eq!(
            n.token(),
            "@ros2_lv/0/aac3178e146ba6f1fc6e6a4085e77f21/0/0/NN/%/%/softmesh_fusion"
        );
        let token = n.publisher_token(3, "/tf", RosType::TfMessage, Qos { depth: 10 });
        let parts: Vec<&str> = token.split('/').collect();
        assert_eq!(parts.len(), 13, "{token}");
        assert_eq!(
            &parts[..10],
            &[
                "@ros2_lv",
                "0",
                "aac3178e146ba6f1fc6e6a4085e77f21",
                "0",
                "3",
                "MP",
                "%",
                "%",
                "softmesh_fusion",
                "%tf"
            ]
        );
        assert_eq!(parts[10], "tf2_msgs::msg::dds_::TFMessage_");
        assert_eq!(parts[11], RosType::TfMessage.hash());
        assert_eq!(parts[12], "1:2:1,10:,:,:,,");
    }

    /// Humble's rmw_zenoh has no type hashes: its keys and tokens say
    /// `TypeHashNotSupported` where Jazzy's name the hash.
    #[test]
    fn humble_keys_and_tokens_say_the_type_hash_is_not_supported() {
        assert_eq!(
            topic_key(0, "/tf", RosType::TfMessage, Distro::Humble),
            "0/tf/tf2_msgs::msg::dds_::TFMessage_/TypeHashNotSupported"
        );
        let humble = Node {
            distro: Distro::Humble,
            ..node()
        };
        let token = humble.publisher_token(1, "/tf", RosType::TfMessage, Qos { depth: 10 });
        assert_eq!(token.split('/').nth(11), Some("TypeHashNotSupported"));
    }

    #[test]
    fn an_attachment_is_sequence_time_and_gid_little_endian() {
        let gid = [0xab; 16];
        let bytes = attachment(3, 0x0102_0304_0506_0708, &gid);
        assert_eq!(&bytes[..8], &[3, 0, 0, 0, 0, 0, 0, 0]);
        assert_eq!(&bytes[8..16], &[8, 7, 6, 5, 4, 3, 2, 1]);
        assert_eq!(bytes[16], 16);
        assert_eq!(&bytes[17..], &gid);
    }

    #[test]
    fn each_publisher_of_a_session_has_its_own_gid() {
        let n = node();
        assert_ne!(n.gid(1), n.gid(2));
        assert_eq!(n.gid(1), node().gid(1));
    }
}
