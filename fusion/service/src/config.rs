//! The `softmesh-fusion` config file: process settings around the engine's.
//! `deploy/fusion.toml` documents every key.

use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::{Deserialize, Serialize};
use softmesh_fusion::calibration_file::{parse_calibration, CalibrationFileError};
use softmesh_fusion::classify::{ClassifyError, ShapeClassifier};
use softmesh_fusion::discovery::Extras;
use softmesh_fusion::engine_config::{EngineConfig, EngineConfigError, ResolvedEngineConfig};
use softmesh_fusion::model::ModelCalibration;
use softmesh_transport::ZenohSettings;

pub use crate::ros2_config::{RawRos2Config, Ros2Config, Ros2ConfigError};

/// Which transport raw samples come in on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum IngestTransport {
    /// iceoryx2 for devices whose agent runs on this host (its liveliness
    /// token names this host), Zenoh for the others. Default.
    #[default]
    Auto,
    /// Zenoh for every device.
    Zenoh,
    /// iceoryx2 for every device (agents must be on this host).
    Iceoryx2,
}

/// How the fusion loop waits for raw samples on shared memory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum IngestWait {
    /// A thread per iceoryx2 subscription sleeps until the publisher's
    /// event wakes it. Default: no CPU while idle.
    #[default]
    Event,
    /// The fusion loop itself polls every iceoryx2 subscription without
    /// sleeping: lowest latency (no wake-up per sample), one core busy.
    Spin,
}

impl std::str::FromStr for IngestTransport {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "auto" => Ok(IngestTransport::Auto),
            "zenoh" => Ok(IngestTransport::Zenoh),
            "iceoryx2" => Ok(IngestTransport::Iceoryx2),
            other => Err(format!(
                "unknown transport {other:?}: use auto, zenoh or iceoryx2"
            )),
        }
    }
}

/// The file as written.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawServiceConfig {
    /// Node name: health key and liveliness tokens. Default `fusion`.
    pub node: Option<String>,
    /// Calibration file (TOML), relative to this file. Default: built-in
    /// MODELS.md values.
    pub calibration_file: Option<PathBuf>,
    /// KNN shape-classifier model (from `softmesh classify train`),
    /// relative to this file. Default: none, and the grasp class is absent.
    pub classifier_file: Option<PathBuf>,
    /// Health period [ms]. Default 1000.
    pub health_period_ms: Option<u64>,
    /// Transport choice for raw samples. Default `auto`.
    pub ingest: Option<IngestTransport>,
    /// How shared-memory samples are waited for. Default `event`.
    pub ingest_wait: Option<IngestWait>,
    /// Payloads the ingest queue holds between the transports' receiving
    /// threads and the fusion loop (a burst, or a loop busy answering a
    /// query), one FIFO per key taken in turn. A Zenoh payload that finds
    /// it full is queued and the oldest payload of the key that has queued
    /// the most since its FIFO was last empty is dropped instead, so every stream keeps its newest samples and a
    /// flood drops its own; counted as `drop.ingest_full` and
    /// `ingest_full.<stream>` (and, by their sequence gap, in
    /// `lost.<stream>`). iceoryx2 samples wait in shared memory instead,
    /// and once queued are never dropped to make room for a Zenoh payload.
    /// Default [`DEFAULT_INGEST_QUEUE`]; 1 to [`MAX_INGEST_QUEUE`].
    pub ingest_queue: Option<usize>,
    /// Publish fused outputs on iceoryx2 too. Default true.
    pub publish_iceoryx2: Option<bool>,
    /// Zenoh settings (mode, endpoints, scouting).
    #[serde(default)]
    pub zenoh: ZenohSettings,
    /// The engine: devices, skew, staleness, lag, history.
    #[serde(default)]
    pub engine: EngineConfig,
    /// The fused state also as ROS 2 topics. Default off.
    #[serde(default)]
    pub ros2: RawRos2Config,
    /// Zero-config fusion: the devices the site's agents describe.
    #[serde(default)]
    pub discovery: RawDiscovery,
}

/// `[discovery]`: fusing the devices the agents describe
/// (`softmesh/<site>/device/<device>`). With no `[[engine.joints]]`,
/// `[[engine.grippers]]` or `[[engine.chains]]`, every described device is
/// fused; with a device list, only it unless `extras = "add"`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDiscovery {
    /// Described devices beyond a configured device list: `ignore`
    /// (default) or `add`.
    pub extras: Option<Extras>,
    /// A described device whose agent is gone is degraded (the engine's
    /// staleness rules), then dropped after this long [s]. Default
    /// [`DEFAULT_DROP_AFTER_S`]; 0.1 to 86400.
    pub drop_after_s: Option<f64>,
}

/// How long a vanished described device is kept by default [s].
pub const DEFAULT_DROP_AFTER_S: f64 = 10.0;

/// `[discovery]` resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct Discovery {
    /// Whether described devices are watched at all: no device list is
    /// configured, or `extras = "add"`.
    pub enabled: bool,
    pub extras: Extras,
    pub drop_after: Duration,
}

/// Everything resolved and loaded.
#[derive(Debug, Clone)]
pub struct ServiceConfig {
    pub node: String,
    pub health_period: Duration,
    pub ingest: IngestTransport,
    pub ingest_wait: IngestWait,
    /// Samples the ingest queue holds ([`RawServiceConfig::ingest_queue`]).
    pub ingest_queue: usize,
    pub publish_iceoryx2: bool,
    pub zenoh: ZenohSettings,
    pub engine: ResolvedEngineConfig,
    pub calibration: ModelCalibration,
    /// The text `calibration` was read from (`calibration_file`), served
    /// with it on `softmesh/<site>/calibration/<device>`.
    pub calibration_text: Option<String>,
    pub classifier: Option<ShapeClassifier>,
    /// ROS 2 topics (`[ros2]`), when enabled.
    pub ros2: Option<Ros2Config>,
    pub discovery: Discovery,
}

/// Why a config was refused.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    Syntax {
        path: PathBuf,
        source: toml::de::Error,
    },
    #[error("calibration {path}: {source}")]
    Calibration {
        path: PathBuf,
        source: CalibrationFileError,
    },
    #[error("classifier {path}: {source}")]
    Classifier {
        path: PathBuf,
        source: ClassifyError,
    },
    #[error("engine: {0}")]
    Engine(#[from] EngineConfigError),
    #[error("node name {0:?} is not a valid key segment (letters, digits, _ . -)")]
    Node(String),
    #[error("ingest_queue = {0}: give 1 to {MAX_INGEST_QUEUE} samples")]
    IngestQueue(usize),
    #[error("[discovery] drop_after_s = {0}: give 0.1 to 86400 s")]
    DropAfter(f64),
    #[error(transparent)]
    Unsecured(#[from] softmesh_transport::security::UnsecuredConfig),
    #[error(transparent)]
    Endpoint(#[from] softmesh_transport::zenoh_bus::BadEndpoint),
    #[error(transparent)]
    Ros2(#[from] Ros2ConfigError),
}

/// Samples the ingest queue holds by default: 18 s of a full bus's 36
/// boards at 100 Hz.
pub const DEFAULT_INGEST_QUEUE: usize = 64 * 1024;
/// The largest ingest queue a config may ask for.
pub const MAX_INGEST_QUEUE: usize = 1 << 20;

fn read(path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
        path: path.to_owned(),
        source,
    })
}

impl RawServiceConfig {
    /// Parses TOML text, rejecting unknown keys.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self, ConfigError> {
        toml::from_str(text).map_err(|source| ConfigError::Syntax {
            path: path.to_owned(),
            source,
        })
    }

    /// Reads and parses a file.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        Self::from_toml_str(&read(path)?, path)
    }

    /// Loads the referenced files (relative to `base`) and resolves.
    pub fn resolve(&self, base: &Path) -> Result<ServiceConfig, ConfigError> {
        let node = self.node.clone().unwrap_or_else(|| "fusion".to_owned());
        if softmesh_schema::keys::validate_segment("node", &node).is_err() {
            return Err(ConfigError::Node(node));
        }
        let ingest_queue = self.ingest_queue.unwrap_or(DEFAULT_INGEST_QUEUE);
        if !(1..=MAX_INGEST_QUEUE).contains(&ingest_queue) {
            return Err(ConfigError::IngestQueue(ingest_queue));
        }
        // `[zenoh.tls]` files are named relative to this file.
        let zenoh = self.zenoh.clone().relative_to(base);
        zenoh.check_endpoints()?;
        zenoh.check_secured_as(&softmesh_transport::security::NodeIdentity {
            role: softmesh_transport::security::Role::Fusion,
            node: node.clone(),
        })?;
        let (calibration, calibration_text) = match &self.calibration_file {
            Some(file) => {
                let path = base.join(file);
                let text = read(&path)?;
                let calibration = parse_calibration(&text)
                    .map_err(|source| ConfigError::Calibration { path, source })?;
                (calibration, Some(text))
            }
            None => (ModelCalibration::default(), None),
        };
        let classifier = match &self.classifier_file {
            Some(file) => {
                let path = base.join(file);
                Some(
                    ShapeClassifier::from_json(&read(&path)?)
                        .map_err(|source| ConfigError::Classifier { path, source })?,
                )
            }
            None => None,
        };
        let engine = self.engine.resolve(&calibration)?;
        let ros2 = self.ros2.resolve(&engine.mesh, &node)?;
        let discovery = self.discovery.resolve(&engine)?;
        Ok(ServiceConfig {
            discovery,
            node,
            health_period: Duration::from_millis(self.health_period_ms.unwrap_or(1000).max(1)),
            ingest: self.ingest.unwrap_or_default(),
            ingest_wait: self.ingest_wait.unwrap_or_default(),
            ingest_queue,
            publish_iceoryx2: self.publish_iceoryx2.unwrap_or(true),
            zenoh,
            engine,
            calibration,
            calibration_text,
            classifier,
            ros2,
        })
    }
}

impl RawDiscovery {
    /// Checks the drop time; discovery is on when `engine` lists no device
    /// or extras are added.
    pub fn resolve(&self, engine: &ResolvedEngineConfig) -> Result<Discovery, ConfigError> {
        let drop_after_s = self.drop_after_s.unwrap_or(DEFAULT_DROP_AFTER_S);
        if !(0.1..=86_400.0).contains(&drop_after_s) {
            return Err(ConfigError::DropAfter(drop_after_s));
        }
        let extras = self.extras.unwrap_or_default();
        let listed =
            !(engine.joints.is_empty() && engine.grippers.is_empty() && engine.chains.is_empty());
        Ok(Discovery {
            enabled: !listed || extras == Extras::Add,
            extras,
            drop_after: Duration::from_secs_f64(drop_after_s),
        })
    }
}
