//! One conformance suite, run against every transport.
//!
//! Each case opens two endpoints (as two processes would), on keys unique to
//! the case, and checks one promise of the [`Transport`] trait.

use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use softmesh_schema::keys;
use softmesh_transport::shm::{IceoryxTransport, ShmLimits};
use softmesh_transport::{Publisher, Subscriber, Transport, ZenohTransport};

mod support;

/// Opens a connected (publisher side, subscriber side) pair.
trait Harness {
    type T: Transport;
    fn pair() -> (Self::T, Self::T);
}

struct Zenoh;
struct Iceoryx;

impl Harness for Zenoh {
    type T = ZenohTransport;
    fn pair() -> (ZenohTransport, ZenohTransport) {
        support::zenoh_pair()
    }
}

impl Harness for Iceoryx {
    type T = IceoryxTransport;
    fn pair() -> (IceoryxTransport, IceoryxTransport) {
        let open = || IceoryxTransport::open(ShmLimits::default()).expect("iceoryx2 node");
        (open(), open())
    }
}

/// iceoryx2 whose subscribers are polling ones (no event listener): the
/// same promises must hold for the fusion loop's `ingest_wait = "spin"`.
struct IceoryxPolling;

struct PollingTransport(IceoryxTransport);

impl Transport for PollingTransport {
    type Publisher = softmesh_transport::shm::IceoryxPublisher;
    type Subscriber = softmesh_transport::shm::IceoryxSubscriber;

    fn name(&self) -> &'static str {
        "iceoryx2 (polling)"
    }

    fn publisher(
        &self,
        key: &softmesh_schema::KeyExpr,
        encoding: &str,
    ) -> Result<Self::Publisher, softmesh_transport::TransportError> {
        self.0.publisher(key, encoding)
    }

    fn subscriber(
        &self,
        key: &softmesh_schema::KeyExpr,
    ) -> Result<Self::Subscriber, softmesh_transport::TransportError> {
        self.0.polling_subscriber(key)
    }

    fn supports_wildcards(&self) -> bool {
        self.0.supports_wildcards()
    }
}

impl Harness for IceoryxPolling {
    type T = PollingTransport;
    fn pair() -> (PollingTransport, PollingTransport) {
        let (a, b) = Iceoryx::pair();
        (PollingTransport(a), PollingTransport(b))
    }
}

/// A key no other test uses (per process id, transport and counter).
fn unique_key(case: &str) -> softmesh_schema::KeyExpr {
    static NEXT: AtomicU32 = AtomicU32::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let site = format!("conf{}x{n}", std::process::id());
    keys::raw(site, case, "s").expect("valid key")
}

/// Publishes probes until the subscriber sees one, so declarations have
/// propagated (Zenoh routes asynchronously), then discards every probe
/// through a fence ([`drain_through_fence`]).
fn wait_until_connected<S: Subscriber>(publisher: &impl Publisher, subscriber: &mut S) {
    let deadline = Instant::now() + Duration::from_secs(10);
    while Instant::now() < deadline {
        publisher.publish(PROBE).expect("probe");
        if subscriber
            .recv_timeout(Duration::from_millis(50))
            .expect("recv")
            .is_some()
        {
            drain_through_fence(publisher, &mut [subscriber]);
            return;
        }
    }
    panic!("publisher and subscriber never connected");
}

const PROBE: &[u8] = b"probe";
const FENCE: &[u8] = b"fence";

/// Publishes a fence (a payload no test publishes: `fence` and a number
/// used once) and discards everything each subscriber receives up to and
/// including it. One publisher's messages arrive in order (the suite
/// checks it), so no probe published before the fence can arrive after
/// it, however late it is in flight; with iceoryx2 the probes are already
/// in the buffer when `publish` returns and the fence simply queues last.
/// Zenoh's publishers drop under congestion (by design, the mesh's choice
/// for fresh sensor data), so a fence not seen within 500 ms is followed
/// by a new one, and a subscriber is through when it has seen the newest.
fn drain_through_fence<S: Subscriber>(publisher: &impl Publisher, subscribers: &mut [&mut S]) {
    static NEXT: AtomicU32 = AtomicU32::new(0);
    let publish_fence = || {
        let mut fence = FENCE.to_vec();
        fence.extend_from_slice(&NEXT.fetch_add(1, Ordering::Relaxed).to_le_bytes());
        publisher.publish(&fence).expect("fence");
        fence
    };
    let mut newest = publish_fence();
    // Only fences lost again and again (never seen here) exhaust the 10 s.
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut through = vec![false; subscribers.len()];
    let mut resend_at = Instant::now() + Duration::from_millis(500);
    while through.iter().any(|done| !done) {
        assert!(Instant::now() < deadline, "the fence never arrived");
        if Instant::now() >= resend_at {
            newest = publish_fence();
            through.iter_mut().for_each(|done| *done = false);
            resend_at = Instant::now() + Duration::from_millis(500);
        }
        for (subscriber, done) in subscribers.iter_mut().zip(&mut through) {
            while !*done {
                let Some(e) = subscriber
                    .recv_timeout(Duration::from_millis(20))
                    .expect("recv")
                else {
                    break;
                };
                assert!(
                    e.payload == PROBE || e.payload.starts_with(FENCE),
                    "only probes and earlier fences precede the fence, got {:?}",
                    e.payload
                );
                *done = e.payload == newest;
            }
        }
    }
}

fn message(i: u32) -> Vec<u8> {
    let mut m = b"msg".to_vec();
    m.extend_from_slice(&i.to_le_bytes());
    m
}

fn collect(subscriber: &mut impl Subscriber, count: usize) -> Vec<softmesh_transport::Envelope> {
    let mut got = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(10);
    while got.len() < count && Instant::now() < deadline {
        if let Some(e) = subscriber
            .recv_timeout(Duration::from_millis(100))
            .expect("recv")
        {
            got.push(e);
        }
    }
    got
}

fn delivers_every_message_in_order_with_identical_bytes<H: Harness>() {
    let (a, b) = H::pair();
    let key = unique_key("order");
    let publisher = a.publisher(&key, "test").unwrap();
    let mut subscriber = b.subscriber(&key).unwrap();
    wait_until_connected(&publisher, &mut subscriber);
    // Bursts of 100, each received before the next is sent: Zenoh's
    // publishers drop under congestion, and 100 small messages fit its
    // queue however slowly the receiving side runs, so no loss is timing.
    let mut got = Vec::new();
    for block in 0..5 {
        for i in block * 100..(block + 1) * 100 {
            publisher.publish(&message(i)).unwrap();
        }
        let burst = collect(&mut subscriber, 100);
        assert_eq!(burst.len(), 100, "{} lost from burst {block}", a.name());
        got.extend(burst);
    }
    assert_eq!(got.len(), 500, "{} lost", a.name());
    for (i, e) in got.iter().enumerate() {
        assert_eq!(e.payload, message(i as u32));
        assert_eq!(e.key, key.as_str());
        assert!(e.received_ns > 0);
    }
}

fn owned_and_borrowed_payloads_arrive_alike<H: Harness>() {
    let (a, b) = H::pair();
    let key = unique_key("owned");
    let publisher = a.publisher(&key, "test").unwrap();
    let mut subscriber = b.subscriber(&key).unwrap();
    wait_until_connected(&publisher, &mut subscriber);
    for i in 0..100 {
        if i % 2 == 0 {
            publisher.publish_owned(message(i)).unwrap();
        } else {
            publisher.publish(&message(i)).unwrap();
        }
    }
    let got = collect(&mut subscriber, 100);
    let payloads: Vec<Vec<u8>> = got.into_iter().map(|e| e.payload).collect();
    let sent: Vec<Vec<u8>> = (0..100).map(message).collect();
    assert_eq!(payloads, sent, "{}", a.name());
}

fn subscriber_sees_only_its_own_key<H: Harness>() {
    let (a, b) = H::pair();
    let (mine, other) = (unique_key("mine"), unique_key("other"));
    let p_mine = a.publisher(&mine, "test").unwrap();
    let p_other = a.publisher(&other, "test").unwrap();
    let mut subscriber = b.subscriber(&mine).unwrap();
    wait_until_connected(&p_mine, &mut subscriber);
    p_other.publish(b"not for you").unwrap();
    p_mine.publish(b"for you").unwrap();
    let got = collect(&mut subscriber, 1);
    assert_eq!(got[0].payload, b"for you");
    assert!(subscriber
        .recv_timeout(Duration::from_millis(200))
        .unwrap()
        .is_none());
}

fn empty_subscriber_returns_none_without_blocking_and_after_timeout<H: Harness>() {
    let (_a, b) = H::pair();
    let mut subscriber = b.subscriber(&unique_key("empty")).unwrap();
    let t = Instant::now();
    assert!(subscriber.try_recv().unwrap().is_none());
    assert!(subscriber
        .recv_timeout(Duration::from_millis(100))
        .unwrap()
        .is_none());
    assert!(t.elapsed() >= Duration::from_millis(90));
}

fn every_subscriber_gets_every_message<H: Harness>() {
    let (a, b) = H::pair();
    let key = unique_key("fanout");
    let publisher = a.publisher(&key, "test").unwrap();
    let mut s1 = b.subscriber(&key).unwrap();
    let mut s2 = b.subscriber(&key).unwrap();
    wait_until_connected(&publisher, &mut s1);
    wait_until_connected(&publisher, &mut s2);
    // s1 also got s2's probes and fence: one more fence clears both.
    drain_through_fence(&publisher, &mut [&mut s1, &mut s2]);
    for i in 0..50 {
        publisher.publish(&message(i)).unwrap();
    }
    for s in [&mut s1, &mut s2] {
        let got: Vec<_> = collect(s, 50).into_iter().map(|e| e.payload).collect();
        assert_eq!(got, (0..50).map(message).collect::<Vec<_>>());
    }
}

fn carries_payloads_from_empty_to_eight_kib<H: Harness>() {
    let (a, b) = H::pair();
    let key = unique_key("sizes");
    let publisher = a.publisher(&key, "test").unwrap();
    let mut subscriber = b.subscriber(&key).unwrap();
    wait_until_connected(&publisher, &mut subscriber);
    let sizes = [1usize, 7, 31, 32, 33, 255, 1024, 4096, 8192];
    for &n in &sizes {
        let payload: Vec<u8> = (0..n).map(|i| (i * 31 % 251) as u8).collect();
        publisher.publish(&payload).unwrap();
    }
    let got = collect(&mut subscriber, sizes.len());
    let lens: Vec<usize> = got.iter().map(|e| e.payload.len()).collect();
    assert_eq!(lens, sizes);
}

macro_rules! conformance {
    ($module:ident, $harness:ty) => {
        mod $module {
            use super::*;
            #[test]
            fn delivers_every_message_in_order_with_identical_bytes() {
                super::delivers_every_message_in_order_with_identical_bytes::<$harness>();
            }
            #[test]
            fn owned_and_borrowed_payloads_arrive_alike() {
                super::owned_and_borrowed_payloads_arrive_alike::<$harness>();
            }
            #[test]
            fn subscriber_sees_only_its_own_key() {
                super::subscriber_sees_only_its_own_key::<$harness>();
            }
            #[test]
            fn empty_subscriber_returns_none_without_blocking_and_after_timeout() {
                super::empty_subscriber_returns_none_without_blocking_and_after_timeout::<$harness>(
                );
            }
            #[test]
            fn every_subscriber_gets_every_message() {
                super::every_subscriber_gets_every_message::<$harness>();
            }
            #[test]
            fn carries_payloads_from_empty_to_eight_kib() {
                super::carries_payloads_from_empty_to_eight_kib::<$harness>();
            }
        }
    };
}

conformance!(zenoh, Zenoh);
conformance!(iceoryx2, Iceoryx);
conformance!(iceoryx2_polling, IceoryxPolling);

#[test]
fn iceoryx2_refuses_wildcards_and_zenoh_accepts_them() {
    let iox = Iceoryx::pair().0;
    let wildcard = keys::raw_all("confwild").unwrap();
    assert!(!iox.supports_wildcards());
    assert!(iox.subscriber(&wildcard).is_err());
    let (z, _) = Zenoh::pair();
    assert!(z.supports_wildcards());
    assert!(z.subscriber(&wildcard).is_ok());
}

#[test]
fn iceoryx2_refuses_payloads_over_its_limit() {
    let iox = IceoryxTransport::open(ShmLimits {
        max_payload: 64,
        ..ShmLimits::default()
    })
    .unwrap();
    let publisher = iox.publisher(&unique_key("limit"), "test").unwrap();
    assert!(publisher.publish(&[0u8; 64]).is_ok());
    assert!(matches!(
        publisher.publish(&[0u8; 65]),
        Err(softmesh_transport::TransportError::TooLarge {
            len: 65,
            max: 64,
            ..
        })
    ));
}
