//! End to end over Zenoh on loopback: `softmesh record` captures what a live
//! publisher sends (counting, not failing on, an undecodable payload), and
//! `softmesh replay` puts the same messages back on the mesh.

use std::collections::BTreeSet;
use std::time::{Duration, Instant};

use softmesh_schema::{keys, KeyExpr, MessageKind};
use softmesh_tools::record::read_recording_file;
use softmesh_transport::{
    now_ns, Fanout, MeshOutput, Publisher, Subscriber, Transport, ZenohSettings, ZenohTransport,
};

use crate::record_support::{free_endpoint, message, Watched};

fn listening_session(endpoint: &str) -> ZenohTransport {
    ZenohTransport::open(&ZenohSettings::loopback(vec![endpoint.to_owned()], vec![])).unwrap()
}

/// A site name no other test uses, so parallel tests never hear each other.
fn unique_site(what: &str) -> String {
    format!("{what}{}x{}", std::process::id(), now_ns() % 1_000_000)
}

/// Waits until `zenoh` routes `key` to a subscriber (of another session):
/// `false` if none has matched within `timeout`.
fn wait_matching(zenoh: &ZenohTransport, key: &KeyExpr, timeout: Duration) -> bool {
    zenoh
        .wait_for_remote_subscriber(key, timeout)
        .expect("matching probe")
}

/// `(messages, undecodable)` of a `softmesh record` progress line.
fn record_progress(line: &str) -> Option<(usize, u64)> {
    let rest = line.strip_prefix("recorded ")?;
    let messages = rest.split_whitespace().next()?.parse().ok()?;
    let undecodable = rest
        .split(", ")
        .find_map(|part| part.strip_suffix(" undecodable"))?
        .parse()
        .ok()?;
    Some((messages, undecodable))
}

#[test]
fn softmesh_record_captures_a_live_publisher_and_replay_republishes_it() {
    let site = unique_site("rec");
    let path = std::env::temp_dir().join(format!("softmesh-live-{site}.mcap"));
    let endpoint = free_endpoint();
    let zenoh = listening_session(&endpoint);
    // No --duration: the recording ends on Ctrl-C once it holds everything.
    let mut recorder = Watched::spawn(&[
        "record",
        "--output",
        path.to_str().unwrap(),
        "--site",
        &site,
        "--zenoh-connect",
        &endpoint,
    ]);

    let pose_key = keys::fused(&site, "j1", softmesh_schema::FusedKind::Pose).unwrap();
    let raw_key = keys::raw(&site, "j1", "a1").unwrap();
    let junk_key = keys::raw(&site, "j1", "junk").unwrap();
    let mut output = MeshOutput::new(
        softmesh_schema::Mesh::new(&site, None).unwrap(),
        Some(zenoh.clone()),
        None,
    );
    let garbage = zenoh.publisher(&junk_key, "x").unwrap();
    // Cannot flake: waits for the line the recorder prints once its
    // subscribers are declared and its Ctrl-C handler is set (well under a
    // second here; 60 s deadline) ...
    assert!(
        recorder.wait_for_line(Duration::from_secs(60), |l| l.starts_with("recording ")),
        "the recorder subscribes:\n{}",
        recorder.stderr()
    );
    // ... and then until this session routes every key published below to
    // those subscribers (Zenoh matching status, same deadline).
    for key in [&pose_key, &raw_key, &junk_key] {
        assert!(
            wait_matching(&zenoh, key, Duration::from_secs(60)),
            "the recorder's subscription reaches the publisher of {key}:\n{}",
            recorder.stderr()
        );
    }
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
        // Spreads the recording over time so the replay below is paced.
        std::thread::sleep(Duration::from_millis(20));
    }
    // Cannot flake: waits for the recorder's own progress line (one a
    // second) to count every message sent and the junk payload, 60 s
    // deadline; only then is the recording stopped.
    let everything = recorder.wait_for_line(Duration::from_secs(60), |line| {
        record_progress(line).is_some_and(|(n, junk)| n >= published.len() && junk >= 1)
    });
    recorder.interrupt();
    // Waits for the exit itself: the loop sees Ctrl-C within 0.1 s; 60 s deadline.
    let out = recorder.wait(Duration::from_secs(60));
    let stderr = out.stderr;
    assert!(out.status.success(), "softmesh record failed:\n{stderr}");
    assert!(
        everything,
        "the recorder's progress reaches {} messages:\n{stderr}",
        published.len()
    );
    assert!(
        stderr.contains("1 undecodable"),
        "the junk payload is counted:\n{stderr}"
    );

    let readout = read_recording_file(&path).unwrap();
    assert!(
        !readout.truncated,
        "a recording ended by Ctrl-C is finished"
    );
    assert_eq!(
        readout.messages.len(),
        published.len(),
        "every message sent is recorded once\n{stderr}"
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
    for p in &published {
        assert!(
            readout.messages.iter().any(|m| &m.message == p),
            "a message sent is missing from the recording"
        );
    }
    drop(output);
    drop(zenoh);

    let replay_endpoint = free_endpoint();
    let listener = listening_session(&replay_endpoint);
    let mut subscriber = listener
        .subscriber(&keys::fused_all(&site).unwrap())
        .unwrap();
    // --loop: passes repeat until Ctrl-C, so poses published before this
    // subscriber is discovered come again in a later pass.
    let mut replay = Watched::spawn(&[
        "replay",
        path.to_str().unwrap(),
        "--speed",
        "4",
        "--keys",
        &format!("softmesh/{site}/fused/**"),
        "--loop",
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
    // Cannot flake: collects until every recorded pose has come back (a
    // pass takes ~0.2 s, discovery well under a second); 120 s deadline.
    let deadline = Instant::now() + Duration::from_secs(120);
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
    replay.interrupt();
    // Waits for the exit itself: pacing sleeps watch Ctrl-C; 60 s deadline.
    let out = replay.wait(Duration::from_secs(60));
    let stderr = out.stderr;
    std::fs::remove_file(&path).unwrap();
    assert!(out.status.success(), "softmesh replay failed:\n{stderr}");
    assert_eq!(
        replayed, expected,
        "every recorded pose comes back\n{stderr}"
    );
}
