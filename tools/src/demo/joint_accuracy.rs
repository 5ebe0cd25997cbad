//! How well the joints' published uncertainty describes their errors: the
//! share of errors inside the estimate's own 1σ band (≈ 68 % for a
//! well-calibrated Gaussian estimate; the target band is 60–76 %).

use softmesh_schema::{JointPose, JointWrench};

use super::accuracy::Proportion;

/// 1σ coverage of joint poses (per axis) and wrenches.
#[derive(Debug, Clone, Default)]
pub struct JointCoverage {
    /// Position errors, one trial per axis, within `position_std_m`.
    pub position: Proportion,
    /// F_z errors within `force_z_std_n`.
    pub force_z: Proportion,
    /// T_x and T_y errors within their standard deviations.
    pub torque: Proportion,
}

impl JointCoverage {
    /// Scores one pose estimate against its truth.
    pub fn add_pose(&mut self, estimate: &JointPose, truth: &JointPose) {
        for k in 0..3 {
            let error = (estimate.position_m[k] - truth.position_m[k]).abs();
            self.position.add(error <= estimate.position_std_m[k]);
        }
    }

    /// Scores one wrench estimate against its truth.
    pub fn add_wrench(&mut self, estimate: &JointWrench, truth: &JointWrench) {
        self.force_z
            .add((estimate.force_z_n - truth.force_z_n).abs() <= estimate.force_z_std_n);
        self.torque
            .add((estimate.torque_x_nm - truth.torque_x_nm).abs() <= estimate.torque_x_std_nm);
        self.torque
            .add((estimate.torque_y_nm - truth.torque_y_nm).abs() <= estimate.torque_y_std_nm);
    }
}

/// `62.1 %` or `-`.
pub fn percent(p: &Proportion) -> String {
    p.value()
        .map(|v| format!("{:.1} %", v * 100.0))
        .unwrap_or_else(|| "-".into())
}

#[cfg(test)]
mod tests {
    use super::*;
    use softmesh_schema::{Quality, SourceId, Stamp};

    fn wrench(fz: f64, std: f64) -> JointWrench {
        JointWrench {
            calibration: softmesh_schema::CalibrationId::NONE,
            stamp: Stamp::new(SourceId::new("s").unwrap(), 0, 0),
            inputs: vec![],
            quality: Quality::Ok,
            force_z_n: fz,
            torque_x_nm: 0.0,
            torque_y_nm: 0.0,
            force_z_std_n: std,
            torque_x_std_nm: 0.0,
            torque_y_std_nm: 0.0,
        }
    }

    #[test]
    fn an_error_counts_as_covered_only_inside_its_own_band() {
        let mut c = JointCoverage::default();
        let truth = wrench(5.0, 0.0);
        c.add_wrench(&wrench(5.4, 0.5), &truth);
        c.add_wrench(&wrench(4.0, 0.5), &truth);
        assert_eq!((c.force_z.successes, c.force_z.trials), (1, 2));
        assert_eq!(percent(&c.force_z), "50.0 %");
    }
}
