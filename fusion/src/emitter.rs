//! Where every fused message leaves the engine: sequence numbers, history,
//! counters, and the queue `poll` drains.

use std::collections::{BTreeMap, VecDeque};

use softmesh_schema::{FusedKind, Quality, SourceId, Stamp};

use crate::history::{History, HistoryError, MAX_HISTORY_ENTRIES};
use crate::output::{FusedMessage, FusedOutput};
use crate::recycle::Recycled;
use crate::stats::FusedCounts;

/// Most outputs queued between two polls; older ones are dropped beyond it.
pub const MAX_PENDING_OUTPUTS: usize = 65_536;

/// Kinds of fused output, for per-kind arrays.
const KINDS: usize = FusedKind::ALL.len();

/// The sequence counter and history of each output kind of one device.
#[derive(Debug)]
struct DeviceOutputs {
    name: String,
    sequences: [u64; KINDS],
    histories: [Option<History>; KINDS],
}

/// A queued output: its device by index (queueing allocates no name).
#[derive(Debug)]
pub(crate) struct Queued {
    pub device: usize,
    pub message: FusedMessage,
}

/// Stamps, records and queues fused messages.
#[derive(Debug)]
pub(crate) struct Emitter {
    source: SourceId,
    history_ns: u64,
    /// Index into `outputs`, looked up by `&str`: emitting allocates no key.
    devices: BTreeMap<String, usize>,
    outputs: Vec<DeviceOutputs>,
    pending: VecDeque<Queued>,
    /// The vectors of messages handed out, for the next ones.
    pub recycled: Recycled,
    pub counts: FusedCounts,
}

impl Emitter {
    pub fn new(source: SourceId, history_ns: u64) -> Self {
        Self {
            source,
            history_ns,
            devices: BTreeMap::new(),
            outputs: Vec::new(),
            pending: VecDeque::new(),
            recycled: Recycled::default(),
            counts: FusedCounts::default(),
        }
    }

    /// A stamp from this engine at `timestamp_ns`; `emit` sets the sequence.
    pub fn stamp(&self, timestamp_ns: u64) -> Stamp {
        Stamp::new(self.source.clone(), timestamp_ns, 0)
    }

    /// Gives `message` the next sequence of its (device, kind), records it in
    /// the history, counts it and queues it. Returns the stamped message.
    pub fn emit(&mut self, device: &str, mut message: FusedMessage) -> &FusedMessage {
        let index = self.device_index(device);
        let kind = message.kind();
        let (window, source) = (self.history_ns, self.source.clone());
        let outputs = &mut self.outputs[index];
        let sequence = &mut outputs.sequences[kind.index()];
        *sequence += 1;
        message.stamp_mut().sequence = *sequence;
        message.stamp_mut().source = source;
        outputs.histories[kind.index()]
            .get_or_insert_with(|| History::new(device, kind.as_str(), window, MAX_HISTORY_ENTRIES))
            .record(&message);
        self.count(&message);
        if self.pending.len() == MAX_PENDING_OUTPUTS {
            if let Some(dropped) = self.pending.pop_front() {
                self.recycled.recycle(dropped.message);
            }
            self.counts.dropped += 1;
        }
        self.pending.push_back(Queued {
            device: index,
            message,
        });
        &self.pending.back().expect("just queued").message
    }

    fn device_index(&mut self, device: &str) -> usize {
        if let Some(&index) = self.devices.get(device) {
            return index;
        }
        let index = self.outputs.len();
        self.outputs.push(DeviceOutputs {
            name: device.to_owned(),
            sequences: [0; KINDS],
            histories: Default::default(),
        });
        self.devices.insert(device.to_owned(), index);
        index
    }

    /// The name of the device of a queued output.
    pub fn device_name(&self, index: usize) -> &str {
        self.outputs.get(index).map_or("", |o| o.name.as_str())
    }

    /// Advances the sequence of (`device`, `kind`) past `n` outputs that
    /// could not be made ([`crate::gaps`]): the next one emitted follows a
    /// gap of `n`, as a subscriber sees it. Nothing is recorded.
    pub fn skip(&mut self, device: &str, kind: FusedKind, n: u64) {
        if n == 0 {
            return;
        }
        let index = self.device_index(device);
        let sequence = &mut self.outputs[index].sequences[kind.index()];
        *sequence = sequence.saturating_add(n);
    }

    fn count(&mut self, message: &FusedMessage) {
        let c = &mut self.counts;
        match message.kind() {
            FusedKind::Pose => c.pose += 1,
            FusedKind::Wrench => c.wrench += 1,
            FusedKind::Shape => c.shape += 1,
            FusedKind::Contact => c.contact += 1,
            FusedKind::Grasp => c.grasp += 1,
            FusedKind::Chain => c.chain += 1,
        }
        match message.quality() {
            Quality::Ok => {}
            Quality::Degraded => c.degraded += 1,
            Quality::Invalid => c.invalid += 1,
        }
    }

    /// Moves every queued output to `out`; returns how many.
    pub fn drain_into(&mut self, out: &mut Vec<FusedOutput>) -> usize {
        let n = self.pending.len();
        for Queued { device, message } in self.pending.drain(..) {
            out.push(FusedOutput {
                device: self.outputs[device].name.clone(),
                message,
            });
        }
        n
    }

    /// Moves every queued output to `out` (no allocation once `out` has
    /// room); returns how many.
    pub fn move_queued(&mut self, out: &mut VecDeque<Queued>) -> usize {
        let n = self.pending.len();
        out.extend(self.pending.drain(..));
        n
    }

    fn history(&self, device: &str, kind: FusedKind) -> Option<&History> {
        let &index = self.devices.get(device)?;
        self.outputs[index].histories[kind.index()].as_ref()
    }

    pub fn latest(&self, device: &str, kind: FusedKind) -> Option<FusedMessage> {
        self.history(device, kind).and_then(History::latest)
    }

    pub fn at(
        &self,
        device: &str,
        kind: FusedKind,
        t_ns: u64,
    ) -> Result<(FusedMessage, u64), HistoryError> {
        match self.history(device, kind) {
            Some(history) => history.at(t_ns),
            None => Err(HistoryError::Empty {
                device: device.to_owned(),
                kind: kind.as_str().to_owned(),
            }),
        }
    }
}
