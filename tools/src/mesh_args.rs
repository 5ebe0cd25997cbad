//! Command-line options every mesh-facing subcommand shares: how to reach
//! the mesh over Zenoh.

use clap::Args;
use softmesh_schema::mesh::{choose_domain, DOMAIN_ENV};
use softmesh_schema::Mesh;
use softmesh_transport::{Discovery, ZenohArgs, ZenohSettings, ZenohTransport};

use crate::ToolError;

/// How long a command waits for an endpoint given with `--zenoh-connect`
/// to answer before it fails (rather than report "0 messages").
pub const CONNECT_WAIT: std::time::Duration = std::time::Duration::from_secs(10);

/// How to reach a softmesh mesh.
#[derive(Debug, Clone, Args)]
pub struct MeshArgs {
    /// Site segment of the keys.
    #[arg(long, default_value = "lab", global = true)]
    pub site: String,
    /// Domain of the mesh [default: $SOFTMESH_DOMAIN, else none]: with one,
    /// the keys are softmesh.<domain>/<site>/...
    #[arg(long, global = true)]
    pub domain: Option<String>,
    /// How to reach it over Zenoh. An endpoint that cannot be an address
    /// (`tcp/999.1.1.1:7447`) is refused (exit 2); with `--zenoh-connect`
    /// the command fails (exit 1) if no endpoint answers within 10 s.
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

impl MeshArgs {
    /// The mesh these options name: `--site`, and `--domain` else
    /// `$SOFTMESH_DOMAIN`.
    pub fn mesh(&self) -> Result<Mesh, ToolError> {
        let env = std::env::var(DOMAIN_ENV).ok();
        let domain = choose_domain(self.domain.as_deref(), None, env.as_deref());
        Mesh::new(&self.site, domain).map_err(|e| ToolError::Usage(e.to_string()))
    }

    /// The Zenoh settings these options describe.
    pub fn settings(&self) -> ZenohSettings {
        self.zenoh.settings()
    }

    /// Opens a Zenoh session on the mesh.
    pub fn open(&self) -> Result<ZenohTransport, ToolError> {
        let z = &self.zenoh;
        if z.connect.is_empty() && z.listen.is_empty() && !z.scouting && z.config_file.is_none() {
            return Err(ToolError::Usage(
                "no way to reach the mesh: pass --zenoh-connect ENDPOINT (e.g. tcp/127.0.0.1:7447), \
                 --zenoh-scouting, or --zenoh-config FILE"
                    .into(),
            ));
        }
        for endpoint in z.connect.iter().chain(&z.listen) {
            check_endpoint(endpoint).map_err(|why| {
                ToolError::Usage(format!("bad Zenoh endpoint {endpoint:?}: {why}"))
            })?;
        }
        let zenoh = ZenohTransport::open(&self.settings())?;
        if !z.connect.is_empty() && !zenoh.wait_for_link(CONNECT_WAIT) {
            return Err(ToolError::Unreachable {
                endpoints: z.connect.join(", "),
                waited_s: CONNECT_WAIT.as_secs_f64(),
            });
        }
        Ok(zenoh)
    }
}

/// Protocols whose address is `<host>:<port>`.
const HOST_PORT_PROTOCOLS: [&str; 5] = ["tcp", "udp", "tls", "quic", "ws"];

/// Checks a Zenoh endpoint `<protocol>/<address>[?<metadata>][#<config>]`
/// before Zenoh sees it: for tcp, udp, tls, quic and ws the address must be
/// `<host>:<port>` with a port number, and a host written as an IPv4 or
/// IPv6 address must be one (`999.1.1.1` is not). Other protocols pass.
pub fn check_endpoint(endpoint: &str) -> Result<(), String> {
    let Some((protocol, rest)) = endpoint.split_once('/') else {
        return Err("expected <protocol>/<address>, e.g. tcp/127.0.0.1:7447".into());
    };
    if !HOST_PORT_PROTOCOLS.contains(&protocol) {
        return Ok(());
    }
    let address = rest.split(['?', '#']).next().unwrap_or_default();
    let Some((host, port)) = address.rsplit_once(':') else {
        return Err(format!(
            "expected {protocol}/<host>:<port>, e.g. {protocol}/127.0.0.1:7447"
        ));
    };
    if port.parse::<u16>().is_err() {
        return Err(format!("port {port:?} is not a number from 0 to 65535"));
    }
    if let Some(v6) = host.strip_prefix('[').and_then(|h| h.strip_suffix(']')) {
        return v6
            .parse::<std::net::Ipv6Addr>()
            .map(|_| ())
            .map_err(|_| format!("{v6:?} is not an IPv6 address"));
    }
    if !host.is_empty() && host.chars().all(|c| c.is_ascii_digit() || c == '.') {
        return host
            .parse::<std::net::Ipv4Addr>()
            .map(|_| ())
            .map_err(|_| format!("{host:?} is not an IPv4 address"));
    }
    let hostname = |c: char| c.is_ascii_alphanumeric() || c == '-' || c == '.';
    if host.is_empty() || !host.chars().all(hostname) {
        return Err(format!("{host:?} is neither an IP address nor a host name"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::check_endpoint;

    #[test]
    fn endpoints_with_real_addresses_and_ports_pass() {
        for ok in [
            "tcp/127.0.0.1:7447",
            "tcp/0.0.0.0:0",
            "udp/[::1]:7447",
            "tcp/robot-can.local:7447",
            "tls/brain:7447?iface=eth0",
            "unixsock-stream//tmp/zenoh.sock",
        ] {
            assert_eq!(check_endpoint(ok), Ok(()), "{ok}");
        }
    }

    #[test]
    fn endpoints_with_impossible_addresses_or_ports_are_refused() {
        for (bad, why) in [
            ("tcp/999.1.1.1:7447", "not an IPv4 address"),
            ("tcp/127.0.0.1:99999", "not a number"),
            ("tcp/127.0.0.1", "expected tcp/<host>:<port>"),
            ("udp/[::g]:7447", "not an IPv6 address"),
            ("tcp/bad host:7447", "neither an IP address nor a host name"),
            ("127.0.0.1:7447", "expected <protocol>/<address>"),
        ] {
            let err = check_endpoint(bad).expect_err(bad);
            assert!(err.contains(why), "{bad}: {err}");
        }
    }
}
