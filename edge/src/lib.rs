//! softmesh edge agents: the processes beside the hardware.
//!
//! Every input — live SocketCAN, candump replay, a serial board, the
//! simulated robot — is a [`source::Source`] producing the same typed
//! samples with timestamps and sequence numbers.

pub mod agent;
pub mod can;
pub mod cli;
pub mod config;
pub mod serial;
pub mod sim;
pub mod sim_source;
pub mod source;
