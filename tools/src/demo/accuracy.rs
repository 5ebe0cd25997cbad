//! Accuracy of fused estimates against the simulator's ground truth, as
//! they arrive over the mesh. Pure: messages in, figures out.

use std::collections::{BTreeMap, VecDeque};

use softmesh_fusion::classify::wilson_interval;
use softmesh_schema::codec::AnyMessage;
use softmesh_schema::{FusedKind, Quality};

use super::grasp_accuracy::GraspAccuracy;

/// Truth within this distance in time of an estimate is its match.
pub const MATCH_WINDOW_NS: u64 = 15_000_000;
/// Truth kept per stream.
const TRUTH_KEPT: usize = 4096;

/// Running sums of one error series.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ErrorSeries {
    pub count: u64,
    sum_sq: f64,
    sum: f64,
    sum_abs: f64,
    truth_min: f64,
    truth_max: f64,
}

impl ErrorSeries {
    pub(crate) fn add(&mut self, error: f64, truth: f64) {
        if self.count == 0 {
            self.truth_min = truth;
            self.truth_max = truth;
        }
        self.count += 1;
        self.sum_sq += error * error;
        self.sum += error;
        self.sum_abs += error.abs();
        self.truth_min = self.truth_min.min(truth);
        self.truth_max = self.truth_max.max(truth);
    }

    /// Root mean square error.
    pub fn rmse(&self) -> Option<f64> {
        (self.count > 0).then(|| (self.sum_sq / self.count as f64).sqrt())
    }

    /// RMSE over the range of the truth.
    pub fn nrmse(&self) -> Option<f64> {
        let range = self.truth_max - self.truth_min;
        self.rmse().filter(|_| range > 0.0).map(|r| r / range)
    }

    /// Mean signed error.
    pub fn mean(&self) -> Option<f64> {
        (self.count > 0).then(|| self.sum / self.count as f64)
    }

    /// Mean absolute error.
    pub fn mean_abs(&self) -> Option<f64> {
        (self.count > 0).then(|| self.sum_abs / self.count as f64)
    }
}

/// Successes out of trials, with the Wilson 95 % interval.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Proportion {
    pub successes: u64,
    pub trials: u64,
}

impl Proportion {
    pub(crate) fn add(&mut self, success: bool) {
        self.trials += 1;
        self.successes += u64::from(success);
    }

    pub fn value(&self) -> Option<f64> {
        (self.trials > 0).then(|| self.successes as f64 / self.trials as f64)
    }

    pub fn wilson95(&self) -> Option<(f64, f64)> {
        (self.trials > 0).then(|| wilson_interval(self.successes, self.trials, 1.96))
    }
}

/// Everything the demo measures.
#[derive(Debug, Clone, Default)]
pub struct Accuracy {
    truth: BTreeMap<(String, FusedKind), VecDeque<AnyMessage>>,
    /// Position error norm [m] (truth = its joint length, for the %).
    pub position: ErrorSeries,
    /// Sum of matched true joint lengths, for the error as % of length.
    joint_length_sum: f64,
    /// Manipulator tip position error [m].
    pub chain_tip: ErrorSeries,
    /// Position error of each joint's top plate in the chain base frame
    /// (`ChainPose.joints[i]`, every joint of every chain pose) [m].
    pub chain_joints: ErrorSeries,
    /// Fingertip position error [m] (finger frame).
    pub finger_tip: ErrorSeries,
    pub force_z: ErrorSeries,
    pub torque: ErrorSeries,
    /// Size error as a fraction of the true size.
    pub size: ErrorSeries,
    /// Class per grasp estimate (samples of one grasp are not independent:
    /// [`GraspAccuracy::class_over_grasps`] is the figure to quote).
    pub class: Proportion,
    /// Contact location, held-back flags and class over grasps.
    pub grasp: GraspAccuracy,
    /// 1σ coverage of the joints' published uncertainty.
    pub joint_coverage: super::joint_accuracy::JointCoverage,
    /// Estimates with no truth near them in time.
    pub unmatched: u64,
    /// Estimates flagged degraded or invalid.
    pub not_ok: u64,
}

impl Accuracy {
    /// Remembers a truth message of `device`.
    pub fn add_truth(&mut self, device: &str, kind: FusedKind, message: AnyMessage) {
        if let AnyMessage::GraspState(g) = &message {
            self.grasp.add_truth_grasp(g);
        }
        let series = self.truth.entry((device.to_owned(), kind)).or_default();
        series.push_back(message);
        if series.len() > TRUTH_KEPT {
            series.pop_front();
        }
    }

    fn truth_near(&self, device: &str, kind: FusedKind, t_ns: u64) -> Option<&AnyMessage> {
        let series = self.truth.get(&(device.to_owned(), kind))?;
        series
            .iter()
            .min_by_key(|m| m.stamp().timestamp_ns.abs_diff(t_ns))
            .filter(|m| m.stamp().timestamp_ns.abs_diff(t_ns) <= MATCH_WINDOW_NS)
    }

    /// Scores one fused estimate of `device` against the truth nearest it.
    pub fn add_estimate(&mut self, device: &str, kind: FusedKind, estimate: &AnyMessage) {
        let t = estimate.stamp().timestamp_ns;
        if quality(estimate) != Quality::Ok {
            self.not_ok += 1;
            return;
        }
        let Some(truth) = self.truth_near(device, kind, t).cloned() else {
            self.unmatched += 1;
            return;
        };
        match (estimate, &truth) {
            (AnyMessage::JointPose(e), AnyMessage::JointPose(t)) => {
                self.position
                    .add(distance(&e.position_m, &t.position_m), t.length_m);
                self.joint_length_sum += t.length_m;
                self.joint_coverage.add_pose(e, t);
            }
            (AnyMessage::JointWrench(e), AnyMessage::JointWrench(t)) => {
                self.force_z.add(e.force_z_n - t.force_z_n, t.force_z_n);
                self.torque
                    .add(e.torque_x_nm - t.torque_x_nm, t.torque_x_nm);
                self.torque
                    .add(e.torque_y_nm - t.torque_y_nm, t.torque_y_nm);
                self.joint_coverage.add_wrench(e, t);
            }
            (AnyMessage::GraspState(e), AnyMessage::GraspState(t)) => {
                if let (Some(es), Some(ts)) = (e.size_m, t.size_m) {
                    if t.contact && ts > 0.0 {
                        self.size.add((es - ts) / ts, ts);
                    }
                }
                if let (Some(ec), Some(tc)) = (&e.shape, &t.shape) {
                    if t.contact {
                        self.class.add(ec.class == tc.class);
                    }
                }
                self.grasp.add_grasp(e, t);
            }
            (AnyMessage::ChainPose(e), AnyMessage::ChainPose(t)) => {
                if e.joints.len() != t.joints.len() {
                    self.unmatched += 1;
                    return;
                }
                let d = distance(&e.tip.position_m, &t.tip.position_m);
                self.chain_tip.add(d, 0.0);
                for (ej, tj) in e.joints.iter().zip(&t.joints) {
                    let d = distance(&ej.position_m, &tj.position_m);
                    self.chain_joints.add(d, 0.0);
                }
            }
            (AnyMessage::FingerShape(e), AnyMessage::FingerShape(t)) => {
                self.finger_tip.add(distance(&e.tip_m, &t.tip_m), 0.0);
            }
            (AnyMessage::ContactState(e), AnyMessage::ContactState(t)) => {
                self.grasp.add_contact(e, t);
            }
            _ => self.unmatched += 1,
        }
    }

    /// Position RMSE as a percentage of the mean true joint length.
    pub fn position_percent_of_length(&self) -> Option<f64> {
        let mean_length = self.joint_length_sum / self.position.count.max(1) as f64;
        self.position
            .rmse()
            .filter(|_| mean_length > 0.0)
            .map(|r| 100.0 * r / mean_length)
    }
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn quality(message: &AnyMessage) -> Quality {
    match message {
        AnyMessage::JointPose(m) => m.quality,
        AnyMessage::JointWrench(m) => m.quality,
        AnyMessage::FingerShape(m) => m.quality,
        AnyMessage::ContactState(m) => m.quality,
        AnyMessage::GraspState(m) => m.quality,
        AnyMessage::ChainPose(m) => m.quality,
        _ => Quality::Ok,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use softmesh_schema::{JointPose, SourceId, Stamp};

    fn pose(t: u64, x: f64, quality: Quality) -> AnyMessage {
        AnyMessage::JointPose(JointPose {
            calibration: softmesh_schema::CalibrationId::NONE,
            stamp: Stamp {
                source: SourceId::new("s").unwrap(),
                timestamp_ns: t,
                sequence: 0,
            },
            inputs: vec![],
            quality,
            length_m: 0.05,
            curvature_per_m: 0.0,
            bend_rad: 0.0,
            direction_rad: 0.0,
            position_m: [x, 0.0, 0.05],
            position_std_m: [0.0; 3],
            rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            arc_lengths_m: vec![0.05; 4],
        })
    }

    #[test]
    fn position_error_is_matched_to_the_nearest_truth_in_time() {
        let mut acc = Accuracy::default();
        acc.add_truth("j1", FusedKind::Pose, pose(1_000_000_000, 0.0, Quality::Ok));
        acc.add_truth(
            "j1",
            FusedKind::Pose,
            pose(1_010_000_000, 0.010, Quality::Ok),
        );
        acc.add_estimate(
            "j1",
            FusedKind::Pose,
            &pose(1_009_000_000, 0.013, Quality::Ok),
        );
        assert!((acc.position.rmse().unwrap() - 0.003).abs() < 1e-12);
        assert!((acc.position_percent_of_length().unwrap() - 6.0).abs() < 1e-9);
    }

    #[test]
    fn estimates_without_truth_nearby_or_not_ok_are_not_scored() {
        let mut acc = Accuracy::default();
        acc.add_truth("j1", FusedKind::Pose, pose(0, 0.0, Quality::Ok));
        acc.add_estimate(
            "j1",
            FusedKind::Pose,
            &pose(MATCH_WINDOW_NS + 1, 0.0, Quality::Ok),
        );
        acc.add_estimate("j1", FusedKind::Pose, &pose(0, 0.0, Quality::Degraded));
        assert_eq!((acc.unmatched, acc.not_ok, acc.position.count), (1, 1, 0));
    }

    fn chain(t: u64, joints: &[[f64; 3]], tip: [f64; 3]) -> AnyMessage {
        use softmesh_schema::{ChainPose, JointFrame};
        let frame = |p: [f64; 3]| JointFrame {
            position_m: p,
            ..JointFrame::IDENTITY
        };
        AnyMessage::ChainPose(ChainPose {
            calibration: softmesh_schema::CalibrationId::NONE,
            stamp: Stamp {
                source: SourceId::new("s").unwrap(),
                timestamp_ns: t,
                sequence: 0,
            },
            inputs: vec![],
            quality: Quality::Ok,
            joints: joints.iter().copied().map(frame).collect(),
            tip: frame(tip),
        })
    }

    #[test]
    fn chain_poses_score_the_tip_and_each_joints_top_plate_separately() {
        let mut acc = Accuracy::default();
        let truth = chain(0, &[[0.0, 0.0, 0.05], [0.0, 0.0, 0.11]], [0.0, 0.0, 0.12]);
        acc.add_truth("arm", FusedKind::Chain, truth);
        let estimate = chain(
            0,
            &[[0.003, 0.0, 0.05], [0.0, 0.004, 0.11]],
            [0.0, 0.0, 0.12],
        );
        acc.add_estimate("arm", FusedKind::Chain, &estimate);
        assert_eq!(acc.chain_tip.rmse(), Some(0.0));
        assert_eq!(acc.chain_joints.count, 2);
        let rms = ((0.003f64.powi(2) + 0.004f64.powi(2)) / 2.0).sqrt();
        assert!((acc.chain_joints.rmse().unwrap() - rms).abs() < 1e-15);
        // A chain of another length is not compared joint by joint.
        acc.add_estimate("arm", FusedKind::Chain, &chain(0, &[[0.0; 3]], [0.0; 3]));
        assert_eq!((acc.unmatched, acc.chain_joints.count), (1, 2));
    }

    #[test]
    fn nrmse_divides_by_the_truth_range() {
        let mut s = ErrorSeries::default();
        s.add(1.0, 0.0);
        s.add(-1.0, 10.0);
        assert_eq!(s.rmse(), Some(1.0));
        assert_eq!(s.nrmse(), Some(0.1));
        assert_eq!(s.mean(), Some(0.0));
    }
}
