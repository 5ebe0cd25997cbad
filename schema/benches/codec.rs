//! Encode and decode of every message kind the fusion path puts on the wire,
//! with realistic sizes (a 4-actuator joint, a 3-segment finger with 25
//! centreline points, a 3-joint chain, a health report of 10 streams).
//!
//! Run: `cargo bench -p softmesh-schema --bench codec -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use softmesh_schema::{
    codec, ActuatorSample, BusHealth, BusState, ChainPose, FingerShape, GraspState, Health,
    InputRef, JointFrame, JointPose, JointWrench, Quality, ResistanceSample, SampleStatus,
    SegmentState, ShapeClass, ShapeEstimate, SourceId, Stamp, StreamHealth, WireMessage,
};

const T0: u64 = 1_700_000_000_000_000_000;

fn stamp(source: &str, sequence: u64) -> Stamp {
    Stamp::new(SourceId::new(source).unwrap(), T0, sequence)
}

fn input(source: &str) -> InputRef {
    InputRef::from(&stamp(source, 123_456))
}

fn actuator_sample() -> ActuatorSample {
    ActuatorSample {
        stamp: stamp("j1.a1", 123_456),
        pressure_pa: 20_000.0,
        range_m: 0.0485,
        status: SampleStatus::VALID,
    }
}

fn resistance_sample() -> ResistanceSample {
    ResistanceSample {
        stamp: stamp("gripper.finger_a", 123_456),
        resistances_ohm: vec![2.05, 2.11, 2.08],
        pressure_pa: 15_000.0,
        status: SampleStatus::VALID,
    }
}

fn joint_inputs() -> Vec<InputRef> {
    ["j1.a1", "j1.a2", "j1.a3", "j1.a4"]
        .iter()
        .map(|s| input(s))
        .collect()
}

fn joint_pose() -> JointPose {
    JointPose {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: stamp("fusion", 42),
        inputs: joint_inputs(),
        quality: Quality::Ok,
        length_m: 0.05,
        curvature_per_m: 3.4493,
        bend_rad: 0.17246,
        direction_rad: std::f64::consts::PI,
        position_m: [-0.004301, 0.0, 0.0497525],
        position_std_m: [0.0; 3],
        rotation: [[0.985, 0.0, -0.1716], [0.0, 1.0, 0.0], [0.1716, 0.0, 0.985]],
        arc_lengths_m: vec![0.055, 0.05, 0.045, 0.05],
    }
}

fn joint_wrench() -> JointWrench {
    JointWrench {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: stamp("fusion", 42),
        inputs: joint_inputs(),
        quality: Quality::Ok,
        force_z_n: 12.5,
        torque_x_nm: 0.031,
        torque_y_nm: -0.027,
        force_z_std_n: 0.0,
        torque_x_std_nm: 0.0,
        torque_y_std_nm: 0.0,
    }
}

fn finger_shape() -> FingerShape {
    let segments = (0..3)
        .map(|i| SegmentState {
            pressure_curvature_per_m: 9.8,
            resistance_curvature_per_m: 9.8 - f64::from(i),
            delta_curvature_per_m: f64::from(i),
            held_back: i > 1,
        })
        .collect();
    let centreline_m = (0..25)
        .map(|i| {
            let s = f64::from(i) * 0.1 / 24.0;
            [0.5 * 9.0 * s * s, s]
        })
        .collect();
    FingerShape {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: stamp("fusion", 42),
        inputs: vec![input("gripper.finger_a")],
        quality: Quality::Ok,
        segments,
        centreline_m,
        tip_m: [0.045, 0.0987],
    }
}

fn grasp_state() -> GraspState {
    GraspState {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: stamp("fusion", 42),
        inputs: vec![input("gripper.finger_a"), input("gripper.finger_b")],
        quality: Quality::Ok,
        contact: true,
        fingers_in_contact: vec![true, true],
        size_m: Some(0.0312),
        shape: Some(ShapeEstimate {
            class: ShapeClass::Circle,
            confidence: 0.8,
        }),
    }
}

fn chain_pose() -> ChainPose {
    let frame = |z: f64| JointFrame {
        position_m: [0.001, -0.002, z],
        rotation: [[0.985, 0.0, -0.1716], [0.0, 1.0, 0.0], [0.1716, 0.0, 0.985]],
    };
    ChainPose {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: stamp("fusion", 42),
        inputs: vec![input("fusion"), input("fusion"), input("fusion")],
        quality: Quality::Ok,
        joints: vec![frame(0.06), frame(0.12), frame(0.18)],
        tip: frame(0.18),
    }
}

fn health() -> Health {
    let streams = (0..10)
        .map(|i| StreamHealth {
            name: format!("softmesh/lab/raw/j{}/a{}", i / 4 + 1, i % 4 + 1),
            rate_hz: 100.0,
            good: 1_000_000 + i,
            bad: i,
        })
        .collect();
    Health {
        stamp: stamp("edge-1", 42),
        node: "edge-1".into(),
        uptime_s: 3_600.5,
        streams,
        buses: vec![BusHealth {
            interface: "can0".into(),
            state: BusState::ErrorActive,
            error_frames: 0,
            bus_off: 0,
            error_passive: 0,
            arbitration_lost: 0,
            controller_overflow: 0,
        }],
    }
}

/// One size line per kind, checked to round-trip.
fn size_line<M: WireMessage>(what: &str, msg: &M, target: Option<usize>) {
    let bytes = codec::encode(msg).expect("bench message encodes");
    assert_eq!(
        &codec::decode::<M>(&bytes).expect("bench message decodes"),
        msg
    );
    match target {
        Some(t) => println!("{what}: {} bytes (target ≤ {t})", bytes.len()),
        None => println!("{what}: {} bytes", bytes.len()),
    }
}

fn bench_kind<M: WireMessage>(c: &mut Criterion, what: &str, msg: M) {
    let bytes = codec::encode(&msg).expect("bench message encodes");
    let mut group = c.benchmark_group(what);
    group.bench_function("encode", |b| {
        b.iter(|| codec::encode(black_box(&msg)).unwrap())
    });
    // Reusing the buffer shows the cost without the allocation.
    let mut out = Vec::with_capacity(bytes.len());
    group.bench_function("encode_into", |b| {
        b.iter(|| {
            out.clear();
            codec::encode_into(black_box(&msg), &mut out).unwrap();
        })
    });
    group.bench_function("decode", |b| {
        b.iter(|| codec::decode::<M>(black_box(&bytes)).unwrap())
    });
    group.finish();
}

fn print_sizes() {
    println!("encoded sizes (2-byte header + postcard body):");
    size_line("ActuatorSample", &actuator_sample(), Some(32));
    size_line("ResistanceSample (3 segments)", &resistance_sample(), None);
    size_line("JointPose (4 actuators)", &joint_pose(), None);
    size_line("JointWrench (4 inputs)", &joint_wrench(), None);
    size_line("FingerShape (3 segments, 25 points)", &finger_shape(), None);
    size_line("GraspState (2 fingers)", &grasp_state(), None);
    size_line("ChainPose (3 joints)", &chain_pose(), None);
    size_line("Health (10 streams, 1 bus)", &health(), None);
}

fn codec_benches(c: &mut Criterion) {
    print_sizes();
    bench_kind(c, "ActuatorSample", actuator_sample());
    bench_kind(c, "ResistanceSample", resistance_sample());
    bench_kind(c, "JointPose", joint_pose());
    bench_kind(c, "JointWrench", joint_wrench());
    bench_kind(c, "FingerShape", finger_shape());
    bench_kind(c, "GraspState", grasp_state());
    bench_kind(c, "ChainPose", chain_pose());
    bench_kind(c, "Health", health());
}

criterion_group!(benches, codec_benches);
criterion_main!(benches);
