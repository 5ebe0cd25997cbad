//! What the engine hands back: the verdict on each ingested sample and the
//! fused messages.

use softmesh_schema::codec::{self, CodecError, MessageKind, WireMessage};
use softmesh_schema::{
    ChainPose, ContactState, FingerShape, FusedKind, GraspState, InputRef, JointPose, JointWrench,
    Quality, Stamp,
};

/// What happened to one ingested sample.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Ingest {
    /// Fresh and usable: stored for fusion.
    Accepted,
    /// Seen before (same source and sequence): dropped.
    Duplicate,
    /// Older than the newest sample of its source: dropped.
    OutOfOrder,
    /// The (device, sensor) pair is not configured: dropped.
    UnknownStream,
    /// Stamped too far behind its source's newest stamp: dropped.
    Late,
    /// Stamped too far beyond its source's progress: dropped.
    Ahead,
    /// Flagged by its status bits, malformed or out of range: counted, not fused.
    Invalid(String),
}

/// One fused message.
#[derive(Debug, Clone, PartialEq)]
pub enum FusedMessage {
    Pose(JointPose),
    Wrench(JointWrench),
    Shape(FingerShape),
    Contact(ContactState),
    Grasp(GraspState),
    Chain(ChainPose),
}

impl FusedMessage {
    /// The key kind it is published under.
    pub fn kind(&self) -> FusedKind {
        match self {
            Self::Pose(_) => FusedKind::Pose,
            Self::Wrench(_) => FusedKind::Wrench,
            Self::Shape(_) => FusedKind::Shape,
            Self::Contact(_) => FusedKind::Contact,
            Self::Grasp(_) => FusedKind::Grasp,
            Self::Chain(_) => FusedKind::Chain,
        }
    }

    /// Its stamp.
    pub fn stamp(&self) -> &Stamp {
        match self {
            Self::Pose(m) => &m.stamp,
            Self::Wrench(m) => &m.stamp,
            Self::Shape(m) => &m.stamp,
            Self::Contact(m) => &m.stamp,
            Self::Grasp(m) => &m.stamp,
            Self::Chain(m) => &m.stamp,
        }
    }

    /// Marks it as computed with calibration `id`.
    pub fn set_calibration(&mut self, id: softmesh_schema::CalibrationId) {
        match self {
            Self::Pose(m) => m.calibration = id,
            Self::Wrench(m) => m.calibration = id,
            Self::Shape(m) => m.calibration = id,
            Self::Contact(m) => m.calibration = id,
            Self::Grasp(m) => m.calibration = id,
            Self::Chain(m) => m.calibration = id,
        }
    }

    /// The calibration it was computed with.
    pub fn calibration(&self) -> softmesh_schema::CalibrationId {
        match self {
            Self::Pose(m) => m.calibration,
            Self::Wrench(m) => m.calibration,
            Self::Shape(m) => m.calibration,
            Self::Contact(m) => m.calibration,
            Self::Grasp(m) => m.calibration,
            Self::Chain(m) => m.calibration,
        }
    }

    /// Its stamp, mutably.
    pub fn stamp_mut(&mut self) -> &mut Stamp {
        match self {
            Self::Pose(m) => &mut m.stamp,
            Self::Wrench(m) => &mut m.stamp,
            Self::Shape(m) => &mut m.stamp,
            Self::Contact(m) => &mut m.stamp,
            Self::Grasp(m) => &mut m.stamp,
            Self::Chain(m) => &mut m.stamp,
        }
    }

    /// The samples it was computed from.
    pub fn inputs(&self) -> &[InputRef] {
        match self {
            Self::Pose(m) => &m.inputs,
            Self::Wrench(m) => &m.inputs,
            Self::Shape(m) => &m.inputs,
            Self::Contact(m) => &m.inputs,
            Self::Grasp(m) => &m.inputs,
            Self::Chain(m) => &m.inputs,
        }
    }

    /// Its quality verdict.
    pub fn quality(&self) -> Quality {
        match self {
            Self::Pose(m) => m.quality,
            Self::Wrench(m) => m.quality,
            Self::Shape(m) => m.quality,
            Self::Contact(m) => m.quality,
            Self::Grasp(m) => m.quality,
            Self::Chain(m) => m.quality,
        }
    }

    /// Replaces its quality verdict.
    pub fn set_quality(&mut self, quality: Quality) {
        match self {
            Self::Pose(m) => m.quality = quality,
            Self::Wrench(m) => m.quality = quality,
            Self::Shape(m) => m.quality = quality,
            Self::Contact(m) => m.quality = quality,
            Self::Grasp(m) => m.quality = quality,
            Self::Chain(m) => m.quality = quality,
        }
    }
}

impl FusedMessage {
    /// Appends its wire encoding (the schema codec's) to `out`, which is
    /// left unchanged on error; allocates only to grow `out`.
    pub fn encode_into(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        match self {
            Self::Pose(m) => codec::encode_into(m, out),
            Self::Wrench(m) => codec::encode_into(m, out),
            Self::Shape(m) => codec::encode_into(m, out),
            Self::Contact(m) => codec::encode_into(m, out),
            Self::Grasp(m) => codec::encode_into(m, out),
            Self::Chain(m) => codec::encode_into(m, out),
        }
    }

    /// Its kind on the wire.
    pub fn wire_kind(&self) -> MessageKind {
        match self {
            Self::Pose(_) => JointPose::KIND,
            Self::Wrench(_) => JointWrench::KIND,
            Self::Shape(_) => FingerShape::KIND,
            Self::Contact(_) => ContactState::KIND,
            Self::Grasp(_) => GraspState::KIND,
            Self::Chain(_) => ChainPose::KIND,
        }
    }

    /// Makes it a copy of `from`, reusing its own vectors where the kinds
    /// match (a joint's pose and wrench: no allocation once their vectors
    /// are large enough).
    pub fn assign(&mut self, from: &FusedMessage) {
        match (self, from) {
            (Self::Pose(to), Self::Pose(from)) => assign_pose(to, from),
            (Self::Wrench(to), Self::Wrench(from)) => assign_wrench(to, from),
            (to, from) => *to = from.clone(),
        }
    }

    /// Its vectors, emptied, for messages made later (see
    /// [`crate::recycle`]).
    pub(crate) fn into_parts(self) -> (Vec<InputRef>, Option<Vec<f64>>) {
        match self {
            Self::Pose(m) => (m.inputs, Some(m.arc_lengths_m)),
            Self::Wrench(m) => (m.inputs, None),
            Self::Shape(m) => (m.inputs, None),
            Self::Contact(m) => (m.inputs, None),
            Self::Grasp(m) => (m.inputs, None),
            Self::Chain(m) => (m.inputs, None),
        }
    }
}

/// Every field named, so that a field added to the schema is not forgotten.
fn assign_pose(to: &mut JointPose, from: &JointPose) {
    let JointPose {
        stamp,
        inputs,
        quality,
        length_m,
        curvature_per_m,
        bend_rad,
        direction_rad,
        position_m,
        position_std_m,
        rotation,
        arc_lengths_m,
        calibration,
    } = from;
    to.stamp.clone_from(stamp);
    to.inputs.clone_from(inputs);
    to.quality = *quality;
    to.length_m = *length_m;
    to.curvature_per_m = *curvature_per_m;
    to.bend_rad = *bend_rad;
    to.direction_rad = *direction_rad;
    to.position_m = *position_m;
    to.position_std_m = *position_std_m;
    to.rotation = *rotation;
    to.arc_lengths_m.clone_from(arc_lengths_m);
    to.calibration = *calibration;
}

/// Every field named, as [`assign_pose`].
fn assign_wrench(to: &mut JointWrench, from: &JointWrench) {
    let JointWrench {
        stamp,
        inputs,
        quality,
        force_z_n,
        torque_x_nm,
        torque_y_nm,
        force_z_std_n,
        torque_x_std_nm,
        torque_y_std_nm,
        calibration,
    } = from;
    to.stamp.clone_from(stamp);
    to.inputs.clone_from(inputs);
    to.quality = *quality;
    to.force_z_n = *force_z_n;
    to.torque_x_nm = *torque_x_nm;
    to.torque_y_nm = *torque_y_nm;
    to.force_z_std_n = *force_z_std_n;
    to.torque_x_std_nm = *torque_x_std_nm;
    to.torque_y_std_nm = *torque_y_std_nm;
    to.calibration = *calibration;
}

/// The schema message inside a fused message, moved out.
impl From<FusedMessage> for softmesh_schema::codec::AnyMessage {
    fn from(message: FusedMessage) -> Self {
        match message {
            FusedMessage::Pose(m) => m.into(),
            FusedMessage::Wrench(m) => m.into(),
            FusedMessage::Shape(m) => m.into(),
            FusedMessage::Contact(m) => m.into(),
            FusedMessage::Grasp(m) => m.into(),
            FusedMessage::Chain(m) => m.into(),
        }
    }
}

/// A fused message and the device it belongs to; published under
/// `softmesh/<site>/fused/<device>/<message.kind()>` (scoped by the mesh,
/// see [`softmesh_schema::mesh`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FusedOutput {
    pub device: String,
    pub message: FusedMessage,
}

/// The less trustworthy of two verdicts (Ok < Degraded < Invalid).
pub fn worst_quality(a: Quality, b: Quality) -> Quality {
    fn rank(q: Quality) -> u8 {
        match q {
            Quality::Ok => 0,
            Quality::Degraded => 1,
            Quality::Invalid => 2,
        }
    }
    if rank(b) > rank(a) {
        b
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use softmesh_schema::{InputRef, SourceId};

    use super::*;

    fn pose(t_ns: u64, inputs: usize, arcs: usize) -> JointPose {
        let source = SourceId::new("j1.a1").unwrap();
        JointPose {
            calibration: softmesh_schema::CalibrationId::NONE,
            stamp: Stamp::new(source.clone(), t_ns, 7),
            inputs: vec![InputRef::from(&Stamp::new(source, t_ns, 3)); inputs],
            quality: Quality::Degraded,
            length_m: 0.05,
            curvature_per_m: 1.5,
            bend_rad: 0.1,
            direction_rad: -0.4,
            position_m: [0.001, 0.002, 0.05],
            position_std_m: [1e-4; 3],
            rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            arc_lengths_m: (0..arcs).map(|i| 0.05 + i as f64 * 1e-3).collect(),
        }
    }

    #[test]
    fn assigning_a_pose_copies_it_into_the_vectors_already_there() {
        let mut slot = FusedMessage::Pose(pose(1, 8, 4));
        let (inputs_at, arcs_at) = match &slot {
            FusedMessage::Pose(p) => (p.inputs.as_ptr(), p.arc_lengths_m.as_ptr()),
            _ => unreachable!(),
        };
        let newer = FusedMessage::Pose(pose(2, 4, 4));
        slot.assign(&newer);
        assert_eq!(slot, newer);
        let FusedMessage::Pose(p) = &slot else {
            unreachable!()
        };
        assert_eq!(p.inputs.as_ptr(), inputs_at, "the inputs were reused");
        assert_eq!(p.arc_lengths_m.as_ptr(), arcs_at, "the arcs were reused");
    }

    #[test]
    fn assigning_another_kind_replaces_the_message() {
        let mut slot = FusedMessage::Pose(pose(1, 8, 4));
        let mut wrench = softmesh_schema::JointWrench {
            calibration: softmesh_schema::CalibrationId::NONE,
            stamp: Stamp::new(SourceId::new("x").unwrap(), 5, 1),
            inputs: Vec::new(),
            quality: Quality::Ok,
            force_z_n: 1.0,
            torque_x_nm: 0.1,
            torque_y_nm: 0.2,
            force_z_std_n: 0.01,
            torque_x_std_nm: 0.001,
            torque_y_std_nm: 0.002,
        };
        slot.assign(&FusedMessage::Wrench(wrench.clone()));
        assert_eq!(slot, FusedMessage::Wrench(wrench.clone()));
        wrench.force_z_n = 2.0;
        slot.assign(&FusedMessage::Wrench(wrench.clone()));
        assert_eq!(slot, FusedMessage::Wrench(wrench));
    }

    #[test]
    fn a_message_encodes_to_what_the_codec_gives_its_schema_message() {
        let message = FusedMessage::Pose(pose(3, 8, 4));
        let mut out = vec![0xAA];
        message.encode_into(&mut out).unwrap();
        let alone: codec::AnyMessage = message.clone().into();
        assert_eq!(&out[1..], alone.encode().unwrap().as_slice());
        assert_eq!(message.wire_kind(), alone.kind());
        // A message the codec refuses leaves the buffer as it was.
        let mut bad = pose(3, 8, 4);
        bad.length_m = f64::NAN;
        let mut out = vec![0xAA];
        assert!(FusedMessage::Pose(bad).encode_into(&mut out).is_err());
        assert_eq!(out, [0xAA]);
    }
}
