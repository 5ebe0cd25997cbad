//! A manipulator of stacked OSPJ joints: pressure programs, valve and
//! sensor dynamics, external loads, and the chain's true pose.

use rand_chacha::ChaCha8Rng;
use softmesh_schema::JointFrame;

use super::joint::{add, mat_mul, mat_vec, JointConfig, JointError, JointModel, Wrench, ACTUATORS};
use super::noise::{gaussian, quantize, stream_rng, streams, FirstOrderLag};
use super::scenario::{JointScenario, LoadEvent, ManipulatorScenario, PressureProgram};

/// What one actuator board measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardReading {
    /// CAN node.
    pub node: u8,
    /// Pressure reading [kPa] (before the frame's 0.01 kPa quantisation).
    pub pressure_kpa: f64,
    /// Range reading without the mounting offset [mm] (VL6180X resolution).
    pub range_mm: f64,
}

/// The true state of one joint.
#[derive(Debug, Clone, PartialEq)]
pub struct JointTruth {
    pub config: JointConfig,
    /// Actuator arc lengths [m].
    pub arc_lengths_m: [f64; ACTUATORS],
    /// Top-plate origin in the joint base frame [m].
    pub position_m: [f64; 3],
    /// Top-plate orientation, row-major.
    pub rotation: [[f64; 3]; 3],
    /// The external wrench the joint balances, at the top-plate centre with
    /// components in the joint's base frame (as the scenario's loads are
    /// given); [`super::truth::joint_wrench`] turns it into the top plate's
    /// frame.
    pub wrench: Wrench,
    /// Chamber pressures [Pa].
    pub chamber_pressure_pa: [f64; ACTUATORS],
    /// Noiseless laser distances (chords) including the mounting offset [m].
    pub laser_distance_m: [f64; ACTUATORS],
}

/// One sample of a joint's four boards and the truth behind it.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSample {
    pub readings: [BoardReading; ACTUATORS],
    pub truth: JointTruth,
}

/// One sample of every joint plus the chain.
#[derive(Debug, Clone, PartialEq)]
pub struct ManipulatorSample {
    pub joints: Vec<JointSample>,
    /// Each joint's top plate in the chain base frame.
    pub frames: Vec<JointFrame>,
    /// The end effector (last plate's far side).
    pub tip: JointFrame,
}

/// A joint with its sensor dynamics.
#[derive(Debug, Clone)]
struct JointRuntime {
    scenario: JointScenario,
    model: JointModel,
    valves: [FirstOrderLag; ACTUATORS],
    pressure_sensors: [FirstOrderLag; ACTUATORS],
    range_sensors: [FirstOrderLag; ACTUATORS],
    noise: ChaCha8Rng,
    last: JointConfig,
}

/// The simulated manipulator.
#[derive(Debug, Clone)]
pub struct Manipulator {
    scenario: ManipulatorScenario,
    joints: Vec<JointRuntime>,
}

impl Manipulator {
    /// Builds every joint, drawing its spread from `seed` and this run's
    /// noise from `run_seed`.
    pub fn new(scenario: &ManipulatorScenario, seed: u64, run_seed: u64) -> Self {
        let sensors = &scenario.sensors;
        let joints = scenario
            .joints
            .iter()
            .enumerate()
            .map(|(j, js)| {
                let mut build_rng = stream_rng(seed, streams::JOINT_BUILD + j as u64);
                let model = JointModel::build(js, sensors, &mut build_rng);
                JointRuntime {
                    scenario: js.clone(),
                    last: JointConfig::straight(model.rest_length_m()),
                    model,
                    valves: [(); ACTUATORS].map(|_| FirstOrderLag::new(sensors.valve_lag_s)),
                    pressure_sensors: [(); ACTUATORS]
                        .map(|_| FirstOrderLag::new(sensors.pressure_lag_s)),
                    range_sensors: [(); ACTUATORS].map(|_| FirstOrderLag::new(sensors.range_lag_s)),
                    noise: stream_rng(run_seed, streams::JOINT_NOISE + j as u64),
                }
            })
            .collect();
        Self {
            scenario: scenario.clone(),
            joints,
        }
    }

    /// The scenario it runs.
    pub fn scenario(&self) -> &ManipulatorScenario {
        &self.scenario
    }

    /// The built joints, base to tip.
    pub fn models(&self) -> impl Iterator<Item = &JointModel> {
        self.joints.iter().map(|j| &j.model)
    }

    /// Samples every joint at simulated time `t_s`.
    pub fn sample(&mut self, t_s: f64) -> Result<ManipulatorSample, JointError> {
        let loads: Vec<Wrench> = self
            .joints
            .iter()
            .map(|j| load_at(&self.scenario.loads, &j.scenario.device, t_s))
            .collect();
        let sensors = self.scenario.sensors.clone();
        let mut samples = Vec::with_capacity(self.joints.len());
        for (joint, load) in self.joints.iter_mut().zip(loads) {
            samples.push(sample_joint(joint, &sensors, t_s, load)?);
        }
        let (frames, tip) = chain_frames(&samples, self.scenario.plate_offset_m);
        Ok(ManipulatorSample {
            joints: samples,
            frames,
            tip,
        })
    }
}

fn sample_joint(
    joint: &mut JointRuntime,
    sensors: &super::scenario::JointSensors,
    t_s: f64,
    wrench: Wrench,
) -> Result<JointSample, JointError> {
    let chamber_pressure_pa: [f64; ACTUATORS] = std::array::from_fn(|i| {
        let command = commanded_kpa(&joint.scenario.actuators[i], t_s) * 1000.0;
        joint.valves[i].update(t_s, command)
    });
    let config = joint
        .model
        .equilibrium(&chamber_pressure_pa, &wrench, joint.last)?;
    joint.last = config;
    let (position_m, rotation) = joint.model.plate_pose(&config);
    let laser_distance_m = joint.model.laser_distances(&config);
    let builds = *joint.model.actuators();
    let readings = std::array::from_fn(|i| {
        let pressure = joint.pressure_sensors[i].update(t_s, chamber_pressure_pa[i] / 1000.0);
        let range_m =
            joint.range_sensors[i].update(t_s, laser_distance_m[i] - builds[i].range_offset_m);
        let range_mm = range_m * 1000.0 + gaussian(&mut joint.noise, sensors.range_noise_mm);
        BoardReading {
            node: joint.scenario.first_node + i as u8,
            pressure_kpa: pressure + gaussian(&mut joint.noise, sensors.pressure_noise_kpa),
            range_mm: quantize(range_mm, sensors.range_resolution_mm).max(0.0),
        }
    });
    Ok(JointSample {
        readings,
        truth: JointTruth {
            config,
            arc_lengths_m: joint.model.arc_lengths(&config),
            position_m,
            rotation,
            wrench,
            chamber_pressure_pa,
            laser_distance_m,
        },
    })
}

/// Each joint's top-plate frame and the tip, composing joint transforms and
/// the plate offset after each joint.
fn chain_frames(samples: &[JointSample], plate_offset_m: f64) -> (Vec<JointFrame>, JointFrame) {
    let mut base = JointFrame::IDENTITY;
    let mut frames = Vec::with_capacity(samples.len());
    for sample in samples {
        let plate = JointFrame {
            position_m: add(
                base.position_m,
                mat_vec(&base.rotation, sample.truth.position_m),
            ),
            rotation: mat_mul(&base.rotation, &sample.truth.rotation),
        };
        frames.push(plate);
        base = JointFrame {
            position_m: add(
                plate.position_m,
                mat_vec(&plate.rotation, [0.0, 0.0, plate_offset_m]),
            ),
            rotation: plate.rotation,
        };
    }
    (frames, base)
}

/// Commanded pressure of a program at `t_s` [kPa].
pub fn commanded_kpa(program: &PressureProgram, t_s: f64) -> f64 {
    use std::f64::consts::TAU;
    let value = program.mean_kpa
        + program
            .sines
            .iter()
            .map(|s| s.amplitude_kpa * (TAU * t_s / s.period_s + s.phase_rad).sin())
            .sum::<f64>();
    value.clamp(program.min_kpa, program.max_kpa)
}

/// The summed load on joint `device` at `t_s` (trapezoidal profiles).
pub fn load_at(loads: &[LoadEvent], device: &str, t_s: f64) -> Wrench {
    loads
        .iter()
        .filter(|l| l.joint == device)
        .fold(Wrench::default(), |acc, l| {
            let w = load_weight(l, t_s);
            Wrench {
                force_z_n: acc.force_z_n + w * l.force_z_n,
                torque_x_nm: acc.torque_x_nm + w * l.torque_x_nm,
                torque_y_nm: acc.torque_y_nm + w * l.torque_y_nm,
            }
        })
}

/// 0..1: how much of a load is applied at `t_s` (smooth-step ramps).
fn load_weight(load: &LoadEvent, t_s: f64) -> f64 {
    let t_s = match load.every_s {
        Some(every) if t_s > load.start_s => load.start_s + (t_s - load.start_s) % every,
        _ => t_s,
    };
    let up_end = load.start_s + load.ramp_s;
    let down_start = up_end + load.duration_s;
    let down_end = down_start + load.ramp_s;
    let smooth = |x: f64| {
        let x = x.clamp(0.0, 1.0);
        x * x * (3.0 - 2.0 * x)
    };
    if t_s < load.start_s || t_s >= down_end {
        0.0
    } else if t_s < up_end {
        smooth((t_s - load.start_s) / load.ramp_s)
    } else if t_s < down_start {
        1.0
    } else {
        1.0 - smooth((t_s - down_start) / load.ramp_s)
    }
}
