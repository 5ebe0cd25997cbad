//! Edge agent and fusion process on two of the project's own test hosts —
//! network namespaces joined by a veth pair — with a Zenoh router between
//! them (`softmesh router`, deploy/router.json5's role). The fused state is
//! queried from the edge's host, across the router.
//!
//! Skips, saying why, where network namespaces cannot be made (not root, no
//! `ip`, or the kernel refuses).

use std::process::Command;
use std::time::Duration;

use softmesh_tests::{bin, eventually, ip, temp_file, unique_site, Proc};

/// Two namespaces and a veth pair between them; removed on drop.
struct TestHosts {
    edge: String,
    fusion: String,
}

const EDGE_ADDR: &str = "169.254.71.1";
const FUSION_ADDR: &str = "169.254.71.2";

impl TestHosts {
    fn create() -> Result<Self, String> {
        let tag = format!("{}", std::process::id() % 100_000);
        let hosts = TestHosts {
            edge: format!("smedge{tag}"),
            fusion: format!("smfus{tag}"),
        };
        let (ve, vf) = (format!("sme{tag}"), format!("smf{tag}"));
        ip(&["netns", "add", &hosts.edge])?;
        ip(&["netns", "add", &hosts.fusion])?;
        ip(&["link", "add", &ve, "type", "veth", "peer", "name", &vf])?;
        ip(&["link", "set", &ve, "netns", &hosts.edge])?;
        ip(&["link", "set", &vf, "netns", &hosts.fusion])?;
        for (ns, dev, addr) in [
            (&hosts.edge, &ve, EDGE_ADDR),
            (&hosts.fusion, &vf, FUSION_ADDR),
        ] {
            ip(&["-n", ns, "addr", "add", &format!("{addr}/30"), "dev", dev])?;
            ip(&["-n", ns, "link", "set", dev, "up"])?;
            ip(&["-n", ns, "link", "set", "lo", "up"])?;
        }
        Ok(hosts)
    }

    /// `ip netns exec <ns> <bin> <args>` as a managed process.
    fn spawn(&self, ns: &str, name: &str, program: &std::path::Path, args: &[String]) -> Proc {
        let mut full = vec![
            "netns".to_owned(),
            "exec".to_owned(),
            ns.to_owned(),
            program.display().to_string(),
        ];
        full.extend(args.iter().cloned());
        Proc::spawn(name, std::path::Path::new("/usr/sbin/ip"), &full)
    }
}

impl Drop for TestHosts {
    fn drop(&mut self) {
        let _ = ip(&["netns", "del", &self.edge]);
        let _ = ip(&["netns", "del", &self.fusion]);
    }
}

#[test]
fn edge_and_fusion_on_two_hosts_talk_through_a_router() {
    let hosts = match TestHosts::create() {
        Ok(hosts) => hosts,
        Err(why) => {
            eprintln!("SKIPPED: network namespaces are not permitted here: {why}");
            return;
        }
    };
    let site = unique_site("netns");
    let router_endpoint = format!("tcp/{FUSION_ADDR}:7447");
    let mut router = hosts.spawn(
        &hosts.fusion,
        "router",
        &bin("softmesh"),
        &["router".into(), "--listen".into(), router_endpoint.clone()],
    );
    // Fusion and edge are Zenoh clients, which exit at once if the router is
    // not listening: wait for the line `softmesh router` prints once its
    // session is open (listeners bound), not a guessed delay; 60 s is many
    // times a router's start-up.
    assert!(
        router.wait_for_log("listening on", Duration::from_secs(60)),
        "the router did not start listening:\n{}",
        router.log()
    );
    let config = temp_file(
        "fusion.toml",
        &format!(
            "# Both namespaces share this machine's host name and /dev/shm: force the\n# network path, as between two real hosts.\ningest = \"zenoh\"\n[zenoh]\nmode = \"client\"\nconnect = [\"{router_endpoint}\"]\n[engine]\nsite = \"{site}\"\n[[engine.joints]]\ndevice = \"j1\"\n"
        ),
    );
    let _fusion = hosts.spawn(
        &hosts.fusion,
        "fusion",
        &bin("softmesh-fusion"),
        &["--config".into(), config.display().to_string()],
    );
    let _edge = hosts.spawn(
        &hosts.edge,
        "edge",
        &bin("softmesh-edge"),
        &[
            "--sim".into(),
            "joint".into(),
            "--site".into(),
            site.clone(),
            "--zenoh-mode".into(),
            "client".into(),
            "--zenoh-connect".into(),
            router_endpoint.clone(),
        ],
    );
    let key = format!("softmesh/{site}/fused/j1/pose");
    // Each query is retried until the pose is there (start-up, connections
    // and the first fused set, a few seconds here); 120 s is many times that.
    let answer = eventually(Duration::from_secs(120), || {
        let out = Command::new("ip")
            .args(["netns", "exec", &hosts.edge])
            .arg(bin("softmesh"))
            .args([
                "query",
                &key,
                "--json",
                // Ends as soon as the replies are in; a slow reply still counts.
                "--timeout",
                "10",
                "--zenoh-mode",
                "client",
                "--zenoh-connect",
                &router_endpoint,
            ])
            .output()
            .ok()?;
        let text = String::from_utf8_lossy(&out.stdout).into_owned();
        (out.status.success() && text.contains("\"softmesh.JointPose\"")).then_some(text)
    })
    .expect("the edge's host gets the fused pose from the fusion host through the router");
    // `query --json`: one {key, age_ns, message} object per reply.
    let reply: serde_json::Value = serde_json::from_str(answer.lines().next().unwrap()).unwrap();
    assert_eq!(reply["key"], key.as_str(), "{reply}");
    let pose = &reply["message"];
    let z = pose["position_m"][2].as_f64().unwrap();
    assert!(z > 0.03 && z < 0.08, "{pose}");
}
