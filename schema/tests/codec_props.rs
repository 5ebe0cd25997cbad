//! Property tests for the codec: round trips, strict rejection of damaged
//! input, and structured errors. Strategies cover every message type.

use proptest::collection::vec;
use proptest::prelude::*;
use softmesh_schema::codec::{self, CodecError, HEADER_LEN, SCHEMA_VERSION};
use softmesh_schema::fused::MAX_INPUTS;
use softmesh_schema::*;

// ---------------------------------------------------------------------------
// Strategies
// ---------------------------------------------------------------------------

fn finite_f64() -> impl Strategy<Value = f64> {
    use proptest::num::f64::*;
    POSITIVE | NEGATIVE | NORMAL | SUBNORMAL | ZERO
}

fn finite_f32() -> impl Strategy<Value = f32> {
    use proptest::num::f32::*;
    POSITIVE | NEGATIVE | NORMAL | SUBNORMAL | ZERO
}

fn source_id() -> impl Strategy<Value = SourceId> {
    prop_oneof!["[A-Za-z0-9_.-]{1,12}", "[A-Za-z0-9_.-]{1,64}",]
        .prop_map(|s| SourceId::new(&s).unwrap())
}

fn stamp() -> impl Strategy<Value = Stamp> {
    (source_id(), any::<u64>(), any::<u64>()).prop_map(|(s, t, q)| Stamp::new(s, t, q))
}

fn input_ref() -> impl Strategy<Value = InputRef> {
    (source_id(), any::<u64>(), any::<u64>()).prop_map(|(source, timestamp_ns, sequence)| {
        InputRef {
            source,
            timestamp_ns,
            sequence,
        }
    })
}

fn inputs() -> impl Strategy<Value = Vec<InputRef>> {
    vec(input_ref(), 0..=6)
}

fn status() -> impl Strategy<Value = SampleStatus> {
    (0u8..=7).prop_map(|b| SampleStatus::from_bits(b).unwrap())
}

fn quality() -> impl Strategy<Value = Quality> {
    prop_oneof![
        Just(Quality::Ok),
        Just(Quality::Degraded),
        Just(Quality::Invalid)
    ]
}

fn vec3() -> impl Strategy<Value = [f64; 3]> {
    [finite_f64(), finite_f64(), finite_f64()]
}

fn rotation() -> impl Strategy<Value = [[f64; 3]; 3]> {
    [vec3(), vec3(), vec3()]
}

fn point2() -> impl Strategy<Value = [f64; 2]> {
    [finite_f64(), finite_f64()]
}

fn actuator_sample() -> impl Strategy<Value = ActuatorSample> {
    (stamp(), finite_f32(), finite_f32(), status()).prop_map(
        |(stamp, pressure_pa, range_m, status)| ActuatorSample {
            stamp,
            pressure_pa,
            range_m,
            status,
        },
    )
}

/// A sensor name of a cycle entry: any key segment but `cycle`.
fn cycle_sensor() -> impl Strategy<Value = String> {
    prop_oneof!["[A-Za-z0-9_.-]{1,8}", "[A-Za-z0-9_.-]{1,64}"]
        .prop_filter("`cycle` is reserved", |s| s != keys::CYCLE)
}

fn actuator_cycle() -> impl Strategy<Value = ActuatorCycle> {
    // A map keeps the sensor names distinct; shuffling undoes its order.
    proptest::collection::btree_map(cycle_sensor(), actuator_sample(), 1..=6)
        .prop_map(|entries| {
            entries
                .into_iter()
                .map(|(sensor, sample)| CycleEntry { sensor, sample })
                .collect::<Vec<_>>()
        })
        .prop_shuffle()
        .prop_map(|samples| ActuatorCycle { samples })
}

fn bus_cycle() -> impl Strategy<Value = BusCycle> {
    // A map keeps the device names distinct; shuffling undoes its order.
    proptest::collection::btree_map("[A-Za-z0-9_.-]{1,12}", actuator_cycle(), 1..=4)
        .prop_map(|cycles| {
            cycles
                .into_iter()
                .map(|(device, cycle)| DeviceCycle { device, cycle })
                .collect::<Vec<_>>()
        })
        .prop_shuffle()
        .prop_map(|devices| BusCycle { devices })
}

fn resistance_sample() -> impl Strategy<Value = ResistanceSample> {
    (stamp(), vec(finite_f32(), 1..=16), finite_f32(), status()).prop_map(
        |(stamp, resistances_ohm, pressure_pa, status)| ResistanceSample {
            stamp,
            resistances_ohm,
            pressure_pa,
            status,
        },
    )
}

fn joint_pose() -> impl Strategy<Value = JointPose> {
    (
        (stamp(), inputs(), quality(), any::<u64>()),
        [finite_f64(), finite_f64(), finite_f64(), finite_f64()],
        (vec3(), std3()),
        rotation(),
        vec(finite_f64(), 3..=16),
    )
        .prop_map(
            |(
                (stamp, inputs, quality, calibration),
                [l, k, b, d],
                (position_m, position_std_m),
                rotation,
                arc_lengths_m,
            )| {
                JointPose {
                    calibration: softmesh_schema::CalibrationId(calibration),
                    stamp,
                    inputs,
                    quality,
                    length_m: l,
                    curvature_per_m: k,
                    bend_rad: b,
                    direction_rad: d,
                    position_m,
                    position_std_m,
                    rotation,
                    arc_lengths_m,
                }
            },
        )
}

/// Three standard deviations: finite and not negative.
fn std3() -> impl Strategy<Value = [f64; 3]> {
    [finite_f64(), finite_f64(), finite_f64()].prop_map(|v| v.map(f64::abs))
}

fn joint_wrench() -> impl Strategy<Value = JointWrench> {
    ((stamp(), inputs(), quality(), any::<u64>()), vec3(), std3()).prop_map(
        |((stamp, inputs, quality, calibration), [f, tx, ty], [sf, sx, sy])| JointWrench {
            calibration: softmesh_schema::CalibrationId(calibration),
            stamp,
            inputs,
            quality,
            force_z_n: f,
            torque_x_nm: tx,
            torque_y_nm: ty,
            force_z_std_n: sf,
            torque_x_std_nm: sx,
            torque_y_std_nm: sy,
        },
    )
}

fn segment_state() -> impl Strategy<Value = SegmentState> {
    (vec3(), any::<bool>()).prop_map(|([p, r, d], held_back)| SegmentState {
        pressure_curvature_per_m: p,
        resistance_curvature_per_m: r,
        delta_curvature_per_m: d,
        held_back,
    })
}

fn finger_shape() -> impl Strategy<Value = FingerShape> {
    (
        (stamp(), inputs(), quality(), any::<u64>()),
        vec(segment_state(), 1..=16),
        vec(point2(), 0..=24),
        point2(),
    )
        .prop_map(
            |((stamp, inputs, quality, calibration), segments, centreline_m, tip_m)| FingerShape {
                calibration: softmesh_schema::CalibrationId(calibration),
                stamp,
                inputs,
                quality,
                segments,
                centreline_m,
                tip_m,
            },
        )
}

fn contact_state() -> impl Strategy<Value = ContactState> {
    (
        (stamp(), inputs(), quality(), any::<u64>()),
        vec((any::<bool>(), finite_f64()), 1..=16),
        (any::<Option<u8>>(), proptest::option::of(0.0..1.0f64)),
    )
        .prop_map(
            |((stamp, inputs, quality, calibration), segs, (segment, position))| {
                let (segments_held_back, delta_curvature_per_m): (Vec<bool>, Vec<f64>) =
                    segs.into_iter().unzip();
                let n = segments_held_back.len() as u8;
                ContactState {
                    calibration: softmesh_schema::CalibrationId(calibration),
                    stamp,
                    inputs,
                    quality,
                    segments_held_back,
                    delta_curvature_per_m,
                    contact_segment: segment.map(|s| s % n),
                    contact_position_m: position,
                }
            },
        )
}

fn shape_estimate() -> impl Strategy<Value = ShapeEstimate> {
    (
        prop_oneof![
            Just(ShapeClass::Circle),
            Just(ShapeClass::Triangle),
            Just(ShapeClass::Square)
        ],
        prop_oneof![0.0..=1.0f64, Just(0.0), Just(1.0)],
    )
        .prop_map(|(class, confidence)| ShapeEstimate { class, confidence })
}

fn grasp_state() -> impl Strategy<Value = GraspState> {
    (
        (stamp(), inputs(), quality(), any::<u64>()),
        any::<bool>(),
        vec(any::<bool>(), 0..=16),
        proptest::option::of(finite_f64()),
        proptest::option::of(shape_estimate()),
    )
        .prop_map(
            |(
                (stamp, inputs, quality, calibration),
                contact,
                fingers_in_contact,
                size_m,
                shape,
            )| GraspState {
                calibration: softmesh_schema::CalibrationId(calibration),
                stamp,
                inputs,
                quality,
                contact,
                fingers_in_contact,
                size_m,
                shape,
            },
        )
}

fn joint_frame() -> impl Strategy<Value = JointFrame> {
    (vec3(), rotation()).prop_map(|(position_m, rotation)| JointFrame {
        position_m,
        rotation,
    })
}

fn chain_pose() -> impl Strategy<Value = ChainPose> {
    (
        (stamp(), inputs(), quality(), any::<u64>()),
        vec(joint_frame(), 1..=8),
        joint_frame(),
    )
        .prop_map(
            |((stamp, inputs, quality, calibration), joints, tip)| ChainPose {
                calibration: softmesh_schema::CalibrationId(calibration),
                stamp,
                inputs,
                quality,
                joints,
                tip,
            },
        )
}

fn bus_state() -> impl Strategy<Value = BusState> {
    prop_oneof![
        Just(BusState::ErrorActive),
        Just(BusState::ErrorPassive),
        Just(BusState::BusOff),
        Just(BusState::Unknown)
    ]
}

fn bus_health() -> impl Strategy<Value = BusHealth> {
    ("\\PC{0,8}", bus_state(), any::<[u64; 5]>())
        .prop_filter("interface <= 32 bytes", |(i, _, _)| i.len() <= 32)
        .prop_map(|(interface, state, [e, o, p, a, c])| BusHealth {
            interface,
            state,
            error_frames: e,
            bus_off: o,
            error_passive: p,
            arbitration_lost: a,
            controller_overflow: c,
        })
}

fn stream_health() -> impl Strategy<Value = StreamHealth> {
    (
        "[a-z0-9/._-]{0,64}",
        finite_f64(),
        any::<u64>(),
        any::<u64>(),
    )
        .prop_map(|(name, rate_hz, good, bad)| StreamHealth {
            name,
            rate_hz,
            good,
            bad,
        })
}

fn health() -> impl Strategy<Value = Health> {
    (
        stamp(),
        "\\PC{0,16}".prop_filter("node <= 64 bytes", |n: &String| n.len() <= 64),
        finite_f64(),
        vec(stream_health(), 0..=6),
        vec(bus_health(), 0..=8),
    )
        .prop_map(|(stamp, node, uptime_s, streams, buses)| Health {
            stamp,
            node,
            uptime_s,
            streams,
            buses,
        })
}

fn segment() -> impl Strategy<Value = String> {
    prop_oneof!["[A-Za-z0-9_.-]{1,8}", "[A-Za-z0-9_.-]{1,64}"]
}

fn joint_geometry() -> impl Strategy<Value = JointGeometry> {
    (
        1e-6f64..=1.0,
        0.0f64..=1.0,
        proptest::option::of(segment()),
        proptest::option::of(segment()),
    )
        .prop_map(
            |(pitch_diameter_m, plate_offset_m, parent, chain)| JointGeometry {
                pitch_diameter_m,
                plate_offset_m,
                parent,
                chain,
            },
        )
}

/// A joint (3 to 16 actuators) or a gripper (2 fingers), sensor names
/// distinct and never the reserved `cycle`, a joint never its own parent.
fn device_description() -> impl Strategy<Value = DeviceDescription> {
    let sensors = |n: std::ops::RangeInclusive<usize>| {
        proptest::collection::btree_set(segment(), n)
            .prop_map(|set| set.into_iter().filter(|s| s != "cycle").collect::<Vec<_>>())
    };
    let joint = (stamp(), segment(), sensors(3..=16), joint_geometry())
        .prop_filter("3+ sensors besides `cycle`", |(_, _, s, _)| s.len() >= 3)
        .prop_filter("not its own parent", |(_, d, _, g)| {
            g.parent.as_deref() != Some(d.as_str())
        })
        .prop_map(|(stamp, device, sensors, geometry)| DeviceDescription {
            stamp,
            device,
            kind: DescribedKind::Joint,
            sensors,
            joint: Some(geometry),
            gripper: None,
        });
    let gripper = (stamp(), segment(), sensors(2..=2), 1u8..=16)
        .prop_filter("2 sensors besides `cycle`", |(_, _, s, _)| s.len() == 2)
        .prop_map(
            |(stamp, device, sensors, finger_segments)| DeviceDescription {
                stamp,
                device,
                kind: DescribedKind::Gripper,
                sensors,
                joint: None,
                gripper: Some(GripperGeometry { finger_segments }),
            },
        );
    prop_oneof![joint, gripper]
}

fn any_message() -> impl Strategy<Value = AnyMessage> {
    prop_oneof![
        actuator_sample().prop_map(AnyMessage::from),
        resistance_sample().prop_map(AnyMessage::from),
        actuator_cycle().prop_map(AnyMessage::from),
        bus_cycle().prop_map(AnyMessage::from),
        joint_pose().prop_map(AnyMessage::from),
        joint_wrench().prop_map(AnyMessage::from),
        finger_shape().prop_map(AnyMessage::from),
        contact_state().prop_map(AnyMessage::from),
        grasp_state().prop_map(AnyMessage::from),
        chain_pose().prop_map(AnyMessage::from),
        health().prop_map(AnyMessage::from),
        device_description().prop_map(AnyMessage::from),
    ]
}

// ---------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------

/// Encodes without validating (to put invalid messages on the wire).
fn raw_encode<M: WireMessage>(msg: &M) -> Vec<u8> {
    let mut out = vec![SCHEMA_VERSION, M::KIND.code()];
    out.extend(postcard::to_allocvec(msg).unwrap());
    out
}

/// Typed encode → decode and JSON round trip.
fn typed_round_trip<M: WireMessage>(msg: &M) {
    let bytes = codec::encode(msg).unwrap();
    assert_eq!(bytes[0], SCHEMA_VERSION);
    assert_eq!(bytes[1], M::KIND.code());
    assert_eq!(codec::peek_kind(&bytes).unwrap(), M::KIND);
    assert_eq!(&codec::decode::<M>(&bytes).unwrap(), msg);
    let json = codec::to_json(msg).unwrap();
    assert_eq!(&codec::from_json::<M>(&json).unwrap(), msg, "{json}");
}

fn dispatch_typed_round_trip(msg: &AnyMessage) {
    match msg {
        AnyMessage::ActuatorSample(m) => typed_round_trip(m),
        AnyMessage::ResistanceSample(m) => typed_round_trip(m),
        AnyMessage::ActuatorCycle(m) => typed_round_trip(m),
        AnyMessage::BusCycle(m) => typed_round_trip(m),
        AnyMessage::JointPose(m) => typed_round_trip(m),
        AnyMessage::JointWrench(m) => typed_round_trip(m),
        AnyMessage::FingerShape(m) => typed_round_trip(m),
        AnyMessage::ContactState(m) => typed_round_trip(m),
        AnyMessage::GraspState(m) => typed_round_trip(m),
        AnyMessage::ChainPose(m) => typed_round_trip(m),
        AnyMessage::Health(m) => typed_round_trip(m),
        AnyMessage::DeviceDescription(m) => typed_round_trip(m),
    }
}

/// Whatever the decoder accepts must be valid and re-encode to the input.
fn assert_accepted_is_canonical(bytes: &[u8]) {
    if let Ok(msg) = codec::decode_any(bytes) {
        assert_eq!(msg.encode().unwrap(), bytes);
    }
}

fn nan_like() -> impl Strategy<Value = f64> {
    prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]
}

/// Puts `bad` into one float field chosen by `pick`; returns the field path.
fn inject_non_finite(msg: &mut AnyMessage, pick: usize, bad: f64) -> String {
    match msg {
        AnyMessage::ActuatorSample(m) => {
            if pick & 1 == 0 {
                m.pressure_pa = bad as f32;
                "pressure_pa".into()
            } else {
                m.range_m = bad as f32;
                "range_m".into()
            }
        }
        AnyMessage::ActuatorCycle(m) => {
            let i = pick % m.samples.len();
            let sample = &mut m.samples[i].sample;
            if (pick / 7).is_multiple_of(2) {
                sample.pressure_pa = bad as f32;
                format!("samples[{i}].sample.pressure_pa")
            } else {
                sample.range_m = bad as f32;
                format!("samples[{i}].sample.range_m")
            }
        }
        AnyMessage::BusCycle(m) => {
            let d = pick % m.devices.len();
            let samples = &mut m.devices[d].cycle.samples;
            let i = (pick / 3) % samples.len();
            samples[i].sample.range_m = bad as f32;
            format!("devices[{d}].cycle.samples[{i}].sample.range_m")
        }
        AnyMessage::ResistanceSample(m) => {
            let i = pick % m.resistances_ohm.len();
            m.resistances_ohm[i] = bad as f32;
            format!("resistances_ohm[{i}]")
        }
        AnyMessage::JointPose(m) => match pick % 4 {
            0 => {
                m.bend_rad = bad;
                "bend_rad".into()
            }
            1 => {
                let (i, j) = (pick / 4 % 3, pick / 12 % 3);
                m.rotation[i][j] = bad;
                format!("rotation[{i}][{j}]")
            }
            2 => {
                let i = pick / 4 % 3;
                m.position_m[i] = bad;
                format!("position_m[{i}]")
            }
            _ => {
                let i = pick / 4 % m.arc_lengths_m.len();
                m.arc_lengths_m[i] = bad;
                format!("arc_lengths_m[{i}]")
            }
        },
        AnyMessage::JointWrench(m) => {
            m.torque_y_nm = bad;
            "torque_y_nm".into()
        }
        AnyMessage::FingerShape(m) => {
            if pick & 1 == 0 || m.centreline_m.is_empty() {
                let i = pick / 2 % m.segments.len();
                m.segments[i].resistance_curvature_per_m = bad;
                format!("segments[{i}].resistance_curvature_per_m")
            } else {
                let (i, j) = (pick / 2 % m.centreline_m.len(), pick / 7 % 2);
                m.centreline_m[i][j] = bad;
                format!("centreline_m[{i}][{j}]")
            }
        }
        AnyMessage::ContactState(m) => {
            let i = pick % m.delta_curvature_per_m.len();
            m.delta_curvature_per_m[i] = bad;
            format!("delta_curvature_per_m[{i}]")
        }
        AnyMessage::GraspState(m) => match (pick % 2, &mut m.shape) {
            (1, Some(shape)) => {
                shape.confidence = bad;
                "shape.confidence".into()
            }
            _ => {
                m.size_m = Some(bad);
                "size_m".into()
            }
        },
        AnyMessage::ChainPose(m) => {
            if pick & 1 == 0 {
                let (i, r, c) = (pick / 2 % m.joints.len(), pick / 3 % 3, pick / 5 % 3);
                m.joints[i].rotation[r][c] = bad;
                format!("joints[{i}].rotation[{r}][{c}]")
            } else {
                let k = pick / 2 % 3;
                m.tip.position_m[k] = bad;
                format!("tip.position_m[{k}]")
            }
        }
        AnyMessage::Health(m) => {
            if pick & 1 == 0 || m.streams.is_empty() {
                m.uptime_s = bad;
                "uptime_s".into()
            } else {
                let i = pick / 2 % m.streams.len();
                m.streams[i].rate_hz = bad;
                format!("streams[{i}].rate_hz")
            }
        }
        AnyMessage::DeviceDescription(m) => {
            // A gripper has no float: it becomes a joint first.
            if m.kind == DescribedKind::Gripper {
                m.kind = DescribedKind::Joint;
                m.sensors = ["a1", "a2", "a3"].map(String::from).to_vec();
                m.gripper = None;
                m.joint = Some(JointGeometry {
                    pitch_diameter_m: 0.058,
                    plate_offset_m: 0.01,
                    parent: None,
                    chain: None,
                });
            }
            let joint = m.joint.as_mut().expect("a joint has its geometry");
            if pick & 1 == 0 {
                joint.pitch_diameter_m = bad;
                "joint.pitch_diameter_m".into()
            } else {
                joint.plate_offset_m = bad;
                "joint.plate_offset_m".into()
            }
        }
    }
}

fn raw_encode_any(msg: &AnyMessage) -> Vec<u8> {
    match msg {
        AnyMessage::ActuatorSample(m) => raw_encode(m),
        AnyMessage::ResistanceSample(m) => raw_encode(m),
        AnyMessage::ActuatorCycle(m) => raw_encode(m),
        AnyMessage::BusCycle(m) => raw_encode(m),
        AnyMessage::JointPose(m) => raw_encode(m),
        AnyMessage::JointWrench(m) => raw_encode(m),
        AnyMessage::FingerShape(m) => raw_encode(m),
        AnyMessage::ContactState(m) => raw_encode(m),
        AnyMessage::GraspState(m) => raw_encode(m),
        AnyMessage::ChainPose(m) => raw_encode(m),
        AnyMessage::Health(m) => raw_encode(m),
        AnyMessage::DeviceDescription(m) => raw_encode(m),
    }
}

// ---------------------------------------------------------------------------
// Properties
// ---------------------------------------------------------------------------

proptest! {
    #[test]
    fn every_message_round_trips_through_binary_and_json(msg in any_message()) {
        dispatch_typed_round_trip(&msg);
        let bytes = msg.encode().unwrap();
        prop_assert_eq!(&codec::decode_any(&bytes).unwrap(), &msg);
        let json = msg.to_json().unwrap();
        prop_assert_eq!(&codec::from_json_any(&json).unwrap(), &msg);
    }

    #[test]
    fn json_object_starts_with_schema_and_version(msg in any_message()) {
        let json = msg.to_json().unwrap();
        // A cycle has no stamp of its own; its samples carry theirs.
        let first = match msg.kind() {
            MessageKind::ActuatorCycle => "samples",
            MessageKind::BusCycle => "devices",
            _ => "stamp",
        };
        let prefix = format!(
            "{{\"schema\":\"{}\",\"version\":{},\"{first}\":",
            msg.kind().schema_name(),
            softmesh_schema::SCHEMA_VERSION
        );
        prop_assert!(json.starts_with(&prefix), "{}", json);
    }

    #[test]
    fn random_bytes_never_panic_and_any_accepted_message_is_valid(
        bytes in vec(any::<u8>(), 0..256)
    ) {
        if let Ok(msg) = codec::decode_any(&bytes) {
            prop_assert_eq!(msg.encode().unwrap(), bytes);
        }
    }

    #[test]
    fn random_bodies_behind_a_valid_header_never_panic(
        kind in proptest::sample::select(MessageKind::ALL.to_vec()),
        body in vec(any::<u8>(), 0..256)
    ) {
        let mut bytes = vec![SCHEMA_VERSION, kind.code()];
        bytes.extend(body);
        assert_accepted_is_canonical(&bytes);
    }

    #[test]
    fn trailing_byte_is_rejected_as_trailing_bytes(msg in any_message(), extra in vec(any::<u8>(), 1..4)) {
        let mut bytes = msg.encode().unwrap();
        bytes.extend(&extra);
        let err = codec::decode_any(&bytes).unwrap_err();
        prop_assert!(
            matches!(err, CodecError::TrailingBytes { count } if count == extra.len()),
            "{:?}", err
        );
    }

    #[test]
    fn any_version_other_than_1_is_rejected_naming_it(msg in any_message(), version in any::<u8>()) {
        prop_assume!(version != SCHEMA_VERSION);
        let mut bytes = msg.encode().unwrap();
        bytes[0] = version;
        let err = codec::decode_any(&bytes).unwrap_err();
        prop_assert!(
            matches!(err, CodecError::UnsupportedVersion { found, supported: SCHEMA_VERSION } if found == u64::from(version)),
            "{:?}", err
        );
        let expected = format!("version {version}");
        prop_assert!(err.to_string().contains(&expected));
    }

    #[test]
    fn non_finite_float_on_the_wire_is_rejected_naming_the_field(
        msg in any_message(),
        pick in any::<usize>(),
        bad in nan_like()
    ) {
        let mut msg = msg;
        let field = inject_non_finite(&mut msg, pick, bad);
        let bytes = raw_encode_any(&msg);
        match codec::decode_any(&bytes) {
            Err(CodecError::Invalid(SchemaError::NonFinite { field: got })) => {
                prop_assert_eq!(got, field)
            }
            other => prop_assert!(false, "expected NonFinite {}, got {:?}", field, other),
        }
        // And the encoder refuses to produce it in the first place.
        let refused = matches!(
            msg.encode(),
            Err(CodecError::Invalid(SchemaError::NonFinite { .. }))
        );
        prop_assert!(refused);
        prop_assert!(msg.to_json().is_err());
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn every_truncation_of_every_message_is_rejected(msg in any_message()) {
        let bytes = msg.encode().unwrap();
        for len in 0..bytes.len() {
            prop_assert!(codec::decode_any(&bytes[..len]).is_err(), "prefix {} of {}", len, bytes.len());
        }
    }

    #[test]
    fn single_byte_flip_is_rejected_or_reencodes_to_the_flipped_bytes(
        msg in any_message(),
        xor in 1u8..=255
    ) {
        let bytes = msg.encode().unwrap();
        for i in 0..bytes.len() {
            for mask in [xor, 0x01, 0x80, 0xff] {
                let mut flipped = bytes.clone();
                flipped[i] ^= mask;
                if let Ok(decoded) = codec::decode_any(&flipped) {
                    prop_assert_eq!(decoded.encode().unwrap(), flipped);
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Bounds at the edges
// ---------------------------------------------------------------------------

fn base_stamp() -> Stamp {
    Stamp::new(SourceId::new(&"s".repeat(64)).unwrap(), u64::MAX, u64::MAX)
}

fn max_inputs() -> Vec<InputRef> {
    vec![InputRef::from(&base_stamp()); MAX_INPUTS]
}

#[test]
fn messages_at_every_upper_bound_round_trip() {
    let frame = JointFrame::IDENTITY;
    let shape = FingerShape {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: base_stamp(),
        inputs: max_inputs(),
        quality: Quality::Ok,
        segments: vec![
            SegmentState {
                pressure_curvature_per_m: 1.0,
                resistance_curvature_per_m: 0.5,
                delta_curvature_per_m: 0.5,
                held_back: true
            };
            16
        ],
        centreline_m: vec![[0.01, 0.02]; 256],
        tip_m: [0.0, 0.1],
    };
    typed_round_trip(&shape);
    let chain = ChainPose {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: base_stamp(),
        inputs: max_inputs(),
        quality: Quality::Degraded,
        joints: vec![frame; 32],
        tip: frame,
    };
    typed_round_trip(&chain);
    let health = Health {
        stamp: base_stamp(),
        node: "n".repeat(64),
        uptime_s: 1e9,
        streams: vec![
            StreamHealth {
                name: "x".repeat(64),
                rate_hz: 1000.0,
                good: u64::MAX,
                bad: 0
            };
            64
        ],
        buses: vec![
            BusHealth {
                interface: "c".repeat(32),
                state: BusState::BusOff,
                error_frames: 1,
                bus_off: 2,
                error_passive: 3,
                arbitration_lost: 4,
                controller_overflow: 5
            };
            8
        ],
    };
    typed_round_trip(&health);
}

#[test]
fn one_past_every_upper_bound_is_refused_by_encode_and_decode() {
    fn both_refuse<M: WireMessage>(msg: &M, field: &str, max: usize) {
        let enc = codec::encode(msg).unwrap_err();
        assert!(
            matches!(&enc, CodecError::Invalid(SchemaError::TooLong { field: f, max: m, actual }) if f == field && *m == max && *actual == max + 1),
            "encode: {enc:?}"
        );
        let dec = codec::decode::<M>(&raw_encode(msg)).unwrap_err();
        assert!(
            matches!(&dec, CodecError::Invalid(SchemaError::TooLong { field: f, max: m, .. }) if f == field && *m == max),
            "decode: {dec:?}"
        );
    }
    let mut inputs = max_inputs();
    inputs.push(inputs[0].clone());
    let wrench = JointWrench {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: base_stamp(),
        inputs,
        quality: Quality::Ok,
        force_z_n: 1.0,
        torque_x_nm: 0.0,
        torque_y_nm: 0.0,
        force_z_std_n: 0.0,
        torque_x_std_nm: 0.0,
        torque_y_std_nm: 0.0,
    };
    both_refuse(&wrench, "inputs", 64);
    let chain = ChainPose {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: base_stamp(),
        inputs: vec![],
        quality: Quality::Ok,
        joints: vec![JointFrame::IDENTITY; 33],
        tip: JointFrame::IDENTITY,
    };
    both_refuse(&chain, "joints", 32);
    let grasp = GraspState {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: base_stamp(),
        inputs: vec![],
        quality: Quality::Ok,
        contact: false,
        fingers_in_contact: vec![false; 17],
        size_m: None,
        shape: None,
    };
    both_refuse(&grasp, "fingers_in_contact", 16);
    let health = Health {
        stamp: base_stamp(),
        node: String::new(),
        uptime_s: 0.0,
        streams: vec![],
        buses: vec![
            BusHealth {
                interface: "can0".into(),
                state: BusState::Unknown,
                error_frames: 0,
                bus_off: 0,
                error_passive: 0,
                arbitration_lost: 0,
                controller_overflow: 0
            };
            9
        ],
    };
    both_refuse(&health, "buses", 8);
}

#[test]
fn contact_state_with_mismatched_lengths_is_refused() {
    let contact = ContactState {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: base_stamp(),
        inputs: vec![],
        quality: Quality::Ok,
        segments_held_back: vec![true, false, false],
        delta_curvature_per_m: vec![0.2, 0.0],
        contact_segment: None,
        contact_position_m: None,
    };
    assert!(matches!(
        codec::encode(&contact),
        Err(CodecError::Invalid(SchemaError::LengthMismatch {
            expected: 3,
            actual: 2,
            ..
        }))
    ));
    assert!(codec::decode_any(&raw_encode(&contact)).is_err());
}

#[test]
fn contact_state_with_a_contact_segment_beyond_its_segments_or_a_negative_position_is_refused() {
    let good = ContactState {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: base_stamp(),
        inputs: vec![],
        quality: Quality::Ok,
        segments_held_back: vec![true, true, false],
        delta_curvature_per_m: vec![0.2, 0.1, 0.0],
        contact_segment: Some(2),
        contact_position_m: Some(0.08),
    };
    assert!(codec::encode(&good).is_ok());
    for bad in [
        ContactState {
            contact_segment: Some(3),
            ..good.clone()
        },
        ContactState {
            contact_position_m: Some(-0.01),
            ..good.clone()
        },
        ContactState {
            contact_position_m: Some(f64::NAN),
            ..good.clone()
        },
    ] {
        assert!(
            matches!(codec::encode(&bad), Err(CodecError::Invalid(_))),
            "{bad:?}"
        );
        assert!(codec::decode_any(&raw_encode(&bad)).is_err(), "{bad:?}");
    }
}

#[test]
fn header_is_two_bytes() {
    assert_eq!(HEADER_LEN, 2);
}
