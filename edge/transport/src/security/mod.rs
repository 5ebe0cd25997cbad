//! Secured sites: who may publish, serve and read what, and on which links.
//!
//! A secured site (README, "Security") has one Zenoh router that every node
//! reaches as a client over mutually authenticated TLS. Each node holds one
//! certificate, signed by the site's CA, whose common name carries its
//! [`Role`] and node name (`edge.robot-can`, see [`NodeIdentity`]). The
//! router enforces a default-deny access control list that
//! [`SitePolicy::access_control`] derives from the roles:
//!
//! - [`Role::Edge`]: put `raw/**`, `bus/<node>`, `health/<node>`, its
//!   liveliness tokens `alive/*/<node>/*` (and `truth/**` for the nodes
//!   named as truth publishers: simulators and test rigs), serve its
//!   publishers' recovery caches and send their heartbeats
//!   (`raw/**/@adv/**`, `bus/<node>/@adv/**`); nothing else;
//! - [`Role::Fusion`]: subscribe `raw/**`, `bus/**`; put `fused/**`,
//!   `health/<node>`; serve `fused/**`; its liveliness tokens, and watch the
//!   site's tokens (to route co-located agents over shared memory); hear
//!   the agents' heartbeats and ask their caches (`raw/**/@adv/**`,
//!   `bus/*/@adv/**`);
//! - [`Role::Viewer`]: subscribe and query `fused/**`, `health/**`,
//!   `truth/**`; no put, no queryable, no token;
//! - [`Role::Admin`]: everything (recording, replay into a test site).
//!
//! [`ZenohSettings::check_secured`](crate::ZenohSettings::check_secured)
//! refuses a node config that claims `secured = true` but could bypass the
//! router (peer mode, scouting, a plain TCP endpoint, missing certificates).

mod acl;
mod tls;

pub use acl::SitePolicy;
pub use tls::{SecurityGap, TlsFiles, UnsecuredConfig};

/// What a node of a secured site may do; see the module docs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Role {
    /// An edge agent beside the hardware (or the simulator).
    Edge,
    /// The fusion process.
    Fusion,
    /// A dashboard, a script, `softmesh watch`: reads fused state.
    Viewer,
    /// Everything: recording, replay into a test site, diagnosis.
    Admin,
}

impl Role {
    /// Every role, in the order above.
    pub const ALL: [Role; 4] = [Role::Edge, Role::Fusion, Role::Viewer, Role::Admin];

    /// The role's name: the first part of a node's common name.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Edge => "edge",
            Role::Fusion => "fusion",
            Role::Viewer => "viewer",
            Role::Admin => "admin",
        }
    }
}

impl std::str::FromStr for Role {
    type Err = IdentityError;

    fn from_str(s: &str) -> Result<Self, IdentityError> {
        Role::ALL
            .into_iter()
            .find(|r| r.as_str() == s)
            .ok_or_else(|| IdentityError::Role(s.to_owned()))
    }
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Why a node identity was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum IdentityError {
    #[error("unknown role {0:?}: use edge, fusion, viewer or admin")]
    Role(String),
    #[error("node {0:?} is not ROLE:NAME (e.g. edge:robot-can)")]
    Form(String),
    #[error("node name {0:?} is not a valid key segment (letters, digits, _ . -)")]
    Name(String),
    #[error("node name {0:?} is given twice")]
    Duplicate(String),
}

/// One node of a secured site: its role and its name (the `node` of its
/// config: health key, liveliness tokens). Its certificate's common name is
/// [`NodeIdentity::common_name`], `<role>.<node>`.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct NodeIdentity {
    pub role: Role,
    pub node: String,
}

impl NodeIdentity {
    /// A node, its name checked as a key segment.
    pub fn new(role: Role, node: &str) -> Result<Self, IdentityError> {
        softmesh_schema::keys::validate_segment("node", node)
            .map_err(|_| IdentityError::Name(node.to_owned()))?;
        Ok(Self {
            role,
            node: node.to_owned(),
        })
    }

    /// Parses `ROLE:NAME`, e.g. `edge:robot-can`.
    pub fn parse(spec: &str) -> Result<Self, IdentityError> {
        let (role, node) = spec
            .split_once(':')
            .ok_or_else(|| IdentityError::Form(spec.to_owned()))?;
        Self::new(role.parse()?, node)
    }

    /// The certificate's common name: `<role>.<node>`.
    pub fn common_name(&self) -> String {
        format!("{}.{}", self.role, self.node)
    }

    /// `<role>-<node>`: the stem of this node's file names.
    pub fn file_stem(&self) -> String {
        format!("{}-{}", self.role, self.node)
    }
}

impl std::fmt::Display for NodeIdentity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.role, self.node)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_node_spec_names_its_role_and_its_common_name_carries_both() {
        let node = NodeIdentity::parse("edge:robot-can").unwrap();
        assert_eq!(node.role, Role::Edge);
        assert_eq!(node.common_name(), "edge.robot-can");
        assert_eq!(node.to_string(), "edge:robot-can");
        assert_eq!(
            NodeIdentity::parse("pilot:x"),
            Err(IdentityError::Role("pilot".into()))
        );
        assert_eq!(
            NodeIdentity::parse("edge"),
            Err(IdentityError::Form("edge".into()))
        );
        assert_eq!(
            NodeIdentity::parse("edge:a/b"),
            Err(IdentityError::Name("a/b".into()))
        );
    }
}
