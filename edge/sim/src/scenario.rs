//! What the simulated robot does: a scenario, read from TOML or taken from
//! a built-in preset (see [`super::presets`]).
//!
//! Every key is optional except where noted; a missing key takes the
//! default given in its documentation. Unknown keys are errors. Units are
//! SI unless the key name says otherwise (`_kpa`, `_mm`, `_mohm`).
//!
//! [`EXAMPLE_TOML`] shows every table:
//!
//! ```toml
//! seed = 7                 # every random draw derives from it
//! duration_s = 30.0        # absent: run forever
//!
//! [rates]
//! can_hz = 100.0           # each OSPJ board
//! serial_hz = 50.0         # the gripper board
//!
//! [manipulator]
//! device = "arm"           # truth device of the chain pose
//! plate_offset_m = 0.010   # rigid plate after each joint, along local z
//!
//! [[manipulator.joints]]
//! device = "j1"
//! first_node = 1           # CAN nodes first_node..first_node+3 = actuators a1..a4
//! actuators = [            # commanded pressure of each actuator
//!   { mean_kpa = 20.0, sines = [{ amplitude_kpa = 15.0, period_s = 8.0, phase_rad = 0.0 }] },
//!   { mean_kpa = 20.0 }, { mean_kpa = 20.0 }, { mean_kpa = 20.0 },
//! ]
//!
//! [[manipulator.loads]]    # an external load on one joint's top plate
//! joint = "j1"
//! start_s = 5.0
//! duration_s = 3.0
//! force_z_n = 5.0          # the wrench the joint balances (MODELS.md eq 21 sign)
//!
//! [gripper]
//! device = "gripper"
//! [[gripper.grasps]]
//! shape = "circle"         # circle | square | triangle
//! size_m = 0.056           # diameter or side
//! centre_m = [0.0, 0.085]  # object centre in the palm frame
//! ```

use serde::{Deserialize, Serialize};
use softmesh_schema::ShapeClass;

/// A small scenario touching every table (parsed by a test).
pub const EXAMPLE_TOML: &str = r#"seed = 7                 # every random draw derives from it
duration_s = 30.0        # absent: run forever

[rates]
can_hz = 100.0           # each OSPJ board
serial_hz = 50.0         # the gripper board

[manipulator]
device = "arm"           # truth device of the chain pose
plate_offset_m = 0.010   # rigid plate after each joint, along local z

[[manipulator.joints]]
device = "j1"
first_node = 1           # CAN nodes first_node..first_node+3 = actuators a1..a4
actuators = [            # commanded pressure of each actuator
  { mean_kpa = 20.0, sines = [{ amplitude_kpa = 15.0, period_s = 8.0, phase_rad = 0.0 }] },
  { mean_kpa = 20.0 }, { mean_kpa = 20.0 }, { mean_kpa = 20.0 },
]

[[manipulator.loads]]    # an external load on one joint's top plate
joint = "j1"
start_s = 5.0
duration_s = 3.0
force_z_n = 5.0          # the wrench the joint balances (MODELS.md eq 21 sign)

[gripper]
device = "gripper"
[[gripper.grasps]]
shape = "circle"         # circle | square | triangle
size_m = 0.056           # diameter or side
centre_m = [0.0, 0.085]  # object centre in the palm frame
"#;

/// Why a scenario is unusable.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The TOML does not parse or has unknown keys.
    #[error("scenario does not parse: {0}")]
    Parse(#[from] toml::de::Error),
    /// Reading the scenario file failed.
    #[error("reading scenario {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// No preset of that name.
    #[error("unknown scenario preset {0:?} (known: demo, joint, gripper, paper)")]
    UnknownPreset(String),
    /// A value is outside its valid range.
    #[error("scenario field {field}: {reason}")]
    Invalid { field: String, reason: String },
}

/// A whole simulation run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Seed of every random draw (manufacturing spread, noise, jitter). Default 1.
    #[serde(default = "defaults::seed")]
    pub seed: u64,
    /// Seed of this run's sensor noise and object jitter only, so the same
    /// robot (built from `seed`) can be run again with fresh noise. Default:
    /// `seed`.
    #[serde(default)]
    pub run_seed: Option<u64>,
    /// Simulated duration [s]; absent: run forever.
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// Board sample rates.
    #[serde(default)]
    pub rates: Rates,
    /// The stacked-joint manipulator; absent: none.
    #[serde(default)]
    pub manipulator: Option<ManipulatorScenario>,
    /// The two-finger gripper; absent: none.
    #[serde(default)]
    pub gripper: Option<GripperScenario>,
}

/// Board sample rates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rates {
    /// Frames per second of each OSPJ actuator board [Hz]. Default 100.
    #[serde(default = "defaults::can_hz")]
    pub can_hz: f64,
    /// Lines per second of the gripper's serial board [Hz]. Default 50.
    #[serde(default = "defaults::serial_hz")]
    pub serial_hz: f64,
}

impl Default for Rates {
    fn default() -> Self {
        Self {
            can_hz: defaults::can_hz(),
            serial_hz: defaults::serial_hz(),
        }
    }
}

/// A manipulator of stacked OSPJ joints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManipulatorScenario {
    /// Truth device name of the chain pose. Default `arm`.
    #[serde(default = "defaults::arm_device")]
    pub device: String,
    /// Rigid plate after each joint, along the joint's top-plate z [m]: from
    /// its top plate (`ChainPose.joints[i]`) to the next joint's base; after
    /// the last joint, to the tip (`ChainPose.tip`). Default 0.010.
    #[serde(default = "defaults::plate_offset_m")]
    pub plate_offset_m: f64,
    /// Joints, base to tip (required, 1..=9).
    pub joints: Vec<JointScenario>,
    /// External loads; overlapping loads on one joint add.
    #[serde(default)]
    pub loads: Vec<LoadEvent>,
    /// Sensor models of every actuator board.
    #[serde(default)]
    pub sensors: JointSensors,
}

/// One OSPJ joint of four origami actuators.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointScenario {
    /// Device name (`j1`, ...); its actuators are sensors `a1`..`a4` (required).
    pub device: String,
    /// CAN node of actuator a1; a2..a4 follow (required, 1..=33).
    pub first_node: u8,
    /// Actuator pitch-circle diameter d_s [m]. Default √2 · 41 mm.
    #[serde(default = "defaults::pitch_diameter_m")]
    pub pitch_diameter_m: f64,
    /// Actuator rest length l0 [m]. Default 0.050.
    #[serde(default = "defaults::rest_length_m")]
    pub rest_length_m: f64,
    /// Relative spread of each actuator's true stiffness around the nominal
    /// polynomial (uniform ±). Default 0.10.
    #[serde(default = "defaults::stiffness_spread")]
    pub stiffness_spread: f64,
    /// How far the joint's curvature departs from constant along its
    /// height (0: constant curvature). Default 0.2.
    #[serde(default = "defaults::bend_nonuniformity")]
    pub bend_nonuniformity: f64,
    /// Mean laser mounting offset (chord = range + offset) [mm]. Default 4.
    #[serde(default = "defaults::range_offset_mm")]
    pub range_offset_mm: f64,
    /// Spread of the mounting offset between actuators (uniform ±) [mm]. Default 1.
    #[serde(default = "defaults::range_offset_spread_mm")]
    pub range_offset_spread_mm: f64,
    /// Commanded pressure program of each actuator, a1..a4 (required, 4 entries).
    pub actuators: Vec<PressureProgram>,
}

/// A commanded pressure: a mean plus sinusoids, clamped to a range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PressureProgram {
    /// Mean pressure [kPa]. Default 0.
    #[serde(default)]
    pub mean_kpa: f64,
    /// Sinusoids added to the mean.
    #[serde(default)]
    pub sines: Vec<Sine>,
    /// Lower clamp [kPa]. Default 0.
    #[serde(default)]
    pub min_kpa: f64,
    /// Upper clamp [kPa]. Default 40.
    #[serde(default = "defaults::max_kpa")]
    pub max_kpa: f64,
}

/// One sinusoid `amplitude · sin(2π t / period + phase)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sine {
    /// Amplitude [kPa] (required).
    pub amplitude_kpa: f64,
    /// Period [s] (required, > 0).
    pub period_s: f64,
    /// Phase [rad]. Default 0.
    #[serde(default)]
    pub phase_rad: f64,
}

/// An external load on one joint's top plate: ramps up, holds, ramps down.
///
/// The wrench is the one the joint balances, with MODELS.md eq 21's sign:
/// a weight of 5 N resting on the plate is `force_z_n = 5`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadEvent {
    /// Device name of the loaded joint (required).
    pub joint: String,
    /// Start of the up-ramp [s] (required).
    pub start_s: f64,
    /// Time at full load [s] (required).
    pub duration_s: f64,
    /// Length of each ramp [s]. Default 0.5.
    #[serde(default = "defaults::ramp_s")]
    pub ramp_s: f64,
    /// Axial force F_z [N]. Default 0.
    #[serde(default)]
    pub force_z_n: f64,
    /// Torque about the base x axis T_x [N·m]. Default 0.
    #[serde(default)]
    pub torque_x_nm: f64,
    /// Torque about the base y axis T_y [N·m]. Default 0.
    #[serde(default)]
    pub torque_y_nm: f64,
    /// Repeat the load with this period [s] (≥ its length); absent: once.
    #[serde(default)]
    pub every_s: Option<f64>,
}

/// Sensor models of the OSPJ boards (FXPS7550 pressure, VL6180X range).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointSensors {
    /// Valve loop: commanded → chamber pressure time constant [s]. Default 0.08.
    #[serde(default = "defaults::joint_valve_lag_s")]
    pub valve_lag_s: f64,
    /// Pressure reading lag behind the chamber pressure [s]. Default 0.45.
    #[serde(default = "defaults::pressure_lag_s")]
    pub pressure_lag_s: f64,
    /// Pressure noise σ [kPa]. Default 0.15.
    #[serde(default = "defaults::joint_pressure_noise_kpa")]
    pub pressure_noise_kpa: f64,
    /// Range reading lag [s]. Default 0.02.
    #[serde(default = "defaults::range_lag_s")]
    pub range_lag_s: f64,
    /// Range noise σ [mm]. Default 0.5.
    #[serde(default = "defaults::range_noise_mm")]
    pub range_noise_mm: f64,
    /// Range resolution [mm]. Default 1 (the VL6180X's).
    #[serde(default = "defaults::range_resolution_mm")]
    pub range_resolution_mm: f64,
    /// Laser beam misalignment from the base normal (uniform ±) [rad]. Default 0.01.
    #[serde(default = "defaults::beam_tilt_rad")]
    pub beam_tilt_rad: f64,
}

impl Default for JointSensors {
    fn default() -> Self {
        Self {
            valve_lag_s: defaults::joint_valve_lag_s(),
            pressure_lag_s: defaults::pressure_lag_s(),
            pressure_noise_kpa: defaults::joint_pressure_noise_kpa(),
            range_lag_s: defaults::range_lag_s(),
            range_noise_mm: defaults::range_noise_mm(),
            range_resolution_mm: defaults::range_resolution_mm(),
            beam_tilt_rad: defaults::beam_tilt_rad(),
        }
    }
}

/// A two-finger PneuNet gripper with three strain sensors per finger.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GripperScenario {
    /// Device of the raw streams and of the grasp truth. Default `gripper`.
    #[serde(default = "defaults::gripper_device")]
    pub device: String,
    /// Sensor names of the two fingers' raw streams. Default `finger_a`,
    /// `finger_b`; their shape truth is published as `<device>.<finger>`
    /// (`gripper.finger_a`), the fusion process's finger device names.
    #[serde(default = "defaults::finger_names")]
    pub fingers: [String; 2],
    /// Distance q between the two finger bases [m]. Default 0.070.
    #[serde(default = "defaults::finger_spacing_m")]
    pub finger_spacing_m: f64,
    /// Outward tilt of each finger base [rad]. Default 0.
    #[serde(default)]
    pub inclination_rad: f64,
    /// Distance from the centreline to the surface that touches the object,
    /// toward the bending side [m]. Default 0 (thin-finger contact, matching
    /// the calibration's `pad_thickness_m = 0`).
    #[serde(default)]
    pub contact_offset_m: f64,
    /// Finger build.
    #[serde(default)]
    pub finger: FingerBuild,
    /// Sensor and board models.
    #[serde(default)]
    pub sensors: GripperSensors,
    /// Grasps, run one after another (required, ≥ 1).
    pub grasps: Vec<GraspScenario>,
    /// Start over after the last grasp. Default true.
    #[serde(default = "defaults::yes")]
    pub repeat: bool,
}

/// How each finger is built (the true values the calibration should find).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FingerBuild {
    /// Finger length L [m]. Default 0.100.
    #[serde(default = "defaults::finger_length_m")]
    pub length_m: f64,
    /// Elements along the finger. Default 60 (a multiple of `segments`).
    #[serde(default = "defaults::elements")]
    pub elements: usize,
    /// Sensing segments. Default 3.
    #[serde(default = "defaults::segments")]
    pub segments: usize,
    /// Sensor height H0 above the bottom layer [m]. Default 0.004.
    #[serde(default = "defaults::sensor_height_m")]
    pub sensor_height_m: f64,
    /// Centreline height H0 + H1 above the bottom layer [m]. Default 0.015.
    #[serde(default = "defaults::centreline_height_m")]
    pub centreline_height_m: f64,
    /// Peak relative variation of bending stiffness along the finger. Default 0.15.
    #[serde(default = "defaults::stiffness_variation")]
    pub stiffness_variation: f64,
    /// Scale of the whole bending response (1: the reference finger). Default 1.
    #[serde(default = "defaults::one")]
    pub bend_gain: f64,
    /// Nominal unstretched segment resistance R0 [Ω]. Default 2.
    #[serde(default = "defaults::r0_ohm")]
    pub r0_ohm: f64,
    /// Spread of R0 between segments (uniform ±, relative). Default 0.05.
    #[serde(default = "defaults::r0_spread")]
    pub r0_spread: f64,
    /// Share γ of the serpentine parallel to the stretch. Default 0.9.
    #[serde(default = "defaults::gamma")]
    pub gamma: f64,
    /// Spread of γ between segments (uniform ±, absolute). Default 0.01.
    #[serde(default = "defaults::gamma_spread")]
    pub gamma_spread: f64,
    /// Lead resistance in series with every segment [Ω]. Default 0.
    #[serde(default)]
    pub lead_ohm: f64,
}

impl Default for FingerBuild {
    fn default() -> Self {
        Self {
            length_m: defaults::finger_length_m(),
            elements: defaults::elements(),
            segments: defaults::segments(),
            sensor_height_m: defaults::sensor_height_m(),
            centreline_height_m: defaults::centreline_height_m(),
            stiffness_variation: defaults::stiffness_variation(),
            bend_gain: 1.0,
            r0_ohm: defaults::r0_ohm(),
            r0_spread: defaults::r0_spread(),
            gamma: defaults::gamma(),
            gamma_spread: defaults::gamma_spread(),
            lead_ohm: 0.0,
        }
    }
}

/// The gripper board: divider, amplifier, 10-bit ADC and pressure sensor.
///
/// `V_sensor = V_s·R/(R + R_f)`, `V_adc = G·V_sensor + V_off`,
/// `counts = round(V_adc / V_ref · 1023)` clamped to `0..=1023`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GripperSensors {
    /// Divider supply V_s [V]. Default 5.
    #[serde(default = "defaults::supply_v")]
    pub supply_v: f64,
    /// Divider reference resistor R_f [Ω]. Default 10.
    #[serde(default = "defaults::divider_ohm")]
    pub divider_ohm: f64,
    /// Amplifier gain G. Default 20.
    #[serde(default = "defaults::gain")]
    pub gain: f64,
    /// Amplifier offset V_off [V]. Default −15 (with G = 20 and V_off = 0 a
    /// 2 Ω segment saturates the ADC; −15 V centres 1.8–2.5 Ω on its range).
    #[serde(default = "defaults::offset_v")]
    pub offset_v: f64,
    /// ADC reference (full scale) [V]. Default 5.
    #[serde(default = "defaults::supply_v")]
    pub adc_reference_v: f64,
    /// Resistance noise before the ADC σ [mΩ]. Default 0.3.
    #[serde(default = "defaults::resistance_noise_mohm")]
    pub resistance_noise_mohm: f64,
    /// Finger pressure noise σ [kPa]. Default 0.1.
    #[serde(default = "defaults::finger_pressure_noise_kpa")]
    pub pressure_noise_kpa: f64,
    /// Valve: commanded → finger pressure time constant [s]. Default 0.1.
    #[serde(default = "defaults::finger_valve_lag_s")]
    pub valve_lag_s: f64,
}

impl Default for GripperSensors {
    fn default() -> Self {
        Self {
            supply_v: defaults::supply_v(),
            divider_ohm: defaults::divider_ohm(),
            gain: defaults::gain(),
            offset_v: defaults::offset_v(),
            adc_reference_v: defaults::supply_v(),
            resistance_noise_mohm: defaults::resistance_noise_mohm(),
            pressure_noise_kpa: defaults::finger_pressure_noise_kpa(),
            valve_lag_s: defaults::finger_valve_lag_s(),
        }
    }
}

/// One grasp: the object appears, the fingers close on it, hold, open, and
/// the object is taken away.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraspScenario {
    /// Object cross-section (required).
    pub shape: ShapeClass,
    /// Diameter (circle) or side (square, triangle) [m] (required).
    pub size_m: f64,
    /// Object centre (centroid) in the palm frame: x across, y along the
    /// fingers [m]. Default `[0, 0.085]`.
    #[serde(default = "defaults::object_centre_m")]
    pub centre_m: [f64; 2],
    /// Rotation about the centre [rad]; 0: square edges along the axes,
    /// triangle vertex toward the palm. Default 0.
    #[serde(default)]
    pub orientation_rad: f64,
    /// Random placement error of each repetition (uniform ±, per axis) [m]. Default 0.001.
    #[serde(default = "defaults::jitter_m")]
    pub jitter_m: f64,
    /// Closing pressure [kPa]. Default 30.
    #[serde(default = "defaults::grasp_kpa")]
    pub pressure_kpa: f64,
    /// Object in place, fingers open [s]. Default 0.3.
    #[serde(default = "defaults::approach_s")]
    pub approach_s: f64,
    /// Pressure ramp 0 → `pressure_kpa` [s]. Default 1.
    #[serde(default = "defaults::one")]
    pub close_s: f64,
    /// Hold at `pressure_kpa` [s]. Default 2.
    #[serde(default = "defaults::hold_s")]
    pub hold_s: f64,
    /// Pressure ramp back to 0 [s]. Default 0.5.
    #[serde(default = "defaults::open_s")]
    pub open_s: f64,
    /// Object removed, fingers open [s]. Default 0.7.
    #[serde(default = "defaults::clear_s")]
    pub clear_s: f64,
}

impl GraspScenario {
    /// Length of the whole grasp [s].
    pub fn cycle_s(&self) -> f64 {
        self.approach_s + self.close_s + self.hold_s + self.open_s + self.clear_s
    }
}

impl Scenario {
    /// The seed of this run's noise and jitter.
    pub fn run_seed(&self) -> u64 {
        self.run_seed.unwrap_or(self.seed)
    }

    /// Parses TOML and validates it.
    pub fn from_toml(text: &str) -> Result<Self, ScenarioError> {
        let scenario: Scenario = toml::from_str(text)?;
        scenario.validate()?;
        Ok(scenario)
    }

    /// Reads, parses and validates a TOML file.
    pub fn from_file(path: &std::path::Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml(&text)
    }

    /// Checks every range the simulation relies on.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        if let Some(duration) = self.duration_s {
            positive("duration_s", duration)?;
        }
        positive("rates.can_hz", self.rates.can_hz)?;
        positive("rates.serial_hz", self.rates.serial_hz)?;
        if self.manipulator.is_none() && self.gripper.is_none() {
            return Err(invalid(
                "manipulator",
                "a scenario needs a manipulator or a gripper",
            ));
        }
        if let Some(manipulator) = &self.manipulator {
            super::validate::manipulator(manipulator)?;
        }
        if let Some(gripper) = &self.gripper {
            super::validate::gripper(gripper)?;
        }
        Ok(())
    }
}

/// A [`ScenarioError::Invalid`].
pub(crate) fn invalid(field: impl Into<String>, reason: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid {
        field: field.into(),
        reason: reason.into(),
    }
}

/// Checks that `value` is finite and > 0.
pub(crate) fn positive(field: &str, value: f64) -> Result<(), ScenarioError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(invalid(
            field,
            format!("must be a finite number > 0, got {value}"),
        ))
    }
}

/// Checks that `value` is finite and within `[lo, hi]`.
pub(crate) fn within(field: &str, value: f64, lo: f64, hi: f64) -> Result<(), ScenarioError> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(invalid(
            field,
            format!("must be within [{lo}, {hi}], got {value}"),
        ))
    }
}

/// Default values, one function per key (serde needs functions).
pub(crate) mod defaults {
    pub fn seed() -> u64 {
        1
    }
    pub fn can_hz() -> f64 {
        100.0
    }
    pub fn serial_hz() -> f64 {
        50.0
    }
    pub fn arm_device() -> String {
        "arm".into()
    }
    pub fn plate_offset_m() -> f64 {
        0.010
    }
    pub fn pitch_diameter_m() -> f64 {
        std::f64::consts::SQRT_2 * 0.041
    }
    pub fn rest_length_m() -> f64 {
        0.050
    }
    pub fn stiffness_spread() -> f64 {
        0.10
    }
    pub fn bend_nonuniformity() -> f64 {
        0.2
    }
    pub fn range_offset_mm() -> f64 {
        4.0
    }
    pub fn range_offset_spread_mm() -> f64 {
        1.0
    }
    pub fn max_kpa() -> f64 {
        40.0
    }
    pub fn ramp_s() -> f64 {
        0.5
    }
    pub fn joint_valve_lag_s() -> f64 {
        0.08
    }
    pub fn pressure_lag_s() -> f64 {
        0.45
    }
    pub fn joint_pressure_noise_kpa() -> f64 {
        0.15
    }
    pub fn range_lag_s() -> f64 {
        0.02
    }
    pub fn range_noise_mm() -> f64 {
        0.5
    }
    pub fn range_resolution_mm() -> f64 {
        1.0
    }
    pub fn beam_tilt_rad() -> f64 {
        0.01
    }
    pub fn gripper_device() -> String {
        "gripper".into()
    }
    pub fn finger_names() -> [String; 2] {
        ["finger_a".into(), "finger_b".into()]
    }
    pub fn finger_spacing_m() -> f64 {
        0.070
    }
    pub fn finger_length_m() -> f64 {
        0.100
    }
    pub fn elements() -> usize {
        60
    }
    pub fn segments() -> usize {
        3
    }
    pub fn sensor_height_m() -> f64 {
        0.004
    }
    pub fn centreline_height_m() -> f64 {
        0.015
    }
    pub fn stiffness_variation() -> f64 {
        0.15
    }
    pub fn one() -> f64 {
        1.0
    }
    pub fn r0_ohm() -> f64 {
        2.0
    }
    pub fn r0_spread() -> f64 {
        0.05
    }
    pub fn gamma() -> f64 {
        0.9
    }
    pub fn gamma_spread() -> f64 {
        0.01
    }
    pub fn supply_v() -> f64 {
        5.0
    }
    pub fn divider_ohm() -> f64 {
        10.0
    }
    pub fn gain() -> f64 {
        20.0
    }
    pub fn offset_v() -> f64 {
        -15.0
    }
    pub fn resistance_noise_mohm() -> f64 {
        0.3
    }
    pub fn finger_pressure_noise_kpa() -> f64 {
        0.1
    }
    pub fn finger_valve_lag_s() -> f64 {
        0.1
    }
    pub fn object_centre_m() -> [f64; 2] {
        [0.0, 0.085]
    }
    pub fn jitter_m() -> f64 {
        0.001
    }
    pub fn grasp_kpa() -> f64 {
        30.0
    }
    pub fn approach_s() -> f64 {
        0.3
    }
    pub fn hold_s() -> f64 {
        2.0
    }
    pub fn open_s() -> f64 {
        0.5
    }
    pub fn clear_s() -> f64 {
        0.7
    }
    pub fn yes() -> bool {
        true
    }
}
