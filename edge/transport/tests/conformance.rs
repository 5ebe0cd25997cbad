//! One conformance suite, run against every transport.
//!
//! Each case opens two endpoints (as two processes would), on keys unique to
//! the case, and checks one promise of a role: publish/subscribe
//! ([`Transport`]) against every implementation, discovery ([`Discovery`])
//! and query ([`Query`]) against those that implement them (Zenoh; iceoryx2
//! carries publish/subscribe only).

use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use softmesh_schema::keys;
use softmesh_schema::FusedKind;
use softmesh_transport::shm::{IceoryxTransport, ShmLimits};
use softmesh_transport::{
    Discovery, PresenceEvent, PresenceWatch, Publisher, Query, QueryReply, QueryRequest,
    QueryResult, Replies, Subscriber, Transport, ZenohTransport,
};

mod support;

/// Opens a connected (publisher side, subscriber side) pair.
trait Harness {
    type T: Transport;
    fn pair() -> (Self::T, Self::T);
}

/// Opens one endpoint linked to nothing (for transports that link).
trait LoneHarness: Harness {
    fn lone() -> Self::T;
}

struct Zenoh;
struct Iceoryx;

impl Harness for Zenoh {
    type T = ZenohTransport;
    fn pair() -> (ZenohTransport, ZenohTransport) {
        support::zenoh_pair()
    }
}

impl LoneHarness for Zenoh {
    fn lone() -> ZenohTransport {
        support::zenoh_lone()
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

/// A site no other test uses (per process id and counter).
fn unique_site() -> String {
    static NEXT: AtomicU32 = AtomicU32::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    format!("conf{}x{n}", std::process::id())
}

/// A key no other test uses.
fn unique_key(case: &str) -> softmesh_schema::KeyExpr {
    keys::raw(unique_site(), case, "s").expect("valid key")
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

// Discovery and query, for the transports that implement them.

/// A probe of what a watch saw: its events, in order.
#[derive(Clone, Default)]
struct EventLog(std::sync::Arc<std::sync::Mutex<Vec<PresenceEvent>>>);

impl EventLog {
    fn recorder(&self) -> impl Fn(&PresenceEvent) + Send + Sync + 'static {
        let log = self.0.clone();
        move |event| log.lock().unwrap().push(event.clone())
    }

    fn events(&self) -> Vec<PresenceEvent> {
        self.0.lock().unwrap().clone()
    }
}

/// Waits (10 s at most) until `watch` holds exactly `keys`.
fn wait_present(watch: &impl PresenceWatch, keys: &[&str]) {
    let deadline = Instant::now() + Duration::from_secs(10);
    while watch.present() != keys {
        assert!(
            Instant::now() < deadline,
            "presence never became {keys:?}: {:?}",
            watch.present()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn alive_key(site: &str, device: &str) -> softmesh_schema::KeyExpr {
    keys::alive(site, "host1", "edge", device).expect("valid key")
}

fn a_token_appears_and_vanishes_for_watchers_started_before_and_after<H: Harness>()
where
    H::T: Discovery,
{
    let (a, b) = H::pair();
    let site = unique_site();
    let key = alive_key(&site, "j1");
    let all = keys::alive_all(&site).unwrap();
    let (before_log, after_log) = (EventLog::default(), EventLog::default());
    let before = b.watch(&all, before_log.recorder()).unwrap();
    assert!(before.present().is_empty());
    let token = a.announce(&key).unwrap();
    wait_present(&before, &[key.as_str()]);
    let after = b.watch(&all, after_log.recorder()).unwrap();
    wait_present(&after, &[key.as_str()]);
    drop(token);
    wait_present(&before, &[]);
    wait_present(&after, &[]);
    let lifetime = vec![
        PresenceEvent::Appeared(key.as_str().to_owned()),
        PresenceEvent::Vanished(key.as_str().to_owned()),
    ];
    assert_eq!(before_log.events(), lifetime, "{}", a.name());
    assert_eq!(after_log.events(), lifetime, "{}", a.name());
}

fn a_watch_sees_only_tokens_under_its_key_expression<H: Harness>()
where
    H::T: Discovery,
{
    let (a, b) = H::pair();
    let (mine, other) = (unique_site(), unique_site());
    let keys_mine = [alive_key(&mine, "j1"), alive_key(&mine, "j2")];
    let key_other = alive_key(&other, "j1");
    let log = EventLog::default();
    let watch = b
        .watch(&keys::alive_all(&mine).unwrap(), log.recorder())
        .unwrap();
    let other_watch = b
        .watch(&keys::alive_all(&other).unwrap(), |_: &PresenceEvent| {})
        .unwrap();
    let _tokens: Vec<_> = keys_mine
        .iter()
        .chain([&key_other])
        .map(|k| a.announce(k).unwrap())
        .collect();
    // Sorted, whatever the order of announcing.
    wait_present(&watch, &[keys_mine[0].as_str(), keys_mine[1].as_str()]);
    // The other site's token has reached this side, and not the watch.
    wait_present(&other_watch, &[key_other.as_str()]);
    assert_eq!(
        watch.present(),
        [keys_mine[0].as_str(), keys_mine[1].as_str()]
    );
    assert!(log
        .events()
        .iter()
        .all(|e| matches!(e, PresenceEvent::Appeared(k) if k != key_other.as_str())));
}

fn a_token_of_a_closed_process_vanishes<H: Harness>()
where
    H::T: Discovery,
{
    let (a, b) = H::pair();
    let site = unique_site();
    let key = alive_key(&site, "j1");
    let watch = b
        .watch(&keys::alive_all(&site).unwrap(), |_: &PresenceEvent| {})
        .unwrap();
    let token = a.announce(&key).unwrap();
    wait_present(&watch, &[key.as_str()]);
    // The process goes (its transport closes) with the token not dropped.
    drop(a);
    wait_present(&watch, &[]);
    drop(token);
}

fn linked_endpoints_see_a_link_and_a_lone_one_none<H: LoneHarness>()
where
    H::T: Discovery,
{
    let (a, b) = H::pair();
    assert!(a.wait_for_link(Duration::from_secs(10)));
    assert!(b.wait_for_link(Duration::from_secs(10)));
    drop(b);
    let lone = H::lone();
    assert!(!lone.wait_for_link(Duration::from_millis(100)));
}

/// A server's view of the fused keys of a site: `j1/pose` and `j2/pose`.
fn pose_server(site: &str) -> impl Fn(&QueryRequest) -> QueryResult + Send + Sync + 'static {
    let keys: Vec<_> = ["j1", "j2"]
        .iter()
        .map(|d| keys::fused(site, d, FusedKind::Pose).unwrap())
        .collect();
    move |request: &QueryRequest| {
        if request.parameters.contains("fail") {
            return Err(format!("cannot answer {}", request.parameters));
        }
        Ok(keys
            .iter()
            .filter(|k| request.asks_for(k))
            .map(|k| QueryReply {
                key: k.as_str().to_owned(),
                payload: format!("{k}?{}", request.parameters).into_bytes(),
                encoding: "test/pose".to_owned(),
                age_ns: (!request.parameters.contains("ageless")).then_some(42),
            })
            .collect())
    }
}

/// Asks until a server answers (its declaration has reached `client`),
/// 10 s at most.
fn get_answered<T: Query>(client: &T, key: &softmesh_schema::KeyExpr, parameters: &str) -> Replies {
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let replies = client.get(key, parameters, Duration::from_secs(1)).unwrap();
        if !replies.answers.is_empty() || !replies.errors.is_empty() {
            return replies;
        }
        assert!(Instant::now() < deadline, "no server ever answered {key}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn a_served_key_answers_with_key_payload_encoding_and_age<H: Harness>()
where
    H::T: Query,
{
    let (a, b) = H::pair();
    let site = unique_site();
    let _server = a
        .serve(&keys::fused_all(&site).unwrap(), pose_server(&site))
        .unwrap();
    let key = keys::fused(&site, "j1", FusedKind::Pose).unwrap();
    let replies = get_answered(&b, &key, "");
    assert_eq!(
        replies,
        Replies {
            answers: vec![QueryReply {
                key: key.as_str().to_owned(),
                payload: format!("{key}?").into_bytes(),
                encoding: "test/pose".to_owned(),
                age_ns: Some(42),
            }],
            errors: vec![],
        },
        "{}",
        a.name()
    );
    let ageless = get_answered(&b, &key, "ageless=1");
    assert_eq!(ageless.answers[0].age_ns, None);
}

fn a_wildcard_query_gets_every_key_it_covers_and_the_parameters_arrive<H: Harness>()
where
    H::T: Query,
{
    let (a, b) = H::pair();
    let site = unique_site();
    let _server = a
        .serve(&keys::fused_all(&site).unwrap(), pose_server(&site))
        .unwrap();
    let parameters = "at=-0.5;format=json";
    let replies = get_answered(&b, &keys::fused_all(&site).unwrap(), parameters);
    let mut got: Vec<(String, String)> = replies
        .answers
        .iter()
        .map(|r| (r.key.clone(), String::from_utf8(r.payload.clone()).unwrap()))
        .collect();
    got.sort();
    let expected: Vec<(String, String)> = ["j1", "j2"]
        .iter()
        .map(|d| {
            let k = keys::fused(&site, d, FusedKind::Pose).unwrap();
            (k.as_str().to_owned(), format!("{k}?{parameters}"))
        })
        .collect();
    assert_eq!(got, expected, "{}", a.name());
    assert!(replies.errors.is_empty());
}

fn a_handler_error_reaches_the_asker_as_an_error_reply<H: Harness>()
where
    H::T: Query,
{
    let (a, b) = H::pair();
    let site = unique_site();
    let _server = a
        .serve(&keys::fused_all(&site).unwrap(), pose_server(&site))
        .unwrap();
    let key = keys::fused(&site, "j1", FusedKind::Pose).unwrap();
    let replies = get_answered(&b, &key, "fail=1");
    assert!(replies.answers.is_empty());
    assert_eq!(replies.errors, ["cannot answer fail=1"], "{}", a.name());
}

fn a_query_nobody_serves_times_out_with_no_replies<H: Harness>()
where
    H::T: Query,
{
    let (a, b) = H::pair();
    let site = unique_site();
    // A server elsewhere on the mesh, for another site, answers nothing here.
    let other = unique_site();
    let _server = a
        .serve(&keys::fused_all(&other).unwrap(), pose_server(&other))
        .unwrap();
    let key = keys::fused(&site, "j1", FusedKind::Pose).unwrap();
    let replies = b.get(&key, "", Duration::from_millis(200)).unwrap();
    assert_eq!(replies, Replies::default(), "{}", a.name());
}

fn a_dropped_server_stops_answering<H: Harness>()
where
    H::T: Query,
{
    let (a, b) = H::pair();
    let site = unique_site();
    let server = a
        .serve(&keys::fused_all(&site).unwrap(), pose_server(&site))
        .unwrap();
    let key = keys::fused(&site, "j1", FusedKind::Pose).unwrap();
    assert_eq!(get_answered(&b, &key, "").answers.len(), 1);
    drop(server);
    let deadline = Instant::now() + Duration::from_secs(10);
    while b.get(&key, "", Duration::from_millis(200)).unwrap() != Replies::default() {
        assert!(Instant::now() < deadline, "a dropped server still answers");
    }
}

macro_rules! conformance_discovery_and_query {
    ($module:ident, $harness:ty) => {
        mod $module {
            use super::*;
            #[test]
            fn a_token_appears_and_vanishes_for_watchers_started_before_and_after() {
                super::a_token_appears_and_vanishes_for_watchers_started_before_and_after::<
                    $harness,
                >();
            }
            #[test]
            fn a_watch_sees_only_tokens_under_its_key_expression() {
                super::a_watch_sees_only_tokens_under_its_key_expression::<$harness>();
            }
            #[test]
            fn a_token_of_a_closed_process_vanishes() {
                super::a_token_of_a_closed_process_vanishes::<$harness>();
            }
            #[test]
            fn linked_endpoints_see_a_link_and_a_lone_one_none() {
                super::linked_endpoints_see_a_link_and_a_lone_one_none::<$harness>();
            }
            #[test]
            fn a_served_key_answers_with_key_payload_encoding_and_age() {
                super::a_served_key_answers_with_key_payload_encoding_and_age::<$harness>();
            }
            #[test]
            fn a_wildcard_query_gets_every_key_it_covers_and_the_parameters_arrive() {
                super::a_wildcard_query_gets_every_key_it_covers_and_the_parameters_arrive::<
                    $harness,
                >();
            }
            #[test]
            fn a_handler_error_reaches_the_asker_as_an_error_reply() {
                super::a_handler_error_reaches_the_asker_as_an_error_reply::<$harness>();
            }
            #[test]
            fn a_query_nobody_serves_times_out_with_no_replies() {
                super::a_query_nobody_serves_times_out_with_no_replies::<$harness>();
            }
            #[test]
            fn a_dropped_server_stops_answering() {
                super::a_dropped_server_stops_answering::<$harness>();
            }
        }
    };
}

conformance_discovery_and_query!(zenoh_discovery_and_query, Zenoh);
