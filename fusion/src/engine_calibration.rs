//! Replacing the calibration of a running [`FusionEngine`].

use softmesh_schema::CalibrationId;

use super::{check_against_calibration, EngineError, FusionEngine};
use crate::calibration_version::calibration_id;
use crate::model::finger::FingerModel;
use crate::model::ModelCalibration;

impl FusionEngine {
    /// The content hash of the calibration in force, which every fresh
    /// output carries (degraded re-emissions keep the one they were fused
    /// with).
    pub fn calibration_id(&self) -> CalibrationId {
        self.calibration_id
    }

    /// Whether `calibration` could replace the one in force: valid, and
    /// fitting the configured devices (actuator counts, chain lengths).
    pub fn check_calibration(&self, calibration: &ModelCalibration) -> Result<(), EngineError> {
        calibration.validate()?;
        check_against_calibration(&self.config, calibration)?;
        for gripper in &self.grippers {
            for finger in &gripper.device.fingers {
                FingerModel::new(&calibration.finger_for(finger))?;
            }
        }
        Ok(())
    }

    /// Replaces the calibration from the next ingested sample on, once
    /// [`FusionEngine::check_calibration`] passes (else nothing changes).
    /// Every device starts afresh with it: the joints' filters and the
    /// samples waiting for a set, the fingers' unpaired readings and the
    /// chains' pending poses are dropped, so no output mixes two
    /// calibrations. Histories, sequences, clocks and counters are kept.
    pub fn set_calibration(&mut self, calibration: ModelCalibration) -> Result<(), EngineError> {
        self.check_calibration(&calibration)?;
        for joint in &mut self.joints {
            joint.recalibrate(&self.config, &calibration);
        }
        for gripper in &mut self.grippers {
            gripper.recalibrate(&calibration)?;
        }
        self.calibration_id = calibration_id(&calibration);
        self.calibration = calibration;
        self.build_chains();
        Ok(())
    }
}
