//! `softmesh secure init`: a secured site's CA, node certificates and the
//! configs that use them (README, "Security").

mod certs;
mod files;

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use softmesh_schema::mesh::Mesh;
use softmesh_transport::security::{NodeIdentity, Role, SitePolicy};

pub use certs::{Issued, SiteCa};
pub use files::cert_files;

use crate::ToolError;

/// `softmesh secure ...`
#[derive(Debug, Subcommand)]
pub enum SecureCommand {
    /// Make a site CA (or keep the one in DIR), a certificate per node
    /// whose common name carries its role, and the router, edge, fusion and
    /// viewer configs that use them.
    ///
    /// Writes into DIR: ca.pem, ca.key (the CA: keep the key off the
    /// robots), router.pem/.key and router.json5 (TLS listener, mutual TLS,
    /// the roles as access control), and per node <role>-<name>.pem/.key
    /// with <role>-<name>.toml (edge, fusion) or .json5 (viewer, admin).
    /// Run again with the same DIR to issue new certificates under the
    /// same CA (rotation; see README, "Security").
    ///
    /// Example: softmesh secure init --site lab --out site/ --router-address 192.168.1.20
    ///   --node edge:robot-can --node fusion:brain --node viewer:laptop
    #[command(verbatim_doc_comment)]
    Init(InitArgs),
}

/// `softmesh secure init`
#[derive(Debug, Args)]
pub struct InitArgs {
    /// The site: every key is softmesh/<site>/...
    #[arg(long)]
    pub site: String,
    /// The mesh's domain, if it has one (keys softmesh.<domain>/<site>/...).
    #[arg(long)]
    pub domain: Option<String>,
    /// Directory to write into (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// A node of the site, ROLE:NAME (repeatable); ROLE is edge, fusion,
    /// viewer or admin, NAME the node name of its config.
    #[arg(long = "node", value_name = "ROLE:NAME", required = true)]
    pub nodes: Vec<String>,
    /// An edge node that may also publish ground truth (a simulator or a
    /// test rig; repeatable).
    #[arg(long = "truth", value_name = "NAME")]
    pub truth: Vec<String>,
    /// Host name or IP address nodes reach the router by (repeatable; all
    /// go into its certificate, the first into every config).
    #[arg(
        long = "router-address",
        value_name = "HOST",
        default_value = "localhost"
    )]
    pub router_addresses: Vec<String>,
    /// The router's TLS port.
    #[arg(long, default_value_t = 7447)]
    pub port: u16,
    /// Days the new certificates are valid.
    #[arg(long, default_value_t = 365, value_name = "DAYS")]
    pub valid_days: u32,
}

/// Runs `softmesh secure ...`.
pub fn run(command: SecureCommand) -> Result<(), ToolError> {
    match command {
        SecureCommand::Init(args) => {
            let written = init(&args)?;
            let mut out = std::io::stdout().lock();
            for path in written {
                writeln!(out, "{}", path.display())?;
            }
            Ok(())
        }
    }
}

/// `tls/<host>:<port>`, an IPv6 address in brackets.
pub fn tls_endpoint(host: &str, port: u16) -> String {
    match host.parse::<std::net::Ipv6Addr>() {
        Ok(_) => format!("tls/[{host}]:{port}"),
        Err(_) => format!("tls/{host}:{port}"),
    }
}

/// Writes the site's files; returns their paths in the order written.
pub fn init(args: &InitArgs) -> Result<Vec<PathBuf>, ToolError> {
    let usage = |e: &dyn std::fmt::Display| ToolError::Usage(e.to_string());
    let mesh = Mesh::new(&args.site, args.domain.as_deref()).map_err(|e| usage(&e))?;
    let nodes = args
        .nodes
        .iter()
        .map(|spec| NodeIdentity::parse(spec))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| usage(&e))?;
    let policy =
        SitePolicy::new(mesh.clone(), nodes, args.truth.iter().cloned()).map_err(|e| usage(&e))?;
    let router_host = args
        .router_addresses
        .first()
        .ok_or_else(|| ToolError::Usage("give at least one --router-address".into()))?;
    let endpoint = tls_endpoint(router_host, args.port);
    let layout = files::Layout {
        router_endpoint: &endpoint,
        out: &args.out,
    };
    std::fs::create_dir_all(&args.out).map_err(|e| file_error(&args.out, e))?;
    let mut written = Vec::new();
    let mut write = |name: &str, text: &str, secret: bool| -> Result<(), ToolError> {
        let path = args.out.join(name);
        write_file(&path, text, secret)?;
        written.push(path);
        Ok(())
    };
    let (ca_cert, ca_key) = (args.out.join("ca.pem"), args.out.join("ca.key"));
    let ca = if ca_cert.exists() && ca_key.exists() {
        SiteCa::load(&ca_cert, &ca_key)?
    } else {
        let ca = SiteCa::create(mesh.site().as_str(), args.valid_days.saturating_mul(10))?;
        write("ca.pem", ca.cert_pem(), false)?;
        write("ca.key", &ca.key_pem(), true)?;
        ca
    };
    let site = mesh.site().as_str();
    let router = ca.issue_router(site, &args.router_addresses, args.valid_days)?;
    write("router.pem", &router.cert_pem, false)?;
    write("router.key", &router.key_pem, true)?;
    write(
        "router.json5",
        &files::router_json5(&policy, &layout)?,
        false,
    )?;
    for node in policy.nodes() {
        let issued = ca.issue_node(&node.common_name(), site, i64::from(args.valid_days))?;
        let (cert, key) = cert_files(node);
        write(&cert, &issued.cert_pem, false)?;
        write(&key, &issued.key_pem, true)?;
        let stem = node.file_stem();
        match node.role {
            Role::Edge => write(
                &format!("{stem}.toml"),
                &files::edge_toml(&mesh, node, &layout),
                false,
            )?,
            Role::Fusion => write(
                &format!("{stem}.toml"),
                &files::fusion_toml(&mesh, node, &layout),
                false,
            )?,
            Role::Viewer | Role::Admin => write(
                &format!("{stem}.json5"),
                &files::client_json5(node, &layout),
                false,
            )?,
        }
    }
    Ok(written)
}

fn file_error(path: &Path, e: std::io::Error) -> ToolError {
    ToolError::File {
        path: path.to_owned(),
        detail: e.to_string(),
    }
}

/// Writes `text` to `path`; a `secret` (a private key) readable by its
/// owner only.
fn write_file(path: &Path, text: &str, secret: bool) -> Result<(), ToolError> {
    use std::os::unix::fs::OpenOptionsExt;
    let mut options = std::fs::OpenOptions::new();
    options.write(true).create(true).truncate(true);
    if secret {
        options.mode(0o600);
    }
    let mut file = options.open(path).map_err(|e| file_error(path, e))?;
    file.write_all(text.as_bytes())
        .map_err(|e| file_error(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `deploy/secure/`'s worked example, as deploy/README.md writes it.
    fn deploy_example(out: &Path) -> InitArgs {
        InitArgs {
            site: "lab".into(),
            domain: None,
            out: out.to_owned(),
            nodes: [
                "edge:robot-can",
                "fusion:brain",
                "viewer:laptop",
                "admin:ops",
            ]
            .map(String::from)
            .to_vec(),
            truth: vec![],
            router_addresses: vec!["192.168.1.20".into(), "brain.lab".into()],
            port: 7447,
            valid_days: 365,
        }
    }

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("softmesh-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    const EXAMPLE_CONFIGS: [&str; 5] = [
        "router.json5",
        "edge-robot-can.toml",
        "fusion-brain.toml",
        "viewer-laptop.json5",
        "admin-ops.json5",
    ];

    #[test]
    fn deploy_secure_holds_the_configs_secure_init_writes() {
        let dir = temp_dir("secure-example");
        init(&deploy_example(&dir)).unwrap();
        let deploy = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/secure");
        for name in EXAMPLE_CONFIGS {
            let written = std::fs::read_to_string(dir.join(name)).unwrap();
            // The example was written with `--out deploy/secure` from the
            // repository's root.
            let written = written.replace(&dir.display().to_string(), "deploy/secure");
            let committed = std::fs::read_to_string(deploy.join(name))
                .unwrap_or_else(|e| panic!("deploy/secure/{name}: {e}"));
            assert_eq!(
                committed, written,
                "deploy/secure/{name} is stale: regenerate it (deploy/README.md)"
            );
        }
        let edge = std::fs::read_to_string(dir.join("edge-robot-can.toml")).unwrap();
        let edge =
            softmesh_edge::config::RawAgentConfig::from_toml_str(&edge, Path::new("e")).unwrap();
        let edge = edge.zenoh.relative_to(&dir);
        let robot_can = NodeIdentity::parse("edge:robot-can").unwrap();
        assert_eq!(
            edge.check_secured_as(&robot_can),
            Ok(()),
            "the edge config is secured as written, with robot-can's certificate"
        );
        let fusion = std::fs::read_to_string(dir.join("fusion-brain.toml")).unwrap()
            + "[[engine.joints]]\ndevice = \"j1\"\n";
        let fusion = softmesh_fusion_service::config::RawServiceConfig::from_toml_str(
            &fusion,
            Path::new("f"),
        )
        .unwrap()
        .resolve(&dir)
        .expect("the fusion config resolves, secured, with a device added");
        assert!(fusion.zenoh.secured);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_second_init_keeps_the_ca_so_new_certificates_are_trusted_by_the_old_nodes() {
        let dir = temp_dir("secure-rotate");
        init(&deploy_example(&dir)).unwrap();
        let ca = std::fs::read_to_string(dir.join("ca.pem")).unwrap();
        let cert = std::fs::read_to_string(dir.join("edge-robot-can.pem")).unwrap();
        init(&deploy_example(&dir)).unwrap();
        assert_eq!(std::fs::read_to_string(dir.join("ca.pem")).unwrap(), ca);
        assert_ne!(
            std::fs::read_to_string(dir.join("edge-robot-can.pem")).unwrap(),
            cert,
            "the node's certificate is new"
        );
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(dir.join("edge-robot-can.key"))
            .unwrap()
            .permissions()
            .mode();
        assert_eq!(mode & 0o077, 0, "a private key is its owner's only");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn bad_node_specs_and_truth_publishers_are_usage_errors() {
        let dir = temp_dir("secure-bad");
        let mut args = deploy_example(&dir);
        args.nodes.push("pilot:x".into());
        assert!(matches!(init(&args), Err(ToolError::Usage(m)) if m.contains("pilot")));
        let mut args = deploy_example(&dir);
        args.truth.push("laptop".into());
        assert!(matches!(init(&args), Err(ToolError::Usage(_))));
        assert!(!dir.exists(), "nothing is written for refused arguments");
    }
}
