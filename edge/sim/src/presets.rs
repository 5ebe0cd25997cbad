//! Built-in scenarios.
//!
//! - `demo`: a two-joint manipulator (nodes 1–8) following smooth
//!   sinusoidal pressure programs within 0–40 kPa, with a recurring weight,
//!   pull and torque, plus the gripper grasping circles, squares and
//!   triangles of several sizes (close 0 → 30 kPa over 1 s, hold 2 s, open);
//!   runs forever.
//! - `joint`: one joint (nodes 1–4) with the same kind of program and loads.
//! - `gripper`: the gripper alone.
//! - `paper`: `demo` under paper-like loads, about ±20 N and ±0.5 N·m
//!   ([`super::paper_scenario`]).

use softmesh_schema::ShapeClass;

use super::scenario::{
    GraspScenario, GripperScenario, JointScenario, JointSensors, LoadEvent, ManipulatorScenario,
    PressureProgram, Rates, Scenario, ScenarioError, Sine,
};

/// Names of the presets.
pub const PRESETS: [&str; 4] = ["demo", "joint", "gripper", "paper"];

/// The preset called `name`.
pub fn preset(name: &str) -> Result<Scenario, ScenarioError> {
    let scenario = match name {
        "demo" => Scenario {
            seed: 2024,
            run_seed: None,
            duration_s: None,
            rates: Rates::default(),
            manipulator: Some(manipulator(2)),
            gripper: Some(gripper()),
        },
        "paper" => Scenario {
            seed: 2024,
            run_seed: None,
            duration_s: None,
            rates: Rates::default(),
            manipulator: Some(ManipulatorScenario {
                loads: super::paper_scenario::paper_loads(2),
                ..manipulator(2)
            }),
            gripper: Some(gripper()),
        },
        "joint" => Scenario {
            seed: 7,
            run_seed: None,
            duration_s: None,
            rates: Rates::default(),
            manipulator: Some(manipulator(1)),
            gripper: None,
        },
        "gripper" => Scenario {
            seed: 11,
            run_seed: None,
            duration_s: None,
            rates: Rates::default(),
            manipulator: None,
            gripper: Some(gripper()),
        },
        other => return Err(ScenarioError::UnknownPreset(other.to_owned())),
    };
    scenario.validate()?;
    Ok(scenario)
}

/// `joints` stacked joints with phase-shifted programs and recurring loads.
fn manipulator(joints: usize) -> ManipulatorScenario {
    let joint_list: Vec<JointScenario> = (0..joints)
        .map(|j| JointScenario {
            device: format!("j{}", j + 1),
            first_node: 1 + 4 * j as u8,
            pitch_diameter_m: std::f64::consts::SQRT_2 * 0.041,
            rest_length_m: 0.050,
            stiffness_spread: 0.10,
            bend_nonuniformity: 0.2,
            range_offset_mm: 4.0,
            range_offset_spread_mm: 1.0,
            actuators: (0..4).map(|i| program(j, i)).collect(),
        })
        .collect();
    let mut loads = vec![LoadEvent {
        joint: "j1".into(),
        start_s: 6.0,
        duration_s: 3.0,
        ramp_s: 0.5,
        force_z_n: 6.0,
        torque_x_nm: 0.0,
        torque_y_nm: 0.0,
        every_s: Some(30.0),
    }];
    loads.push(LoadEvent {
        joint: "j1".into(),
        start_s: 18.0,
        duration_s: 2.0,
        ramp_s: 0.5,
        force_z_n: -4.0,
        torque_x_nm: 0.08,
        torque_y_nm: 0.0,
        every_s: Some(30.0),
    });
    let last = format!("j{joints}");
    loads.push(LoadEvent {
        joint: last,
        start_s: 12.0,
        duration_s: 3.0,
        ramp_s: 0.8,
        force_z_n: 2.0,
        torque_x_nm: 0.0,
        torque_y_nm: -0.1,
        every_s: Some(30.0),
    });
    ManipulatorScenario {
        device: "arm".into(),
        plate_offset_m: 0.010,
        joints: joint_list,
        loads,
        sensors: JointSensors::default(),
    }
}

/// Actuator `i` of joint `j`: 20 kPa ± two sinusoids, phase-shifted by
/// actuator angle so the joint sweeps around while it breathes.
fn program(j: usize, i: usize) -> PressureProgram {
    let psi = std::f64::consts::FRAC_PI_2 * i as f64;
    let shift = 0.9 * j as f64;
    PressureProgram {
        mean_kpa: 20.0,
        sines: vec![
            Sine {
                amplitude_kpa: 13.0,
                period_s: 9.0 + 2.0 * j as f64,
                phase_rad: psi + shift,
            },
            Sine {
                amplitude_kpa: 6.0,
                period_s: 23.0,
                phase_rad: shift,
            },
        ],
        min_kpa: 0.0,
        max_kpa: 40.0,
    }
}

/// The gripper with a cycle of three shapes in several sizes.
fn gripper() -> GripperScenario {
    let grasp = |shape, size_m: f64, y: f64, orientation_rad: f64| GraspScenario {
        shape,
        size_m,
        centre_m: [0.0, y],
        orientation_rad,
        jitter_m: 0.001,
        pressure_kpa: 30.0,
        approach_s: 0.3,
        close_s: 1.0,
        hold_s: 2.0,
        open_s: 0.5,
        clear_s: 0.7,
    };
    GripperScenario {
        device: "gripper".into(),
        fingers: ["finger_a".into(), "finger_b".into()],
        finger_spacing_m: 0.070,
        inclination_rad: 0.0,
        contact_offset_m: 0.0,
        finger: Default::default(),
        sensors: Default::default(),
        grasps: vec![
            grasp(ShapeClass::Circle, 0.056, 0.080, 0.0),
            grasp(ShapeClass::Square, 0.050, 0.080, 0.0),
            grasp(ShapeClass::Triangle, 0.060, 0.085, 0.0),
            grasp(ShapeClass::Circle, 0.064, 0.070, 0.0),
            grasp(ShapeClass::Square, 0.044, 0.090, 0.0),
            grasp(ShapeClass::Triangle, 0.052, 0.090, 0.0),
            grasp(ShapeClass::Circle, 0.048, 0.092, 0.0),
        ],
        repeat: true,
    }
}
