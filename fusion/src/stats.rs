//! Health counters of the engine, and the per-stream state behind them.

use softmesh_schema::{SampleStatus, SourceId, Stamp};

pub use crate::aging::StaleDevice;
use crate::assembly::{SequenceVerdict, StreamDedup};
use crate::clock::SourceIndex;
use crate::copies::CopyMemory;
use crate::output::Ingest;

/// Counters of one input stream (`<device>/<sensor>`).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct StreamStats {
    pub device: String,
    pub sensor: String,
    /// Samples accepted for fusion.
    pub good: u64,
    /// Samples refused: status bits set, non-finite or malformed.
    pub bad: u64,
    /// Samples seen before (same source and sequence).
    pub duplicates: u64,
    /// Samples older than their source's newest.
    pub out_of_order: u64,
    /// Of `bad`: finite values outside their physical range.
    pub implausible: u64,
    /// Of `good`: readings whose pressure alone the board flagged (fused
    /// for the pose, no wrench from their sets).
    pub pressure_flagged: u64,
    /// Stamped further behind the source's newest stamp than
    /// `stale_after`: refused, no clock moved.
    pub late: u64,
    /// Stamped further beyond the source's progress than
    /// `max_stamp_lead`: refused, no clock moved.
    pub ahead: u64,
    /// Of `good`, for an actuator stream: used in a fused set.
    pub fused: u64,
    /// Of `good`, for an actuator stream: dropped by the joint's aligner
    /// unused (pushed out of its depth, or left behind a later set).
    pub superseded: u64,
    /// Of `good`, for an actuator stream: stamped at or before the joint's
    /// last set on arrival, so never fused.
    pub behind_set: u64,
    /// Of `good`, for an actuator stream: waiting in the aligner now.
    /// `good = fused + superseded + behind_set + pending` for an actuator
    /// stream; a finger sample is fused as soon as it is good.
    pub pending: u64,
    /// Times the source's sequence counter restarted (accepted).
    pub restarts: u64,
    /// Samples that never arrived: sequences the stream skipped and that
    /// did not come late either (lost anywhere between the sensor board and
    /// this engine; the edge agent's `sequence_gap` faults count those lost
    /// on the bus, and the fusion process's `drop.shm_overflow` those
    /// overwritten in a full shared-memory buffer). Not counted across a
    /// restarted counter, nor for a sample arriving more than 64 sequences late.
    pub lost: u64,
    /// Timestamp of the newest good sample.
    pub last_good_ns: Option<u64>,
    /// No good sample for `stale_after`, as of the last poll.
    pub stale: bool,
}

/// Counters of fused outputs. The per-kind counts include Degraded
/// re-emissions (`degraded_repeats` says how many).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct FusedCounts {
    pub pose: u64,
    pub wrench: u64,
    pub shape: u64,
    pub contact: u64,
    pub grasp: u64,
    pub chain: u64,
    /// Outputs emitted with quality Degraded (including repeats).
    pub degraded: u64,
    /// Outputs emitted with quality Invalid (outside the workspace).
    pub invalid: u64,
    /// Re-emissions of a degraded device's last outputs.
    pub degraded_repeats: u64,
    /// Computations the model refused (nothing emitted).
    pub model_errors: u64,
    /// Joint sets fused without a wrench because a reading's pressure was
    /// flagged.
    pub wrench_without_pressure: u64,
    /// Finger readings that never met the other finger's reading of their
    /// row (it was lost or refused): no grasp for that row.
    pub grasp_unpaired: u64,
    /// Grasp classifications that failed (shape left empty).
    pub classify_errors: u64,
    /// Devices that went from fresh to stale or faulted.
    pub stale_transitions: u64,
    /// Outputs dropped because nobody polled.
    pub dropped: u64,
}

/// Everything the engine counts, for health reports.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct EngineStats {
    /// Samples offered to `ingest_*`.
    pub inputs: u64,
    /// Samples for a (device, sensor) that is not configured.
    pub unknown_stream: u64,
    /// Outputs handed out by `poll`.
    pub outputs: u64,
    pub streams: Vec<StreamStats>,
    pub fused: FusedCounts,
    /// Devices (joints, fingers, grasps, chains) stale or faulted as of
    /// the last poll.
    pub stale_devices: Vec<StaleDevice>,
    /// Output devices that left instants unfused (an input of them lost,
    /// refused or too late, or the model refused them), with how many so
    /// far: the fused sequences of the device skip them
    /// ([`crate::gaps`]). Devices with none are not listed.
    pub unfused: Vec<(String, u64)>,
}

/// One configured input stream: its duplicate filter and counters.
#[derive(Debug, Clone)]
pub(crate) struct StreamState {
    dedup: StreamDedup,
    copies: CopyMemory,
    pub stats: StreamStats,
    /// The newest sample had status bits set (or an implausible value):
    /// its stamp.
    pub faulted_since_ns: Option<u64>,
    /// The source of the newest sample that passed its clock's check.
    pub source: Option<SourceIndex>,
    /// The last sequence the stream's agent said it published, kept until
    /// the stream has been silent `stale_after` (then its tail is counted:
    /// an agent that stops for good sends no later report).
    announced_last: Option<u64>,
}

impl StreamState {
    pub fn new(device: &str, sensor: &str) -> Self {
        Self {
            dedup: StreamDedup::default(),
            copies: CopyMemory::default(),
            stats: StreamStats {
                device: device.to_owned(),
                sensor: sensor.to_owned(),
                ..StreamStats::default()
            },
            faulted_since_ns: None,
            source: None,
            announced_last: None,
        }
    }

    /// Whether the sample, received at `received_ns`, is a copy of one
    /// this stream took before ([`crate::copies`]); counted as a duplicate.
    /// Checked before the stamp meets its source's clock, so that copies
    /// arriving late never vote for re-basing it.
    pub fn refuse_copy(&mut self, stamp: &Stamp, received_ns: u64) -> bool {
        let copy = self
            .copies
            .is_copy(stamp.sequence, stamp.timestamp_ns, received_ns);
        if copy {
            self.stats.duplicates += 1;
        }
        copy
    }

    /// Remembers a sample that passed its source's clock, to know its copy.
    pub fn remember(&mut self, stamp: &Stamp, received_ns: u64) {
        self.copies
            .remember(stamp.sequence, stamp.timestamp_ns, received_ns);
    }

    /// The source's clock was re-based: its sequences start afresh unless
    /// they go on from where they were (then gaps across it still count).
    pub fn forget_sequences(&mut self) {
        self.dedup.rebase();
    }

    /// A sample refused for its stamp (too late, too far ahead) still
    /// arrived: its sequence is not lost.
    pub fn note_refused(&mut self, stamp: &Stamp) {
        self.dedup.fill_gap(&stamp.source, stamp.sequence);
    }

    /// The stream's agent says `last` was the last sequence it published:
    /// those after the newest seen are lost if the stream has been silent
    /// since ([`crate::assembly::SequenceWindow::published_up_to`]).
    pub fn published_up_to(&mut self, last: u64) -> u64 {
        self.announced_last = None;
        self.dedup.published_up_to(last)
    }

    /// Keeps `last`, the newest report's, for
    /// [`StreamState::count_announced_tail`].
    pub fn announce_last(&mut self, last: u64) {
        self.announced_last = Some(last);
    }

    /// Once the stream is silent: counts the tail after the last sequence
    /// announced ([`StreamState::published_up_to`]), once.
    pub fn count_announced_tail(&mut self) -> u64 {
        match self.announced_last {
            Some(last) => self.published_up_to(last),
            None => 0,
        }
    }

    /// Samples that never arrived so far ([`StreamStats::lost`]).
    pub fn lost(&self) -> u64 {
        self.dedup.missing()
    }

    /// Duplicate and order check, then status, validity and plausibility;
    /// `Accepted` means the caller may fuse the sample. A sample with
    /// status bits or an implausible value marks the stream faulted.
    pub fn admit(
        &mut self,
        source: &SourceId,
        sequence: u64,
        timestamp_ns: u64,
        status: SampleStatus,
        malformed: Option<String>,
        implausible: Option<String>,
    ) -> Ingest {
        match self.dedup.observe(source, sequence, timestamp_ns) {
            SequenceVerdict::Duplicate => {
                self.stats.duplicates += 1;
                return Ingest::Duplicate;
            }
            SequenceVerdict::OutOfOrder => {
                self.stats.out_of_order += 1;
                return Ingest::OutOfOrder;
            }
            SequenceVerdict::Restarted => self.stats.restarts += 1,
            SequenceVerdict::Fresh => {}
        }
        if !status.is_valid() {
            self.stats.bad += 1;
            self.faulted_since_ns = Some(timestamp_ns);
            return Ingest::Invalid(format!("status flags {status}"));
        }
        if let Some(reason) = malformed {
            self.stats.bad += 1;
            return Ingest::Invalid(reason);
        }
        if let Some(reason) = implausible {
            self.stats.bad += 1;
            self.stats.implausible += 1;
            self.faulted_since_ns = Some(timestamp_ns);
            return Ingest::Invalid(reason);
        }
        Ingest::Accepted
    }

    /// Records a good sample at `timestamp_ns`.
    pub fn record_good(&mut self, timestamp_ns: u64) {
        self.stats.good += 1;
        self.faulted_since_ns = None;
        self.stats.last_good_ns = Some(
            self.stats
                .last_good_ns
                .map_or(timestamp_ns, |t| t.max(timestamp_ns)),
        );
    }

    /// Whether the stream was faulted at `instant_ns`: its newest sample is
    /// flagged and stamped no later (a flag on a later reading does not
    /// taint a set of earlier ones).
    pub fn faulted_at(&self, instant_ns: u64) -> bool {
        self.faulted_since_ns.is_some_and(|t| t <= instant_ns)
    }

    /// Whether the newest sample was flagged.
    pub fn is_faulted(&self) -> bool {
        self.faulted_since_ns.is_some()
    }

    /// Whether no good sample arrived within `stale_after_ns` of `now_ns`.
    pub fn is_silent(&self, now_ns: u64, stale_after_ns: u64) -> bool {
        self.stats
            .last_good_ns
            .is_none_or(|t| now_ns.saturating_sub(t) > stale_after_ns)
    }
}
