//! softmesh fusion: turns raw soft-robot samples into pose, wrench, shape and
//! contact.
//!
//! This library is sans-I/O: it never reads a clock, a socket, a file or a
//! device. Samples, time and calibration go in; fused outputs come out.
//! Processes compose it with transports.
//!
//! - [`model`]: the pure finger, joint and chain models of `MODELS.md`.
//! - [`calibration_file`]: the TOML calibration file read by agents, fusion and
//!   `softmesh model --config`, validated into [`model::ModelCalibration`].
//! - [`calibration_version`]: the content hash every fused message carries
//!   and a calibration with the text it came from.
//! - [`engine`]: the [`FusionEngine`] — samples and `now_ns` in,
//!   [`FusedOutput`]s out — configured by [`engine_config`].
//! - [`node`]: the [`FusionNode`] — the wire protocol of a fusion process
//!   around the engine: keyed payloads with their receive times, queries
//!   and time in; keyed fused messages and query answers out.
//! - [`clock`]: each source's clock, against which every stamp is checked.
//! - [`joint_estimator_modes`], [`joint_estimator`], [`joint_uncertainty`]:
//!   the causal Kalman filters of a joint's chords and pressures, in its
//!   modes (mean, bend), and the standard deviations of pose and wrench they
//!   and the calibration give.
//! - [`lag`], [`assembly`], [`classify`], [`history`]: its parts, usable alone
//!   (pressure lag compensation, duplicate filtering and set alignment, the
//!   KNN shape classifier and Wilson interval, time-indexed history).

mod aging;
mod aligner;
pub mod assembly;
pub mod calibration_file;
pub mod calibration_version;
mod chain_channel;
pub mod classify;
pub mod clock;
pub mod copies;
mod device;
pub mod discovery;
mod emitter;
pub mod encoded;
pub mod engine;
pub mod engine_config;
mod gaps;
pub mod grasp_features;
mod gripper_channel;
pub mod history;
mod history_pack;
mod history_ring;
pub mod interpolate;
mod joint_channel;
pub mod joint_estimator;
pub mod joint_estimator_modes;
pub mod joint_uncertainty;
pub mod lag;
pub mod model;
pub mod node;
pub mod output;
pub mod plausibility;
pub mod query;
mod recycle;
pub mod stats;

pub use classify::{
    cross_validate, cross_validate_grouped, features_from_ratios, wilson_interval, ShapeClassifier,
};
pub use engine::{EngineError, FusionEngine};
pub use engine_config::{EngineConfig, ResolvedEngineConfig};
pub use history::{History, HistoryError};
pub use lag::PressureLagCompensator;
pub use node::FusionNode;
pub use output::{FusedMessage, FusedOutput, Ingest};
pub use stats::EngineStats;
