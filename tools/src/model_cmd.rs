//! `softmesh model ...`: offline evaluation of the models, JSON on stdout.

use std::io::Write;
use std::path::Path;

use nalgebra::Vector3;
use serde::Serialize;
use softmesh_fusion::calibration_file::CalibrationFile;
use softmesh_fusion::model::finger::{
    estimate_finger, finger_tip, pressure_arc, PlanarPose, SegmentArc,
};
use softmesh_fusion::model::joint::{
    configuration_from_arcs, configuration_from_chords, inverse_kinematics, joint_wrench,
    plate_position, plate_rotation,
};
use softmesh_fusion::model::ModelCalibration;

use crate::cli::{ConfigArg, FingerArgs, IkArgs, JointArgs, ModelCommand};
use crate::ToolError;

/// Output of `softmesh model joint`.
#[derive(Debug, Serialize)]
struct JointOutput {
    length_m: f64,
    curvature_per_m: f64,
    bend_rad: f64,
    direction_rad: f64,
    position_m: [f64; 3],
    rotation: [[f64; 3]; 3],
    arc_lengths_m: Vec<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    wrench: Option<WrenchOutput>,
}

#[derive(Debug, Serialize)]
struct WrenchOutput {
    force_z_n: f64,
    torque_x_nm: f64,
    torque_y_nm: f64,
}

/// Output of `softmesh model ik`.
#[derive(Debug, Serialize)]
struct IkOutput {
    lengths_m: Vec<f64>,
}

/// Output of `softmesh model finger`.
#[derive(Debug, Serialize)]
struct FingerOutput {
    segments: Vec<SegmentOutput>,
    tip_m: [f64; 2],
}

#[derive(Debug, Serialize)]
struct SegmentOutput {
    pressure_curvature_per_m: f64,
    resistance_curvature_per_m: Option<f64>,
    delta_curvature_per_m: Option<f64>,
    held_back: Option<bool>,
}

/// Runs one `model` subcommand and writes its JSON to `out`.
pub fn run(command: ModelCommand, out: &mut impl Write) -> Result<(), ToolError> {
    let json = match command {
        ModelCommand::Joint(args) => serde_json::to_string(&joint(&args)?)?,
        ModelCommand::Ik(args) => serde_json::to_string(&ik(&args)?)?,
        ModelCommand::Finger(args) => serde_json::to_string(&finger(&args)?)?,
    };
    writeln!(out, "{json}")?;
    Ok(())
}

/// The calibration file (if any) and whether it fixes the actuator count.
fn load_calibration(arg: &ConfigArg) -> Result<(ModelCalibration, Option<usize>), ToolError> {
    let Some(path) = arg.config.as_deref() else {
        return Ok((ModelCalibration::default(), None));
    };
    let file = read_calibration_file(path)?;
    let actuators = file.joint.as_ref().and_then(|j| j.actuators);
    let calibration = file.resolve().map_err(|source| ToolError::Config {
        path: path.to_owned(),
        source,
    })?;
    Ok((calibration, actuators))
}

fn read_calibration_file(path: &Path) -> Result<CalibrationFile, ToolError> {
    let text = std::fs::read_to_string(path).map_err(|source| ToolError::ReadConfig {
        path: path.to_owned(),
        source,
    })?;
    CalibrationFile::from_toml_str(&text).map_err(|source| ToolError::Config {
        path: path.to_owned(),
        source,
    })
}

fn apply_pitch_diameter(cal: &mut ModelCalibration, ds: Option<f64>) -> Result<(), ToolError> {
    if let Some(ds) = ds {
        if !(ds.is_finite() && ds > 0.0) {
            return Err(ToolError::Usage(format!(
                "--ds must be a positive length in metres, got {ds}"
            )));
        }
        cal.joint.pitch_diameter_m = ds;
    }
    Ok(())
}

fn joint(args: &JointArgs) -> Result<JointOutput, ToolError> {
    let (mut cal, fixed_count) = load_calibration(&args.config)?;
    apply_pitch_diameter(&mut cal, args.ds)?;
    match fixed_count {
        Some(n) if n != args.lengths.len() => {
            return Err(ToolError::Usage(format!(
                "--lengths has {} values but the config sets joint.actuators = {n}",
                args.lengths.len()
            )))
        }
        _ => cal.joint.actuators = args.lengths.len(),
    }
    let (config, arcs) = if args.chords {
        configuration_from_chords(&args.lengths, &cal.joint)?
    } else {
        (
            configuration_from_arcs(&args.lengths, &cal.joint)?,
            args.lengths.clone(),
        )
    };
    let wrench = match &args.pressures {
        None => None,
        Some(pressures) => {
            let w = joint_wrench(&config, &arcs, pressures, &cal.joint, &cal.actuator)?;
            Some(WrenchOutput {
                force_z_n: w.force_z_n,
                torque_x_nm: w.torque_x_nm,
                torque_y_nm: w.torque_y_nm,
            })
        }
    };
    let rotation = plate_rotation(&config);
    let m = rotation.matrix();
    Ok(JointOutput {
        length_m: config.length_m,
        curvature_per_m: config.curvature_per_m,
        bend_rad: config.bend_rad,
        direction_rad: config.direction_rad,
        position_m: plate_position(&config).into(),
        rotation: std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)])),
        arc_lengths_m: arcs,
        wrench,
    })
}

fn ik(args: &IkArgs) -> Result<IkOutput, ToolError> {
    let (mut cal, _) = load_calibration(&args.config)?;
    apply_pitch_diameter(&mut cal, args.ds)?;
    if let Some(n) = args.actuators {
        cal.joint.actuators = n;
        cal.joint.validate()?;
    }
    let [x, y, z] = <[f64; 3]>::try_from(args.position.as_slice()).map_err(|_| {
        ToolError::Usage(format!(
            "--position needs three values X,Y,Z in metres, got {}",
            args.position.len()
        ))
    })?;
    Ok(IkOutput {
        lengths_m: inverse_kinematics(Vector3::new(x, y, z), &cal.joint)?,
    })
}

fn finger(args: &FingerArgs) -> Result<FingerOutput, ToolError> {
    let (cal, _) = load_calibration(&args.config)?;
    let finger = &cal.finger;
    let Some(ratios) = &args.resistance_ratios else {
        let arc = pressure_arc(args.pressure, finger)?;
        let arcs: Vec<SegmentArc> = vec![arc; finger.segment_count()];
        let tip = finger_tip(PlanarPose::default(), &arcs);
        return Ok(FingerOutput {
            segments: arcs
                .iter()
                .map(|a| SegmentOutput {
                    pressure_curvature_per_m: a.curvature_per_m,
                    resistance_curvature_per_m: None,
                    delta_curvature_per_m: None,
                    held_back: None,
                })
                .collect(),
            tip_m: [tip.x_m, tip.y_m],
        });
    };
    let est = estimate_finger(args.pressure, ratios, finger)?;
    Ok(FingerOutput {
        segments: est
            .segments
            .iter()
            .map(|s| SegmentOutput {
                pressure_curvature_per_m: s.pressure.curvature_per_m,
                resistance_curvature_per_m: Some(s.resistance.curvature_per_m),
                delta_curvature_per_m: Some(s.delta_curvature_per_m),
                held_back: Some(s.held_back),
            })
            .collect(),
        tip_m: [est.tip.x_m, est.tip.y_m],
    })
}
