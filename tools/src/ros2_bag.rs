//! `softmesh export ros2`: a recording's fused messages as a rosbag2 bag
//! (README, "ROS 2"), the same ROS 2 messages the fusion process publishes
//! with `[ros2]` on (`softmesh_ros2::to_ros`).
//!
//! A bag is a directory: `<name>_0.mcap` (MCAP profile `ros2`; one schema
//! per message type, encoding `ros2msg`, named `pkg/msg/Name`; one channel
//! per topic, message encoding `cdr`, its QoS under
//! `offered_qos_profiles`; each message at the recording's receive time as
//! `log_time` and its stamp as `publish_time`) and `metadata.yaml`
//! (rosbag2 format version 9, Jazzy's: topics, types, RIHS01 type hashes,
//! counts, times), as Jazzy's rosbag2 lays a bag out, for `ros2 bag play`,
//! `ros2 bag info` and PlotJuggler; the tests read it with rosbags.

use std::collections::{BTreeMap, HashMap};
use std::io::{Seek, Write};
use std::path::{Path, PathBuf};

use clap::Args;
use mcap::records::MessageHeader;
use softmesh_ros2::{to_ros, Naming, RosMessage, RosType};
use softmesh_schema::keys::ParsedKey;
use softmesh_schema::KeyExpr;

use crate::record::{read_recording_file, DurableFile, RecordedMessage, LIBRARY};
use crate::ToolError;

/// `softmesh export ros2`
#[derive(Debug, Args)]
pub struct Ros2Args {
    /// The recording.
    #[arg(value_name = "REC.mcap")]
    pub recording: PathBuf,
    /// The bag directory to write (must not exist, or be empty).
    #[arg(long, short = 'o', value_name = "BAG_DIR")]
    pub output: PathBuf,
    /// Namespace of the topics [default: /softmesh/<the recording's site>].
    #[arg(long, value_name = "NAMESPACE")]
    pub namespace: Option<String>,
    /// Put before every frame id.
    #[arg(long, value_name = "PREFIX", default_value = "")]
    pub frame_prefix: String,
}

/// QoS the topics are recorded with: what the fusion process publishes
/// with (reliable, volatile, keep-last 10), rosbag2's YAML.
const OFFERED_QOS: &str = "- history: keep_last\n  depth: 10\n  reliability: reliable\n  durability: volatile\n  deadline:\n    sec: 0\n    nsec: 0\n  lifespan:\n    sec: 0\n    nsec: 0\n  liveliness: automatic\n  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n  avoid_ros_namespace_conventions: false";

/// What one topic of a bag holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicCount {
    pub topic: String,
    pub ros_type: RosType,
    pub messages: u64,
}

/// What a bag file holds, for `metadata.yaml`.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct BagSummary {
    pub topics: Vec<TopicCount>,
    /// Earliest and latest `log_time` [ns since the Unix epoch].
    pub span_ns: Option<(u64, u64)>,
    /// Recorded fused messages with no ROS 2 form (quality `invalid`).
    pub skipped: u64,
}

impl BagSummary {
    pub fn messages(&self) -> u64 {
        self.topics.iter().map(|t| t.messages).sum()
    }
}

/// Writes ROS 2 messages into rosbag2's MCAP layout.
pub struct BagWriter<W: Write + Seek> {
    writer: mcap::Writer<W>,
    schemas: HashMap<RosType, u16>,
    channels: HashMap<String, (u16, usize)>,
    next_sequence: u32,
    summary: BagSummary,
}

impl<W: Write + Seek> BagWriter<W> {
    pub fn new(out: W) -> Result<Self, mcap::McapError> {
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library(LIBRARY)
            .compression(None)
            .create(out)?;
        Ok(Self {
            writer,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            next_sequence: 0,
            summary: BagSummary::default(),
        })
    }

    /// Writes `message`, recorded at `log_time_ns`.
    pub fn write(&mut self, log_time_ns: u64, message: &RosMessage) -> Result<(), mcap::McapError> {
        let (channel_id, index) = self.channel_for(&message.topic, message.ros_type)?;
        let header = MessageHeader {
            channel_id,
            sequence: self.next_sequence,
            log_time: log_time_ns,
            publish_time: message.stamp_ns,
        };
        self.next_sequence = self.next_sequence.wrapping_add(1);
        self.writer.write_to_known_channel(&header, &message.cdr)?;
        self.summary.topics[index].messages += 1;
        self.summary.span_ns = Some(match self.summary.span_ns {
            None => (log_time_ns, log_time_ns),
            Some((first, last)) => (first.min(log_time_ns), last.max(log_time_ns)),
        });
        Ok(())
    }

    fn channel_for(
        &mut self,
        topic: &str,
        ros_type: RosType,
    ) -> Result<(u16, usize), mcap::McapError> {
        if let Some(&slot) = self.channels.get(topic) {
            return Ok(slot);
        }
        let schema_id = match self.schemas.get(&ros_type) {
            Some(&id) => id,
            None => {
                let id = self.writer.add_schema(
                    ros_type.name(),
                    "ros2msg",
                    ros_type.ros2msg().as_bytes(),
                )?;
                self.schemas.insert(ros_type, id);
                id
            }
        };
        let metadata =
            BTreeMap::from([("offered_qos_profiles".to_owned(), OFFERED_QOS.to_owned())]);
        let id = self
            .writer
            .add_channel(schema_id, topic, "cdr", &metadata)?;
        self.summary.topics.push(TopicCount {
            topic: topic.to_owned(),
            ros_type,
            messages: 0,
        });
        let slot = (id, self.summary.topics.len() - 1);
        self.channels.insert(topic.to_owned(), slot);
        Ok(slot)
    }

    /// Ends the file (MCAP summary and footer) and gives what it holds;
    /// `skipped` is stored in the summary as told.
    pub fn finish(mut self, skipped: u64) -> Result<(W, BagSummary), mcap::McapError> {
        self.writer.finish()?;
        self.summary.skipped = skipped;
        Ok((self.writer.into_inner(), self.summary))
    }
}

/// rosbag2's `metadata.yaml` (format version 9) for a bag of one file.
pub fn metadata_yaml(file_name: &str, summary: &BagSummary) -> String {
    let (start, end) = summary.span_ns.unwrap_or((0, 0));
    let duration = end - start;
    let count = summary.messages();
    let mut topics = String::new();
    for t in &summary.topics {
        let qos: String = OFFERED_QOS
            .lines()
            .map(|line| format!("          {line}\n"))
            .collect();
        topics.push_str(&format!(
            "    - topic_metadata:\n        name: {}\n        type: {}\n        serialization_format: cdr\n        offered_qos_profiles:\n{qos}        type_description_hash: {}\n      message_count: {}\n",
            t.topic,
            t.ros_type.name(),
            t.ros_type.hash(),
            t.messages
        ));
    }
    if topics.is_empty() {
        topics.push_str("    []\n");
    }
    format!(
        "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  duration:\n    nanoseconds: {duration}\n  starting_time:\n    nanoseconds_since_epoch: {start}\n  message_count: {count}\n  topics_with_message_count:\n{topics}  compression_format: \"\"\n  compression_mode: \"\"\n  relative_file_paths:\n    - {file_name}\n  files:\n    - path: {file_name}\n      starting_time:\n        nanoseconds_since_epoch: {start}\n      duration:\n        nanoseconds: {duration}\n      message_count: {count}\n  custom_data: ~\n  ros_distro: jazzy\n"
    )
}

/// The ROS 2 messages of every recorded fused message, in file order, each
/// with its receive time; how many fused messages had no ROS 2 form.
pub fn ros_messages_of(
    recorded: &[RecordedMessage],
    naming: &Naming,
) -> Result<(Vec<(u64, RosMessage)>, u64), ToolError> {
    let mut out = Vec::new();
    let mut skipped = 0;
    for m in recorded {
        let Ok(ParsedKey::Fused { device, .. }) = KeyExpr::parse(&m.topic) else {
            continue;
        };
        let messages = to_ros(naming, &device, &m.message)
            .map_err(|e| ToolError::Usage(format!("{}: {e}", m.topic)))?;
        if messages.is_empty() {
            skipped += 1;
        }
        out.extend(messages.into_iter().map(|r| (m.log_time_ns, r)));
    }
    Ok((out, skipped))
}

/// The site of the recording's first fused message.
fn site_of(recorded: &[RecordedMessage]) -> Option<String> {
    recorded
        .iter()
        .find_map(|m| match KeyExpr::parse(&m.topic) {
            Ok(ParsedKey::Fused { mesh, .. }) => Some(mesh.site().as_str().to_owned()),
            _ => None,
        })
}

/// Runs `softmesh export ros2`.
pub fn export_ros2(args: &Ros2Args) -> Result<(), ToolError> {
    let file_error = |path: &Path, e: &dyn std::fmt::Display| ToolError::File {
        path: path.to_owned(),
        detail: e.to_string(),
    };
    let readout =
        read_recording_file(&args.recording).map_err(|e| file_error(&args.recording, &e))?;
    let Some(site) = site_of(&readout.messages) else {
        return Err(file_error(
            &args.recording,
            &"holds no fused messages (record the fusion process's softmesh/<site>/fused/** keys)",
        ));
    };
    let naming = match &args.namespace {
        Some(namespace) => Naming::new(namespace, &args.frame_prefix),
        None => Naming::new(Naming::for_site(&site).namespace(), &args.frame_prefix),
    }
    .map_err(|e| ToolError::Usage(e.to_string()))?;
    let (messages, skipped) = ros_messages_of(&readout.messages, &naming)?;
    prepare_bag_dir(&args.output).map_err(|e| file_error(&args.output, &e))?;
    let name = args
        .output
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "bag".to_owned());
    let file_name = format!("{name}_0.mcap");
    let mcap_path = args.output.join(&file_name);
    let file = DurableFile::create(&mcap_path).map_err(|e| file_error(&mcap_path, &e))?;
    let mut bag = BagWriter::new(file).map_err(|e| file_error(&mcap_path, &e))?;
    for (log_time, message) in &messages {
        bag.write(*log_time, message)
            .map_err(|e| file_error(&mcap_path, &e))?;
    }
    let (mut file, summary) = bag
        .finish(skipped)
        .map_err(|e| file_error(&mcap_path, &e))?;
    file.sync().map_err(|e| file_error(&mcap_path, &e))?;
    let metadata_path = args.output.join("metadata.yaml");
    std::fs::write(&metadata_path, metadata_yaml(&file_name, &summary))
        .map_err(|e| file_error(&metadata_path, &e))?;
    let mut line = format!(
        "wrote {} ROS 2 messages on {} topics to {} (from {} recorded messages)",
        summary.messages(),
        summary.topics.len(),
        args.output.display(),
        readout.messages.len()
    );
    if skipped > 0 {
        line.push_str(&format!(
            "; {skipped} fused messages of quality invalid have no ROS 2 form"
        ));
    }
    eprintln!("{line}");
    Ok(())
}

/// Creates the bag directory, refusing one that holds files already.
fn prepare_bag_dir(dir: &Path) -> std::io::Result<()> {
    if dir.exists() && std::fs::read_dir(dir)?.next().is_some() {
        return Err(std::io::Error::other(
            "exists and is not empty: give a new directory for the bag",
        ));
    }
    std::fs::create_dir_all(dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metadata_names_each_topic_s_type_hash_and_count() {
        let summary = BagSummary {
            topics: vec![TopicCount {
                topic: "/softmesh/lab/j1/pose".into(),
                ros_type: RosType::PoseStamped,
                messages: 3,
            }],
            span_ns: Some((1_000, 4_000)),
            skipped: 0,
        };
        let yaml = metadata_yaml("run_0.mcap", &summary);
        for line in [
            "  version: 9\n",
            "    nanoseconds: 3000\n",
            "    nanoseconds_since_epoch: 1000\n",
            "  message_count: 3\n",
            "        name: /softmesh/lab/j1/pose\n",
            "        type: geometry_msgs/msg/PoseStamped\n",
            "        type_description_hash: RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8\n",
            "      message_count: 3\n",
            "    - run_0.mcap\n",
        ] {
            assert!(yaml.contains(line), "{line:?} not in\n{yaml}");
        }
    }

    #[test]
    fn a_non_empty_bag_directory_is_refused() {
        let dir = std::env::temp_dir().join(format!("softmesh-bag-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("x"), "x").unwrap();
        assert!(prepare_bag_dir(&dir).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(prepare_bag_dir(&dir).is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
