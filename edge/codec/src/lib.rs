//! softmesh edge input, sans-I/O: what the boards send, decoded into the
//! typed samples every edge source produces.
//!
//! * [`source`] — the [`Source`](source::Source) trait every input
//!   implements and the [`SourceEvent`](source::SourceEvent)s it yields
//!   (samples, faults, bus events, simulator truth);
//! * [`can`] — the OSPJ board frame, the board mapping, the frame decoder,
//!   SocketCAN error-frame classification and candump log parsing;
//! * [`serial`] — the finger boards' line framing, CSV decoding, raw → SI
//!   conversion, board profiles and the board-clock mapping.
//!
//! Not here: anything that opens a socket, port or file, reads a clock or
//! sleeps. Bytes and timestamps come in as values; the sources that read
//! live CAN, serial ports and candump files are the agent's
//! (`softmesh-edge`), the simulated robot is `softmesh-sim`.

pub mod can;
pub mod serial;
pub mod source;
