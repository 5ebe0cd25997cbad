//! Re-fusing a recording made live reproduces the live fused messages: the
//! simulated robot behind a real edge agent, the real fusion process and a
//! recorder, over Zenoh on loopback (each its own session, like three
//! processes); then `refuse` of that recording with the same configuration
//! and calibration.
//!
//! How exact: every fresh (Quality::Ok) fused message the live process
//! published is re-fused with the same key, stamp time, inputs and values,
//! bit for bit; only the sequence numbers of fusion's own messages may
//! differ (the stamp's, and those of a chain's joint-pose inputs), because
//! they also count the Degraded re-emissions, which follow the host's
//! sweep times. Degraded re-emissions themselves are not compared.

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use softmesh_edge::agent::{run_agent, SourceSet};
use softmesh_edge::config::{RawAgentConfig, RawSim};
use softmesh_fusion_service::RawServiceConfig;
use softmesh_schema::{decode_any, keys, AnyMessage, Mesh, Quality};
use softmesh_tools::record::{read_recording, RecordedMessage, Recorder};
use softmesh_tools::refuse::refuse_recording;
use softmesh_transport::{now_ns, Subscriber, Transport, ZenohSettings, ZenohTransport};

use crate::record_support::free_endpoint;

/// Simulated seconds the robot runs.
const RUN_S: f64 = 4.0;

pub fn unique(what: &str) -> String {
    format!("{what}{}x{}", std::process::id(), now_ns() % 1_000_000)
}

fn fusion_config(
    mesh: &Mesh,
    listen: &str,
    recorder: &str,
) -> softmesh_fusion_service::ServiceConfig {
    fusion_config_with(mesh, listen, recorder, "")
}

/// The live fusion process's config (ingest over Zenoh, listening on
/// `listen`, connected to the recorder's session), `extra` top-level keys
/// added.
pub fn fusion_config_with(
    mesh: &Mesh,
    listen: &str,
    recorder: &str,
    extra: &str,
) -> softmesh_fusion_service::ServiceConfig {
    let text = format!(
        r#"{extra}
node = "fusion"
ingest = "zenoh"
publish_iceoryx2 = false
[zenoh]
listen = ["{listen}"]
connect = ["{recorder}"]
[engine]
site = "{site}"
domain = "{domain}"
{devices}
"#,
        devices = softmesh_tests::DEMO_ROBOT_DEVICES,
        site = mesh.site(),
        domain = mesh.domain().expect("a domain"),
    );
    RawServiceConfig::from_toml_str(&text, Path::new("live.toml"))
        .unwrap()
        .resolve(Path::new("."))
        .unwrap()
}

pub fn start_agent(
    mesh: &Mesh,
    connect: Vec<String>,
    run_s: f64,
) -> std::thread::JoinHandle<Result<(), String>> {
    let raw = RawAgentConfig {
        site: Some(mesh.site().to_string()),
        domain: mesh.domain().map(ToString::to_string),
        node: Some("edge-sim".into()),
        raw_on_zenoh: Some(true),
        zenoh: ZenohSettings::loopback(vec![], connect),
        sim: Some(RawSim {
            preset: Some("demo".into()),
            seed: Some(7),
            run_seed: Some(10),
            duration_s: Some(run_s),
            realtime: Some(true),
            scenario_file: None,
        }),
        ..RawAgentConfig::default()
    };
    let options = raw.options().unwrap();
    let sources: SourceSet = raw.sources(Path::new(".")).unwrap();
    std::thread::spawn(move || {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .map_err(|e| e.to_string())?;
        // The simulated run ends by itself; this bounds a stuck agent.
        let deadline = Instant::now() + Duration::from_secs_f64(run_s + 60.0);
        let shutdown = async move {
            while Instant::now() < deadline {
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
        };
        runtime
            .block_on(run_agent(options, sources, shutdown))
            .map(|_| ())
            .map_err(|e| e.to_string())
    })
}

/// Everything heard on the mesh until `done`, as `softmesh record` keeps it.
pub fn record_until<S: Subscriber>(
    subscribers: &mut [S],
    done: impl Fn() -> bool,
) -> Vec<(String, u64, AnyMessage)> {
    let mut heard = Vec::new();
    loop {
        let finished = done();
        for subscriber in subscribers.iter_mut() {
            while let Some(envelope) = subscriber.try_recv().unwrap() {
                if let Ok(message) = decode_any(&envelope.payload) {
                    heard.push((envelope.key, envelope.received_ns, message));
                }
            }
        }
        if finished {
            return heard;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// The fresh fused messages by (key, stamp time): each without its
/// sequence, and as it was.
type FreshFused = BTreeMap<(String, u64), (AnyMessage, AnyMessage)>;

fn fused_ok(messages: &[RecordedMessage]) -> FreshFused {
    messages
        .iter()
        .filter(|m| m.topic.contains("/fused/") && quality(&m.message) == Some(Quality::Ok))
        .map(|m| {
            let mut unsequenced = m.message.clone();
            set_sequence(&mut unsequenced, 0);
            let key = (m.topic.clone(), m.message.stamp().timestamp_ns);
            (key, (unsequenced, m.message.clone()))
        })
        .collect()
}

#[test]
fn refusing_a_live_recording_with_its_calibration_reproduces_every_fresh_fused_message() {
    let mesh = Mesh::new(&unique("refl"), Some(&unique("d"))).unwrap();
    let (fusion_endpoint, recorder_endpoint) = (free_endpoint(), free_endpoint());
    let recorder = ZenohTransport::open(&ZenohSettings::loopback(
        vec![recorder_endpoint.clone()],
        vec![],
    ))
    .unwrap();
    let mut subscribers: Vec<_> = [
        keys::raw_all(&mesh),
        keys::fused_all(&mesh),
        keys::truth_all(&mesh),
    ]
    .into_iter()
    .map(|key| recorder.subscriber(&key.unwrap()).unwrap())
    .collect();
    let config = fusion_config(&mesh, &fusion_endpoint, &recorder_endpoint);
    let stop = Arc::new(AtomicBool::new(false));
    let fusion = {
        let (config, stop) = (config.clone(), stop.clone());
        std::thread::spawn(move || softmesh_fusion_service::run(config, stop))
    };
    // The agent connects to both: its first samples reach fusion and the
    // recorder alike (checked below).
    let agent = start_agent(&mesh, vec![fusion_endpoint, recorder_endpoint], RUN_S);
    let heard = record_until(&mut subscribers, || agent.is_finished());
    agent.join().unwrap().expect("the agent ran");
    stop.store(true, Ordering::Relaxed);
    fusion.join().unwrap().expect("fusion ran");

    let mut writer = Recorder::new(Cursor::new(Vec::new())).unwrap();
    for (topic, received, message) in &heard {
        writer.record(topic, *received, message).unwrap();
    }
    let live = read_recording(&writer.finish().unwrap().0.into_inner()).unwrap();
    let (bytes, stats) = refuse_recording(&config, &live.messages).unwrap();
    let refused = read_recording(&bytes).unwrap();
    assert_eq!(stats.refused, 0, "every recorded raw payload is fusable");

    let (live_ok, refused_ok) = (fused_ok(&live.messages), fused_ok(&refused.messages));
    // The comparison needs every raw sample the live fusion used: name the
    // ones the recorder missed rather than report a false difference.
    let recorded_raw: std::collections::BTreeSet<(String, u64)> = live
        .messages
        .iter()
        .filter(|m| m.topic.contains("/raw/"))
        .map(|m| {
            (
                m.message.stamp().source.to_string(),
                m.message.stamp().sequence,
            )
        })
        .collect();
    let missed = live_ok
        .values()
        .flat_map(|(m, _)| raw_inputs(m))
        .filter(|input| !recorded_raw.contains(input))
        .count();
    assert_eq!(
        missed, 0,
        "the recorder missed raw samples the live fusion used: the recording is incomplete"
    );
    assert!(
        live_ok.len() > 200,
        "the live run fused: {} fresh messages",
        live_ok.len()
    );
    let same_sequence = live_ok
        .iter()
        .filter(|(key, (_, live))| refused_ok.get(*key).is_some_and(|(_, again)| again == live))
        .count();
    eprintln!(
        "live: {} messages recorded, {} fresh fused; re-fused: {} fresh fused, {} of them \
         identical with their sequence",
        live.messages.len(),
        live_ok.len(),
        refused_ok.len(),
        same_sequence
    );
    let mut differing = Vec::new();
    for (key, (message, _)) in &live_ok {
        match refused_ok.get(key) {
            Some((again, _)) if again == message => {}
            Some((again, _)) => {
                differing.push(format!("{key:?}: live {message:?}\nrefused {again:?}"))
            }
            None => differing.push(format!("{key:?}: not re-fused")),
        }
    }
    assert!(
        differing.is_empty(),
        "{} of {} live fresh messages are not reproduced; first: {}",
        differing.len(),
        live_ok.len(),
        differing[0]
    );
    // And nothing extra: every fresh re-fused message of the span the
    // live fusion was recorded over is one the live process published.
    let first = live_ok.keys().map(|(_, t)| *t).min().unwrap();
    let last = live_ok.keys().map(|(_, t)| *t).max().unwrap();
    let extra = refused_ok
        .keys()
        .filter(|(_, t)| (first..=last).contains(t))
        .filter(|k| !live_ok.contains_key(*k))
        .count();
    assert_eq!(
        extra, 0,
        "re-fusion makes no fresh message live fusion did not"
    );
}

pub fn quality(message: &AnyMessage) -> Option<Quality> {
    Some(match message {
        AnyMessage::JointPose(m) => m.quality,
        AnyMessage::JointWrench(m) => m.quality,
        AnyMessage::FingerShape(m) => m.quality,
        AnyMessage::ContactState(m) => m.quality,
        AnyMessage::GraspState(m) => m.quality,
        AnyMessage::ChainPose(m) => m.quality,
        _ => return None,
    })
}

/// The (source, sequence) of the raw samples a fused message names.
fn raw_inputs(message: &AnyMessage) -> Vec<(String, u64)> {
    let inputs = match message {
        AnyMessage::JointPose(m) => &m.inputs,
        AnyMessage::JointWrench(m) => &m.inputs,
        AnyMessage::FingerShape(m) => &m.inputs,
        AnyMessage::ContactState(m) => &m.inputs,
        AnyMessage::GraspState(m) => &m.inputs,
        _ => return Vec::new(),
    };
    inputs
        .iter()
        .map(|i| (i.source.to_string(), i.sequence))
        .collect()
}

/// Sets the sequence of a fused message's stamp, and of the inputs that
/// are fused messages themselves (a chain's joint poses), to `sequence`.
fn set_sequence(message: &mut AnyMessage, sequence: u64) {
    let (stamp, inputs) = match message {
        AnyMessage::JointPose(m) => (&mut m.stamp, &mut m.inputs),
        AnyMessage::JointWrench(m) => (&mut m.stamp, &mut m.inputs),
        AnyMessage::FingerShape(m) => (&mut m.stamp, &mut m.inputs),
        AnyMessage::ContactState(m) => (&mut m.stamp, &mut m.inputs),
        AnyMessage::GraspState(m) => (&mut m.stamp, &mut m.inputs),
        AnyMessage::ChainPose(m) => (&mut m.stamp, &mut m.inputs),
        _ => return,
    };
    for input in inputs.iter_mut().filter(|i| i.source == stamp.source) {
        input.sequence = sequence;
    }
    stamp.sequence = sequence;
}
