//! The simulated robot: a stand-in for the hardware that emits the same
//! wire data the boards would (OSPJ CAN frames, gripper CSV lines), decodes
//! it through the same path as real input, and publishes ground truth.
//!
//! The physics is its own — richer than the estimator's models (finger
//! elements with varying stiffness and real contact, joints with stiffness
//! spread, non-constant curvature, sensor lags and noise) — so estimation
//! error against truth is real. See [`scenario`] for what can be set and
//! [`presets`] for the built-in runs.
//!
//! Sans-I/O: [`SimRobot::step`] advances simulated time and never waits
//! or reads a clock (time 0 is [`SimOptions::start_ns`]); only
//! [`Scenario::from_file`](scenario::Scenario::from_file) reads a file.
//! Not here: running it in real time as a
//! [`Source`](softmesh_codec::source::Source) — wall-clock pacing is the
//! agent runtime's (`softmesh_edge::sim_source::SimSource`).
//!
//! ```
//! use softmesh_sim::{SimOptions, SimRobot};
//!
//! # fn run() -> Result<(), Box<dyn std::error::Error>> {
//! let mut robot = SimRobot::preset("demo", SimOptions::default())?;
//! let mut events = Vec::new();
//! while robot.step(&mut events)? {
//!     // publish `events`, show `robot.frames()` / `robot.lines()` ...
//!     events.clear();
//! #   break;
//! }
//! # Ok(()) }
//! # run().unwrap();
//! ```

pub mod contact;
pub mod finger;
pub mod gripper;
pub mod joint;
pub mod manipulator;
mod noise;
pub mod paper_scenario;
pub mod presets;
pub mod scenario;
pub mod truth;
mod validate;
pub mod wire;

#[cfg(test)]
mod tests;

use std::collections::HashMap;

use softmesh_schema::{FusedKind, SourceId, Stamp};

use softmesh_codec::source::{
    DeviceName, SensorName, SourceError, SourceEvent, SourceInfo, TruthEvent, TruthMessage,
};

use self::gripper::{Gripper, GripperSample, SegmentSensor};
use self::joint::{JointError, ACTUATORS};
use self::manipulator::{Manipulator, ManipulatorSample};
use self::scenario::{Scenario, ScenarioError};
use self::wire::WireError;
use softmesh_codec::can::{CanDecoder, CanFrame, CanMapping};
use softmesh_codec::serial::BoardLineDecoder;

/// Time one classic CAN board frame takes on a 1 Mb/s bus [ns].
const FRAME_SLOT_NS: u64 = 120_000;
/// Source id of every truth message.
const TRUTH_SOURCE: &str = "sim";

/// How to run a scenario.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SimOptions {
    /// Timestamp of simulated time 0 [ns since the Unix epoch].
    pub start_ns: u64,
}

/// Why the simulation cannot go on.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error("joint {device} at t = {t_s:.3} s: {source}")]
    Joint {
        device: String,
        t_s: f64,
        #[source]
        source: JointError,
    },
    #[error("simulated wire data does not decode: {0}")]
    Wire(#[from] WireError),
}

impl From<SimError> for SourceError {
    fn from(error: SimError) -> Self {
        SourceError::Config(error.to_string())
    }
}

/// The true values a calibration of the simulated hardware should find.
#[derive(Debug, Clone, PartialEq)]
pub struct TrueCalibration {
    /// Per joint: device and each actuator's laser mounting offset [m].
    pub joints: Vec<(DeviceName, [f64; ACTUATORS])>,
    /// Per finger: name and each segment's sensor, base to tip.
    pub fingers: Vec<(SensorName, Vec<SegmentSensor>)>,
}

/// The simulated robot, stepped through its scenario.
#[derive(Debug)]
pub struct SimRobot {
    scenario: Scenario,
    start_ns: u64,
    manipulator: Option<Manipulator>,
    gripper: Option<Gripper>,
    can_index: u64,
    serial_index: u64,
    board_seq: HashMap<u8, u8>,
    sequences: HashMap<String, u64>,
    lines_sent: u64,
    can_decoder: Option<CanDecoder>,
    line_decoder: Option<BoardLineDecoder>,
    frames: Vec<CanFrame>,
    lines: Vec<String>,
}

impl SimRobot {
    /// A robot running `scenario` (validated here).
    pub fn new(scenario: Scenario, options: SimOptions) -> Result<Self, SimError> {
        scenario.validate()?;
        let start_ns = options.start_ns;
        let manipulator = scenario
            .manipulator
            .as_ref()
            .map(|m| Manipulator::new(m, scenario.seed, scenario.run_seed()));
        let can_decoder = match (&manipulator, &scenario.manipulator) {
            (Some(m), Some(s)) => Some(wire::can_decoder(calibrated_mapping(m, s)?)),
            _ => None,
        };
        let line_decoder = scenario
            .gripper
            .as_ref()
            .map(wire::line_decoder)
            .transpose()?;
        Ok(Self {
            manipulator,
            gripper: scenario
                .gripper
                .as_ref()
                .map(|g| Gripper::new(g, scenario.seed, scenario.run_seed())),
            scenario,
            start_ns,
            can_index: 0,
            serial_index: 0,
            board_seq: HashMap::new(),
            sequences: HashMap::new(),
            lines_sent: 0,
            can_decoder,
            line_decoder,
            frames: Vec::new(),
            lines: Vec::new(),
        })
    }

    /// The CAN mapping the simulated edge decodes with (laser offsets
    /// calibrated to 0.1 mm), e.g. to configure a replay of [`Self::frames`].
    pub fn can_mapping(&self) -> Option<&CanMapping> {
        self.can_decoder.as_ref().map(CanDecoder::mapping)
    }

    /// A robot running the preset `name` (see [`presets`]).
    pub fn preset(name: &str, options: SimOptions) -> Result<Self, SimError> {
        Self::new(presets::preset(name)?, options)
    }

    /// The scenario it runs.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The simulated manipulator, if any.
    pub fn manipulator(&self) -> Option<&Manipulator> {
        self.manipulator.as_ref()
    }

    /// The simulated gripper, if any.
    pub fn gripper(&self) -> Option<&Gripper> {
        self.gripper.as_ref()
    }

    /// Timestamp of simulated time 0 [ns].
    pub fn start_ns(&self) -> u64 {
        self.start_ns
    }

    /// Moves simulated time 0 to `start_ns`: for a runner that learns when
    /// the robot really starts (its first step) only after making it.
    /// Stamps already produced keep theirs.
    pub fn set_start_ns(&mut self, start_ns: u64) {
        self.start_ns = start_ns;
    }

    /// CAN frames sent during the last step.
    pub fn frames(&self) -> &[CanFrame] {
        &self.frames
    }

    /// Serial lines sent during the last step (the header comes first, once).
    pub fn lines(&self) -> &[String] {
        &self.lines
    }

    /// The true per-device values (laser offsets, segment R0/γ/lead).
    pub fn true_calibration(&self) -> TrueCalibration {
        let joints = match (&self.manipulator, &self.scenario.manipulator) {
            (Some(m), Some(s)) => m
                .models()
                .zip(&s.joints)
                .map(|(model, js)| {
                    (
                        js.device.clone(),
                        model.actuators().map(|a| a.range_offset_m),
                    )
                })
                .collect(),
            _ => Vec::new(),
        };
        let fingers = match &self.gripper {
            Some(g) => (0..2)
                .map(|f| {
                    (
                        g.scenario().fingers[f].clone(),
                        g.segment_sensors(f).to_vec(),
                    )
                })
                .collect(),
            None => Vec::new(),
        };
        TrueCalibration { joints, fingers }
    }

    /// Simulated time of the next step [s], or `None` once the run is over.
    pub fn next_time_s(&self) -> Option<f64> {
        let next = self.next_can_s().min(self.next_serial_s());
        match self.scenario.duration_s {
            Some(duration) if next > duration + 1e-9 => None,
            _ => Some(next),
        }
    }

    fn next_can_s(&self) -> f64 {
        match self.manipulator {
            Some(_) => self.can_index as f64 / self.scenario.rates.can_hz,
            None => f64::INFINITY,
        }
    }

    fn next_serial_s(&self) -> f64 {
        match self.gripper {
            Some(_) => self.serial_index as f64 / self.scenario.rates.serial_hz,
            None => f64::INFINITY,
        }
    }

    /// Advances to the next sample time and appends what happened there;
    /// `Ok(false)` once the scenario's duration is over. Never waits.
    pub fn step(&mut self, out: &mut Vec<SourceEvent>) -> Result<bool, SimError> {
        self.frames.clear();
        self.lines.clear();
        let Some(t_s) = self.next_time_s() else {
            return Ok(false);
        };
        if (self.next_can_s() - t_s).abs() < 1e-12 {
            self.can_index += 1;
            self.step_manipulator(t_s, out)?;
        }
        if (self.next_serial_s() - t_s).abs() < 1e-12 {
            self.serial_index += 1;
            self.step_gripper(t_s, out)?;
        }
        Ok(true)
    }

    fn stamp_ns(&self, t_s: f64) -> u64 {
        self.start_ns + (t_s * 1e9).round() as u64
    }

    fn next_sequence(&mut self, stream: &str) -> u64 {
        let counter = self.sequences.entry(stream.to_owned()).or_insert(0);
        *counter += 1;
        *counter
    }

    /// A truth event of `kind` for `device`, with its own sequence.
    fn truth(
        &mut self,
        device: &str,
        kind: FusedKind,
        t_ns: u64,
        message_of: impl FnOnce(Stamp) -> TruthMessage,
    ) -> Result<SourceEvent, SimError> {
        let source = SourceId::new(TRUTH_SOURCE).map_err(WireError::from)?;
        let sequence = self.next_sequence(&format!("truth/{device}/{}", kind.as_str()));
        Ok(SourceEvent::Truth(TruthEvent {
            device: device.to_owned(),
            message: message_of(Stamp::new(source, t_ns, sequence)),
        }))
    }

    fn step_manipulator(&mut self, t_s: f64, out: &mut Vec<SourceEvent>) -> Result<(), SimError> {
        let Some(manipulator) = self.manipulator.as_mut() else {
            return Ok(());
        };
        let sample = manipulator.sample(t_s).map_err(|source| SimError::Joint {
            device: "manipulator".into(),
            t_s,
            source,
        })?;
        let t_ns = self.stamp_ns(t_s);
        self.emit_boards(&sample, t_ns, out);
        self.emit_joint_truth(&sample, t_ns, out)
    }

    /// Encodes every board's frame, then decodes it back into samples
    /// through the CAN decoder real frames go through.
    fn emit_boards(&mut self, sample: &ManipulatorSample, t_ns: u64, out: &mut Vec<SourceEvent>) {
        let Some(decoder) = self.can_decoder.as_mut() else {
            return;
        };
        let readings = sample.joints.iter().flat_map(|joint| joint.readings.iter());
        for (slot, reading) in (0u64..).zip(readings) {
            let seq = self.board_seq.entry(reading.node).or_insert(0);
            let frame = wire::board_frame(reading, *seq, t_ns + slot * FRAME_SLOT_NS);
            *seq = seq.wrapping_add(1);
            decoder.decode(&frame, None, out);
            self.frames.push(frame);
        }
    }

    fn emit_joint_truth(
        &mut self,
        sample: &ManipulatorSample,
        t_ns: u64,
        out: &mut Vec<SourceEvent>,
    ) -> Result<(), SimError> {
        for (joint, device) in sample.joints.iter().zip(self.joint_devices()) {
            let pose = self.truth(&device, FusedKind::Pose, t_ns, |s| {
                TruthMessage::Pose(truth::joint_pose(s, &joint.truth))
            })?;
            let wrench = self.truth(&device, FusedKind::Wrench, t_ns, |s| {
                TruthMessage::Wrench(truth::joint_wrench(s, &joint.truth))
            })?;
            out.extend([pose, wrench]);
        }
        let arm = self
            .scenario
            .manipulator
            .as_ref()
            .map_or_else(|| "arm".to_owned(), |m| m.device.clone());
        let chain = self.truth(&arm, FusedKind::Chain, t_ns, |s| {
            TruthMessage::Chain(truth::chain_pose(s, sample))
        })?;
        out.push(chain);
        Ok(())
    }

    fn joint_devices(&self) -> Vec<DeviceName> {
        self.scenario
            .manipulator
            .as_ref()
            .map(|m| m.joints.iter().map(|j| j.device.clone()).collect())
            .unwrap_or_default()
    }

    fn step_gripper(&mut self, t_s: f64, out: &mut Vec<SourceEvent>) -> Result<(), SimError> {
        let Some(gripper) = self.gripper.as_mut() else {
            return Ok(());
        };
        let sample = gripper.sample(t_s);
        let t_ns = self.stamp_ns(t_s);
        self.emit_line(&sample, t_ns, out);
        self.emit_gripper_truth(&sample, t_ns, out)
    }

    /// Writes the board's CSV line (after the header, once), then decodes
    /// it through the line decoder real boards go through.
    fn emit_line(&mut self, sample: &GripperSample, t_ns: u64, out: &mut Vec<SourceEvent>) {
        let (Some(decoder), Some(scenario)) = (self.line_decoder.as_mut(), &self.scenario.gripper)
        else {
            return;
        };
        if self.lines_sent == 0 {
            let header = wire::csv_header(scenario.finger.segments);
            decoder.feed(format!("{header}\n").as_bytes(), t_ns, out);
            self.lines.push(header);
        }
        let line = wire::csv_line(sample);
        decoder.feed(format!("{line}\n").as_bytes(), t_ns, out);
        self.lines.push(line);
        self.lines_sent += 1;
    }

    fn emit_gripper_truth(
        &mut self,
        sample: &GripperSample,
        t_ns: u64,
        out: &mut Vec<SourceEvent>,
    ) -> Result<(), SimError> {
        let Some(scenario) = self.scenario.gripper.clone() else {
            return Ok(());
        };
        for (f, finger) in scenario.fingers.iter().enumerate() {
            // Named like the fusion process's finger outputs: `<gripper>.<finger>`.
            let device = format!("{}.{finger}", scenario.device);
            let shape = self.truth(&device, FusedKind::Shape, t_ns, |s| {
                TruthMessage::Shape(truth::finger_shape(s, &sample.fingers[f]))
            })?;
            let contact = self.truth(&device, FusedKind::Contact, t_ns, |s| {
                TruthMessage::Contact(truth::contact_state(s, &sample.fingers[f]))
            })?;
            out.extend([shape, contact]);
        }
        let grasp = self.truth(&scenario.device, FusedKind::Grasp, t_ns, |s| {
            TruthMessage::Grasp(truth::grasp_state(s, sample))
        })?;
        out.push(grasp);
        Ok(())
    }

    /// What the robot produces, for the source that runs it.
    pub fn info(&self) -> SourceInfo {
        let mut actuator_streams: Vec<(DeviceName, SensorName)> = Vec::new();
        for device in self.joint_devices() {
            actuator_streams.extend((1..=ACTUATORS).map(|i| (device.clone(), format!("a{i}"))));
        }
        let finger_streams = match &self.scenario.gripper {
            Some(g) => g
                .fingers
                .iter()
                .map(|f| (g.device.clone(), f.clone()))
                .collect(),
            None => Vec::new(),
        };
        SourceInfo {
            name: format!("simulated robot (seed {})", self.scenario.seed),
            actuator_streams,
            finger_streams,
        }
    }
}

/// The mapping of a manipulator's boards with its true laser offsets.
fn calibrated_mapping(
    manipulator: &Manipulator,
    scenario: &scenario::ManipulatorScenario,
) -> Result<CanMapping, WireError> {
    let offsets: Vec<[f64; ACTUATORS]> = manipulator
        .models()
        .map(|model| model.actuators().map(|a| a.range_offset_m))
        .collect();
    wire::can_mapping(scenario, &offsets)
}
