//! The wire-to-engine protocol of a fusion process, sans-I/O in the manner
//! of quinn-proto: payloads (key, bytes, receive time, transport), queries
//! and time go in; fused messages to publish, query answers and the next
//! deadline come out. A process only moves bytes between its transports
//! and a [`FusionNode`]:
//!
//! - [`FusionNode::handle_payload`] for every raw payload received;
//! - [`FusionNode::handle_timeout`] when [`FusionNode::poll_timeout`] is due;
//! - [`FusionNode::drain_encoded`] after each batch of payloads, publishing
//!   every encoded message of the batch (or [`FusionNode::poll_transmit`]
//!   until it is empty, encoding and publishing each);
//! - [`FusionNode::handle_query`] for every state query.
//!
//! The node parses the key, decodes the payload with the schema codec,
//! un-batches cycles (`raw/<device>/cycle`) and bus cycles (`bus/<node>`),
//! drops what came over a transport its device is not routed on
//! ([`FusionNode::set_route`]), and hands each sample to the engine with its
//! receive time, so that every source's stamps are checked against that
//! source's own clock ([`crate::clock`]).

use std::collections::{HashMap, VecDeque};
use std::sync::Arc;

use softmesh_schema::codec::{self, CodecError, MessageKind};
use softmesh_schema::keys::{self, ParsedKey};
use softmesh_schema::{
    ActuatorCycle, ActuatorSample, BusCycle, DeviceCycle, FusedKind, KeyExpr, Mesh,
    ResistanceSample, SchemaError,
};

use crate::calibration_file::CalibrationFileError;
use crate::calibration_version::VersionedCalibration;
use crate::emitter::Queued;
use crate::encoded::EncodedBatch;
use crate::engine::{EngineError, FusionEngine};
use crate::output::FusedMessage;
use crate::query::{
    parse_calibration_query, parse_state_query, CalibrationFormat, QueryError, ReplyFormat,
};

/// How often the staleness sweep runs [ns] (its cost grows with the number
/// of devices; fused outputs are handed out after every payload).
pub const SWEEP_PERIOD_NS: u64 = 1_000_000;

/// A forward jump between two consecutive samples' stamps larger than
/// this is a cycle boundary, where a pushed calibration is put in force
/// [ns].
pub const CYCLE_GAP_NS: u64 = 2_000_000;
/// Samples after which a pushed calibration waits for no such gap.
pub const MAX_STAGED_SAMPLES: u64 = 256;

/// Most received keys remembered parsed (a key beyond them is parsed each
/// time it comes: keys from outside cannot grow the node without bound).
pub const MAX_REMEMBERED_KEYS: usize = 4096;

/// The transport a payload came in on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Via {
    Zenoh,
    Iceoryx2,
}

impl Via {
    /// Both, in a fixed order.
    pub const ALL: [Via; 2] = [Via::Zenoh, Via::Iceoryx2];

    /// Its name in logs and health.
    pub fn as_str(self) -> &'static str {
        match self {
            Via::Zenoh => "zenoh",
            Via::Iceoryx2 => "iceoryx2",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// One raw payload as received.
#[derive(Debug, Clone, Copy)]
pub struct Arrival<'a> {
    /// The key it was published on.
    pub key: &'a str,
    /// The codec's bytes.
    pub payload: &'a [u8],
    /// When it was received, on the fusion host's clock [ns].
    pub received_ns: u64,
    /// The transport it came on.
    pub via: Via,
}

/// Why a payload could not be ingested (it is counted as undecodable).
#[derive(Debug, thiserror::Error)]
pub enum PayloadError {
    #[error("invalid key: {0}")]
    Key(SchemaError),
    #[error("undecodable payload: {0}")]
    Codec(CodecError),
    #[error("{kind:?} on {key}, expected {expected}")]
    WrongKind {
        kind: MessageKind,
        key: String,
        expected: &'static str,
    },
    #[error("not a raw key: {0}")]
    NotRaw(String),
}

/// Why a pushed calibration was refused (the one in force stays).
#[derive(Debug, thiserror::Error)]
pub enum CalibrationPushError {
    #[error("pushed calibration is not UTF-8 TOML text")]
    NotText,
    #[error("pushed calibration refused: {0}")]
    File(#[from] CalibrationFileError),
    #[error("pushed calibration does not fit the configured devices: {0}")]
    Engine(#[from] EngineError),
}

/// The answer to a calibration query.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationAnswer {
    pub format: CalibrationFormat,
    /// The calibration in force at the time asked for.
    pub calibration: VersionedCalibration,
}

/// What the node counted, besides the engine's own counters.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct NodeCounts {
    /// Payloads received, by transport ([`Via::ALL`] order).
    pub received: [u64; 2],
    /// Payloads that could not be ingested.
    pub undecodable: u64,
    /// Samples (or cycle entries) of a device routed over the other
    /// transport: the copy that is not used.
    pub other_route: u64,
    /// Bus-cycle entries of devices this node does not fuse.
    pub not_ours: u64,
    /// Fused messages the codec refused to encode (not published; a
    /// softmesh bug: please report).
    pub unencodable: u64,
}

/// A fused message to publish on its key.
#[derive(Debug, Clone, PartialEq)]
pub struct Transmit {
    pub key: KeyExpr,
    pub device: String,
    pub message: FusedMessage,
}

/// A fused output the node answers for.
#[derive(Debug, Clone, PartialEq)]
pub struct Answerable {
    pub device: String,
    pub kind: FusedKind,
    pub key: KeyExpr,
}

/// One answer to a state query: the message and its age [ns], or why
/// there is none.
#[derive(Debug, Clone, PartialEq)]
pub struct StateAnswer {
    pub key: KeyExpr,
    pub format: ReplyFormat,
    pub found: Result<(FusedMessage, u64), String>,
}

/// The fusion process's protocol state. See the module documentation.
#[derive(Debug)]
pub struct FusionNode {
    engine: FusionEngine,
    outputs: Vec<Answerable>,
    keys: FusedKeys,
    /// Devices whose samples are taken from one transport only.
    routes: HashMap<String, Via>,
    /// Keys received before, parsed.
    parsed_keys: HashMap<String, Arc<ParsedKey>>,
    /// Fused, not handed out yet.
    transmits: VecDeque<Queued>,
    next_sweep_ns: u64,
    counts: NodeCounts,
    /// Every calibration put in force, oldest first, each with the host
    /// time from which it was in force (the first: from the start).
    calibrations: Vec<(u64, VersionedCalibration)>,
    /// A checked calibration waiting for the next cycle boundary.
    staged: Option<VersionedCalibration>,
    /// The stamp of the sample ingested last [ns].
    last_stamp_ns: u64,
    /// Samples seen since `staged` was staged.
    staged_for: u64,
}

impl FusionNode {
    /// A node around `engine`, answering for every output its devices make.
    pub fn new(engine: FusionEngine) -> Result<Self, SchemaError> {
        let outputs = answerable_outputs(&engine)?;
        let keys = FusedKeys::new(&engine.config().mesh, &outputs);
        let initial = VersionedCalibration::from_model(engine.calibration().clone());
        Ok(Self {
            calibrations: vec![(0, initial)],
            staged: None,
            last_stamp_ns: 0,
            staged_for: 0,
            engine,
            outputs,
            keys,
            routes: HashMap::new(),
            parsed_keys: HashMap::new(),
            transmits: VecDeque::new(),
            next_sweep_ns: 0,
            counts: NodeCounts::default(),
        })
    }

    /// Puts `devices` in force in the engine
    /// ([`FusionEngine::set_devices`]: the others are not disturbed) and
    /// answers and publishes for the outputs they make from now on.
    pub fn set_devices(&mut self, devices: crate::engine::DeviceSet) -> Result<(), EngineError> {
        self.engine.set_devices(devices)?;
        self.outputs =
            answerable_outputs(&self.engine).expect("the engine checked every device name");
        self.keys = FusedKeys::new(&self.engine.config().mesh, &self.outputs);
        Ok(())
    }

    /// The engine inside.
    pub fn engine(&self) -> &FusionEngine {
        &self.engine
    }

    /// The engine inside, to configure (e.g. its classifier).
    pub fn engine_mut(&mut self) -> &mut FusionEngine {
        &mut self.engine
    }

    /// Every (device, kind) the configured devices produce, with its key.
    pub fn answerable(&self) -> &[Answerable] {
        &self.outputs
    }

    /// The node's own counters.
    pub fn counts(&self) -> &NodeCounts {
        &self.counts
    }

    /// Takes `device`'s samples only from `via` (`None`: from either).
    pub fn set_route(&mut self, device: &str, via: Option<Via>) {
        match via {
            Some(via) => {
                self.routes.insert(device.to_owned(), via);
            }
            None => {
                self.routes.remove(device);
            }
        }
    }

    /// Ingests one raw payload: an ActuatorSample or ResistanceSample on
    /// `raw/<device>/<sensor>`, an ActuatorCycle on `raw/<device>/cycle`
    /// (each entry the sample of `<device>/<entry.sensor>`), or a BusCycle
    /// on `bus/<node>` (each device cycle like an ActuatorCycle, for the
    /// devices this node fuses). A device routed over the other transport
    /// is skipped (counted `other_route`).
    pub fn handle_payload(&mut self, arrival: Arrival<'_>) -> Result<(), PayloadError> {
        self.counts.received[arrival.via.index()] += 1;
        let result = self.ingest(arrival);
        if result.is_err() {
            self.counts.undecodable += 1;
        }
        self.engine.take_queued(&mut self.transmits);
        result
    }

    /// An edge agent's health report (`health/<node>`), received at
    /// `received_ns`: for each stream it names the last sequence of
    /// (`last_sequence.<device>/<sensor>`), samples after the newest this
    /// node took are counted lost once the stream has been silent for
    /// `stale_after` ([`FusionEngine::published_up_to`]): a stream whose
    /// last samples were lost shows no later gap. Returns how many were
    /// counted; a payload that is no health report is an error (and
    /// counted undecodable).
    pub fn handle_agent_health(
        &mut self,
        received_ns: u64,
        payload: &[u8],
    ) -> Result<u64, PayloadError> {
        let health: softmesh_schema::Health = match decode(payload) {
            Ok(health) => health,
            Err(e) => {
                self.counts.undecodable += 1;
                return Err(e);
            }
        };
        let mut lost = 0;
        for entry in &health.streams {
            let Some(stream) = entry
                .name
                .strip_prefix(softmesh_schema::health::LAST_SEQUENCE)
            else {
                continue;
            };
            let Some((device, sensor)) = stream.rsplit_once('/') else {
                continue;
            };
            lost += self
                .engine
                .published_up_to(received_ns, device, sensor, entry.good);
        }
        Ok(lost)
    }

    fn ingest(&mut self, arrival: Arrival<'_>) -> Result<(), PayloadError> {
        let key = self.parsed_key(arrival.key)?;
        let kind = codec::peek_kind(arrival.payload).map_err(PayloadError::Codec)?;
        let wrong = |expected| PayloadError::WrongKind {
            kind,
            key: arrival.key.to_owned(),
            expected,
        };
        let (received, via) = (arrival.received_ns, arrival.via);
        match (&*key, kind) {
            (ParsedKey::Raw { device, sensor, .. }, MessageKind::ActuatorSample) => {
                let sample: ActuatorSample = decode(arrival.payload)?;
                self.cycle_boundary(sample.stamp.timestamp_ns, received);
                if self.routed_here(device, via) {
                    self.engine
                        .ingest_actuator_received(received, device, sensor, &sample);
                }
            }
            (ParsedKey::Raw { device, sensor, .. }, MessageKind::ResistanceSample) => {
                let sample: ResistanceSample = decode(arrival.payload)?;
                self.cycle_boundary(sample.stamp.timestamp_ns, received);
                if self.routed_here(device, via) {
                    self.engine
                        .ingest_resistance_received(received, device, sensor, &sample);
                }
            }
            (ParsedKey::RawCycle { device, .. }, MessageKind::ActuatorCycle) => {
                let cycle: ActuatorCycle = decode(arrival.payload)?;
                if let Some(stamp) = cycle.stamp() {
                    self.cycle_boundary(stamp.timestamp_ns, received);
                }
                if self.routed_here(device, via) {
                    self.ingest_cycle(received, device, &cycle);
                }
            }
            (ParsedKey::BusCycle { .. }, MessageKind::BusCycle) => {
                let bus: BusCycle = decode(arrival.payload)?;
                if let Some(stamp) = bus.stamp() {
                    self.cycle_boundary(stamp.timestamp_ns, received);
                }
                for DeviceCycle { device, cycle } in &bus.devices {
                    if !self.fuses(device) {
                        self.counts.not_ours += 1;
                    } else if self.routed_here(device, via) {
                        self.ingest_cycle(received, device, cycle);
                    }
                }
            }
            (ParsedKey::RawCycle { .. }, _) => return Err(wrong("ActuatorCycle")),
            (ParsedKey::BusCycle { .. }, _) => return Err(wrong("BusCycle")),
            (ParsedKey::Raw { .. }, _) => return Err(wrong("a raw sample")),
            (other, _) => return Err(PayloadError::NotRaw(format!("{other:?}"))),
        }
        Ok(())
    }

    /// `key` parsed: looked up among the keys seen before (no allocation),
    /// parsed and remembered (up to [`MAX_REMEMBERED_KEYS`]) when new.
    fn parsed_key(&mut self, key: &str) -> Result<Arc<ParsedKey>, PayloadError> {
        if let Some(parsed) = self.parsed_keys.get(key) {
            return Ok(Arc::clone(parsed));
        }
        let parsed = Arc::new(KeyExpr::parse(key).map_err(PayloadError::Key)?);
        if self.parsed_keys.len() < MAX_REMEMBERED_KEYS {
            self.parsed_keys.insert(key.to_owned(), Arc::clone(&parsed));
        }
        Ok(parsed)
    }

    /// Whether `device`'s samples that came over `via` are used (counts
    /// the copy that is not).
    fn routed_here(&mut self, device: &str, via: Via) -> bool {
        let here = self.routes.get(device).is_none_or(|&route| route == via);
        if !here {
            self.counts.other_route += 1;
        }
        here
    }

    fn fuses(&self, device: &str) -> bool {
        self.keys.by_device.contains_key(device)
    }

    fn ingest_cycle(&mut self, received_ns: u64, device: &str, cycle: &ActuatorCycle) {
        for entry in &cycle.samples {
            self.engine
                .ingest_actuator_received(received_ns, device, &entry.sensor, &entry.sample);
        }
    }

    /// Gives the calibration in force its text (the file it was read
    /// from), when the values are the same; `false` (and nothing changes)
    /// when they are not.
    pub fn describe_calibration(&mut self, described: VersionedCalibration) -> bool {
        let (_, current) = self
            .calibrations
            .last_mut()
            .expect("one calibration is in force");
        if described.id != current.id {
            return false;
        }
        *current = described;
        true
    }

    /// A calibration file's text pushed to the running process: parsed and
    /// checked against the configured devices now, put in force at the next
    /// cycle boundary (see `cycle_boundary`: every output of one cycle has
    /// one calibration; see [`FusionEngine::set_calibration`]). Pushing the
    /// calibration in force again changes nothing. A later push before that
    /// boundary replaces it. Returns its id.
    pub fn push_calibration(
        &mut self,
        text: &[u8],
    ) -> Result<softmesh_schema::CalibrationId, CalibrationPushError> {
        let text = std::str::from_utf8(text).map_err(|_| CalibrationPushError::NotText)?;
        let versioned = VersionedCalibration::from_toml(text)?;
        self.engine.check_calibration(&versioned.calibration)?;
        let id = versioned.id;
        if id == self.calibration().id {
            // Already in force (pushed again): nothing starts afresh.
            self.staged = None;
            return Ok(id);
        }
        self.staged = Some(versioned);
        self.staged_for = 0;
        Ok(id)
    }

    /// Notes a sample stamped `timestamp_ns`, received at `received_ns`,
    /// and puts a staged calibration in force before it when it starts a
    /// new cycle: stamped more than [`CYCLE_GAP_NS`] after the sample
    /// before it (an agent stamps the samples of one cycle within a
    /// millisecond or so). Should no such gap come within
    /// [`MAX_STAGED_SAMPLES`] samples (a source faster than 500 Hz), any
    /// step forward in time is taken. (The sample before, not the newest
    /// ever: one sample stamped far ahead cannot hold a calibration back.)
    fn cycle_boundary(&mut self, timestamp_ns: u64, received_ns: u64) {
        let previous = std::mem::replace(&mut self.last_stamp_ns, timestamp_ns);
        if self.staged.is_none() {
            return;
        }
        self.staged_for += 1;
        let gap = timestamp_ns.saturating_sub(previous);
        let boundary = gap > CYCLE_GAP_NS || (gap > 0 && self.staged_for > MAX_STAGED_SAMPLES);
        if !boundary {
            return;
        }
        let Some(next) = self.staged.take() else {
            return;
        };
        let now_ns = received_ns;
        // Checked when pushed, against the same devices: cannot fail.
        if self
            .engine
            .set_calibration(next.calibration.clone())
            .is_ok()
        {
            self.calibrations.push((now_ns, next));
        }
    }

    /// The calibration in force.
    pub fn calibration(&self) -> &VersionedCalibration {
        &self
            .calibrations
            .last()
            .expect("one calibration is in force")
            .1
    }

    /// The calibration in force at `t_ns` (host clock).
    pub fn calibration_at(&self, t_ns: u64) -> &VersionedCalibration {
        self.calibrations
            .iter()
            .rev()
            .find(|(from, _)| *from <= t_ns)
            .map_or(&self.calibrations[0].1, |(_, c)| c)
    }

    /// Answers a query of `softmesh/<site>/calibration/<device>` at
    /// `now_ns` (host clock) with `parameters` (`format=toml;at=-5`).
    pub fn handle_calibration_query(
        &self,
        now_ns: u64,
        parameters: &str,
    ) -> Result<CalibrationAnswer, QueryError> {
        let query = parse_calibration_query(parameters, now_ns)?;
        let calibration = match query.at_ns {
            Some(t) => self.calibration_at(t),
            None => self.calibration(),
        };
        Ok(CalibrationAnswer {
            format: query.format,
            calibration: calibration.clone(),
        })
    }

    /// When [`FusionNode::handle_timeout`] is next due, on the host clock.
    pub fn poll_timeout(&self) -> u64 {
        self.next_sweep_ns
    }

    /// Applies the time `now_ns` (host clock): the staleness sweep, when due.
    pub fn handle_timeout(&mut self, now_ns: u64) {
        if now_ns < self.next_sweep_ns {
            return;
        }
        self.engine
            .poll_received_queued(now_ns, &mut self.transmits);
        self.next_sweep_ns = now_ns.saturating_add(SWEEP_PERIOD_NS);
    }

    /// The next fused message to publish (see
    /// [`FusionNode::drain_encoded`] for all of them, encoded, without an
    /// allocation per message).
    pub fn poll_transmit(&mut self) -> Option<Transmit> {
        let Queued { device, message } = self.transmits.pop_front()?;
        let device = self.engine.output_device(device).to_owned();
        match self.keys.key(&device, message.kind()) {
            Ok((key, _)) => Some(Transmit {
                key: KeyExpr::clone(&key),
                device,
                message,
            }),
            // A device name that makes no key cannot be configured; skip.
            Err(_) => self.poll_transmit(),
        }
    }

    /// Appends every fused message not handed out yet to `batch`, each
    /// encoded once with the schema codec, in the order they were fused:
    /// the outputs of one bus cycle (of everything ingested since the last
    /// call) handed to the transports together. Returns how many the codec
    /// refused (counted `unencodable`, not appended). In steady state this
    /// allocates nothing once `batch` has grown to a cycle's size: the
    /// messages' vectors serve the next messages fused.
    pub fn drain_encoded(&mut self, batch: &mut EncodedBatch) -> usize {
        let mut refused = 0;
        while let Some(Queued { device, message }) = self.transmits.pop_front() {
            let name = self.engine.output_device(device);
            // A device name that makes no key cannot be configured; skip.
            if let Ok((key, device)) = self.keys.key(name, message.kind()) {
                if batch.push(&key, &device, &message).is_err() {
                    refused += 1;
                }
            }
            self.engine.recycle(message);
        }
        self.counts.unencodable += refused as u64;
        refused
    }

    /// Answers a state query at `now_ns` (host clock) for every output
    /// whose key `matches`, with `parameters` (`format=json;at=-0.5`): the
    /// latest message or the one at `at`, each with its age on its own
    /// source's time base.
    pub fn handle_query(
        &self,
        now_ns: u64,
        parameters: &str,
        matches: impl Fn(&KeyExpr) -> bool,
    ) -> Result<Vec<StateAnswer>, QueryError> {
        // Parsed once up front so that a bad query fails as a whole.
        parse_state_query(parameters, now_ns)?;
        let mut answers = Vec::new();
        for output in self.outputs.iter().filter(|o| matches(&o.key)) {
            let device_now = self.engine.device_now(&output.device, now_ns);
            let request = parse_state_query(parameters, device_now)?;
            let found = match request.at_ns {
                None => self
                    .engine
                    .latest(&output.device, output.kind)
                    .map(|m| {
                        let age = device_now.saturating_sub(m.stamp().timestamp_ns);
                        (m, age)
                    })
                    .ok_or_else(|| format!("{}: no data yet", output.key)),
                Some(t) => self
                    .engine
                    .at(&output.device, output.kind, t)
                    .map_err(|e| format!("{}: {e}", output.key)),
            };
            answers.push(StateAnswer {
                key: output.key.clone(),
                format: request.format,
                found,
            });
        }
        Ok(answers)
    }
}

fn decode<T: codec::WireMessage>(payload: &[u8]) -> Result<T, PayloadError> {
    codec::decode(payload).map_err(PayloadError::Codec)
}

/// The keys of the configured outputs by device and kind: publishing one
/// allocates no key (nor device name: both are shared).
#[derive(Debug)]
struct FusedKeys {
    mesh: Mesh,
    by_device: HashMap<String, DeviceKeys>,
}

/// One device's name and keys, by kind.
#[derive(Debug)]
struct DeviceKeys {
    name: Arc<str>,
    keys: [Option<Arc<KeyExpr>>; FusedKind::ALL.len()],
}

impl FusedKeys {
    fn new(mesh: &Mesh, outputs: &[Answerable]) -> Self {
        let mut by_device: HashMap<String, DeviceKeys> = HashMap::new();
        for output in outputs {
            let slots = by_device
                .entry(output.device.clone())
                .or_insert_with(|| DeviceKeys {
                    name: Arc::from(output.device.as_str()),
                    keys: Default::default(),
                });
            slots.keys[output.kind.index()] = Some(Arc::new(output.key.clone()));
        }
        Self {
            mesh: mesh.clone(),
            by_device,
        }
    }

    /// The key and shared name of (device, kind): the ones built up front,
    /// or built now for an output no config entry names.
    fn key(&self, device: &str, kind: FusedKind) -> Result<(Arc<KeyExpr>, Arc<str>), SchemaError> {
        let slots = self.by_device.get(device);
        match slots.and_then(|s| s.keys[kind.index()].as_ref().map(|k| (k, &s.name))) {
            Some((key, name)) => Ok((Arc::clone(key), Arc::clone(name))),
            None => {
                let key = keys::fused(&self.mesh, device, kind)?;
                Ok((Arc::new(key), Arc::from(device)))
            }
        }
    }
}

/// Every (device, kind) the engine's configured devices produce.
fn answerable_outputs(engine: &FusionEngine) -> Result<Vec<Answerable>, SchemaError> {
    let config = engine.config();
    let mesh = &config.mesh;
    let mut list = Vec::new();
    let mut add = |device: &str, kind: FusedKind| -> Result<(), SchemaError> {
        list.push(Answerable {
            device: device.to_owned(),
            kind,
            key: keys::fused(mesh, device, kind)?,
        });
        Ok(())
    };
    for joint in &config.joints {
        add(&joint.device, FusedKind::Pose)?;
        add(&joint.device, FusedKind::Wrench)?;
    }
    for gripper in &config.grippers {
        add(&gripper.device, FusedKind::Grasp)?;
        for finger in 0..gripper.fingers.len() {
            let device = gripper.finger_device(finger);
            add(&device, FusedKind::Shape)?;
            add(&device, FusedKind::Contact)?;
        }
    }
    for chain in &config.chains {
        add(&chain.device, FusedKind::Chain)?;
    }
    Ok(list)
}

#[cfg(test)]
#[path = "node_tests.rs"]
mod tests;

#[cfg(test)]
#[path = "node_batch_tests.rs"]
mod batch_tests;

#[cfg(test)]
#[path = "node_gap_tests.rs"]
mod gap_tests;
