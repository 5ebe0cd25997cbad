//! The edge agent's config file: who it is, how it talks to the mesh and
//! which sources it runs. `deploy/examples/*.toml` document every key.

use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::Deserialize;
use softmesh_codec::can::decoder::CanDecoder;
use softmesh_codec::can::mapping::{CanMapping, MappingError, RawBoardMapping, RawCanMapping};
use softmesh_codec::source::SourceError;
use softmesh_schema::{keys, Mesh, SchemaError};
use softmesh_sim::scenario::{Scenario, ScenarioError};
use softmesh_sim::SimError;
use softmesh_transport::ZenohSettings;

use crate::agent::{AgentOptions, Batching, SourceSet};
use crate::can::live::LiveCan;
use crate::can::replay::{CandumpReplay, ReplayPace};
use crate::serial::config::{SerialConfig, SerialConfigError, SerialSettings};
use crate::serial::port::SerialBoard;
use crate::sim_source::{Pacing, SimSource};

/// The file as written: every key optional except the sources themselves.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawAgentConfig {
    /// Site segment of every key. Default `lab`.
    pub site: Option<String>,
    /// Domain of the mesh (like `ROS_DOMAIN_ID`): scopes every key and
    /// shared-memory service (`softmesh.<domain>/<site>/...`), so meshes
    /// with different domains on one host or network never exchange
    /// samples. Default: `$SOFTMESH_DOMAIN` when the agent's command line
    /// sets no `--domain`, else none (keys `softmesh/<site>/...`).
    pub domain: Option<String>,
    /// Node name (health key, liveliness tokens). Default `edge`.
    pub node: Option<String>,
    /// Host name announced to consumers. Default: this machine's.
    pub host: Option<String>,
    /// Health period [ms]. Default 1000.
    pub health_period_ms: Option<u64>,
    /// Publish raw samples on Zenoh. Default true.
    pub raw_on_zenoh: Option<bool>,
    /// Publish raw samples on iceoryx2 for co-located consumers. Default true.
    pub iceoryx2: Option<bool>,
    /// How joints' actuator samples are grouped into messages: `sample`
    /// (one per sensor, the default), `joint` (one ActuatorCycle per joint
    /// and bus cycle on `raw/<device>/cycle`) or `bus` (one BusCycle per
    /// bus cycle on `bus/<node>`); see [`crate::agent::Batching`].
    pub batching: Option<Batching>,
    /// Zenoh settings (mode, endpoints, scouting).
    #[serde(default)]
    pub zenoh: ZenohSettings,
    /// Live SocketCAN buses.
    #[serde(default)]
    pub can: Vec<RawCanBus>,
    /// Recorded candump logs to replay.
    #[serde(default)]
    pub candump: Vec<RawCandump>,
    /// Serial boards.
    #[serde(default)]
    pub serial: Vec<SerialConfig>,
    /// The simulated robot.
    #[serde(default)]
    pub sim: Option<RawSim>,
    /// `[[device]]`: what the agent says about a device's geometry and
    /// place in a chain (`parent = "j1"`), announced on
    /// `softmesh/<site>/device/<device>`; wins over the simulator's
    /// scenario. Default: none (see [`crate::describe`]).
    #[serde(default)]
    pub device: Vec<crate::describe::DeviceProfile>,
}

/// `[sim]`: the simulated robot.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSim {
    /// A built-in scenario: `demo` (two-joint manipulator + gripper),
    /// `joint` or `gripper`. Default `demo` unless `scenario_file` is given.
    pub preset: Option<String>,
    /// A scenario file (TOML, see `deploy/examples/scenario.toml`), relative
    /// to the config file.
    pub scenario_file: Option<PathBuf>,
    /// Overrides the scenario's seed (the robot's build spread, and by
    /// default its noise).
    pub seed: Option<u64>,
    /// Overrides the seed of this run's noise and jitter only.
    pub run_seed: Option<u64>,
    /// Overrides the scenario's duration [s].
    pub duration_s: Option<f64>,
    /// Run at wall-clock pace (default true) or as fast as possible.
    pub realtime: Option<bool>,
}

impl RawSim {
    /// A preset at real-time pace.
    pub fn preset(name: &str) -> Self {
        Self {
            preset: Some(name.to_owned()),
            ..Self::default()
        }
    }

    /// The scenario this section describes.
    pub fn scenario(&self, base: &Path) -> Result<Scenario, ConfigError> {
        let mut scenario = match (&self.scenario_file, &self.preset) {
            (Some(file), _) => Scenario::from_file(&base.join(file))?,
            (None, preset) => softmesh_sim::presets::preset(preset.as_deref().unwrap_or("demo"))?,
        };
        if let Some(seed) = self.seed {
            scenario.seed = seed;
        }
        if let Some(run_seed) = self.run_seed {
            scenario.run_seed = Some(run_seed);
        }
        if let Some(duration) = self.duration_s {
            scenario.duration_s = Some(duration);
        }
        Ok(scenario)
    }

    /// The robot, ready to run.
    pub fn robot(&self, base: &Path) -> Result<SimSource, ConfigError> {
        let pacing = if self.realtime.unwrap_or(true) {
            Pacing::RealTime
        } else {
            Pacing::AsFastAsPossible
        };
        Ok(SimSource::starting_now(self.scenario(base)?, pacing)?)
    }
}

/// `[[can]]`: one live bus and its boards.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCanBus {
    /// Interface name, e.g. `can0`.
    pub interface: String,
    /// `[[can.board]]`: node → (device, actuator) and calibration. Default:
    /// nodes 1–4 are j1 a1–a4, 5–8 are j2, and so on.
    #[serde(default)]
    pub board: Vec<RawBoardMapping>,
}

/// `[[candump]]`: one log to replay.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCandump {
    /// The log (candump -L / python-can format), relative to the config file.
    pub file: PathBuf,
    /// Pace: 1.0 = as recorded, 10 = ten times faster, 0 = as fast as possible. Default 1.
    pub speed: Option<f64>,
    /// `[[candump.board]]`, as for `[[can]]`.
    #[serde(default)]
    pub board: Vec<RawBoardMapping>,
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
    #[error("{what} {value:?} is not a valid key segment (letters, digits, _ . -, at most 64)")]
    Name { what: &'static str, value: String },
    #[error("CAN board mapping: {0}")]
    Mapping(#[from] MappingError),
    #[error("serial board: {0}")]
    Serial(#[from] SerialConfigError),
    #[error("sim scenario: {0}")]
    Scenario(#[from] ScenarioError),
    #[error("sim: {0}")]
    Sim(#[from] SimError),
    #[error("candump speed must be 0 (as fast as possible) or positive, got {0}")]
    Speed(f64),
    #[error("the config names no source: add [[can]], [[candump]], [[serial]] or [sim], or pass --replay-candump / --sim")]
    NoSource,
    #[error(transparent)]
    Source(#[from] SourceError),
    #[error(transparent)]
    Unsecured(#[from] softmesh_transport::security::UnsecuredConfig),
    #[error(transparent)]
    Endpoint(#[from] softmesh_transport::zenoh_bus::BadEndpoint),
}

impl RawAgentConfig {
    /// Parses TOML text, rejecting unknown keys.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self, ConfigError> {
        toml::from_str(text).map_err(|source| ConfigError::Syntax {
            path: path.to_owned(),
            source,
        })
    }

    /// Reads and parses a file.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.to_owned(),
            source,
        })?;
        Self::from_toml_str(&text, path)
    }

    /// Identity and transport options.
    pub fn options(&self) -> Result<AgentOptions, ConfigError> {
        let node = self.node.clone().unwrap_or_else(|| "edge".to_owned());
        let mut options = AgentOptions::new(&node);
        let site = self.site.as_deref().unwrap_or(keys::DEFAULT_SITE);
        if let Some(host) = &self.host {
            options.host = host.clone();
        }
        options.mesh = Mesh::new(site, self.domain.as_deref()).map_err(|e| match e {
            SchemaError::InvalidKeySegment { role, value, .. } => {
                ConfigError::Name { what: role, value }
            }
            other => ConfigError::Name {
                what: "site",
                value: other.to_string(),
            },
        })?;
        for (what, value) in [("node", &options.node), ("host", &options.host)] {
            if keys::validate_segment(what, value).is_err() {
                return Err(ConfigError::Name {
                    what,
                    value: value.clone(),
                });
            }
        }
        options.health_period = Duration::from_millis(self.health_period_ms.unwrap_or(1000).max(1));
        options.raw_on_zenoh = self.raw_on_zenoh.unwrap_or(true);
        options.iceoryx2 = self.iceoryx2.unwrap_or(true);
        options.batching = self.batching.unwrap_or_default();
        options.device_tables = self.device.clone();
        let identity = softmesh_transport::security::NodeIdentity {
            role: softmesh_transport::security::Role::Edge,
            node: options.node.clone(),
        };
        self.zenoh.check_endpoints()?;
        self.zenoh.check_secured_as(&identity)?;
        options.zenoh = Some(self.zenoh.clone());
        Ok(options)
    }

    /// Opens every configured source; `base` resolves relative file names.
    pub fn sources(&self, base: &Path) -> Result<SourceSet, ConfigError> {
        let mut set = SourceSet::default();
        for source in self.plan(base)? {
            match source {
                PlannedSource::LiveCan { interface, decoder } => {
                    set.add(LiveCan::open(&interface, decoder)?)
                }
                PlannedSource::Candump {
                    path,
                    decoder,
                    pace,
                } => set.add(CandumpReplay::open(&path, decoder, pace)?),
                PlannedSource::Serial(settings) => set.add(SerialBoard::new(settings)),
                PlannedSource::Sim(robot) => set.add_sim(*robot),
            }
        }
        Ok(set)
    }

    /// Every source the config describes, validated (mappings, paces,
    /// serial profiles, the simulator's scenario) but not opened: no bus,
    /// port or log is touched. What `--check-config` checks, and what
    /// [`RawAgentConfig::sources`] opens.
    pub fn plan(&self, base: &Path) -> Result<Vec<PlannedSource>, ConfigError> {
        let mut plan = Vec::new();
        for bus in &self.can {
            plan.push(PlannedSource::LiveCan {
                interface: bus.interface.clone(),
                decoder: CanDecoder::new(bus.interface.clone(), mapping(&bus.board)?),
            });
        }
        for log in &self.candump {
            let path = base.join(&log.file);
            plan.push(PlannedSource::Candump {
                decoder: CanDecoder::new(path.display().to_string(), mapping(&log.board)?),
                pace: pace(log.speed.unwrap_or(1.0))?,
                path,
            });
        }
        for board in &self.serial {
            plan.push(PlannedSource::Serial(SerialSettings::try_from(
                board.clone(),
            )?));
        }
        if let Some(sim) = &self.sim {
            plan.push(PlannedSource::Sim(Box::new(sim.robot(base)?)));
        }
        if plan.is_empty() {
            return Err(ConfigError::NoSource);
        }
        Ok(plan)
    }
}

/// One source of a config, validated, not yet opened.
pub enum PlannedSource {
    LiveCan {
        interface: String,
        decoder: CanDecoder,
    },
    Candump {
        path: PathBuf,
        decoder: CanDecoder,
        pace: ReplayPace,
    },
    Serial(SerialSettings),
    Sim(Box<SimSource>),
}

impl PlannedSource {
    /// One line for `--check-config`: what the source is and what it feeds.
    pub fn describe(&self) -> String {
        let streams = |decoder: &CanDecoder| {
            decoder
                .streams()
                .iter()
                .map(|(d, s)| format!("{d}/{s}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        match self {
            PlannedSource::LiveCan { interface, decoder } => {
                format!("live CAN {interface}: {}", streams(decoder))
            }
            PlannedSource::Candump {
                path,
                decoder,
                pace,
            } => {
                format!(
                    "candump replay {} ({pace:?}): {}",
                    path.display(),
                    streams(decoder)
                )
            }
            PlannedSource::Serial(settings) => {
                let device = settings.profile.device();
                let fingers: Vec<String> = settings
                    .profile
                    .fingers()
                    .iter()
                    .map(|f| format!("{device}/{}", f.sensor))
                    .collect();
                format!("serial {}: {}", settings.path, fingers.join(" "))
            }
            PlannedSource::Sim(robot) => {
                use softmesh_codec::source::Source;
                let info = robot.info();
                let streams: Vec<String> =
                    info.streams().map(|(d, s)| format!("{d}/{s}")).collect();
                format!("{}: {}", info.name, streams.join(" "))
            }
        }
    }
}

/// A validated mapping, or the default one when `boards` is empty.
pub fn mapping(boards: &[RawBoardMapping]) -> Result<CanMapping, ConfigError> {
    if boards.is_empty() {
        return Ok(default_mapping()?);
    }
    Ok(CanMapping::try_from(RawCanMapping {
        board: boards.to_vec(),
    })?)
}

/// Nodes 1–4 → j1 a1–a4, 5–8 → j2 a1–a4, … up to 36 nodes (nine joints).
pub fn default_mapping() -> Result<CanMapping, MappingError> {
    let mut boards = Vec::new();
    for joint in 0..9u8 {
        let nodes: Vec<u8> = (1..=4).map(|a| joint * 4 + a).collect();
        boards.extend(
            CanMapping::joint(&format!("j{}", joint + 1), &nodes)?
                .boards()
                .cloned(),
        );
    }
    CanMapping::new(boards)
}

/// Replay pace from a speed (0 = as fast as possible).
pub fn pace(speed: f64) -> Result<ReplayPace, ConfigError> {
    if speed == 0.0 {
        Ok(ReplayPace::AsFastAsPossible)
    } else if speed.is_finite() && speed > 0.0 {
        Ok(ReplayPace::Recorded { speed })
    } else {
        Err(ConfigError::Speed(speed))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options(text: &str) -> AgentOptions {
        RawAgentConfig::from_toml_str(text, Path::new("x.toml"))
            .unwrap()
            .options()
            .unwrap()
    }

    #[test]
    fn batching_defaults_to_sample_and_is_one_of_three_words() {
        assert_eq!(options("").batching, Batching::Sample);
        for (text, want) in [
            ("sample", Batching::Sample),
            ("joint", Batching::Joint),
            ("bus", Batching::Bus),
        ] {
            assert_eq!(options(&format!("batching = \"{text}\"\n")).batching, want);
        }
        for bad in [
            "batching = \"cycle\"\n",
            "batching = true\n",
            "batch_bus = true\n",
        ] {
            assert!(
                RawAgentConfig::from_toml_str(bad, Path::new("x.toml")).is_err(),
                "{bad}"
            );
        }
    }

    #[test]
    fn the_examples_document_the_domain_and_its_line_sets_the_mesh_domain() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/examples");
        let commented = "# domain = \"7\"";
        for name in ["joint-can.toml", "gripper-serial.toml", "sim.toml"] {
            let path = dir.join(name);
            let text = std::fs::read_to_string(&path).unwrap();
            assert!(text.contains(commented), "{name} documents `domain`");
            let plain = RawAgentConfig::from_toml_str(&text, &path).unwrap();
            assert_eq!(plain.options().unwrap().mesh.domain(), None, "{name}");
            let text = text.replace(commented, "domain = \"7\"");
            let scoped = RawAgentConfig::from_toml_str(&text, &path).unwrap();
            assert_eq!(
                scoped.options().unwrap().mesh,
                Mesh::new("lab", Some("7")).unwrap(),
                "{name}"
            );
        }
    }

    #[test]
    fn the_sim_example_documents_a_device_table_that_parses() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/examples/sim.toml");
        let text = std::fs::read_to_string(&path).unwrap();
        let start = text
            .find("# [[device]]")
            .expect("sim.toml documents [[device]]");
        let uncommented: String = text[..start].to_owned()
            + &text[start..]
                .lines()
                .map(|l| l.strip_prefix("# ").unwrap_or(l))
                .collect::<Vec<_>>()
                .join("\n");
        let raw = RawAgentConfig::from_toml_str(&uncommented, &path).unwrap();
        let table = &raw.options().unwrap().device_tables[0];
        assert_eq!(
            (table.device.as_str(), table.parent.as_deref()),
            ("j3", Some("j2"))
        );
        assert_eq!(table.plate_offset_mm, Some(10.0));
    }

    #[test]
    fn the_examples_document_batching_with_its_defaults() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/examples");
        for name in ["joint-can.toml", "sim.toml"] {
            let raw = RawAgentConfig::from_file(&dir.join(name)).unwrap();
            assert_eq!(raw.batching, Some(Batching::Sample), "{name}");
        }
    }
}
