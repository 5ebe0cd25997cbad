//! In-process timing of one joint update and one finger update, on the
//! same inputs as the criterion bench (`cargo bench -p softmesh-fusion
//! --bench models`), so `softmesh bench` prints them beside their targets.

use std::hint::black_box;
use std::time::Instant;

use softmesh_fusion::model::finger::{
    pressure_arc, resistance_ratio_from_stretch, sample_centreline, FingerModel, PlanarPose,
};
use softmesh_fusion::model::joint::{configuration_from_chords, joint_pose, joint_wrench};
use softmesh_fusion::model::ModelCalibration;

use super::report::ModelTimings;
use crate::ToolError;

const CHORDS_M: [f64; 4] = [0.0545, 0.0500, 0.0455, 0.0500];
const PRESSURES_PA: [f64; 4] = [22_000.0, 20_000.0, 18_000.0, 20_000.0];
const FINGER_PRESSURE_PA: f64 = 20_000.0;
const POINTS_PER_SEGMENT: usize = 8;

/// Median over 15 rounds of the mean time of `iterations` calls [µs].
fn time_us(iterations: u32, mut f: impl FnMut()) -> f64 {
    let mut rounds: Vec<f64> = (0..15)
        .map(|_| {
            let start = Instant::now();
            for _ in 0..iterations {
                f();
            }
            start.elapsed().as_secs_f64() * 1e6 / f64::from(iterations)
        })
        .collect();
    rounds.sort_by(f64::total_cmp);
    rounds[rounds.len() / 2]
}

/// Times both updates (about a second in all).
pub fn model_timings() -> Result<ModelTimings, ToolError> {
    let cal = ModelCalibration::default();
    let joint = || -> Result<_, ToolError> {
        let (config, arcs) = configuration_from_chords(black_box(&CHORDS_M), &cal.joint)?;
        let pose = joint_pose(&config);
        let wrench = joint_wrench(
            &config,
            &arcs,
            black_box(&PRESSURES_PA),
            &cal.joint,
            &cal.actuator,
        )?;
        Ok((pose, wrench))
    };
    joint()?;
    let ratios = finger_ratios(&cal)?;
    // As the engine does: the calibration's constants worked out once.
    let model = FingerModel::new(&cal.finger)?;
    let finger = || -> Result<_, ToolError> {
        let estimate = model.estimate(black_box(FINGER_PRESSURE_PA), black_box(&ratios))?;
        let centreline = sample_centreline(
            PlanarPose::default(),
            &estimate.measured_arcs(),
            POINTS_PER_SEGMENT,
        );
        Ok((estimate, centreline))
    };
    finger()?;
    Ok(ModelTimings {
        joint_update_us: time_us(20_000, || {
            let _ = black_box(joint());
        }),
        finger_update_us: time_us(20_000, || {
            let _ = black_box(finger());
        }),
    })
}

/// R̂ per segment for a finger whose last segment is held back by contact.
fn finger_ratios(cal: &ModelCalibration) -> Result<Vec<f64>, ToolError> {
    let finger = &cal.finger;
    let free = pressure_arc(FINGER_PRESSURE_PA, finger)?;
    let l0 = finger.segment_rest_length_m();
    let n = finger.segments.len();
    Ok(finger
        .segments
        .iter()
        .enumerate()
        .map(|(i, seg)| {
            let share = if i + 1 == n { 0.6 } else { 1.0 };
            let stretch = 1.0 + share * free.bend_rad * finger.constraint_thickness_m / l0;
            resistance_ratio_from_stretch(stretch, seg.gamma)
        })
        .collect())
}
