//! The CAN inputs of the edge agent (the frame protocol, mapping and
//! decoder are `softmesh_codec::can`'s):
//!
//! * [`live`] — [`LiveCan`] on a SocketCAN interface;
//! * [`replay`] — [`CandumpReplay`] of a candump log file;
//! * [`memory`] — [`MemoryFrameSource`] over a channel of frames.

pub mod live;
pub mod memory;
pub mod replay;

pub use live::{socketcan_available, LiveCan};
pub use memory::MemoryFrameSource;
pub use replay::{CandumpReplay, ReplayPace};
