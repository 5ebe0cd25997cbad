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

pub mod calibration_file;
pub mod model;
