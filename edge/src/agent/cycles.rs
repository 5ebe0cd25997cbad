//! Batching of a joint's actuator samples per bus cycle
//! ([`super::AgentOptions::batching`] `joint` or `bus`).
//!
//! With batching on, the agent holds each device's actuator samples and
//! publishes them as one [`ActuatorCycle`] on
//! `softmesh/<site>/raw/<device>/cycle` ([`keys::raw_cycle`]) instead of
//! one [`ActuatorSample`] per actuator. A device's held samples go out:
//!
//! - as soon as every actuator of the device has one: the cycle is
//!   complete. The device's actuators are its streams in the sources'
//!   [`softmesh_codec::source::SourceInfo`];
//! - when a sample arrives for an actuator that already has one held: a
//!   new cycle has begun, so the held (partial) one is published and the
//!   sample starts the next;
//! - once [`MAX_HOLD`] (20 ms) has passed since the first held sample.
//!   There is no timer of its own: the age is checked whenever the agent
//!   handles anything (a sample or fault of any source, a source ending, the
//!   health tick), so a partial cycle goes out on the first of those after
//!   20 ms — at most one health period late when every source is silent;
//! - when [`ActuatorCycle::MAX_ENTRIES`] samples are held;
//! - when the agent stops (everything held is published).
//!
//! Entries keep the order the samples arrived in. A sample that would not
//! encode (a NaN) is never held; the agent publishes it alone, where it
//! fails and is counted as unpublished, exactly as without batching.

use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};

use softmesh_codec::source::{DeviceName, SensorName};
use softmesh_schema::{keys, ActuatorCycle, ActuatorSample, CycleEntry};
use softmesh_transport::{Fanout, MeshOutput};
use tracing::warn;

use super::{AgentError, AgentSummary, HealthTracker};

/// Longest a held sample waits for the rest of its cycle (checked on the
/// agent's next event, see the module docs).
pub const MAX_HOLD: Duration = Duration::from_millis(20);

/// One device's cycle, ready to publish.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadyCycle {
    /// The device (the `<device>` of `raw/<device>/cycle`).
    pub device: DeviceName,
    /// Its samples, in arrival order.
    pub cycle: ActuatorCycle,
}

/// The samples held for one device.
#[derive(Debug)]
struct Held {
    since: Instant,
    entries: Vec<CycleEntry>,
}

impl Held {
    fn has(&self, sensor: &str) -> bool {
        self.entries.iter().any(|e| e.sensor == sensor)
    }
}

/// Holds actuator samples per device until their cycle is complete (see
/// the module docs for when a cycle goes out).
#[derive(Debug)]
pub struct CycleBatcher {
    actuators: BTreeMap<DeviceName, BTreeSet<SensorName>>,
    held: BTreeMap<DeviceName, Held>,
    max_hold: Duration,
}

impl CycleBatcher {
    /// A batcher for the devices of `streams` (the `(device, sensor)`
    /// pairs of the sources' [`softmesh_codec::source::SourceInfo`]s). A device
    /// that is not among them never completes a cycle by its set; its
    /// samples go out on a repeated actuator or after [`MAX_HOLD`].
    pub fn new(streams: impl IntoIterator<Item = (DeviceName, SensorName)>) -> Self {
        let mut actuators: BTreeMap<DeviceName, BTreeSet<SensorName>> = BTreeMap::new();
        for (device, sensor) in streams {
            actuators.entry(device).or_default().insert(sensor);
        }
        Self {
            actuators,
            held: BTreeMap::new(),
            max_hold: MAX_HOLD,
        }
    }

    /// The same batcher with another hold limit (tests).
    #[must_use]
    pub fn with_max_hold(mut self, max_hold: Duration) -> Self {
        self.max_hold = max_hold;
        self
    }

    /// Samples held now, all devices.
    pub fn held(&self) -> usize {
        self.held.values().map(|h| h.entries.len()).sum()
    }

    /// Holds `sample` of `<device>/<sensor>` received at `now`, appending to
    /// `out` the cycles this completes or closes (none, one or two).
    pub fn push(
        &mut self,
        device: &str,
        sensor: &str,
        sample: ActuatorSample,
        now: Instant,
        out: &mut Vec<ReadyCycle>,
    ) {
        let new_cycle = self
            .held
            .get(device)
            .is_some_and(|h| h.has(sensor) || h.entries.len() >= ActuatorCycle::MAX_ENTRIES);
        if new_cycle {
            self.flush_device(device, out);
        }
        let held = self.held.entry(device.to_owned()).or_insert_with(|| Held {
            since: now,
            entries: Vec::new(),
        });
        held.entries.push(CycleEntry {
            sensor: sensor.to_owned(),
            sample,
        });
        let complete = self
            .actuators
            .get(device)
            .is_some_and(|set| set.iter().all(|s| held.has(s)));
        if complete {
            self.flush_device(device, out);
        }
    }

    /// Appends to `out` every cycle whose first sample was held at least
    /// the hold limit before `now`.
    pub fn flush_expired(&mut self, now: Instant, out: &mut Vec<ReadyCycle>) {
        let expired: Vec<DeviceName> = self
            .held
            .iter()
            .filter(|(_, h)| now.saturating_duration_since(h.since) >= self.max_hold)
            .map(|(device, _)| device.clone())
            .collect();
        for device in expired {
            self.flush_device(&device, out);
        }
    }

    /// Appends every held cycle to `out`.
    pub fn flush_all(&mut self, out: &mut Vec<ReadyCycle>) {
        for (device, held) in std::mem::take(&mut self.held) {
            push_ready(device, held, out);
        }
    }

    fn flush_device(&mut self, device: &str, out: &mut Vec<ReadyCycle>) {
        if let Some(held) = self.held.remove(device) {
            push_ready(device.to_owned(), held, out);
        }
    }
}

fn push_ready(device: DeviceName, held: Held, out: &mut Vec<ReadyCycle>) {
    if !held.entries.is_empty() {
        out.push(ReadyCycle {
            device,
            cycle: ActuatorCycle {
                samples: held.entries,
            },
        });
    }
}

/// Publishes the cycles of `ready` (emptying it) on `raw/<device>/cycle`;
/// health counts every entry as one sample of its stream.
pub(super) fn publish_cycles(
    output: &mut MeshOutput,
    fanout: Fanout,
    tracker: &mut HealthTracker,
    summary: &mut AgentSummary,
    ready: &mut Vec<ReadyCycle>,
) -> Result<(), AgentError> {
    for ReadyCycle { device, cycle } in ready.drain(..) {
        let key = keys::raw_cycle(output.mesh(), &device)?;
        let published = output.publish(&key, &cycle, fanout);
        count_entries(tracker, summary, &device, &cycle, published.is_ok());
        match published {
            Ok(()) => summary.cycles += 1,
            Err(e) => warn!(%key, error = %e, "cycle not published"),
        }
    }
    Ok(())
}

/// Counts every entry of `device`'s `cycle` in health as one sample of its
/// stream, published or not.
pub(super) fn count_entries(
    tracker: &mut HealthTracker,
    summary: &mut AgentSummary,
    device: &str,
    cycle: &ActuatorCycle,
    published: bool,
) {
    let mut stream = String::with_capacity(device.len() + 8);
    for entry in &cycle.samples {
        stream.clear();
        stream.push_str(device);
        stream.push('/');
        stream.push_str(&entry.sensor);
        if published {
            tracker.record_sample(&stream);
            summary.samples += 1;
        } else {
            tracker.record_unpublished(&stream);
        }
        tracker.record_sequence(&stream, entry.sample.stamp.sequence);
    }
}

#[cfg(test)]
#[path = "cycles_tests.rs"]
mod tests;
