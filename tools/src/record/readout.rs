//! [`read_recording`]: reads every message back out of an MCAP recording,
//! also from a file cut off mid-write.
//!
//! The reader walks the data section record by record (the MCAP library
//! parses each record; this module only frames them) and stops cleanly at
//! the first record that does not fit in the bytes left, which is where a
//! cut-off file ends. A chunk is used only when the whole chunk reads back
//! (its CRC included); a damaged chunk or message is counted in
//! [`RecordingReadout::bad`] and skipped. The summary section is only framed
//! (to tell a whole file from a cut one), never needed, so files without one
//! (cut off before `finish`) read the same way.

use std::collections::HashMap;
use std::path::Path;

use mcap::records::{op, Channel, MessageHeader, Record};
use softmesh_schema::{from_json_any, AnyMessage, CalibrationId, MessageKind};

use super::json_schema::SCHEMA_ENCODING;
use super::RecordingError;

/// Opcode and length before every record body.
const RECORD_PREFIX_LEN: usize = 1 + 8;

/// One message read back from a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedMessage {
    /// The key it was recorded on.
    pub topic: String,
    /// When the recorder received it, ns since the Unix epoch.
    pub log_time_ns: u64,
    /// The message stamp's time, ns since the Unix epoch.
    pub publish_time_ns: u64,
    /// The message.
    pub message: AnyMessage,
}

/// Everything a recording gave back.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RecordingReadout {
    /// Messages in file order.
    pub messages: Vec<RecordedMessage>,
    /// The file ends before its footer and closing magic (it was cut off
    /// mid-write); `messages` holds everything before the cut.
    pub truncated: bool,
    /// Records that could not be used: damaged chunks or records, messages
    /// on unknown channels, payloads that are not a softmesh message.
    pub bad: usize,
    /// Messages of channels in another schema encoding than softmesh's
    /// JSON Schema (the `foxglove.*` 3D channels), skipped.
    pub other: usize,
    /// Messages recorded in schema version 2 (before fused messages named
    /// their calibration), read as version 3 with the calibration id
    /// [`softmesh_schema::CalibrationId::NONE`] ("not known").
    pub older_schema: usize,
}

/// Reads the recording in `path`.
pub fn read_recording_file(path: &Path) -> Result<RecordingReadout, RecordingError> {
    read_recording(&std::fs::read(path)?)
}

/// Reads every message out of the MCAP bytes `file`. Fails only when the
/// bytes are not an MCAP file at all.
pub fn read_recording(file: &[u8]) -> Result<RecordingReadout, RecordingError> {
    let mut decoder = Decoder::default();
    let walk = walk_records(file, |record| decoder.inner(record))?;
    let mut readout = decoder.readout;
    readout.truncated = walk.truncated;
    readout.bad += walk.bad;
    Ok(readout)
}

/// How a walk over a file's records ended.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(super) struct Walk {
    /// The file ends before its footer and closing magic.
    pub truncated: bool,
    /// Damaged chunks or records skipped.
    pub bad: usize,
}

/// Calls `visit` with every record of the data section of the MCAP bytes
/// `file`, in file order, those inside chunks included (a chunk only when
/// the whole chunk reads back, its CRC included), up to the footer or the
/// first record cut off. Fails only when the bytes are not an MCAP file.
pub(super) fn walk_records(
    file: &[u8],
    mut visit: impl FnMut(Record<'_>),
) -> Result<Walk, RecordingError> {
    let body = file
        .strip_prefix(mcap::MAGIC)
        .ok_or(RecordingError::NotMcap("no MCAP magic at the start"))?;
    let mut walk = Walk::default();
    let mut data_ended = false;
    let mut rest = body;
    loop {
        match split_record(rest) {
            Framed::Record {
                opcode: op::FOOTER,
                rest: after,
                ..
            } => {
                walk.truncated = after != mcap::MAGIC;
                return Ok(walk);
            }
            Framed::Record {
                opcode,
                body,
                rest: after,
            } => {
                // After the data end record comes the summary section,
                // which repeats what the data section said.
                data_ended |= opcode == op::DATA_END;
                if !data_ended {
                    top_level(opcode, body, &mut walk, &mut visit);
                }
                rest = after;
            }
            Framed::Cut => {
                walk.truncated = true;
                return Ok(walk);
            }
        }
    }
}

/// One record of the data section: a chunk's records, or the record.
fn top_level(opcode: u8, body: &[u8], walk: &mut Walk, visit: &mut impl FnMut(Record<'_>)) {
    match mcap::parse_record(opcode, body) {
        Ok(Record::Chunk { header, data }) => {
            let records: Result<Vec<Record<'_>>, mcap::McapError> =
                match mcap::read::ChunkReader::new(header, &data) {
                    Ok(reader) => reader.collect(),
                    Err(e) => Err(e),
                };
            match records {
                Ok(records) => records.into_iter().for_each(visit),
                Err(_) => walk.bad += 1,
            }
        }
        Ok(record) => visit(record),
        Err(_) => walk.bad += 1,
    }
}

/// One framed record, or the end of the usable bytes.
enum Framed<'a> {
    Record {
        opcode: u8,
        body: &'a [u8],
        rest: &'a [u8],
    },
    /// Fewer bytes left than the next record needs.
    Cut,
}

/// Frames the record at the start of `bytes`.
fn split_record(bytes: &[u8]) -> Framed<'_> {
    let Some((prefix, after_prefix)) = bytes.split_at_checked(RECORD_PREFIX_LEN) else {
        return Framed::Cut;
    };
    let opcode = prefix[0];
    let mut len = [0u8; 8];
    len.copy_from_slice(&prefix[1..]);
    let len = u64::from_le_bytes(len);
    match usize::try_from(len)
        .ok()
        .and_then(|len| after_prefix.split_at_checked(len))
    {
        Some((body, rest)) => Framed::Record { opcode, body, rest },
        None => Framed::Cut,
    }
}

/// Channels and schemas seen so far, and what was read.
#[derive(Default)]
struct Decoder {
    /// Name and encoding of each schema.
    schemas: HashMap<u16, (String, String)>,
    channels: HashMap<u16, Channel>,
    readout: RecordingReadout,
}

impl Decoder {
    /// Handles a schema, channel or message record; ignores the rest.
    fn inner(&mut self, record: Record<'_>) {
        match record {
            Record::Schema { header, .. } => {
                self.schemas
                    .insert(header.id, (header.name, header.encoding));
            }
            Record::Channel(channel) => {
                self.channels.insert(channel.id, channel);
            }
            Record::Message { header, data } => self.message(&header, &data),
            _ => {}
        }
    }

    fn message(&mut self, header: &MessageHeader, data: &[u8]) {
        if self.is_other(header) {
            self.readout.other += 1;
            return;
        }
        if let Some(message) = self.decode(header, data) {
            self.readout.messages.push(message);
            return;
        }
        let upgraded = std::str::from_utf8(data).ok().and_then(version_2_as_3);
        if let Some(message) = upgraded.and_then(|json| self.decode(header, json.as_bytes())) {
            self.readout.older_schema += 1;
            self.readout.messages.push(message);
            return;
        }
        self.readout.bad += 1;
    }

    /// The message is on a known channel of a schema that is not softmesh's.
    fn is_other(&self, header: &MessageHeader) -> bool {
        self.channels
            .get(&header.channel_id)
            .and_then(|channel| self.schemas.get(&channel.schema_id))
            .is_some_and(|(_, encoding)| encoding != SCHEMA_ENCODING)
    }

    /// The softmesh message in `data`, when its channel and schema are known
    /// and the payload is the JSON form of a message of that schema.
    fn decode(&self, header: &MessageHeader, data: &[u8]) -> Option<RecordedMessage> {
        let channel = self.channels.get(&header.channel_id)?;
        let json = std::str::from_utf8(data).ok()?;
        let message = from_json_any(json).ok()?;
        let (schema_name, _) = self.schemas.get(&channel.schema_id)?;
        if schema_name != message.kind().schema_name() {
            return None;
        }
        Some(RecordedMessage {
            topic: channel.topic.clone(),
            log_time_ns: header.log_time,
            publish_time_ns: header.publish_time,
            message,
        })
    }
}

/// The JSON form of a schema version 2 message in version 3: the same
/// fields, and for a fused message the calibration id "not known" (version
/// 3 added it). `None` for anything else.
fn version_2_as_3(json: &str) -> Option<String> {
    let serde_json::Value::Object(mut object) = serde_json::from_str(json).ok()? else {
        return None;
    };
    if object.get("version")?.as_u64()? != 2 {
        return None;
    }
    let kind = MessageKind::from_schema_name(object.get("schema")?.as_str()?)?;
    object.insert("version".into(), 3.into());
    let fused = matches!(
        kind,
        MessageKind::JointPose
            | MessageKind::JointWrench
            | MessageKind::FingerShape
            | MessageKind::ContactState
            | MessageKind::GraspState
            | MessageKind::ChainPose
    );
    if fused {
        object.insert("calibration".into(), CalibrationId::NONE.to_string().into());
    }
    serde_json::to_string(&object).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_version_2_message_reads_as_version_3_with_no_calibration_known() {
        let sample = r#"{"schema":"softmesh.ActuatorSample","version":2,"stamp":{"source":"j1.a1","timestamp_ns":1,"sequence":2},"pressure_pa":1.0,"range_m":0.05,"status":0}"#;
        let upgraded = version_2_as_3(sample).unwrap();
        assert!(matches!(
            from_json_any(&upgraded),
            Ok(AnyMessage::ActuatorSample(_))
        ));
        let pose = r#"{"schema":"softmesh.ChainPose","version":2,"stamp":{"source":"fusion","timestamp_ns":1,"sequence":2},"inputs":[],"quality":"ok","joints":[{"position_m":[0,0,0.05],"rotation":[[1,0,0],[0,1,0],[0,0,1]]}],"tip":{"position_m":[0,0,0.06],"rotation":[[1,0,0],[0,1,0],[0,0,1]]}}"#;
        match from_json_any(&version_2_as_3(pose).unwrap()) {
            Ok(AnyMessage::ChainPose(p)) => assert_eq!(p.calibration, CalibrationId::NONE),
            other => panic!("{other:?}"),
        }
        let current = sample.replace(r#""version":2"#, r#""version":3"#);
        assert_eq!(version_2_as_3(&current), None, "only version 2 is upgraded");
        assert_eq!(version_2_as_3("[1]"), None);
    }
}
