//! Each kind's bound is the length of its largest valid message: every
//! collection full, every name at its longest, every integer at its
//! widest varint.

use super::*;
use crate::codec::{encode, encoding_name_of, kind_of_encoding, WireMessage};
use crate::{
    ActuatorSample, BusHealth, BusState, ContactState, CycleEntry, DeviceCycle, FingerShape,
    GraspState, Health, InputRef, JointFrame, JointWrench, Quality, SampleStatus, SegmentState,
    ShapeClass, ShapeEstimate, Stamp, StreamHealth,
};

/// A name of `len` bytes, distinct for each `i`.
fn name(i: usize, len: usize) -> String {
    let head = format!("n{i}-");
    format!("{head}{}", "x".repeat(len - head.len()))
}

fn stamp() -> Stamp {
    Stamp::new(
        SourceId::new(&name(0, SourceId::MAX_LEN)).unwrap(),
        u64::MAX,
        u64::MAX,
    )
}

fn inputs() -> Vec<InputRef> {
    vec![InputRef::from(&stamp()); MAX_INPUTS]
}

fn sample() -> ActuatorSample {
    ActuatorSample {
        stamp: stamp(),
        pressure_pa: 1.0,
        range_m: 1.0,
        status: SampleStatus::ALL,
    }
}

fn cycle() -> ActuatorCycle {
    ActuatorCycle {
        samples: (0..ActuatorCycle::MAX_ENTRIES)
            .map(|i| CycleEntry {
                sensor: name(i, MAX_SEGMENT_LEN),
                sample: sample(),
            })
            .collect(),
    }
}

fn assert_bound<M: WireMessage>(largest: M) {
    let bytes = encode(&largest).expect("the largest message is valid");
    assert_eq!(
        bytes.len(),
        max_encoded_len(M::KIND),
        "{}: the largest message's encoding and the bound differ",
        M::KIND
    );
}

#[test]
fn raw_sample_bounds_are_the_largest_raw_samples() {
    assert_bound(sample());
    assert_bound(ResistanceSample {
        stamp: stamp(),
        resistances_ohm: vec![1.0; ResistanceSample::MAX_SEGMENTS],
        pressure_pa: 1.0,
        status: SampleStatus::ALL,
    });
}

#[test]
fn cycle_bounds_are_the_largest_device_and_bus_cycles() {
    assert_bound(cycle());
    assert_bound(BusCycle {
        devices: (0..BusCycle::MAX_DEVICES)
            .map(|i| DeviceCycle {
                device: name(i, MAX_SEGMENT_LEN),
                cycle: cycle(),
            })
            .collect(),
    });
}

#[test]
fn fused_bounds_are_the_largest_fused_messages() {
    let frame = JointFrame::IDENTITY;
    assert_bound(JointPose {
        calibration: crate::CalibrationId(u64::MAX),
        stamp: stamp(),
        inputs: inputs(),
        quality: Quality::Invalid,
        length_m: 1.0,
        curvature_per_m: 1.0,
        bend_rad: 1.0,
        direction_rad: 1.0,
        position_m: frame.position_m,
        position_std_m: [0.0; 3],
        rotation: frame.rotation,
        arc_lengths_m: vec![1.0; JointPose::MAX_ACTUATORS],
    });
    assert_bound(JointWrench {
        calibration: crate::CalibrationId(u64::MAX),
        stamp: stamp(),
        inputs: inputs(),
        quality: Quality::Invalid,
        force_z_n: 1.0,
        torque_x_nm: 1.0,
        torque_y_nm: 1.0,
        force_z_std_n: 0.0,
        torque_x_std_nm: 0.0,
        torque_y_std_nm: 0.0,
    });
    assert_bound(ChainPose {
        calibration: crate::CalibrationId(u64::MAX),
        stamp: stamp(),
        inputs: inputs(),
        quality: Quality::Invalid,
        joints: vec![frame; ChainPose::MAX_JOINTS],
        tip: frame,
    });
    assert_bound(FingerShape {
        calibration: crate::CalibrationId(u64::MAX),
        stamp: stamp(),
        inputs: inputs(),
        quality: Quality::Invalid,
        segments: vec![
            SegmentState {
                pressure_curvature_per_m: 1.0,
                resistance_curvature_per_m: 1.0,
                delta_curvature_per_m: 1.0,
                held_back: true,
            };
            MAX_SEGMENTS
        ],
        centreline_m: vec![[1.0, 1.0]; MAX_CENTRELINE_POINTS],
        tip_m: [1.0, 1.0],
    });
    assert_bound(ContactState {
        calibration: crate::CalibrationId(u64::MAX),
        stamp: stamp(),
        inputs: inputs(),
        quality: Quality::Invalid,
        segments_held_back: vec![true; MAX_SEGMENTS],
        delta_curvature_per_m: vec![1.0; MAX_SEGMENTS],
        contact_segment: Some((MAX_SEGMENTS - 1) as u8),
        contact_position_m: Some(1.0),
    });
    assert_bound(GraspState {
        calibration: crate::CalibrationId(u64::MAX),
        stamp: stamp(),
        inputs: inputs(),
        quality: Quality::Invalid,
        contact: true,
        fingers_in_contact: vec![true; MAX_FINGERS],
        size_m: Some(1.0),
        shape: Some(ShapeEstimate {
            class: ShapeClass::Square,
            confidence: 1.0,
        }),
    });
}

#[test]
fn health_bound_is_the_largest_health_report() {
    assert_bound(Health {
        stamp: stamp(),
        node: name(0, MAX_NAME_LEN),
        uptime_s: 1.0,
        streams: (0..MAX_STREAMS)
            .map(|i| StreamHealth {
                name: name(i, MAX_NAME_LEN),
                rate_hz: 1.0,
                good: u64::MAX,
                bad: u64::MAX,
            })
            .collect(),
        buses: (0..MAX_BUSES)
            .map(|i| BusHealth {
                interface: name(i, MAX_INTERFACE_LEN),
                state: BusState::Unknown,
                error_frames: u64::MAX,
                bus_off: u64::MAX,
                error_passive: u64::MAX,
                arbitration_lost: u64::MAX,
                controller_overflow: u64::MAX,
            })
            .collect(),
    });
}

#[test]
fn every_encoding_name_names_its_kind_and_nothing_else_does() {
    for kind in MessageKind::ALL {
        assert_eq!(kind_of_encoding(&encoding_name_of(kind)), Some(kind));
    }
    for other in [
        "test",
        "application/postcard",
        "application/postcard; schema=softmesh.Nope; version=3",
        "application/json; schema=softmesh.ActuatorSample; version=3",
    ] {
        assert_eq!(kind_of_encoding(other), None, "{other}");
    }
}

#[test]
fn the_device_description_bound_is_the_largest_joint_description() {
    use crate::{DescribedKind, DeviceDescription, JointGeometry};
    assert_bound(DeviceDescription {
        stamp: stamp(),
        device: name(99, MAX_SEGMENT_LEN),
        kind: DescribedKind::Joint,
        sensors: (0..crate::device::MAX_DEVICE_SENSORS)
            .map(|i| name(i, MAX_SEGMENT_LEN))
            .collect(),
        joint: Some(JointGeometry {
            pitch_diameter_m: 1.0,
            plate_offset_m: 1.0,
            parent: Some(name(100, MAX_SEGMENT_LEN)),
            chain: Some(name(101, MAX_SEGMENT_LEN)),
        }),
        gripper: None,
    });
}
