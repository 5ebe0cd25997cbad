//! Behaviour tests of the simulated robot.

use softmesh_schema::{ShapeClass, Validate};

use super::contact::{self, Obstacle};
use super::gripper::{adc_counts, resistance_of_counts, Gripper, PlacedObject};
use super::joint::{JointConfig, JointModel, Wrench};
use super::manipulator::Manipulator;
use super::noise::stream_rng;
use super::scenario::{JointSensors, Scenario};
use super::*;
use softmesh_codec::can::CanDecoder;
use softmesh_codec::source::{SourceEvent, TruthMessage};

const START_NS: u64 = 1_700_000_000_000_000_000;

fn fast() -> SimOptions {
    SimOptions { start_ns: START_NS }
}

/// The demo preset, shortened to `duration_s` and reseeded.
fn short_demo(seed: u64, duration_s: f64) -> Scenario {
    let mut scenario = presets::preset("demo").unwrap();
    scenario.seed = seed;
    scenario.duration_s = Some(duration_s);
    scenario
}

/// Every event and wire record of a whole run.
fn run(
    scenario: Scenario,
) -> (
    Vec<SourceEvent>,
    Vec<softmesh_codec::can::CanFrame>,
    Vec<String>,
) {
    let mut robot = SimRobot::new(scenario, fast()).unwrap();
    let (mut events, mut frames, mut lines) = (Vec::new(), Vec::new(), Vec::new());
    while robot.step(&mut events).unwrap() {
        frames.extend_from_slice(robot.frames());
        lines.extend_from_slice(robot.lines());
    }
    (events, frames, lines)
}

fn demo_gripper(seed: u64) -> Gripper {
    let scenario = presets::preset("demo").unwrap();
    Gripper::new(scenario.gripper.as_ref().unwrap(), seed, seed)
}

fn object(shape: ShapeClass, size_m: f64, centre_m: [f64; 2]) -> PlacedObject {
    PlacedObject {
        shape,
        size_m,
        centre_m,
        orientation_rad: 0.0,
    }
}

#[test]
fn same_seed_gives_identical_events_and_wire_data() {
    let first = run(short_demo(42, 1.0));
    let second = run(short_demo(42, 1.0));
    assert!(first.0.len() > 1000, "{} events", first.0.len());
    assert_eq!(first, second);
}

#[test]
fn different_seed_gives_different_events() {
    let (a, _, _) = run(short_demo(1, 0.3));
    let (b, _, _) = run(short_demo(2, 0.3));
    assert_eq!(a.len(), b.len());
    assert_ne!(a, b);
}

#[test]
fn free_finger_bends_more_with_pressure_and_not_uniformly() {
    let gripper = demo_gripper(3);
    let mut last_total = 0.0;
    for kpa in [5.0, 10.0, 20.0, 30.0] {
        let truth = gripper.finger_truth(0, kpa * 1000.0, None);
        let total: f64 = truth.curvature_per_m.iter().sum();
        assert!(total > last_total, "{kpa} kPa: {total} after {last_total}");
        last_total = total;
        let (lo, hi) = truth
            .curvature_per_m
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), &k| {
                (lo.min(k), hi.max(k))
            });
        // Near-constant but not constant: 0.1 %–30 % spread between segments.
        let spread = (hi - lo) / hi;
        assert!(
            (1e-3..0.3).contains(&spread),
            "{kpa} kPa: curvatures {:?}",
            truth.curvature_per_m
        );
        assert!(truth.contact.iter().all(|&c| !c));
    }
}

#[test]
fn circle_contact_lowers_touching_segment_stretch_without_penetration() {
    let gripper = demo_gripper(4);
    let circle = object(ShapeClass::Circle, 0.056, [0.0, 0.080]);
    let mut touched = false;
    for kpa in (0..=30).step_by(2) {
        let p = f64::from(kpa) * 1000.0;
        for finger in 0..2 {
            let free = gripper.finger_truth(finger, p, None);
            let held = gripper.finger_truth(finger, p, Some(&circle));
            assert!(
                held.penetration_m <= 1e-7,
                "{kpa} kPa: {}",
                held.penetration_m
            );
            assert_outside(&gripper, finger, &held.centreline_m, &circle);
            // Just after touching the drop is small; at full pressure it is clear.
            let margin = if kpa == 30 { 2e-4 } else { 1e-9 };
            for s in 0..3 {
                if held.contact[s] {
                    touched = true;
                    assert!(
                        held.stretch[s] < free.stretch[s] - margin,
                        "{kpa} kPa segment {s}: {} vs free {}",
                        held.stretch[s],
                        free.stretch[s]
                    );
                }
                assert!(held.stretch[s] <= free.stretch[s] + 1e-12);
            }
        }
    }
    assert!(touched, "the circle was never touched");
}

#[test]
fn the_truth_contact_is_the_most_distal_loaded_contact_and_holds_back_every_segment_before_it() {
    let gripper = demo_gripper(4);
    let circle = object(ShapeClass::Circle, 0.056, [0.0, 0.080]);
    let stamp = || softmesh_schema::Stamp::new(softmesh_schema::SourceId::new("t").unwrap(), 0, 0);
    let free = truth::contact_state(stamp(), &gripper.finger_truth(0, 30_000.0, None));
    assert_eq!(
        (free.contact_segment, free.contact_position_m),
        (None, None)
    );
    assert_eq!(free.segments_held_back, [false; 3]);
    let held = gripper.finger_truth(0, 30_000.0, Some(&circle));
    let (segment, position) = held.contact_location.expect("the circle is touched");
    // The most distal segment with a contact on it, and a position inside it.
    assert_eq!(Some(segment), held.contact.iter().rposition(|&c| c));
    let l = gripper.fingers()[0].segment_length_m();
    assert!(
        position > segment as f64 * l - 1e-12 && position <= (segment + 1) as f64 * l + 1e-12,
        "{position} in segment {segment}"
    );
    let state = truth::contact_state(stamp(), &held);
    assert_eq!(state.contact_segment, Some(segment as u8));
    assert_eq!(state.contact_position_m, Some(position));
    let expected: Vec<bool> = (0..3).map(|i| i <= segment).collect();
    assert_eq!(state.segments_held_back, expected);
    assert!(state.validate().is_ok());
}

/// Every centreline point (the contact surface: offset 0) lies outside.
fn assert_outside(gripper: &Gripper, finger: usize, points: &[[f64; 2]], object: &PlacedObject) {
    let obstacle = gripper.obstacle_in_finger_frame(finger, object);
    for p in points {
        let (gap, _) = obstacle.signed_distance(*p);
        assert!(gap >= -1e-7, "point {p:?} is {gap} m inside {object:?}");
    }
}

#[test]
fn finger_never_penetrates_squares_triangles_or_circles() {
    let gripper = demo_gripper(5);
    let shapes = [
        (ShapeClass::Square, 0.050, [0.0, 0.080], 0.0),
        (ShapeClass::Square, 0.046, [0.001, 0.085], 0.4),
        (ShapeClass::Triangle, 0.060, [0.0, 0.085], 0.0),
        (
            ShapeClass::Triangle,
            0.056,
            [-0.002, 0.088],
            std::f64::consts::PI,
        ),
        (ShapeClass::Circle, 0.064, [0.0, 0.070], 0.0),
    ];
    for (shape, size_m, centre_m, orientation_rad) in shapes {
        let placed = PlacedObject {
            shape,
            size_m,
            centre_m,
            orientation_rad,
        };
        for kpa in [12.0, 24.0, 30.0] {
            for finger in 0..2 {
                let held = gripper.finger_truth(finger, kpa * 1000.0, Some(&placed));
                assert!(
                    held.penetration_m <= 1e-7,
                    "{placed:?} at {kpa} kPa: {}",
                    held.penetration_m
                );
                let obstacle = gripper.obstacle_in_finger_frame(finger, &placed);
                assert_no_corner_inside_finger(&obstacle, &held.centreline_m);
                assert_outside(&gripper, finger, &held.centreline_m, &placed);
            }
        }
    }
}

/// No object corner lies on the finger's far side of its surface polyline.
fn assert_no_corner_inside_finger(obstacle: &Obstacle, surface: &[[f64; 2]]) {
    for corner in obstacle.corners() {
        for pair in surface.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            let along = [b[0] - a[0], b[1] - a[1]];
            let len2 = along[0] * along[0] + along[1] * along[1];
            let t = ((corner[0] - a[0]) * along[0] + (corner[1] - a[1]) * along[1]) / len2;
            if (0.0..=1.0).contains(&t) {
                let inward = [along[1], -along[0]];
                let side =
                    ((corner[0] - a[0]) * inward[0] + (corner[1] - a[1]) * inward[1]) / len2.sqrt();
                assert!(
                    !(-0.005..-1e-7).contains(&side),
                    "corner {corner:?} is {side} m behind the finger"
                );
            }
        }
    }
}

#[test]
fn shapes_give_distinguishable_resistance_patterns() {
    let gripper = demo_gripper(6);
    let pattern = |shape| {
        let placed = object(shape, 0.056, [0.0, 0.078]);
        let mut r = gripper
            .finger_truth(0, 30_000.0, Some(&placed))
            .resistance_ohm;
        r.extend(
            gripper
                .finger_truth(1, 30_000.0, Some(&placed))
                .resistance_ohm,
        );
        r
    };
    let patterns = [ShapeClass::Circle, ShapeClass::Square, ShapeClass::Triangle].map(pattern);
    let board = &presets::preset("demo").unwrap().gripper.unwrap().sensors;
    let counts = |r: &Vec<f64>| {
        r.iter()
            .map(|&r| i32::from(adc_counts(board, r)))
            .collect::<Vec<_>>()
    };
    // Noise is ≈ 0.5 count: patterns must differ by several counts somewhere.
    for i in 0..3 {
        for j in i + 1..3 {
            let (a, b) = (counts(&patterns[i]), counts(&patterns[j]));
            let largest = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).max().unwrap();
            assert!(largest >= 4, "patterns {i} and {j}: counts {a:?} vs {b:?}");
        }
    }
}

#[test]
fn joint_lengths_and_bends_stay_in_range_over_the_demo() {
    let scenario = presets::preset("demo").unwrap();
    let mut manipulator = Manipulator::new(
        scenario.manipulator.as_ref().unwrap(),
        scenario.seed,
        scenario.seed,
    );
    let (mut shortest, mut longest, mut widest) = (f64::INFINITY, 0.0f64, 0.0f64);
    for k in 0..3000 {
        let sample = manipulator.sample(f64::from(k) * 0.02).unwrap();
        for joint in &sample.joints {
            for &l in &joint.truth.arc_lengths_m {
                shortest = shortest.min(l);
                longest = longest.max(l);
            }
            widest = widest.max(joint.truth.config.bend_rad());
        }
    }
    assert!(
        shortest >= 0.025 && longest <= 0.075,
        "lengths {shortest}..{longest}"
    );
    assert!(widest <= 30f64.to_radians(), "bend {widest}");
    // The program actually moves the joints.
    assert!(
        longest - shortest > 0.005 && widest > 0.05,
        "{shortest}..{longest}, {widest}"
    );
}

#[test]
fn can_frames_decode_back_within_quantisation_of_the_readings() {
    let scenario = short_demo(8, 1.0);
    let mut robot = SimRobot::new(scenario.clone(), fast()).unwrap();
    let mapping = robot.can_mapping().unwrap().clone();
    let mut decoder = CanDecoder::new("check", mapping.clone());
    let mut manipulator = Manipulator::new(
        scenario.manipulator.as_ref().unwrap(),
        scenario.seed,
        scenario.seed,
    );
    let mut decoded = Vec::new();
    for k in 0..50 {
        let sample = manipulator.sample(f64::from(k) * 0.01).unwrap();
        for reading in sample.joints.iter().flat_map(|j| j.readings.iter()) {
            let frame = wire::board_frame(reading, k as u8, START_NS);
            decoded.clear();
            decoder.decode(&frame, None, &mut decoded);
            let [SourceEvent::Actuator { sample: got, .. }] = decoded.as_slice() else {
                panic!("unexpected events {decoded:?}");
            };
            let offset_mm = mapping
                .board(reading.node)
                .unwrap()
                .calibration
                .range_offset_mm;
            let pressure_kpa = f64::from(got.pressure_pa) / 1000.0;
            let chord_mm = f64::from(got.range_m) * 1000.0;
            assert!(
                (pressure_kpa - reading.pressure_kpa).abs() <= 0.005 + 1e-4,
                "{pressure_kpa} vs {reading:?}"
            );
            assert!(
                (chord_mm - (reading.range_mm + offset_mm)).abs() <= 0.005 + 1e-4,
                "{chord_mm} vs {reading:?}"
            );
        }
    }
    // And the robot's own events went through the same decoder.
    let mut events = Vec::new();
    robot.step(&mut events).unwrap();
    assert!(events.iter().any(|e| matches!(e, SourceEvent::Actuator { sample, .. } if sample.stamp.source.as_str().starts_with("ospj-"))));
}

#[test]
fn serial_lines_decode_back_within_one_adc_count_of_true_resistance() {
    let mut scenario = short_demo(9, 3.0);
    let gripper_scenario = scenario.gripper.as_mut().unwrap();
    gripper_scenario.sensors.resistance_noise_mohm = 0.0;
    gripper_scenario.sensors.pressure_noise_kpa = 0.0;
    let board = gripper_scenario.sensors.clone();
    let mut gripper = Gripper::new(
        scenario.gripper.as_ref().unwrap(),
        scenario.seed,
        scenario.seed,
    );
    let mut robot = SimRobot::new(scenario, fast()).unwrap();
    let mut events = Vec::new();
    let mut rows = 0;
    while robot.step(&mut events).unwrap() {
        if robot.lines().is_empty() {
            continue;
        }
        let t_s = (robot
            .lines()
            .last()
            .unwrap()
            .split(',')
            .next()
            .unwrap()
            .parse::<f64>()
            .unwrap())
            / 1000.0;
        let truth = gripper.sample(t_s);
        let decoded: Vec<&softmesh_schema::ResistanceSample> = events
            .iter()
            .filter_map(|e| match e {
                SourceEvent::Resistance { sample, .. } => Some(sample),
                _ => None,
            })
            .collect();
        assert_eq!(decoded.len(), 2, "{events:?}");
        for (finger, sample) in decoded.iter().enumerate() {
            assert!((f64::from(sample.pressure_pa) - truth.true_pressure_pa).abs() <= 50.0 + 1e-3);
            for (s, &r) in sample.resistances_ohm.iter().enumerate() {
                let counts = truth.counts[finger][s];
                let step =
                    resistance_of_counts(&board, counts + 1) - resistance_of_counts(&board, counts);
                let exact = truth.fingers[finger].resistance_ohm[s];
                assert!(
                    (f64::from(r) - exact).abs() <= 0.5 * step + 1e-5,
                    "{r} vs {exact} (count {step} Ω)"
                );
            }
        }
        rows += 1;
        events.clear();
    }
    assert!(rows >= 100, "{rows} rows");
}

/// MODELS.md's joint force F_z from pressures and laser chords (test-only
/// reference implementation of the estimator's closed forms).
fn models_force_z(pressures_pa: &[f64; 4], chords_m: &[f64; 4], pitch_diameter_m: f64) -> f64 {
    let psi = |i: usize| std::f64::consts::FRAC_PI_2 * i as f64;
    let mean = chords_m.iter().sum::<f64>() / 4.0;
    let u = -0.5 * (0..4).map(|i| chords_m[i] * psi(i).cos()).sum::<f64>();
    let v = -0.5 * (0..4).map(|i| chords_m[i] * psi(i).sin()).sum::<f64>();
    let kappa_m = 2.0 / pitch_diameter_m * u.hypot(v) / mean;
    let beta = (kappa_m * mean).atan();
    let correction = if beta > 1e-9 { beta / beta.tan() } else { 1.0 };
    let (a, b) = (9.35, 31.27);
    let area_mm2 = 3f64.sqrt() * (2.0 * a * a + 5.0 * a * b + 2.0 * b * b) / 6.0;
    let attenuation = 0.971 - 0.0188 * beta.to_degrees();
    (0..4)
        .map(|i| {
            let dl = chords_m[i] * correction * 1000.0 - 50.0;
            let k = 2.7148 + 0.0511 * dl + 0.0005 * dl * dl;
            attenuation * area_mm2 * pressures_pa[i] / 1e6 - k * dl
        })
        .sum()
}

#[test]
fn models_force_from_noiseless_readings_differs_from_the_true_load() {
    let scenario = presets::preset("joint").unwrap();
    let js = &scenario.manipulator.as_ref().unwrap().joints[0];
    let model = JointModel::build(js, &JointSensors::default(), &mut stream_rng(21, 0));
    let d_s = js.pitch_diameter_m;
    let mut errors = Vec::new();
    for (pressures_kpa, force_z_n) in [
        ([20.0, 20.0, 20.0, 20.0], 5.0),
        ([30.0, 10.0, 20.0, 25.0], 0.0),
        ([35.0, 35.0, 5.0, 5.0], -3.0),
    ] {
        let pressures_pa = pressures_kpa.map(|p: f64| p * 1000.0);
        let load = Wrench {
            force_z_n,
            ..Wrench::default()
        };
        let config = model
            .equilibrium(&pressures_pa, &load, JointConfig::straight(0.05))
            .unwrap();
        let chords = model.laser_distances(&config);
        let estimate = models_force_z(&pressures_pa, &chords, d_s);
        // Close enough to be the same physics, different enough to be a real error.
        let error = estimate - force_z_n;
        assert!(
            error.abs() < 15.0,
            "{pressures_kpa:?}: estimate {estimate} N vs {force_z_n} N"
        );
        errors.push(error);
    }
    assert!(errors.iter().all(|e| e.abs() > 0.05), "errors {errors:?}");
}

#[test]
fn laser_reads_the_chord_formula_only_for_an_ideal_joint() {
    let scenario = presets::preset("joint").unwrap();
    let mut js = scenario.manipulator.as_ref().unwrap().joints[0].clone();
    js.bend_nonuniformity = 0.0;
    let ideal_sensors = JointSensors {
        beam_tilt_rad: 0.0,
        ..JointSensors::default()
    };
    let ideal = JointModel::build(&js, &ideal_sensors, &mut stream_rng(1, 0));
    let config = JointConfig {
        length_m: 0.055,
        bend: [0.2, -0.1],
    };
    let beta = config.bend_rad();
    for (l, chord) in ideal
        .arc_lengths(&config)
        .iter()
        .zip(ideal.laser_distances(&config))
    {
        assert!(
            (chord - l * beta.tan() / beta).abs() < 1e-12,
            "{chord} vs {l}"
        );
    }
    js.bend_nonuniformity = 0.3;
    let real = JointModel::build(&js, &JointSensors::default(), &mut stream_rng(1, 0));
    let differs = real
        .arc_lengths(&config)
        .iter()
        .zip(real.laser_distances(&config))
        .any(|(l, chord)| (chord - l * beta.tan() / beta).abs() > 1e-5);
    assert!(differs);
}

#[test]
fn truth_messages_are_valid_and_cover_every_device() {
    let (events, _, _) = run(short_demo(10, 0.2));
    let mut seen = std::collections::BTreeSet::new();
    for event in &events {
        match event {
            SourceEvent::Truth(truth) => {
                let valid = match &truth.message {
                    TruthMessage::Pose(m) => m.validate(),
                    TruthMessage::Wrench(m) => m.validate(),
                    TruthMessage::Shape(m) => m.validate(),
                    TruthMessage::Contact(m) => m.validate(),
                    TruthMessage::Grasp(m) => m.validate(),
                    TruthMessage::Chain(m) => m.validate(),
                };
                assert!(valid.is_ok(), "{truth:?}: {valid:?}");
                seen.insert((truth.device.clone(), truth.message.kind().as_str()));
            }
            SourceEvent::Actuator { sample, .. } => assert!(sample.validate().is_ok()),
            SourceEvent::Resistance { sample, .. } => assert!(sample.validate().is_ok()),
            other => panic!("unexpected event {other:?}"),
        }
    }
    for expected in [
        ("j1", "pose"),
        ("j2", "wrench"),
        ("arm", "chain"),
        ("gripper.finger_a", "shape"),
        ("gripper.finger_b", "shape"),
        ("gripper.finger_a", "contact"),
        ("gripper.finger_b", "contact"),
        ("gripper", "grasp"),
    ] {
        assert!(
            seen.contains(&(expected.0.to_owned(), expected.1)),
            "no {expected:?} in {seen:?}"
        );
    }
}

#[test]
fn first_serial_line_is_the_board_header() {
    let (_, frames, lines) = run(short_demo(11, 0.1));
    assert_eq!(lines[0], "t_ms,a1,a2,a3,b1,b2,b3,pressure");
    assert_eq!(lines.len(), 1 + 6);
    assert_eq!(frames.len(), 8 * 11);
    assert!(frames
        .iter()
        .all(|f| (0x101..=0x108).contains(&f.id) && f.len == 6));
}

#[test]
fn scenarios_parse_from_toml_and_reject_unknown_keys() {
    let text = r#"
        seed = 3
        duration_s = 2.0
        [manipulator]
        [[manipulator.joints]]
        device = "j1"
        first_node = 5
        actuators = [{ mean_kpa = 10.0, sines = [{ amplitude_kpa = 5.0, period_s = 2.0 }] }, {}, {}, {}]
        [[manipulator.loads]]
        joint = "j1"
        start_s = 0.5
        duration_s = 1.0
        force_z_n = 2.0
    "#;
    let scenario = Scenario::from_toml(text).unwrap();
    assert_eq!(
        scenario.manipulator.as_ref().unwrap().joints[0].first_node,
        5
    );
    let (events, _, _) = run(scenario);
    assert!(events.iter().any(|e| matches!(e, SourceEvent::Actuator { sample, .. } if sample.stamp.source.as_str() == "ospj-8")));
    assert!(Scenario::from_toml(&format!("{text}\nbogus = 1")).is_err());
    assert!(
        Scenario::from_toml("seed = 1").is_err(),
        "a scenario without robot parts"
    );
    for name in presets::PRESETS {
        assert!(presets::preset(name).is_ok(), "{name}");
    }
    assert!(matches!(
        presets::preset("nope"),
        Err(scenario::ScenarioError::UnknownPreset(_))
    ));
}

#[test]
fn contact_solver_reports_no_contact_without_an_object() {
    let gripper = demo_gripper(12);
    let solution = contact::solve(&gripper.fingers()[0], 30_000.0, None);
    assert!(solution.contacts.is_empty() && solution.converged);
}

#[test]
fn documented_example_scenario_parses_and_runs() {
    let mut scenario = Scenario::from_toml(scenario::EXAMPLE_TOML).unwrap();
    assert_eq!(
        scenario.gripper.as_ref().unwrap().grasps[0].shape,
        ShapeClass::Circle
    );
    scenario.duration_s = Some(0.05);
    let (events, frames, lines) = run(scenario);
    assert!(!events.is_empty() && !frames.is_empty() && !lines.is_empty());
}

#[test]
fn the_truth_wrench_is_the_load_in_the_top_plates_frame() {
    use super::manipulator::JointTruth;
    let beta: f64 = 0.3;
    let (force_z_n, torque_x_nm, torque_y_nm) = (5.0, 0.08, -0.1);
    // Bent toward +x (φ = 0): the plate's x axis is (cos β, 0, −sin β), its
    // y axis the base y, its normal (sin β, 0, cos β).
    let truth = JointTruth {
        config: JointConfig {
            length_m: 0.05,
            bend: [beta, 0.0],
        },
        arc_lengths_m: [0.05; 4],
        position_m: [0.0, 0.0, 0.05],
        rotation: super::joint::bend_rotation(beta, 1.0, 0.0),
        wrench: Wrench {
            force_z_n,
            torque_x_nm,
            torque_y_nm,
        },
        chamber_pressure_pa: [0.0; 4],
        laser_distance_m: [0.05; 4],
    };
    let stamp = softmesh_schema::Stamp::new(softmesh_schema::SourceId::new("sim").unwrap(), 0, 0);
    let w = truth::joint_wrench(stamp, &truth);
    assert!(
        (w.force_z_n - force_z_n * beta.cos()).abs() < 1e-12,
        "{w:?}"
    );
    assert!(
        (w.torque_x_nm - torque_x_nm * beta.cos()).abs() < 1e-12,
        "{w:?}"
    );
    assert!((w.torque_y_nm - torque_y_nm).abs() < 1e-12, "{w:?}");
}
