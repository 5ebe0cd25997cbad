//! softmesh edge agents: the processes beside the hardware.
//!
//! Every input — live SocketCAN, candump replay, a serial board, the
//! simulated robot — is a [`Source`](softmesh_codec::source::Source)
//! producing the same typed samples with timestamps and sequence numbers;
//! the [`agent`] publishes them on the mesh.
//!
//! This crate is the runtime and its I/O: the agent, the sources that read
//! a SocketCAN interface ([`can::live`]), a candump file ([`can::replay`])
//! or a serial port ([`serial::port`]), the real-time pacing of the
//! simulator ([`sim_source`]), the agent config and the command line.
//! Decoding the boards' wire data is `softmesh-codec`'s; the simulator's
//! physics is `softmesh-sim`'s.

pub mod agent;
pub mod can;
pub mod cli;
pub mod config;
pub mod describe;
pub mod serial;
pub mod sim_source;
