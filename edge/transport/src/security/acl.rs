//! The roles of a secured site as Zenoh access control: one subject per
//! node (its certificate's common name), the rules its role grants, every
//! other message denied.
//!
//! Zenoh checks a message twice on the router: as it comes in from the
//! sender's link (`ingress`) and as it goes out on each receiver's link
//! (`egress`). A put reaches a subscriber only if the sender may put it
//! (ingress) and the receiver may get it (egress); a query reaches a
//! queryable only if the asker may query (ingress) and the server may be
//! asked (egress), and its replies travel back under `reply` the same way.
//! A rule's key expression must include the message's: a viewer may
//! subscribe to `fused/**` or `fused/j1/pose`, not to `softmesh/**`.

use std::collections::BTreeSet;

use serde_json::{json, Value};
use softmesh_schema::keys;
use softmesh_schema::mesh::Mesh;
use softmesh_schema::SchemaError;

use super::{IdentityError, NodeIdentity, Role};

/// Every message kind Zenoh's access control knows.
const EVERY_MESSAGE: [&str; 9] = [
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "reply",
    "declare_queryable",
    "liveliness_token",
    "liveliness_query",
    "declare_liveliness_subscriber",
];

/// A secured site's nodes and what they may do.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SitePolicy {
    mesh: Mesh,
    nodes: Vec<NodeIdentity>,
    truth_publishers: BTreeSet<String>,
}

/// One Zenoh ACL rule: allow `messages` on `flow` for `key_exprs`.
struct Grant {
    what: &'static str,
    flow: &'static [&'static str],
    messages: &'static [&'static str],
    key_exprs: Vec<String>,
}

const INGRESS: &[&str] = &["ingress"];
const EGRESS: &[&str] = &["egress"];
const BOTH: &[&str] = &["ingress", "egress"];

impl SitePolicy {
    /// The policy of `mesh` for `nodes`; the edge nodes named in
    /// `truth_publishers` (simulators, test rigs) may also put `truth/**`.
    pub fn new(
        mesh: Mesh,
        nodes: Vec<NodeIdentity>,
        truth_publishers: impl IntoIterator<Item = String>,
    ) -> Result<Self, IdentityError> {
        let mut seen = BTreeSet::new();
        for node in &nodes {
            if !seen.insert(node.node.as_str()) {
                return Err(IdentityError::Duplicate(node.node.clone()));
            }
        }
        let truth_publishers: BTreeSet<String> = truth_publishers.into_iter().collect();
        for name in &truth_publishers {
            if !nodes
                .iter()
                .any(|n| n.role == Role::Edge && &n.node == name)
            {
                return Err(IdentityError::Form(format!(
                    "{name} (a truth publisher must be one of the edge nodes)"
                )));
            }
        }
        Ok(Self {
            mesh,
            nodes,
            truth_publishers,
        })
    }

    /// The site's mesh (site and domain).
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// The nodes, in the order given.
    pub fn nodes(&self) -> &[NodeIdentity] {
        &self.nodes
    }

    /// Whether `node` may put ground truth.
    pub fn publishes_truth(&self, node: &str) -> bool {
        self.truth_publishers.contains(node)
    }

    /// The router's `access_control` section: enabled, default deny, one
    /// subject per node (by certificate common name) with its role's rules.
    pub fn access_control(&self) -> Result<Value, SchemaError> {
        let mut rules = Vec::new();
        let mut subjects = Vec::new();
        let mut policies = Vec::new();
        for node in &self.nodes {
            let cn = node.common_name();
            let mut rule_ids = Vec::new();
            for grant in self.grants(node)? {
                let id = format!("{cn}/{}", grant.what);
                rules.push(json!({
                    "id": id,
                    "permission": "allow",
                    "flows": grant.flow,
                    "messages": grant.messages,
                    "key_exprs": grant.key_exprs,
                }));
                rule_ids.push(id);
            }
            subjects.push(json!({ "id": cn, "cert_common_names": [cn] }));
            policies.push(json!({ "id": cn, "rules": rule_ids, "subjects": [cn] }));
        }
        Ok(json!({
            "enabled": true,
            "default_permission": "deny",
            "rules": rules,
            "subjects": subjects,
            "policies": policies,
        }))
    }

    /// What `node`'s role grants it, as rules.
    fn grants(&self, node: &NodeIdentity) -> Result<Vec<Grant>, SchemaError> {
        let mesh = &self.mesh;
        let name = node.node.as_str();
        let own_tokens = own_tokens(mesh, name)?;
        let described = vec![keys::device_all(mesh)?.into_string()];
        let grants = match node.role {
            Role::Edge => {
                let mut published = vec![
                    keys::raw_all(mesh)?.into_string(),
                    keys::bus_cycle(mesh, name)?.into_string(),
                    keys::health(mesh, name)?.into_string(),
                ];
                if self.publishes_truth(name) {
                    published.push(keys::truth_all(mesh)?.into_string());
                }
                let cached = recovery_keys(&[
                    keys::raw_all(mesh)?.into_string(),
                    keys::bus_cycle(mesh, name)?.into_string(),
                ]);
                vec![
                    grant("publish", INGRESS, &["put"], published.clone()),
                    // Who listens, so the agent's publishers send at all.
                    grant("interest", EGRESS, &["declare_subscriber"], published),
                    grant("token", INGRESS, &["liveliness_token"], own_tokens),
                    // Its devices' descriptions, asked by fusion and viewers.
                    grant(
                        "describe",
                        INGRESS,
                        &["declare_queryable", "reply"],
                        described.clone(),
                    ),
                    grant("described", EGRESS, &["query"], described),
                    // Its publishers' caches and heartbeats (recovery).
                    grant(
                        "cache",
                        INGRESS,
                        &["put", "declare_queryable", "reply"],
                        cached.clone(),
                    ),
                    grant(
                        "cache_asked",
                        EGRESS,
                        &["query", "declare_subscriber"],
                        cached,
                    ),
                ]
            }
            Role::Fusion => {
                let inputs = vec![
                    keys::raw_all(mesh)?.into_string(),
                    keys::bus_all(mesh)?.into_string(),
                ];
                let recovered = recovery_keys(&inputs);
                let fused = vec![keys::fused_all(mesh)?.into_string()];
                let served = vec![
                    keys::fused_all(mesh)?.into_string(),
                    keys::calibration_all(mesh)?.into_string(),
                ];
                let pushed = vec![keys::calibration_push(mesh, name)?.into_string()];
                let mut published = fused.clone();
                published.push(keys::health(mesh, name)?.into_string());
                let tokens = vec![keys::alive_all(mesh)?.into_string()];
                let agents_health = vec![keys::health_all(mesh)?.into_string()];
                vec![
                    grant(
                        "subscribe",
                        INGRESS,
                        &["declare_subscriber"],
                        inputs.clone(),
                    ),
                    grant("inputs", EGRESS, &["put"], inputs),
                    grant("publish", INGRESS, &["put"], published.clone()),
                    grant("interest", EGRESS, &["declare_subscriber"], published),
                    grant(
                        "serve",
                        INGRESS,
                        &["declare_queryable", "reply"],
                        served.clone(),
                    ),
                    grant("asked", EGRESS, &["query"], served),
                    // A new calibration, put by an admin.
                    grant(
                        "calibration",
                        INGRESS,
                        &["declare_subscriber"],
                        pushed.clone(),
                    ),
                    grant("calibration_pushed", EGRESS, &["put"], pushed),
                    grant("token", INGRESS, &["liveliness_token"], own_tokens),
                    // The agents' device descriptions (zero-config fusion).
                    grant("devices", INGRESS, &["query"], described.clone()),
                    grant("descriptions", EGRESS, &["reply"], described),
                    grant(
                        "presence",
                        INGRESS,
                        &["declare_liveliness_subscriber", "liveliness_query"],
                        tokens.clone(),
                    ),
                    grant("agents", EGRESS, &["liveliness_token", "reply"], tokens),
                    // The agents' heartbeats and caches (recovery).
                    grant(
                        "recover",
                        INGRESS,
                        &["declare_subscriber", "query"],
                        recovered.clone(),
                    ),
                    grant("recovered", EGRESS, &["put", "reply"], recovered),
                    // The agents' health: each stream's last sequence, so
                    // that a lost tail is counted.
                    grant(
                        "agents_health",
                        INGRESS,
                        &["declare_subscriber"],
                        agents_health.clone(),
                    ),
                    grant("agents_reported", EGRESS, &["put"], agents_health),
                ]
            }
            Role::Viewer => {
                let readable = vec![
                    keys::fused_all(mesh)?.into_string(),
                    keys::health_all(mesh)?.into_string(),
                    keys::truth_all(mesh)?.into_string(),
                    keys::calibration_all(mesh)?.into_string(),
                    keys::device_all(mesh)?.into_string(),
                ];
                vec![
                    grant(
                        "read",
                        INGRESS,
                        &["declare_subscriber", "query"],
                        readable.clone(),
                    ),
                    grant("receive", EGRESS, &["put", "reply"], readable),
                ]
            }
            Role::Admin => vec![grant("all", BOTH, &EVERY_MESSAGE, vec!["**".to_owned()])],
        };
        Ok(grants)
    }
}

fn grant(
    what: &'static str,
    flow: &'static [&'static str],
    messages: &'static [&'static str],
    key_exprs: Vec<String>,
) -> Grant {
    Grant {
        what,
        flow,
        messages,
        key_exprs,
    }
}

/// Where the publishers on `keys` keep their recovery caches and send
/// their heartbeats (zenoh-ext's `<key>/@adv/...`; a `**` does not reach
/// into a verbatim `@adv` chunk, so they need rules of their own).
fn recovery_keys(keys: &[String]) -> Vec<String> {
    keys.iter().map(|k| format!("{k}/@adv/**")).collect()
}

/// `softmesh/<site>/alive/*/<node>/*` and `.../*/<node>/*/*`: the
/// liveliness tokens `node` may declare (any host, any device, with or
/// without a description's tag), from the builder of a real token.
fn own_tokens(mesh: &Mesh, node: &str) -> Result<Vec<String>, SchemaError> {
    let all = keys::alive_all(mesh)?.into_string();
    let prefix = all.trim_end_matches("**");
    Ok(vec![
        format!("{prefix}*/{node}/*"),
        format!("{prefix}*/{node}/*/*"),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn policy() -> SitePolicy {
        let nodes = [
            "edge:sim",
            "edge:can",
            "fusion:brain",
            "viewer:laptop",
            "admin:ops",
        ]
        .iter()
        .map(|s| NodeIdentity::parse(s).unwrap())
        .collect();
        SitePolicy::new(Mesh::new("lab", None).unwrap(), nodes, ["sim".to_owned()]).unwrap()
    }

    /// The key expressions `cn` may use for `message` on `flow`.
    fn allowed(acl: &Value, cn: &str, flow: &str, message: &str) -> Vec<String> {
        let policy = acl["policies"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["subjects"][0] == cn)
            .unwrap_or_else(|| panic!("no policy for {cn}"));
        let ids: Vec<&Value> = policy["rules"].as_array().unwrap().iter().collect();
        let mut out = Vec::new();
        for rule in acl["rules"].as_array().unwrap() {
            let applies = ids.contains(&&rule["id"])
                && rule["flows"].as_array().unwrap().iter().any(|f| f == flow)
                && rule["messages"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|m| m == message);
            if applies {
                for k in rule["key_exprs"].as_array().unwrap() {
                    out.push(k.as_str().unwrap().to_owned());
                }
            }
        }
        out.sort();
        out
    }

    #[test]
    fn the_acl_denies_by_default_and_names_each_node_by_its_certificate() {
        let acl = policy().access_control().unwrap();
        assert_eq!(acl["enabled"], true);
        assert_eq!(acl["default_permission"], "deny");
        let subjects: Vec<&Value> = acl["subjects"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| &s["cert_common_names"][0])
            .collect();
        assert_eq!(
            subjects,
            [
                "edge.sim",
                "edge.can",
                "fusion.brain",
                "viewer.laptop",
                "admin.ops"
            ]
        );
        let ids: BTreeSet<&str> = acl["rules"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["id"].as_str().unwrap())
            .collect();
        assert_eq!(
            ids.len(),
            acl["rules"].as_array().unwrap().len(),
            "unique rule ids"
        );
    }

    #[test]
    fn an_edge_puts_raw_its_own_bus_and_health_and_truth_only_if_a_simulator() {
        let acl = policy().access_control().unwrap();
        assert_eq!(
            allowed(&acl, "edge.can", "ingress", "put"),
            [
                "softmesh/lab/bus/can",
                "softmesh/lab/bus/can/@adv/**",
                "softmesh/lab/health/can",
                "softmesh/lab/raw/**",
                "softmesh/lab/raw/**/@adv/**"
            ]
        );
        assert!(allowed(&acl, "edge.sim", "ingress", "put")
            .contains(&"softmesh/lab/truth/**".to_owned()));
        assert_eq!(
            allowed(&acl, "edge.can", "ingress", "liveliness_token"),
            ["softmesh/lab/alive/*/can/*", "softmesh/lab/alive/*/can/*/*"]
        );
        for message in ["declare_subscriber", "query"] {
            assert!(
                allowed(&acl, "edge.can", "ingress", message).is_empty(),
                "{message}"
            );
        }
        // It serves only its publishers' recovery caches and its devices'
        // descriptions.
        for message in ["declare_queryable", "reply"] {
            assert_eq!(
                allowed(&acl, "edge.can", "ingress", message),
                [
                    "softmesh/lab/bus/can/@adv/**",
                    "softmesh/lab/device/*",
                    "softmesh/lab/raw/**/@adv/**"
                ],
                "{message}"
            );
        }
        assert!(allowed(&acl, "edge.can", "egress", "put").is_empty());
    }

    #[test]
    fn fusion_reads_inputs_and_serves_fused_state_and_a_viewer_only_reads() {
        let acl = policy().access_control().unwrap();
        assert_eq!(
            allowed(&acl, "fusion.brain", "ingress", "declare_queryable"),
            ["softmesh/lab/calibration/*", "softmesh/lab/fused/**"]
        );
        assert_eq!(
            allowed(&acl, "fusion.brain", "egress", "put")
                .iter()
                .filter(|k| k.contains("/admin/"))
                .collect::<Vec<_>>(),
            ["softmesh/lab/admin/brain/calibration"],
            "only an admin's put of its own new calibration reaches it"
        );
        assert_eq!(
            allowed(&acl, "fusion.brain", "ingress", "put"),
            ["softmesh/lab/fused/**", "softmesh/lab/health/brain"]
        );
        assert_eq!(
            allowed(&acl, "fusion.brain", "egress", "put"),
            [
                "softmesh/lab/admin/brain/calibration",
                "softmesh/lab/bus/*",
                "softmesh/lab/bus/*/@adv/**",
                "softmesh/lab/health/*",
                "softmesh/lab/raw/**",
                "softmesh/lab/raw/**/@adv/**"
            ],
            "its inputs, the agents' health (their streams' last sequences) and an admin's calibration"
        );
        for message in ["put", "declare_queryable", "reply", "liveliness_token"] {
            assert!(
                allowed(&acl, "viewer.laptop", "ingress", message).is_empty(),
                "{message}"
            );
        }
        assert_eq!(
            allowed(&acl, "viewer.laptop", "ingress", "query"),
            [
                "softmesh/lab/calibration/*",
                "softmesh/lab/device/*",
                "softmesh/lab/fused/**",
                "softmesh/lab/health/*",
                "softmesh/lab/truth/**"
            ]
        );
        assert!(
            allowed(&acl, "fusion.brain", "ingress", "query")
                .contains(&"softmesh/lab/device/*".to_owned()),
            "fusion asks the agents for their devices' descriptions"
        );
        assert_eq!(allowed(&acl, "admin.ops", "ingress", "put"), ["**"]);
    }

    #[test]
    fn a_truth_publisher_must_be_an_edge_node_and_names_are_unique() {
        let mesh = Mesh::new("lab", None).unwrap();
        let viewer = vec![NodeIdentity::parse("viewer:v").unwrap()];
        assert!(SitePolicy::new(mesh.clone(), viewer, ["v".to_owned()]).is_err());
        let twice = vec![
            NodeIdentity::parse("edge:x").unwrap(),
            NodeIdentity::parse("viewer:x").unwrap(),
        ];
        assert_eq!(
            SitePolicy::new(mesh, twice, []),
            Err(IdentityError::Duplicate("x".into()))
        );
    }
}
