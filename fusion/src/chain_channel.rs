//! One chain of stacked joints inside the engine: a chain pose each time
//! every joint has a new pose.
//!
//! Each joint pose comes with its joint's instant count (fused sets plus
//! instants left unfused, [`crate::gaps`]). Between two chain poses every
//! joint's count advanced by at least one, by the same for all when the
//! poses are of one cycle (its joints sample at one rate); that advance,
//! less one, is the rounds the chain missed because a joint had no pose.
//! When every joint has a new pose but they advanced unequally, the poses
//! are of different cycles (one joint's pose of a cycle was missing and
//! its next one met another's of that cycle): the poses that are behind
//! are let go and the chain waits for those joints' next poses, so it is
//! never built from two cycles and never stays a cycle off after one
//! missing pose.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion};
use softmesh_schema::{ChainPose, InputRef, JointFrame, JointPose, Quality, Stamp};

use crate::engine_config::ChainDevice;
use crate::model::{chain_pose, ChainGeometry, ModelError};
use crate::output::worst_quality;

#[derive(Debug, Clone)]
pub(crate) struct ChainChannel {
    pub device: ChainDevice,
    /// Index of each joint in the engine's joint list, base to tip.
    joints: Vec<usize>,
    /// Newest pose of each joint not yet used in a chain pose, with its
    /// joint's instant count.
    pending: Vec<Option<(JointPose, u64)>>,
    /// The instant count of each joint's pose in the last chain pose.
    used: Vec<Option<u64>>,
}

/// A chain pose (or the model's refusal) and the rounds missed before it.
#[derive(Debug)]
pub(crate) struct ChainOutput {
    pub pose: Result<ChainPose, ModelError>,
    /// Chain poses that could not be made since the last one: a joint had
    /// no pose for them.
    pub rounds_missed: u64,
}

/// The pose of a joint as a rigid transform.
pub fn pose_isometry(pose: &JointPose) -> Isometry3<f64> {
    let m = Matrix3::from_fn(|i, j| pose.rotation[i][j]);
    let [x, y, z] = pose.position_m;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m)),
    )
}

fn frame(iso: &Isometry3<f64>) -> JointFrame {
    let m = iso.rotation.to_rotation_matrix();
    JointFrame {
        position_m: iso.translation.vector.into(),
        rotation: std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)])),
    }
}

impl ChainChannel {
    pub fn new(device: ChainDevice, joints: Vec<usize>) -> Self {
        Self {
            pending: vec![None; joints.len()],
            used: vec![None; joints.len()],
            device,
            joints,
        }
    }

    /// The same chain, its pending poses kept, its joints now at engine
    /// indices `joints` (the engine's joint list changed).
    pub fn renumbered(self, joints: Vec<usize>) -> Self {
        debug_assert_eq!(joints.len(), self.joints.len());
        Self { joints, ..self }
    }

    /// The engine's joint indices, base to tip.
    pub fn joints(&self) -> &[usize] {
        &self.joints
    }

    /// Takes a pose of the engine's joint `joint` (`instant`: its joint's
    /// instant count); returns the chain pose once every joint of the chain
    /// has a new one, computed with the chain's own geometry
    /// ([`ChainDevice::geometry`]) or else `geometry` (the calibration's).
    pub fn offer(
        &mut self,
        joint: usize,
        pose: &JointPose,
        instant: u64,
        geometry: &ChainGeometry,
        stamp: impl FnOnce(u64) -> Stamp,
    ) -> Option<ChainOutput> {
        let mut used = false;
        for (slot, _) in self
            .pending
            .iter_mut()
            .zip(&self.joints)
            .filter(|(_, &j)| j == joint)
        {
            *slot = Some((pose.clone(), instant));
            used = true;
        }
        if !used || self.pending.iter().any(Option::is_none) {
            return None;
        }
        let advances: Vec<u64> = self
            .pending
            .iter()
            .zip(&self.used)
            .map(|(slot, last)| {
                let instant = slot.as_ref().map_or(0, |(_, instant)| *instant);
                // A joint's count only grows, unless its device was rebuilt.
                last.map_or(1, |l| instant.saturating_sub(l).max(1))
            })
            .collect();
        let most = advances.iter().copied().max().unwrap_or(1);
        if advances.iter().any(|&a| a != most) {
            // Of different cycles: those behind wait for their next pose.
            for (slot, &advance) in self.pending.iter_mut().zip(&advances) {
                if advance < most {
                    *slot = None;
                }
            }
            return None;
        }
        let mut poses = Vec::with_capacity(self.pending.len());
        for (slot, last) in self.pending.iter_mut().zip(&mut self.used) {
            if let Some((pose, instant)) = slot.take() {
                *last = Some(instant);
                poses.push(pose);
            }
        }
        let geometry = self.device.geometry.as_ref().unwrap_or(geometry);
        Some(ChainOutput {
            pose: chain_message(&poses, geometry, stamp),
            rounds_missed: most.saturating_sub(1),
        })
    }
}

fn chain_message(
    poses: &[JointPose],
    geometry: &ChainGeometry,
    stamp: impl FnOnce(u64) -> Stamp,
) -> Result<ChainPose, ModelError> {
    let isometries: Vec<Isometry3<f64>> = poses.iter().map(pose_isometry).collect();
    let frames = chain_pose(&isometries, geometry)?;
    let newest = poses
        .iter()
        .map(|p| p.stamp.timestamp_ns)
        .max()
        .unwrap_or(0);
    let quality = poses
        .iter()
        .fold(Quality::Ok, |q, p| worst_quality(q, p.quality));
    Ok(ChainPose {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: stamp(newest),
        inputs: poses.iter().map(|p| InputRef::from(&p.stamp)).collect(),
        quality,
        joints: frames.joints.iter().map(frame).collect(),
        tip: frame(&frames.tip),
    })
}
