//! The two-finger gripper: fingers, object placement, grasp cycle, strain
//! sensors and the serial board's ADC.
//!
//! Palm frame: finger a's base at x = −q/2, finger b's at x = +q/2, both
//! heading +y and bending toward each other. Finger b's own frame is the
//! mirror image of finger a's (each finger frame: base at the origin,
//! heading +y, bending toward +x).

use rand_chacha::ChaCha8Rng;
use softmesh_schema::ShapeClass;

use super::contact::{self, ContactSolution, Continuation, Obstacle};
use super::finger::FingerModel;
use super::noise::{gaussian, quantize, stream_rng, streams, symmetric, FirstOrderLag};
use super::scenario::{GraspScenario, GripperScenario, GripperSensors};

/// Largest ADC count (10 bits).
pub const ADC_MAX_COUNTS: u16 = 1023;
/// Resolution of the board's pressure column [kPa].
pub const PRESSURE_RESOLUTION_KPA: f64 = 0.1;

/// The true electrical parameters of one segment's strain sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentSensor {
    /// Unstretched resistance R0 [Ω].
    pub r0_ohm: f64,
    /// Share γ of the serpentine parallel to the stretch.
    pub gamma: f64,
    /// Lead resistance in series [Ω].
    pub lead_ohm: f64,
}

impl SegmentSensor {
    /// Resistance at sensor stretch `stretch`: a serpentine whose parallel
    /// part (share γ) keeps its volume (R ∝ λ²) and whose cross part
    /// (share 1 − γ) narrows (R ∝ 1/λ).
    pub fn resistance_ohm(&self, stretch: f64) -> f64 {
        self.r0_ohm * (self.gamma * stretch * stretch + (1.0 - self.gamma) / stretch)
            + self.lead_ohm
    }
}

/// An object placed between the fingers, in the palm frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlacedObject {
    pub shape: ShapeClass,
    /// Diameter or side [m].
    pub size_m: f64,
    pub centre_m: [f64; 2],
    pub orientation_rad: f64,
}

/// What the fingers truly do at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct FingerTruth {
    /// Centreline nodes in the finger frame [m].
    pub centreline_m: Vec<[f64; 2]>,
    /// Per segment: curvature the finger would have without contact [1/m].
    pub free_curvature_per_m: Vec<f64>,
    /// Per segment: actual centreline curvature [1/m].
    pub curvature_per_m: Vec<f64>,
    /// Per segment: an element of it touches the object.
    pub contact: Vec<bool>,
    /// Where the most distal loaded contact lies: its segment and its arc
    /// length from the base along the unstretched finger [m]; `None` free.
    pub contact_location: Option<(usize, f64)>,
    /// Per segment: strain-sensor stretch.
    pub stretch: Vec<f64>,
    /// Per segment: noiseless resistance [Ω].
    pub resistance_ohm: Vec<f64>,
    /// Deepest penetration the contact solver left [m] (≈ 0).
    pub penetration_m: f64,
}

/// One sample of the gripper board and the truth behind it.
#[derive(Debug, Clone, PartialEq)]
pub struct GripperSample {
    /// Board time [ms].
    pub t_ms: u64,
    /// ADC counts per finger, base to tip.
    pub counts: [Vec<u16>; 2],
    /// Pressure column [kPa] (0.1 kPa resolution).
    pub pressure_kpa: f64,
    /// True finger pressure [Pa].
    pub true_pressure_pa: f64,
    pub fingers: [FingerTruth; 2],
    pub object: Option<PlacedObject>,
}

/// The simulated gripper.
#[derive(Debug, Clone)]
pub struct Gripper {
    scenario: GripperScenario,
    seed: u64,
    fingers: [FingerModel; 2],
    sensors: [Vec<SegmentSensor>; 2],
    valve: FirstOrderLag,
    noise: ChaCha8Rng,
    /// Each finger's last solve and the object it was against.
    continuations: [Option<(PlacedObject, Continuation)>; 2],
}

impl Gripper {
    /// Builds the gripper, drawing its manufacturing spread from `seed` and
    /// this run's noise and object jitter from `run_seed`.
    pub fn new(scenario: &GripperScenario, seed: u64, run_seed: u64) -> Self {
        let build = |f: u64| {
            let mut rng = stream_rng(seed, streams::FINGER_BUILD + f);
            let model = FingerModel::build(&scenario.finger, scenario.contact_offset_m, &mut rng);
            let sensors = (0..scenario.finger.segments)
                .map(|_| SegmentSensor {
                    r0_ohm: scenario.finger.r0_ohm
                        * (1.0 + symmetric(&mut rng, scenario.finger.r0_spread)),
                    gamma: scenario.finger.gamma
                        + symmetric(&mut rng, scenario.finger.gamma_spread),
                    lead_ohm: scenario.finger.lead_ohm,
                })
                .collect::<Vec<_>>();
            (model, sensors)
        };
        let (model_a, sensors_a) = build(0);
        let (model_b, sensors_b) = build(1);
        Self {
            scenario: scenario.clone(),
            seed: run_seed,
            fingers: [model_a, model_b],
            sensors: [sensors_a, sensors_b],
            valve: FirstOrderLag::new(scenario.sensors.valve_lag_s),
            noise: stream_rng(run_seed, streams::GRIPPER_NOISE),
            continuations: [None, None],
        }
    }

    /// The scenario it runs.
    pub fn scenario(&self) -> &GripperScenario {
        &self.scenario
    }

    /// The true sensor parameters of finger `f` (0: a, 1: b), base to tip.
    pub fn segment_sensors(&self, finger: usize) -> &[SegmentSensor] {
        &self.sensors[finger]
    }

    /// The finger models (a, b).
    pub fn fingers(&self) -> &[FingerModel; 2] {
        &self.fingers
    }

    /// Samples the board at simulated time `t_s`.
    pub fn sample(&mut self, t_s: f64) -> GripperSample {
        let (object, command_kpa) = self.program_at(t_s);
        let pressure_pa = self.valve.update(t_s, command_kpa * 1000.0);
        let fingers = [0, 1].map(|f| {
            let from = match &self.continuations[f] {
                Some((previous, state)) if Some(previous) == object.as_ref() => Some(state),
                _ => None,
            };
            let (truth, state) = self.finger_truth_from(f, pressure_pa, object.as_ref(), from);
            (truth, object.map(|o| (o, state)))
        });
        let [(truth_a, next_a), (truth_b, next_b)] = fingers;
        self.continuations = [next_a, next_b];
        let fingers = [truth_a, truth_b];
        let counts = [0, 1].map(|f| self.read_counts(&fingers[f].resistance_ohm));
        let noisy_kpa = pressure_pa / 1000.0
            + gaussian(&mut self.noise, self.scenario.sensors.pressure_noise_kpa);
        GripperSample {
            t_ms: (t_s * 1000.0).round() as u64,
            counts,
            pressure_kpa: quantize(noisy_kpa, PRESSURE_RESOLUTION_KPA),
            true_pressure_pa: pressure_pa,
            fingers,
            object,
        }
    }

    /// The finger's true state at a pressure and object.
    pub fn finger_truth(
        &self,
        finger: usize,
        pressure_pa: f64,
        object: Option<&PlacedObject>,
    ) -> FingerTruth {
        self.finger_truth_from(finger, pressure_pa, object, None).0
    }

    /// [`Self::finger_truth`], continuing from an earlier solve against the
    /// same object (the quasi-static path of a grasp).
    fn finger_truth_from(
        &self,
        finger: usize,
        pressure_pa: f64,
        object: Option<&PlacedObject>,
        from: Option<&Continuation>,
    ) -> (FingerTruth, Continuation) {
        let model = &self.fingers[finger];
        let obstacle = object.map(|o| self.obstacle_in_finger_frame(finger, o));
        let (solution, state) =
            contact::solve_continued(model, pressure_pa, obstacle.as_ref(), from);
        let free = model.pose(
            model.free_bends(pressure_pa),
            model.axial_strain(pressure_pa),
        );
        let stretch = model.sensor_stretches(&solution.pose);
        let truth = FingerTruth {
            centreline_m: solution.pose.nodes.clone(),
            free_curvature_per_m: model.segment_curvatures(&free),
            curvature_per_m: model.segment_curvatures(&solution.pose),
            contact: segment_contacts(model, &solution),
            contact_location: distal_contact(model, &solution),
            resistance_ohm: stretch
                .iter()
                .zip(&self.sensors[finger])
                .map(|(&s, sensor)| sensor.resistance_ohm(s))
                .collect(),
            stretch,
            penetration_m: solution.penetration_m,
        };
        (truth, state)
    }

    /// The commanded pressure [kPa] and the object in place at `t_s`.
    pub fn program_at(&self, t_s: f64) -> (Option<PlacedObject>, f64) {
        let grasps = &self.scenario.grasps;
        let cycle: f64 = grasps.iter().map(GraspScenario::cycle_s).sum();
        let round = (t_s / cycle).floor();
        if round >= 1.0 && !self.scenario.repeat {
            return (None, 0.0);
        }
        let mut local = t_s - round * cycle;
        for (k, grasp) in grasps.iter().enumerate() {
            if local < grasp.cycle_s() {
                let instance = round as u64 * grasps.len() as u64 + k as u64;
                return self.grasp_phase(grasp, instance, local);
            }
            local -= grasp.cycle_s();
        }
        (None, 0.0)
    }

    fn grasp_phase(
        &self,
        grasp: &GraspScenario,
        instance: u64,
        local: f64,
    ) -> (Option<PlacedObject>, f64) {
        let object = self.place(grasp, instance);
        let p = grasp.pressure_kpa;
        let close_end = grasp.approach_s + grasp.close_s;
        let hold_end = close_end + grasp.hold_s;
        let open_end = hold_end + grasp.open_s;
        if local < grasp.approach_s {
            (Some(object), 0.0)
        } else if local < close_end {
            (Some(object), p * (local - grasp.approach_s) / grasp.close_s)
        } else if local < hold_end {
            (Some(object), p)
        } else if local < open_end {
            (Some(object), p * (1.0 - (local - hold_end) / grasp.open_s))
        } else {
            (None, 0.0)
        }
    }

    /// The object of repetition `instance`, with its placement jitter.
    fn place(&self, grasp: &GraspScenario, instance: u64) -> PlacedObject {
        let mut rng = stream_rng(self.seed, (streams::GRASP_JITTER << 32) | instance);
        let dx = symmetric(&mut rng, grasp.jitter_m);
        let dy = symmetric(&mut rng, grasp.jitter_m);
        PlacedObject {
            shape: grasp.shape,
            size_m: grasp.size_m,
            centre_m: [grasp.centre_m[0] + dx, grasp.centre_m[1] + dy],
            orientation_rad: grasp.orientation_rad,
        }
    }

    /// The object as seen from finger `f`'s own frame.
    pub fn obstacle_in_finger_frame(&self, finger: usize, object: &PlacedObject) -> Obstacle {
        let to_finger = |p: [f64; 2]| self.palm_to_finger(finger, p);
        match object.shape {
            ShapeClass::Circle => Obstacle::Circle {
                centre: to_finger(object.centre_m),
                radius: object.size_m / 2.0,
            },
            ShapeClass::Square | ShapeClass::Triangle => {
                let mut vertices: Vec<[f64; 2]> =
                    polygon_in_palm(object).into_iter().map(to_finger).collect();
                if finger == 1 {
                    // The mirror image of a counter-clockwise polygon runs clockwise.
                    vertices.reverse();
                }
                Obstacle::Polygon { vertices }
            }
        }
    }

    /// Palm-frame point → finger frame (finger b is mirrored).
    pub fn palm_to_finger(&self, finger: usize, p: [f64; 2]) -> [f64; 2] {
        let half = self.scenario.finger_spacing_m / 2.0;
        let local = if finger == 0 {
            [p[0] + half, p[1]]
        } else {
            [half - p[0], p[1]]
        };
        rotate(local, -self.scenario.inclination_rad)
    }

    /// Finger-frame point of finger `f` → palm frame.
    pub fn finger_to_palm(&self, finger: usize, p: [f64; 2]) -> [f64; 2] {
        let half = self.scenario.finger_spacing_m / 2.0;
        let tilted = rotate(p, self.scenario.inclination_rad);
        if finger == 0 {
            [tilted[0] - half, tilted[1]]
        } else {
            [half - tilted[0], tilted[1]]
        }
    }

    /// Noisy resistances through the divider, amplifier and ADC.
    fn read_counts(&mut self, resistances_ohm: &[f64]) -> Vec<u16> {
        let sigma = self.scenario.sensors.resistance_noise_mohm / 1000.0;
        resistances_ohm
            .iter()
            .map(|&r| adc_counts(&self.scenario.sensors, r + gaussian(&mut self.noise, sigma)))
            .collect()
    }
}

/// ADC counts of resistance `r_ohm`:
/// `counts = round((G·V_s·R/(R + R_f) + V_off) / V_ref · 1023)`, clamped.
pub fn adc_counts(board: &GripperSensors, r_ohm: f64) -> u16 {
    let sensor_v = board.supply_v * r_ohm / (r_ohm + board.divider_ohm);
    let adc_v = board.gain * sensor_v + board.offset_v;
    let counts = (adc_v / board.adc_reference_v * f64::from(ADC_MAX_COUNTS)).round();
    counts.clamp(0.0, f64::from(ADC_MAX_COUNTS)) as u16
}

/// Resistance that ADC count `counts` stands for (inverse of [`adc_counts`]).
pub fn resistance_of_counts(board: &GripperSensors, counts: u16) -> f64 {
    let adc_v = f64::from(counts) / f64::from(ADC_MAX_COUNTS) * board.adc_reference_v;
    let sensor_v = (adc_v - board.offset_v) / board.gain;
    board.divider_ohm * sensor_v / (board.supply_v - sensor_v)
}

/// Per segment: whether any loaded contact lies on it.
fn segment_contacts(model: &FingerModel, solution: &ContactSolution) -> Vec<bool> {
    let mut flags = vec![false; model.segments()];
    for c in &solution.contacts {
        flags[model.segment_of(c.element)] = true;
    }
    flags
}

/// The most distal loaded contact: its segment and arc length along the
/// unstretched finger (element index plus the fraction along it).
fn distal_contact(model: &FingerModel, solution: &ContactSolution) -> Option<(usize, f64)> {
    let element_m = model.segment_length_m() * model.segments() as f64 / model.elements() as f64;
    solution
        .contacts
        .iter()
        .map(|c| {
            (
                model.segment_of(c.element),
                (c.element as f64 + c.fraction) * element_m,
            )
        })
        .max_by(|a, b| a.1.total_cmp(&b.1))
}

/// Square or triangle vertices in the palm frame, counter-clockwise.
fn polygon_in_palm(object: &PlacedObject) -> Vec<[f64; 2]> {
    use std::f64::consts::PI;
    let (count, radius, first) = match object.shape {
        // Circumradius s/√2, first vertex at −135° (edges along the axes at 0 rad).
        ShapeClass::Square => (4, object.size_m / std::f64::consts::SQRT_2, -0.75 * PI),
        // Circumradius s/√3, first vertex at −90° (toward the palm at 0 rad).
        ShapeClass::Triangle => (3, object.size_m / 3f64.sqrt(), -0.5 * PI),
        ShapeClass::Circle => (0, 0.0, 0.0),
    };
    (0..count)
        .map(|k| {
            let angle = first + object.orientation_rad + 2.0 * PI * k as f64 / count as f64;
            [
                object.centre_m[0] + radius * angle.cos(),
                object.centre_m[1] + radius * angle.sin(),
            ]
        })
        .collect()
}

fn rotate(p: [f64; 2], angle: f64) -> [f64; 2] {
    let (s, c) = angle.sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1]]
}
