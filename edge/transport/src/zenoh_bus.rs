//! The Zenoh implementation of [`Transport`], [`crate::Discovery`] (in
//! `discovery`) and [`crate::Query`] (in `query`), and the Zenoh settings
//! every softmesh process shares.

use std::time::Duration;

use serde::{Deserialize, Serialize};
use softmesh_schema::codec::{self, MessageKind};
use softmesh_schema::KeyExpr;
use zenoh::handlers::{RingChannel, RingChannelHandler};
use zenoh::qos::CongestionControl;
use zenoh::sample::Sample;
use zenoh::Wait;
use zenoh_ext::{
    AdvancedPublisher, AdvancedPublisherBuilderExt, AdvancedSubscriber,
    AdvancedSubscriberBuilderExt, CacheConfig, MissDetectionConfig, RecoveryConfig,
};

use crate::{now_ns, Envelope, Publisher, Subscriber, Transport, TransportError};

mod discovery;
mod endpoint;
mod foreign;
mod query;

pub use discovery::{ZenohPresenceWatch, ZenohToken, PRESENCE_QUERY_TIMEOUT};
pub use endpoint::{check_endpoint, BadEndpoint};
pub use foreign::ForeignPublisher;
pub use query::ZenohQueryServer;

const NAME: &str = "zenoh";
/// Messages a subscriber buffers before the oldest are dropped.
pub const SUBSCRIBER_QUEUE: usize = 4096;

/// Zenoh role of a process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ZenohMode {
    /// Talks to other peers directly (and to routers it connects to).
    #[default]
    Peer,
    /// Talks only through the router it connects to.
    Client,
    /// Routes for others (what `zenohd` is).
    Router,
}

impl std::str::FromStr for ZenohMode {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "peer" => Ok(ZenohMode::Peer),
            "client" => Ok(ZenohMode::Client),
            "router" => Ok(ZenohMode::Router),
            other => Err(format!(
                "unknown zenoh mode {other:?}: use peer, client or router"
            )),
        }
    }
}

impl ZenohMode {
    /// The name Zenoh uses.
    pub fn as_str(self) -> &'static str {
        match self {
            ZenohMode::Peer => "peer",
            ZenohMode::Client => "client",
            ZenohMode::Router => "router",
        }
    }
}

/// The `[zenoh]` section of every softmesh config, passed through to Zenoh.
///
/// Defaults: peer mode, no endpoints, multicast scouting OFF. With scouting
/// off a process only meets the endpoints it is told about, which keeps
/// robots on a shared LAN from finding each other by accident; set
/// `multicast_scouting = true` for zero-configuration discovery.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZenohSettings {
    /// `peer` (default), `client` or `router`.
    #[serde(default)]
    pub mode: ZenohMode,
    /// Endpoints to connect to, e.g. `tcp/192.168.1.10:7447`.
    #[serde(default)]
    pub connect: Vec<String>,
    /// Endpoints to listen on, e.g. `tcp/0.0.0.0:7447`. Empty: Zenoh's
    /// default (a peer listens on an ephemeral port of every interface).
    #[serde(default)]
    pub listen: Vec<String>,
    /// UDP multicast scouting. Default false.
    #[serde(default)]
    pub multicast_scouting: bool,
    /// A Zenoh JSON5 config file for everything else; the keys above
    /// override it.
    #[serde(default)]
    pub config_file: Option<std::path::PathBuf>,
    /// Samples each publisher of raw samples or bus cycles keeps for the
    /// fusion processes that missed them (a router restarting, a link
    /// down), which ask for them again: unset, [`DEFAULT_PUBLISHER_CACHE`]
    /// (2 s of a 100 Hz stream); 0 keeps none (nothing is recovered).
    /// Fused and health publishers keep none. See
    /// [`ZenohSettings::publisher_cache_samples`].
    #[serde(default)]
    pub publisher_cache: Option<usize>,
    /// This node belongs to a secured site (README, "Security"): it refuses
    /// to start unless it is a TLS client of the router with its
    /// certificates, no listener and no scouting
    /// ([`ZenohSettings::check_secured`]). Default false.
    #[serde(default)]
    pub secured: bool,
    /// `[zenoh.tls]`: the site CA, this node's certificate and key (mutual
    /// TLS); with them Zenoh speaks TLS only. Default: none.
    #[serde(default)]
    pub tls: Option<crate::security::TlsFiles>,
}

/// Samples a publisher keeps for recovery unless `publisher_cache` says
/// otherwise: 2 s of a stream at a board's 100 Hz.
pub const DEFAULT_PUBLISHER_CACHE: usize = 200;
/// Most samples a publisher may be told to keep (a bound on its memory).
pub const MAX_PUBLISHER_CACHE: usize = 100_000;
/// How often a publisher with a cache tells its subscribers the last
/// sequence it published (only when it published since), so that one that
/// missed the last samples of a burst asks for them too.
pub const HEARTBEAT_PERIOD: Duration = Duration::from_millis(500);
/// How long a subscriber waits for a publisher's cache to answer before it
/// delivers what it holds without the missed samples (a publisher that is
/// gone answers at once: no cache matches). 1 s lost a 1 s outage's
/// samples once with the whole test suite loading the machine.
pub const RECOVERY_TIMEOUT: Duration = Duration::from_secs(3);

impl ZenohSettings {
    /// Peer settings that listen on `listen` (an ephemeral loopback port
    /// when empty) and connect to `connect`, with scouting off: what tests
    /// and the demo use.
    pub fn loopback(listen: Vec<String>, connect: Vec<String>) -> Self {
        let listen = if listen.is_empty() {
            vec!["tcp/127.0.0.1:0".to_owned()]
        } else {
            listen
        };
        Self {
            listen,
            connect,
            ..Self::default()
        }
    }

    /// Samples each publisher keeps for recovery (the `publisher_cache`
    /// setting or its default); an error above [`MAX_PUBLISHER_CACHE`].
    pub fn publisher_cache_samples(&self) -> Result<usize, TransportError> {
        match self.publisher_cache {
            None => Ok(DEFAULT_PUBLISHER_CACHE),
            Some(n) if n <= MAX_PUBLISHER_CACHE => Ok(n),
            Some(n) => Err(TransportError::Open {
                transport: NAME,
                detail: format!(
                    "publisher_cache = {n}: at most {MAX_PUBLISHER_CACHE} samples per publisher"
                ),
            }),
        }
    }

    /// The Zenoh config these settings describe.
    pub fn to_config(&self) -> Result<zenoh::Config, TransportError> {
        let open_err = |detail: String| TransportError::Open {
            transport: NAME,
            detail,
        };
        let mut config = match &self.config_file {
            Some(path) => zenoh::Config::from_file(path)
                .map_err(|e| open_err(format!("zenoh config file {}: {e}", path.display())))?,
            None => zenoh::Config::default(),
        };
        let mut entries = vec![
            ("mode", json(&self.mode.as_str())),
            ("scouting/multicast/enabled", json(&self.multicast_scouting)),
        ];
        // Empty lists keep Zenoh's defaults: a peer listens on an ephemeral
        // port of every interface, so peers that learn of each other through
        // gossip (from a router or another peer) connect directly — peers do
        // not forward for each other.
        if !self.connect.is_empty() {
            entries.push(("connect/endpoints", json(&self.connect)));
        }
        if !self.listen.is_empty() {
            entries.push(("listen/endpoints", json(&self.listen)));
        }
        if self.config_file.is_none() {
            entries.push(("connect/retry", RECONNECT_RETRY.to_owned()));
        }
        if let Some(tls) = &self.tls {
            let path = |p: &std::path::Path| json(&p.display().to_string());
            entries.extend([
                // TLS links only: a plain TCP or UDP endpoint is refused.
                ("transport/link/protocols", json(&["tls"])),
                ("transport/link/tls/root_ca_certificate", path(&tls.root_ca)),
                ("transport/link/tls/connect_certificate", path(&tls.cert)),
                ("transport/link/tls/connect_private_key", path(&tls.key)),
                ("transport/link/tls/listen_certificate", path(&tls.cert)),
                ("transport/link/tls/listen_private_key", path(&tls.key)),
                ("transport/link/tls/enable_mtls", json(&true)),
            ]);
        }
        for (key, value) in entries {
            config
                .insert_json5(key, &value)
                .map_err(|e| open_err(format!("zenoh setting {key} = {value}: {e}")))?;
        }
        Ok(config)
    }
}

/// How often a process tries its `connect` endpoints again while one is
/// unreachable (a router restarting, a host rebooting): from 100 ms,
/// doubling to at most every 500 ms, so a link is back within about half a
/// second of its peer (Zenoh's own default starts at 1 s and backs off to
/// 4 s, which made a 1 s router outage cost 2 s of fused output). Used
/// unless a `config_file` is given, whose `connect/retry` rules instead.
pub const RECONNECT_RETRY: &str =
    "{ period_init_ms: 100, period_max_ms: 500, period_increase_factor: 2.0 }";

/// A setting value as JSON for `insert_json5` (these types always serialise).
fn json(value: &impl Serialize) -> String {
    serde_json::to_string(value).unwrap_or_default()
}

/// A Zenoh session used as a [`Transport`], a [`crate::Discovery`] (over
/// liveliness tokens) and a [`crate::Query`] (over queryables and `get`).
/// Clones share the session.
#[derive(Clone)]
pub struct ZenohTransport {
    session: zenoh::Session,
    /// Samples each publisher keeps for recovery (0: plain publishers).
    publisher_cache: usize,
}

impl ZenohTransport {
    /// Opens a session with these settings.
    pub fn open(settings: &ZenohSettings) -> Result<Self, TransportError> {
        let config = settings.to_config()?;
        let publisher_cache = settings.publisher_cache_samples()?;
        let session = zenoh::open(config)
            .wait()
            .map_err(|e| TransportError::Open {
                transport: NAME,
                detail: e.to_string(),
            })?;
        Ok(Self {
            session,
            publisher_cache,
        })
    }

    /// Closes the session for every clone of this transport: its
    /// declarations are withdrawn and new ones fail.
    pub fn close(&self) -> Result<(), TransportError> {
        self.session
            .close()
            .wait()
            .map_err(|e| TransportError::Open {
                transport: NAME,
                detail: format!("closing the session: {e}"),
            })
    }

    /// This session's Zenoh id, for logs.
    pub fn id(&self) -> String {
        self.session.zid().to_string()
    }

    /// Waits up to `timeout` until a subscriber of another session matches
    /// `key` (a process has subscribed and its declaration has reached this
    /// one); this session's own subscribers do not count. Whether one did.
    pub fn wait_for_remote_subscriber(
        &self,
        key: &KeyExpr,
        timeout: Duration,
    ) -> Result<bool, TransportError> {
        let probe = self
            .session
            .declare_publisher(key.as_str().to_owned())
            .allowed_destination(zenoh::sample::Locality::Remote)
            .wait()
            .map_err(|e| declare_err("publisher", key, e))?;
        let deadline = std::time::Instant::now() + timeout;
        loop {
            let matching = probe
                .matching_status()
                .wait()
                .map_err(|e| declare_err("matching listener", key, e))?
                .matching();
            if matching {
                return Ok(true);
            }
            if std::time::Instant::now() >= deadline {
                return Ok(false);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Calls `deliver` with every message on `key` (wildcards allowed), on
    /// Zenoh's own receiving thread: no queue and no thread of the caller's
    /// in between, for a consumer that forwards into its own queue. It must
    /// not block. Delivery stops when the returned guard is dropped.
    pub fn subscribe_with(
        &self,
        key: &KeyExpr,
        deliver: impl Fn(Envelope) + Send + Sync + 'static,
    ) -> Result<ZenohCallbackSubscriber, TransportError> {
        let subscriber = self
            .session
            .declare_subscriber(key.as_str().to_owned())
            .advanced()
            .recovery(RecoveryConfig::default().heartbeat())
            .query_timeout(RECOVERY_TIMEOUT)
            .callback(move |sample| deliver(ZenohSubscriber::envelope(sample)))
            .wait()
            .map_err(|e| declare_err("subscriber", key, e))?;
        Ok(ZenohCallbackSubscriber {
            _subscriber: subscriber,
        })
    }
}

/// A callback subscription ([`ZenohTransport::subscribe_with`]); dropping
/// it undeclares the subscriber.
pub struct ZenohCallbackSubscriber {
    _subscriber: AdvancedSubscriber<()>,
}

/// Publishes on one key through Zenoh.
pub struct ZenohPublisher {
    key: String,
    publisher: KeyPublisher,
}

/// A plain Zenoh publisher, or one that keeps a cache of its last samples
/// and numbers them, so that subscribers detect what they missed and ask
/// the cache for it.
enum KeyPublisher {
    Plain(zenoh::pubsub::Publisher<'static>),
    Cached(AdvancedPublisher<'static>),
}

/// Receives through Zenoh into a bounded ring (oldest dropped when full).
pub struct ZenohSubscriber {
    key: String,
    subscriber: zenoh::pubsub::Subscriber<RingChannelHandler<Sample>>,
}

impl Transport for ZenohTransport {
    type Publisher = ZenohPublisher;
    type Subscriber = ZenohSubscriber;

    fn name(&self) -> &'static str {
        NAME
    }

    fn publisher(&self, key: &KeyExpr, encoding: &str) -> Result<ZenohPublisher, TransportError> {
        let builder = self
            .session
            .declare_publisher(key.as_str().to_owned())
            .encoding(encoding)
            .congestion_control(CongestionControl::Drop);
        let raw = codec::kind_of_encoding(encoding).is_some_and(MessageKind::carries_raw_samples);
        let publisher = if self.publisher_cache == 0 || !raw {
            builder.wait().map(KeyPublisher::Plain)
        } else {
            builder
                .cache(CacheConfig::default().max_samples(self.publisher_cache))
                .sample_miss_detection(
                    MissDetectionConfig::default().sporadic_heartbeat(HEARTBEAT_PERIOD),
                )
                .wait()
                .map(KeyPublisher::Cached)
        }
        .map_err(|e| declare_err("publisher", key, e))?;
        Ok(ZenohPublisher {
            key: key.as_str().to_owned(),
            publisher,
        })
    }

    fn subscriber(&self, key: &KeyExpr) -> Result<ZenohSubscriber, TransportError> {
        let subscriber = self
            .session
            .declare_subscriber(key.as_str().to_owned())
            .with(RingChannel::new(SUBSCRIBER_QUEUE))
            .wait()
            .map_err(|e| declare_err("subscriber", key, e))?;
        Ok(ZenohSubscriber {
            key: key.as_str().to_owned(),
            subscriber,
        })
    }

    fn supports_wildcards(&self) -> bool {
        true
    }
}

fn declare_err(role: &'static str, key: &KeyExpr, e: impl std::fmt::Display) -> TransportError {
    TransportError::Declare {
        transport: NAME,
        role,
        key: key.as_str().to_owned(),
        detail: e.to_string(),
    }
}

impl Publisher for ZenohPublisher {
    fn publish(&self, payload: &[u8]) -> Result<(), TransportError> {
        self.publish_owned(payload.to_vec())
    }

    /// The buffer becomes Zenoh's payload as it is (no copy).
    fn publish_owned(&self, payload: Vec<u8>) -> Result<(), TransportError> {
        match &self.publisher {
            KeyPublisher::Plain(publisher) => publisher.put(payload).wait(),
            KeyPublisher::Cached(publisher) => publisher.put(payload).wait(),
        }
        .map_err(|e| TransportError::Publish {
            transport: NAME,
            key: self.key.clone(),
            detail: e.to_string(),
        })
    }

    fn key(&self) -> &str {
        &self.key
    }
}

impl ZenohSubscriber {
    fn envelope(sample: Sample) -> Envelope {
        Envelope {
            key: sample.key_expr().as_str().to_owned(),
            payload: sample.payload().to_bytes().into_owned(),
            received_ns: now_ns(),
        }
    }

    fn receive_err(&self, e: impl std::fmt::Display) -> TransportError {
        TransportError::Receive {
            transport: NAME,
            key: self.key.clone(),
            detail: e.to_string(),
        }
    }
}

impl Subscriber for ZenohSubscriber {
    fn try_recv(&mut self) -> Result<Option<Envelope>, TransportError> {
        match self.subscriber.handler().try_recv() {
            Ok(sample) => Ok(sample.map(Self::envelope)),
            Err(e) => Err(self.receive_err(e)),
        }
    }

    fn recv_timeout(&mut self, timeout: Duration) -> Result<Option<Envelope>, TransportError> {
        match self.subscriber.handler().recv_timeout(timeout) {
            Ok(sample) => Ok(sample.map(Self::envelope)),
            Err(e) => Err(self.receive_err(e)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn retry_of(config: &zenoh::Config) -> serde_json::Value {
        let text = config
            .get_json("connect/retry")
            .expect("connect/retry is a key");
        serde_json::from_str(&text).expect("JSON")
    }

    #[test]
    fn connections_are_retried_from_100_ms_up_to_every_500_ms() {
        let config = ZenohSettings::loopback(vec![], vec![]).to_config().unwrap();
        let retry = retry_of(&config);
        assert_eq!(retry["period_init_ms"], 100, "{retry}");
        assert_eq!(retry["period_max_ms"], 500, "{retry}");
    }

    #[test]
    fn a_config_file_keeps_its_own_retry_settings() {
        let dir = std::env::temp_dir().join(format!("softmesh-retry-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("zenoh.json5");
        std::fs::write(
            &file,
            r#"{ connect: { retry: { period_init_ms: 2000, period_max_ms: 8000 } } }"#,
        )
        .unwrap();
        let settings = ZenohSettings {
            config_file: Some(file),
            ..ZenohSettings::default()
        };
        let retry = retry_of(&settings.to_config().unwrap());
        assert_eq!(retry["period_init_ms"], 2000, "{retry}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
