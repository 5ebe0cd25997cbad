//! The iceoryx2 subscription waiter (one thread for many subscriptions)
//! and the overflow count of iceoryx2 subscribers.

use std::ops::ControlFlow;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use softmesh_schema::keys;
use softmesh_transport::shm::{IceoryxTransport, ShmLimits, SubscriptionWaiter};
use softmesh_transport::{Envelope, Publisher, Subscriber, Transport};

/// A key no other test uses.
fn unique_key(case: &str, sensor: &str) -> softmesh_schema::KeyExpr {
    static NEXT: AtomicU32 = AtomicU32::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let site = format!("wait{}x{n}", std::process::id());
    keys::raw(site, case, sensor).expect("valid key")
}

fn open() -> IceoryxTransport {
    IceoryxTransport::open(ShmLimits::default()).expect("iceoryx2 node")
}

/// The buffer depth of a per-sensor key's subscribers.
fn buffer() -> usize {
    ShmLimits::default().streams.subscriber_buffer
}

fn numbered(i: u32) -> Vec<u8> {
    i.to_le_bytes().to_vec()
}

fn number(envelope: &Envelope) -> u32 {
    u32::from_le_bytes(envelope.payload[..4].try_into().expect("4 bytes"))
}

/// A waiter whose sink forwards into a channel (a rendezvous when `bound`
/// is 0: the waiter then blocks until the test takes each sample).
fn waiter_into(bound: usize) -> (SubscriptionWaiter, mpsc::Receiver<Envelope>) {
    let (tx, rx) = mpsc::sync_channel(bound);
    let waiter =
        SubscriptionWaiter::spawn("test-waiter", move |envelope| match tx.send(envelope) {
            Ok(()) => ControlFlow::Continue(()),
            Err(_) => ControlFlow::Break(()),
        })
        .expect("waiter");
    (waiter, rx)
}

fn recv(rx: &mpsc::Receiver<Envelope>) -> Envelope {
    rx.recv_timeout(Duration::from_secs(10))
        .expect("a sample within 10 s")
}

#[test]
fn a_polling_subscriber_counts_what_its_full_buffer_overwrote() {
    let (a, b) = (open(), open());
    let key = unique_key("poll", "s");
    let mut subscriber = b.polling_subscriber(&key).unwrap();
    let publisher = a.publisher(&key, "test").unwrap();
    // The first sample of a publisher is where counting starts (what it
    // sent before cannot be told from what it sent before this subscriber
    // existed).
    publisher.publish(&numbered(0)).unwrap();
    assert_eq!(number(&subscriber.try_recv().unwrap().unwrap()), 0);
    let sent = 1 + buffer() as u32 + 40;
    for i in 1..sent {
        publisher.publish(&numbered(i)).unwrap();
    }
    let mut got = Vec::new();
    while let Some(envelope) = subscriber.try_recv().unwrap() {
        got.push(number(&envelope));
    }
    // The newest `buffer` survive, in order; the 40 oldest were overwritten.
    let want: Vec<u32> = (41..sent).collect();
    assert_eq!(got, want);
    assert_eq!(subscriber.overflow().get(), 40);
    // Nothing more is lost while the subscriber keeps up.
    for i in sent..sent + 10 {
        publisher.publish(&numbered(i)).unwrap();
        assert_eq!(number(&subscriber.try_recv().unwrap().unwrap()), i);
    }
    assert_eq!(subscriber.overflow().get(), 40);
}

#[test]
fn a_second_publisher_is_kept_out_while_the_first_sends_and_followed_once_it_is_silent() {
    let (a, b, c) = (open(), open(), open());
    let key = unique_key("second", "s");
    let mut subscriber = b.polling_subscriber(&key).unwrap();
    let first = a.publisher(&key, "test").unwrap();
    let drain = |subscriber: &mut softmesh_transport::shm::IceoryxSubscriber| {
        std::iter::from_fn(|| subscriber.try_recv().unwrap())
            .map(|e| number(&e))
            .collect::<Vec<_>>()
    };
    for i in 0..5 {
        first.publish(&numbered(i)).unwrap();
    }
    assert_eq!(drain(&mut subscriber), [0, 1, 2, 3, 4]);
    // A second mesh on the same names: its samples never mix in while the
    // first publisher still sends, and are counted.
    let second = c.publisher(&key, "test").unwrap();
    for i in 0..3 {
        second.publish(&numbered(100 + i)).unwrap();
    }
    first.publish(&numbered(5)).unwrap();
    assert_eq!(drain(&mut subscriber), [5]);
    assert_eq!(b.stats().foreign_samples, 3);
    // The first falls silent (an agent that died): a restarted agent's new
    // publisher is followed from then on; its sequence numbers start at 0
    // again, which is neither a gap nor a loss of the first's.
    std::thread::sleep(softmesh_transport::shm::OWNER_SILENCE + Duration::from_millis(100));
    for i in 3..6 {
        second.publish(&numbered(100 + i)).unwrap();
    }
    assert_eq!(drain(&mut subscriber), [103, 104, 105]);
    assert_eq!(subscriber.overflow().get(), 0);
}

#[test]
fn one_waiter_delivers_every_attached_stream_in_order() {
    let (a, b) = (open(), open());
    let keys: Vec<_> = ["a1", "a2", "a3"]
        .iter()
        .map(|s| unique_key("order", s))
        .collect();
    let (mut waiter, rx) = waiter_into(1024);
    for key in &keys {
        waiter.attach(b.subscriber(key).unwrap()).unwrap();
    }
    let publishers: Vec<_> = keys
        .iter()
        .map(|k| a.publisher(k, "test").unwrap())
        .collect();
    // Interleaved, as a bus delivers one board after another; no more
    // than a subscriber buffer holds, so nothing can overflow however
    // late the waiter runs.
    let rounds = buffer() as u32;
    for i in 0..rounds {
        for publisher in &publishers {
            publisher.publish(&numbered(i)).unwrap();
        }
    }
    let mut per_key = vec![Vec::new(); keys.len()];
    for _ in 0..rounds as usize * keys.len() {
        let envelope = recv(&rx);
        let k = keys
            .iter()
            .position(|key| key.as_str() == envelope.key)
            .expect("an attached key");
        per_key[k].push(number(&envelope));
    }
    for got in per_key {
        assert_eq!(got, (0..rounds).collect::<Vec<_>>());
    }
    assert!(
        rx.recv_timeout(Duration::from_millis(100)).is_err(),
        "nothing else"
    );
}

#[test]
fn a_detached_subscription_delivers_nothing_more_and_the_others_go_on() {
    let (a, b) = (open(), open());
    let (kept, dropped) = (unique_key("detach", "kept"), unique_key("detach", "gone"));
    let (mut waiter, rx) = waiter_into(1024);
    waiter.attach(b.subscriber(&kept).unwrap()).unwrap();
    let gone = waiter.attach(b.subscriber(&dropped).unwrap()).unwrap();
    let (to_kept, to_dropped) = (
        a.publisher(&kept, "test").unwrap(),
        a.publisher(&dropped, "test").unwrap(),
    );
    to_dropped.publish(&numbered(1)).unwrap();
    assert_eq!(recv(&rx).key, dropped.as_str());
    waiter.detach(gone);
    // The detach is applied before the next wait; a sample of the kept key
    // published after it is the proof the waiter has gone round.
    to_kept.publish(&numbered(2)).unwrap();
    assert_eq!(recv(&rx).key, kept.as_str());
    to_dropped.publish(&numbered(3)).unwrap();
    to_kept.publish(&numbered(4)).unwrap();
    let next = recv(&rx);
    assert_eq!((next.key.as_str(), number(&next)), (kept.as_str(), 4));
    assert!(rx.recv_timeout(Duration::from_millis(100)).is_err());
}

#[test]
fn a_stream_the_waiter_cannot_keep_up_with_counts_its_overflow_and_loses_nothing_else() {
    let (a, b) = (open(), open());
    let key = unique_key("slow", "s");
    // A rendezvous sink: the waiter holds at most one sample while the
    // test is not taking them.
    let (mut waiter, rx) = waiter_into(0);
    let subscriber = b.subscriber(&key).unwrap();
    let overflow = subscriber.overflow();
    waiter.attach(subscriber).unwrap();
    let publisher = a.publisher(&key, "test").unwrap();
    // Counting starts at the first sample received from the publisher.
    publisher.publish(&numbered(0)).unwrap();
    assert_eq!(number(&recv(&rx)), 0);
    let sent = 1 + 3 * buffer() as u32;
    for i in 1..sent {
        publisher.publish(&numbered(i)).unwrap();
    }
    let mut got = vec![0];
    while let Ok(envelope) = rx.recv_timeout(Duration::from_millis(500)) {
        got.push(number(&envelope));
    }
    assert!(
        got.windows(2).all(|w| w[0] < w[1]),
        "in order, none twice: {got:?}"
    );
    assert_eq!(got.last(), Some(&(sent - 1)), "the newest arrives");
    assert!(overflow.get() > 0, "the buffer overflowed");
    assert_eq!(
        got.len() as u64 + overflow.get(),
        u64::from(sent),
        "every sample either arrived or is counted as overflow"
    );
}

#[test]
fn a_polling_subscriber_cannot_be_attached() {
    let b = open();
    let (mut waiter, _rx) = waiter_into(1);
    let polling = b.polling_subscriber(&unique_key("polling", "s")).unwrap();
    assert!(waiter.attach(polling).is_err());
}
