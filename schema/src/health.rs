//! Node health reports: stream rates and CAN bus error counters.

use schemars::JsonSchema;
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
/// Prefix of an edge agent's entry whose `good` is the sequence of the
/// last sample it handed to the transport on one stream
/// (`last_sequence.<device>/<sensor>`), for receivers to count a lost tail.
pub const LAST_SEQUENCE: &str = "last_sequence.";

/// CAN controller error state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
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
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Health {
    /// Producer, time and sequence of the report.
    pub stamp: Stamp,
    /// Node name, at most 64 bytes.
    pub node: String,
    /// Time since the node started [s].
    pub uptime_s: f64,
    /// Per-stream counters; at most 64.
    #[schemars(length(min = 0, max = MAX_STREAMS))]
    #[serde(deserialize_with = "streams")]
    pub streams: Vec<StreamHealth>,
    /// Per-bus counters; at most 8.
    #[schemars(length(min = 0, max = MAX_BUSES))]
    #[serde(deserialize_with = "buses")]
    pub buses: Vec<BusHealth>,
}

bounded_field!(streams, "streams", MAX_STREAMS);

impl Health {
    /// The counters of the stream named `name`, if the report has it.
    pub fn stream(&self, name: &str) -> Option<&StreamHealth> {
        self.streams.iter().find(|s| s.name == name)
    }
}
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ids::SourceId;

    #[test]
    fn stream_finds_a_stream_by_its_exact_name() {
        let stream = |name: &str, good| StreamHealth {
            name: name.into(),
            rate_hz: 1.0,
            good,
            bad: 0,
        };
        let health = Health {
            stamp: Stamp::new(SourceId::new("fusion").unwrap(), 1, 1),
            node: "fusion".into(),
            uptime_s: 1.0,
            streams: vec![stream("in.all", 7), stream("in.j1/a1", 3)],
            buses: vec![],
        };
        assert_eq!(health.stream("in.j1/a1").map(|s| s.good), Some(3));
        assert_eq!(health.stream("in.all").map(|s| s.good), Some(7));
        assert!(health.stream("in.j1").is_none());
    }
}
