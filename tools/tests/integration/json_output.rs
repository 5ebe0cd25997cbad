//! `watch --json` and `query --json` print one JSON object per line with the
//! message's `key`, its `age_ns` and the `message`, so messages of a
//! wildcard (j1 and j2) can be told apart; `query` prints a server's error
//! once.

use std::time::Duration;

use serde_json::Value;
use softmesh_schema::codec::encoding_name_of;
use softmesh_schema::{keys, FusedKind, KeyExpr, MessageKind};
use softmesh_transport::{
    now_ns, Fanout, MeshOutput, Query, QueryReply, ZenohSettings, ZenohTransport,
};

use crate::record_support::{free_endpoint, message, Watched};

fn listening_session(endpoint: &str) -> ZenohTransport {
    ZenohTransport::open(&ZenohSettings::loopback(vec![endpoint.to_owned()], vec![])).unwrap()
}

fn unique_site(what: &str) -> String {
    format!("{what}{}x{}", std::process::id(), now_ns() % 1_000_000)
}

fn lines(stdout: &[u8]) -> Vec<Value> {
    String::from_utf8_lossy(stdout)
        .lines()
        .map(|l| {
            serde_json::from_str(l).unwrap_or_else(|e| panic!("not one JSON object ({e}): {l}"))
        })
        .collect()
}

fn pose_reply(key: &KeyExpr, age_ns: u64) -> QueryReply {
    let pose = message(MessageKind::JointPose, 1_700_000_000_123_456_789, 3);
    QueryReply {
        key: key.to_string(),
        payload: pose.encode().unwrap(),
        encoding: encoding_name_of(MessageKind::JointPose),
        age_ns: Some(age_ns),
    }
}

#[test]
fn query_json_gives_each_reply_s_key_age_and_message_on_its_own_line() {
    let site = unique_site("qjson");
    let endpoint = free_endpoint();
    let zenoh = listening_session(&endpoint);
    let j1 = keys::fused(&site, "j1", FusedKind::Pose).unwrap();
    let j2 = keys::fused(&site, "j2", FusedKind::Pose).unwrap();
    let (a, b) = (j1.clone(), j2.clone());
    let _server = zenoh
        .serve(&keys::fused_all(&site).unwrap(), move |_| {
            Ok(vec![pose_reply(&a, 5_000), pose_reply(&b, 7_000)])
        })
        .unwrap();
    let pattern = format!("softmesh/{site}/fused/**");
    let out = Watched::spawn(&["query", &pattern, "--json", "--zenoh-connect", &endpoint])
        .wait(Duration::from_secs(60));
    assert!(out.status.success(), "{}", out.stderr);
    let mut got: Vec<(String, u64, String)> = lines(&out.stdout)
        .iter()
        .map(|l| {
            (
                l["key"].as_str().unwrap().to_owned(),
                l["age_ns"].as_u64().unwrap(),
                l["message"]["schema"].as_str().unwrap().to_owned(),
            )
        })
        .collect();
    got.sort();
    assert_eq!(
        got,
        [
            (j1.to_string(), 5_000, "softmesh.JointPose".to_owned()),
            (j2.to_string(), 7_000, "softmesh.JointPose".to_owned())
        ]
    );
}

#[test]
fn query_prints_a_server_s_error_once() {
    let site = unique_site("qerr");
    let endpoint = free_endpoint();
    let zenoh = listening_session(&endpoint);
    let _server = zenoh
        .serve(&keys::fused_all(&site).unwrap(), |_| {
            Err("nothing fused yet for the asked key".to_owned())
        })
        .unwrap();
    let pattern = format!("softmesh/{site}/fused/**");
    let out = Watched::spawn(&["query", &pattern, "--zenoh-connect", &endpoint])
        .wait(Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(1), "{}", out.stderr);
    assert_eq!(
        out.stderr
            .matches("nothing fused yet for the asked key")
            .count(),
        1,
        "{}",
        out.stderr
    );
}

#[test]
fn watch_json_gives_each_message_s_key_age_and_message_on_its_own_line() {
    let site = unique_site("wjson");
    let endpoint = free_endpoint();
    let zenoh = listening_session(&endpoint);
    let j1 = keys::fused(&site, "j1", FusedKind::Pose).unwrap();
    let j2 = keys::fused(&site, "j2", FusedKind::Pose).unwrap();
    let mut output = MeshOutput::new(
        softmesh_schema::Mesh::new(&site, None).unwrap(),
        Some(zenoh.clone()),
        None,
    );
    let pattern = format!("softmesh/{site}/fused/**");
    let mut watch = Watched::spawn(&[
        "watch",
        &pattern,
        "--json",
        "--count",
        "10",
        "--zenoh-connect",
        &endpoint,
    ]);
    assert!(
        watch.wait_for_line(Duration::from_secs(60), |l| l.starts_with("watching ")),
        "{}",
        watch.stderr()
    );
    for key in [&j1, &j2] {
        assert!(
            zenoh
                .wait_for_remote_subscriber(key, Duration::from_secs(60))
                .unwrap(),
            "watch subscribes to {key}"
        );
    }
    for seq in 0..5 {
        for key in [&j1, &j2] {
            let pose = message(MessageKind::JointPose, now_ns() - 1_000_000, seq);
            output.publish_any(key, &pose, Fanout::ZENOH).unwrap();
        }
    }
    let out = watch.wait(Duration::from_secs(60));
    assert!(out.status.success(), "{}", out.stderr);
    let lines = lines(&out.stdout);
    assert_eq!(lines.len(), 10, "{}", out.stderr);
    for key in [&j1, &j2] {
        let of_key: Vec<&Value> = lines.iter().filter(|l| l["key"] == key.as_str()).collect();
        assert_eq!(of_key.len(), 5, "{key}: {lines:?}");
        for line in of_key {
            assert_eq!(line["message"]["schema"], "softmesh.JointPose");
            // Stamped 1 ms before it was sent: at least 1 ms old when received.
            assert!(line["age_ns"].as_u64().unwrap() >= 1_000_000, "{line}");
        }
    }
}

#[test]
fn query_into_a_closed_pipe_ends_quietly() {
    let site = unique_site("qpipe");
    let endpoint = free_endpoint();
    let zenoh = listening_session(&endpoint);
    let j1 = keys::fused(&site, "j1", FusedKind::Pose).unwrap();
    let _server = zenoh
        .serve(&keys::fused_all(&site).unwrap(), move |_| {
            Ok(vec![pose_reply(&j1, 5_000)])
        })
        .unwrap();
    let pattern = format!("softmesh/{site}/fused/**");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_softmesh"))
        .args(["query", &pattern, "--json", "--zenoh-connect", &endpoint])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The reader goes away before the reply is written (as `| head` does).
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(
        !stderr.contains("panicked") && !stderr.contains("error"),
        "{stderr}"
    );
}
