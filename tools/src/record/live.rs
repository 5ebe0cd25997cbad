//! The live side of `softmesh record`: Zenoh subscriptions feeding a
//! [`Recorder`], progress on stderr, and an end on Ctrl-C or a deadline.

use std::io::{Seek, Write};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, TrySendError};
use std::sync::Arc;
use std::time::{Duration, Instant};

use softmesh_schema::{decode_any, keys, KeyExpr, Mesh};
use softmesh_transport::zenoh_bus::ZenohCallbackSubscriber;
use softmesh_transport::{Envelope, ZenohTransport};

use super::recorder::{RecordStats, Recorder};
use super::RecordingError;
use crate::ToolError;

/// How often the open chunk is closed and flushed, at the latest.
pub const FLUSH_INTERVAL: Duration = Duration::from_millis(100);
/// How often progress is printed.
pub const PROGRESS_INTERVAL: Duration = Duration::from_secs(1);
/// Messages waiting for the recording loop (about 20 s of the demo
/// robot's traffic); more are dropped and counted.
const QUEUE: usize = 1 << 16;

/// The key expressions to subscribe to: `requested` as typed, or every
/// raw, bus-cycle, fused, health and truth key of `mesh`.
pub fn subscription_keys(requested: &[String], mesh: &Mesh) -> Result<Vec<KeyExpr>, ToolError> {
    let bad_key = |text: &str, e| ToolError::Usage(format!("bad key expression {text:?}: {e}"));
    if requested.is_empty() {
        let all = [
            keys::raw_all(mesh),
            keys::bus_all(mesh),
            keys::fused_all(mesh),
            keys::health_all(mesh),
            keys::truth_all(mesh),
        ];
        return all
            .into_iter()
            .map(|key| key.map_err(|e| ToolError::Usage(format!("bad mesh ({mesh}): {e}"))))
            .collect();
    }
    requested
        .iter()
        .map(|text| KeyExpr::from_user(text).map_err(|e| bad_key(text, e)))
        .collect()
}

/// Payloads that were not a softmesh message.
#[derive(Debug, Default)]
pub struct Undecodable {
    /// How many.
    pub count: u64,
    /// The first one's key and why it was refused.
    pub first: Option<String>,
}

impl Undecodable {
    fn note(&mut self, key: &str, why: impl std::fmt::Display) {
        self.count += 1;
        if self.first.is_none() {
            self.first = Some(format!("{key}: {why}"));
        }
    }
}

/// Subscriptions delivering into one bounded queue; undeclared on drop.
///
/// They recover what they miss: the edge agents' raw-sample and bus-cycle
/// publishers number their samples and keep the last ones
/// (`publisher_cache`), and these subscriptions ask them for any they
/// missed (a sample Zenoh dropped on a congested link, a router blip), as
/// the fusion process's do; a recording is then as complete as what fusion
/// took in, which `softmesh refuse` relies on.
pub struct Subscriptions {
    incoming: Receiver<Envelope>,
    /// Messages dropped because the recording loop fell behind.
    dropped: Arc<AtomicU64>,
    _subscribers: Vec<ZenohCallbackSubscriber>,
}

impl Subscriptions {
    /// Subscribes to every key of `keys` on `zenoh`.
    pub fn open(zenoh: &ZenohTransport, keys: &[KeyExpr]) -> Result<Self, ToolError> {
        let (sender, incoming) = mpsc::sync_channel(QUEUE);
        let dropped = Arc::new(AtomicU64::new(0));
        let mut subscribers = Vec::with_capacity(keys.len());
        for key in keys {
            let (sender, dropped) = (sender.clone(), dropped.clone());
            subscribers.push(zenoh.subscribe_with(key, move |envelope| {
                if let Err(TrySendError::Full(_)) = sender.try_send(envelope) {
                    dropped.fetch_add(1, Ordering::Relaxed);
                }
            })?);
        }
        Ok(Self {
            incoming,
            dropped,
            _subscribers: subscribers,
        })
    }

    /// Messages dropped so far because the recording loop fell behind.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
}

/// When to stop recording.
pub struct StopWhen<'a> {
    /// Set by Ctrl-C.
    pub interrupted: &'a AtomicBool,
    /// The end of `--duration`, if given.
    pub deadline: Option<Instant>,
}

impl StopWhen<'_> {
    fn now(&self) -> bool {
        self.interrupted.load(Ordering::Relaxed)
            || self.deadline.is_some_and(|d| Instant::now() >= d)
    }
}

/// Records everything `subscriptions` deliver until `stop` says so,
/// flushing a chunk every [`FLUSH_INTERVAL`] and printing progress every
/// [`PROGRESS_INTERVAL`]. Undecodable payloads are tallied, never fatal.
pub fn record_until_stopped<W: Write + Seek>(
    recorder: &mut Recorder<W>,
    subscriptions: &Subscriptions,
    stop: &StopWhen<'_>,
    undecodable: &mut Undecodable,
) -> Result<(), ToolError> {
    let mut last_flush = Instant::now();
    let mut last_progress = Instant::now();
    while !stop.now() {
        match subscriptions.incoming.recv_timeout(FLUSH_INTERVAL) {
            Ok(envelope) => record_one(recorder, &envelope, undecodable)?,
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
        if last_flush.elapsed() >= FLUSH_INTERVAL {
            recorder.flush().map_err(write_failed)?;
            last_flush = Instant::now();
        }
        if last_progress.elapsed() >= PROGRESS_INTERVAL {
            let mut line = progress_line(recorder.stats(), undecodable.count);
            let dropped = subscriptions.dropped();
            if dropped > 0 {
                line.push_str(&format!(", {dropped} dropped (the recorder fell behind)"));
            }
            eprintln!("{line}");
            last_progress = Instant::now();
        }
    }
    Ok(())
}

/// Decodes and records one payload; a payload that is not a valid message
/// is tallied in `undecodable`.
fn record_one<W: Write + Seek>(
    recorder: &mut Recorder<W>,
    envelope: &Envelope,
    undecodable: &mut Undecodable,
) -> Result<(), ToolError> {
    let message = match decode_any(&envelope.payload) {
        Ok(message) => message,
        Err(e) => {
            undecodable.note(&envelope.key, e);
            return Ok(());
        }
    };
    match recorder.record(&envelope.key, envelope.received_ns, &message) {
        Ok(()) => Ok(()),
        Err(RecordingError::Render { source, .. }) => {
            undecodable.note(&envelope.key, source);
            Ok(())
        }
        Err(e) => Err(write_failed(e)),
    }
}

/// One progress line: messages, bytes, channels and undecodable payloads.
pub fn progress_line(stats: RecordStats, undecodable: u64) -> String {
    format!(
        "recorded {} messages, {:.1} KiB, {} channels, {undecodable} undecodable",
        stats.messages,
        stats.bytes as f64 / 1024.0,
        stats.channels,
    )
}

fn write_failed(e: RecordingError) -> ToolError {
    ToolError::Failed(format!("cannot write the recording: {e}"))
}
