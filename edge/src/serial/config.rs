//! Configuration of one serial board: port, baud, reconnect policy, id and
//! column profile.
//!
//! ```toml
//! path = "/dev/ttyACM0"
//! baud = 115200                 # default
//! reconnect_interval_ms = 500   # default
//! # board_id = "gripper-board"  # default: "serial-" + the port's file name
//! # [profile] ...               # default: the two-finger gripper, see `profile`
//! ```

use std::time::Duration;

use serde::{Deserialize, Serialize};
use softmesh_schema::{SchemaError, SourceId};
use thiserror::Error;

use softmesh_codec::serial::profile::{BoardProfile, BoardProfileConfig, ProfileError};

/// Default baud rate of the finger board.
pub const DEFAULT_BAUD: u32 = 115_200;
/// Default wait between attempts to reopen a lost port [ms].
pub const DEFAULT_RECONNECT_INTERVAL_MS: u64 = 500;

/// A serial board as written in configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SerialConfig {
    /// Device path, e.g. `/dev/ttyACM0` or a pty slave.
    pub path: String,
    /// Baud rate.
    #[serde(default = "default_baud")]
    pub baud: u32,
    /// Wait between attempts to reopen a lost port [ms].
    #[serde(default = "default_reconnect_interval_ms")]
    pub reconnect_interval_ms: u64,
    /// Source id stamped on samples; derived from the path when absent.
    #[serde(default)]
    pub board_id: Option<String>,
    /// Which columns feed which finger.
    #[serde(default)]
    pub profile: BoardProfileConfig,
}

fn default_baud() -> u32 {
    DEFAULT_BAUD
}

fn default_reconnect_interval_ms() -> u64 {
    DEFAULT_RECONNECT_INTERVAL_MS
}

impl SerialConfig {
    /// The gripper board on `path` with every default.
    pub fn new(path: impl Into<String>) -> Self {
        Self {
            path: path.into(),
            baud: DEFAULT_BAUD,
            reconnect_interval_ms: DEFAULT_RECONNECT_INTERVAL_MS,
            board_id: None,
            profile: BoardProfileConfig::gripper(),
        }
    }
}

/// Why a serial configuration cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SerialConfigError {
    /// `path` is empty.
    #[error("serial port path is empty")]
    EmptyPath,
    /// `baud` is zero.
    #[error("baud rate must be > 0")]
    ZeroBaud,
    /// `reconnect_interval_ms` is zero (the source would spin).
    #[error("reconnect_interval_ms must be > 0")]
    ZeroReconnectInterval,
    /// `board_id` is not a valid source id.
    #[error("board_id: {0}")]
    BadBoardId(#[source] SchemaError),
    /// The column profile is invalid.
    #[error("profile: {0}")]
    Profile(#[from] ProfileError),
}

/// A validated serial configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct SerialSettings {
    /// Device path.
    pub path: String,
    /// Baud rate (> 0).
    pub baud: u32,
    /// Wait between attempts to reopen a lost port (> 0).
    pub reconnect_interval: Duration,
    /// Source id stamped on samples.
    pub source: SourceId,
    /// Validated column profile.
    pub profile: BoardProfile,
}

impl TryFrom<SerialConfig> for SerialSettings {
    type Error = SerialConfigError;

    fn try_from(config: SerialConfig) -> Result<Self, SerialConfigError> {
        if config.path.is_empty() {
            return Err(SerialConfigError::EmptyPath);
        }
        if config.baud == 0 {
            return Err(SerialConfigError::ZeroBaud);
        }
        if config.reconnect_interval_ms == 0 {
            return Err(SerialConfigError::ZeroReconnectInterval);
        }
        let source = match &config.board_id {
            Some(id) => SourceId::new(id).map_err(SerialConfigError::BadBoardId)?,
            None => source_id_for_path(&config.path),
        };
        Ok(Self {
            source,
            baud: config.baud,
            reconnect_interval: Duration::from_millis(config.reconnect_interval_ms),
            profile: BoardProfile::try_from(config.profile)?,
            path: config.path,
        })
    }
}

/// `serial-<file name>` with characters outside `[A-Za-z0-9_.-]` replaced
/// by `_`, e.g. `/dev/ttyACM0` → `serial-ttyACM0`.
pub fn source_id_for_path(path: &str) -> SourceId {
    const PREFIX: &str = "serial-";
    let name = path
        .rsplit('/')
        .find(|part| !part.is_empty())
        .unwrap_or("port");
    let sanitized: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '-') {
                c
            } else {
                '_'
            }
        })
        .take(SourceId::MAX_LEN - PREFIX.len())
        .collect();
    SourceId::new(&format!("{PREFIX}{sanitized}")).expect("sanitized id is valid")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimal_toml_gets_gripper_defaults() {
        let config: SerialConfig = toml::from_str(r#"path = "/dev/ttyACM0""#).unwrap();
        assert_eq!(config, SerialConfig::new("/dev/ttyACM0"));
        let settings = SerialSettings::try_from(config).unwrap();
        assert_eq!(settings.baud, 115_200);
        assert_eq!(settings.reconnect_interval, Duration::from_millis(500));
        assert_eq!(settings.source.as_str(), "serial-ttyACM0");
        assert_eq!(settings.profile, BoardProfile::gripper());
    }

    #[test]
    fn unknown_keys_and_bad_values_are_rejected() {
        assert!(toml::from_str::<SerialConfig>("path = \"/dev/x\"\nbaudrate = 9600").is_err());
        let mut config = SerialConfig::new("/dev/ttyUSB0");
        config.baud = 0;
        assert_eq!(
            SerialSettings::try_from(config.clone()),
            Err(SerialConfigError::ZeroBaud)
        );
        config.baud = 9600;
        config.reconnect_interval_ms = 0;
        assert_eq!(
            SerialSettings::try_from(config.clone()),
            Err(SerialConfigError::ZeroReconnectInterval)
        );
        config.reconnect_interval_ms = 10;
        config.board_id = Some("bad id".to_owned());
        assert!(matches!(
            SerialSettings::try_from(config),
            Err(SerialConfigError::BadBoardId(_))
        ));
        assert_eq!(
            SerialSettings::try_from(SerialConfig::new("")),
            Err(SerialConfigError::EmptyPath)
        );
    }

    #[test]
    fn configured_board_id_is_the_source_id() {
        let mut config = SerialConfig::new("/dev/ttyACM0");
        config.board_id = Some("gripper-board".to_owned());
        let settings = SerialSettings::try_from(config).unwrap();
        assert_eq!(settings.source.as_str(), "gripper-board");
    }

    #[test]
    fn source_id_for_path_sanitizes_the_file_name() {
        assert_eq!(source_id_for_path("/dev/pts/7").as_str(), "serial-7");
        assert_eq!(
            source_id_for_path("/tmp/my board/").as_str(),
            "serial-my_board"
        );
        assert_eq!(source_id_for_path("COM3").as_str(), "serial-COM3");
        assert_eq!(source_id_for_path(&"x".repeat(100)).as_str().len(), 64);
    }
}
