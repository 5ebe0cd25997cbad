//! Hot paths of the fusion models and engine, at the default calibration:
//! a 4-actuator joint, a 3-segment finger with 25 centreline points, a
//! 3-joint chain, a KNN query, and a whole joint update through the engine.
//!
//! Benches: `joint_update` (configuration_from_chords + joint_pose +
//! joint_wrench, 4 actuators), `finger_update` (estimate_finger + 25-point
//! sample_centreline, 3 segments) and its two halves, `chain_pose_3_joints`,
//! `knn_predict_300x6_k5` (300 training samples of 6 features, k = 5) and
//! `engine_joint_update` (4 × FusionEngine::ingest_actuator + poll).
//!
//! Run: `cargo bench -p softmesh-fusion --bench models -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Isometry3;
use softmesh_fusion::engine_config::parse_engine_config;
use softmesh_fusion::model::finger::{
    estimate_finger, pressure_arc, resistance_ratio_from_stretch, sample_centreline, FingerModel,
    PlanarPose,
};
use softmesh_fusion::model::joint::{
    configuration_from_chords, joint_pose, joint_wrench, JointConfiguration,
};
use softmesh_fusion::model::{chain_pose, ChainGeometry, ModelCalibration};
use softmesh_fusion::{FusionEngine, Ingest, ShapeClassifier};
use softmesh_schema::{ActuatorSample, SampleStatus, ShapeClass, SourceId, Stamp};

/// Laser chords of a joint bent about 10° [m].
const CHORDS_M: [f64; 4] = [0.0545, 0.0500, 0.0455, 0.0500];
/// Actuator pressures [Pa].
const PRESSURES_PA: [f64; 4] = [22_000.0, 20_000.0, 18_000.0, 20_000.0];
/// Centreline points per finger segment: 3 segments give 1 + 3·8 = 25 points.
const POINTS_PER_SEGMENT: usize = 8;

fn joint_update(c: &mut Criterion) {
    let cal = ModelCalibration::default();
    let run = |chords: &[f64], pressures: &[f64]| {
        let (config, arcs) = configuration_from_chords(chords, &cal.joint).unwrap();
        let pose = joint_pose(&config);
        let wrench = joint_wrench(&config, &arcs, pressures, &cal.joint, &cal.actuator).unwrap();
        (pose, wrench, arcs)
    };
    run(&CHORDS_M, &PRESSURES_PA);
    c.bench_function("joint_update", |b| {
        b.iter(|| run(black_box(&CHORDS_M), black_box(&PRESSURES_PA)))
    });
}

/// R̂ per segment for a finger at `pressure_pa` whose segments bend `share`
/// of the free-bending angle (the last segment held back by contact).
fn finger_ratios(cal: &ModelCalibration, pressure_pa: f64) -> Vec<f64> {
    let finger = &cal.finger;
    let free = pressure_arc(pressure_pa, finger).unwrap();
    let l0 = finger.segment_rest_length_m();
    finger
        .segments
        .iter()
        .enumerate()
        .map(|(i, seg)| {
            let share = if i + 1 == finger.segments.len() {
                0.6
            } else {
                1.0
            };
            let stretch = 1.0 + share * free.bend_rad * finger.constraint_thickness_m / l0;
            resistance_ratio_from_stretch(stretch, seg.gamma)
        })
        .collect()
}

fn finger_update(c: &mut Criterion) {
    let cal = ModelCalibration::default();
    let pressure = 20_000.0;
    let ratios = finger_ratios(&cal, pressure);
    // The engine keeps one FingerModel per finger (constants of the
    // calibration worked out once), as here.
    let model = FingerModel::new(&cal.finger).unwrap();
    let run = |pressure: f64, ratios: &[f64]| {
        let estimate = model.estimate(pressure, ratios).unwrap();
        let centreline = sample_centreline(
            PlanarPose::default(),
            &estimate.measured_arcs(),
            POINTS_PER_SEGMENT,
        );
        (estimate, centreline)
    };
    let (estimate, centreline) = run(pressure, &ratios);
    assert_eq!(estimate.segments.len(), 3);
    assert_eq!(centreline.len(), 25);
    assert!(estimate.in_contact(), "the last segment is held back");
    c.bench_function("finger_update", |b| {
        b.iter(|| run(black_box(pressure), black_box(&ratios)))
    });
    // Its two halves, to see where the time goes.
    c.bench_function("finger_update_estimate_only", |b| {
        b.iter(|| {
            model
                .estimate(black_box(pressure), black_box(&ratios))
                .unwrap()
        })
    });
    // Without the cached constants.
    c.bench_function("finger_estimate_uncached", |b| {
        b.iter(|| estimate_finger(black_box(pressure), black_box(&ratios), &cal.finger).unwrap())
    });
    let arcs = estimate.measured_arcs();
    c.bench_function("finger_update_centreline_only", |b| {
        b.iter(|| {
            sample_centreline(
                PlanarPose::default(),
                black_box(&arcs),
                black_box(POINTS_PER_SEGMENT),
            )
        })
    });
}

fn chain_update(c: &mut Criterion) {
    let geometry = ChainGeometry::uniform(3, 0.010);
    let poses: Vec<Isometry3<f64>> = (0..3)
        .map(|i| {
            joint_pose(&JointConfiguration {
                length_m: 0.05,
                curvature_per_m: 3.0,
                bend_rad: 0.15,
                direction_rad: f64::from(i) * 1.2,
            })
        })
        .collect();
    chain_pose(&poses, &geometry).unwrap();
    c.bench_function("chain_pose_3_joints", |b| {
        b.iter(|| chain_pose(black_box(&poses), black_box(&geometry)).unwrap())
    });
}

/// A small deterministic generator, so the training set is the same every run.
struct Lcg(u64);

impl Lcg {
    /// Uniform in [-1, 1).
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

fn knn_query(c: &mut Criterion) {
    let classes = [ShapeClass::Circle, ShapeClass::Triangle, ShapeClass::Square];
    let mut rng = Lcg(7);
    let samples: Vec<(Vec<f64>, ShapeClass)> = (0..300)
        .map(|i| {
            let class = classes[i % 3];
            let centre = 1.0 + 0.05 * (i % 3) as f64;
            let features = (0..6).map(|_| centre + 0.03 * rng.next()).collect();
            (features, class)
        })
        .collect();
    let classifier = ShapeClassifier::train(&samples, 5).unwrap();
    let query: Vec<f64> = (0..6).map(|_| 1.05 + 0.03 * rng.next()).collect();
    classifier.predict(&query).unwrap();
    c.bench_function("knn_predict_300x6_k5", |b| {
        b.iter(|| classifier.predict(black_box(&query)).unwrap())
    });
}

fn engine_joint_update(c: &mut Criterion) {
    const T0: u64 = 1_700_000_000_000_000_000;
    const PERIOD_NS: u64 = 10_000_000;
    let calibration = ModelCalibration::default();
    let config = parse_engine_config("[[joints]]\ndevice = \"j1\"\n", &calibration).unwrap();
    let mut engine = FusionEngine::new(config, calibration).unwrap();
    let sensors = ["a1", "a2", "a3", "a4"];
    let mut samples: Vec<ActuatorSample> = sensors
        .iter()
        .enumerate()
        .map(|(i, sensor)| ActuatorSample {
            stamp: Stamp::new(SourceId::new(&format!("j1.{sensor}")).unwrap(), T0, 0),
            pressure_pa: PRESSURES_PA[i] as f32,
            range_m: CHORDS_M[i] as f32,
            status: SampleStatus::VALID,
        })
        .collect();
    let mut out = Vec::new();
    let mut sequence = 0u64;
    let mut step = |engine: &mut FusionEngine, out: &mut Vec<_>| {
        sequence += 1;
        let t = T0 + sequence * PERIOD_NS;
        for (sensor, sample) in sensors.iter().zip(&mut samples) {
            sample.stamp.timestamp_ns = t;
            sample.stamp.sequence = sequence;
            let verdict = engine.ingest_actuator("j1", sensor, sample);
            debug_assert_eq!(verdict, Ingest::Accepted);
        }
        out.clear();
        engine.poll(t, out);
    };
    step(&mut engine, &mut out);
    assert_eq!(out.len(), 2, "one fresh set gives a pose and a wrench");
    c.bench_function("engine_joint_update", |b| {
        b.iter(|| {
            step(&mut engine, &mut out);
            black_box(out.len())
        })
    });
}

criterion_group!(
    benches,
    joint_update,
    finger_update,
    chain_update,
    knn_query,
    engine_joint_update
);
criterion_main!(benches);
