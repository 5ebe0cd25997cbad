//! How every output device ages: one rule set for joints, fingers, grasps
//! and chains alike.
//!
//! A device is fresh while its newest fresh output was fused from inputs no
//! older than `stale_after` (before its first output: while its first input
//! is that recent), and while none of its input streams is faulted. A
//! degraded device re-emits its last fresh outputs, marked Degraded, with
//! their stamps unchanged (so their age is the true age of the data), at
//! most every `degraded_repeat` and only when nothing else was handed out
//! for it in that time: a device that still fuses (faulted streams, inputs
//! from a lagging clock) is never repeated between its own outputs.

use softmesh_schema::Quality;

use crate::clock::SourceIndex;
use crate::output::FusedMessage;

/// Why a device is degraded, as of the last poll.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StaleDevice {
    /// The output device (`j1`, `gripper.finger_a`, `gripper`, `arm`).
    pub device: String,
    /// Input sensors with no good sample for `stale_after` (empty when
    /// every stream is alive but no output was fused from them, e.g.
    /// samples that never align within the skew).
    pub silent_sensors: Vec<String>,
    /// Input sensors whose newest sample had status bits set.
    pub faulted_sensors: Vec<String>,
}

/// What one poll decided for a device.
#[derive(Debug, Default)]
pub(crate) struct AgingVerdict {
    /// The device went from fresh to degraded in this poll.
    pub entered_degraded: bool,
    /// Degraded copies of its last fresh outputs to hand out now.
    pub repeats: Vec<FusedMessage>,
}

/// The ageing state of one output device. See the module documentation.
#[derive(Debug, Clone)]
pub(crate) struct DeviceAging {
    pub device: String,
    /// Stream indices (into the engine's streams) that feed the device.
    pub streams: Vec<usize>,
    /// Newest input timestamp behind the last fresh output; before the
    /// first output, the first input's.
    reference_ns: Option<u64>,
    /// The last fresh output of each kind the device emits.
    last: Vec<FusedMessage>,
    degraded: bool,
    /// Poll time at which the device last had an output handed out.
    last_output_poll_ns: Option<u64>,
    /// A fresh output was recorded since the last poll.
    fresh_since_poll: bool,
    /// The source of its newest input: the device ages on that source's
    /// time base.
    pub source: Option<SourceIndex>,
}

impl DeviceAging {
    pub fn new(device: &str, streams: Vec<usize>) -> Self {
        Self {
            device: device.to_owned(),
            streams,
            reference_ns: None,
            last: Vec::new(),
            degraded: false,
            last_output_poll_ns: None,
            fresh_since_poll: false,
            source: None,
        }
    }

    /// Its source's clock was re-based (stamps start afresh, possibly
    /// earlier): the device ages from its next input.
    pub fn rebase(&mut self) {
        self.reference_ns = None;
    }

    /// A good input sample stamped `timestamp_ns` reached the device: the
    /// device's age counts from its first input until it has an output.
    pub fn saw_input(&mut self, timestamp_ns: u64, source: Option<SourceIndex>) {
        self.reference_ns.get_or_insert(timestamp_ns);
        if source.is_some() {
            self.source = source;
        }
    }

    /// A fresh output was emitted (as emitted: sequence and source set).
    pub fn record_fresh(&mut self, message: &FusedMessage) {
        let t = message.stamp().timestamp_ns;
        self.reference_ns = Some(self.reference_ns.map_or(t, |r| r.max(t)));
        let kind = message.kind();
        match self.last.iter_mut().find(|m| m.kind() == kind) {
            // In place: a joint's pose and wrench reuse the slot's vectors.
            Some(slot) => slot.assign(message),
            None => self.last.push(message.clone()),
        }
        self.fresh_since_poll = true;
    }

    /// Applies the time `now_ns`. `faulted`: some input stream of the
    /// device currently has status bits.
    pub fn poll(
        &mut self,
        now_ns: u64,
        stale_after_ns: u64,
        repeat_ns: u64,
        faulted: bool,
    ) -> AgingVerdict {
        if std::mem::take(&mut self.fresh_since_poll) {
            self.last_output_poll_ns = Some(now_ns);
        }
        let degraded = self.is_stale(now_ns, stale_after_ns) || faulted;
        let entered_degraded = degraded && !self.degraded;
        self.degraded = degraded;
        let due = self
            .last_output_poll_ns
            .is_none_or(|t| now_ns.saturating_sub(t) >= repeat_ns);
        let repeats = if degraded && due && !self.last.is_empty() {
            self.last_output_poll_ns = Some(now_ns);
            self.last.iter().cloned().map(degraded_copy).collect()
        } else {
            Vec::new()
        };
        AgingVerdict {
            entered_degraded,
            repeats,
        }
    }

    /// No fresh output (or first input) within `stale_after_ns` of `now_ns`.
    pub fn is_stale(&self, now_ns: u64, stale_after_ns: u64) -> bool {
        self.reference_ns
            .is_some_and(|t| now_ns.saturating_sub(t) > stale_after_ns)
    }

    /// Degraded as of the last poll.
    pub fn is_degraded(&self) -> bool {
        self.degraded
    }
}

/// Ok becomes Degraded; Invalid stays Invalid.
fn degraded_copy(mut message: FusedMessage) -> FusedMessage {
    if message.quality() == Quality::Ok {
        message.set_quality(Quality::Degraded);
    }
    message
}

#[cfg(test)]
mod tests {
    use super::*;
    use softmesh_schema::{ContactState, SourceId, Stamp};

    const MS: u64 = 1_000_000;

    fn contact(t_ns: u64) -> FusedMessage {
        FusedMessage::Contact(ContactState {
            calibration: softmesh_schema::CalibrationId::NONE,
            stamp: Stamp {
                source: SourceId::new("fusion").unwrap(),
                timestamp_ns: t_ns,
                sequence: 1,
            },
            inputs: vec![],
            quality: Quality::Ok,
            segments_held_back: vec![false; 3],
            delta_curvature_per_m: vec![0.0; 3],
            contact_segment: None,
            contact_position_m: None,
        })
    }

    #[test]
    fn a_device_without_outputs_ages_from_its_first_input_and_repeats_nothing() {
        let mut a = DeviceAging::new("d", vec![0]);
        assert!(!a.is_stale(u64::MAX, 0), "no input: no age");
        a.saw_input(1_000 * MS, None);
        let v = a.poll(1_400 * MS, 300 * MS, 100 * MS, false);
        assert!(v.entered_degraded && v.repeats.is_empty());
    }

    #[test]
    fn repeats_keep_their_period_and_their_stamp_and_stop_when_fresh() {
        let mut a = DeviceAging::new("d", vec![0]);
        a.record_fresh(&contact(1_000 * MS));
        assert!(a
            .poll(1_000 * MS, 300 * MS, 100 * MS, false)
            .repeats
            .is_empty());
        let mut at = Vec::new();
        for ms in (1_290..1_700).step_by(3) {
            let v = a.poll(ms * MS, 300 * MS, 100 * MS, false);
            for r in &v.repeats {
                assert_eq!(r.quality(), Quality::Degraded);
                assert_eq!(r.stamp().timestamp_ns, 1_000 * MS, "the true age");
                at.push(ms);
            }
        }
        assert_eq!(at[0], 1_302, "first poll past 300 ms");
        assert!(at.windows(2).all(|w| w[1] - w[0] >= 100), "{at:?}");
        a.record_fresh(&contact(1_700 * MS));
        let v = a.poll(1_700 * MS, 300 * MS, 100 * MS, false);
        assert!(v.repeats.is_empty() && !a.is_degraded());
    }

    #[test]
    fn a_device_that_still_fuses_is_not_repeated_between_its_outputs() {
        // Inputs 0.5 s behind the poll clock: stale by stamp, yet fusing at
        // 100 Hz. Its own outputs keep coming; no repeat squeezes in.
        let mut a = DeviceAging::new("d", vec![0]);
        let mut repeats = 0;
        for k in 0..100u64 {
            let now = 2_000 * MS + k * 10 * MS;
            a.record_fresh(&contact(now - 500 * MS));
            repeats += a.poll(now, 300 * MS, 100 * MS, false).repeats.len();
        }
        assert!(a.is_degraded());
        assert_eq!(repeats, 0);
    }

    #[test]
    fn a_faulted_stream_degrades_a_fresh_device() {
        let mut a = DeviceAging::new("d", vec![0]);
        a.record_fresh(&contact(1_000 * MS));
        let v = a.poll(1_000 * MS, 300 * MS, 100 * MS, true);
        assert!(v.entered_degraded);
        assert!(v.repeats.is_empty(), "it just had an output");
        let v = a.poll(1_100 * MS, 300 * MS, 100 * MS, true);
        assert_eq!(v.repeats.len(), 1);
        assert!(!v.entered_degraded, "entered once");
    }
}
