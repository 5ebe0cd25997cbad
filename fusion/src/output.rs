//! What the engine hands back: the verdict on each ingested sample and the
//! fused messages.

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
