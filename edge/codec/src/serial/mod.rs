//! Serial finger boards, sans-I/O: an Arduino (or a resistance acquisition
//! module) printing one CSV header row and then one row per sample.
//!
//! * [`convert`] — raw field → SI (Ω, Pa), including the amplified voltage
//!   divider of the finger board;
//! * [`profile`] — which columns feed which finger, validated once;
//! * [`board_clock`] — mapping of the board's `t_ms` onto the host clock:
//!   every row its own stamp;
//! * [`lines`] / [`csv`] — framing and decoding of the received bytes into
//!   [`SourceEvent`](crate::source::SourceEvent)s.

pub mod board_clock;
pub mod convert;
pub mod csv;
pub mod lines;
pub mod profile;

pub use convert::{AdcDivider, ColumnConversion, ConversionError, PressureAdc, Quantity};
pub use csv::{BoardLineDecoder, DecoderStats};
pub use profile::{BoardProfile, BoardProfileConfig, ProfileError};
