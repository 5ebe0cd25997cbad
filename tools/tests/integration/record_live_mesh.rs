//! End to end over Zenoh on loopback: `softmesh record` captures what a live
//! publisher sends (counting, not failing on, an undecodable payload), and
//! `softmesh replay` puts the same messages back on the mesh.

use std::collections::BTreeSet;
use std::net::TcpListener;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use softmesh_schema::{keys, MessageKind};
use softmesh_tools::record::read_recording_file;
use softmesh_transport::{
    now_ns, Fanout, MeshOutput, Publisher, Subscriber, Transport, ZenohSettings, ZenohTransport,
};

use crate::record_support::message;

fn free_endpoint() -> String {
    let port = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    format!("tcp/127.0.0.1:{port}")
}

fn listening_session(endpoint: &str) -> ZenohTransport {
    ZenohTransport::open(&ZenohSettings::loopback(vec![endpoint.to_owned()], vec![])).unwrap()
}

fn softmesh(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_softmesh"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// A site name no other test uses, so parallel tests never hear each other.
fn unique_site(what: &str) -> String {
    format!("{what}{}x{}", std::process::id(), now_ns() % 1_000_000)
}

#[test]
fn softmesh_record_captures_a_live_publisher_and_replay_republishes_it() {
    let site = unique_site("rec");
    let path = std::env::temp_dir().join(format!("softmesh-live-{site}.mcap"));
    let endpoint = free_endpoint();
    let zenoh = listening_session(&endpoint);
    let recorder = softmesh(&[
        "record",
        "--output",
        path.to_str().unwrap(),
        "--duration",
        "5",
        "--site",
        &site,
        "--zenoh-connect",
        &endpoint,
    ]);

    let pose_key = keys::fused(&site, "j1", softmesh_schema::FusedKind::Pose).unwrap();
    let raw_key = keys::raw(&site, "j1", "a1").unwrap();
    let mut output = MeshOutput::new(&site, Some(zenoh.clone()), None);
    let garbage = zenoh
        .publisher(&keys::raw(&site, "j1", "junk").unwrap(), "x")
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500)); // the recorder connects and subscribes
    let mut published = Vec::new();
    for seq in 0..40 {
        let t = now_ns();
        let pose = message(MessageKind::JointPose, t, seq);
        let sample = message(MessageKind::ActuatorSample, t, seq);
        output.publish_any(&pose_key, &pose, Fanout::ZENOH).unwrap();
        output
            .publish_any(&raw_key, &sample, Fanout::ZENOH)
            .unwrap();
        published.push(pose);
        published.push(sample);
        if seq == 10 {
            garbage.publish(b"not a softmesh message").unwrap();
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = recorder.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "softmesh record failed:\n{stderr}");
    assert!(
        stderr.contains("1 undecodable"),
        "the junk payload is counted:\n{stderr}"
    );

    let readout = read_recording_file(&path).unwrap();
    assert!(
        !readout.truncated,
        "a recording ended by --duration is finished"
    );
    assert!(
        readout.messages.len() >= published.len() * 9 / 10,
        "recorded {} of {} messages\n{stderr}",
        readout.messages.len(),
        published.len()
    );
    for m in &readout.messages {
        assert!(
            published.contains(&m.message),
            "recorded a message nobody sent"
        );
        assert_eq!(m.publish_time_ns, m.message.stamp().timestamp_ns);
        assert!(
            m.log_time_ns >= m.publish_time_ns,
            "received after it was stamped"
        );
    }
    drop(output);
    drop(zenoh);

    let replay_endpoint = free_endpoint();
    let listener = listening_session(&replay_endpoint);
    let mut subscriber = listener
        .subscriber(&keys::fused_all(&site).unwrap())
        .unwrap();
    let replay = softmesh(&[
        "replay",
        path.to_str().unwrap(),
        "--speed",
        "4",
        "--keys",
        &format!("softmesh/{site}/fused/**"),
        "--start-delay",
        "1.5",
        "--zenoh-connect",
        &replay_endpoint,
    ]);
    let expected: BTreeSet<u64> = readout
        .messages
        .iter()
        .filter(|m| m.message.kind() == MessageKind::JointPose)
        .map(|m| m.message.stamp().sequence)
        .collect();
    let mut replayed = BTreeSet::new();
    let deadline = Instant::now() + Duration::from_secs(20);
    while replayed.len() < expected.len() && Instant::now() < deadline {
        if let Some(envelope) = subscriber.recv_timeout(Duration::from_millis(200)).unwrap() {
            let msg = softmesh_schema::decode_any(&envelope.payload).unwrap();
            assert_eq!(
                envelope.key,
                pose_key.as_str(),
                "only the filtered topic is replayed"
            );
            replayed.insert(msg.stamp().sequence);
        }
    }
    let out = replay.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    std::fs::remove_file(&path).unwrap();
    assert!(out.status.success(), "softmesh replay failed:\n{stderr}");
    assert_eq!(
        replayed, expected,
        "every recorded pose comes back\n{stderr}"
    );
}
