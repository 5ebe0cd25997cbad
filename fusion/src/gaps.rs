//! Instants an output device could not fuse, from the sequence numbers of
//! the inputs it did fuse.
//!
//! Each output of a joint (a set), a finger (a sample) or a grasp (a row)
//! has one *reference* input: the joint's first actuator (every set holds
//! exactly one of its samples, used as it is: a picked set's, or the
//! instant of an interpolated one), the finger's own sample, the grasp's
//! first finger. Between two consecutive outputs, every sequence the
//! reference skipped is an instant that gave no output: an input of it was
//! lost, refused or too late (or the model refused it). The engine advances
//! the device's fused sequences past those instants
//! ([`crate::emitter::Emitter::skip`]), so that any gap a subscriber sees in
//! a fused key is outputs missing, and counts them per device
//! (`unfused.<device>` in health): a subscriber's gap minus the growth of
//! that counter is what it lost in transport.
//!
//! A sequence that goes back, or jumps by more than
//! [`MAX_COUNTED_GAP`] (its counter restarted, the same rule as `lost`), or
//! comes from another source than the previous reference, starts afresh
//! and counts nothing.

use std::collections::BTreeMap;

use softmesh_schema::{InputRef, SourceId};

use crate::assembly::MAX_COUNTED_GAP;

/// The reference inputs of one output device.
#[derive(Debug, Clone, Default)]
struct DeviceGaps {
    /// Source and sequence of the reference input of the last output.
    last: Option<(SourceId, u64)>,
    /// Instants left unfused so far.
    unfused: u64,
    /// Outputs plus instants left unfused: the device's instant count.
    instants: u64,
}

/// Reference-sequence tracking of every output device. See the module
/// documentation.
#[derive(Debug, Clone, Default)]
pub(crate) struct OutputGaps {
    /// Looked up by `&str`: tracking allocates no key after the first.
    devices: BTreeMap<String, DeviceGaps>,
}

/// How many instants lay between two references (0 when they cannot be
/// compared).
fn between(last: Option<&(SourceId, u64)>, reference: &InputRef) -> u64 {
    match last {
        Some((source, sequence)) if *source == reference.source => {
            match reference.sequence.checked_sub(*sequence) {
                Some(shift) if (1..=MAX_COUNTED_GAP).contains(&shift) => shift - 1,
                _ => 0,
            }
        }
        _ => 0,
    }
}

impl OutputGaps {
    /// `device` fused an output whose reference input is `reference`:
    /// returns the instants it left unfused since its previous output (and
    /// counts them).
    pub fn output(&mut self, device: &str, reference: &InputRef) -> u64 {
        if !self.devices.contains_key(device) {
            self.devices
                .insert(device.to_owned(), DeviceGaps::default());
        }
        let Some(gaps) = self.devices.get_mut(device) else {
            return 0;
        };
        let missing = between(gaps.last.as_ref(), reference);
        gaps.last = Some((reference.source.clone(), reference.sequence));
        gaps.unfused = gaps.unfused.saturating_add(missing);
        gaps.instants = gaps.instants.saturating_add(missing).saturating_add(1);
        missing
    }

    /// `device` could not make an output of the instant of `reference`
    /// (the model refused it): the instant counts as unfused, and the next
    /// output follows on from it.
    pub fn refused(&mut self, device: &str, reference: &InputRef) -> u64 {
        let missing = self.output(device, reference);
        if let Some(gaps) = self.devices.get_mut(device) {
            gaps.unfused = gaps.unfused.saturating_add(1);
        }
        missing + 1
    }

    /// Counts `n` unfused instants of `device` that need no reference (a
    /// chain's rounds).
    pub fn add_unfused(&mut self, device: &str, n: u64) {
        if n == 0 {
            return;
        }
        if !self.devices.contains_key(device) {
            self.devices
                .insert(device.to_owned(), DeviceGaps::default());
        }
        if let Some(gaps) = self.devices.get_mut(device) {
            gaps.unfused = gaps.unfused.saturating_add(n);
        }
    }

    /// The instant count of `device` so far: its outputs plus the instants
    /// it left unfused.
    pub fn instants(&self, device: &str) -> u64 {
        self.devices.get(device).map_or(0, |g| g.instants)
    }

    /// Every device that left instants unfused, with how many.
    pub fn unfused(&self) -> impl Iterator<Item = (&str, u64)> {
        self.devices
            .iter()
            .filter(|(_, g)| g.unfused > 0)
            .map(|(d, g)| (d.as_str(), g.unfused))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(source: &str, sequence: u64) -> InputRef {
        InputRef {
            source: SourceId::new(source).unwrap(),
            timestamp_ns: 0,
            sequence,
        }
    }

    #[test]
    fn skipped_reference_sequences_are_unfused_instants() {
        let mut gaps = OutputGaps::default();
        assert_eq!(gaps.output("j1", &input("edge", 10)), 0, "first output");
        assert_eq!(gaps.output("j1", &input("edge", 11)), 0);
        assert_eq!(gaps.output("j1", &input("edge", 14)), 2);
        assert_eq!(gaps.unfused().collect::<Vec<_>>(), vec![("j1", 2)]);
        assert_eq!(gaps.instants("j1"), 5);
    }

    #[test]
    fn restarts_other_sources_and_huge_jumps_count_nothing() {
        let mut gaps = OutputGaps::default();
        gaps.output("j1", &input("edge", 100));
        assert_eq!(gaps.output("j1", &input("edge", 3)), 0, "restarted");
        assert_eq!(gaps.output("j1", &input("other", 9)), 0, "other source");
        assert_eq!(gaps.output("j1", &input("other", 9)), 0, "repeated");
        let far = 9 + MAX_COUNTED_GAP + 1;
        assert_eq!(gaps.output("j1", &input("other", far)), 0, "jumped");
        assert_eq!(gaps.output("j1", &input("other", u64::MAX)), 0);
        assert_eq!(gaps.unfused().count(), 0);
    }

    #[test]
    fn a_refused_instant_is_unfused_and_the_next_follows_on() {
        let mut gaps = OutputGaps::default();
        gaps.output("g", &input("edge", 1));
        assert_eq!(gaps.refused("g", &input("edge", 3)), 2);
        assert_eq!(gaps.output("g", &input("edge", 4)), 0);
        assert_eq!(gaps.unfused().collect::<Vec<_>>(), vec![("g", 2)]);
    }
}
