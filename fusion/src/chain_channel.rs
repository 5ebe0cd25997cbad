//! One chain of stacked joints inside the engine: a chain pose each time
//! every joint has a new pose.
//!
//! Each joint pose comes with its joint's instant count (fused sets plus
//! instants left unfused, [`crate::gaps`]). Between two chain poses every
//! joint's count advances by the same when its poses are of one cycle
//! (its joints sample at one rate); that advance, less one, is the rounds
//! the chain missed because a joint had no pose. The chain keeps each
//! joint's last few poses not yet used and makes its pose from the newest
//! cycle all of them have, i.e. the largest advance every joint holds a
//! pose of: a joint whose pose of a cycle is missing, or whose poses come
//! a cycle or two after another's, never makes the chain join two cycles
//! or stay a cycle off.

use std::collections::VecDeque;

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
    /// The last [`POSES_KEPT`] poses of each joint not yet used in a chain
    /// pose, oldest first, each with its joint's instant count.
    pending: Vec<VecDeque<(JointPose, u64)>>,
    /// The instant count of each joint's pose in the last chain pose.
    used: Vec<Option<u64>>,
}

/// Poses kept per joint while the chain waits for the others': how far
/// (in cycles) one joint's poses may come ahead of another's.
const POSES_KEPT: usize = 8;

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
            pending: vec![VecDeque::new(); joints.len()],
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
        for (kept, _) in self
            .pending
            .iter_mut()
            .zip(&self.joints)
            .filter(|(_, &j)| j == joint)
        {
            if kept.len() == POSES_KEPT {
                kept.pop_front();
            }
            kept.push_back((pose.clone(), instant));
            used = true;
        }
        if !used || self.pending.iter().any(VecDeque::is_empty) {
            return None;
        }
        let picked = self.pick()?;
        let mut poses = Vec::with_capacity(self.pending.len());
        for ((kept, last), &at) in self.pending.iter_mut().zip(&mut self.used).zip(&picked.at) {
            let Some((pose, instant)) = kept.remove(at) else {
                continue;
            };
            *last = Some(instant);
            // Older poses are of cycles the chain has passed.
            kept.retain(|(_, i)| *i > instant);
            poses.push(pose);
        }
        let geometry = self.device.geometry.as_ref().unwrap_or(geometry);
        Some(ChainOutput {
            pose: chain_message(&poses, geometry, stamp),
            rounds_missed: picked.advance.saturating_sub(1),
        })
    }

    /// Which kept pose of each joint the chain pose is made of, and how
    /// many instants the joints advanced to it since the last chain pose:
    ///
    /// - the newest cycle every joint holds a pose of (the largest advance
    ///   all of them have); `None` while some joint has none of it yet;
    /// - the poses nearest in time to the laggard's newest
    ///   ([`ChainChannel::nearest_to_laggard`]) before the first chain
    ///   pose (no counts to advance from), when a joint's count went back
    ///   (its device was rebuilt), or when no cycle is common and a joint
    ///   already keeps [`POSES_KEPT`] poses (the joints' counts no longer
    ///   agree, e.g. an agent restarted with fresh sequences): the counts
    ///   start afresh from them.
    fn pick(&self) -> Option<Picked> {
        let advance =
            |j: usize, instant: u64| self.used[j].map_or(1, |l| instant.saturating_sub(l).max(1));
        let afresh = |advance: u64| self.nearest_to_laggard().map(|at| Picked { at, advance });
        let went_back =
            self.pending
                .iter()
                .zip(&self.used)
                .any(|(kept, last)| match (kept.back(), last) {
                    (Some((_, instant)), Some(last)) => instant <= last,
                    _ => false,
                });
        if self.used.iter().any(Option::is_none) || went_back {
            return afresh(1);
        }
        let common = self.pending[0]
            .iter()
            .map(|(_, instant)| advance(0, *instant))
            .filter(|&a| {
                self.pending
                    .iter()
                    .enumerate()
                    .skip(1)
                    .all(|(j, kept)| kept.iter().any(|(_, instant)| advance(j, *instant) == a))
            })
            .max();
        let Some(common) = common else {
            if !self.pending.iter().any(|kept| kept.len() == POSES_KEPT) {
                return None;
            }
            let least = self
                .pending
                .iter()
                .enumerate()
                .filter_map(|(j, kept)| kept.back().map(|(_, instant)| advance(j, *instant)))
                .min()
                .unwrap_or(1);
            return afresh(least);
        };
        let at = self
            .pending
            .iter()
            .enumerate()
            .map(|(j, kept)| {
                kept.iter()
                    .rposition(|(_, instant)| advance(j, *instant) == common)
                    .unwrap_or(kept.len() - 1)
            })
            .collect();
        Some(Picked {
            at,
            advance: common,
        })
    }
}

impl ChainChannel {
    /// When the counts start afresh: the newest pose of the joint whose
    /// newest is the oldest (the laggard), and each other joint's kept pose
    /// nearest to it in time (joints sample at one rate, so that is the
    /// same cycle, to within a board's phase). `None`, to wait, when one
    /// of those is more than half a joint's sample interval away (that
    /// joint has no pose of the laggard's cycle; with no interval measured
    /// yet, the nearest is taken).
    fn nearest_to_laggard(&self) -> Option<Vec<usize>> {
        let time = |entry: &(JointPose, u64)| entry.0.stamp.timestamp_ns;
        let t_lag = self
            .pending
            .iter()
            .filter_map(|kept| kept.back().map(time))
            .min()?;
        let half_interval = self
            .pending
            .iter()
            .flat_map(|kept| {
                kept.iter()
                    .zip(kept.iter().skip(1))
                    .map(|(a, b)| time(b).saturating_sub(time(a)))
            })
            .filter(|&d| d > 0)
            .min()
            .map(|d| d / 2);
        let mut at = Vec::with_capacity(self.pending.len());
        for kept in &self.pending {
            let (i, distance) = kept
                .iter()
                .enumerate()
                .map(|(i, entry)| (i, time(entry).abs_diff(t_lag)))
                .min_by_key(|&(_, d)| d)?;
            if half_interval.is_some_and(|h| distance > h) {
                return None;
            }
            at.push(i);
        }
        Some(at)
    }
}

/// The kept poses a chain pose is made of ([`ChainChannel::pick`]).
struct Picked {
    /// Index into each joint's kept poses.
    at: Vec<usize>,
    /// Instants advanced since the last chain pose.
    advance: u64,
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
