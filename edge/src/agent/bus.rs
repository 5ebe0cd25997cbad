//! Batching of every joint's cycle of one bus cycle into one
//! [`BusCycle`] ([`super::AgentOptions::batching`] `bus`).
//!
//! With bus batching on, the cycles the [`super::CycleBatcher`] makes ready
//! are held and published together as one BusCycle on
//! `softmesh/<site>/bus/<node>` ([`keys::bus_cycle`]) instead of one
//! ActuatorCycle per joint. The held cycles go out:
//!
//! - as soon as every joint of the agent has one: the bus cycle is
//!   complete. The joints are the devices whose cycles the batcher has
//!   seen in the last [`FORGET_AFTER`] (so a board that falls silent holds
//!   its bus back for at most that long, and the first bus cycle after the
//!   start may go out in parts);
//! - when a second cycle of a joint already held arrives: a new bus cycle
//!   has begun, so the held ones are published and it starts the next (a
//!   silent board so delays its bus by at most one cycle);
//! - once [`super::cycles::MAX_HOLD`] has passed since the first was held
//!   (checked on the agent's next event, as for joint cycles);
//! - when [`BusCycle::MAX_DEVICES`] are held, and when the agent stops.
//!
//! A joint's cycle thus waits at most for the rest of its bus (on a real
//! bus of 36 boards at 1 Mbit/s, about 0.7 ms) in exchange for one message,
//! one shared-memory notification and one Zenoh put per bus cycle instead
//! of one per joint.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use softmesh_codec::source::DeviceName;
use softmesh_schema::{BusCycle, DeviceCycle, KeyExpr};
use softmesh_transport::{Fanout, MeshOutput};
use tracing::warn;

use super::{AgentSummary, HealthTracker, ReadyCycle};

/// A joint whose last cycle is older than this no longer counts towards
/// a complete bus cycle.
pub const FORGET_AFTER: Duration = Duration::from_millis(100);

/// Holds joint cycles until their bus cycle is complete (see the module
/// docs for when it goes out).
#[derive(Debug, Default)]
pub struct BusBatcher {
    /// Every joint seen, with when its last cycle came.
    joints: BTreeMap<DeviceName, Instant>,
    held: Vec<DeviceCycle>,
    since: Option<Instant>,
    max_hold: Option<Duration>,
}

impl BusBatcher {
    /// An empty batcher.
    pub fn new() -> Self {
        Self::default()
    }

    /// The same batcher with another hold limit (tests).
    #[must_use]
    pub fn with_max_hold(mut self, max_hold: Duration) -> Self {
        self.max_hold = Some(max_hold);
        self
    }

    fn max_hold(&self) -> Duration {
        self.max_hold.unwrap_or(super::cycles::MAX_HOLD)
    }

    /// Joint cycles held now.
    pub fn held(&self) -> usize {
        self.held.len()
    }

    /// Holds `cycle` made ready at `now`, appending to `out` the bus cycles
    /// this completes or closes (none, one or two).
    pub fn push(&mut self, cycle: ReadyCycle, now: Instant, out: &mut Vec<BusCycle>) {
        let repeated = self.held.iter().any(|d| d.device == cycle.device);
        if repeated || self.held.len() >= BusCycle::MAX_DEVICES {
            self.flush(out);
        }
        self.since.get_or_insert(now);
        match self.joints.get_mut(&cycle.device) {
            Some(seen) => *seen = now,
            None => {
                self.joints.insert(cycle.device.clone(), now);
            }
        }
        self.held.push(DeviceCycle {
            device: cycle.device,
            cycle: cycle.cycle,
        });
        let complete = self.joints.iter().all(|(joint, &seen)| {
            now.saturating_duration_since(seen) > FORGET_AFTER
                || self.held.iter().any(|d| &d.device == joint)
        });
        if complete {
            self.flush(out);
        }
    }

    /// Appends the held bus cycle to `out` when its first cycle was held
    /// at least the hold limit before `now`.
    pub fn flush_expired(&mut self, now: Instant, out: &mut Vec<BusCycle>) {
        if self
            .since
            .is_some_and(|since| now.saturating_duration_since(since) >= self.max_hold())
        {
            self.flush(out);
        }
    }

    /// Appends whatever is held to `out`.
    pub fn flush(&mut self, out: &mut Vec<BusCycle>) {
        self.since = None;
        if !self.held.is_empty() {
            out.push(BusCycle {
                devices: std::mem::take(&mut self.held),
            });
        }
    }
}

/// Publishes one bus cycle on the agent's `bus/<node>` key; health counts
/// every entry as one sample of its stream.
pub(super) fn publish_bus_cycle(
    output: &mut MeshOutput,
    (key, fanout): (&KeyExpr, Fanout),
    tracker: &mut HealthTracker,
    summary: &mut AgentSummary,
    bus: &BusCycle,
) {
    let published = output.publish(key, bus, fanout);
    for DeviceCycle { device, cycle } in &bus.devices {
        super::cycles::count_entries(tracker, summary, device, cycle, published.is_ok());
    }
    match published {
        Ok(()) => {
            summary.cycles += bus.devices.len() as u64;
            summary.bus_cycles += 1;
        }
        Err(e) => warn!(%key, error = %e, "bus cycle not published"),
    }
}

#[cfg(test)]
#[path = "bus_tests.rs"]
mod tests;
