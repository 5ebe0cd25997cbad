//! The two transports of a [`MeshOutput`] fail apart: a key whose iceoryx2
//! publisher cannot be declared still goes out on Zenoh (and the other
//! way round), the failure is counted, and the declaration is retried
//! after a backoff rather than on every message.

use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use softmesh_schema::codec::{self, MessageKind};
use softmesh_schema::{keys, ActuatorSample, KeyExpr, SampleStatus, SourceId, Stamp};
use softmesh_transport::mesh::RetryPolicy;
use softmesh_transport::shm::{IceoryxTransport, ShmLimits};
use softmesh_transport::{Fanout, MeshError, MeshOutput, Subscriber, Transport};

mod support;
use support::zenoh_pair;

/// Far beyond what any step needs; only a hung test hits it.
const PATIENCE: Duration = Duration::from_secs(20);

fn unique_key(case: &str) -> KeyExpr {
    static NEXT: AtomicU32 = AtomicU32::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    keys::raw(format!("soft{}x{n}", std::process::id()), case, "a1").expect("valid key")
}

/// Services that take a single publisher, so a second one cannot be made.
fn one_publisher_limits() -> ShmLimits {
    let mut limits = ShmLimits::default();
    limits.streams.max_publishers = 1;
    limits
}

fn sample(sequence: u64) -> ActuatorSample {
    ActuatorSample {
        stamp: Stamp::new(SourceId::new("j1.a1").unwrap(), 1, sequence),
        pressure_pa: 20_000.0,
        range_m: 0.05,
        status: SampleStatus::VALID,
    }
}

/// Publishes samples until `subscriber` receives one; returns it.
fn publish_until_received(
    output: &mut MeshOutput,
    key: &KeyExpr,
    fanout: Fanout,
    subscriber: &mut impl Subscriber,
) -> ActuatorSample {
    let deadline = Instant::now() + PATIENCE;
    let mut sequence = 0;
    while Instant::now() < deadline {
        sequence += 1;
        let _ = output.publish(key, &sample(sequence), fanout);
        if let Some(envelope) = subscriber
            .recv_timeout(Duration::from_millis(20))
            .expect("recv")
        {
            return codec::decode(&envelope.payload).expect("a sample");
        }
    }
    panic!("nothing arrived on {}", key.as_str());
}

#[test]
fn zenoh_publishes_while_the_iceoryx2_publisher_cannot_be_declared_and_iceoryx2_joins_later() {
    let key = unique_key("noshm");
    // Another process's publisher holds the key's only publisher place.
    let squatter_side = IceoryxTransport::open(one_publisher_limits()).unwrap();
    let squatter = squatter_side.publisher(&key, "test").unwrap();
    let (zenoh, zenoh_far) = zenoh_pair();
    let shm = IceoryxTransport::open(one_publisher_limits()).unwrap();
    let mut shm_sub = IceoryxTransport::open(one_publisher_limits())
        .unwrap()
        .subscriber(&key)
        .unwrap();
    let mut zenoh_sub = zenoh_far.subscriber(&key).unwrap();
    let mut output = MeshOutput::new(
        softmesh_schema::Mesh::new("soft", None).unwrap(),
        Some(zenoh),
        Some(shm),
    )
    .with_retry(RetryPolicy {
        first: Duration::from_millis(50),
        max: Duration::from_millis(50),
    });

    assert!(
        !output.declare(&key, MessageKind::ActuatorSample, Fanout::BOTH),
        "the iceoryx2 publisher cannot be declared while the squatter holds its place"
    );
    assert_eq!(output.stats().shm_declare_failures, 1);
    // Zenoh carries the key meanwhile, and publish reports success.
    let got = publish_until_received(&mut output, &key, Fanout::BOTH, &mut zenoh_sub);
    assert!(got.stamp.sequence >= 1);
    assert!(output.publish(&key, &sample(0), Fanout::BOTH).is_ok());
    assert!(output.stats().shm_skipped >= 1);
    assert!(
        shm_sub.try_recv().unwrap().is_none(),
        "nothing came over iceoryx2"
    );

    // The place frees up: a later retry declares the publisher.
    drop(squatter);
    drop(squatter_side);
    publish_until_received(&mut output, &key, Fanout::BOTH, &mut shm_sub);
    assert!(output.stats().shm_declare_failures >= 1);
}

#[test]
fn a_failed_declaration_is_retried_after_its_backoff_not_on_every_message() {
    let key = unique_key("backoff");
    let squatter_side = IceoryxTransport::open(one_publisher_limits()).unwrap();
    let _squatter = squatter_side.publisher(&key, "test").unwrap();
    let shm = IceoryxTransport::open(one_publisher_limits()).unwrap();
    let mut output = MeshOutput::new(
        softmesh_schema::Mesh::new("soft", None).unwrap(),
        None,
        Some(shm),
    )
    .with_retry(RetryPolicy {
        first: Duration::from_secs(3600),
        max: Duration::from_secs(3600),
    });
    for sequence in 0..100 {
        let published = output.publish(&key, &sample(sequence), Fanout::BOTH);
        assert!(
            matches!(published, Err(MeshError::Unavailable { .. })),
            "with no transport able to take it, a message is reported unavailable: {published:?}"
        );
    }
    let stats = output.stats();
    assert_eq!(
        stats.shm_declare_failures, 1,
        "one attempt, then the backoff"
    );
    assert_eq!(stats.shm_skipped, 100);
}

#[test]
fn iceoryx2_publishes_while_the_zenoh_publisher_cannot_be_declared() {
    let key = unique_key("nozenoh");
    let (zenoh, _far) = zenoh_pair();
    zenoh.close().expect("session closes");
    let shm = IceoryxTransport::open(ShmLimits::default()).unwrap();
    let mut shm_sub = IceoryxTransport::open(ShmLimits::default())
        .unwrap()
        .subscriber(&key)
        .unwrap();
    let mut output = MeshOutput::new(
        softmesh_schema::Mesh::new("soft", None).unwrap(),
        Some(zenoh),
        Some(shm),
    );
    assert!(!output.declare(&key, MessageKind::ActuatorSample, Fanout::BOTH));
    assert_eq!(output.stats().zenoh_declare_failures, 1);
    let got = publish_until_received(&mut output, &key, Fanout::BOTH, &mut shm_sub);
    assert!(got.stamp.sequence >= 1);
    assert!(output.publish(&key, &sample(0), Fanout::BOTH).is_ok());
    assert!(output.stats().zenoh_skipped >= 1);
}

#[test]
fn a_key_declared_up_front_delivers_its_very_first_message() {
    let key = unique_key("upfront");
    let shm = IceoryxTransport::open(ShmLimits::default()).unwrap();
    let mut shm_sub = IceoryxTransport::open(ShmLimits::default())
        .unwrap()
        .subscriber(&key)
        .unwrap();
    let mut output = MeshOutput::new(
        softmesh_schema::Mesh::new("soft", None).unwrap(),
        None,
        Some(shm),
    );
    assert!(output.declare(&key, MessageKind::ActuatorSample, Fanout::BOTH));
    // The subscriber existed before the publisher, so the very first
    // message is delivered: no probe needed.
    output.publish(&key, &sample(1), Fanout::BOTH).unwrap();
    let envelope = shm_sub
        .recv_timeout(PATIENCE)
        .unwrap()
        .expect("the first message");
    let got: ActuatorSample = codec::decode(&envelope.payload).unwrap();
    assert_eq!(got.stamp.sequence, 1);
    assert_eq!(output.stats(), Default::default());
}
