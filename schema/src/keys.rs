//! Key expressions: the only place softmesh key strings are formatted or
//! parsed.
//!
//! Layout (every `<segment>` is 1..=64 bytes of `[A-Za-z0-9_.-]`, so it can
//! never contain `/`, `*`, `$`, `?` or `#`):
//!
//! | key                                      | payload                         |
//! |------------------------------------------|---------------------------------|
//! | `softmesh/<site>/raw/<device>/<sensor>`  | raw samples                     |
//! | `softmesh/<site>/fused/<device>/<kind>`  | fused outputs, see [`FusedKind`] |
//! | `softmesh/<site>/health/<node>`          | [`crate::Health`]               |
//! | `softmesh/<site>/truth/<device>/<what>`  | ground truth from test rigs     |

use std::fmt;
use std::str::FromStr;

use crate::codec::MessageKind;
use crate::error::SchemaError;
use crate::ids::check_name;

/// First segment of every softmesh key.
pub const ROOT: &str = "softmesh";
/// Site used when none is configured.
pub const DEFAULT_SITE: &str = "lab";
/// Longest segment, in bytes.
pub const MAX_SEGMENT_LEN: usize = 64;

const RAW: &str = "raw";
const FUSED: &str = "fused";
const HEALTH: &str = "health";
const TRUTH: &str = "truth";
const ALIVE: &str = "alive";

/// Checks one key segment; `role` names it in the error (`"site"`, ...).
pub fn validate_segment(role: &'static str, value: &str) -> Result<(), SchemaError> {
    check_name(value, MAX_SEGMENT_LEN).map_err(|reason| SchemaError::InvalidKeySegment {
        role,
        value: value.to_owned(),
        reason,
    })
}

/// A validated site name (the deployment, e.g. `lab`).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Site(String);

impl Site {
    /// Validates and wraps `name`.
    pub fn new(name: &str) -> Result<Self, SchemaError> {
        validate_segment("site", name)?;
        Ok(Self(name.to_owned()))
    }

    /// The site name.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl Default for Site {
    /// [`DEFAULT_SITE`].
    fn default() -> Self {
        Self(DEFAULT_SITE.to_owned())
    }
}

impl FromStr for Site {
    type Err = SchemaError;

    fn from_str(s: &str) -> Result<Self, SchemaError> {
        Self::new(s)
    }
}

impl AsRef<str> for Site {
    fn as_ref(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for Site {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// The fused output published under `softmesh/<site>/fused/<device>/<kind>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum FusedKind {
    /// [`crate::JointPose`].
    Pose,
    /// [`crate::JointWrench`].
    Wrench,
    /// [`crate::FingerShape`].
    Shape,
    /// [`crate::ContactState`].
    Contact,
    /// [`crate::GraspState`].
    Grasp,
    /// [`crate::ChainPose`].
    Chain,
}

impl FusedKind {
    /// Every kind.
    pub const ALL: [Self; 6] = [
        Self::Pose,
        Self::Wrench,
        Self::Shape,
        Self::Contact,
        Self::Grasp,
        Self::Chain,
    ];

    /// The key segment.
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::Pose => "pose",
            Self::Wrench => "wrench",
            Self::Shape => "shape",
            Self::Contact => "contact",
            Self::Grasp => "grasp",
            Self::Chain => "chain",
        }
    }

    /// The message type published under this kind.
    pub const fn message_kind(self) -> MessageKind {
        match self {
            Self::Pose => MessageKind::JointPose,
            Self::Wrench => MessageKind::JointWrench,
            Self::Shape => MessageKind::FingerShape,
            Self::Contact => MessageKind::ContactState,
            Self::Grasp => MessageKind::GraspState,
            Self::Chain => MessageKind::ChainPose,
        }
    }
}

impl FromStr for FusedKind {
    type Err = SchemaError;

    fn from_str(s: &str) -> Result<Self, SchemaError> {
        Self::ALL
            .into_iter()
            .find(|k| k.as_str() == s)
            .ok_or_else(|| SchemaError::UnknownFusedKind(s.to_owned()))
    }
}

impl fmt::Display for FusedKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A softmesh key expression (concrete key or wildcard subscription).
/// Only the builders in this module create one.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct KeyExpr(String);

impl KeyExpr {
    /// The key expression text.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// Unwraps into the inner string.
    pub fn into_string(self) -> String {
        self.0
    }

    /// A key expression typed by a person (`softmesh watch 'softmesh/lab/fused/**'`):
    /// segments are valid key segments or the wildcards `*` and `**`.
    pub fn from_user(text: &str) -> Result<Self, SchemaError> {
        let invalid = |reason: &'static str| SchemaError::InvalidKey {
            key: text.to_owned(),
            reason,
        };
        if text.is_empty() {
            return Err(invalid("empty key expression"));
        }
        for segment in text.split('/') {
            if segment != "*" && segment != "**" {
                validate_segment("segment", segment)?;
            }
        }
        if text.len() > 1024 {
            return Err(invalid("longer than 1024 characters"));
        }
        Ok(Self(text.to_owned()))
    }

    /// `true` for the wildcard subscriptions (`*` or `**` segments).
    pub fn is_wildcard(&self) -> bool {
        self.0.contains('*')
    }

    /// Parses a concrete softmesh key (wildcards are rejected).
    pub fn parse(key: &str) -> Result<ParsedKey, SchemaError> {
        let invalid = |reason| SchemaError::InvalidKey {
            key: key.to_owned(),
            reason,
        };
        let parts: Vec<&str> = key.split('/').collect();
        let (root, site, category, rest) = match parts.as_slice() {
            [root, site, category, rest @ ..] => (*root, *site, *category, rest),
            _ => return Err(invalid("too few segments")),
        };
        if root != ROOT {
            return Err(invalid("does not start with `softmesh/`"));
        }
        validate_segment("site", site)?;
        let site = site.to_owned();
        match (category, rest) {
            (RAW, [device, sensor]) => {
                validate_segment("device", device)?;
                validate_segment("sensor", sensor)?;
                Ok(ParsedKey::Raw {
                    site,
                    device: (*device).to_owned(),
                    sensor: (*sensor).to_owned(),
                })
            }
            (FUSED, [device, kind]) => {
                validate_segment("device", device)?;
                Ok(ParsedKey::Fused {
                    site,
                    device: (*device).to_owned(),
                    kind: kind.parse()?,
                })
            }
            (HEALTH, [node]) => {
                validate_segment("node", node)?;
                Ok(ParsedKey::Health {
                    site,
                    node: (*node).to_owned(),
                })
            }
            (TRUTH, [device, what]) => {
                validate_segment("device", device)?;
                validate_segment("what", what)?;
                Ok(ParsedKey::Truth {
                    site,
                    device: (*device).to_owned(),
                    what: (*what).to_owned(),
                })
            }
            (RAW | FUSED | TRUTH, _) => {
                Err(invalid("expected exactly two segments after the category"))
            }
            (HEALTH, _) => Err(invalid("expected exactly one segment after `health`")),
            _ => Err(invalid(
                "unknown category (expected raw, fused, health or truth)",
            )),
        }
    }
}

impl AsRef<str> for KeyExpr {
    fn as_ref(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for KeyExpr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl From<KeyExpr> for String {
    fn from(key: KeyExpr) -> String {
        key.0
    }
}

/// A concrete key taken apart by [`KeyExpr::parse`].
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum ParsedKey {
    /// `softmesh/<site>/raw/<device>/<sensor>`.
    Raw {
        /// Site segment.
        site: String,
        /// Device segment.
        device: String,
        /// Sensor segment.
        sensor: String,
    },
    /// `softmesh/<site>/fused/<device>/<kind>`.
    Fused {
        /// Site segment.
        site: String,
        /// Device segment.
        device: String,
        /// Output kind.
        kind: FusedKind,
    },
    /// `softmesh/<site>/health/<node>`.
    Health {
        /// Site segment.
        site: String,
        /// Node segment.
        node: String,
    },
    /// `softmesh/<site>/truth/<device>/<what>`.
    Truth {
        /// Site segment.
        site: String,
        /// Device segment.
        device: String,
        /// Quantity segment.
        what: String,
    },
}

impl ParsedKey {
    /// The site segment.
    pub fn site(&self) -> &str {
        match self {
            Self::Raw { site, .. }
            | Self::Fused { site, .. }
            | Self::Health { site, .. }
            | Self::Truth { site, .. } => site,
        }
    }

    /// Builds the key again (inverse of [`KeyExpr::parse`]).
    pub fn key_expr(&self) -> Result<KeyExpr, SchemaError> {
        match self {
            Self::Raw {
                site,
                device,
                sensor,
            } => raw(site, device, sensor),
            Self::Fused { site, device, kind } => fused(site, device, *kind),
            Self::Health { site, node } => health(site, node),
            Self::Truth { site, device, what } => truth(site, device, what),
        }
    }
}

fn site_prefix(site: &str, category: &str) -> Result<String, SchemaError> {
    validate_segment("site", site)?;
    Ok(format!("{ROOT}/{site}/{category}"))
}

/// `softmesh/<site>/raw/<device>/<sensor>`.
pub fn raw(
    site: impl AsRef<str>,
    device: impl AsRef<str>,
    sensor: impl AsRef<str>,
) -> Result<KeyExpr, SchemaError> {
    let (device, sensor) = (device.as_ref(), sensor.as_ref());
    let prefix = site_prefix(site.as_ref(), RAW)?;
    validate_segment("device", device)?;
    validate_segment("sensor", sensor)?;
    Ok(KeyExpr(format!("{prefix}/{device}/{sensor}")))
}

/// `softmesh/<site>/fused/<device>/<kind>`.
pub fn fused(
    site: impl AsRef<str>,
    device: impl AsRef<str>,
    kind: FusedKind,
) -> Result<KeyExpr, SchemaError> {
    let device = device.as_ref();
    let prefix = site_prefix(site.as_ref(), FUSED)?;
    validate_segment("device", device)?;
    Ok(KeyExpr(format!("{prefix}/{device}/{}", kind.as_str())))
}

/// `softmesh/<site>/health/<node>`.
pub fn health(site: impl AsRef<str>, node: impl AsRef<str>) -> Result<KeyExpr, SchemaError> {
    let node = node.as_ref();
    let prefix = site_prefix(site.as_ref(), HEALTH)?;
    validate_segment("node", node)?;
    Ok(KeyExpr(format!("{prefix}/{node}")))
}

/// `softmesh/<site>/truth/<device>/<what>`.
pub fn truth(
    site: impl AsRef<str>,
    device: impl AsRef<str>,
    what: impl AsRef<str>,
) -> Result<KeyExpr, SchemaError> {
    let (device, what) = (device.as_ref(), what.as_ref());
    let prefix = site_prefix(site.as_ref(), TRUTH)?;
    validate_segment("device", device)?;
    validate_segment("what", what)?;
    Ok(KeyExpr(format!("{prefix}/{device}/{what}")))
}

/// Every raw sample at a site: `softmesh/<site>/raw/**`.
pub fn raw_all(site: impl AsRef<str>) -> Result<KeyExpr, SchemaError> {
    Ok(KeyExpr(format!("{}/**", site_prefix(site.as_ref(), RAW)?)))
}

/// Every raw sample of one device: `softmesh/<site>/raw/<device>/*`.
pub fn raw_device_all(
    site: impl AsRef<str>,
    device: impl AsRef<str>,
) -> Result<KeyExpr, SchemaError> {
    let device = device.as_ref();
    let prefix = site_prefix(site.as_ref(), RAW)?;
    validate_segment("device", device)?;
    Ok(KeyExpr(format!("{prefix}/{device}/*")))
}

/// Every fused output at a site: `softmesh/<site>/fused/**`.
pub fn fused_all(site: impl AsRef<str>) -> Result<KeyExpr, SchemaError> {
    Ok(KeyExpr(format!(
        "{}/**",
        site_prefix(site.as_ref(), FUSED)?
    )))
}

/// Every fused output of one device: `softmesh/<site>/fused/<device>/*`.
pub fn fused_device_all(
    site: impl AsRef<str>,
    device: impl AsRef<str>,
) -> Result<KeyExpr, SchemaError> {
    let device = device.as_ref();
    let prefix = site_prefix(site.as_ref(), FUSED)?;
    validate_segment("device", device)?;
    Ok(KeyExpr(format!("{prefix}/{device}/*")))
}

/// Every health report at a site: `softmesh/<site>/health/*`.
pub fn health_all(site: impl AsRef<str>) -> Result<KeyExpr, SchemaError> {
    Ok(KeyExpr(format!(
        "{}/*",
        site_prefix(site.as_ref(), HEALTH)?
    )))
}

/// Every ground-truth stream at a site: `softmesh/<site>/truth/**`.
pub fn truth_all(site: impl AsRef<str>) -> Result<KeyExpr, SchemaError> {
    Ok(KeyExpr(format!(
        "{}/**",
        site_prefix(site.as_ref(), TRUTH)?
    )))
}

/// Liveliness token of an agent publishing one device:
/// `softmesh/<site>/alive/<host>/<node>/<device>`. A token carries no
/// payload, so the host and device live in the key.
pub fn alive(
    site: impl AsRef<str>,
    host: impl AsRef<str>,
    node: impl AsRef<str>,
    device: impl AsRef<str>,
) -> Result<KeyExpr, SchemaError> {
    let (host, node, device) = (host.as_ref(), node.as_ref(), device.as_ref());
    let prefix = site_prefix(site.as_ref(), ALIVE)?;
    validate_segment("host", host)?;
    validate_segment("node", node)?;
    validate_segment("device", device)?;
    Ok(KeyExpr(format!("{prefix}/{host}/{node}/{device}")))
}

/// Every liveliness token at a site: `softmesh/<site>/alive/**`.
pub fn alive_all(site: impl AsRef<str>) -> Result<KeyExpr, SchemaError> {
    Ok(KeyExpr(format!(
        "{}/**",
        site_prefix(site.as_ref(), ALIVE)?
    )))
}

/// A parsed liveliness token key.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AliveToken {
    pub site: String,
    pub host: String,
    pub node: String,
    pub device: String,
}

/// Parses `softmesh/<site>/alive/<host>/<node>/<device>`.
pub fn parse_alive(key: &str) -> Result<AliveToken, SchemaError> {
    let invalid = |reason: &'static str| SchemaError::InvalidKey {
        key: key.to_owned(),
        reason,
    };
    let parts: Vec<&str> = key.split('/').collect();
    match parts.as_slice() {
        [root, site, category, host, node, device] if *root == ROOT && *category == ALIVE => {
            for (role, value) in [
                ("site", site),
                ("host", host),
                ("node", node),
                ("device", device),
            ] {
                validate_segment(role, value)?;
            }
            Ok(AliveToken {
                site: (*site).to_owned(),
                host: (*host).to_owned(),
                node: (*node).to_owned(),
                device: (*device).to_owned(),
            })
        }
        _ => Err(invalid(
            "expected softmesh/<site>/alive/<host>/<node>/<device>",
        )),
    }
}

/// Makes any text (a host name, a file name) a valid key segment: invalid
/// characters become `_`, empty becomes `_`, long text is cut.
pub fn to_segment(text: &str) -> String {
    let mut out: String = text
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "_.-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .take(MAX_SEGMENT_LEN)
        .collect();
    if out.is_empty() {
        out.push('_');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builders_produce_documented_layout() {
        assert_eq!(
            raw("lab", "j1", "a1").unwrap().as_str(),
            "softmesh/lab/raw/j1/a1"
        );
        assert_eq!(
            fused(DEFAULT_SITE, "finger-left", FusedKind::Contact)
                .unwrap()
                .to_string(),
            "softmesh/lab/fused/finger-left/contact"
        );
        assert_eq!(
            health("lab", "edge0").unwrap().as_str(),
            "softmesh/lab/health/edge0"
        );
        assert_eq!(
            truth("lab", "j1", "force").unwrap().as_str(),
            "softmesh/lab/truth/j1/force"
        );
    }

    #[test]
    fn wildcard_helpers_produce_documented_patterns() {
        assert_eq!(raw_all("lab").unwrap().as_str(), "softmesh/lab/raw/**");
        assert_eq!(fused_all("lab").unwrap().as_str(), "softmesh/lab/fused/**");
        assert_eq!(
            fused_device_all("lab", "j1").unwrap().as_str(),
            "softmesh/lab/fused/j1/*"
        );
        assert_eq!(health_all("lab").unwrap().as_str(), "softmesh/lab/health/*");
        assert_eq!(truth_all("lab").unwrap().as_str(), "softmesh/lab/truth/**");
        assert!(raw_all("lab").unwrap().is_wildcard());
        assert!(!raw("lab", "j1", "a1").unwrap().is_wildcard());
    }

    #[test]
    fn builders_reject_reserved_characters_in_every_segment() {
        for bad in [
            "",
            "a/b",
            "*",
            "**",
            "a$",
            "a?",
            "a#",
            "a b",
            &"x".repeat(65),
        ] {
            assert!(raw(bad, "d", "s").is_err(), "site {bad:?}");
            assert!(raw("lab", bad, "s").is_err(), "device {bad:?}");
            assert!(raw("lab", "d", bad).is_err(), "sensor {bad:?}");
            assert!(fused(bad, "d", FusedKind::Pose).is_err());
            assert!(fused("lab", bad, FusedKind::Pose).is_err());
            assert!(health(bad, "n").is_err());
            assert!(health("lab", bad).is_err());
            assert!(truth("lab", bad, "w").is_err());
            assert!(truth("lab", "d", bad).is_err());
            assert!(raw_all(bad).is_err());
            assert!(fused_device_all("lab", bad).is_err());
        }
    }

    #[test]
    fn segment_error_names_the_role() {
        match raw("lab", "j/1", "a1") {
            Err(SchemaError::InvalidKeySegment { role, value, .. }) => {
                assert_eq!(role, "device");
                assert_eq!(value, "j/1");
            }
            other => panic!("unexpected {other:?}"),
        }
    }

    #[test]
    fn site_defaults_to_lab_and_validates() {
        assert_eq!(Site::default().as_str(), DEFAULT_SITE);
        assert!(Site::new("bench-2").is_ok());
        assert!(Site::new("a/b").is_err());
        let site = Site::new("bench").unwrap();
        assert_eq!(
            raw(&site, "j1", "a1").unwrap().as_str(),
            "softmesh/bench/raw/j1/a1"
        );
    }

    #[test]
    fn fused_kind_string_round_trips() {
        for kind in FusedKind::ALL {
            assert_eq!(kind.as_str().parse::<FusedKind>().unwrap(), kind);
        }
        assert_eq!(
            "torque".parse::<FusedKind>(),
            Err(SchemaError::UnknownFusedKind("torque".into()))
        );
    }

    #[test]
    fn parse_inverts_every_builder() {
        let keys = [
            raw("lab", "j1", "a1").unwrap(),
            fused("lab", "gripper", FusedKind::Grasp).unwrap(),
            health("lab", "edge0").unwrap(),
            truth("lab", "j1", "force").unwrap(),
        ];
        for key in keys {
            let parsed = KeyExpr::parse(key.as_str()).unwrap();
            assert_eq!(parsed.site(), "lab");
            assert_eq!(parsed.key_expr().unwrap(), key);
        }
        assert_eq!(
            KeyExpr::parse("softmesh/lab/fused/j1/wrench").unwrap(),
            ParsedKey::Fused {
                site: "lab".into(),
                device: "j1".into(),
                kind: FusedKind::Wrench
            }
        );
    }

    #[test]
    fn parse_rejects_malformed_keys() {
        for bad in [
            "",
            "softmesh",
            "softmesh/lab",
            "other/lab/raw/j1/a1",
            "softmesh/lab/raw/j1",
            "softmesh/lab/raw/j1/a1/extra",
            "softmesh/lab/raw/**",
            "softmesh/lab/fused/j1/*",
            "softmesh/lab/fused/j1/torque",
            "softmesh/lab/health",
            "softmesh/lab/health/a/b",
            "softmesh/lab/bogus/a/b",
            "softmesh//raw/j1/a1",
            "softmesh/lab/raw/j1/",
        ] {
            assert!(KeyExpr::parse(bad).is_err(), "{bad:?} should not parse");
        }
    }
}

#[cfg(test)]
mod alive_tests {
    use super::*;

    #[test]
    fn alive_token_round_trips_through_parse() {
        let key = alive("lab", "host-1", "edge", "j1").unwrap();
        assert_eq!(key.as_str(), "softmesh/lab/alive/host-1/edge/j1");
        let token = parse_alive(key.as_str()).unwrap();
        assert_eq!(
            (token.host.as_str(), token.device.as_str()),
            ("host-1", "j1")
        );
        assert!(parse_alive("softmesh/lab/raw/j1/a1").is_err());
        assert!(alive("lab", "bad/host", "edge", "j1").is_err());
    }

    #[test]
    fn user_key_expressions_accept_wildcards_and_reject_bad_segments() {
        assert!(KeyExpr::from_user("softmesh/lab/fused/**")
            .unwrap()
            .is_wildcard());
        assert!(KeyExpr::from_user("softmesh/*/raw/j1/a1").is_ok());
        for bad in ["", "softmesh//x", "softmesh/l?b", "a/b c", "softmesh/***"] {
            assert!(KeyExpr::from_user(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn to_segment_makes_any_text_a_valid_segment() {
        for text in ["my host.local", "", "a/b*c", &"x".repeat(100)] {
            assert!(
                validate_segment("host", &to_segment(text)).is_ok(),
                "{text}"
            );
        }
        assert_eq!(to_segment("robot-01.lab"), "robot-01.lab");
    }
}
