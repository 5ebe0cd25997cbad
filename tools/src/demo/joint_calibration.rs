//! The demo's joint calibration run, as one would with a new robot: the
//! simulated robot moves freely (no load, gripper left out) for a short
//! while, and `softmesh calibrate`'s free-motion fit gives each actuator
//! its stiffness from those raw samples alone (no force sensor, no truth).

use softmesh_codec::source::SourceEvent;
use softmesh_edge::config::RawSim;
use softmesh_fusion::engine_config::DEFAULT_PRESSURE_LAG_S;
use softmesh_fusion::model::{ActuatorUnit, ModelCalibration};
use softmesh_sim::{SimOptions, SimRobot};

use crate::calibrate::data::CalibrationData;
use crate::calibrate::free_motion_fit::{fit_free_motion, JointStiffnessFit};
use crate::ToolError;

fn failed(e: impl std::fmt::Display) -> ToolError {
    ToolError::Failed(format!("calibration run: {e}"))
}

/// The raw actuator samples of `duration_s` of free motion of the robot
/// of `preset` built from `seed`, with run seed `run_seed`.
pub fn free_motion_samples(
    preset: &str,
    seed: u64,
    run_seed: u64,
    duration_s: f64,
) -> Result<CalibrationData, ToolError> {
    let sim = RawSim {
        preset: Some(preset.into()),
        seed: Some(seed),
        run_seed: Some(run_seed),
        duration_s: Some(duration_s),
        ..RawSim::default()
    };
    let mut scenario = sim.scenario(std::path::Path::new(".")).map_err(failed)?;
    if let Some(manipulator) = scenario.manipulator.as_mut() {
        manipulator.loads.clear();
    }
    scenario.gripper = None;
    let options = SimOptions { start_ns: 0 };
    let mut robot = SimRobot::new(scenario, options).map_err(failed)?;
    let mut data = CalibrationData::default();
    let mut events = Vec::new();
    while robot.step(&mut events).map_err(failed)? {
        for event in events.drain(..) {
            if let SourceEvent::Actuator {
                device,
                sensor,
                sample,
            } = event
            {
                data.add_actuator(device.to_string(), sensor.as_ref(), &sample);
            }
        }
    }
    data.sort();
    Ok(data)
}

/// `base` with each fitted joint's per-actuator stiffness (and its
/// uncertainty) written in.
pub fn with_joint_stiffness(
    mut base: ModelCalibration,
    fits: &[JointStiffnessFit],
) -> ModelCalibration {
    for fit in fits {
        let units = (0..fit.scale.len())
            .map(|i| {
                let mut unit = ActuatorUnit {
                    actuator: base.actuator,
                    noise: base.estimator,
                    ..ActuatorUnit::default()
                };
                unit.actuator.stiffness_n_per_mm = fit.stiffness_n_per_mm(i);
                unit.stiffness_std_fraction = (fit.scale_std[i] / fit.scale[i]).abs();
                unit
            })
            .collect();
        base.joint_actuators.insert(fit.device.clone(), units);
    }
    base
}

/// Runs the calibration run and fits it.
pub fn calibrate_joints(
    preset: &str,
    seed: u64,
    run_seed: u64,
    duration_s: f64,
    base: &ModelCalibration,
) -> Result<Vec<JointStiffnessFit>, ToolError> {
    let data = free_motion_samples(preset, seed, run_seed, duration_s)?;
    fit_free_motion(&data, base, DEFAULT_PRESSURE_LAG_S).map_err(failed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_free_motion_runs_of_one_robot_give_each_actuator_the_same_stiffness() {
        // Same robot (build seed 7), fresh noise per run: the per-actuator
        // stiffness agrees within 5 %, and differs from the nominal by the
        // robot's own build spread.
        let base = ModelCalibration::default();
        let a = calibrate_joints("joint", 7, 101, 20.0, &base).unwrap();
        let b = calibrate_joints("joint", 7, 202, 20.0, &base).unwrap();
        assert_eq!(a.len(), 1);
        for (fa, fb) in a.iter().zip(&b) {
            for i in 0..fa.scale.len() {
                let (sa, sb) = (fa.scale[i], fb.scale[i]);
                println!("{} a{}: {sa:.4} vs {sb:.4}", fa.device, i + 1);
                assert!(
                    (sa - sb).abs() <= 0.05 * sa.abs().max(sb.abs()),
                    "{} a{}: {sa} vs {sb}",
                    fa.device,
                    i + 1
                );
            }
        }
    }
}
