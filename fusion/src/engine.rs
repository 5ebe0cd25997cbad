//! The sans-I/O fusion engine: samples and the current time in, fused
//! messages out. It never reads a clock, a socket or a file.
//!
//! Each ingested sample is checked (configured stream, duplicate, order,
//! status, validity) and, when it completes something, fused at once; the
//! results wait in a queue until [`FusionEngine::poll`], which also turns
//! time into staleness by one rule set for every output device
//! ([`crate::aging`]): a joint, a finger, a grasp or a chain that has not
//! fused anything fresh for `stale_after` re-emits its last outputs as
//! Degraded (at most every `degraded_repeat`, stamps unchanged), and a joint
//! never fuses old samples with new ones.

use std::collections::HashMap;

use softmesh_schema::{
    CalibrationId, FusedKind, InputRef, JointPose, JointWrench, ResistanceSample, Stamp,
};

use crate::aging::{DeviceAging, StaleDevice};
use crate::assembly::Pending;
use crate::calibration_version::calibration_id;
use crate::chain_channel::ChainChannel;
use crate::classify::ShapeClassifier;
use crate::clock::{SourceClocks, SourceIndex, StampCheck};
use crate::device::{DeviceKind, InputStreams, GRIPPER_OUTPUTS};
use crate::emitter::Emitter;
use crate::engine_config::{EngineConfigError, ResolvedEngineConfig};
use crate::gaps::OutputGaps;
use crate::gripper_channel::{FingerUpdate, GripperChannel};
use crate::history::HistoryError;
use crate::joint_channel::{ActuatorInput, JointChannel, ReadySets};
use crate::model::{ModelCalibration, ModelError};
use crate::output::{FusedMessage, FusedOutput, Ingest};
use crate::stats::{EngineStats, FusedCounts, StreamState};

#[path = "engine_calibration.rs"]
mod calibration;
#[path = "engine_devices.rs"]
mod devices;
#[path = "engine_ingest.rs"]
mod ingest;
#[path = "engine_outputs.rs"]
mod outputs;

pub use devices::DeviceSet;

/// Why an engine could not be built.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// The calibration is out of range.
    #[error("fusion engine: {0}")]
    Calibration(#[from] ModelError),
    /// The configuration does not fit the calibration.
    #[error(transparent)]
    Config(#[from] EngineConfigError),
}

/// Which device part a stream feeds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Route {
    Actuator { joint: usize, index: usize },
    Finger { gripper: usize, side: usize },
}

/// The fusion engine. See the module documentation.
#[derive(Debug)]
pub struct FusionEngine {
    config: ResolvedEngineConfig,
    calibration: ModelCalibration,
    joints: Vec<JointChannel>,
    grippers: Vec<GripperChannel>,
    chains: Vec<ChainChannel>,
    /// device → sensor → index into `streams`.
    routes: HashMap<String, HashMap<String, usize>>,
    streams: Vec<(Route, StreamState)>,
    /// Stream indices of each joint, in actuator order.
    joint_streams: Vec<Vec<usize>>,
    emitter: Emitter,
    /// The sets the sample being ingested completed (reused).
    ready_sets: ReadySets,
    /// Instants each output device left unfused ([`crate::gaps`]).
    gaps: OutputGaps,
    classifier: Option<ShapeClassifier>,
    inputs: u64,
    unknown_stream: u64,
    outputs: u64,
    /// How each output device ages: joints first (index = joint), then
    /// per gripper its two fingers and its grasp, then the chains.
    agings: Vec<DeviceAging>,
    /// Stream index → the agings it feeds.
    stream_agings: Vec<Vec<usize>>,
    stale_devices: Vec<StaleDevice>,
    /// Each source's clock, for samples ingested with their receive time.
    clocks: SourceClocks,
    /// [`calibration_id`] of `calibration`, carried by every fresh output.
    calibration_id: CalibrationId,
}

/// The time a poll or query applies.
#[derive(Debug, Clone, Copy)]
enum Now {
    /// On the samples' own time base, the same for every source.
    Source(u64),
    /// The fusion host's clock, mapped onto each source's time base.
    Host(u64),
}

impl Now {
    fn on(self, clocks: &SourceClocks, source: Option<SourceIndex>) -> u64 {
        match (self, source) {
            (Now::Source(t), _) | (Now::Host(t), None) => t,
            (Now::Host(t), Some(source)) => clocks.source_now(source, t),
        }
    }
}

impl FusionEngine {
    /// An engine for the configured devices with this calibration.
    pub fn new(
        config: ResolvedEngineConfig,
        calibration: ModelCalibration,
    ) -> Result<Self, EngineError> {
        calibration.validate()?;
        check_against_calibration(&config, &calibration)?;
        let mut engine = Self {
            joints: config
                .joints
                .iter()
                .map(|j| JointChannel::new(j.clone(), &config, &calibration))
                .collect(),
            grippers: config
                .grippers
                .iter()
                .map(|g| GripperChannel::new(g.clone(), &config, &calibration))
                .collect::<Result<_, _>>()?,
            chains: Vec::new(),
            routes: HashMap::new(),
            streams: Vec::new(),
            joint_streams: Vec::new(),
            emitter: Emitter::new(config.source.clone(), config.history_ns),
            ready_sets: ReadySets::default(),
            gaps: OutputGaps::default(),
            classifier: None,
            inputs: 0,
            unknown_stream: 0,
            outputs: 0,
            agings: Vec::new(),
            stream_agings: Vec::new(),
            stale_devices: Vec::new(),
            clocks: SourceClocks::new(config.stamp_bounds),
            calibration_id: calibration_id(&calibration),
            calibration,
            config,
        };
        engine.build_routes_from(&mut HashMap::new())?;
        engine.build_chains();
        engine.build_agings_from(&mut HashMap::new());
        Ok(engine)
    }

    /// Adds the stream `device/sensor`, with the state `retained` holds
    /// for it if any.
    fn add_stream(
        &mut self,
        device: &str,
        sensor: &str,
        route: Route,
        retained: &mut HashMap<(String, String), StreamState>,
    ) -> Result<usize, EngineError> {
        let index = self.streams.len();
        let sensors = self.routes.entry(device.to_owned()).or_default();
        if sensors.insert(sensor.to_owned(), index).is_some() {
            return Err(EngineConfigError::DuplicateSensor {
                device: device.to_owned(),
                sensor: sensor.to_owned(),
            }
            .into());
        }
        let state = retained
            .remove(&(device.to_owned(), sensor.to_owned()))
            .unwrap_or_else(|| StreamState::new(device, sensor));
        self.streams.push((route, state));
        Ok(index)
    }

    /// The configured devices' streams, each keeping the state `retained`
    /// holds for it.
    fn build_routes_from(
        &mut self,
        retained: &mut HashMap<(String, String), StreamState>,
    ) -> Result<(), EngineError> {
        let joints = self.config.joints.clone();
        for (joint, device) in joints.iter().enumerate() {
            let streams = device
                .actuators
                .iter()
                .enumerate()
                .map(|(index, sensor)| {
                    let route = Route::Actuator { joint, index };
                    self.add_stream(&device.device, sensor, route, retained)
                })
                .collect::<Result<Vec<_>, _>>()?;
            self.joint_streams.push(streams);
        }
        let grippers = self.config.grippers.clone();
        for (gripper, device) in grippers.iter().enumerate() {
            for (side, sensor) in device.fingers.iter().enumerate() {
                let route = Route::Finger { gripper, side };
                self.add_stream(&device.device, sensor, route, retained)?;
            }
        }
        Ok(())
    }

    /// One ageing rule set per output device, in the order `agings`
    /// documents, each knowing the streams it is fed by; a device
    /// `retained` holds keeps its state.
    fn build_agings_from(&mut self, retained: &mut HashMap<String, DeviceAging>) {
        let fingers: Vec<[usize; 2]> = (0..self.grippers.len())
            .map(|g| [self.finger_stream(g, 0), self.finger_stream(g, 1)])
            .collect();
        let inputs = InputStreams {
            joints: &self.joint_streams,
            fingers: &fingers,
        };
        let mut agings = Vec::new();
        rules_of(&self.joints, &inputs, &mut agings);
        rules_of(&self.grippers, &inputs, &mut agings);
        rules_of(&self.chains, &inputs, &mut agings);
        for aging in &mut agings {
            if let Some(mut old) = retained.remove(&aging.device) {
                old.streams = std::mem::take(&mut aging.streams);
                *aging = old;
            }
        }
        let mut stream_agings = vec![Vec::new(); self.streams.len()];
        for (index, aging) in agings.iter().enumerate() {
            for &stream in &aging.streams {
                stream_agings[stream].push(index);
            }
        }
        self.agings = agings;
        self.stream_agings = stream_agings;
    }

    /// The stream of finger `side` of gripper `gripper`.
    fn finger_stream(&self, gripper: usize, side: usize) -> usize {
        self.streams
            .iter()
            .position(|(route, _)| *route == Route::Finger { gripper, side })
            .expect("every configured finger has a stream")
    }

    /// Aging index of finger `side` of gripper `gripper` (its grasp: side 2).
    fn gripper_aging(&self, gripper: usize, side: usize) -> usize {
        self.joints.len() + GRIPPER_OUTPUTS * gripper + side
    }

    /// Aging index of chain `chain`.
    fn chain_aging(&self, chain: usize) -> usize {
        self.joints.len() + GRIPPER_OUTPUTS * self.grippers.len() + chain
    }

    /// A good sample of `stream` at `timestamp_ns` reached its devices.
    fn saw_input(&mut self, stream: usize, timestamp_ns: u64) {
        let source = self.streams[stream].1.source;
        for &aging in &self.stream_agings[stream] {
            self.agings[aging].saw_input(timestamp_ns, source);
        }
    }

    /// Checks the stamp of a sample of `stream` received at `received_ns`
    /// against its source's clock ([`crate::clock`]); the refusal, if the
    /// sample may not be used. A re-based source starts afresh.
    fn check_stamp(
        &mut self,
        stream: usize,
        stamp: &Stamp,
        received_ns: Option<u64>,
    ) -> Option<Ingest> {
        let received_ns = received_ns?;
        if self.streams[stream].1.refuse_copy(stamp, received_ns) {
            return Some(Ingest::Duplicate);
        }
        let (source, check) = self
            .clocks
            .check(&stamp.source, received_ns, stamp.timestamp_ns);
        match check {
            StampCheck::InTime => {}
            StampCheck::Rebased => self.rebase_source(source),
            StampCheck::Late { .. } => {
                self.streams[stream].1.note_refused(stamp);
                self.streams[stream].1.stats.late += 1;
                return Some(Ingest::Late);
            }
            StampCheck::Ahead { .. } => {
                self.streams[stream].1.note_refused(stamp);
                self.streams[stream].1.stats.ahead += 1;
                return Some(Ingest::Ahead);
            }
        }
        let state = &mut self.streams[stream].1;
        state.source = Some(source);
        state.remember(stamp, received_ns);
        None
    }

    /// The clock of `source` was (re-)based: its streams forget their
    /// sequences, their joints their sets, their devices their age.
    fn rebase_source(&mut self, source: SourceIndex) {
        for stream in 0..self.streams.len() {
            let (route, state) = &mut self.streams[stream];
            if state.source != Some(source) {
                continue;
            }
            state.forget_sequences();
            if let Route::Actuator { joint, index } = *route {
                self.joints[joint].restart_alignment(index);
            }
            for &aging in &self.stream_agings[stream] {
                self.agings[aging].rebase();
            }
        }
    }

    /// Emits a freshly fused message of the device behind `aging`, marked
    /// with the calibration in force.
    fn emit_fresh(&mut self, aging: usize, mut message: FusedMessage) -> &FusedMessage {
        message.set_calibration(self.calibration_id);
        let device = &mut self.agings[aging];
        let emitted = self.emitter.emit(&device.device, message);
        device.record_fresh(emitted);
        emitted
    }

    fn build_chains(&mut self) {
        self.chains = self
            .config
            .chains
            .iter()
            .map(|chain| {
                let joints = chain
                    .joints
                    .iter()
                    .filter_map(|name| self.config.joints.iter().position(|j| &j.device == name))
                    .collect();
                ChainChannel::new(chain.clone(), joints)
            })
            .collect();
    }

    /// The configuration in force.
    pub fn config(&self) -> &ResolvedEngineConfig {
        &self.config
    }

    /// The calibration in force.
    pub fn calibration(&self) -> &ModelCalibration {
        &self.calibration
    }

    /// Installs (or removes) the grasp shape classifier.
    pub fn set_classifier(&mut self, classifier: Option<ShapeClassifier>) {
        self.classifier = classifier;
    }

    /// The grasp shape classifier, if one is installed.
    pub fn classifier(&self) -> Option<&ShapeClassifier> {
        self.classifier.as_ref()
    }

    /// Whether some stream of `joint` was faulted at `instant_ns`.
    fn joint_faulted(&self, joint: usize, instant_ns: u64) -> bool {
        self.joint_streams[joint]
            .iter()
            .any(|&s| self.streams[s].1.faulted_at(instant_ns))
    }

    fn fuse_joint(&mut self, joint: usize, set: &[Pending<ActuatorInput>]) {
        let newest = set.iter().map(|p| p.timestamp_ns).max().unwrap_or(0);
        let stamp = self.emitter.stamp(newest);
        let faulted = self.joint_faulted(joint, newest);
        let recycled = &mut self.emitter.recycled;
        let fused = self.joints[joint].fuse_into(set, &self.calibration, stamp, faulted, recycled);
        // The first actuator's reading is a sample of the set's own cycle.
        let Some(reference) = set.first().map(|p| &p.sample.input) else {
            return;
        };
        let device = &self.joints[joint].device.device;
        let update = match fused {
            Ok(update) => update,
            Err(_) => {
                self.emitter.counts.model_errors += 1;
                let missing = self.gaps.refused(device, reference);
                self.emitter.skip(device, FusedKind::Pose, missing);
                self.emitter.skip(device, FusedKind::Wrench, missing);
                return;
            }
        };
        let missing = self.gaps.output(device, reference);
        self.emitter.skip(device, FusedKind::Pose, missing);
        let wrench = match update.wrench {
            Some(Ok(wrench)) => Some(wrench),
            Some(Err(_)) => {
                self.emitter.counts.model_errors += 1;
                None
            }
            None => {
                self.emitter.counts.wrench_without_pressure += 1;
                None
            }
        };
        // A set without a wrench is one wrench missing, too.
        let no_wrench = u64::from(wrench.is_none());
        self.emitter
            .skip(device, FusedKind::Wrench, missing + no_wrench);
        self.emit_joint(joint, update.pose, wrench);
    }

    /// Emits a joint's fresh pose (and wrench) and offers the pose to its
    /// chains.
    fn emit_joint(&mut self, joint: usize, pose: JointPose, wrench: Option<JointWrench>) {
        let chained = !self.chains.is_empty();
        // A copy only for chains to stack (as emitted: sequence and source).
        let pose = match self.emit_fresh(joint, FusedMessage::Pose(pose)) {
            FusedMessage::Pose(p) => chained.then(|| p.clone()),
            _ => unreachable!("emit keeps the message kind"),
        };
        if let Some(w) = wrench {
            self.emit_fresh(joint, FusedMessage::Wrench(w));
        }
        if let Some(pose) = pose {
            self.offer_to_chains(joint, &pose);
        }
    }

    fn offer_to_chains(&mut self, joint: usize, pose: &JointPose) {
        let instant = self.gaps.instants(&self.joints[joint].device.device);
        for chain in 0..self.chains.len() {
            let source = self.emitter.stamp(0);
            let offered =
                self.chains[chain].offer(joint, pose, instant, &self.calibration.chain, |t| {
                    let mut stamp = source;
                    stamp.timestamp_ns = t;
                    stamp
                });
            let Some(offered) = offered else {
                continue;
            };
            let device = &self.chains[chain].device.device;
            let missing = offered.rounds_missed + u64::from(offered.pose.is_err());
            self.gaps.add_unfused(device, missing);
            self.emitter.skip(device, FusedKind::Chain, missing);
            match offered.pose {
                Ok(message) => {
                    self.emit_fresh(self.chain_aging(chain), FusedMessage::Chain(message));
                }
                Err(_) => self.emitter.counts.model_errors += 1,
            }
        }
    }

    fn fuse_finger(&mut self, gripper: usize, side: usize, sample: &ResistanceSample) {
        let stamp = self.emitter.stamp(sample.stamp.timestamp_ns);
        let channel = &mut self.grippers[gripper];
        let fused = channel.fuse_finger(side, sample, stamp);
        let device = &channel.finger_devices[side];
        let reference = InputRef::from(&sample.stamp);
        let FingerUpdate { shape, contact } = match fused {
            Ok(update) => update,
            Err(_) => {
                self.emitter.counts.model_errors += 1;
                let missing = self.gaps.refused(device, &reference);
                self.emitter.skip(device, FusedKind::Shape, missing);
                self.emitter.skip(device, FusedKind::Contact, missing);
                return;
            }
        };
        let missing = self.gaps.output(device, &reference);
        self.emitter.skip(device, FusedKind::Shape, missing);
        self.emitter.skip(device, FusedKind::Contact, missing);
        let finger = self.gripper_aging(gripper, side);
        self.emit_fresh(finger, FusedMessage::Shape(shape));
        self.emit_fresh(finger, FusedMessage::Contact(contact));
        let template = self.emitter.stamp(0);
        let grasp = self.grippers[gripper].take_grasp(
            side,
            &self.calibration,
            self.classifier.as_ref(),
            |t| {
                let mut stamp = template;
                stamp.timestamp_ns = t;
                stamp
            },
        );
        if let Some(update) = grasp {
            if update.classify_error.is_some() {
                self.emitter.counts.classify_errors += 1;
            }
            // Its first finger's reading is a sample of the grasp's row.
            let device = &self.grippers[gripper].device.device;
            if let Some(reference) = update.grasp.inputs.first() {
                let missing = self.gaps.output(device, reference);
                self.emitter.skip(device, FusedKind::Grasp, missing);
            }
            let aging = self.gripper_aging(gripper, 2);
            self.emit_fresh(aging, FusedMessage::Grasp(update.grasp));
        }
    }

    /// Hands out everything fused since the last call, without the
    /// staleness sweep of [`FusionEngine::poll`]: cheap whatever the number
    /// of devices. A process calls it after every batch of samples and
    /// `poll` every millisecond or so.
    pub fn take_outputs(&mut self, out: &mut Vec<FusedOutput>) {
        self.outputs += self.emitter.drain_into(out) as u64;
    }

    /// Hands out everything fused since the last poll, after applying the
    /// time `now_ns`: every degraded device (stale, or with a faulted input
    /// stream) re-emits its last outputs as Degraded (at most every
    /// `degraded_repeat`).
    /// `now_ns` is on the samples' time base, the same for every source
    /// (for samples ingested without their receive time).
    pub fn poll(&mut self, now_ns: u64, out: &mut Vec<FusedOutput>) {
        self.poll_at(Now::Source(now_ns), out);
    }

    /// [`FusionEngine::poll`] at `now_ns` on the fusion host's clock: each
    /// device ages on the time base of the source of its newest input
    /// (samples ingested with their receive time).
    pub fn poll_received(&mut self, now_ns: u64, out: &mut Vec<FusedOutput>) {
        self.poll_at(Now::Host(now_ns), out);
    }

    fn poll_at(&mut self, now: Now, out: &mut Vec<FusedOutput>) {
        self.age_devices(now);
        self.outputs += self.emitter.drain_into(out) as u64;
    }

    /// The staleness sweep at `now`: every device ages (see `poll`).
    fn age_devices(&mut self, now: Now) {
        let stale_after = self.config.stale_after_ns;
        for (_, state) in &mut self.streams {
            let now_ns = now.on(&self.clocks, state.source);
            state.stats.stale = state.is_silent(now_ns, stale_after);
            if state.stats.stale {
                state.count_announced_tail();
            }
        }
        self.stale_devices.clear();
        for aging in 0..self.agings.len() {
            let now_ns = now.on(&self.clocks, self.agings[aging].source);
            self.poll_device(aging, now_ns, now);
        }
    }

    /// "Now" on the time base of `device`'s newest input, for `now_ns` on
    /// the fusion host's clock (queries of a process that ingests with
    /// receive times); `now_ns` itself for a device with no input yet.
    pub fn device_now(&self, device: &str, now_ns: u64) -> u64 {
        let source = self
            .agings
            .iter()
            .find(|a| a.device == device)
            .and_then(|a| a.source);
        Now::Host(now_ns).on(&self.clocks, source)
    }

    /// The one ageing rule of every device, applied at `now_ns` (its own
    /// time base; its streams' silence is judged on theirs).
    fn poll_device(&mut self, aging: usize, now_ns: u64, now: Now) {
        let (stale_after, repeat) = (self.config.stale_after_ns, self.config.degraded_repeat_ns);
        let streams = &self.streams;
        let sensors_where = |pred: &dyn Fn(&StreamState) -> bool| -> Vec<String> {
            self.agings[aging]
                .streams
                .iter()
                .map(|&s| &streams[s].1)
                .filter(|s| pred(s))
                .map(|s| sensor_name(&s.stats, &self.agings[aging].device))
                .collect()
        };
        let clocks = &self.clocks;
        let faulted = sensors_where(&|s| s.is_faulted());
        let silent = sensors_where(&|s| s.is_silent(now.on(clocks, s.source), stale_after));
        let device = &mut self.agings[aging];
        let verdict = device.poll(now_ns, stale_after, repeat, !faulted.is_empty());
        if verdict.entered_degraded {
            self.emitter.counts.stale_transitions += 1;
        }
        if device.is_degraded() {
            self.stale_devices.push(StaleDevice {
                device: device.device.clone(),
                silent_sensors: silent,
                faulted_sensors: faulted,
            });
        }
        for message in verdict.repeats {
            self.emitter.counts.degraded_repeats += 1;
            self.emitter.emit(&device.device, message);
        }
    }

    /// Counters for health reports (staleness as of the last poll).
    pub fn stats(&self) -> EngineStats {
        EngineStats {
            inputs: self.inputs,
            unknown_stream: self.unknown_stream,
            outputs: self.outputs,
            streams: self
                .streams
                .iter()
                .map(|(route, s)| self.stream_stats(*route, s))
                .collect(),
            fused: FusedCounts {
                grasp_unpaired: self.grippers.iter().map(|g| g.unpaired_dropped).sum(),
                ..self.emitter.counts.clone()
            },
            stale_devices: self.stale_devices.clone(),
            unfused: self
                .gaps
                .unfused()
                .map(|(device, n)| (device.to_owned(), n))
                .collect(),
        }
    }

    /// A stream's counters, with what its joint's aligner made of them.
    fn stream_stats(&self, route: Route, state: &StreamState) -> crate::stats::StreamStats {
        let mut stats = state.stats.clone();
        stats.lost = state.lost();
        if let Route::Actuator { joint, index } = route {
            let channel = &self.joints[joint];
            if let Some(counts) = channel.align_counts(index) {
                stats.fused = counts.fused;
                stats.superseded = counts.superseded;
                stats.behind_set = counts.late;
            }
            stats.pending = channel.pending(index).unwrap_or(0) as u64;
        } else {
            stats.fused = stats.good;
        }
        stats
    }

    /// The newest fused message of (device, kind).
    pub fn latest(&self, device: &str, kind: FusedKind) -> Option<FusedMessage> {
        self.emitter.latest(device, kind)
    }

    /// The fused message of (device, kind) at `t_ns` and its age (see
    /// [`crate::history::History::at`]).
    pub fn at(
        &self,
        device: &str,
        kind: FusedKind,
        t_ns: u64,
    ) -> Result<(FusedMessage, u64), HistoryError> {
        self.emitter.at(device, kind, t_ns)
    }
}

/// A stream's name as a device's health names it: its sensor alone when the
/// stream belongs to that device (`a4` of `j1`), else `device/sensor`.
/// One ageing rule set per output device of every channel of one kind
/// (see [`crate::device`]), appended to `agings` in channel order.
fn rules_of<D: DeviceKind>(
    channels: &[D],
    inputs: &InputStreams<'_>,
    agings: &mut Vec<DeviceAging>,
) {
    for (index, channel) in channels.iter().enumerate() {
        for (device, streams) in channel.output_devices(index, inputs) {
            agings.push(DeviceAging::new(&device, streams));
        }
    }
}

fn sensor_name(stream: &crate::stats::StreamStats, device: &str) -> String {
    if stream.device == device {
        stream.sensor.clone()
    } else {
        format!("{}/{}", stream.device, stream.sensor)
    }
}

/// The checks of `EngineConfig::resolve` that depend on the calibration,
/// repeated for configurations built by hand.
fn check_against_calibration(
    config: &ResolvedEngineConfig,
    calibration: &ModelCalibration,
) -> Result<(), EngineConfigError> {
    let expected = calibration.joint.actuators;
    if let Some(joint) = config.joints.iter().find(|j| j.actuators.len() != expected) {
        return Err(EngineConfigError::ActuatorCount {
            device: joint.device.clone(),
            expected,
            got: joint.actuators.len(),
        });
    }
    for chain in &config.chains {
        if let Some(geometry) = &chain.geometry {
            if geometry.joint_count() != chain.joints.len() {
                return Err(EngineConfigError::ChainLength {
                    chain: chain.device.clone(),
                    expected: geometry.joint_count(),
                    got: chain.joints.len(),
                });
            }
        }
        if let Some(missing) = chain
            .joints
            .iter()
            .find(|name| !config.joints.iter().any(|j| &&j.device == name))
        {
            return Err(EngineConfigError::UnknownChainJoint {
                chain: chain.device.clone(),
                joint: missing.clone(),
            });
        }
        if chain.geometry.is_none() && chain.joints.len() != calibration.chain.joint_count() {
            return Err(EngineConfigError::ChainLength {
                chain: chain.device.clone(),
                expected: calibration.chain.joint_count(),
                got: chain.joints.len(),
            });
        }
    }
    Ok(())
}
