//! What calibration reads from recordings: raw finger and actuator samples
//! and the truth (reference) streams, by device, in stamp order.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use softmesh_schema::{ActuatorSample, AnyMessage, FusedKind, KeyExpr, ParsedKey, SampleStatus};

use crate::record::read_recording_file;
use crate::ToolError;

/// A truth sample is matched to a raw sample at most this far apart [ns].
pub const MATCH_TOLERANCE_NS: u64 = 20_000_000;

/// Values in stamp order with nearest-in-time look-up.
#[derive(Debug, Clone)]
pub struct TimeSeries<T> {
    points: Vec<(u64, T)>,
}

impl<T> Default for TimeSeries<T> {
    fn default() -> Self {
        Self { points: Vec::new() }
    }
}

impl<T> TimeSeries<T> {
    pub(crate) fn push(&mut self, t_ns: u64, value: T) {
        self.points.push((t_ns, value));
    }

    fn sort(&mut self) {
        self.points.sort_by_key(|(t, _)| *t);
    }

    /// Every point, in stamp order.
    pub fn points(&self) -> &[(u64, T)] {
        &self.points
    }

    /// The value stamped nearest `t_ns`, if within [`MATCH_TOLERANCE_NS`].
    pub fn near(&self, t_ns: u64) -> Option<&T> {
        let after = self.points.partition_point(|(t, _)| *t < t_ns);
        [after.checked_sub(1), Some(after)]
            .into_iter()
            .flatten()
            .filter_map(|i| self.points.get(i))
            .filter(|(t, _)| t.abs_diff(t_ns) <= MATCH_TOLERANCE_NS)
            .min_by_key(|(t, _)| t.abs_diff(t_ns))
            .map(|(_, v)| v)
    }
}

/// One valid reading of a finger.
#[derive(Debug, Clone, PartialEq)]
pub struct FingerReading {
    pub pressure_pa: f64,
    /// Base to tip [Ω].
    pub resistances_ohm: Vec<f64>,
}

/// One reading of an actuator; a reading flagged unusable is `None`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorReading {
    pub pressure_pa: Option<f64>,
    /// Laser chord as published (range + the edge's offset) [m].
    pub range_m: Option<f64>,
}

/// The truth of one joint: its bend β and actuator arc lengths.
#[derive(Debug, Clone, PartialEq)]
pub struct TruthJoint {
    pub bend_rad: f64,
    pub arc_lengths_m: Vec<f64>,
}

/// A finger's raw stream: `softmesh/<site>/raw/<device>/<sensor>`.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct FingerId {
    /// The gripper device.
    pub device: String,
    /// The finger's sensor name (`[[finger.sensor]] name`).
    pub sensor: String,
}

impl FingerId {
    /// The device its fused and truth shapes are published under.
    pub fn shape_device(&self) -> String {
        format!("{}.{}", self.device, self.sensor)
    }
}

/// Everything calibration uses from the recordings.
#[derive(Debug, Default)]
pub struct CalibrationData {
    pub fingers: BTreeMap<FingerId, TimeSeries<FingerReading>>,
    /// By (joint device, 0-based actuator index from sensor `a<i>`).
    pub actuators: BTreeMap<(String, usize), TimeSeries<ActuatorReading>>,
    /// Contact per segment, by finger shape device (`<gripper>.<finger>`).
    pub truth_shapes: BTreeMap<String, TimeSeries<Vec<bool>>>,
    /// Any finger in contact, by gripper device.
    pub truth_grasps: BTreeMap<String, TimeSeries<bool>>,
    pub truth_joints: BTreeMap<String, TimeSeries<TruthJoint>>,
    /// Axial force F_z [N], by joint device.
    pub truth_forces: BTreeMap<String, TimeSeries<f64>>,
    /// Messages read, over every recording.
    pub messages: usize,
}

impl CalibrationData {
    /// Reads and merges `paths`.
    pub fn load(paths: &[PathBuf]) -> Result<Self, ToolError> {
        let mut data = Self::default();
        for path in paths {
            data.add_recording(path)?;
        }
        data.sort();
        Ok(data)
    }

    fn add_recording(&mut self, path: &Path) -> Result<(), ToolError> {
        let readout = read_recording_file(path).map_err(|e| ToolError::File {
            path: path.to_owned(),
            detail: e.to_string(),
        })?;
        for recorded in readout.messages {
            self.messages += 1;
            if let Ok(key) = KeyExpr::parse(&recorded.topic) {
                self.add(key, recorded.message);
            }
        }
        Ok(())
    }

    /// Files one message under its stream, if calibration uses it.
    fn add(&mut self, key: ParsedKey, message: AnyMessage) {
        let t = message.stamp().timestamp_ns;
        match (key, message) {
            (ParsedKey::Raw { device, sensor, .. }, AnyMessage::ResistanceSample(s))
                if s.status.is_valid() =>
            {
                let reading = FingerReading {
                    pressure_pa: f64::from(s.pressure_pa),
                    resistances_ohm: s.resistances_ohm.iter().map(|&r| f64::from(r)).collect(),
                };
                let id = FingerId { device, sensor };
                self.fingers.entry(id).or_default().push(t, reading);
            }
            (ParsedKey::Raw { device, sensor, .. }, AnyMessage::ActuatorSample(s)) => {
                self.add_actuator(device, &sensor, &s);
            }
            // A batching agent's cycle: each entry is the sample of its sensor.
            (ParsedKey::RawCycle { device, .. }, AnyMessage::ActuatorCycle(cycle)) => {
                for entry in &cycle.samples {
                    self.add_actuator(device.clone(), &entry.sensor, &entry.sample);
                }
            }
            (ParsedKey::Truth { device, what, .. }, message) => {
                self.add_truth(device, &what, message, t)
            }
            _ => {}
        }
    }

    /// Files one actuator sample of `<device>/<sensor>` at its own stamp.
    pub(crate) fn add_actuator(&mut self, device: String, sensor: &str, s: &ActuatorSample) {
        let Some(index) = actuator_index(sensor) else {
            return;
        };
        let usable =
            |bad| !s.status.contains(bad) && !s.status.contains(SampleStatus::SENSOR_FAULT);
        let reading = ActuatorReading {
            pressure_pa: usable(SampleStatus::INVALID_PRESSURE).then_some(f64::from(s.pressure_pa)),
            range_m: usable(SampleStatus::INVALID_RANGE).then_some(f64::from(s.range_m)),
        };
        self.actuators
            .entry((device, index))
            .or_default()
            .push(s.stamp.timestamp_ns, reading);
    }

    fn add_truth(&mut self, device: String, what: &str, message: AnyMessage, t: u64) {
        let is = |kind: FusedKind| what == kind.as_str();
        match message {
            AnyMessage::FingerShape(s) if is(FusedKind::Shape) => {
                let contact = s.segments.iter().map(|seg| seg.held_back).collect();
                self.truth_shapes
                    .entry(device)
                    .or_default()
                    .push(t, contact);
            }
            AnyMessage::GraspState(g) if is(FusedKind::Grasp) => {
                let any = g.contact || g.fingers_in_contact.iter().any(|&c| c);
                self.truth_grasps.entry(device).or_default().push(t, any);
            }
            AnyMessage::JointPose(p) if is(FusedKind::Pose) => {
                let joint = TruthJoint {
                    bend_rad: p.bend_rad,
                    arc_lengths_m: p.arc_lengths_m,
                };
                self.truth_joints.entry(device).or_default().push(t, joint);
            }
            AnyMessage::JointWrench(w) if is(FusedKind::Wrench) => {
                self.truth_forces
                    .entry(device)
                    .or_default()
                    .push(t, w.force_z_n);
            }
            _ => {}
        }
    }

    pub(crate) fn sort(&mut self) {
        self.fingers.values_mut().for_each(TimeSeries::sort);
        self.actuators.values_mut().for_each(TimeSeries::sort);
        self.truth_shapes.values_mut().for_each(TimeSeries::sort);
        self.truth_grasps.values_mut().for_each(TimeSeries::sort);
        self.truth_joints.values_mut().for_each(TimeSeries::sort);
        self.truth_forces.values_mut().for_each(TimeSeries::sort);
    }
}

/// 0-based actuator index of sensor `a<i>` (i ≥ 1).
fn actuator_index(sensor: &str) -> Option<usize> {
    let i: usize = sensor.strip_prefix('a')?.parse().ok()?;
    i.checked_sub(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn actuator_sensors_are_a1_upwards() {
        assert_eq!(actuator_index("a1"), Some(0));
        assert_eq!(actuator_index("a12"), Some(11));
        assert_eq!(actuator_index("a0"), None);
        assert_eq!(actuator_index("finger_a"), None);
    }

    #[test]
    fn a_cycle_is_filed_like_the_single_samples_of_its_entries() {
        use softmesh_schema::{keys, ActuatorCycle, CycleEntry, SourceId, Stamp};
        let sample = |sensor: &str, t_ns: u64| ActuatorSample {
            stamp: Stamp::new(SourceId::new(&format!("j1.{sensor}")).unwrap(), t_ns, 1),
            pressure_pa: 1_000.0,
            range_m: 0.05,
            status: SampleStatus::INVALID_RANGE,
        };
        let cycle = ActuatorCycle {
            samples: vec![
                CycleEntry {
                    sensor: "a2".into(),
                    sample: sample("a2", 7),
                },
                CycleEntry {
                    sensor: "a1".into(),
                    sample: sample("a1", 9),
                },
            ],
        };
        let key = KeyExpr::parse(keys::raw_cycle("lab", "j1").unwrap().as_str()).unwrap();
        let mut data = CalibrationData::default();
        data.add(key, cycle.into());
        let reading = ActuatorReading {
            pressure_pa: Some(1_000.0),
            range_m: None,
        };
        assert_eq!(data.actuators[&("j1".into(), 1)].points(), [(7, reading)]);
        assert_eq!(data.actuators[&("j1".into(), 0)].points(), [(9, reading)]);
    }

    #[test]
    fn near_matches_within_the_tolerance_only() {
        let mut s = TimeSeries::default();
        for t in [0u64, 10_000_000, 100_000_000] {
            s.push(t, t);
        }
        assert_eq!(s.near(4_000_000), Some(&0));
        assert_eq!(s.near(6_000_000), Some(&10_000_000));
        assert_eq!(s.near(60_000_000), None);
        assert_eq!(s.near(121_000_000), None);
    }
}
