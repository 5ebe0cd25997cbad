//! The command line on another host: an edge agent simulating a joint on
//! the edge host, the router and fusion process on the fusion host (the
//! project's test hosts, `softmesh_tests::hosts`: own network, UTS and
//! mount namespaces, every process on its defaults), and `softmesh query`
//! run on the viewer host, as a user on a laptop would, gets the fused
//! pose across the router.
//!
//! Skips, saying why, where the namespaces cannot be made (not root, no
//! `ip` or `unshare`, or the kernel refuses).

use std::time::Duration;

use softmesh_tests::hosts::{self, hosts_or_skip, FUSION_VIEWER_SIDE};
use softmesh_tests::{bin, eventually, unique_site};

#[test]
fn softmesh_query_on_a_third_host_gets_the_pose_fused_across_a_router() {
    let Some(hosts) = hosts_or_skip() else { return };
    let site = unique_site("netns");
    let (_router, _fusion) = hosts.start_fusion_host(&site, "[[engine.joints]]\ndevice = \"j1\"\n");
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
            hosts::router_endpoint(),
        ],
    );
    let key = format!("softmesh/{site}/fused/j1/pose");
    let viewer_endpoint = format!("tcp/{FUSION_VIEWER_SIDE}:7447");
    // Each query is retried until the pose is there (start-up, connections
    // and the first fused set, a few seconds here); 120 s is many times that.
    let answer = eventually(Duration::from_secs(120), || {
        let out = hosts
            .command(
                &hosts.viewer,
                &bin("softmesh"),
                &[
                    "query".into(),
                    key.clone(),
                    "--json".into(),
                    // Ends as soon as the replies are in; a slow reply still counts.
                    "--timeout".into(),
                    "10".into(),
                    "--zenoh-mode".into(),
                    "client".into(),
                    "--zenoh-connect".into(),
                    viewer_endpoint.clone(),
                ],
            )
            .output()
            .ok()?;
        let text = String::from_utf8_lossy(&out.stdout).into_owned();
        (out.status.success() && text.contains("\"softmesh.JointPose\"")).then_some(text)
    })
    .expect("the viewer's host gets the fused pose from the fusion host through the router");
    // `query --json`: one {key, age_ns, message} object per reply.
    let reply: serde_json::Value = serde_json::from_str(answer.lines().next().unwrap()).unwrap();
    assert_eq!(reply["key"], key.as_str(), "{reply}");
    let pose = &reply["message"];
    assert_eq!(pose["quality"], "ok", "{pose}");
    let z = pose["position_m"][2].as_f64().unwrap();
    assert!(z > 0.03 && z < 0.08, "{pose}");
}
