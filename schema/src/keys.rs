//! Key expressions: the only place softmesh key strings are formatted or
//! parsed.
//!
//! Layout (every `<segment>` is 1..=64 bytes of `[A-Za-z0-9_.-]`, so it can
//! never contain `/`, `*`, `$`, `?` or `#`; the sensor name [`CYCLE`] is
//! reserved for the cycle key):
//!
//! | key                                      | payload                         |
//! |------------------------------------------|---------------------------------|
//! | `softmesh/<site>/raw/<device>/<sensor>`  | raw samples                     |
//! | `softmesh/<site>/raw/<device>/cycle`     | [`crate::ActuatorCycle`]: one bus cycle of a joint's actuators |
//! | `softmesh/<site>/bus/<node>`             | [`crate::BusCycle`]: one bus cycle of every joint of an edge agent |
//! | `softmesh/<site>/fused/<device>/<kind>`  | fused outputs, see [`FusedKind`] |
//! | `softmesh/<site>/health/<node>`          | [`crate::Health`]               |
//! | `softmesh/<site>/truth/<device>/<what>`  | ground truth from test rigs     |
//! | `softmesh/<site>/alive/<host>/<node>/<device>` | liveliness token of a process serving (or fusing) a device |
//! | `softmesh/<site>/alive/<host>/<node>/<device>/<tag>` | liveliness token of an agent whose device describes itself ([`crate::DeviceDescription::tag`]) |
//! | `softmesh/<site>/device/<device>`        | [`crate::DeviceDescription`], answered by the device's agent |
//!
//! The first segment scopes the key by its mesh ([`crate::mesh`]): it is
//! `softmesh` for a mesh without a domain (the layout above), and
//! `softmesh.<domain>` for one with a domain, e.g.
//! `softmesh.7/lab/raw/j1/a1`. Every builder takes a [`KeyScope`]: a
//! [`Mesh`], or a plain site name for a mesh without a domain.

use std::fmt;
use std::str::FromStr;

use crate::codec::MessageKind;
use crate::error::SchemaError;
use crate::ids::check_name;
use crate::mesh::{parse_root, root_segment};
pub use crate::mesh::{KeyScope, Mesh};

/// First segment of every softmesh key.
pub const ROOT: &str = "softmesh";
/// Site used when none is configured.
pub const DEFAULT_SITE: &str = "lab";
/// Longest segment, in bytes.
pub const MAX_SEGMENT_LEN: usize = 64;

/// Sensor segment of the raw key that carries a device's
/// [`crate::ActuatorCycle`]s (`softmesh/<site>/raw/<device>/cycle`); no
/// sensor may have this name.
pub const CYCLE: &str = "cycle";

const CYCLE_RESERVED: &str =
    "`softmesh/<site>/raw/<device>/cycle` carries ActuatorCycle messages (build it with keys::raw_cycle)";

const RAW: &str = "raw";
const BUS: &str = "bus";
const FUSED: &str = "fused";
const HEALTH: &str = "health";
const TRUTH: &str = "truth";
const ALIVE: &str = "alive";
const CALIBRATION: &str = "calibration";
const ADMIN: &str = "admin";
const DEVICE: &str = "device";

/// Checks one key segment; `role` names it in the error (`"site"`, ...).
pub fn validate_segment(role: &'static str, value: &str) -> Result<(), SchemaError> {
    check_name(value, MAX_SEGMENT_LEN).map_err(|reason| SchemaError::InvalidKeySegment {
        role,
        value: value.to_owned(),
        reason,
    })
}

/// Checks a sensor name: a valid key segment that is not the reserved
/// [`CYCLE`].
pub fn validate_sensor(value: &str) -> Result<(), SchemaError> {
    validate_segment("sensor", value)?;
    if value == CYCLE {
        return Err(SchemaError::ReservedSegment {
            role: "sensor",
            value: value.to_owned(),
            reason: CYCLE_RESERVED,
        });
    }
    Ok(())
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

    /// Its position in [`FusedKind::ALL`] (for per-kind arrays).
    pub const fn index(self) -> usize {
        match self {
            Self::Pose => 0,
            Self::Wrench => 1,
            Self::Shape => 2,
            Self::Contact => 3,
            Self::Grasp => 4,
            Self::Chain => 5,
        }
    }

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

    /// Parses a concrete softmesh key (wildcards are rejected);
    /// `softmesh/<site>/raw/<device>/cycle` gives [`ParsedKey::RawCycle`].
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
        let Some(domain) = parse_root(root) else {
            return Err(invalid(
                "does not start with `softmesh/` or `softmesh.<domain>/`",
            ));
        };
        let mesh = Mesh::new(site, domain)?;
        match (category, rest) {
            (RAW, [device, sensor]) if *sensor == CYCLE => {
                validate_segment("device", device)?;
                Ok(ParsedKey::RawCycle {
                    mesh,
                    device: (*device).to_owned(),
                })
            }
            (RAW, [device, sensor]) => {
                validate_segment("device", device)?;
                validate_sensor(sensor)?;
                Ok(ParsedKey::Raw {
                    mesh,
                    device: (*device).to_owned(),
                    sensor: (*sensor).to_owned(),
                })
            }
            (FUSED, [device, kind]) => {
                validate_segment("device", device)?;
                Ok(ParsedKey::Fused {
                    mesh,
                    device: (*device).to_owned(),
                    kind: kind.parse()?,
                })
            }
            (BUS, [node]) => {
                validate_segment("node", node)?;
                Ok(ParsedKey::BusCycle {
                    mesh,
                    node: (*node).to_owned(),
                })
            }
            (HEALTH, [node]) => {
                validate_segment("node", node)?;
                Ok(ParsedKey::Health {
                    mesh,
                    node: (*node).to_owned(),
                })
            }
            (TRUTH, [device, what]) => {
                validate_segment("device", device)?;
                validate_segment("what", what)?;
                Ok(ParsedKey::Truth {
                    mesh,
                    device: (*device).to_owned(),
                    what: (*what).to_owned(),
                })
            }
            (RAW | FUSED | TRUTH, _) => {
                Err(invalid("expected exactly two segments after the category"))
            }
            (HEALTH, _) => Err(invalid("expected exactly one segment after `health`")),
            (BUS, _) => Err(invalid("expected exactly one segment after `bus`")),
            _ => Err(invalid(
                "unknown category (expected raw, bus, fused, health or truth)",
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
    /// `<root>/<site>/raw/<device>/<sensor>`.
    Raw {
        /// The mesh the first two segments name.
        mesh: Mesh,
        /// Device segment.
        device: String,
        /// Sensor segment.
        sensor: String,
    },
    /// `<root>/<site>/raw/<device>/cycle`: the device's
    /// [`crate::ActuatorCycle`]s.
    RawCycle {
        /// The mesh the first two segments name.
        mesh: Mesh,
        /// Device segment.
        device: String,
    },
    /// `<root>/<site>/bus/<node>`: the edge agent `node`'s
    /// [`crate::BusCycle`]s.
    BusCycle {
        /// The mesh the first two segments name.
        mesh: Mesh,
        /// Node segment (the publishing agent).
        node: String,
    },
    /// `<root>/<site>/fused/<device>/<kind>`.
    Fused {
        /// The mesh the first two segments name.
        mesh: Mesh,
        /// Device segment.
        device: String,
        /// Output kind.
        kind: FusedKind,
    },
    /// `<root>/<site>/health/<node>`.
    Health {
        /// The mesh the first two segments name.
        mesh: Mesh,
        /// Node segment.
        node: String,
    },
    /// `<root>/<site>/truth/<device>/<what>`.
    Truth {
        /// The mesh the first two segments name.
        mesh: Mesh,
        /// Device segment.
        device: String,
        /// Quantity segment.
        what: String,
    },
}

impl ParsedKey {
    /// The mesh the key belongs to.
    pub fn mesh(&self) -> &Mesh {
        match self {
            Self::Raw { mesh, .. }
            | Self::RawCycle { mesh, .. }
            | Self::BusCycle { mesh, .. }
            | Self::Fused { mesh, .. }
            | Self::Health { mesh, .. }
            | Self::Truth { mesh, .. } => mesh,
        }
    }

    /// The site segment.
    pub fn site(&self) -> &str {
        self.mesh().site().as_str()
    }

    /// Builds the key again (inverse of [`KeyExpr::parse`]).
    pub fn key_expr(&self) -> Result<KeyExpr, SchemaError> {
        match self {
            Self::Raw {
                mesh,
                device,
                sensor,
            } => raw(mesh, device, sensor),
            Self::RawCycle { mesh, device } => raw_cycle(mesh, device),
            Self::BusCycle { mesh, node } => bus_cycle(mesh, node),
            Self::Fused { mesh, device, kind } => fused(mesh, device, *kind),
            Self::Health { mesh, node } => health(mesh, node),
            Self::Truth { mesh, device, what } => truth(mesh, device, what),
        }
    }
}

/// `<root>/<site>/<category>`: the one place a key's scope is written.
fn site_prefix(scope: &(impl KeyScope + ?Sized), category: &str) -> Result<String, SchemaError> {
    let site = scope.site_name();
    validate_segment("site", site)?;
    let root = root_segment(scope.domain_name())?;
    Ok(format!("{root}/{site}/{category}"))
}

/// `softmesh/<site>/raw/<device>/<sensor>`. The sensor name [`CYCLE`] is
/// reserved ([`SchemaError::ReservedSegment`]): use [`raw_cycle`].
pub fn raw(
    scope: impl KeyScope,
    device: impl AsRef<str>,
    sensor: impl AsRef<str>,
) -> Result<KeyExpr, SchemaError> {
    let (device, sensor) = (device.as_ref(), sensor.as_ref());
    let prefix = site_prefix(&scope, RAW)?;
    validate_segment("device", device)?;
    validate_sensor(sensor)?;
    Ok(KeyExpr(format!("{prefix}/{device}/{sensor}")))
}

/// `softmesh/<site>/raw/<device>/cycle`: where a device's
/// [`crate::ActuatorCycle`]s are published.
pub fn raw_cycle(scope: impl KeyScope, device: impl AsRef<str>) -> Result<KeyExpr, SchemaError> {
    let device = device.as_ref();
    let prefix = site_prefix(&scope, RAW)?;
    validate_segment("device", device)?;
    Ok(KeyExpr(format!("{prefix}/{device}/{CYCLE}")))
}

/// `softmesh/<site>/bus/<node>`: where the edge agent `node` publishes
/// its [`crate::BusCycle`]s.
pub fn bus_cycle(scope: impl KeyScope, node: impl AsRef<str>) -> Result<KeyExpr, SchemaError> {
    let node = node.as_ref();
    let prefix = site_prefix(&scope, BUS)?;
    validate_segment("node", node)?;
    Ok(KeyExpr(format!("{prefix}/{node}")))
}

/// Every agent's bus cycles at a site: `softmesh/<site>/bus/*`.
pub fn bus_all(scope: impl KeyScope) -> Result<KeyExpr, SchemaError> {
    Ok(KeyExpr(format!("{}/*", site_prefix(&scope, BUS)?)))
}

/// `softmesh/<site>/fused/<device>/<kind>`.
pub fn fused(
    scope: impl KeyScope,
    device: impl AsRef<str>,
    kind: FusedKind,
) -> Result<KeyExpr, SchemaError> {
    let device = device.as_ref();
    let prefix = site_prefix(&scope, FUSED)?;
    validate_segment("device", device)?;
    Ok(KeyExpr(format!("{prefix}/{device}/{}", kind.as_str())))
}

/// `softmesh/<site>/health/<node>`.
pub fn health(scope: impl KeyScope, node: impl AsRef<str>) -> Result<KeyExpr, SchemaError> {
    let node = node.as_ref();
    let prefix = site_prefix(&scope, HEALTH)?;
    validate_segment("node", node)?;
    Ok(KeyExpr(format!("{prefix}/{node}")))
}

/// `softmesh/<site>/truth/<device>/<what>`.
pub fn truth(
    scope: impl KeyScope,
    device: impl AsRef<str>,
    what: impl AsRef<str>,
) -> Result<KeyExpr, SchemaError> {
    let (device, what) = (device.as_ref(), what.as_ref());
    let prefix = site_prefix(&scope, TRUTH)?;
    validate_segment("device", device)?;
    validate_segment("what", what)?;
    Ok(KeyExpr(format!("{prefix}/{device}/{what}")))
}

/// `softmesh/<site>/calibration/<device>`: the calibration a fusion
/// process fuses `device` with, served by its queryable (TOML and JSON
/// forms, content hash; `?at=` for the one in force at a past time).
pub fn calibration(scope: impl KeyScope, device: impl AsRef<str>) -> Result<KeyExpr, SchemaError> {
    let device = device.as_ref();
    let prefix = site_prefix(&scope, CALIBRATION)?;
    validate_segment("device", device)?;
    Ok(KeyExpr(format!("{prefix}/{device}")))
}

/// Every device's calibration at a site: `softmesh/<site>/calibration/*`.
pub fn calibration_all(scope: impl KeyScope) -> Result<KeyExpr, SchemaError> {
    Ok(KeyExpr(format!("{}/*", site_prefix(&scope, CALIBRATION)?)))
}

/// `softmesh/<site>/admin/<node>/calibration`: a put of a calibration
/// file's TOML text here replaces the calibration of fusion process
/// `<node>` (checked, then applied at a cycle boundary). Only an admin
/// may put on `softmesh/<site>/admin/**`.
pub fn calibration_push(
    scope: impl KeyScope,
    node: impl AsRef<str>,
) -> Result<KeyExpr, SchemaError> {
    let node = node.as_ref();
    let prefix = site_prefix(&scope, ADMIN)?;
    validate_segment("node", node)?;
    Ok(KeyExpr(format!("{prefix}/{node}/{CALIBRATION}")))
}

/// Every raw sample at a site: `softmesh/<site>/raw/**`.
pub fn raw_all(scope: impl KeyScope) -> Result<KeyExpr, SchemaError> {
    Ok(KeyExpr(format!("{}/**", site_prefix(&scope, RAW)?)))
}

/// Every raw sample of one device: `softmesh/<site>/raw/<device>/*` (its
/// cycle key included).
pub fn raw_device_all(
    scope: impl KeyScope,
    device: impl AsRef<str>,
) -> Result<KeyExpr, SchemaError> {
    let device = device.as_ref();
    let prefix = site_prefix(&scope, RAW)?;
    validate_segment("device", device)?;
    Ok(KeyExpr(format!("{prefix}/{device}/*")))
}

/// Every fused output at a site: `softmesh/<site>/fused/**`.
pub fn fused_all(scope: impl KeyScope) -> Result<KeyExpr, SchemaError> {
    Ok(KeyExpr(format!("{}/**", site_prefix(&scope, FUSED)?)))
}

/// Every fused output of one device: `softmesh/<site>/fused/<device>/*`.
pub fn fused_device_all(
    scope: impl KeyScope,
    device: impl AsRef<str>,
) -> Result<KeyExpr, SchemaError> {
    let device = device.as_ref();
    let prefix = site_prefix(&scope, FUSED)?;
    validate_segment("device", device)?;
    Ok(KeyExpr(format!("{prefix}/{device}/*")))
}

/// Every health report at a site: `softmesh/<site>/health/*`.
pub fn health_all(scope: impl KeyScope) -> Result<KeyExpr, SchemaError> {
    Ok(KeyExpr(format!("{}/*", site_prefix(&scope, HEALTH)?)))
}

/// Every ground-truth stream at a site: `softmesh/<site>/truth/**`.
pub fn truth_all(scope: impl KeyScope) -> Result<KeyExpr, SchemaError> {
    Ok(KeyExpr(format!("{}/**", site_prefix(&scope, TRUTH)?)))
}

/// Liveliness token of an agent publishing one device:
/// `softmesh/<site>/alive/<host>/<node>/<device>`. A token carries no
/// payload, so the host and device live in the key.
pub fn alive(
    scope: impl KeyScope,
    host: impl AsRef<str>,
    node: impl AsRef<str>,
    device: impl AsRef<str>,
) -> Result<KeyExpr, SchemaError> {
    let (host, node, device) = (host.as_ref(), node.as_ref(), device.as_ref());
    let prefix = site_prefix(&scope, ALIVE)?;
    validate_segment("host", host)?;
    validate_segment("node", node)?;
    validate_segment("device", device)?;
    Ok(KeyExpr(format!("{prefix}/{host}/{node}/{device}")))
}

/// Liveliness token of an agent serving a device that describes itself:
/// `softmesh/<site>/alive/<host>/<node>/<device>/<tag>`, the tag being
/// its description's [`crate::DeviceDescription::tag`] (kind and content
/// hash, bounded): a consumer sees the device is self-described, and that
/// its description changed, from the token alone.
pub fn alive_described(
    scope: impl KeyScope,
    host: impl AsRef<str>,
    node: impl AsRef<str>,
    device: impl AsRef<str>,
    tag: impl AsRef<str>,
) -> Result<KeyExpr, SchemaError> {
    let tag = tag.as_ref();
    let key = alive(scope, host, node, device)?;
    validate_segment("tag", tag)?;
    Ok(KeyExpr(format!("{key}/{tag}")))
}

/// Every liveliness token at a site: `softmesh/<site>/alive/**`.
pub fn alive_all(scope: impl KeyScope) -> Result<KeyExpr, SchemaError> {
    Ok(KeyExpr(format!("{}/**", site_prefix(&scope, ALIVE)?)))
}

/// `softmesh/<site>/device/<device>`: the device's
/// [`crate::DeviceDescription`], answered by the agent serving it (the
/// codec's bytes; `?format=json` for the JSON form).
pub fn device(scope: impl KeyScope, device: impl AsRef<str>) -> Result<KeyExpr, SchemaError> {
    let device = device.as_ref();
    let prefix = site_prefix(&scope, DEVICE)?;
    validate_segment("device", device)?;
    Ok(KeyExpr(format!("{prefix}/{device}")))
}

/// Every device description at a site: `softmesh/<site>/device/*`.
pub fn device_all(scope: impl KeyScope) -> Result<KeyExpr, SchemaError> {
    Ok(KeyExpr(format!("{}/*", site_prefix(&scope, DEVICE)?)))
}

/// A parsed liveliness token key.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AliveToken {
    pub site: String,
    pub host: String,
    pub node: String,
    pub device: String,
    /// The device description's tag, for an agent whose device describes
    /// itself ([`alive_described`]); `None` for a plain token.
    pub tag: Option<String>,
}

/// Parses `softmesh/<site>/alive/<host>/<node>/<device>` and
/// `softmesh/<site>/alive/<host>/<node>/<device>/<tag>`.
pub fn parse_alive(key: &str) -> Result<AliveToken, SchemaError> {
    let invalid = |reason: &'static str| SchemaError::InvalidKey {
        key: key.to_owned(),
        reason,
    };
    let parts: Vec<&str> = key.split('/').collect();
    let (site, host, node, device, tag) = match parts.as_slice() {
        [root, site, category, host, node, device]
            if parse_root(root).is_some() && *category == ALIVE =>
        {
            (site, host, node, device, None)
        }
        [root, site, category, host, node, device, tag]
            if parse_root(root).is_some() && *category == ALIVE =>
        {
            (site, host, node, device, Some(*tag))
        }
        _ => {
            return Err(invalid(
                "expected <root>/<site>/alive/<host>/<node>/<device>[/<tag>]",
            ))
        }
    };
    for (role, value) in [
        ("site", site),
        ("host", host),
        ("node", node),
        ("device", device),
    ] {
        validate_segment(role, value)?;
    }
    if let Some(tag) = tag {
        validate_segment("tag", tag)?;
    }
    Ok(AliveToken {
        site: (*site).to_owned(),
        host: (*host).to_owned(),
        node: (*node).to_owned(),
        device: (*device).to_owned(),
        tag: tag.map(str::to_owned),
    })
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
#[path = "keys_tests.rs"]
mod tests;
