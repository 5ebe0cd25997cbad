//! The project's own test hosts: network namespaces joined by veth pairs,
//! each with its own host name (UTS namespace) and its own `/dev/shm` and
//! iceoryx2 directory (mount namespace), so processes on them differ as
//! real machines do. Needs root; [`hosts_or_skip`] says why where they
//! cannot be made.

use std::path::Path;
use std::process::Command;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

use crate::{bin, ip, temp_file, Proc};

/// The edge host's address on its link to the fusion host.
pub const EDGE_ADDR: &str = "169.254.81.1";
/// The edge link's subnet (the viewer routes to the router's address on it).
pub const EDGE_NET: &str = "169.254.81.0/30";
/// The fusion host's address on its link to the edge host.
pub const FUSION_EDGE_SIDE: &str = "169.254.81.2";
/// The viewer host's address on its link to the fusion host.
pub const VIEWER_ADDR: &str = "169.254.82.1";
/// The fusion host's address on its link to the viewer host.
pub const FUSION_VIEWER_SIDE: &str = "169.254.82.2";
/// The test process's address on its link to a host ([`ThreeHosts::wire_here`]).
pub const HERE_ADDR: &str = "169.254.83.1";
/// A host's address on its link to the test process.
pub const HOST_HERE_SIDE: &str = "169.254.83.2";

/// One test host: a network namespace and the host name its processes see.
pub struct Host {
    /// Its network namespace.
    pub netns: String,
    /// The host name its processes see.
    pub name: String,
}

/// Three hosts, edge and viewer each wired to fusion; removed on drop.
pub struct ThreeHosts {
    /// Beside the hardware.
    pub edge: Host,
    /// Runs fusion (and the router).
    pub fusion: Host,
    /// Where a user looks from.
    pub viewer: Host,
    /// What makes this set's namespace and link names unique.
    tag: String,
}

impl ThreeHosts {
    /// Makes the hosts and their links; `Err` (why) where the first
    /// namespace cannot be made. A failure past it panics.
    pub fn create() -> Result<Self, String> {
        static NEXT: AtomicU32 = AtomicU32::new(0);
        let tag = format!(
            "{}{}",
            std::process::id() % 10_000,
            NEXT.fetch_add(1, Ordering::Relaxed)
        );
        let host = |role: &str| Host {
            netns: format!("sm3{role}{tag}"),
            name: format!("{role}-host-{tag}"),
        };
        let hosts = ThreeHosts {
            edge: host("e"),
            fusion: host("f"),
            viewer: host("v"),
            tag: tag.clone(),
        };
        // The first namespace tells whether they can be made here at all;
        // past it, any failure is a failure of the test, not a skip.
        ip(&["netns", "add", &hosts.edge.netns])?;
        let fail = |e: String| -> ! { panic!("making the test hosts failed: {e}") };
        for h in [&hosts.fusion, &hosts.viewer] {
            ip(&["netns", "add", &h.netns]).unwrap_or_else(|e| fail(e));
        }
        for h in [&hosts.edge, &hosts.fusion, &hosts.viewer] {
            ip(&["-n", &h.netns, "link", "set", "lo", "up"]).unwrap_or_else(|e| fail(e));
        }
        for (other, addr, fusion_addr, side) in [
            (&hosts.edge, EDGE_ADDR, FUSION_EDGE_SIDE, "e"),
            (&hosts.viewer, VIEWER_ADDR, FUSION_VIEWER_SIDE, "v"),
        ] {
            let (near, far) = (format!("sm3{side}{tag}a"), format!("sm3{side}{tag}b"));
            ip(&["link", "add", &near, "type", "veth", "peer", "name", &far])
                .unwrap_or_else(|e| fail(e));
            ip(&["link", "set", &near, "netns", &other.netns]).unwrap_or_else(|e| fail(e));
            ip(&["link", "set", &far, "netns", &hosts.fusion.netns]).unwrap_or_else(|e| fail(e));
            for (ns, dev, a) in [
                (&other.netns, &near, addr),
                (&hosts.fusion.netns, &far, fusion_addr),
            ] {
                ip(&["-n", ns, "addr", "add", &format!("{a}/30"), "dev", dev])
                    .unwrap_or_else(|e| fail(e));
                ip(&["-n", ns, "link", "set", dev, "up"]).unwrap_or_else(|e| fail(e));
            }
        }
        // The viewer reaches the router on the fusion host's edge-side
        // address too: route it through the viewer's link.
        ip(&[
            "-n",
            &hosts.viewer.netns,
            "route",
            "add",
            EDGE_NET,
            "via",
            FUSION_VIEWER_SIDE,
        ])
        .unwrap_or_else(|e| fail(e));
        hosts.check_isolation().unwrap_or_else(|e| fail(e));
        Ok(hosts)
    }

    /// That a process on a host sees the host's own name and an empty
    /// `/dev/shm`: the namespaces really were made.
    fn check_isolation(&self) -> Result<(), String> {
        let out = self
            .command(
                &self.edge,
                Path::new("/bin/sh"),
                &["-c".into(), "hostname; ls -A /dev/shm | wc -l".into()],
            )
            .output()
            .map_err(|e| format!("cannot run ip netns exec unshare: {e}"))?;
        let text = String::from_utf8_lossy(&out.stdout);
        let mut lines = text.lines();
        if !out.status.success()
            || lines.next() != Some(self.edge.name.as_str())
            || lines.next() != Some("0")
        {
            return Err(format!(
                "a host of its own could not be made (UTS and mount namespaces): {text} {}",
                String::from_utf8_lossy(&out.stderr)
            ));
        }
        Ok(())
    }

    /// The `ip` arguments that run `program args` on `host`: in its network
    /// namespace, with its host name, a private tmpfs on `/dev/shm` and on
    /// iceoryx2's directory.
    fn ip_args(host: &Host, program: &Path, args: &[String]) -> Vec<String> {
        let mut full: Vec<String> = [
            "netns",
            "exec",
            &host.netns,
            "unshare",
            "--uts",
            "--mount",
            "--propagation",
            "private",
            "/bin/sh",
            "-c",
            "hostname \"$0\" && mount -t tmpfs softmesh-shm /dev/shm && \
             mkdir -p /tmp/iceoryx2 && mount -t tmpfs softmesh-iox2 /tmp/iceoryx2 && \
             exec \"$@\"",
            &host.name,
        ]
        .map(String::from)
        .to_vec();
        full.push(program.display().to_string());
        full.extend(args.iter().cloned());
        full
    }

    /// `program args` on `host` (see [`ThreeHosts::ip_args`]).
    pub fn command(&self, host: &Host, program: &Path, args: &[String]) -> Command {
        let mut command = Command::new("ip");
        command.args(Self::ip_args(host, program, args));
        command
    }

    /// Like [`ThreeHosts::command`], as a managed process (killed on drop).
    pub fn spawn(&self, host: &Host, name: &str, program: &Path, args: &[String]) -> Proc {
        Proc::spawn(
            name,
            Path::new("/usr/sbin/ip"),
            &Self::ip_args(host, program, args),
        )
    }
}

impl ThreeHosts {
    /// The edge host's end of its link to the fusion host.
    pub fn edge_link(&self) -> String {
        format!("sm3e{}a", self.tag)
    }

    /// Wires the test process itself to `host` by a veth pair
    /// ([`HERE_ADDR`] here, [`HOST_HERE_SIDE`] there), so a session in the
    /// test reaches the host's listeners. The pair goes with the host's
    /// namespace.
    pub fn wire_here(&self, host: &Host) -> Result<(), String> {
        let (here, there) = (format!("sm3r{}a", self.tag), format!("sm3r{}b", self.tag));
        ip(&["link", "add", &here, "type", "veth", "peer", "name", &there])?;
        ip(&["link", "set", &there, "netns", &host.netns])?;
        ip(&["addr", "add", &format!("{HERE_ADDR}/30"), "dev", &here])?;
        ip(&["link", "set", &here, "up"])?;
        ip(&[
            "-n",
            &host.netns,
            "addr",
            "add",
            &format!("{HOST_HERE_SIDE}/30"),
            "dev",
            &there,
        ])?;
        ip(&["-n", &host.netns, "link", "set", &there, "up"])
    }

    /// Drops one in `one_in` of the packets, at random, that `host` sends
    /// or receives on its interface `device` (an nftables rule in the host's
    /// namespace; `nft` from the nftables package, which `.ci/run`
    /// installs).
    pub fn drop_packets(&self, host: &Host, device: &str, one_in: u32) -> Result<(), String> {
        let rules = format!(
            "table inet softmesh_loss {{\n\
             chain out {{ type filter hook output priority 0; oifname \"{device}\" numgen random mod {one_in} 0 counter drop; }}\n\
             chain in {{ type filter hook input priority 0; iifname \"{device}\" numgen random mod {one_in} 0 counter drop; }}\n}}\n"
        );
        let mut child = Command::new("ip")
            .args(["netns", "exec", &host.netns, "nft", "-f", "-"])
            .stdin(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .map_err(|e| format!("cannot run ip netns exec nft: {e}"))?;
        use std::io::Write;
        child
            .stdin
            .take()
            .expect("piped stdin")
            .write_all(rules.as_bytes())
            .map_err(|e| format!("cannot write the nftables rules: {e}"))?;
        let out = child
            .wait_with_output()
            .map_err(|e| format!("nft did not end: {e}"))?;
        if out.status.success() {
            Ok(())
        } else {
            Err(format!(
                "nft -f (is nftables installed? apt-get install nftables): {}",
                String::from_utf8_lossy(&out.stderr).trim()
            ))
        }
    }
}

/// The router's endpoint on the fusion host (its edge-side address).
pub fn router_endpoint() -> String {
    format!("tcp/{FUSION_EDGE_SIDE}:7447")
}

impl ThreeHosts {
    /// The router and the fusion process on the fusion host, both on
    /// their defaults but for the site, the router to connect to and
    /// `engine` (more lines of the `[engine]` section: devices, settings).
    pub fn start_fusion_host(&self, site: &str, engine: &str) -> (Proc, Proc) {
        let mut router = self.spawn(
            &self.fusion,
            "router",
            &bin("softmesh"),
            &[
                "router".into(),
                "--listen".into(),
                "tcp/0.0.0.0:7447".into(),
            ],
        );
        assert!(
            router.wait_for_log("listening on", Duration::from_secs(60)),
            "the router did not start listening:\n{}",
            router.log()
        );
        let config = temp_file(
            "fusion.toml",
            &format!(
                "[zenoh]\nmode = \"client\"\nconnect = [\"{}\"]\n[engine]\nsite = \"{site}\"\n{engine}",
                router_endpoint()
            ),
        );
        let mut fusion = self.spawn(
            &self.fusion,
            "fusion",
            &bin("softmesh-fusion"),
            &["--config".into(), config.display().to_string()],
        );
        assert!(
            fusion.wait_for_log("fusion running", Duration::from_secs(120)),
            "fusion did not start:\n{}",
            fusion.log()
        );
        (router, fusion)
    }
}

impl ThreeHosts {
    /// Packets the rules of [`ThreeHosts::drop_packets`] on `host` dropped
    /// so far (both ways).
    pub fn dropped_packets(&self, host: &Host) -> Result<u64, String> {
        let out = Command::new("ip")
            .args([
                "netns",
                "exec",
                &host.netns,
                "nft",
                "list",
                "table",
                "inet",
                "softmesh_loss",
            ])
            .output()
            .map_err(|e| format!("cannot run ip netns exec nft: {e}"))?;
        if !out.status.success() {
            return Err(String::from_utf8_lossy(&out.stderr).trim().to_owned());
        }
        let text = String::from_utf8_lossy(&out.stdout);
        Ok(text
            .split("counter packets ")
            .skip(1)
            .filter_map(|rest| rest.split_whitespace().next()?.parse::<u64>().ok())
            .sum())
    }
}

impl Drop for ThreeHosts {
    fn drop(&mut self) {
        for h in [&self.edge, &self.fusion, &self.viewer] {
            let _ = ip(&["netns", "del", &h.netns]);
        }
    }
}

/// The hosts, or `None` (saying why) where namespaces cannot be made.
pub fn hosts_or_skip() -> Option<ThreeHosts> {
    match ThreeHosts::create() {
        Ok(hosts) => Some(hosts),
        Err(why) => {
            eprintln!("SKIPPED: test hosts of their own are not permitted here: {why}");
            None
        }
    }
}
