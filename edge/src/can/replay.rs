//! Replay of a candump log file as a [`Source`]: reads the file, paces the
//! frames by the log's timestamps (see [`pace_times`]) and decodes them.
//! Parsing the log is [`softmesh_codec::can::candump`]'s.

use std::path::Path;
use std::time::Duration;

use tokio::time::Instant;

use softmesh_codec::can::candump::{pace_times, parse_candump_log, CandumpError};
use softmesh_codec::can::decoder::CanDecoder;
use softmesh_codec::can::protocol::CanFrame;
use softmesh_codec::source::{Source, SourceError, SourceEvent, SourceInfo};

/// Most events one [`Source::next_events`] call of a replay returns, so an
/// unpaced replay still hands its output over in bounded batches.
pub const MAX_EVENTS_PER_CALL: usize = 256;

/// How fast a replay runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ReplayPace {
    /// Sleep by the log's time deltas divided by `speed` (1.0 = real time).
    Recorded { speed: f64 },
    /// No sleeping.
    AsFastAsPossible,
}

/// One log line to replay.
#[derive(Debug, Clone)]
enum ReplayEntry {
    /// `pace_ns`: the log time the frame is paced by (see [`pace_times`]).
    Frame {
        line: u64,
        frame: CanFrame,
        pace_ns: u64,
    },
    Bad {
        line: u64,
        error: CandumpError,
    },
}

/// Replays a candump log through a [`CanDecoder`].
///
/// The whole file is read and parsed when opened. Samples carry the log's
/// timestamps; faults name the decoder's stream (the file name unless the
/// caller chose another). Returns `Ok(false)` after the last line.
#[derive(Debug)]
pub struct CandumpReplay {
    name: String,
    entries: Vec<ReplayEntry>,
    next: usize,
    decoder: CanDecoder,
    pace: ReplayPace,
    /// Wall-clock start and the log time it corresponds to.
    clock: Option<(Instant, u64)>,
}

impl CandumpReplay {
    /// Reads and parses `path`; the decoder's stream is renamed to the file
    /// name.
    pub fn open(
        path: impl AsRef<Path>,
        mut decoder: CanDecoder,
        pace: ReplayPace,
    ) -> Result<Self, SourceError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| SourceError::Io {
            what: format!("reading candump log {}", path.display()),
            source,
        })?;
        let file_name = path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        decoder.set_stream(file_name);
        Self::from_bytes(
            format!("candump replay of {}", path.display()),
            &bytes,
            decoder,
            pace,
        )
    }

    /// Replays log text already in memory.
    pub fn from_bytes(
        name: impl Into<String>,
        bytes: &[u8],
        decoder: CanDecoder,
        pace: ReplayPace,
    ) -> Result<Self, SourceError> {
        check_pace(pace)?;
        let parsed = parse_candump_log(bytes);
        let stamps: Vec<u64> = parsed
            .iter()
            .filter_map(|(_, p)| p.as_ref().ok().map(|r| r.frame.timestamp_ns))
            .collect();
        let mut paces = pace_times(&stamps).into_iter();
        let entries = parsed
            .into_iter()
            .map(|(line, parsed)| match parsed {
                Ok(record) => ReplayEntry::Frame {
                    line,
                    frame: record.frame,
                    pace_ns: paces.next().unwrap_or(0),
                },
                Err(error) => ReplayEntry::Bad { line, error },
            })
            .collect();
        Ok(Self {
            name: name.into(),
            entries,
            next: 0,
            decoder,
            pace,
            clock: None,
        })
    }

    /// Lines still to replay (frames and malformed lines).
    pub fn remaining(&self) -> usize {
        self.entries.len() - self.next
    }

    /// The decoder (bus state, mapping).
    pub fn decoder(&self) -> &CanDecoder {
        &self.decoder
    }

    /// The wall-clock instant the frame logged at `timestamp_ns` is due, or
    /// `None` when the replay does not sleep.
    fn due_at(&mut self, timestamp_ns: u64) -> Option<Instant> {
        let ReplayPace::Recorded { speed } = self.pace else {
            return None;
        };
        let (start, first_ns) = *self
            .clock
            .get_or_insert_with(|| (Instant::now(), timestamp_ns));
        let log_elapsed = timestamp_ns.saturating_sub(first_ns);
        Some(start + Duration::from_secs_f64(log_elapsed as f64 / 1e9 / speed))
    }

    /// Sleeps until the frame logged at `timestamp_ns` is due.
    async fn wait_for(&mut self, timestamp_ns: u64) {
        if let Some(due) = self.due_at(timestamp_ns) {
            tokio::time::sleep_until(due).await;
        }
    }

    /// Whether the next entry can be replayed now without sleeping: a
    /// malformed line, or a frame whose time has come.
    fn next_is_due(&mut self, now: Instant) -> bool {
        match self.entries.get(self.next) {
            Some(ReplayEntry::Frame { pace_ns, .. }) => {
                let t = *pace_ns;
                self.due_at(t).is_none_or(|due| due <= now)
            }
            Some(ReplayEntry::Bad { .. }) => true,
            None => false,
        }
    }

    /// Replays one entry into `out`.
    async fn replay_entry(&mut self, entry: ReplayEntry, out: &mut Vec<SourceEvent>) {
        match entry {
            ReplayEntry::Frame {
                line,
                frame,
                pace_ns,
            } => {
                self.wait_for(pace_ns).await;
                self.decoder.decode(&frame, Some(line), out);
            }
            ReplayEntry::Bad { line, error } => {
                out.push(
                    self.decoder
                        .fault(error.fault_kind(), Some(line), error.to_string()),
                );
            }
        }
    }
}

fn check_pace(pace: ReplayPace) -> Result<(), SourceError> {
    match pace {
        ReplayPace::Recorded { speed } if !(speed.is_finite() && speed > 0.0) => Err(
            SourceError::Config(format!("replay speed must be finite and > 0, got {speed}")),
        ),
        _ => Ok(()),
    }
}

impl Source for CandumpReplay {
    fn info(&self) -> SourceInfo {
        SourceInfo {
            name: self.name.clone(),
            actuator_streams: self.decoder.streams(),
            finger_streams: Vec::new(),
        }
    }

    /// Waits for the next frame that yields events, then also replays every
    /// line already due (a bus cycle's frames arrive together, as from a
    /// socket's receive queue), up to [`MAX_EVENTS_PER_CALL`].
    async fn next_events(&mut self, out: &mut Vec<SourceEvent>) -> Result<bool, SourceError> {
        let start_len = out.len();
        while out.len() == start_len {
            let Some(entry) = self.entries.get(self.next).cloned() else {
                return Ok(false);
            };
            self.next += 1;
            self.replay_entry(entry, out).await;
        }
        let now = Instant::now();
        while out.len() - start_len < MAX_EVENTS_PER_CALL && self.next_is_due(now) {
            let entry = self.entries[self.next].clone();
            self.next += 1;
            self.replay_entry(entry, out).await;
        }
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replay_rejects_a_non_positive_speed() {
        let decoder = CanDecoder::new("t", Default::default());
        for speed in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let r = CandumpReplay::from_bytes(
                "t",
                b"",
                decoder.clone(),
                ReplayPace::Recorded { speed },
            );
            assert!(matches!(r, Err(SourceError::Config(_))), "{speed}");
        }
    }
}
