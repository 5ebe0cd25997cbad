//! Node health reports: stream rates and CAN bus error counters.

use serde::{Deserialize, Serialize};

use crate::error::SchemaError;
use crate::ids::Stamp;
use crate::validate::{bounded_field, each, finite, len_within, Validate};

/// Most streams in one [`Health`] report.
pub const MAX_STREAMS: usize = 64;
/// Most buses in one [`Health`] report.
pub const MAX_BUSES: usize = 8;
/// Longest node or stream name, in bytes.
pub const MAX_NAME_LEN: usize = 64;
/// Longest bus interface name (e.g. `can0`), in bytes.
pub const MAX_INTERFACE_LEN: usize = 32;

/// CAN controller error state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BusState {
    /// Normal operation.
    ErrorActive,
    /// Error counters above the passive threshold.
    ErrorPassive,
    /// Controller disconnected itself from the bus.
    BusOff,
    /// State not reported by the driver.
    Unknown,
}

/// Counters of one CAN interface since the node started.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BusHealth {
    /// Interface name, at most 32 bytes.
    pub interface: String,
    /// Current controller state.
    pub state: BusState,
    /// Error frames seen.
    pub error_frames: u64,
    /// Transitions to bus-off.
    pub bus_off: u64,
    /// Transitions to error-passive.
    pub error_passive: u64,
    /// Arbitration losses.
    pub arbitration_lost: u64,
    /// Controller receive overflows.
    pub controller_overflow: u64,
}

impl Validate for BusHealth {
    fn validate(&self) -> Result<(), SchemaError> {
        len_within("interface", self.interface.len(), 0, MAX_INTERFACE_LEN)
    }
}

/// Throughput of one published or consumed stream.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StreamHealth {
    /// Stream name, at most 64 bytes.
    pub name: String,
    /// Recent message rate [Hz].
    pub rate_hz: f64,
    /// Messages handled successfully.
    pub good: u64,
    /// Messages dropped or rejected.
    pub bad: u64,
}

impl Validate for StreamHealth {
    fn validate(&self) -> Result<(), SchemaError> {
        len_within("name", self.name.len(), 0, MAX_NAME_LEN)?;
        finite("rate_hz", self.rate_hz)
    }
}

/// Periodic health report of one node.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Health {
    /// Producer, time and sequence of the report.
    pub stamp: Stamp,
    /// Node name, at most 64 bytes.
    pub node: String,
    /// Time since the node started [s].
    pub uptime_s: f64,
    /// Per-stream counters; at most 64.
    #[serde(deserialize_with = "streams")]
    pub streams: Vec<StreamHealth>,
    /// Per-bus counters; at most 8.
    #[serde(deserialize_with = "buses")]
    pub buses: Vec<BusHealth>,
}

bounded_field!(streams, "streams", MAX_STREAMS);
bounded_field!(buses, "buses", MAX_BUSES);

impl Validate for Health {
    fn validate(&self) -> Result<(), SchemaError> {
        len_within("node", self.node.len(), 0, MAX_NAME_LEN)?;
        finite("uptime_s", self.uptime_s)?;
        len_within("streams", self.streams.len(), 0, MAX_STREAMS)?;
        each("streams", &self.streams, StreamHealth::validate)?;
        len_within("buses", self.buses.len(), 0, MAX_BUSES)?;
        each("buses", &self.buses, BusHealth::validate)
    }
}
