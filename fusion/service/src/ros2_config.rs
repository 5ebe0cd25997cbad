//! `[ros2]` of the fusion config: the fused state also as ROS 2 topics
//! (README, "ROS 2"; `deploy/fusion.toml` documents every key).

use serde::{Deserialize, Serialize};
use softmesh_ros2::naming::{token, valid_token};
use softmesh_ros2::rmw::Distro;
use softmesh_ros2::{NameError, Naming};
use softmesh_schema::Mesh;

/// Highest ROS domain id (REP 2005's usable range is 0..=232).
pub const MAX_DOMAIN_ID: u32 = 232;
/// Deepest keep-last history a config may announce.
pub const MAX_DEPTH: u32 = 10_000;

/// `[ros2]` as written.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRos2Config {
    /// Publish the fused state as ROS 2 topics. Default false.
    pub enabled: Option<bool>,
    /// ROS domain id (`ROS_DOMAIN_ID` of the ROS 2 nodes that should see
    /// the topics). Default 0; 0 to [`MAX_DOMAIN_ID`].
    pub domain_id: Option<u32>,
    /// Namespace of the topics. Default `/softmesh/<site>`.
    pub namespace: Option<String>,
    /// Put before every frame id (e.g. `left_` for two robots on one
    /// `/tf`). Default none.
    pub frame_prefix: Option<String>,
    /// The ROS node the topics belong to. Default `softmesh_<node>`.
    pub node_name: Option<String>,
    /// Keep-last depth announced with each topic. Default 10; 1 to
    /// [`MAX_DEPTH`].
    pub depth: Option<u32>,
    /// Whose rmw_zenoh the keys are for: `jazzy` (and later; the keys
    /// name each type's RIHS01 hash) or `humble` (no type hashes). Default
    /// `jazzy`.
    pub distro: Option<RawDistro>,
}

/// `distro` as written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RawDistro {
    Jazzy,
    Humble,
}

/// `[ros2]` resolved: present only when enabled.
#[derive(Debug, Clone, PartialEq)]
pub struct Ros2Config {
    pub domain_id: u32,
    pub naming: Naming,
    pub node_name: String,
    pub depth: u32,
    pub distro: Distro,
}

/// Why `[ros2]` was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Ros2ConfigError {
    #[error("[ros2] domain_id = {0}: give 0 to {MAX_DOMAIN_ID}")]
    DomainId(u32),
    #[error("[ros2] depth = {0}: give 1 to {MAX_DEPTH}")]
    Depth(u32),
    #[error("[ros2] node_name = {0:?}: letters, digits and `_`, not starting with a digit")]
    NodeName(String),
    #[error("[ros2] {0}")]
    Naming(#[from] NameError),
}

impl RawRos2Config {
    /// The settings in force for the fusion node `node` of `mesh`, or none
    /// when ROS 2 output is off.
    pub fn resolve(&self, mesh: &Mesh, node: &str) -> Result<Option<Ros2Config>, Ros2ConfigError> {
        if !self.enabled.unwrap_or(false) {
            return Ok(None);
        }
        let domain_id = self.domain_id.unwrap_or(0);
        if domain_id > MAX_DOMAIN_ID {
            return Err(Ros2ConfigError::DomainId(domain_id));
        }
        let depth = self.depth.unwrap_or(10);
        if !(1..=MAX_DEPTH).contains(&depth) {
            return Err(Ros2ConfigError::Depth(depth));
        }
        let node_name = match &self.node_name {
            Some(name) if !valid_token(name) => {
                return Err(Ros2ConfigError::NodeName(name.clone()))
            }
            Some(name) => name.clone(),
            None => format!("softmesh_{}", token(node)),
        };
        let site = mesh.site().as_str();
        let naming = match &self.namespace {
            Some(namespace) => Naming::new(namespace, self.frame_prefix.as_deref().unwrap_or(""))?,
            None => {
                let default = Naming::for_site(site);
                Naming::new(
                    default.namespace(),
                    self.frame_prefix.as_deref().unwrap_or(""),
                )?
            }
        };
        Ok(Some(Ros2Config {
            domain_id,
            naming,
            node_name,
            depth,
            distro: match self.distro {
                None | Some(RawDistro::Jazzy) => Distro::Jazzy,
                Some(RawDistro::Humble) => Distro::Humble,
            },
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mesh() -> Mesh {
        Mesh::new("lab", None).unwrap()
    }

    #[test]
    fn ros2_output_is_off_unless_enabled() {
        assert_eq!(
            RawRos2Config::default().resolve(&mesh(), "fusion"),
            Ok(None)
        );
    }

    #[test]
    fn an_enabled_section_takes_domain_0_the_site_namespace_and_depth_10() {
        let raw = RawRos2Config {
            enabled: Some(true),
            ..RawRos2Config::default()
        };
        let config = raw.resolve(&mesh(), "fusion-1").unwrap().unwrap();
        assert_eq!(config.domain_id, 0);
        assert_eq!(config.depth, 10);
        assert_eq!(config.node_name, "softmesh_fusion_1");
        assert_eq!(config.naming.topic("j1", "pose"), "/softmesh/lab/j1/pose");
        assert_eq!(config.distro, Distro::Jazzy);
    }

    #[test]
    fn out_of_range_and_non_ros_values_are_refused_naming_the_key() {
        let enabled = |f: fn(&mut RawRos2Config)| {
            let mut raw = RawRos2Config {
                enabled: Some(true),
                ..RawRos2Config::default()
            };
            f(&mut raw);
            raw.resolve(&mesh(), "fusion").unwrap_err().to_string()
        };
        assert!(enabled(|r| r.domain_id = Some(233)).contains("domain_id = 233"));
        assert!(enabled(|r| r.depth = Some(0)).contains("depth = 0"));
        assert!(enabled(|r| r.node_name = Some("1node".into())).contains("node_name"));
        assert!(enabled(|r| r.namespace = Some("robots".into())).contains("namespace"));
        assert!(enabled(|r| r.frame_prefix = Some("a/b".into())).contains("frame prefix"));
    }
}
