use proptest::prelude::*;

use super::*;

fn source(name: &str) -> SourceId {
    SourceId::new(name).expect("valid source id")
}

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<u64>().prop_map(f64::from_bits),
        Just(f64::NAN),
        Just(f64::INFINITY),
        -10.0..10.0f64,
    ]
}

fn any_frame() -> impl Strategy<Value = JointFrame> {
    (
        prop::array::uniform3(any_f64()),
        prop::array::uniform3(prop::array::uniform3(any_f64())),
    )
        .prop_map(|(position_m, rotation)| JointFrame {
            position_m,
            rotation,
        })
}

fn any_header() -> impl Strategy<Value = (Stamp, Vec<InputRef>, Quality)> {
    let input = ("[a-z0-9]{1,6}", any::<u64>(), any::<u64>()).prop_map(|(s, t, q)| InputRef {
        source: source(&s),
        timestamp_ns: t,
        sequence: q,
    });
    (
        "[a-z]{1,8}",
        any::<u64>(),
        any::<u64>(),
        prop::collection::vec(input, 0..12),
        prop_oneof![
            Just(Quality::Ok),
            Just(Quality::Degraded),
            Just(Quality::Invalid)
        ],
    )
        .prop_map(|(s, t, seq, inputs, q)| (Stamp::new(source(&s), t, seq), inputs, q))
}

fn any_message() -> impl Strategy<Value = FusedMessage> {
    let f = any_f64;
    let pose = (
        any_header(),
        prop::array::uniform4(f()),
        prop::array::uniform3(f()),
        prop::array::uniform3(prop::array::uniform3(f())),
        prop::collection::vec(f(), 3..=16),
    )
        .prop_map(
            |((stamp, inputs, quality), s, position_m, rotation, arcs)| {
                FusedMessage::Pose(JointPose {
                    calibration: softmesh_schema::CalibrationId(0x0123_4567_89ab_cdef),
                    stamp,
                    inputs,
                    quality,
                    length_m: s[0],
                    curvature_per_m: s[1],
                    bend_rad: s[2],
                    direction_rad: s[3],
                    position_m,
                    position_std_m: [0.0; 3],
                    rotation,
                    arc_lengths_m: arcs,
                })
            },
        );
    let wrench =
        (any_header(), prop::array::uniform3(f())).prop_map(|((stamp, inputs, quality), w)| {
            FusedMessage::Wrench(JointWrench {
                calibration: softmesh_schema::CalibrationId(0x0123_4567_89ab_cdef),
                stamp,
                inputs,
                quality,
                force_z_n: w[0],
                torque_x_nm: w[1],
                torque_y_nm: w[2],
                force_z_std_n: 0.0,
                torque_x_std_nm: 0.0,
                torque_y_std_nm: 0.0,
            })
        });
    let segment = (f(), f(), f(), any::<bool>()).prop_map(|(p, r, d, held_back)| SegmentState {
        pressure_curvature_per_m: p,
        resistance_curvature_per_m: r,
        delta_curvature_per_m: d,
        held_back,
    });
    let shape = (
        any_header(),
        prop::collection::vec(segment, 0..4),
        prop::collection::vec(prop::array::uniform2(f()), 0..40),
        prop::array::uniform2(f()),
    )
        .prop_map(
            |((stamp, inputs, quality), segments, centreline_m, tip_m)| {
                FusedMessage::Shape(FingerShape {
                    calibration: softmesh_schema::CalibrationId(0x0123_4567_89ab_cdef),
                    stamp,
                    inputs,
                    quality,
                    segments,
                    centreline_m,
                    tip_m,
                })
            },
        );
    let contact = (
        any_header(),
        prop::collection::vec(any::<bool>(), 0..4),
        prop::collection::vec(f(), 0..4),
        (any::<Option<u8>>(), prop::option::of(f())),
    )
        .prop_map(
            |((stamp, inputs, quality), segments_held_back, delta, (segment, position))| {
                FusedMessage::Contact(ContactState {
                    calibration: softmesh_schema::CalibrationId(0x0123_4567_89ab_cdef),
                    stamp,
                    inputs,
                    quality,
                    segments_held_back,
                    delta_curvature_per_m: delta,
                    contact_segment: segment,
                    contact_position_m: position,
                })
            },
        );
    let class = prop_oneof![
        Just(ShapeClass::Circle),
        Just(ShapeClass::Triangle),
        Just(ShapeClass::Square)
    ];
    let grasp = (
        any_header(),
        any::<bool>(),
        prop::collection::vec(any::<bool>(), 0..6),
        prop::option::of(f()),
        prop::option::of((class, f())),
    )
        .prop_map(
            |((stamp, inputs, quality), contact, fingers, size_m, shape)| {
                FusedMessage::Grasp(GraspState {
                    calibration: softmesh_schema::CalibrationId(0x0123_4567_89ab_cdef),
                    stamp,
                    inputs,
                    quality,
                    contact,
                    fingers_in_contact: fingers,
                    size_m,
                    shape: shape.map(|(class, confidence)| ShapeEstimate { class, confidence }),
                })
            },
        );
    let chain = (
        any_header(),
        prop::collection::vec(any_frame(), 0..5),
        any_frame(),
    )
        .prop_map(|((stamp, inputs, quality), joints, tip)| {
            FusedMessage::Chain(ChainPose {
                calibration: softmesh_schema::CalibrationId(0x0123_4567_89ab_cdef),
                stamp,
                inputs,
                quality,
                joints,
                tip,
            })
        });
    prop_oneof![pose, wrench, shape, contact, grasp, chain]
}

/// Equality that also holds for NaN fields: the same bits print the same.
fn same(a: &FusedMessage, b: &FusedMessage) -> bool {
    format!("{a:?}") == format!("{b:?}")
}

proptest! {
    #[test]
    fn unpack_gives_back_exactly_what_was_packed(message in any_message()) {
        let mut table = SourceTable::default();
        let packed = pack(&message, &mut table).expect("a few sources fit the table");
        let t = message.stamp().timestamp_ns;
        let back = unpack(&packed, t, &table).expect("own bytes unpack");
        prop_assert!(same(&message, &back), "{message:?}\n!=\n{back:?}");
    }

    #[test]
    fn truncated_or_extended_bytes_do_not_unpack(message in any_message(), cut in 1usize..64) {
        let mut table = SourceTable::default();
        let packed = pack(&message, &mut table).expect("fits");
        let t = message.stamp().timestamp_ns;
        let short = &packed[..packed.len().saturating_sub(cut)];
        prop_assert!(unpack(short, t, &table).is_none());
        let mut long = packed.to_vec();
        long.push(0);
        prop_assert!(unpack(&long, t, &table).is_none());
    }
}

fn joint_pose(t: u64, inputs: usize) -> FusedMessage {
    FusedMessage::Pose(JointPose {
        calibration: softmesh_schema::CalibrationId(0x0123_4567_89ab_cdef),
        stamp: Stamp::new(source("fusion-lab"), t, 123_456),
        inputs: (0..inputs)
            .map(|i| InputRef {
                source: source(&format!("edge-ospj-{i}")),
                timestamp_ns: t - 1_500_000 + i as u64 * 20_000,
                sequence: 40_000 + i as u64,
            })
            .collect(),
        quality: Quality::Ok,
        length_m: 0.05,
        curvature_per_m: 3.0,
        bend_rad: 0.15,
        direction_rad: 0.7,
        position_m: [0.001, 0.002, 0.049],
        position_std_m: [0.0; 3],
        rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        arc_lengths_m: vec![0.048, 0.049, 0.051, 0.052],
    })
}

#[test]
fn a_four_actuator_pose_packs_into_233_bytes_or_fewer() {
    let mut table = SourceTable::default();
    let first = pack(&joint_pose(1_765_000_000_000_000_000, 4), &mut table).expect("fits");
    let next = pack(&joint_pose(1_765_000_000_010_000_000, 4), &mut table).expect("fits");
    assert!(first.len() <= 233, "{} bytes", first.len());
    assert_eq!(
        first.len(),
        next.len(),
        "source ids are indexed, not repeated"
    );
}

#[test]
fn a_full_source_table_refuses_new_sources_but_keeps_known_ones() {
    let mut table = SourceTable::default();
    for i in 0..MAX_SOURCES {
        assert!(table.index_of(&source(&format!("s{i}"))).is_some());
    }
    assert!(pack(&joint_pose(10_000_000, 1), &mut table).is_none());
    assert_eq!(table.index_of(&source("s7")), Some(7));
}

#[test]
fn bytes_naming_an_unknown_source_do_not_unpack() {
    let mut table = SourceTable::default();
    let packed = pack(&joint_pose(10_000_000, 2), &mut table).expect("fits");
    assert!(unpack(&packed, 10_000_000, &SourceTable::default()).is_none());
}
