//! Serial finger boards: an Arduino (or a resistance acquisition module)
//! printing one CSV header row and then one row per sample.
//!
//! * [`convert`] — raw field → SI (Ω, Pa), including the amplified voltage
//!   divider of the finger board;
//! * [`profile`] — which columns feed which finger, validated once;
//! * [`board_clock`] — sans-I/O mapping of the board's `t_ms` onto the host
//!   clock: every row its own stamp;
//! * [`lines`] / [`csv`] — sans-I/O framing and decoding into
//!   [`SourceEvent`](crate::source::SourceEvent)s;
//! * [`config`] — the port settings of one board;
//! * [`port`] — [`SerialBoard`], the [`Source`](crate::source::Source) that
//!   reads a serial device (or pty) and reconnects after a disconnect.

pub mod board_clock;
pub mod config;
pub mod convert;
pub mod csv;
pub mod lines;
pub mod port;
pub mod profile;

pub use config::{SerialConfig, SerialConfigError, SerialSettings};
pub use convert::{AdcDivider, ColumnConversion, ConversionError, PressureAdc, Quantity};
pub use csv::{BoardLineDecoder, DecoderStats};
pub use port::{PortOpener, SerialBoard, TokioSerialOpener};
pub use profile::{BoardProfile, BoardProfileConfig, ProfileError};
