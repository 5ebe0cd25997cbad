//! Health accounting of an edge agent: rates and good/bad counts per
//! stream, faults by kind, CAN bus state. Published once a period.

use std::collections::BTreeMap;

use softmesh_schema::{BusHealth, BusState, Health, SourceId, Stamp, StreamHealth};
use softmesh_transport::MeshStats;

use crate::source::{BusEvent, CanErrorKind, Fault, FaultKind};

#[derive(Debug, Default, Clone)]
struct StreamCounter {
    good: u64,
    bad: u64,
    at_last_snapshot: u64,
    rate_hz: f64,
}

/// Running counts, turned into a [`Health`] message by [`HealthTracker::snapshot`].
#[derive(Debug)]
pub struct HealthTracker {
    node: String,
    started_ns: u64,
    last_snapshot_ns: u64,
    sequence: u64,
    streams: BTreeMap<String, StreamCounter>,
    faults: BTreeMap<FaultKind, u64>,
    buses: BTreeMap<String, BusHealth>,
    mesh: MeshStats,
}

impl HealthTracker {
    pub fn new(node: &str, now_ns: u64) -> Self {
        Self {
            node: node.to_owned(),
            started_ns: now_ns,
            last_snapshot_ns: now_ns,
            sequence: 0,
            streams: BTreeMap::new(),
            faults: BTreeMap::new(),
            buses: BTreeMap::new(),
            mesh: MeshStats::default(),
        }
    }

    /// The output's publisher failures so far (reported when nonzero).
    pub fn record_mesh(&mut self, stats: MeshStats) {
        self.mesh = stats;
    }

    /// One good sample on `stream` (`<device>/<sensor>`).
    pub fn record_sample(&mut self, stream: &str) {
        match self.streams.get_mut(stream) {
            Some(counter) => counter.good += 1,
            None => {
                self.streams.insert(
                    stream.to_owned(),
                    StreamCounter {
                        good: 1,
                        ..StreamCounter::default()
                    },
                );
            }
        }
    }

    /// A sample that could not be published (encoding or transport failure).
    pub fn record_unpublished(&mut self, stream: &str) {
        self.streams.entry(stream.to_owned()).or_default().bad += 1;
    }

    /// One skipped piece of bad input.
    pub fn record_fault(&mut self, fault: &Fault) {
        *self.faults.entry(fault.kind).or_default() += 1;
    }

    /// A CAN bus event.
    pub fn record_bus(&mut self, event: &BusEvent) {
        match event {
            BusEvent::State { interface, state } => self.bus(interface).state = *state,
            BusEvent::ErrorFrame { interface, kind } => {
                let bus = self.bus(interface);
                bus.error_frames += 1;
                match kind {
                    CanErrorKind::BusOff => {
                        bus.bus_off += 1;
                        bus.state = BusState::BusOff;
                    }
                    CanErrorKind::ErrorPassive => {
                        bus.error_passive += 1;
                        bus.state = BusState::ErrorPassive;
                    }
                    CanErrorKind::LostArbitration => bus.arbitration_lost += 1,
                    CanErrorKind::ControllerOverflow => bus.controller_overflow += 1,
                    CanErrorKind::Other => {}
                }
            }
        }
    }

    fn bus(&mut self, interface: &str) -> &mut BusHealth {
        self.buses
            .entry(interface.to_owned())
            .or_insert_with(|| BusHealth {
                interface: interface.chars().take(32).collect(),
                state: BusState::ErrorActive,
                error_frames: 0,
                bus_off: 0,
                error_passive: 0,
                arbitration_lost: 0,
                controller_overflow: 0,
            })
    }

    /// Total faults of one kind so far.
    pub fn faults(&self, kind: FaultKind) -> u64 {
        self.faults.get(&kind).copied().unwrap_or(0)
    }

    /// Total good samples so far, all streams.
    pub fn good_samples(&self) -> u64 {
        self.streams.values().map(|s| s.good).sum()
    }

    /// The health message now, with rates since the previous snapshot.
    pub fn snapshot(&mut self, now_ns: u64) -> Health {
        let dt_s = now_ns.saturating_sub(self.last_snapshot_ns) as f64 * 1e-9;
        for counter in self.streams.values_mut() {
            if dt_s > 0.0 {
                counter.rate_hz = (counter.good - counter.at_last_snapshot) as f64 / dt_s;
            }
            counter.at_last_snapshot = counter.good;
        }
        self.last_snapshot_ns = now_ns;
        self.sequence += 1;
        let samples = self.streams.iter().map(|(name, c)| StreamHealth {
            name: name.clone(),
            rate_hz: c.rate_hz,
            good: c.good,
            bad: c.bad,
        });
        let mesh = [
            ("declare_failed.zenoh", self.mesh.zenoh_declare_failures),
            ("declare_failed.iceoryx2", self.mesh.shm_declare_failures),
            ("skipped.zenoh", self.mesh.zenoh_skipped),
            ("skipped.iceoryx2", self.mesh.shm_skipped),
        ]
        .into_iter()
        .filter(|&(_, count)| count > 0)
        .map(|(name, count)| StreamHealth {
            name: name.to_owned(),
            rate_hz: 0.0,
            good: 0,
            bad: count,
        });
        let faults = self.faults.iter().map(|(kind, count)| StreamHealth {
            name: format!("fault.{}", kind.as_str()),
            rate_hz: 0.0,
            good: 0,
            bad: *count,
        });
        Health {
            stamp: Stamp {
                source: SourceId::new(&softmesh_schema::keys::to_segment(&self.node))
                    .unwrap_or_else(|_| SourceId::new("edge").expect("valid literal id")),
                timestamp_ns: now_ns,
                sequence: self.sequence,
            },
            node: self.node.chars().take(64).collect(),
            uptime_s: now_ns.saturating_sub(self.started_ns) as f64 * 1e-9,
            // Transport trouble first, so the 64-line cap never hides it.
            streams: mesh
                .chain(faults)
                .chain(samples)
                .take(softmesh_schema::health::MAX_STREAMS)
                .collect(),
            buses: self
                .buses
                .values()
                .take(softmesh_schema::health::MAX_BUSES)
                .cloned()
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn publisher_failures_are_reported_first_and_only_when_there_are_some() {
        let mut tracker = HealthTracker::new("edge", 0);
        tracker.record_sample("j1/a1");
        let quiet = tracker.snapshot(1_000_000_000);
        assert!(
            quiet.streams.iter().all(|s| !s.name.contains('.')),
            "{quiet:?}"
        );
        tracker.record_mesh(MeshStats {
            shm_declare_failures: 2,
            shm_skipped: 5,
            ..MeshStats::default()
        });
        let report = tracker.snapshot(2_000_000_000);
        let names: Vec<&str> = report.streams.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(
            names,
            ["declare_failed.iceoryx2", "skipped.iceoryx2", "j1/a1"]
        );
        assert_eq!(report.stream("skipped.iceoryx2").map(|s| s.bad), Some(5));
        assert_eq!(
            report.stream("declare_failed.iceoryx2").map(|s| s.bad),
            Some(2)
        );
    }
}
