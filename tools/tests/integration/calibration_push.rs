//! A calibration pushed to a running fusion process (the simulated robot
//! behind a real edge agent, over Zenoh on loopback): served on
//! `calibration/<device>` before and after, every fresh fused message's
//! calibration id changes at one cycle boundary, and `?at=` queries of the
//! time before it answer with the old id.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use softmesh_fusion::calibration_version::VersionedCalibration;
use softmesh_schema::{decode_any, keys, AnyMessage, CalibrationId, FusedKind, Mesh, Quality};
use softmesh_transport::{
    now_ns, Publisher, Query, Subscriber, Transport, ZenohSettings, ZenohTransport,
};

use crate::record_support::free_endpoint;
use crate::refuse_live::{fusion_config_with, quality, start_agent, unique};

const OLD: &str = "fitted_from = \"old-run.mcap\"\n[joint]\npitch_diameter_m = 0.058\n";
const NEW: &str = "fitted_from = \"new-run.mcap\"\n[joint]\npitch_diameter_m = 0.0585\n";

fn calibration_of(message: &AnyMessage) -> Option<CalibrationId> {
    Some(match message {
        AnyMessage::JointPose(m) => m.calibration,
        AnyMessage::JointWrench(m) => m.calibration,
        AnyMessage::FingerShape(m) => m.calibration,
        AnyMessage::ContactState(m) => m.calibration,
        AnyMessage::GraspState(m) => m.calibration,
        AnyMessage::ChainPose(m) => m.calibration,
        _ => return None,
    })
}

/// The JSON description the fusion process serves for `device`.
fn served(
    zenoh: &ZenohTransport,
    mesh: &Mesh,
    device: &str,
    parameters: &str,
) -> serde_json::Value {
    let key = keys::calibration(mesh, device).unwrap();
    let replies = zenoh
        .get(&key, parameters, Duration::from_secs(10))
        .unwrap();
    assert_eq!(
        replies.answers.len(),
        1,
        "{key}?{parameters}: {:?}",
        replies.errors
    );
    assert_eq!(replies.answers[0].encoding, "application/json");
    serde_json::from_slice(&replies.answers[0].payload).unwrap()
}

#[test]
fn a_pushed_calibration_changes_every_fused_messages_id_at_one_cycle_and_the_past_keeps_the_old() {
    let (old, new) = (
        VersionedCalibration::from_toml(OLD).unwrap().id,
        VersionedCalibration::from_toml(NEW).unwrap().id,
    );
    let dir = std::env::temp_dir().join(unique("calpush"));
    std::fs::create_dir_all(&dir).unwrap();
    let old_file = dir.join("old.toml");
    std::fs::write(&old_file, OLD).unwrap();

    let mesh = Mesh::new(&unique("calp"), Some(&unique("d"))).unwrap();
    let (fusion_endpoint, client_endpoint) = (free_endpoint(), free_endpoint());
    let client = ZenohTransport::open(&ZenohSettings::loopback(
        vec![client_endpoint.clone()],
        vec![],
    ))
    .unwrap();
    let mut fused = client.subscriber(&keys::fused_all(&mesh).unwrap()).unwrap();
    let extra = format!("calibration_file = {:?}", old_file.to_str().unwrap());
    let config = fusion_config_with(&mesh, &fusion_endpoint, &client_endpoint, &extra);
    let stop = Arc::new(AtomicBool::new(false));
    let fusion = {
        let (config, stop) = (config.clone(), stop.clone());
        std::thread::spawn(move || softmesh_fusion_service::run(config, stop))
    };
    let agent = start_agent(&mesh, vec![fusion_endpoint, client_endpoint], 6.0);

    let mut heard: Vec<(String, AnyMessage)> = Vec::new();
    // Takes what has arrived, then pauses 5 ms: never waits for a silence.
    let mut collect = |heard: &mut Vec<(String, AnyMessage)>| {
        while let Some(envelope) = fused.try_recv().unwrap() {
            if let Ok(message) = decode_any(&envelope.payload) {
                heard.push((envelope.key, message));
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    // Cannot flake on time: waits (60 s deadline) for 1 s of j1 poses.
    let pose_key = keys::fused(&mesh, "j1", FusedKind::Pose).unwrap();
    let deadline = std::time::Instant::now() + Duration::from_secs(60);
    while heard.iter().filter(|(k, _)| k == pose_key.as_str()).count() < 100 {
        assert!(
            std::time::Instant::now() < deadline,
            "no poses: {}",
            heard.len()
        );
        collect(&mut heard);
    }
    let before = served(&client, &mesh, "j1", "");
    assert_eq!(before["calibration"], old.to_string());
    assert_eq!(before["fitted_from"], "old-run.mcap");
    assert_eq!(before["toml"], OLD);
    let pushed_at_ns = now_ns();

    let push_key = keys::calibration_push(&mesh, "fusion").unwrap();
    let refused = client.publisher(&push_key, "application/toml").unwrap();
    let pusher = client.publisher(&push_key, "application/toml").unwrap();
    assert!(
        client
            .wait_for_remote_subscriber(&push_key, Duration::from_secs(60))
            .unwrap(),
        "the fusion process subscribes to {push_key}"
    );
    refused.publish(b"[joint]\nactuators = 3\n").unwrap();
    // A new Zenoh publisher may drop its first puts until it has learnt of
    // the subscriber: pushed again (a no-op once in force) until the
    // fusion process serves it, while the agent runs (60 s deadline).
    let deadline = std::time::Instant::now() + Duration::from_secs(60);
    loop {
        pusher.publish(NEW.as_bytes()).unwrap();
        collect(&mut heard);
        if served(&client, &mesh, "j1", "")["calibration"] == new.to_string() {
            break;
        }
        assert!(
            std::time::Instant::now() < deadline && !agent.is_finished(),
            "the pushed calibration is put in force while samples flow"
        );
    }
    while !agent.is_finished() {
        collect(&mut heard);
    }
    collect(&mut heard);
    agent.join().unwrap().expect("the agent ran");
    let after = served(&client, &mesh, "gripper.finger_a", "");
    let past = served(&client, &mesh, "j1", &format!("at={pushed_at_ns}"));
    let toml = client
        .get(
            &keys::calibration(&mesh, "arm").unwrap(),
            "format=toml",
            Duration::from_secs(10),
        )
        .unwrap();

    // The fused state of the past, asked for now, carries the old id.
    let fresh: Vec<&(String, AnyMessage)> = heard
        .iter()
        .filter(|(_, m)| quality(m) == Some(Quality::Ok))
        .collect();
    let old_pose_t = fresh
        .iter()
        .filter(|(k, m)| k == pose_key.as_str() && calibration_of(m) == Some(old))
        .map(|(_, m)| m.stamp().timestamp_ns)
        .max()
        .expect("old poses");
    let state = client
        .get(
            &pose_key,
            &format!("at={old_pose_t};format=json"),
            Duration::from_secs(10),
        )
        .unwrap();
    stop.store(true, Ordering::Relaxed);
    fusion.join().unwrap().expect("fusion ran");

    let count = |id: CalibrationId| {
        fresh
            .iter()
            .filter(|(_, m)| calibration_of(m) == Some(id))
            .count()
    };
    assert_eq!(
        after["calibration"],
        new.to_string(),
        "the new one is served ({} fresh old, {} fresh new, {} heard)",
        count(old),
        count(new),
        heard.len()
    );
    assert_eq!(after["fitted_from"], "new-run.mcap");
    assert_eq!(
        past["calibration"],
        old.to_string(),
        "?at= before the push: the old one"
    );
    assert_eq!(toml.answers[0].payload, NEW.as_bytes());
    let past_pose =
        softmesh_schema::from_json_any(std::str::from_utf8(&state.answers[0].payload).unwrap())
            .unwrap();
    assert_eq!(calibration_of(&past_pose), Some(old));

    // Every fresh message has one of the two ids, and they change at one
    // cycle: every old one is stamped before every new one.
    let stamped = |id: CalibrationId| -> Vec<u64> {
        fresh
            .iter()
            .filter(|(_, m)| calibration_of(m) == Some(id))
            .map(|(_, m)| m.stamp().timestamp_ns)
            .collect()
    };
    let (olds, news) = (stamped(old), stamped(new));
    assert_eq!(olds.len() + news.len(), fresh.len(), "no other id");
    assert!(
        olds.len() > 100 && news.len() > 100,
        "{} old, {} new",
        olds.len(),
        news.len()
    );
    let (last_old, first_new) = (olds.iter().max().unwrap(), news.iter().min().unwrap());
    assert!(
        last_old < first_new,
        "the id changes at one cycle boundary: last old at {last_old}, first new at {first_new}"
    );
    for kind in ["pose", "wrench", "chain", "shape", "contact", "grasp"] {
        assert!(
            fresh
                .iter()
                .any(|(k, m)| k.ends_with(kind) && calibration_of(m) == Some(new)),
            "{kind} is fused with the new calibration"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
