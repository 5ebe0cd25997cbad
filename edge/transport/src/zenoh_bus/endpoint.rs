//! Zenoh endpoints checked before Zenoh sees them: an impossible address
//! (`tcp/999.1.1.1:7447`) is a configuration error with a reason, not a
//! session that fails later with Zenoh's own message.

use super::ZenohSettings;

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

impl ZenohSettings {
    /// Checks every `connect` and `listen` endpoint ([`check_endpoint`]);
    /// the first bad one with why.
    pub fn check_endpoints(&self) -> Result<(), BadEndpoint> {
        for endpoint in self.connect.iter().chain(&self.listen) {
            check_endpoint(endpoint).map_err(|why| BadEndpoint {
                endpoint: endpoint.clone(),
                why,
            })?;
        }
        Ok(())
    }
}

/// A Zenoh endpoint that cannot be right.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("bad Zenoh endpoint {endpoint:?}: {why}")]
pub struct BadEndpoint {
    /// The endpoint as written.
    pub endpoint: String,
    /// Why it cannot be right.
    pub why: String,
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
