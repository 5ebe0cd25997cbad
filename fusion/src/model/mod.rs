//! Pure models of the two seed systems, following `MODELS.md`.
//!
//! Every function here is a pure function of its inputs and calibration:
//! no I/O, no clock reads, no global state. Inputs out of the model's range
//! give a typed [`ModelError`], never NaN and never a panic.
//!
//! Conventions: SI units (m, Pa relative to ambient, N, N·m, rad); angles in
//! radians (degree-calibrated constants are converted inside); right-handed
//! frames.

mod calibration;
mod chain;
mod error;
pub mod finger;
pub mod joint;

pub use calibration::{
    ActuatorCalibration, ActuatorUnit, EstimatorNoise, FingerCalibration, GripperGeometry,
    JointGeometry, JointWorkspace, ModelCalibration, SegmentCalibration,
};
pub use chain::{chain_pose, ChainFrames, ChainGeometry};
pub use error::ModelError;

pub(crate) fn ensure_finite(name: &'static str, value: f64) -> Result<f64, ModelError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ModelError::NonFinite { name, value })
    }
}
