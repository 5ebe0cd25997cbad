//! `softmesh view` on a running mesh (simulated robot, edge agent, fusion
//! process), read by a Foxglove WebSocket client written by others: the
//! `@foxglove/ws-protocol` client from npm, run with node, decoding the
//! protobuf schemas the server advertises. The `FrameTransforms` and
//! `SceneUpdate` it decodes carry the values of the fused state queried
//! over Zenoh at the same instant.
//!
//! The client's npm packages (tests/reference/foxglove/package.json, exact
//! versions) are installed under the target directory on first use
//! ([`softmesh_tests::node`]); the test fails, never skips, when node or
//! npm or the install fails.

use std::time::Duration;

use serde_json::Value;
use softmesh_schema::codec::{decode_any, AnyMessage};
use softmesh_schema::{keys, FusedKind};
use softmesh_tests::node::{install_foxglove_clients, run_foxglove_client};
use softmesh_tests::{
    bin, endpoint, free_port, spawn_fusion, temp_file, test_router, unique_site, Proc,
};
use softmesh_transport::Query;

fn fusion_config(site: &str, connect: &str) -> String {
    let devices = softmesh_tests::DEMO_ROBOT_DEVICES;
    format!(
        r#"
[zenoh]
connect = ["{connect}"]
[engine]
site = "{site}"
{devices}
"#
    )
}

/// Runs the client until it printed one message per `topic=wanted`.
fn client_messages(url: &str, wanted: &[&str]) -> Vec<Value> {
    let mut args = vec![url];
    args.extend_from_slice(wanted);
    args.push("180");
    let out = run_foxglove_client("client.cjs", &args);
    assert!(
        out.status.success(),
        "the Foxglove client failed ({}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

fn topic<'a>(messages: &'a [Value], name: &str) -> &'a Value {
    messages
        .iter()
        .find(|m| m["topic"] == name)
        .unwrap_or_else(|| panic!("no {name} message in {messages:?}"))
}

/// Foxglove time `{sec, nsec}` in ns.
fn time_ns(time: &Value) -> u64 {
    time["sec"].as_u64().unwrap() * 1_000_000_000 + time["nsec"].as_u64().unwrap()
}

fn number(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// The fused message of `device`/`kind` at exactly `t_ns`, over Zenoh.
fn fused_at(
    session: &softmesh_transport::ZenohTransport,
    site: &str,
    device: &str,
    kind: FusedKind,
    t_ns: u64,
) -> AnyMessage {
    let key = keys::fused(site, device, kind).unwrap();
    let replies = session
        .get(&key, &format!("at={t_ns}"), Duration::from_secs(10))
        .unwrap();
    let reply = replies
        .answers
        .first()
        .unwrap_or_else(|| panic!("no reply for {key} at {t_ns}: {:?}", replies.errors));
    decode_any(&reply.payload).unwrap()
}

#[test]
fn a_foxglove_client_decodes_frame_transforms_and_scene_updates_matching_the_fused_state() {
    install_foxglove_clients();
    let site = unique_site("foxglove");
    let port = free_port();
    let observer = test_router(port);
    let mesh_args = |extra: &[&str]| -> Vec<String> {
        let mut args: Vec<String> = extra.iter().map(|s| s.to_string()).collect();
        args.extend([
            "--site".into(),
            site.clone(),
            "--zenoh-connect".into(),
            endpoint(port),
        ]);
        args
    };
    let _edge = Proc::spawn(
        "edge",
        &bin("softmesh-edge"),
        &mesh_args(&["--sim", "demo"]),
    );
    let _fusion = spawn_fusion(&temp_file(
        "fusion.toml",
        &fusion_config(&site, &endpoint(port)),
    ));
    let foxglove_port = free_port();
    let mut view = Proc::spawn(
        "view",
        &bin("softmesh"),
        &mesh_args(&["view", "--port", &foxglove_port.to_string()]),
    );
    assert!(
        view.wait_for_log("foxglove server on", Duration::from_secs(60)),
        "softmesh view did not start:\n{}",
        view.log()
    );

    let messages = client_messages(
        &format!("ws://127.0.0.1:{foxglove_port}"),
        &[
            "/softmesh/transforms=j1/plate",
            "/softmesh/scene=gripper.finger_a/centreline",
        ],
    );

    let transforms = topic(&messages, "/softmesh/transforms");
    assert_eq!(transforms["schemaName"], "foxglove.FrameTransforms");
    let plate = transforms["message"]["transforms"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["child_frame_id"] == "j1/plate")
        .unwrap();
    let t_ns = time_ns(&plate["timestamp"]);
    let AnyMessage::JointPose(pose) = fused_at(&observer, &site, "j1", FusedKind::Pose, t_ns)
    else {
        panic!("j1/pose is not a JointPose")
    };
    assert_eq!(
        pose.stamp.timestamp_ns, t_ns,
        "the transform's time is the pose's stamp, to the ns"
    );
    let translation = &plate["translation"];
    for (axis, want) in ["x", "y", "z"].iter().zip(pose.position_m) {
        assert!(
            (number(&translation[axis]) - want).abs() < 1e-12,
            "j1/plate {axis}: {translation} vs {:?}",
            pose.position_m
        );
    }

    let scene = topic(&messages, "/softmesh/scene");
    assert_eq!(scene["schemaName"], "foxglove.SceneUpdate");
    let finger = scene["message"]["entities"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["id"] == "gripper.finger_a/centreline")
        .unwrap();
    let t_ns = time_ns(&finger["timestamp"]);
    let AnyMessage::FingerShape(shape) =
        fused_at(&observer, &site, "gripper.finger_a", FusedKind::Shape, t_ns)
    else {
        panic!("gripper.finger_a/shape is not a FingerShape")
    };
    assert_eq!(shape.stamp.timestamp_ns, t_ns);
    let points = finger["lines"][0]["points"].as_array().unwrap();
    assert_eq!(points.len(), shape.centreline_m.len());
    for (point, want) in points.iter().zip(&shape.centreline_m) {
        assert!(
            (number(&point["x"]) - want[0]).abs() < 1e-12,
            "{point} vs {want:?}"
        );
        assert!(
            (number(&point["y"]) - want[1]).abs() < 1e-12,
            "{point} vs {want:?}"
        );
    }
    assert_eq!(
        finger["lines"][0]["colors"].as_array().unwrap().len(),
        points.len(),
        "one contact colour per centreline point"
    );
}
