//! Calibration values of the models, with `MODELS.md`'s values as defaults.
//!
//! All fields are SI. The two degree- and millimetre-calibrated constants of
//! the actuator (stiffness polynomial and attenuation) say so in their names.

use super::ModelError;

/// Calibration of one liquid-metal sensing segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentCalibration {
    /// Unstretched segment resistance R0 [Ω]. The papers give none; 2 Ω is a
    /// placeholder of the right order for a Ga–In–Sn serpentine. Calibrate it.
    pub r0_ohm: f64,
    /// Lead (wire) resistance R_lead in series with the segment [Ω]. Default 0.
    pub lead_ohm: f64,
    /// Share γ of the serpentine channel parallel to the stretch. Default 0.9.
    pub gamma: f64,
    /// This segment's free-bending curve against the PVC pressure branch:
    /// κ_free = `free_bend_gain` · κ_p + `free_bend_quadratic_m` · κ_p·|κ_p|.
    /// A real segment bends more or less than the model (its chambers and
    /// stiffness differ along the finger); fitted from free motion (see
    /// [`crate::model::finger::fit_free_bending`]). Default 1 (and 0): the
    /// PVC model itself.
    pub free_bend_gain: f64,
    /// Quadratic term of the free-bending curve [m]. Default 0.
    pub free_bend_quadratic_m: f64,
}

impl Default for SegmentCalibration {
    fn default() -> Self {
        Self {
            r0_ohm: 2.0,
            lead_ohm: 0.0,
            gamma: 0.9,
            free_bend_gain: 1.0,
            free_bend_quadratic_m: 0.0,
        }
    }
}

/// Calibration of one soft finger (paper 4.1 values by default).
#[derive(Debug, Clone, PartialEq)]
pub struct FingerCalibration {
    /// Finger length L [m]. Default 0.100.
    pub length_m: f64,
    /// Constraint-layer thickness H0 [m]: the sensing layer lies H0 above the
    /// inextensible bottom arc. Default 0.004.
    pub constraint_thickness_m: f64,
    /// Distance H1 from the sensing layer to the centreline [m]. Default 0.011.
    pub centreline_offset_m: f64,
    /// Mooney–Rivlin C10 [Pa]. Default 120 000 (the papers' "0.12 mPa" is a typo).
    pub c10_pa: f64,
    /// Mooney–Rivlin C01 [Pa]. Default 0.
    pub c01_pa: f64,
    /// Maximum working pressure [Pa]. Default 30 000.
    pub max_pressure_pa: f64,
    /// Strain of the bottom (constraint) layer per pascal of pressure: the
    /// layer is nearly, not fully, inextensible, and its stretch reads as
    /// bend in the strain sensors H0 above it. Default 1.7e-8 (0.051 % at
    /// 30 kPa; the papers give none: calibrate it).
    pub axial_strain_per_pa: f64,
    /// A segment is held back when Δκ exceeds this many standard deviations
    /// of its noise (see [`FingerCalibration::resistance_noise_ohm`],
    /// [`FingerCalibration::pressure_noise_pa`],
    /// [`FingerCalibration::free_bending_error`]). Default 3.
    pub held_back_sigmas: f64,
    /// Noise σ of one segment's resistance reading [Ω] (ADC quantisation
    /// included). Default 0.5 mΩ; `softmesh demo` measures it in the tare.
    pub resistance_noise_ohm: f64,
    /// Noise σ of the finger pressure reading [Pa]. Default 100.
    pub pressure_noise_pa: f64,
    /// σ of the free-bending model κ_p relative to κ_p (how far a real
    /// finger's free bend departs from the PVC model, segment by segment).
    /// Default 0.06.
    pub free_bending_error: f64,
    /// One entry per sensing segment, base to tip. Default three segments.
    pub segments: Vec<SegmentCalibration>,
}

impl Default for FingerCalibration {
    fn default() -> Self {
        Self {
            length_m: 0.100,
            constraint_thickness_m: 0.004,
            centreline_offset_m: 0.011,
            c10_pa: 120_000.0,
            c01_pa: 0.0,
            max_pressure_pa: 30_000.0,
            axial_strain_per_pa: 1.7e-8,
            held_back_sigmas: 3.0,
            resistance_noise_ohm: 5e-4,
            pressure_noise_pa: 100.0,
            free_bending_error: 0.06,
            segments: vec![SegmentCalibration::default(); 3],
        }
    }
}

impl FingerCalibration {
    /// Number of sensing segments N.
    pub fn segment_count(&self) -> usize {
        self.segments.len()
    }

    /// Rest length l0 = L / N of one segment [m].
    pub fn segment_rest_length_m(&self) -> f64 {
        self.length_m / self.segments.len() as f64
    }

    /// Checks every value is in its physical range.
    pub fn validate(&self) -> Result<(), ModelError> {
        positive("finger.length_m", self.length_m)?;
        positive("finger.constraint_thickness_m", self.constraint_thickness_m)?;
        positive("finger.centreline_offset_m", self.centreline_offset_m)?;
        positive("finger.c10_pa", self.c10_pa)?;
        non_negative("finger.c01_pa", self.c01_pa)?;
        positive("finger.max_pressure_pa", self.max_pressure_pa)?;
        non_negative("finger.axial_strain_per_pa", self.axial_strain_per_pa)?;
        positive("finger.held_back_sigmas", self.held_back_sigmas)?;
        positive("finger.resistance_noise_ohm", self.resistance_noise_ohm)?;
        positive("finger.pressure_noise_pa", self.pressure_noise_pa)?;
        non_negative("finger.free_bending_error", self.free_bending_error)?;
        if self.segments.is_empty() || self.segments.len() > 16 {
            return Err(ModelError::InvalidCalibration(format!(
                "a finger needs 1 to 16 segments, got {}",
                self.segments.len()
            )));
        }
        for segment in &self.segments {
            positive("segment.r0_ohm", segment.r0_ohm)?;
            positive("segment.free_bend_gain", segment.free_bend_gain)?;
            finite(
                "segment.free_bend_quadratic_m",
                segment.free_bend_quadratic_m,
            )?;
            non_negative("segment.lead_ohm", segment.lead_ohm)?;
            if !(segment.gamma > 1.0 / 3.0 && segment.gamma <= 1.0) {
                return Err(ModelError::InvalidCalibration(format!(
                    "segment.gamma must lie in (1/3, 1], got {}",
                    segment.gamma
                )));
            }
        }
        Ok(())
    }
}

/// Where the two fingers of a gripper sit on the palm.
///
/// Finger a's base is at x = −q/2, finger b's at x = +q/2, both at y = 0.
/// Each finger's base heading is tilted by `inclination_rad` away from the
/// other finger, and each bends toward the other.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperGeometry {
    /// Bottom opening q between the finger bases [m]. Default 0.070.
    pub palm_gap_m: f64,
    /// Outward inclination β of each finger base [rad]. Default 0.
    pub inclination_rad: f64,
    /// Pad thickness subtracted from the fingertip separation [m]. Default 0.
    pub pad_thickness_m: f64,
}

impl Default for GripperGeometry {
    fn default() -> Self {
        Self {
            palm_gap_m: 0.070,
            inclination_rad: 0.0,
            pad_thickness_m: 0.0,
        }
    }
}

impl GripperGeometry {
    /// Checks every value is in its physical range.
    pub fn validate(&self) -> Result<(), ModelError> {
        positive("gripper.palm_gap_m", self.palm_gap_m)?;
        finite("gripper.inclination_rad", self.inclination_rad)?;
        non_negative("gripper.pad_thickness_m", self.pad_thickness_m)
    }
}

/// One origami actuator (paper Table I and the force-model fits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorCalibration {
    /// Minimum cross-section length a [m]. Default 0.00935.
    pub short_edge_m: f64,
    /// Maximum cross-section length b [m]. Default 0.03127.
    pub long_edge_m: f64,
    /// Initial height l0 [m]. Default 0.050.
    pub rest_length_m: f64,
    /// Equivalent diameter d_a [m]. Default 0.041.
    pub diameter_m: f64,
    /// Stiffness k(Δl) = c0 + c1·Δl + c2·Δl² with Δl in mm and k in N/mm:
    /// `[c0, c1, c2]`. Default `[2.7148, 0.0511, 0.0005]`.
    pub stiffness_n_per_mm: [f64; 3],
    /// Attenuation f(α) = f0 + f1·α with α in degrees: `[f0, f1]`.
    /// Default `[0.971, -0.0188]`.
    pub attenuation_per_deg: [f64; 2],
    /// Effective area A_eff [m²]; `None`: the geometric value
    /// √3·(2a² + 5ab + 2b²)/6 of the edges (1037.02 mm² by default).
    pub effective_area_m2: Option<f64>,
}

impl Default for ActuatorCalibration {
    fn default() -> Self {
        Self {
            short_edge_m: 0.00935,
            long_edge_m: 0.03127,
            rest_length_m: 0.050,
            diameter_m: 0.041,
            stiffness_n_per_mm: [2.7148, 0.0511, 0.0005],
            attenuation_per_deg: [0.971, -0.0188],
            effective_area_m2: None,
        }
    }
}

impl ActuatorCalibration {
    /// Checks every value is in its physical range.
    pub fn validate(&self) -> Result<(), ModelError> {
        positive("actuator.short_edge_m", self.short_edge_m)?;
        positive("actuator.long_edge_m", self.long_edge_m)?;
        positive("actuator.rest_length_m", self.rest_length_m)?;
        positive("actuator.diameter_m", self.diameter_m)?;
        for c in self.stiffness_n_per_mm {
            finite("actuator.stiffness_n_per_mm", c)?;
        }
        for c in self.attenuation_per_deg {
            finite("actuator.attenuation_per_deg", c)?;
        }
        if let Some(area) = self.effective_area_m2 {
            positive("actuator.effective_area_m2", area)?;
        }
        Ok(())
    }
}

/// Noise levels of one actuator's sensors and the motion model of the
/// joint state estimator ([`crate::joint_estimator`]). Defaults: the
/// VL6180X range sensor (σ 0.5 mm, 1 mm steps) and FXPS7550 pressure
/// sensor (σ 150 Pa) of the OSPJ boards.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorNoise {
    /// Range reading noise σ [m]. Default 0.0005.
    pub range_noise_m: f64,
    /// Range reading resolution (quantisation step) [m]; adds step²/12 to
    /// the variance. Default 0.001.
    pub range_resolution_m: f64,
    /// Pressure reading noise σ [Pa]. Default 150.
    pub pressure_noise_pa: f64,
    /// Spectral density of the white acceleration of a joint's chords in
    /// its bending modes [m²/s³] (and in the modes no constant-curvature
    /// motion moves): how fast the filter lets the bend change. Default
    /// 1e-5 (about 1 Hz of bandwidth at the default noise and 100 Hz).
    pub chord_acceleration_psd: f64,
    /// The same for the mean of the chords (length, F_z) while a load comes
    /// on or off: the mean mode's moving model [m²/s³]. Default 2e-5.
    pub mean_chord_acceleration_psd: f64,
    /// The mean mode's quiet model, for a joint whose load changes slowly
    /// (the mean pressure's change moves it as a control input) [m²/s³].
    /// Default 2e-8.
    pub mean_chord_quiet_psd: f64,
    /// How often the mean mode is expected to switch between its quiet and
    /// moving models [1/s]. Default 0.1.
    pub mean_chord_switch_rate_hz: f64,
    /// Spectral density of the chamber pressures' white acceleration
    /// [Pa²/s³]. Default 1e5 (chosen offline on simulated runs, seeds 1–3:
    /// 1e7 before the joint-level filter).
    pub pressure_acceleration_psd: f64,
    /// Correlation time of the pressure rate [s]: how long a rate is
    /// trusted to persist (shorter: less overshoot on a step, more lag on a
    /// ramp). Default 5.
    pub pressure_rate_decay_s: f64,
}

impl Default for EstimatorNoise {
    fn default() -> Self {
        Self {
            range_noise_m: 0.0005,
            range_resolution_m: 0.001,
            pressure_noise_pa: 150.0,
            chord_acceleration_psd: 1e-5,
            mean_chord_acceleration_psd: 2e-5,
            mean_chord_quiet_psd: 2e-8,
            mean_chord_switch_rate_hz: 0.1,
            pressure_acceleration_psd: 1e5,
            pressure_rate_decay_s: 5.0,
        }
    }
}

impl EstimatorNoise {
    /// Variance of one chord reading: noise plus quantisation [m²].
    pub fn range_variance_m2(&self) -> f64 {
        self.range_noise_m * self.range_noise_m
            + self.range_resolution_m * self.range_resolution_m / 12.0
    }

    /// Checks every value is in its physical range.
    pub fn validate(&self) -> Result<(), ModelError> {
        non_negative("estimator.range_noise_m", self.range_noise_m)?;
        non_negative("estimator.range_resolution_m", self.range_resolution_m)?;
        positive("estimator.pressure_noise_pa", self.pressure_noise_pa)?;
        positive(
            "estimator.chord_acceleration_psd",
            self.chord_acceleration_psd,
        )?;
        positive(
            "estimator.pressure_acceleration_psd",
            self.pressure_acceleration_psd,
        )?;
        positive(
            "estimator.mean_chord_acceleration_psd",
            self.mean_chord_acceleration_psd,
        )?;
        positive("estimator.mean_chord_quiet_psd", self.mean_chord_quiet_psd)?;
        positive(
            "estimator.mean_chord_switch_rate_hz",
            self.mean_chord_switch_rate_hz,
        )?;

        positive(
            "estimator.pressure_rate_decay_s",
            self.pressure_rate_decay_s,
        )?;
        if self.range_variance_m2() <= 0.0 {
            return Err(ModelError::InvalidCalibration(
                "estimator: range_noise_m and range_resolution_m cannot both be 0".into(),
            ));
        }
        Ok(())
    }
}

/// One actuator of one joint calibrated on its own: its force model, a
/// correction of its laser chord and its sensor noise.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ActuatorUnit {
    /// Stiffness, area, attenuation and geometry of this actuator.
    pub actuator: ActuatorCalibration,
    /// Added to the chord the edge reports (range + the edge's offset) [m].
    /// Default 0.
    pub range_offset_m: f64,
    /// Its sensors' noise.
    pub noise: EstimatorNoise,
    /// Relative 1σ uncertainty of its stiffness (from the fit), carried
    /// into the published wrench uncertainty. Default 0.
    pub stiffness_std_fraction: f64,
}

impl ActuatorUnit {
    /// Checks every value is in its physical range.
    pub fn validate(&self) -> Result<(), ModelError> {
        self.actuator.validate()?;
        finite("actuator.range_offset_m", self.range_offset_m)?;
        non_negative(
            "actuator.stiffness_std_fraction",
            self.stiffness_std_fraction,
        )?;
        self.noise.validate()
    }
}

/// Layout of an origami soft parallel joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointGeometry {
    /// Number of actuators n ≥ 3, at ψ_i = 2π(i − 1)/n. Default 4.
    pub actuators: usize,
    /// Diameter d_s of the circle the actuators sit on [m]. Default
    /// √2 · 41 mm, the tightest layout of four 41 mm actuators.
    pub pitch_diameter_m: f64,
    /// Largest bend the kinematic model accepts [rad]. Default π/2 (the
    /// laser chord correction diverges there).
    pub max_bend_rad: f64,
}

impl Default for JointGeometry {
    fn default() -> Self {
        Self {
            actuators: 4,
            pitch_diameter_m: std::f64::consts::SQRT_2 * 0.041,
            max_bend_rad: std::f64::consts::FRAC_PI_2,
        }
    }
}

impl JointGeometry {
    /// Most actuators in a joint.
    pub const MAX_ACTUATORS: usize = 16;

    /// Checks every value is in its physical range.
    pub fn validate(&self) -> Result<(), ModelError> {
        if !(3..=Self::MAX_ACTUATORS).contains(&self.actuators) {
            return Err(ModelError::InvalidCalibration(format!(
                "joint.actuators must be 3 to 16, got {}",
                self.actuators
            )));
        }
        positive("joint.pitch_diameter_m", self.pitch_diameter_m)?;
        positive("joint.max_bend_rad", self.max_bend_rad)?;
        if self.max_bend_rad > std::f64::consts::FRAC_PI_2 {
            return Err(ModelError::InvalidCalibration(format!(
                "joint.max_bend_rad must be at most pi/2, got {}",
                self.max_bend_rad
            )));
        }
        Ok(())
    }
}

/// The calibrated working range of a joint (paper: ±25 mm axial, β ≤ 30°).
/// Outside it the model still answers, but fused outputs are flagged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointWorkspace {
    /// Largest calibrated bend [rad]. Default 30°.
    pub max_bend_rad: f64,
    /// Axial travel around the actuator rest length [m]. Default 0.025.
    pub axial_travel_m: f64,
}

impl Default for JointWorkspace {
    fn default() -> Self {
        Self {
            max_bend_rad: 30f64.to_radians(),
            axial_travel_m: 0.025,
        }
    }
}

/// Everything the models need, as one value.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ModelCalibration {
    /// Every finger's geometry and material, and the default segment sensors.
    pub finger: FingerCalibration,
    /// Segment sensors of individual fingers, by finger sensor name
    /// (`finger_a`): each finger's R0, R_lead and γ differ. A finger not
    /// listed uses `finger.segments`.
    pub finger_sensors: std::collections::BTreeMap<String, Vec<SegmentCalibration>>,
    pub gripper: GripperGeometry,
    pub joint: JointGeometry,
    pub actuator: ActuatorCalibration,
    /// Noise of every actuator's sensors unless a joint lists its own.
    pub estimator: EstimatorNoise,
    /// Actuators of individual joints, by joint device name (`j1`), in
    /// actuator order: each one's stiffness, area, chord correction and
    /// noise differ. A joint not listed uses `actuator` and `estimator`
    /// for every actuator.
    pub joint_actuators: std::collections::BTreeMap<String, Vec<ActuatorUnit>>,
    pub workspace: JointWorkspace,
    pub chain: super::ChainGeometry,
}

impl ModelCalibration {
    /// The calibration of finger `sensor`: the shared geometry with its own
    /// segment sensors when it has them.
    pub fn finger_for(&self, sensor: &str) -> std::borrow::Cow<'_, FingerCalibration> {
        match self.finger_sensors.get(sensor) {
            Some(segments) => std::borrow::Cow::Owned(FingerCalibration {
                segments: segments.clone(),
                ..self.finger.clone()
            }),
            None => std::borrow::Cow::Borrowed(&self.finger),
        }
    }

    /// The actuators of joint `device`, in order: its own when listed,
    /// otherwise `joint.actuators` copies of the shared calibration.
    pub fn actuators_for(&self, device: &str) -> std::borrow::Cow<'_, [ActuatorUnit]> {
        match self.joint_actuators.get(device) {
            Some(units) => std::borrow::Cow::Borrowed(units.as_slice()),
            None => std::borrow::Cow::Owned(vec![
                ActuatorUnit {
                    actuator: self.actuator,
                    noise: self.estimator,
                    ..ActuatorUnit::default()
                };
                self.joint.actuators
            ]),
        }
    }

    /// Checks every part.
    pub fn validate(&self) -> Result<(), ModelError> {
        self.finger.validate()?;
        self.estimator.validate()?;
        for (device, units) in &self.joint_actuators {
            if units.len() != self.joint.actuators {
                return Err(ModelError::InvalidCalibration(format!(
                    "joint {device} lists {} actuators but joints have {}",
                    units.len(),
                    self.joint.actuators
                )));
            }
            for unit in units {
                unit.validate()?;
            }
        }
        for (sensor, segments) in &self.finger_sensors {
            if segments.len() != self.finger.segments.len() {
                return Err(ModelError::InvalidCalibration(format!(
                    "finger {sensor} has {} segment sensors but the finger has {} segments",
                    segments.len(),
                    self.finger.segments.len()
                )));
            }
            self.finger_for(sensor).validate()?;
        }
        self.gripper.validate()?;
        self.joint.validate()?;
        self.actuator.validate()?;
        self.chain.validate()
    }
}

fn finite(name: &str, value: f64) -> Result<(), ModelError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ModelError::InvalidCalibration(format!(
            "{name} must be finite, got {value}"
        )))
    }
}

fn positive(name: &str, value: f64) -> Result<(), ModelError> {
    finite(name, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(ModelError::InvalidCalibration(format!(
            "{name} must be positive, got {value}"
        )))
    }
}

fn non_negative(name: &str, value: f64) -> Result<(), ModelError> {
    finite(name, value)?;
    if value >= 0.0 {
        Ok(())
    } else {
        Err(ModelError::InvalidCalibration(format!(
            "{name} must not be negative, got {value}"
        )))
    }
}
