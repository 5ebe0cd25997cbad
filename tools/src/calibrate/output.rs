//! What calibration writes and prints: the updated calibration file, the
//! quality of every fit, and the edge-side range offsets as TOML.

use softmesh_fusion::calibration_file::{
    CalibrationFile, RawFinger, RawFingerSensors, RawJointActuators,
};

use super::finger_fit::{C10Fit, TareFit};
use super::free_motion_fit::JointStiffnessFit;
use super::joint_fit::{OffsetFit, StiffnessFit};
use super::quality::Skipped;

/// Every fit made, and why the others were not.
#[derive(Debug, Default)]
pub struct Fits {
    pub tares: Vec<TareFit>,
    pub c10: Option<C10Fit>,
    pub offsets: Vec<OffsetFit>,
    pub stiffness: Option<StiffnessFit>,
    /// Per-actuator stiffness of each joint, from free motion.
    pub free_motion: Vec<JointStiffnessFit>,
    pub skipped: Vec<Skipped>,
}

impl Fits {
    /// No fit at all was possible.
    pub fn is_empty(&self) -> bool {
        self.tares.is_empty()
            && self.c10.is_none()
            && self.offsets.is_empty()
            && self.stiffness.is_none()
            && self.free_motion.is_empty()
    }
}

/// `base` with the fitted values written in: `[[finger.sensor]] r0_ohm`
/// per tared finger (its other keys kept), `finger.c10_pa` (and
/// `c01_pa = 0`), `actuator.stiffness_n_per_mm`, and per joint fitted from
/// free motion `[[actuator.joint]] stiffness_n_per_mm` and
/// `stiffness_std_fraction`.
pub fn calibration_file(mut base: CalibrationFile, fits: &Fits) -> CalibrationFile {
    for joint in &fits.free_motion {
        set_joint_stiffness(&mut base, joint);
    }
    if !fits.tares.is_empty() || fits.c10.is_some() {
        let finger = base.finger.get_or_insert_with(RawFinger::default);
        for tare in &fits.tares {
            set_sensor_r0(finger, tare);
        }
        if let Some(c10) = fits.c10 {
            finger.c10_pa = Some(c10.c10_pa);
            finger.c01_pa = Some(0.0);
        }
    }
    if let Some(stiffness) = fits.stiffness {
        base.actuator
            .get_or_insert_with(Default::default)
            .stiffness_n_per_mm = Some(stiffness.stiffness_n_per_mm);
    }
    base
}

/// Writes one joint's per-actuator stiffness into `base`.
pub fn set_joint_stiffness(base: &mut CalibrationFile, joint: &JointStiffnessFit) {
    let actuator = base.actuator.get_or_insert_with(Default::default);
    let n = joint.scale.len();
    let stiffness = (0..n).map(|i| joint.stiffness_n_per_mm(i)).collect();
    let std = (0..n)
        .map(|i| (joint.scale_std[i] / joint.scale[i].abs().max(1e-12)).abs())
        .collect();
    match actuator.joint.iter_mut().find(|j| j.device == joint.device) {
        Some(entry) => {
            entry.stiffness_n_per_mm = Some(stiffness);
            entry.stiffness_std_fraction = Some(std);
        }
        None => actuator.joint.push(RawJointActuators {
            device: joint.device.clone(),
            stiffness_n_per_mm: Some(stiffness),
            stiffness_std_fraction: Some(std),
            ..RawJointActuators::default()
        }),
    }
}

fn set_sensor_r0(finger: &mut RawFinger, tare: &TareFit) {
    let name = &tare.finger.sensor;
    match finger.sensor.iter_mut().find(|s| &s.name == name) {
        Some(entry) => entry.r0_ohm = Some(tare.r0_ohm.clone()),
        None => finger.sensor.push(RawFingerSensors {
            name: name.clone(),
            r0_ohm: Some(tare.r0_ohm.clone()),
            ..RawFingerSensors::default()
        }),
    }
}

fn list(values: &[f64], decimals: usize) -> String {
    let parts: Vec<String> = values.iter().map(|v| format!("{v:.decimals$}")).collect();
    format!("[{}]", parts.join(", "))
}

/// One line per fit and per skipped fit.
pub fn report(fits: &Fits) -> Vec<String> {
    let mut lines = Vec::new();
    for tare in &fits.tares {
        lines.push(format!(
            "R0 {} ({}): {} Ω; {}",
            tare.finger.sensor,
            tare.finger.device,
            list(&tare.r0_ohm, 6),
            tare.quality
        ));
    }
    if let Some(c10) = &fits.c10 {
        lines.push(format!(
            "C10: {:.1} Pa (C01 = 0), {}; {}",
            c10.c10_pa,
            c10.selection.describe(),
            c10.quality
        ));
    }
    for offset in &fits.offsets {
        lines.push(format!(
            "range offset {} a{}: {:+.4} mm; {}",
            offset.device,
            offset.actuator + 1,
            offset.offset_mm,
            offset.quality
        ));
    }
    for joint in &fits.free_motion {
        let each: Vec<String> = (0..joint.scale.len())
            .map(|i| {
                format!(
                    "a{} {:.4} ± {:.4} N/mm ({:+.1} %)",
                    i + 1,
                    joint.stiffness_n_per_mm(i)[0],
                    joint.scale_std[i] * joint.base_n_per_mm[0],
                    (joint.scale[i] - 1.0) * 100.0
                )
            })
            .collect();
        lines.push(format!(
            "{} per-actuator stiffness from free motion (c0, ±1σ, against the base): {}; {}",
            joint.device,
            each.join(", "),
            joint.quality
        ));
    }
    if let Some(stiffness) = &fits.stiffness {
        lines.push(format!(
            "stiffness k = c0 + c1·Δl + c2·Δl² (N/mm, Δl in mm): {}; {}",
            list(&stiffness.stiffness_n_per_mm, 6),
            stiffness.quality
        ));
    }
    lines.push("segment γ: not fitted (kept from the base)".into());
    lines.extend(fits.skipped.iter().map(|s| format!("skipped: {s}")));
    lines
}

/// The range offsets as `[[can.board]]` entries of the edge config.
pub fn offsets_snippet(offsets: &[OffsetFit]) -> String {
    let mut text = String::from(
        "# Edge config (softmesh-edge): add these to each board's range_offset_mm.\n\
         # They are corrections to the offsets in force while recording (the\n\
         # recorded chords already include those); fill in each board's node.\n",
    );
    for offset in offsets {
        text.push_str(&format!(
            "[[can.board]]\n# node = ?\ndevice = \"{}\"\nactuator = {}\nrange_offset_mm = {:.4}\n",
            offset.device,
            offset.actuator + 1,
            offset.offset_mm
        ));
    }
    text
}
