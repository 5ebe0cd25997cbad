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
use std::time::Duration;

use serde_json::Value;
use softmesh_tests::hosts::{self, hosts_or_skip, Host};
use softmesh_tests::{bin, eventually, python, temp_file, unique_site, workspace};

/// The engine settings the exact check needs: every pose kept for `?at=`,
/// and the estimator `check_fault_trace.py` computes (the derivative one).
const EXACT: &str = "history_s = 600\njoint_estimator = \"derivative\"\n";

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

#[test]
fn a_remote_agent_on_default_settings_is_fused_exactly_through_a_router() {
    let Some(hosts) = hosts_or_skip() else { return };
    let site = unique_site("threehosts");
    let (_router, fusion) = hosts.start_fusion_host(
        &site,
        &format!("{EXACT}[[engine.joints]]\ndevice = \"j1\"\n"),
    );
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
            hosts::router_endpoint(),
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
            &softmesh_tests::python::python3(),
            &[
                script.display().to_string(),
                hosts::router_endpoint(),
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
    let (_router, fusion) = hosts.start_fusion_host(&site, &format!("{EXACT}{devices}"));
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
                hosts::router_endpoint(),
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
                    hosts::router_endpoint(),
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
