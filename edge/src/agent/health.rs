//! Health accounting of an edge agent: rates and good/bad counts per
//! stream, faults by kind and by the stream they came from, CAN bus
//! state. Published once a period.
//!
//! The [`Health`] message lists, in this order (the wire schema is
//! unchanged; these are its `streams` entries):
//!
//! | name                         | counts (in `bad`)                              |
//! |------------------------------|------------------------------------------------|
//! | `<device>/<sensor>`          | samples published (`good`, `rate_hz`) or not (`bad`) |
//! | `last_sequence.<device>/<sensor>` | `good`: the sequence of the stream's last sample handed to the transport (a fusion process counts samples after its newest as lost once the stream has been silent `stale_after`) |
//! | `fault.<kind>`               | every fault of that kind, whatever its stream  |
//! | `fault.<origin>.<kind>`      | faults of that kind from one origin            |
//! | `fault.other_streams`        | faults of origins beyond the cap or the room left |
//! | `shm.other_mesh`             | shared-memory keys a second mesh (same site and domain on this host) was seen publishing on |
//!
//! `<origin>` is what [`Fault::origin_names`] says: `<device>/<sensor>` of
//! the stream the bad input was for (a saturated channel of `finger_a`:
//! `fault.gripper/finger_a.invalid_value`), else `<bus>/node<N>` for a CAN
//! board missing from the mapping, else the port, bus or file
//! (`fault./dev/ttyACM0.column_count`). The kind is the part after the last
//! `.`. At most [`MAX_FAULT_ORIGINS`] origins are tracked; faults of
//! further origins, and entries that do not fit the message's
//! [`MAX_STREAMS`](softmesh_schema::health::MAX_STREAMS) after the sample
//! streams and per-kind totals, are summed in `fault.other_streams`. A name
//! longer than the schema's 64 bytes keeps the end of its origin behind a
//! leading `~`.

use std::collections::BTreeMap;

use softmesh_schema::health::{LAST_SEQUENCE, MAX_NAME_LEN, MAX_STREAMS};
use softmesh_schema::{BusHealth, BusState, Health, SourceId, Stamp, StreamHealth};
use softmesh_transport::MeshStats;

use softmesh_codec::source::{BusEvent, CanErrorKind, Fault, FaultKind};

/// Most distinct fault origins tracked (the rest count as other streams).
pub const MAX_FAULT_ORIGINS: usize = 32;
/// Health name of the faults not listed per origin.
pub const OTHER_STREAMS: &str = "fault.other_streams";

#[derive(Debug, Default, Clone)]
struct StreamCounter {
    good: u64,
    bad: u64,
    at_last_snapshot: u64,
    rate_hz: f64,
    /// Sequence of the last sample handed to the transport.
    last_sequence: Option<u64>,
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
    /// Faults by origin name, then kind; at most [`MAX_FAULT_ORIGINS`] origins.
    fault_origins: BTreeMap<String, BTreeMap<FaultKind, u64>>,
    /// Faults of origins beyond the cap.
    untracked_origin_faults: u64,
    buses: BTreeMap<String, BusHealth>,
    mesh: MeshStats,
    /// Shared-memory keys another mesh was seen publishing on.
    other_mesh_keys: u64,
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
            fault_origins: BTreeMap::new(),
            untracked_origin_faults: 0,
            buses: BTreeMap::new(),
            mesh: MeshStats::default(),
            other_mesh_keys: 0,
        }
    }

    /// How many shared-memory keys a second mesh was seen on so far
    /// (reported as `shm.other_mesh` when nonzero).
    pub fn record_other_mesh(&mut self, keys: u64) {
        self.other_mesh_keys = keys;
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

    /// The sequence of the sample just handed to the transport on
    /// `stream` (published or not: either way a receiver may miss it).
    pub fn record_sequence(&mut self, stream: &str, sequence: u64) {
        match self.streams.get_mut(stream) {
            Some(counter) => counter.last_sequence = Some(sequence),
            None => {
                self.streams.insert(
                    stream.to_owned(),
                    StreamCounter {
                        last_sequence: Some(sequence),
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

    /// One skipped piece of bad input: counted once under its kind and
    /// once under each of its origins.
    pub fn record_fault(&mut self, fault: &Fault) {
        *self.faults.entry(fault.kind).or_default() += 1;
        for origin in fault.origin_names() {
            let tracked = self.fault_origins.len();
            match self.fault_origins.get_mut(&origin) {
                Some(kinds) => *kinds.entry(fault.kind).or_default() += 1,
                None if tracked < MAX_FAULT_ORIGINS => {
                    self.fault_origins
                        .insert(origin, BTreeMap::from([(fault.kind, 1)]));
                }
                None => self.untracked_origin_faults += 1,
            }
        }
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

    /// Faults of one kind from one origin (`<device>/<sensor>`, ...) so far.
    pub fn faults_from(&self, origin: &str, kind: FaultKind) -> u64 {
        self.fault_origins
            .get(origin)
            .and_then(|kinds| kinds.get(&kind))
            .copied()
            .unwrap_or(0)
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
            ("shm.other_mesh", self.other_mesh_keys),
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
        let last_sequences = self.streams.iter().filter_map(|(name, c)| {
            Some(StreamHealth {
                name: last_sequence_entry_name(name)?,
                rate_hz: 0.0,
                good: c.last_sequence?,
                bad: 0,
            })
        });
        // Transport trouble first, so the 64-line cap never hides it.
        let mut streams: Vec<StreamHealth> = mesh
            .chain(faults)
            .chain(samples)
            .chain(last_sequences)
            .take(MAX_STREAMS)
            .collect();
        self.append_fault_origins(&mut streams);
        Health {
            stamp: Stamp {
                source: SourceId::new(&softmesh_schema::keys::to_segment(&self.node))
                    .unwrap_or_else(|_| SourceId::new("edge").expect("valid literal id")),
                timestamp_ns: now_ns,
                sequence: self.sequence,
            },
            node: self.node.chars().take(64).collect(),
            uptime_s: now_ns.saturating_sub(self.started_ns) as f64 * 1e-9,
            streams,
            buses: self
                .buses
                .values()
                .take(softmesh_schema::health::MAX_BUSES)
                .cloned()
                .collect(),
        }
    }
}

impl HealthTracker {
    /// Appends `fault.<origin>.<kind>` entries while room is left (one
    /// place kept for `fault.other_streams`), then the overflow entry.
    fn append_fault_origins(&self, streams: &mut Vec<StreamHealth>) {
        let mut listed: BTreeMap<String, u64> = BTreeMap::new();
        let mut other = self.untracked_origin_faults;
        let room = MAX_STREAMS.saturating_sub(streams.len() + 1);
        for (origin, kinds) in &self.fault_origins {
            for (kind, count) in kinds {
                let name = origin_entry_name(origin, *kind);
                if listed.len() < room || listed.contains_key(&name) {
                    *listed.entry(name).or_default() += count;
                } else {
                    other += count;
                }
            }
        }
        let entry = |name: String, bad: u64| StreamHealth {
            name,
            rate_hz: 0.0,
            good: 0,
            bad,
        };
        streams.extend(listed.into_iter().map(|(name, bad)| entry(name, bad)));
        if other > 0 && streams.len() < MAX_STREAMS {
            streams.push(entry(OTHER_STREAMS.to_owned(), other));
        }
    }
}

/// `last_sequence.<stream>`, if it fits the schema's name length.
fn last_sequence_entry_name(stream: &str) -> Option<String> {
    let name = format!("{LAST_SEQUENCE}{stream}");
    (name.len() <= MAX_NAME_LEN).then_some(name)
}

/// `fault.<origin>.<kind>`, within the schema's name length: a long origin
/// keeps its end (the distinguishing part of a device path) behind `~`.
fn origin_entry_name(origin: &str, kind: FaultKind) -> String {
    let name = format!("fault.{origin}.{}", kind.as_str());
    if name.len() <= MAX_NAME_LEN {
        return name;
    }
    let room = MAX_NAME_LEN - "fault.~.".len() - kind.as_str().len();
    let mut start = origin.len() - room;
    while !origin.is_char_boundary(start) {
        start += 1;
    }
    format!("fault.~{}.{}", &origin[start..], kind.as_str())
}

#[cfg(test)]
#[path = "health_tests.rs"]
mod tests;
