//! `softmesh bench-relay`: the bare transport's middle hop. It subscribes
//! to the same raw keys the fusion process does and, for every sample of a
//! joint's last actuator, publishes the payload padded to a fused pose's
//! size on that joint's pose key ([`super::load::bare_echo`]): the same
//! two hops and payload sizes as the pipeline, with no softmesh work in
//! between.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::Duration;

use clap::Args;
use softmesh_schema::{keys, FusedKind};
use softmesh_transport::shm::{IceoryxTransport, ShmLimits, SubscriptionWaiter};
use softmesh_transport::{
    Publisher, Subscriber, Transport, ZenohMode, ZenohSettings, ZenohTransport,
};

use crate::watch::interrupt_flag;
use crate::ToolError;

/// `softmesh bench-relay` (started by `softmesh bench`).
#[derive(Debug, Args)]
pub struct RelayArgs {
    /// Site segment of the keys.
    #[arg(long)]
    pub site: String,
    /// Joints j1..jN, actuators a1..a4.
    #[arg(long)]
    pub joints: usize,
    /// zenoh or iceoryx2.
    #[arg(long)]
    pub transport: String,
    /// Size of every echoed payload [bytes] (a fused pose's).
    #[arg(long)]
    pub echo_bytes: usize,
    /// iceoryx2: one thread busy-polls every subscription (as the fusion
    /// loop with `ingest_wait = "spin"`) instead of one thread waiting for
    /// every subscription's events (as the fusion process's ingest).
    #[arg(long)]
    pub spin: bool,
    /// Zenoh mode: peer or client.
    #[arg(long, default_value = "peer")]
    pub zenoh_mode: ZenohMode,
    #[arg(long = "zenoh-listen")]
    pub zenoh_listen: Vec<String>,
    #[arg(long = "zenoh-connect")]
    pub zenoh_connect: Vec<String>,
}

/// The sensor whose samples are echoed: the last of a joint's set.
const LAST_ACTUATOR: &str = "a4";

fn key_err(e: softmesh_schema::SchemaError) -> ToolError {
    ToolError::Failed(e.to_string())
}

/// Runs the relay until Ctrl-C or until it is killed.
pub fn run(args: RelayArgs) -> Result<(), ToolError> {
    if args.spin && args.transport != "iceoryx2" {
        return Err(ToolError::Usage(format!(
            "--spin polls iceoryx2 subscriptions; --transport {} has none",
            args.transport
        )));
    }
    let stop = interrupt_flag();
    let zenoh = ZenohTransport::open(&ZenohSettings {
        mode: args.zenoh_mode,
        listen: args.zenoh_listen.clone(),
        connect: args.zenoh_connect.clone(),
        ..ZenohSettings::default()
    })?;
    let mut threads = Vec::new();
    // Event-driven iceoryx2: its thread runs until this is dropped.
    let mut waiter_kept = None;
    match args.transport.as_str() {
        "zenoh" => {
            let mut publishers = HashMap::new();
            for j in 1..=args.joints {
                let device = format!("j{j}");
                let key = keys::fused(&args.site, &device, FusedKind::Pose).map_err(key_err)?;
                publishers.insert(device, zenoh.publisher(&key, "bench")?);
            }
            let subscriber = zenoh.subscriber(&keys::raw_all(&args.site).map_err(key_err)?)?;
            let (stop, echo) = (stop.clone(), args.echo_bytes);
            threads.push(std::thread::spawn(move || {
                relay_loop(subscriber, &stop, &publishers, echo)
            }));
        }
        "iceoryx2" => {
            let shm = Arc::new(IceoryxTransport::open(ShmLimits::default())?);
            let mut subscribers = Vec::new();
            // Only samples of a joint's last actuator are echoed; the
            // others are received and dropped, as fusion receives every
            // sample.
            let mut publishers = HashMap::new();
            for j in 1..=args.joints {
                let device = format!("j{j}");
                for a in 1..=4 {
                    let input = keys::raw(&args.site, &device, format!("a{a}")).map_err(key_err)?;
                    subscribers.push(if args.spin {
                        shm.polling_subscriber(&input)?
                    } else {
                        shm.subscriber(&input)?
                    });
                }
                let out = keys::fused(&args.site, &device, FusedKind::Pose).map_err(key_err)?;
                publishers.insert(device, shm.publisher(&out, "bench")?);
            }
            let echo = args.echo_bytes;
            let mut buffer = Vec::with_capacity(echo);
            if args.spin {
                let stop = stop.clone();
                threads.push(std::thread::spawn(move || {
                    super::load::spin_until(&stop, &mut subscribers, |_, envelope| {
                        relay_one(&envelope, &publishers, echo, &mut buffer);
                    });
                }));
            } else {
                let mut waiter = SubscriptionWaiter::spawn("bench-relay", move |envelope| {
                    relay_one(&envelope, &publishers, echo, &mut buffer);
                    std::ops::ControlFlow::Continue(())
                })?;
                for subscriber in subscribers {
                    waiter.attach(subscriber)?;
                }
                waiter_kept = Some(waiter);
            }
        }
        other => {
            return Err(ToolError::Usage(format!(
                "--transport {other}: expected zenoh or iceoryx2"
            )))
        }
    }
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(100));
    }
    drop(waiter_kept);
    for thread in threads {
        let _ = thread.join();
    }
    Ok(())
}

/// Receives until `stop`; echoes samples of the last actuator of each
/// device through that device's publisher.
fn relay_loop<S: Subscriber, P: Publisher>(
    mut subscriber: S,
    stop: &std::sync::atomic::AtomicBool,
    publishers: &HashMap<String, P>,
    echo_bytes: usize,
) {
    let mut buffer = Vec::with_capacity(echo_bytes);
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        if let Ok(Some(envelope)) = subscriber.recv_timeout(Duration::from_millis(50)) {
            relay_one(&envelope, publishers, echo_bytes, &mut buffer);
        }
    }
}

/// Echoes `envelope` if it is a sample of a joint's last actuator.
fn relay_one<P: Publisher>(
    envelope: &softmesh_transport::Envelope,
    publishers: &HashMap<String, P>,
    echo_bytes: usize,
    buffer: &mut Vec<u8>,
) {
    // `.../raw/<device>/a4`: a string split, not the schema's key parser,
    // so the relay does no softmesh work.
    let device = envelope
        .key
        .strip_suffix(LAST_ACTUATOR)
        .and_then(|rest| rest.strip_suffix('/'))
        .and_then(|rest| rest.rsplit('/').next());
    if let Some(publisher) = device.and_then(|d| publishers.get(d)) {
        super::load::bare_echo(&envelope.payload, echo_bytes, buffer);
        let _ = publisher.publish(buffer);
    }
}
