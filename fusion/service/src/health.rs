//! The fusion process's own health: input rates per stream and per
//! transport, fused rates, drops, stale joints.

use std::collections::BTreeMap;
use std::sync::Mutex;

use softmesh_fusion::node::{FusionNode, NodeCounts};
use softmesh_fusion::stats::EngineStats;
use softmesh_schema::{keys, Health, Mesh, SourceId, Stamp, StreamHealth};
use softmesh_transport::shm::ShmStats;
use softmesh_transport::{Subscriber, Transport, TransportError, ZenohTransport};
use tracing::{debug, info};

use crate::ingest::Route;

/// The subscription to every node's health report, for the agents' last
/// published sequences: a stream whose last samples were lost is counted
/// lost once it has been silent `stale_after`
/// ([`FusionNode::handle_agent_health`]).
pub struct AgentHealthInbox {
    subscriber: <ZenohTransport as Transport>::Subscriber,
}

impl AgentHealthInbox {
    pub fn open(zenoh: &ZenohTransport, mesh: &Mesh) -> Result<Self, TransportError> {
        let key = keys::health_all(mesh).map_err(|e| TransportError::Key {
            transport: "zenoh",
            key: format!("{mesh}/health/*"),
            detail: e.to_string(),
        })?;
        Ok(Self {
            subscriber: zenoh.subscriber(&key)?,
        })
    }

    /// Hands every health report received since the last call to `node`.
    pub fn deliver(&mut self, node: &Mutex<FusionNode>) {
        while let Ok(Some(envelope)) = self.subscriber.try_recv() {
            let mut node = match node.lock() {
                Ok(node) => node,
                Err(poisoned) => poisoned.into_inner(),
            };
            match node.handle_agent_health(envelope.received_ns, &envelope.payload) {
                Ok(0) => {}
                Ok(lost) => info!(
                    key = %envelope.key,
                    lost,
                    "samples at the end of silent streams counted lost"
                ),
                Err(e) => debug!(key = %envelope.key, error = %e, "health report refused"),
            }
        }
    }
}

/// Counts between two health reports.
#[derive(Debug)]
pub struct ServiceHealth {
    node: String,
    started_ns: u64,
    last_ns: u64,
    sequence: u64,
    last_counts: BTreeMap<String, u64>,
    /// Fused messages that could not be published.
    pub unpublished: u64,
    /// Payloads dropped because the ingest queue was full.
    pub ingest_full: u64,
    /// Those drops per stream (the first 64 streams that had any).
    pub ingest_full_streams: BTreeMap<String, u64>,
    /// Each device and the transport its raw samples come from now.
    pub routes: Vec<(String, Route)>,
    /// Devices that fell back to Zenoh because iceoryx2 failed.
    pub route_fallbacks: u64,
    /// What the shared-memory transport cleaned up or failed to open.
    pub shm: ShmStats,
    /// Samples lost in a full iceoryx2 subscriber buffer (the oldest
    /// overwritten by newer ones), per stream with any.
    pub shm_overflow: BTreeMap<String, u64>,
    /// Devices a second mesh (same site and domain on this host) was seen
    /// publishing on the iceoryx2 keys of.
    pub other_mesh_devices: u64,
    /// The devices the agents describe (zero-config fusion) and whether
    /// each one's agent is there.
    pub discovered: Vec<crate::discovery::Discovered>,
    /// Descriptions refused (undecodable, or of another device).
    pub descriptions_refused: u64,
}

impl ServiceHealth {
    pub fn new(node: &str, now_ns: u64) -> Self {
        Self {
            node: node.to_owned(),
            started_ns: now_ns,
            last_ns: now_ns,
            sequence: 0,
            last_counts: BTreeMap::new(),
            unpublished: 0,
            ingest_full: 0,
            ingest_full_streams: BTreeMap::new(),
            routes: Vec::new(),
            route_fallbacks: 0,
            shm: ShmStats::default(),
            shm_overflow: BTreeMap::new(),
            other_mesh_devices: 0,
            discovered: Vec::new(),
            descriptions_refused: 0,
        }
    }

    fn entry(&mut self, name: String, good: u64, bad: u64, dt_s: f64) -> StreamHealth {
        let before = self.last_counts.insert(name.clone(), good).unwrap_or(0);
        let rate_hz = if dt_s > 0.0 {
            good.saturating_sub(before) as f64 / dt_s
        } else {
            0.0
        };
        StreamHealth {
            name,
            rate_hz,
            good,
            bad,
        }
    }

    /// The health message now.
    /// Every sample that entered ends in one line: `in.<device>/<sensor>`
    /// (good = accepted, bad = refused for any reason), or a `drop.*` line
    /// naming why it never reached a stream.
    pub fn snapshot(&mut self, stats: &EngineStats, counts: &NodeCounts, now_ns: u64) -> Health {
        let dt_s = now_ns.saturating_sub(self.last_ns) as f64 * 1e-9;
        self.last_ns = now_ns;
        self.sequence += 1;
        let mut streams = Vec::new();
        for (route, count) in Route::ALL.into_iter().zip(counts.received) {
            if count > 0 {
                streams.push(self.entry(format!("ingest.{}", route.as_str()), count, 0, dt_s));
            }
        }
        let undecodable = counts.undecodable;
        streams.push(self.entry("ingest.undecodable".into(), 0, undecodable, dt_s));
        let f = &stats.fused;
        for (kind, count) in [
            ("pose", f.pose),
            ("wrench", f.wrench),
            ("shape", f.shape),
            ("contact", f.contact),
            ("grasp", f.grasp),
            ("chain", f.chain),
        ] {
            streams.push(self.entry(format!("fused.{kind}"), count, 0, dt_s));
        }
        let unpaired = f.grasp_unpaired;
        streams.push(self.entry("fused.grasp_unpaired".into(), 0, unpaired, dt_s));
        let duplicates = stats.streams.iter().map(|s| s.duplicates).sum();
        let out_of_order = stats.streams.iter().map(|s| s.out_of_order).sum();
        streams.push(self.entry("drop.duplicate".into(), 0, duplicates, dt_s));
        streams.push(self.entry("drop.out_of_order".into(), 0, out_of_order, dt_s));
        let superseded = stats.streams.iter().map(|s| s.superseded).sum();
        let behind_set = stats.streams.iter().map(|s| s.behind_set).sum();
        streams.push(self.entry("drop.superseded".into(), 0, superseded, dt_s));
        streams.push(self.entry("drop.behind_set".into(), 0, behind_set, dt_s));
        let late = stats.streams.iter().map(|s| s.late).sum();
        let ahead = stats.streams.iter().map(|s| s.ahead).sum();
        streams.push(self.entry("drop.late".into(), 0, late, dt_s));
        streams.push(self.entry("drop.ahead".into(), 0, ahead, dt_s));
        let unknown = stats.unknown_stream;
        streams.push(self.entry("drop.unknown_stream".into(), 0, unknown, dt_s));
        let other_route = counts.other_route;
        streams.push(self.entry("drop.other_route".into(), 0, other_route, dt_s));
        let not_ours = counts.not_ours;
        streams.push(self.entry("drop.not_ours".into(), 0, not_ours, dt_s));
        let unpublished = self.unpublished;
        streams.push(self.entry("drop.unpublished".into(), 0, unpublished, dt_s));
        let ingest_full = self.ingest_full;
        streams.push(self.entry("drop.ingest_full".into(), 0, ingest_full, dt_s));
        let shm_overflow = self.shm_overflow.values().sum();
        streams.push(self.entry("drop.shm_overflow".into(), 0, shm_overflow, dt_s));
        // Never arrived at all: not among the samples that entered.
        let lost = stats.streams.iter().map(|s| s.lost).sum();
        streams.push(self.entry("lost.all".into(), 0, lost, dt_s));
        // Instants that gave no output, skipped by the fused sequences.
        let unfused = stats.unfused.iter().map(|(_, n)| n).sum();
        streams.push(self.entry("unfused.all".into(), 0, unfused, dt_s));
        // `discovered.<device>`: good 1 while its agent is there, bad 1
        // once it is gone (degraded, then dropped).
        for device in self.discovered.clone() {
            let (good, bad) = if device.alive { (1, 0) } else { (0, 1) };
            streams.push(self.entry(format!("discovered.{}", device.device), good, bad, dt_s));
        }
        let refused = self.descriptions_refused;
        streams.push(self.entry("drop.description".into(), 0, refused, dt_s));
        let accepted = stats.streams.iter().map(|s| s.good).sum();
        let refused = stats.streams.iter().map(|s| s.bad).sum();
        streams.push(self.entry("in.all".into(), accepted, refused, dt_s));
        let shm = self.shm;
        for (name, good, bad) in [
            (
                "shm.dead_nodes_cleaned",
                shm.dead_nodes_removed,
                shm.dead_nodes_failed,
            ),
            ("shm.stuck_services_removed", shm.stuck_services_removed, 0),
            ("drop.shm_foreign", 0, shm.foreign_samples),
            (
                "shm.service_retries",
                shm.service_retries,
                shm.service_failures,
            ),
        ] {
            if good + bad > 0 {
                streams.push(self.entry(name.into(), good, bad, dt_s));
            }
        }
        let fallbacks = self.route_fallbacks;
        streams.push(self.entry("route.fallback".into(), 0, fallbacks, dt_s));
        if self.other_mesh_devices > 0 {
            let devices = self.other_mesh_devices;
            streams.push(self.entry("shm.other_mesh".into(), 0, devices, dt_s));
        }
        for (device, route) in self.routes.clone() {
            let name = format!("route.{device}.{}", route.as_str());
            streams.push(self.entry(name, 1, 0, dt_s));
        }
        for (stream, lost) in self.shm_overflow.clone() {
            streams.push(self.entry(format!("shm_overflow.{stream}"), 0, lost, dt_s));
        }
        for (stream, dropped) in self.ingest_full_streams.clone() {
            streams.push(self.entry(format!("ingest_full.{stream}"), 0, dropped, dt_s));
        }
        // Totals first: a report holds at most MAX_STREAMS entries, and a
        // process with many joints must not lose its totals to per-stream lines.
        for s in &stats.streams {
            let bad = s.bad + s.duplicates + s.out_of_order + s.late + s.ahead;
            streams.push(self.entry(format!("in.{}/{}", s.device, s.sensor), s.good, bad, dt_s));
        }
        for s in stats.streams.iter().filter(|s| s.lost > 0) {
            let name = format!("lost.{}/{}", s.device, s.sensor);
            streams.push(self.entry(name, 0, s.lost, dt_s));
        }
        for (device, n) in &stats.unfused {
            streams.push(self.entry(format!("unfused.{device}"), 0, *n, dt_s));
        }
        for device in &stats.stale_devices {
            streams.push(self.entry(format!("stale.{}", device.device), 0, 1, dt_s));
        }
        streams.truncate(softmesh_schema::health::MAX_STREAMS);
        Health {
            stamp: Stamp {
                source: SourceId::new(&softmesh_schema::keys::to_segment(&self.node))
                    .unwrap_or_else(|_| SourceId::new("fusion").expect("valid literal id")),
                timestamp_ns: now_ns,
                sequence: self.sequence,
            },
            node: self.node.chars().take(64).collect(),
            uptime_s: now_ns.saturating_sub(self.started_ns) as f64 * 1e-9,
            streams,
            buses: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_memory_overflow_is_totalled_and_named_per_stream() {
        let mut health = ServiceHealth::new("fusion", 0);
        let (stats, counts) = (EngineStats::default(), NodeCounts::default());
        let quiet = health.snapshot(&stats, &counts, 1_000_000_000);
        assert_eq!(quiet.stream("drop.shm_overflow").map(|s| s.bad), Some(0));
        assert!(quiet
            .streams
            .iter()
            .all(|s| !s.name.starts_with("shm_overflow.")));
        health.shm_overflow = [("j1/a2".to_owned(), 5), ("bus/edge".to_owned(), 2)].into();
        let report = health.snapshot(&stats, &counts, 2_000_000_000);
        assert_eq!(report.stream("drop.shm_overflow").map(|s| s.bad), Some(7));
        assert_eq!(report.stream("shm_overflow.j1/a2").map(|s| s.bad), Some(5));
        assert_eq!(
            report.stream("shm_overflow.bus/edge").map(|s| s.bad),
            Some(2)
        );
    }

    #[test]
    fn samples_that_never_arrived_are_totalled_and_named_per_stream() {
        let mut health = ServiceHealth::new("fusion", 0);
        let counts = NodeCounts::default();
        let stream = |sensor: &str, lost| softmesh_fusion::stats::StreamStats {
            device: "j1".into(),
            sensor: sensor.into(),
            good: 10,
            lost,
            ..Default::default()
        };
        let stats = EngineStats {
            streams: vec![stream("a1", 0), stream("a2", 3)],
            ..EngineStats::default()
        };
        let report = health.snapshot(&stats, &counts, 1_000_000_000);
        assert_eq!(report.stream("lost.all").map(|s| s.bad), Some(3));
        assert_eq!(report.stream("lost.j1/a2").map(|s| s.bad), Some(3));
        assert!(report.stream("lost.j1/a1").is_none(), "no loss, no line");
        let into_stream = report.stream("in.j1/a2").unwrap();
        assert_eq!(
            (into_stream.good, into_stream.bad),
            (10, 0),
            "lost is not refused"
        );
    }

    #[test]
    fn instants_left_unfused_are_totalled_and_named_per_device() {
        let mut health = ServiceHealth::new("fusion", 0);
        let counts = NodeCounts::default();
        let quiet = health.snapshot(&EngineStats::default(), &counts, 1_000_000_000);
        assert_eq!(quiet.stream("unfused.all").map(|s| s.bad), Some(0));
        let stats = EngineStats {
            unfused: vec![("j1".into(), 4), ("gripper".into(), 1)],
            ..EngineStats::default()
        };
        let report = health.snapshot(&stats, &counts, 2_000_000_000);
        assert_eq!(report.stream("unfused.all").map(|s| s.bad), Some(5));
        assert_eq!(report.stream("unfused.j1").map(|s| s.bad), Some(4));
        assert_eq!(report.stream("unfused.gripper").map(|s| s.bad), Some(1));
    }

    #[test]
    fn shared_memory_cleanup_is_reported_only_when_it_happened() {
        let mut health = ServiceHealth::new("fusion", 0);
        let (stats, counts) = (EngineStats::default(), NodeCounts::default());
        let quiet = health.snapshot(&stats, &counts, 1_000_000_000);
        assert!(
            quiet.streams.iter().all(|s| !s.name.starts_with("shm.")),
            "{quiet:?}"
        );
        health.shm = ShmStats {
            dead_nodes_removed: 2,
            dead_nodes_failed: 1,
            service_retries: 1,
            ..ShmStats::default()
        };
        let report = health.snapshot(&stats, &counts, 2_000_000_000);
        let cleaned = report.stream("shm.dead_nodes_cleaned").unwrap();
        assert_eq!((cleaned.good, cleaned.bad), (2, 1));
        assert_eq!(
            report.stream("shm.service_retries").map(|s| s.good),
            Some(1)
        );
        assert!(report.stream("shm.stuck_services_removed").is_none());
    }
}
