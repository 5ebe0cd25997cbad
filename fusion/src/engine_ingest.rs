//! How a [`FusionEngine`] takes a sample: its stream found, its stamp
//! checked against its source's clock, its status, validity and
//! plausibility judged, then handed to its joint's aligner or its
//! gripper; and the lost tail of a stream its agent names.

use softmesh_schema::{ActuatorSample, InputRef, ResistanceSample, SampleStatus, Validate};

use super::{FusionEngine, Now, Route};
use crate::output::Ingest;
use crate::plausibility::pressure_flagged_alone;

impl FusionEngine {
    fn route(&mut self, device: &str, sensor: &str) -> Option<usize> {
        self.inputs += 1;
        let found = self.routes.get(device).and_then(|s| s.get(sensor)).copied();
        if found.is_none() {
            self.unknown_stream += 1;
        }
        found
    }

    /// Ingests one actuator sample of `<device>/<sensor>`, its stamp on the
    /// one time base of every source (tests, offline tools). Its `range_m`
    /// is the laser chord (range + offset, calibrated by the edge).
    pub fn ingest_actuator(
        &mut self,
        device: &str,
        sensor: &str,
        sample: &ActuatorSample,
    ) -> Ingest {
        self.admit_actuator(None, device, sensor, sample)
    }

    /// Ingests one actuator sample of `<device>/<sensor>` received at
    /// `received_ns` (the fusion host's clock): its stamp is checked
    /// against its source's clock first ([`crate::clock`]).
    pub fn ingest_actuator_received(
        &mut self,
        received_ns: u64,
        device: &str,
        sensor: &str,
        sample: &ActuatorSample,
    ) -> Ingest {
        self.admit_actuator(Some(received_ns), device, sensor, sample)
    }

    fn admit_actuator(
        &mut self,
        received_ns: Option<u64>,
        device: &str,
        sensor: &str,
        sample: &ActuatorSample,
    ) -> Ingest {
        let Some(stream) = self.route(device, sensor) else {
            return Ingest::UnknownStream;
        };
        let (route, state) = &mut self.streams[stream];
        let Route::Actuator { joint, index } = *route else {
            state.stats.bad += 1;
            return Ingest::Invalid(format!(
                "{device}/{sensor} is a finger stream, not an actuator"
            ));
        };
        if let Some(refused) = self.check_stamp(stream, &sample.stamp, received_ns) {
            return refused;
        }
        let (_, state) = &mut self.streams[stream];
        let pressure_flagged = pressure_flagged_alone(sample.status);
        let malformed = match sample.validate() {
            // A flagged pressure is not used, whatever its value.
            Err(e) if !(pressure_flagged && f64::from(sample.range_m).is_finite()) => {
                Some(e.to_string())
            }
            _ => None,
        };
        let implausible = self.config.plausible.actuator_fault(sample);
        let stamp = &sample.stamp;
        // A reading whose pressure alone is flagged still gives the pose.
        let status = if pressure_flagged {
            state.stats.pressure_flagged += 1;
            SampleStatus::VALID
        } else {
            sample.status
        };
        let verdict = state.admit(
            &stamp.source,
            stamp.sequence,
            stamp.timestamp_ns,
            status,
            malformed,
            implausible,
        );
        if verdict != Ingest::Accepted {
            return verdict;
        }
        state.record_good(stamp.timestamp_ns);
        self.saw_input(stream, stamp.timestamp_ns);
        let mut ready = std::mem::take(&mut self.ready_sets);
        self.joints[joint].accept_into(
            index,
            InputRef::from(stamp),
            (!pressure_flagged).then_some(f64::from(sample.pressure_pa)),
            f64::from(sample.range_m),
            &mut ready,
        );
        for set in 0..ready.len() {
            self.fuse_joint(joint, ready.get(set));
        }
        self.ready_sets = ready;
        Ingest::Accepted
    }

    /// Ingests one finger sample of `<gripper>/<finger>`, its stamp on the
    /// one time base of every source.
    pub fn ingest_resistance(
        &mut self,
        device: &str,
        sensor: &str,
        sample: &ResistanceSample,
    ) -> Ingest {
        self.admit_resistance(None, device, sensor, sample)
    }

    /// Ingests one finger sample of `<gripper>/<finger>` received at
    /// `received_ns`: its stamp is checked against its source's clock.
    pub fn ingest_resistance_received(
        &mut self,
        received_ns: u64,
        device: &str,
        sensor: &str,
        sample: &ResistanceSample,
    ) -> Ingest {
        self.admit_resistance(Some(received_ns), device, sensor, sample)
    }

    fn admit_resistance(
        &mut self,
        received_ns: Option<u64>,
        device: &str,
        sensor: &str,
        sample: &ResistanceSample,
    ) -> Ingest {
        let Some(stream) = self.route(device, sensor) else {
            return Ingest::UnknownStream;
        };
        let segments = self.calibration.finger.segment_count();
        let (route, state) = &mut self.streams[stream];
        let Route::Finger { gripper, side } = *route else {
            state.stats.bad += 1;
            return Ingest::Invalid(format!(
                "{device}/{sensor} is an actuator stream, not a finger"
            ));
        };
        if let Some(refused) = self.check_stamp(stream, &sample.stamp, received_ns) {
            return refused;
        }
        let (_, state) = &mut self.streams[stream];
        let malformed = match sample.validate() {
            Err(e) => Some(e.to_string()),
            Ok(()) if sample.resistances_ohm.len() != segments => Some(format!(
                "{} segment resistances, the calibration has {segments} segments",
                sample.resistances_ohm.len()
            )),
            Ok(()) => None,
        };
        let implausible = match malformed {
            Some(_) => None,
            None => {
                let cal = self.grippers[gripper].finger_calibration(side);
                self.config.plausible.finger_fault(sample, cal)
            }
        };
        let stamp = &sample.stamp;
        let verdict = state.admit(
            &stamp.source,
            stamp.sequence,
            stamp.timestamp_ns,
            sample.status,
            malformed,
            implausible,
        );
        if verdict != Ingest::Accepted {
            return verdict;
        }
        state.record_good(stamp.timestamp_ns);
        self.saw_input(stream, stamp.timestamp_ns);
        self.fuse_finger(gripper, side, sample);
        Ingest::Accepted
    }

    /// The agent of `<device>/<sensor>` says `last_sequence` was the last
    /// sample it published on it (its health report). If the stream has
    /// been silent for `stale_after` at `now_ns` (the fusion host's clock),
    /// the samples after the newest it took are counted lost: a stream
    /// that stops for good reveals no gap by a later sample. Returns how
    /// many were counted. Said earlier, it is kept and counted by the
    /// sweep once the stream falls silent (the agent may never report
    /// again).
    pub fn published_up_to(
        &mut self,
        now_ns: u64,
        device: &str,
        sensor: &str,
        last_sequence: u64,
    ) -> u64 {
        let Some(&stream) = self.routes.get(device).and_then(|s| s.get(sensor)) else {
            return 0;
        };
        let state = &mut self.streams[stream].1;
        let source_now = Now::Host(now_ns).on(&self.clocks, state.source);
        if state.stats.last_good_ns.is_none() {
            return 0;
        }
        state.announce_last(last_sequence);
        if !state.is_silent(source_now, self.config.stale_after_ns) {
            return 0;
        }
        state.count_announced_tail()
    }
}
