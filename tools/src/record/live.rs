//! The live side of `softmesh record`: Zenoh subscriptions feeding a
//! [`Recorder`], progress on stderr, and an end on Ctrl-C or a deadline.

use std::io::{Seek, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use softmesh_schema::{decode_any, keys, KeyExpr, Mesh};
use softmesh_transport::{Envelope, Subscriber, Transport, TransportError, ZenohTransport};

use super::recorder::{RecordStats, Recorder};
use super::RecordingError;
use crate::ToolError;

/// How often the open chunk is closed and flushed, at the latest.
pub const FLUSH_INTERVAL: Duration = Duration::from_millis(100);
/// How often progress is printed.
pub const PROGRESS_INTERVAL: Duration = Duration::from_secs(1);
/// How long a subscriber thread waits before checking whether to stop.
const POLL: Duration = Duration::from_millis(50);

/// What the subscriber threads hand to the recording loop.
enum Incoming {
    Sample(Envelope),
    /// A subscriber failed for good (the session closed).
    Failed(TransportError),
}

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

/// Subscriber threads forwarding into one channel; stopped on drop.
pub struct Subscriptions {
    incoming: Receiver<Incoming>,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
}

impl Subscriptions {
    /// Subscribes to every key of `keys` on `zenoh`.
    pub fn open(zenoh: &ZenohTransport, keys: &[KeyExpr]) -> Result<Self, ToolError> {
        let (sender, incoming) = mpsc::channel();
        let stop = Arc::new(AtomicBool::new(false));
        let mut threads = Vec::with_capacity(keys.len());
        for key in keys {
            let subscriber = zenoh.subscriber(key)?;
            let (sender, stop) = (sender.clone(), stop.clone());
            threads.push(std::thread::spawn(move || {
                forward(subscriber, sender, stop)
            }));
        }
        Ok(Self {
            incoming,
            stop,
            threads,
        })
    }
}

impl Drop for Subscriptions {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for thread in self.threads.drain(..) {
            let _ = thread.join();
        }
    }
}

/// Moves samples from one subscriber into the channel until told to stop,
/// the channel closes, or the subscriber fails.
fn forward(mut subscriber: impl Subscriber, sender: Sender<Incoming>, stop: Arc<AtomicBool>) {
    while !stop.load(Ordering::Relaxed) {
        let incoming = match subscriber.recv_timeout(POLL) {
            Ok(None) => continue,
            Ok(Some(envelope)) => Incoming::Sample(envelope),
            Err(e) => Incoming::Failed(e),
        };
        let failed = matches!(incoming, Incoming::Failed(_));
        if sender.send(incoming).is_err() || failed {
            return;
        }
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
            Ok(Incoming::Sample(envelope)) => record_one(recorder, &envelope, undecodable)?,
            Ok(Incoming::Failed(e)) => return Err(e.into()),
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
        if last_flush.elapsed() >= FLUSH_INTERVAL {
            recorder.flush().map_err(write_failed)?;
            last_flush = Instant::now();
        }
        if last_progress.elapsed() >= PROGRESS_INTERVAL {
            eprintln!("{}", progress_line(recorder.stats(), undecodable.count));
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
