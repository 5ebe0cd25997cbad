//! The configs `softmesh secure init` writes: the router's Zenoh JSON5
//! (TLS listener, mutual TLS, the site's access control), an edge or
//! fusion TOML per node and a Zenoh JSON5 per viewer or admin node.

use std::path::Path;

use serde_json::{json, Value};
use softmesh_schema::mesh::Mesh;
use softmesh_transport::security::{NodeIdentity, Role, SitePolicy};

/// Where the router is and where the files are, as the configs name them.
pub struct Layout<'a> {
    /// `tls/<host>:<port>`: what the router listens on and nodes connect to.
    pub router_endpoint: &'a str,
    /// The output directory as given: JSON5 configs (read by Zenoh, which
    /// takes paths from its working directory) name their files under it;
    /// TOML configs name them relative to themselves.
    pub out: &'a Path,
}

/// The file names of a node's certificate and key.
pub fn cert_files(node: &NodeIdentity) -> (String, String) {
    let stem = node.file_stem();
    (format!("{stem}.pem"), format!("{stem}.key"))
}

fn under(out: &Path, file: &str) -> String {
    out.join(file).display().to_string()
}

fn pretty(value: &Value) -> String {
    serde_json::to_string_pretty(value).unwrap_or_default()
}

/// `router.json5`.
pub fn router_json5(policy: &SitePolicy, layout: &Layout) -> Result<String, serde_json::Error> {
    let acl = policy
        .access_control()
        .map_err(|e| serde_json::Error::io(std::io::Error::other(e.to_string())))?;
    let out = layout.out;
    let config = json!({
        "mode": "router",
        "listen": { "endpoints": [layout.router_endpoint] },
        "scouting": {
            "multicast": { "enabled": false },
            "gossip": { "enabled": false },
        },
        "transport": { "link": {
            "protocols": ["tls"],
            "tls": {
                "root_ca_certificate": under(out, "ca.pem"),
                "listen_certificate": under(out, "router.pem"),
                "listen_private_key": under(out, "router.key"),
                "enable_mtls": true,
            },
        }},
        "access_control": acl,
    });
    Ok(format!(
        "// Zenoh router of the secured softmesh site {site:?}, written by\n\
         // `softmesh secure init` (README, \"Security\"). Run it from the directory\n\
         // the paths below are relative to:\n\
         //   softmesh router --config {config}\n\
         // TLS only, every client must present a certificate signed by the site's CA\n\
         // (mutual TLS), and the access control below denies every message its\n\
         // node's role does not grant (subjects are certificate common names).\n\
         {}\n",
        pretty(&config),
        site = policy.mesh().site().as_str(),
        config = under(out, "router.json5"),
    ))
}

/// The `[zenoh]` table of a secured edge or fusion node.
fn zenoh_table(node: &NodeIdentity, layout: &Layout) -> String {
    let (cert, key) = cert_files(node);
    format!(
        "# A secured node refuses to start unless it is a TLS client of the router\n\
         # with these files, listens on nothing and does not scout.\n\
         [zenoh]\n\
         secured = true\n\
         mode = \"client\"\n\
         connect = [\"{endpoint}\"]\n\
         listen = []\n\
         multicast_scouting = false\n\n\
         # PEM files relative to this file; {cert} has the common name {cn}.\n\
         [zenoh.tls]\n\
         root_ca = \"ca.pem\"\n\
         cert = \"{cert}\"\n\
         key = \"{key}\"\n",
        endpoint = layout.router_endpoint,
        cn = node.common_name(),
    )
}

fn scope_lines(mesh: &Mesh) -> String {
    match mesh.domain() {
        Some(domain) => format!(
            "site = \"{}\"\ndomain = \"{}\"\n",
            mesh.site().as_str(),
            domain.as_str()
        ),
        None => format!("site = \"{}\"\n", mesh.site().as_str()),
    }
}

/// `edge-<name>.toml`: the agent's identity and Zenoh settings; its
/// sources (`[[can]]`, `[[serial]]`, `[sim]`) are added by hand.
pub fn edge_toml(mesh: &Mesh, node: &NodeIdentity, layout: &Layout) -> String {
    format!(
        "# softmesh-edge {cn} of the secured site, written by `softmesh secure init`.\n\
         # Add its sources ([[can]], [[serial]] or [sim], see deploy/examples/), then\n\
         #   softmesh-edge --config {file}\n\n\
         {scope}\
         # The certificate's node name: the router grants health/<node>, bus/<node>\n\
         # and the liveliness tokens alive/*/<node>/* by it.\n\
         node = \"{name}\"\n\n\
         {zenoh}",
        cn = node.common_name(),
        file = under(layout.out, &format!("{}.toml", node.file_stem())),
        scope = scope_lines(mesh),
        name = node.node,
        zenoh = zenoh_table(node, layout),
    )
}

/// `fusion-<name>.toml`: the process's identity, Zenoh settings and site;
/// its devices (`[[engine.joints]]`, ...) are added by hand.
pub fn fusion_toml(mesh: &Mesh, node: &NodeIdentity, layout: &Layout) -> String {
    format!(
        "# softmesh-fusion {cn} of the secured site, written by `softmesh secure init`.\n\
         # Add its devices at the end ([[engine.joints]], ..., see deploy/fusion.toml), then\n\
         #   softmesh-fusion --config {file}\n\n\
         # The certificate's node name: the router grants health/<node> and the\n\
         # liveliness tokens alive/*/<node>/* by it.\n\
         node = \"{name}\"\n\n\
         {zenoh}\n\
         [engine]\n\
         {scope}",
        cn = node.common_name(),
        file = under(layout.out, &format!("{}.toml", node.file_stem())),
        name = node.node,
        zenoh = zenoh_table(node, layout),
        scope = scope_lines(mesh),
    )
}

/// `<role>-<name>.json5`: a Zenoh client config for a viewer or admin
/// node (Python's `zenoh.Config.from_file`, `softmesh watch --zenoh-config`).
pub fn client_json5(node: &NodeIdentity, layout: &Layout) -> String {
    let (cert, key) = cert_files(node);
    let out = layout.out;
    let config = json!({
        "mode": "client",
        "connect": { "endpoints": [layout.router_endpoint] },
        "scouting": { "multicast": { "enabled": false } },
        "transport": { "link": {
            "protocols": ["tls"],
            "tls": {
                "root_ca_certificate": under(out, "ca.pem"),
                "connect_certificate": under(out, &cert),
                "connect_private_key": under(out, &key),
                "enable_mtls": true,
            },
        }},
    });
    let what = match node.role {
        Role::Admin => "may do everything",
        _ => "may subscribe to and query fused/**, health/**, truth/**, nothing else",
    };
    format!(
        "// Zenoh client {cn} of the secured site, written by `softmesh secure init`:\n\
         // it {what}. Paths are relative to the working directory.\n\
         //   python: zenoh.open(zenoh.Config.from_file(\"{file}\"))\n\
         //   softmesh watch 'softmesh/<site>/fused/**' --zenoh-config {file} --zenoh-mode client\n\
         {}\n",
        pretty(&config),
        cn = node.common_name(),
        file = under(out, &format!("{}.json5", node.file_stem())),
    )
}
