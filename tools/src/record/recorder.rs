//! [`Recorder`]: writes schema messages into an MCAP file, with no network
//! and no clock of its own (the caller gives receive times and decides when
//! to flush).
//!
//! Layout: one schema per message kind (`jsonschema`, named by the schema
//! name), one channel per key (topic = the key, message encoding `json`),
//! one MCAP message per sample carrying the codec's JSON form, with
//! `log_time` = receive time and `publish_time` = the message stamp's
//! `timestamp_ns`. Chunks are uncompressed and small ([`CHUNK_SIZE`]), and
//! [`Recorder::flush`] closes the current chunk, so a file cut off mid-write
//! keeps every chunk closed before the cut.
//!
//! Beside them, every fused message is also drawn for Foxglove's 3D panel
//! (see [`crate::foxglove`]): protobuf messages in Foxglove's own schemas on
//! [`TRANSFORMS_TOPIC`] (`foxglove.FrameTransforms`) and [`SCENE_TOPIC`]
//! (`foxglove.SceneUpdate`), at the same log and publish times.

use std::collections::{BTreeMap, HashMap};
use std::io::{Seek, Write};

use foxglove::schemas::{FrameTransforms, SceneUpdate};
use foxglove::Encode;
use mcap::records::MessageHeader;
use softmesh_schema::keys::ParsedKey;
use softmesh_schema::{AnyMessage, KeyExpr, MessageKind};

use crate::foxglove::{SceneBuilder, SCENE_TOPIC, TRANSFORMS_TOPIC};

use super::json_schema::{json_schema_bytes, MESSAGE_ENCODING, SCHEMA_ENCODING};
use super::RecordingError;

/// Target uncompressed chunk size: a chunk closes once it is larger.
pub const CHUNK_SIZE: u64 = 64 * 1024;
/// MCAP header `library` field.
pub const LIBRARY: &str = concat!("softmesh-tools/", env!("CARGO_PKG_VERSION"));
/// Channel metadata key naming the softmesh schema version of the JSON.
pub const SCHEMA_VERSION_KEY: &str = "softmesh.schema_version";

/// Running totals of a recording.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RecordStats {
    /// Messages written.
    pub messages: u64,
    /// JSON payload bytes written.
    pub bytes: u64,
    /// Channels of softmesh keys declared (the Foxglove 3D channels aside).
    pub channels: usize,
}

/// One channel's id and its next MCAP sequence number.
struct ChannelSlot {
    id: u16,
    next_sequence: u32,
}

/// Writes schema messages into an MCAP stream.
pub struct Recorder<W: Write + Seek> {
    writer: mcap::Writer<W>,
    schemas: HashMap<MessageKind, u16>,
    channels: HashMap<String, ChannelSlot>,
    /// Foxglove schemas by name.
    foxglove_schemas: HashMap<String, u16>,
    scene: SceneBuilder,
    stats: RecordStats,
}

impl<W: Write + Seek> Recorder<W> {
    /// Starts a recording on `out` (writes the MCAP header).
    pub fn new(out: W) -> Result<Self, RecordingError> {
        let writer = mcap::WriteOptions::new()
            .compression(None)
            .chunk_size(Some(CHUNK_SIZE))
            .library(LIBRARY)
            .create(out)?;
        Ok(Self {
            writer,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            foxglove_schemas: HashMap::new(),
            scene: SceneBuilder::default(),
            stats: RecordStats::default(),
        })
    }

    /// Writes `message`, received on `topic` at `received_ns` (ns since the
    /// Unix epoch). Declares its schema and channel on first use.
    pub fn record(
        &mut self,
        topic: &str,
        received_ns: u64,
        message: &AnyMessage,
    ) -> Result<(), RecordingError> {
        let json = message.to_json().map_err(|source| RecordingError::Render {
            topic: topic.to_owned(),
            source,
        })?;
        let (channel_id, sequence) = self.channel_for(topic, message.kind())?;
        let header = MessageHeader {
            channel_id,
            sequence,
            log_time: received_ns,
            publish_time: message.stamp().timestamp_ns,
        };
        self.writer
            .write_to_known_channel(&header, json.as_bytes())?;
        self.stats.messages += 1;
        self.stats.bytes += json.len() as u64;
        if let Ok(ParsedKey::Fused { device, .. }) = KeyExpr::parse(topic) {
            self.record_foxglove(&device, received_ns, message)?;
        }
        Ok(())
    }

    /// Writes the Foxglove 3D messages the fused `message` of `device`
    /// turns into.
    fn record_foxglove(
        &mut self,
        device: &str,
        received_ns: u64,
        message: &AnyMessage,
    ) -> Result<(), RecordingError> {
        let update = self.scene.update(device, message);
        let publish_time = message.stamp().timestamp_ns;
        if let Some(transforms) = &update.transforms {
            self.write_foxglove::<FrameTransforms>(
                TRANSFORMS_TOPIC,
                transforms,
                received_ns,
                publish_time,
            )?;
        }
        if let Some(scene) = &update.scene {
            self.write_foxglove::<SceneUpdate>(SCENE_TOPIC, scene, received_ns, publish_time)?;
        }
        Ok(())
    }

    fn write_foxglove<M: Encode>(
        &mut self,
        topic: &str,
        message: &M,
        log_time: u64,
        publish_time: u64,
    ) -> Result<(), RecordingError> {
        let mut data = Vec::with_capacity(message.encoded_len().unwrap_or(256));
        message
            .encode(&mut data)
            .map_err(|e| RecordingError::Foxglove(e.to_string()))?;
        let (channel_id, sequence) = self.foxglove_channel_for::<M>(topic)?;
        let header = MessageHeader {
            channel_id,
            sequence,
            log_time,
            publish_time,
        };
        self.writer.write_to_known_channel(&header, &data)?;
        Ok(())
    }

    /// The channel of a Foxglove `topic` carrying `M` (declaring it, and
    /// its schema, on first use) and its next sequence number.
    fn foxglove_channel_for<M: Encode>(
        &mut self,
        topic: &str,
    ) -> Result<(u16, u32), RecordingError> {
        if !self.channels.contains_key(topic) {
            let schema = M::get_schema()
                .ok_or_else(|| RecordingError::Foxglove(format!("{topic}: no schema")))?;
            let schema_id = match self.foxglove_schemas.get(&schema.name) {
                Some(&id) => id,
                None => {
                    let id =
                        self.writer
                            .add_schema(&schema.name, &schema.encoding, &schema.data)?;
                    self.foxglove_schemas.insert(schema.name.clone(), id);
                    id
                }
            };
            let id = self.writer.add_channel(
                schema_id,
                topic,
                &M::get_message_encoding(),
                &BTreeMap::new(),
            )?;
            self.channels.insert(
                topic.to_owned(),
                ChannelSlot {
                    id,
                    next_sequence: 0,
                },
            );
        }
        Ok(self.next_in(topic))
    }

    /// Closes the current chunk and flushes the output, so everything
    /// recorded so far survives a cut after this point.
    pub fn flush(&mut self) -> Result<(), RecordingError> {
        self.writer.flush()?;
        Ok(())
    }

    /// Totals so far.
    pub fn stats(&self) -> RecordStats {
        self.stats
    }

    /// Writes the summary section (statistics, indexes) and the footer, and
    /// hands back the output.
    pub fn finish(mut self) -> Result<(W, RecordStats), RecordingError> {
        self.writer.finish()?;
        let stats = self.stats;
        Ok((self.writer.into_inner(), stats))
    }

    /// The channel of `topic` (declaring it, and the schema of `kind`, on
    /// first use) and the sequence number of its next message.
    fn channel_for(
        &mut self,
        topic: &str,
        kind: MessageKind,
    ) -> Result<(u16, u32), RecordingError> {
        if !self.channels.contains_key(topic) {
            let schema_id = self.schema_for(kind)?;
            let metadata = BTreeMap::from([(
                SCHEMA_VERSION_KEY.to_owned(),
                softmesh_schema::SCHEMA_VERSION.to_string(),
            )]);
            let id = self
                .writer
                .add_channel(schema_id, topic, MESSAGE_ENCODING, &metadata)?;
            self.channels.insert(
                topic.to_owned(),
                ChannelSlot {
                    id,
                    next_sequence: 0,
                },
            );
            self.stats.channels += 1;
        }
        Ok(self.next_in(topic))
    }

    /// The id of the declared channel of `topic` and its next sequence
    /// number (counted on).
    fn next_in(&mut self, topic: &str) -> (u16, u32) {
        let slot = self
            .channels
            .get_mut(topic)
            .expect("the channel was declared before");
        let sequence = slot.next_sequence;
        slot.next_sequence = slot.next_sequence.wrapping_add(1);
        (slot.id, sequence)
    }

    fn schema_for(&mut self, kind: MessageKind) -> Result<u16, RecordingError> {
        if let Some(&id) = self.schemas.get(&kind) {
            return Ok(id);
        }
        let id = self.writer.add_schema(
            kind.schema_name(),
            SCHEMA_ENCODING,
            &json_schema_bytes(kind),
        )?;
        self.schemas.insert(kind, id);
        Ok(id)
    }
}
