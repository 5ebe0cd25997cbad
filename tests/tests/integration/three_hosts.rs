//! Edge agent, fusion process and a Python viewer on three of the project's
//! own test hosts that differ as real machines do: each has its own network
//! namespace (joined to the fusion host by a veth pair), its own UTS
//! namespace (its own host name) and its own mount namespace (a private
//! `/dev/shm` and iceoryx2 directory). A Zenoh router runs on the fusion
//! host. Every process runs on its default configuration — `ingest =
//! "auto"`, shared memory on — so the fusion process must see that the
//! edge's agent is on another host and take its joint over Zenoh.
//!
//! - The edge host replays the fault-injected candump log of
//!   `make_fault_candump.py`; the viewer host's Python client
//!   (`check_fault_trace.py`) checks every complete cycle's pose exactly.
//! - A second case adds a co-located agent (the simulated gripper, on the
//!   fusion host) beside the remote one; the fusion's health, read from the
//!   viewer host, names each device's route: the joint over Zenoh, the
//!   gripper over iceoryx2.
//!
//! Skips, saying why, where the namespaces cannot be made (not root, no
//! `ip` or `unshare`, or the kernel refuses).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

use serde_json::Value;
use softmesh_tests::{bin, eventually, ip, python, temp_file, unique_site, workspace, Proc};

const EDGE_ADDR: &str = "169.254.81.1";
/// The edge link's subnet (the viewer routes to the router's address on it).
const EDGE_NET: &str = "169.254.81.0/30";
const FUSION_EDGE_SIDE: &str = "169.254.81.2";
const VIEWER_ADDR: &str = "169.254.82.1";
const FUSION_VIEWER_SIDE: &str = "169.254.82.2";

/// One test host: a network namespace and the host name its processes see.
struct Host {
    netns: String,
    name: String,
}

/// Three hosts, edge and viewer each wired to fusion; removed on drop.
struct ThreeHosts {
    edge: Host,
    fusion: Host,
    viewer: Host,
}

impl ThreeHosts {
    fn create() -> Result<Self, String> {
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
    fn command(&self, host: &Host, program: &Path, args: &[String]) -> Command {
        let mut command = Command::new("ip");
        command.args(Self::ip_args(host, program, args));
        command
    }

    /// Like [`ThreeHosts::command`], as a managed process (killed on drop).
    fn spawn(&self, host: &Host, name: &str, program: &Path, args: &[String]) -> Proc {
        Proc::spawn(
            name,
            Path::new("/usr/sbin/ip"),
            &Self::ip_args(host, program, args),
        )
    }
}

impl Drop for ThreeHosts {
    fn drop(&mut self) {
        for h in [&self.edge, &self.fusion, &self.viewer] {
            let _ = ip(&["netns", "del", &h.netns]);
        }
    }
}

fn router_endpoint() -> String {
    format!("tcp/{FUSION_EDGE_SIDE}:7447")
}

/// The router and the fusion process on the fusion host, both defaults but
/// for the site, the router to connect to and `devices` (extra config).
fn start_fusion_host(hosts: &ThreeHosts, site: &str, devices: &str) -> (Proc, Proc) {
    let mut router = hosts.spawn(
        &hosts.fusion,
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
            "[zenoh]\nmode = \"client\"\nconnect = [\"{}\"]\n[engine]\nsite = \"{site}\"\n\
             history_s = 600\njoint_estimator = \"derivative\"\n{devices}",
            router_endpoint()
        ),
    );
    let mut fusion = hosts.spawn(
        &hosts.fusion,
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

fn fault_trace(dir: &Path, stem: &str) -> (PathBuf, PathBuf) {
    let (log, json) = (
        dir.join(format!("{stem}.log")),
        dir.join(format!("{stem}.json")),
    );
    let out = python(
        "make_fault_candump.py",
        &[log.to_str().unwrap(), json.to_str().unwrap(), "300"],
    );
    assert!(
        out.status.success(),
        "make_fault_candump.py failed (pip install -r tests/requirements.txt):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (log, json)
}

fn hosts_or_skip() -> Option<ThreeHosts> {
    match ThreeHosts::create() {
        Ok(hosts) => Some(hosts),
        Err(why) => {
            eprintln!("SKIPPED: test hosts of their own are not permitted here: {why}");
            None
        }
    }
}

#[test]
fn a_remote_agent_on_default_settings_is_fused_exactly_through_a_router() {
    let Some(hosts) = hosts_or_skip() else { return };
    let site = unique_site("threehosts");
    let (_router, fusion) =
        start_fusion_host(&hosts, &site, "[[engine.joints]]\ndevice = \"j1\"\n");
    let dir = temp_file("placeholder", "").parent().unwrap().to_owned();
    let (log, json) = fault_trace(&dir, &site);
    let mut edge = hosts.spawn(
        &hosts.edge,
        "edge",
        &bin("softmesh-edge"),
        &[
            "--replay-candump".into(),
            log.display().to_string(),
            "--site".into(),
            site.clone(),
            "--zenoh-mode".into(),
            "client".into(),
            "--zenoh-connect".into(),
            router_endpoint(),
        ],
    );
    let status = edge.wait(Duration::from_secs(300));
    assert!(
        status.is_some_and(|s| s.success()),
        "edge replay failed:\n{}",
        edge.log()
    );
    let script = workspace().join("tests/reference/check_fault_trace.py");
    let out = hosts
        .command(
            &hosts.viewer,
            Path::new("python3"),
            &[
                script.display().to_string(),
                router_endpoint(),
                site.clone(),
                json.display().to_string(),
            ],
        )
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let result: Value = serde_json::from_str(stdout.trim()).unwrap_or_else(|e| {
        panic!(
            "check_fault_trace.py printed no JSON ({e}):\n{stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    let trace: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let complete = trace["cycles"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["complete"] == true)
        .count() as u64;
    assert_eq!(
        result["exact"].as_u64(),
        Some(complete),
        "every complete cycle fused exactly, seen from the viewer's host: {result}\nfusion:\n{}",
        fusion.log()
    );
    assert_eq!(result["incomplete_fused"], Value::Array(vec![]), "{result}");
    assert!(out.status.success(), "{result}");
    assert!(
        fusion.log().contains("route=\"zenoh\"") && !fusion.log().contains("route=\"iceoryx2\""),
        "the remote agent's joint never went to shared memory:\n{}",
        fusion.log()
    );
}

#[test]
fn a_co_located_and_a_remote_agent_each_come_over_their_own_route() {
    let Some(hosts) = hosts_or_skip() else { return };
    let site = unique_site("threehostroutes");
    let devices = "[[engine.joints]]\ndevice = \"j1\"\n[[engine.grippers]]\ndevice = \"gripper\"\n";
    let (_router, fusion) = start_fusion_host(&hosts, &site, devices);
    let agent = |host: &Host, name: &str, preset: &str| {
        hosts.spawn(
            host,
            name,
            &bin("softmesh-edge"),
            &[
                "--sim".into(),
                preset.into(),
                "--site".into(),
                site.clone(),
                "--node".into(),
                name.into(),
                "--zenoh-mode".into(),
                "client".into(),
                "--zenoh-connect".into(),
                router_endpoint(),
            ],
        )
    };
    let _remote = agent(&hosts.edge, "edge-joint", "joint");
    let _local = agent(&hosts.fusion, "edge-gripper", "gripper");
    let key = format!("softmesh/{site}/health/fusion");
    // Health once a second; the routes settle within a reconcile or two of
    // the agents' tokens. 120 s is many times that.
    let routes = eventually(Duration::from_secs(120), || {
        let out = hosts
            .command(
                &hosts.viewer,
                &bin("softmesh"),
                &[
                    "watch".into(),
                    key.clone(),
                    "--json".into(),
                    "--count".into(),
                    "1".into(),
                    "--duration".into(),
                    "5".into(),
                    "--zenoh-mode".into(),
                    "client".into(),
                    "--zenoh-connect".into(),
                    router_endpoint(),
                ],
            )
            .output()
            .ok()?;
        let text = String::from_utf8_lossy(&out.stdout).into_owned();
        let line = text.lines().find(|l| l.contains("route."))?;
        let names: Vec<String> = line
            .split("\"name\":\"")
            .skip(1)
            .filter_map(|s| s.split('"').next())
            .filter(|n| n.starts_with("route.") && *n != "route.fallback")
            .map(str::to_owned)
            .collect();
        let good = |n: &str| {
            let v: Value = serde_json::from_str(line).ok()?;
            let streams = v["message"]["streams"]
                .as_array()
                .or(v["streams"].as_array())?
                .clone();
            streams
                .iter()
                .find(|s| s["name"] == n)
                .and_then(|s| s["good"].as_u64())
        };
        let fused = good("in.all").unwrap_or(0) > 0;
        (fused && names.len() == 2).then_some(names)
    })
    .unwrap_or_else(|| panic!("no health naming both routes:\n{}", fusion.log()));
    let mut routes = routes;
    routes.sort();
    assert_eq!(
        routes,
        ["route.gripper.iceoryx2", "route.j1.zenoh"],
        "the co-located gripper over shared memory, the remote joint over Zenoh"
    );
}
