//! [`recover`]: rewrites an MCAP file cut off mid-write (a crash, a full
//! disk, a pulled cable) into a whole one that any MCAP reader opens:
//! every schema, channel and message before the cut, as they were (topics,
//! encodings, metadata, sequence numbers, log and publish times), followed
//! by a fresh summary section, footer and closing magic.

use std::collections::HashMap;
use std::io::{Seek, Write};

use mcap::records::{MessageHeader, Record};

use super::readout::walk_records;
use super::recorder::{CHUNK_SIZE, LIBRARY};
use super::RecordingError;

/// What [`recover`] carried over.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Recovered {
    /// Messages written.
    pub messages: u64,
    /// Channels written.
    pub channels: usize,
    /// The input ended before its footer (it was cut off).
    pub truncated: bool,
    /// Damaged chunks or records skipped, and messages whose channel was
    /// never declared before them.
    pub bad: usize,
}

/// Writes every schema, channel and message the MCAP bytes `file` hold
/// before their cut into a whole MCAP file on `out`. Fails only when `file`
/// is not MCAP at all or writing fails.
pub fn recover<W: Write + Seek>(file: &[u8], out: W) -> Result<(W, Recovered), RecordingError> {
    let writer = mcap::WriteOptions::new()
        .compression(None)
        .chunk_size(Some(CHUNK_SIZE))
        .library(LIBRARY)
        .create(out)?;
    let mut copier = Copier {
        writer,
        schemas: HashMap::new(),
        channels: HashMap::new(),
        recovered: Recovered::default(),
        failed: None,
    };
    let walk = walk_records(file, |record| copier.copy(record))?;
    if let Some(e) = copier.failed {
        return Err(e);
    }
    let mut recovered = copier.recovered;
    recovered.truncated = walk.truncated;
    recovered.bad += walk.bad;
    recovered.channels = copier.channels.len();
    let mut writer = copier.writer;
    writer.finish()?;
    Ok((writer.into_inner(), recovered))
}

/// The output and the ids it gave the input's schemas and channels.
struct Copier<W: Write + Seek> {
    writer: mcap::Writer<W>,
    schemas: HashMap<u16, u16>,
    channels: HashMap<u16, u16>,
    recovered: Recovered,
    /// The first write that failed (nothing is written after it).
    failed: Option<RecordingError>,
}

impl<W: Write + Seek> Copier<W> {
    fn copy(&mut self, record: Record<'_>) {
        if self.failed.is_some() {
            return;
        }
        if let Err(e) = self.try_copy(record) {
            self.failed = Some(e);
        }
    }

    fn try_copy(&mut self, record: Record<'_>) -> Result<(), RecordingError> {
        match record {
            Record::Schema { header, data } if !self.schemas.contains_key(&header.id) => {
                let id = self
                    .writer
                    .add_schema(&header.name, &header.encoding, &data)?;
                self.schemas.insert(header.id, id);
            }
            Record::Channel(channel) if !self.channels.contains_key(&channel.id) => {
                // Schema id 0 is "no schema"; an unknown one is a channel
                // whose schema record was lost: kept without one.
                let schema_id = self.schemas.get(&channel.schema_id).copied().unwrap_or(0);
                let id = self.writer.add_channel(
                    schema_id,
                    &channel.topic,
                    &channel.message_encoding,
                    &channel.metadata,
                )?;
                self.channels.insert(channel.id, id);
            }
            Record::Message { header, data } => {
                let Some(&channel_id) = self.channels.get(&header.channel_id) else {
                    self.recovered.bad += 1;
                    return Ok(());
                };
                self.writer.write_to_known_channel(
                    &MessageHeader {
                        channel_id,
                        ..header
                    },
                    &data,
                )?;
                self.recovered.messages += 1;
            }
            _ => {}
        }
        Ok(())
    }
}
