//! The fusion process's ingest queue: raw payloads from the transports'
//! receiving threads to the fusion loop.
//!
//! One FIFO per key (a sensor stream, a joint's cycles or a node's bus
//! cycles), all within one bound (`ingest_queue` payloads in the config),
//! drained round-robin across keys. Its drop policy, for a queue that is
//! full when a Zenoh payload arrives:
//!
//! * the **oldest** payload of the key that has **taken the most
//!   payloads since its FIFO was last empty** is dropped (among equals, the
//!   longer FIFO, then the key that has dropped most, then the arriving
//!   payload's own), never the last payload of another key: so the newest
//!   sample of every stream is kept and a flooding stream pays for its own
//!   flood. A stream sending at its usual rate takes fewer payloads than a
//!   flood in any stretch of time, even when the fusion loop stalls and its
//!   backlog grows longer than the flood's (whose FIFO is cut back at every
//!   drop): it loses nothing while another floods;
//! * only when every queued key holds a single payload and the arriving
//!   one's key none (a queue smaller than the streams it serves) is the
//!   arriving payload dropped instead: every payload queued then is the
//!   newest of its stream;
//! * every drop is counted (total, and per key for the first
//!   [`MAX_COUNTED_STREAMS`] keys that lose any), and the sequence gap it
//!   leaves is counted again by the engine as `lost.<stream>`;
//! * the fusion loop takes payloads one key at a time in turn, so a key
//!   with thousands queued delays another key's next payload by at most one
//!   payload of each other key.
//!
//! A shared-memory sample, once queued, is never dropped: a Zenoh payload
//! makes room only from Zenoh payloads (the victim is chosen among the
//! keys no shared-memory forwarder fills), and shared-memory forwarders
//! never drop one, their own or another key's: when the victim would be
//! one they wait for room
//! ([`IngestSender::try_push`]), and the samples wait in iceoryx2's
//! buffers, which count what they overwrite; otherwise they make room as a
//! Zenoh payload does, so a Zenoh flood that keeps the queue full never
//! starves a co-located stream.
//!
//! Memory is bounded by the configured capacity: keys exist only while
//! they have payloads queued, so there are never more keys than payloads.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{RecvTimeoutError, TryRecvError, TrySendError};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use crate::ingest::Inbound;

/// Keys whose drops are counted one by one (the rest count in the total).
pub const MAX_COUNTED_STREAMS: usize = 64;

/// What became of a payload offered to the queue.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Offer {
    /// Queued, nothing dropped.
    Queued,
    /// Queued; to make room the oldest payload of the longest key was dropped.
    QueuedDroppingOldest,
    /// Dropped (and counted): every payload queued is its stream's only one.
    Dropped,
    /// The fusion loop is gone: dropped.
    Closed,
}

/// Creates a queue that holds at most `capacity` payloads (at least one).
pub fn ingest_queue(capacity: usize) -> (IngestSender, IngestReceiver) {
    let shared = Arc::new(Shared {
        state: Mutex::new(Queues::new(capacity.max(1))),
        ready: Condvar::new(),
        senders: AtomicUsize::new(1),
    });
    (
        IngestSender {
            shared: shared.clone(),
        },
        IngestReceiver { shared },
    )
}

struct Shared {
    state: Mutex<Queues>,
    ready: Condvar,
    senders: AtomicUsize,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Queues> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// One key's queued payloads.
struct KeyFifo {
    payloads: VecDeque<Inbound>,
    /// Payloads queued on this key since its FIFO was last empty, those
    /// dropped since included: how hard it is pushing now.
    taken: u64,
    /// Its payloads come from a sender that waits rather than drop.
    waiting_sender: bool,
}

/// The per-key FIFOs and the round-robin turn.
struct Queues {
    capacity: usize,
    len: usize,
    by_key: HashMap<String, KeyFifo>,
    /// Keys with payloads, in the order they are served.
    turn: VecDeque<String>,
    dropped: u64,
    dropped_by_key: BTreeMap<String, u64>,
    receiver_alive: bool,
}

impl Queues {
    fn new(capacity: usize) -> Self {
        Self {
            capacity,
            len: 0,
            by_key: HashMap::new(),
            turn: VecDeque::new(),
            dropped: 0,
            dropped_by_key: BTreeMap::new(),
            receiver_alive: true,
        }
    }

    fn is_full(&self) -> bool {
        self.len >= self.capacity
    }

    fn push(&mut self, inbound: Inbound, waiting_sender: bool) {
        let key = &inbound.envelope.key;
        match self.by_key.get_mut(key) {
            Some(fifo) => {
                fifo.payloads.push_back(inbound);
                fifo.taken += 1;
                fifo.waiting_sender = waiting_sender;
            }
            None => {
                let key = key.clone();
                self.turn.push_back(key.clone());
                let fifo = KeyFifo {
                    payloads: VecDeque::from([inbound]),
                    taken: 1,
                    waiting_sender,
                };
                self.by_key.insert(key, fifo);
            }
        }
        self.len += 1;
    }

    /// The key whose oldest payload makes room for one of `arriving`'s:
    /// of the keys holding more than one payload, and `arriving`'s own if
    /// it holds any, the one that has taken the most since it was last
    /// empty; among equals the longer, then the one that has dropped the
    /// most so far (a flood already known), then `arriving`'s own. `None`
    /// when no key may lose one (see the module).
    fn victim(&self, arriving: &str) -> Option<(&str, &KeyFifo)> {
        self.victim_among(arriving, |_| true)
    }

    /// [`Queues::victim`] among the keys `may_lose` allows.
    fn victim_among(
        &self,
        arriving: &str,
        may_lose: impl Fn(&KeyFifo) -> bool,
    ) -> Option<(&str, &KeyFifo)> {
        self.by_key
            .iter()
            .filter(|(key, fifo)| fifo.payloads.len() > 1 || key.as_str() == arriving)
            .filter(|(_, fifo)| may_lose(fifo))
            .max_by_key(|(key, fifo)| {
                let dropped = self.dropped_by_key.get(*key).copied().unwrap_or(0);
                (
                    fifo.taken,
                    fifo.payloads.len(),
                    dropped,
                    key.as_str() == arriving,
                )
            })
            .map(|(key, fifo)| (key.as_str(), fifo))
    }

    /// Drops the oldest payload of `key`'s FIFO and counts it.
    fn drop_oldest(&mut self, key: &str) {
        let Some(fifo) = self.by_key.get_mut(key) else {
            return;
        };
        fifo.payloads.pop_front();
        self.len -= 1;
        if fifo.payloads.is_empty() {
            self.by_key.remove(key);
            self.turn.retain(|k| k != key);
        }
        self.count_dropped(key);
    }

    fn count_dropped(&mut self, key: &str) {
        self.dropped += 1;
        let counted = self.dropped_by_key.len();
        match self.dropped_by_key.get_mut(key) {
            Some(n) => *n += 1,
            None if counted < MAX_COUNTED_STREAMS => {
                self.dropped_by_key.insert(key.to_owned(), 1);
            }
            None => {}
        }
    }

    /// The next payload in turn: the front of the first key's FIFO, that
    /// key going to the back of the turn if it has more.
    fn pop(&mut self) -> Option<Inbound> {
        let key = self.turn.pop_front()?;
        let fifo = self.by_key.get_mut(&key)?;
        let inbound = fifo.payloads.pop_front();
        if fifo.payloads.is_empty() {
            self.by_key.remove(&key);
        } else {
            self.turn.push_back(key);
        }
        if inbound.is_some() {
            self.len -= 1;
        }
        inbound
    }
}

/// The transports' end of the queue (cheap to clone, one per thread).
pub struct IngestSender {
    shared: Arc<Shared>,
}

impl Clone for IngestSender {
    fn clone(&self) -> Self {
        self.shared.senders.fetch_add(1, Ordering::Relaxed);
        Self {
            shared: self.shared.clone(),
        }
    }
}

impl Drop for IngestSender {
    fn drop(&mut self) {
        if self.shared.senders.fetch_sub(1, Ordering::AcqRel) == 1 {
            // The last sender: wake the loop to see the queue closed.
            let _held = self.shared.lock();
            self.shared.ready.notify_all();
        }
    }
}

impl IngestSender {
    /// Queues a payload without ever blocking, dropping the oldest payload
    /// of the longest key when the queue is full (the module's policy).
    /// A waiting sender's payloads are never the ones dropped: once queued,
    /// a shared-memory sample reaches the fusion loop.
    pub fn offer(&self, inbound: Inbound) -> Offer {
        let mut queues = self.shared.lock();
        if !queues.receiver_alive {
            return Offer::Closed;
        }
        let offer = if !queues.is_full() {
            Offer::Queued
        } else if let Some((victim, _)) =
            queues.victim_among(&inbound.envelope.key, |fifo| !fifo.waiting_sender)
        {
            let victim = victim.to_owned();
            queues.drop_oldest(&victim);
            Offer::QueuedDroppingOldest
        } else {
            queues.count_dropped(&inbound.envelope.key);
            return Offer::Dropped;
        };
        queues.push(inbound, false);
        drop(queues);
        self.shared.ready.notify_one();
        offer
    }

    /// Queues a payload for a sender that waits rather than drop: when the
    /// queue is full it makes room by dropping the oldest payload of the
    /// module's victim, unless that is its own key or another waiting
    /// sender's (or there is none): then it gives the payload back (`Full`).
    pub fn try_push(&self, inbound: Inbound) -> Result<(), TrySendError<Inbound>> {
        let mut queues = self.shared.lock();
        if !queues.receiver_alive {
            return Err(TrySendError::Disconnected(inbound));
        }
        if queues.is_full() {
            let victim = match queues.victim(&inbound.envelope.key) {
                Some((victim, fifo)) if victim != inbound.envelope.key && !fifo.waiting_sender => {
                    victim.to_owned()
                }
                _ => return Err(TrySendError::Full(inbound)),
            };
            queues.drop_oldest(&victim);
        }
        queues.push(inbound, true);
        drop(queues);
        self.shared.ready.notify_one();
        Ok(())
    }

    /// Payloads dropped by [`IngestSender::offer`] so far.
    pub fn dropped(&self) -> u64 {
        self.shared.lock().dropped
    }

    /// Those drops by key, for the first [`MAX_COUNTED_STREAMS`] keys.
    pub fn dropped_by_key(&self) -> BTreeMap<String, u64> {
        self.shared.lock().dropped_by_key.clone()
    }
}

/// The fusion loop's end of the queue.
pub struct IngestReceiver {
    shared: Arc<Shared>,
}

impl Drop for IngestReceiver {
    fn drop(&mut self) {
        let mut queues = self.shared.lock();
        queues.receiver_alive = false;
        queues.by_key.clear();
        queues.turn.clear();
        queues.len = 0;
    }
}

impl IngestReceiver {
    /// The next payload in turn, waiting up to `timeout` for one.
    pub fn recv_timeout(&self, timeout: Duration) -> Result<Inbound, RecvTimeoutError> {
        let deadline = Instant::now() + timeout;
        let mut queues = self.shared.lock();
        loop {
            if let Some(inbound) = queues.pop() {
                return Ok(inbound);
            }
            if self.shared.senders.load(Ordering::Acquire) == 0 {
                return Err(RecvTimeoutError::Disconnected);
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(RecvTimeoutError::Timeout);
            }
            queues = match self.shared.ready.wait_timeout(queues, left) {
                Ok((guard, _)) => guard,
                Err(p) => p.into_inner().0,
            };
        }
    }

    /// The next payload in turn, if one is queued.
    pub fn try_recv(&self) -> Result<Inbound, TryRecvError> {
        let mut queues = self.shared.lock();
        match queues.pop() {
            Some(inbound) => Ok(inbound),
            None if self.shared.senders.load(Ordering::Acquire) == 0 => {
                Err(TryRecvError::Disconnected)
            }
            None => Err(TryRecvError::Empty),
        }
    }

    /// Moves up to `max` queued payloads, in turn, into `out`; returns how many.
    pub fn drain_into(&self, out: &mut Vec<Inbound>, max: usize) -> usize {
        let mut queues = self.shared.lock();
        let mut moved = 0;
        while moved < max {
            let Some(inbound) = queues.pop() else {
                break;
            };
            out.push(inbound);
            moved += 1;
        }
        moved
    }

    /// Payloads queued now.
    #[cfg(test)]
    fn len(&self) -> usize {
        self.shared.lock().len
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ingest::Route;
    use softmesh_transport::Envelope;

    fn inbound(key: &str, n: u32) -> Inbound {
        Inbound {
            envelope: Envelope {
                key: key.to_owned(),
                payload: n.to_le_bytes().to_vec(),
                received_ns: 0,
            },
            route: Route::Zenoh,
        }
    }

    fn number(inbound: &Inbound) -> u32 {
        u32::from_le_bytes(inbound.envelope.payload[..4].try_into().unwrap())
    }

    fn drain(rx: &IngestReceiver) -> Vec<(String, u32)> {
        let mut out = Vec::new();
        rx.drain_into(&mut out, usize::MAX);
        out.iter()
            .map(|i| (i.envelope.key.clone(), number(i)))
            .collect()
    }

    #[test]
    fn a_flooding_stream_loses_its_oldest_and_a_quiet_one_loses_nothing() {
        let (tx, rx) = ingest_queue(8);
        tx.offer(inbound("j1/a1", 0));
        for n in 0..100 {
            tx.offer(inbound("flood", n));
        }
        tx.offer(inbound("j1/a1", 1));
        let got = drain(&rx);
        let quiet: Vec<u32> = got
            .iter()
            .filter(|(k, _)| k == "j1/a1")
            .map(|(_, n)| *n)
            .collect();
        let flood: Vec<u32> = got
            .iter()
            .filter(|(k, _)| k == "flood")
            .map(|(_, n)| *n)
            .collect();
        assert_eq!(quiet, [0, 1], "the quiet stream keeps every sample");
        assert_eq!(
            flood,
            (94..100).collect::<Vec<_>>(),
            "the newest of the flood"
        );
        assert_eq!(tx.dropped(), 94);
        assert_eq!(tx.dropped_by_key(), BTreeMap::from([("flood".into(), 94)]));
        assert_eq!(
            got.len() as u64 + tx.dropped(),
            102,
            "taken + dropped = offered"
        );
    }

    #[test]
    fn a_quiet_stream_whose_backlog_outgrows_the_flood_still_loses_nothing() {
        // The fusion loop stalls: the flood's FIFO is cut back at every
        // drop while the quiet stream's backlog grows past it.
        let (tx, rx) = ingest_queue(8);
        for n in 0..20 {
            tx.offer(inbound("flood", n));
        }
        for n in 0..5 {
            tx.offer(inbound("quiet", n));
        }
        for n in 20..22 {
            tx.offer(inbound("flood", n));
        }
        tx.offer(inbound("quiet", 5));
        let got = drain(&rx);
        let quiet: Vec<u32> = got
            .iter()
            .filter(|(k, _)| k == "quiet")
            .map(|(_, n)| *n)
            .collect();
        assert_eq!(
            quiet,
            [0, 1, 2, 3, 4, 5],
            "longer than the flood, still kept"
        );
        assert_eq!(tx.dropped_by_key(), BTreeMap::from([("flood".into(), 20)]));
    }

    #[test]
    fn a_waiting_sender_never_makes_room_from_another_waiting_senders_key() {
        let (tx, rx) = ingest_queue(3);
        assert!(tx.try_push(inbound("shm/a", 0)).is_ok());
        assert!(tx.try_push(inbound("shm/a", 1)).is_ok());
        assert!(tx.try_push(inbound("shm/b", 0)).is_ok());
        assert!(matches!(
            tx.try_push(inbound("shm/b", 1)),
            Err(TrySendError::Full(_))
        ));
        assert_eq!(tx.dropped(), 0);
        assert_eq!(rx.len(), 3);
    }

    #[test]
    fn keys_are_served_in_turn_each_in_its_own_order() {
        let (tx, rx) = ingest_queue(64);
        for n in 0..5 {
            tx.offer(inbound("a", n));
        }
        for n in 0..2 {
            tx.offer(inbound("b", n));
        }
        let got = drain(&rx);
        assert_eq!(
            got,
            [
                ("a".into(), 0),
                ("b".into(), 0),
                ("a".into(), 1),
                ("b".into(), 1),
                ("a".into(), 2),
                ("a".into(), 3),
                ("a".into(), 4)
            ]
        );
        assert_eq!(tx.dropped(), 0);
    }

    #[test]
    fn a_waiting_sender_is_refused_when_full_and_never_drops() {
        let (tx, rx) = ingest_queue(2);
        assert!(tx.try_push(inbound("a", 0)).is_ok());
        assert!(tx.try_push(inbound("a", 1)).is_ok());
        assert!(matches!(
            tx.try_push(inbound("a", 2)),
            Err(TrySendError::Full(_))
        ));
        assert_eq!(tx.dropped(), 0);
        assert_eq!(rx.len(), 2);
        assert_eq!(number(&rx.try_recv().unwrap()), 0);
        assert!(tx.try_push(inbound("a", 2)).is_ok());
    }

    #[test]
    fn a_waiting_sender_makes_room_from_a_flood_instead_of_waiting_for_ever() {
        let (tx, rx) = ingest_queue(4);
        for n in 0..10 {
            tx.offer(inbound("flood", n));
        }
        assert!(
            tx.try_push(inbound("shm", 0)).is_ok(),
            "room taken from the flood"
        );
        assert!(tx.try_push(inbound("shm", 1)).is_ok());
        // Two each now: among equals the known flood gives way again.
        assert!(tx.try_push(inbound("shm", 2)).is_ok());
        // shm is the longest now (3 against 1): it waits.
        assert!(matches!(
            tx.try_push(inbound("shm", 3)),
            Err(TrySendError::Full(_))
        ));
        let got = drain(&rx);
        assert_eq!(
            got,
            [
                ("flood".into(), 9),
                ("shm".into(), 0),
                ("shm".into(), 1),
                ("shm".into(), 2)
            ]
        );
        assert_eq!(tx.dropped_by_key(), BTreeMap::from([("flood".into(), 9)]));
    }

    /// CI run of 2026-12-18: the fusion loop stalled, the co-located
    /// joint's shared-memory backlog became the key that had taken most,
    /// and the Zenoh flood's next payload dropped 15 of its samples.
    #[test]
    fn a_zenoh_payload_never_makes_room_from_a_shared_memory_backlog() {
        let (tx, rx) = ingest_queue(8);
        for n in 0..6 {
            assert!(tx.try_push(inbound("shm", n)).is_ok());
        }
        tx.offer(inbound("flood", 0));
        tx.offer(inbound("flood", 1));
        // Full: shm has taken 6, the flood 2; the flood pays.
        assert_eq!(tx.offer(inbound("flood", 2)), Offer::QueuedDroppingOldest);
        assert_eq!(
            tx.offer(inbound("quiet", 0)),
            Offer::QueuedDroppingOldest,
            "room from the flood, not from shm"
        );
        // Now the flood holds one: nothing but shm could make room, so
        // the arriving payload is the one dropped.
        assert_eq!(tx.offer(inbound("other", 0)), Offer::Dropped);
        let got = drain(&rx);
        let shm: Vec<u32> = got
            .iter()
            .filter(|(k, _)| k == "shm")
            .map(|(_, n)| *n)
            .collect();
        assert_eq!(shm, [0, 1, 2, 3, 4, 5], "every shared-memory sample kept");
        assert_eq!(
            tx.dropped_by_key(),
            BTreeMap::from([("flood".into(), 2), ("other".into(), 1)])
        );
    }

    #[test]
    fn a_queue_smaller_than_its_streams_keeps_the_newest_it_holds() {
        let (tx, rx) = ingest_queue(2);
        assert_eq!(tx.offer(inbound("a", 0)), Offer::Queued);
        assert_eq!(tx.offer(inbound("b", 0)), Offer::Queued);
        assert_eq!(tx.offer(inbound("c", 0)), Offer::Dropped);
        assert_eq!(tx.offer(inbound("a", 1)), Offer::QueuedDroppingOldest);
        assert_eq!(drain(&rx), [("b".into(), 0), ("a".into(), 1)]);
        assert_eq!(
            tx.dropped_by_key(),
            BTreeMap::from([("a".into(), 1), ("c".into(), 1)])
        );
    }

    #[test]
    fn the_queue_never_holds_more_than_its_capacity_whatever_the_keys() {
        let (tx, rx) = ingest_queue(16);
        for n in 0..1000 {
            tx.offer(inbound(&format!("k{}", n % 37), n));
            assert!(rx.len() <= 16);
        }
        assert_eq!(rx.len(), 16);
        assert_eq!(tx.dropped(), 1000 - 16);
        assert!(tx.dropped_by_key().len() <= MAX_COUNTED_STREAMS);
    }

    #[test]
    fn closing_either_end_is_seen_by_the_other() {
        let (tx, rx) = ingest_queue(4);
        let second = tx.clone();
        drop(tx);
        assert_eq!(
            rx.try_recv().unwrap_err(),
            TryRecvError::Empty,
            "one sender left"
        );
        second.offer(inbound("a", 0));
        drop(second);
        assert_eq!(
            number(&rx.recv_timeout(Duration::ZERO).unwrap()),
            0,
            "queued before closing"
        );
        assert_eq!(
            rx.recv_timeout(Duration::from_secs(5)).unwrap_err(),
            RecvTimeoutError::Disconnected
        );
        let (tx, rx) = ingest_queue(4);
        drop(rx);
        assert_eq!(tx.offer(inbound("a", 0)), Offer::Closed);
        assert!(matches!(
            tx.try_push(inbound("a", 0)),
            Err(TrySendError::Disconnected(_))
        ));
    }

    #[test]
    fn a_waiting_receiver_wakes_for_a_payload_from_another_thread() {
        let (tx, rx) = ingest_queue(4);
        let sender = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(20));
            tx.offer(inbound("a", 9));
        });
        let got = rx.recv_timeout(Duration::from_secs(10)).expect("woken");
        assert_eq!(number(&got), 9);
        sender.join().unwrap();
    }
}
