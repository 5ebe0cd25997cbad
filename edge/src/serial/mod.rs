//! The serial inputs of the edge agent (framing and CSV decoding are
//! `softmesh_codec::serial`'s):
//!
//! * [`config`] — the port settings of one board;
//! * [`port`] — [`SerialBoard`], the [`Source`](softmesh_codec::source::Source)
//!   that reads a serial device (or pty) and reconnects after a disconnect.

pub mod config;
pub mod port;

pub use config::{SerialConfig, SerialConfigError, SerialSettings};
pub use port::{PortOpener, SerialBoard, TokioSerialOpener};
