//! The largest binary encoding of each message kind.
//!
//! Every collection and name in a message has a bound ([`crate::validate`]),
//! and the codec refuses to encode a message over one, so each kind has a
//! largest encoding. Transports size fixed buffers with it (iceoryx2 slice
//! lengths). The figures follow postcard's layout: a `u64` takes at most 10
//! bytes (varint), an `f32` 4 and an `f64` 8, a `bool`, a `u8` and a small
//! enum tag 1; a string or list carries its length as a varint (1 byte up
//! to 127, 2 up to 16 383) before its items; fixed arrays carry none; an
//! `Option` is a 1-byte tag and the value. The tests build the largest
//! message of each kind and check its encoding is exactly this long.

use super::{MessageKind, HEADER_LEN};
use crate::device::MAX_DEVICE_SENSORS;
use crate::fused::{MAX_CENTRELINE_POINTS, MAX_FINGERS, MAX_INPUTS, MAX_SEGMENTS};
use crate::health::{MAX_BUSES, MAX_INTERFACE_LEN, MAX_NAME_LEN, MAX_STREAMS};
use crate::keys::MAX_SEGMENT_LEN;
use crate::{ActuatorCycle, BusCycle, ChainPose, JointPose, ResistanceSample, SourceId};

const U64: usize = 10;
const F32: usize = 4;
const F64: usize = 8;
const BYTE: usize = 1;

/// Bytes of a postcard varint holding `n` (a length prefix).
const fn varint(n: usize) -> usize {
    let mut bytes = 1;
    let mut rest = n >> 7;
    while rest > 0 {
        bytes += 1;
        rest >>= 7;
    }
    bytes
}

/// A string of at most `max` bytes.
const fn string(max: usize) -> usize {
    varint(max) + max
}

/// A list of at most `max` items of at most `item` bytes each.
const fn list(max: usize, item: usize) -> usize {
    varint(max) + max * item
}

const STAMP: usize = string(SourceId::MAX_LEN) + U64 + U64;
const INPUT_REF: usize = string(SourceId::MAX_LEN) + U64 + U64;
/// Stamp, inputs and quality: the head of every fused message.
/// Stamp, inputs and quality, and the calibration id every fused message
/// ends with.
const FUSED_HEAD: usize = STAMP + list(MAX_INPUTS, INPUT_REF) + BYTE + U64;
const FRAME: usize = 3 * F64 + 9 * F64;

const ACTUATOR_SAMPLE: usize = STAMP + F32 + F32 + BYTE;
const RESISTANCE_SAMPLE: usize = STAMP + list(ResistanceSample::MAX_SEGMENTS, F32) + F32 + BYTE;
const ACTUATOR_CYCLE: usize = list(
    ActuatorCycle::MAX_ENTRIES,
    string(MAX_SEGMENT_LEN) + ACTUATOR_SAMPLE,
);
const BUS_CYCLE: usize = list(
    BusCycle::MAX_DEVICES,
    string(MAX_SEGMENT_LEN) + ACTUATOR_CYCLE,
);
const JOINT_POSE: usize =
    FUSED_HEAD + 4 * F64 + 3 * F64 + 3 * F64 + 9 * F64 + list(JointPose::MAX_ACTUATORS, F64);
const JOINT_WRENCH: usize = FUSED_HEAD + 3 * F64 + 3 * F64;
const FINGER_SHAPE: usize = FUSED_HEAD
    + list(MAX_SEGMENTS, 3 * F64 + BYTE)
    + list(MAX_CENTRELINE_POINTS, 2 * F64)
    + 2 * F64;
const CONTACT_STATE: usize =
    FUSED_HEAD + list(MAX_SEGMENTS, BYTE) + list(MAX_SEGMENTS, F64) + (BYTE + BYTE) + (BYTE + F64);
const GRASP_STATE: usize =
    FUSED_HEAD + BYTE + list(MAX_FINGERS, BYTE) + (BYTE + F64) + (BYTE + BYTE + F64);
const CHAIN_POSE: usize = FUSED_HEAD + list(ChainPose::MAX_JOINTS, FRAME) + FRAME;
const HEALTH: usize = STAMP
    + string(MAX_NAME_LEN)
    + F64
    + list(MAX_STREAMS, string(MAX_NAME_LEN) + F64 + U64 + U64)
    + list(MAX_BUSES, string(MAX_INTERFACE_LEN) + BYTE + 5 * U64);

/// The largest is a joint's (a joint has no gripper geometry: its tag alone).
const DEVICE_DESCRIPTION: usize = STAMP
    + string(MAX_SEGMENT_LEN)
    + BYTE
    + list(MAX_DEVICE_SENSORS, string(MAX_SEGMENT_LEN))
    + (BYTE + F64 + F64 + (BYTE + string(MAX_SEGMENT_LEN)) + (BYTE + string(MAX_SEGMENT_LEN)))
    + BYTE;

/// The largest valid message of `kind`, in bytes, header included: no
/// message the codec encodes or accepts is longer.
pub const fn max_encoded_len(kind: MessageKind) -> usize {
    HEADER_LEN
        + match kind {
            MessageKind::ActuatorSample => ACTUATOR_SAMPLE,
            MessageKind::ResistanceSample => RESISTANCE_SAMPLE,
            MessageKind::ActuatorCycle => ACTUATOR_CYCLE,
            MessageKind::BusCycle => BUS_CYCLE,
            MessageKind::JointPose => JOINT_POSE,
            MessageKind::JointWrench => JOINT_WRENCH,
            MessageKind::FingerShape => FINGER_SHAPE,
            MessageKind::ContactState => CONTACT_STATE,
            MessageKind::GraspState => GRASP_STATE,
            MessageKind::ChainPose => CHAIN_POSE,
            MessageKind::Health => HEALTH,
            MessageKind::DeviceDescription => DEVICE_DESCRIPTION,
        }
}

#[cfg(test)]
#[path = "bounds_tests.rs"]
mod tests;
