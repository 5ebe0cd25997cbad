//! The one error type of the models.

/// Why a model could not produce a result. Every variant says which input
/// was wrong and what range the model accepts.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// An input was NaN or infinite.
    #[error("{name} must be a finite number, got {value}")]
    NonFinite { name: &'static str, value: f64 },
    /// The finger pressure is beyond the hyperelastic model's range.
    #[error(
        "finger pressure {pressure_pa} Pa is out of the model's range: it must lie in \
         ({min_pa} Pa, {max_pa} Pa) for C10 = {c10_pa} Pa, C01 = {c01_pa} Pa"
    )]
    PressureOutOfRange {
        pressure_pa: f64,
        min_pa: f64,
        max_pa: f64,
        c10_pa: f64,
        c01_pa: f64,
    },
    /// No stretch reproduces this normalised resistance.
    #[error(
        "normalised resistance {ratio} of segment {segment} is out of the model's range for \
         gamma = {gamma}: it must be above {min_ratio} (below it the sensor would be \
         compressed past the point where the finger's centreline length stays positive)"
    )]
    ResistanceOutOfRange {
        segment: usize,
        ratio: f64,
        gamma: f64,
        min_ratio: f64,
    },
    /// The number of inputs does not match the configuration.
    #[error("{what}: expected {expected} values, got {got}")]
    CountMismatch {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// A joint needs at least three actuators to fix its configuration.
    #[error("a joint needs at least 3 actuators, got {got}")]
    TooFewActuators { got: usize },
    /// A length that must be positive was not.
    #[error("{what} {index} is {value} m; it must be positive")]
    NonPositiveLength {
        what: &'static str,
        index: usize,
        value: f64,
    },
    /// The joint would bend further than the model allows.
    #[error("bend angle {bend_rad} rad exceeds the model limit of {limit_rad} rad")]
    BendOutOfRange { bend_rad: f64, limit_rad: f64 },
    /// No constant-curvature joint reaches this position.
    #[error("position ({x}, {y}, {z}) m is not reachable by a constant-curvature joint: {reason}")]
    Unreachable {
        x: f64,
        y: f64,
        z: f64,
        reason: &'static str,
    },
    /// A calibration value is outside its physical range.
    #[error("invalid calibration: {0}")]
    InvalidCalibration(String),
}
