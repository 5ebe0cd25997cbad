//! Zero-config fusion (issue 15): a fusion process with no device list
//! fuses the devices the agents describe and assembles the chain from the
//! joints' parents. Beside it, on the same site and the same samples, a
//! fusion process with the explicit device list; with the estimator that
//! keeps no state across sets (`joint_estimator = "derivative"`, no
//! pressure lag), every output the two make from the same inputs must be
//! bit for bit the same (stamps' source and sequence aside). A third joint,
//! child of j2, started later, appears in the chain; when its agent
//! stops, it goes degraded, then is dropped.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use softmesh_schema::codec::{self, AnyMessage};
use softmesh_schema::{keys, Health, InputRef, Quality};
use softmesh_tests::{
    bin, endpoint, eventually, free_port, spawn_fusion, temp_file, test_session, unique_site, Proc,
};
use softmesh_transport::{Discovery, PresenceEvent, Subscriber, Transport};

/// Two joints, j2 standing on j1 (the manipulator's order), base j1 heading
/// chain `arm`.
const TWO_JOINTS: &str = "seed = 3\n[manipulator]\ndevice = \"arm\"\n\
    [[manipulator.joints]]\ndevice = \"j1\"\nfirst_node = 1\nactuators = [\
    { mean_kpa = 20.0, sines = [{ amplitude_kpa = 15.0, period_s = 4.0, phase_rad = 0.0 }] },\
    { mean_kpa = 20.0 }, { mean_kpa = 20.0 }, { mean_kpa = 20.0 }]\n\
    [[manipulator.joints]]\ndevice = \"j2\"\nfirst_node = 5\nactuators = [\
    { mean_kpa = 20.0 }, { mean_kpa = 25.0, sines = [{ amplitude_kpa = 10.0, period_s = 3.0, phase_rad = 1.0 }] },\
    { mean_kpa = 20.0 }, { mean_kpa = 20.0 }]\n";

/// One joint, j3; its agent's `[[device]]` puts it on j2.
const THIRD_JOINT: &str = "seed = 4\n[manipulator]\ndevice = \"arm3\"\n\
    [[manipulator.joints]]\ndevice = \"j3\"\nfirst_node = 9\nactuators = [\
    { mean_kpa = 30.0 }, { mean_kpa = 20.0 }, { mean_kpa = 20.0 }, { mean_kpa = 20.0 }]\n";

/// Both fusion processes: the same estimator, no output on shared memory
/// (the two would publish on the same services).
fn fusion_config(site: &str, node: &str, zenoh: &str, devices: &str) -> String {
    format!(
        "node = \"{node}\"\npublish_iceoryx2 = false\n{zenoh}\n\
         [discovery]\ndrop_after_s = 2.0\n\
         [engine]\nsite = \"{site}\"\nsource = \"{node}\"\n\
         joint_estimator = \"derivative\"\npressure_lag_s = 0.0\n{devices}"
    )
}

fn agent(site: &str, port: u16, node: &str, sim: &str, devices: &str) -> Proc {
    let scenario = temp_file(&format!("{node}.toml"), sim);
    let config = temp_file(
        "edge.toml",
        &format!(
            "site = \"{site}\"\nnode = \"{node}\"\n[zenoh]\nconnect = [\"{}\"]\n\
             [sim]\nscenario_file = \"{}\"\n{devices}",
            endpoint(port),
            scenario.display()
        ),
    );
    Proc::spawn(
        node,
        &bin("softmesh-edge"),
        &["--config".into(), config.display().to_string()],
    )
}

/// A fused message reduced to what two processes fusing the same inputs
/// must agree on: its key, its inputs and its encoding with the stamp's
/// source and sequence blanked.
#[derive(Debug, Clone, PartialEq)]
struct Fused {
    key: String,
    source: String,
    inputs: Vec<InputRef>,
    quality: Quality,
    normalised: Vec<u8>,
    joints_in_chain: usize,
}

fn fused(key: &str, payload: &[u8]) -> Option<Fused> {
    let mut message = codec::decode_any(payload).ok()?;
    let source = message.stamp().source.clone();
    let blank = softmesh_schema::SourceId::new("x").unwrap();
    let (stamp, inputs, quality, joints_in_chain) = match &mut message {
        AnyMessage::JointPose(m) => (&mut m.stamp, &mut m.inputs, m.quality, 0),
        AnyMessage::JointWrench(m) => (&mut m.stamp, &mut m.inputs, m.quality, 0),
        AnyMessage::GraspState(m) => (&mut m.stamp, &mut m.inputs, m.quality, 0),
        AnyMessage::ChainPose(m) => (&mut m.stamp, &mut m.inputs, m.quality, m.joints.len()),
        _ => return None,
    };
    // A chain's or grasp's inputs are the process's own fused messages:
    // their source and sequences are the process's, not the samples'.
    for input in inputs.iter_mut().filter(|i| i.source == source) {
        input.source = blank.clone();
        input.sequence = 0;
    }
    let inputs = inputs.clone();
    stamp.source = blank;
    stamp.sequence = 0;
    Some(Fused {
        key: key.to_owned(),
        source: source.as_str().to_owned(),
        inputs,
        quality,
        normalised: message.encode().ok()?,
        joints_in_chain,
    })
}

/// How long one look at the outputs reads them: two fusion processes
/// publish without a pause, so "until none comes" would never end.
const DRAIN_FOR: Duration = Duration::from_millis(250);

/// The envelopes received so far, or for [`DRAIN_FOR`] at most.
fn received(outputs: &mut impl Subscriber, wait: Duration) -> Vec<softmesh_transport::Envelope> {
    let until = Instant::now() + DRAIN_FOR;
    let mut out = Vec::new();
    while Instant::now() < until {
        match outputs.recv_timeout(wait).unwrap() {
            Some(e) => out.push(e),
            None => break,
        }
    }
    out
}

/// Every fused message of process `source` received so far (for
/// [`DRAIN_FOR`] at most).
fn drain(outputs: &mut impl Subscriber, source: &str) -> Vec<Fused> {
    received(outputs, Duration::from_millis(5))
        .iter()
        .flat_map(|e| fused(&e.key, &e.payload).filter(|f| f.source == source))
        .collect()
}

#[test]
fn fusion_with_no_device_list_fuses_what_the_agents_describe_as_the_explicit_config_does() {
    let site = unique_site("zeroconfig");
    let port = free_port();
    let listed_devices = format!(
        "{}[[engine.chains]]\ndevice = \"arm\"\njoints = [\"j1\", \"j2\"]\n",
        "[[engine.joints]]\ndevice = \"j1\"\n[[engine.joints]]\ndevice = \"j2\"\n\
         [[engine.grippers]]\ndevice = \"gripper\"\n"
    );
    let auto = temp_file(
        "auto.toml",
        &fusion_config(
            &site,
            "auto",
            &format!("[zenoh]\nlisten = [\"{}\"]", endpoint(port)),
            "",
        ),
    );
    let listed = temp_file(
        "listed.toml",
        &fusion_config(
            &site,
            "listed",
            &format!("[zenoh]\nconnect = [\"{}\"]", endpoint(port)),
            &listed_devices,
        ),
    );
    let auto_fusion = spawn_fusion(&auto);
    let _listed = Proc::spawn(
        "listed",
        &bin("softmesh-fusion"),
        &["--config".into(), listed.display().to_string()],
    );
    let observer = test_session(&endpoint(port));
    let mut outputs = observer
        .subscriber(&keys::fused_all(&site).unwrap())
        .unwrap();
    let mut health = observer
        .subscriber(&keys::health(&site, "auto").unwrap())
        .unwrap();
    let j3_token: Arc<Mutex<Option<Instant>>> = Arc::default();
    let seen = j3_token.clone();
    let _watch = observer
        .watch(&keys::alive_all(&site).unwrap(), move |event| {
            if let PresenceEvent::Appeared(key) = event {
                let token = keys::parse_alive(key).unwrap();
                if token.device == "j3" && token.tag.is_some() {
                    seen.lock().unwrap().get_or_insert_with(Instant::now);
                }
            }
        })
        .unwrap();
    let _joints = agent(&site, port, "edge-joints", TWO_JOINTS, "");
    let _gripper = Proc::spawn(
        "edge-gripper",
        &bin("softmesh-edge"),
        &[
            "--config".into(),
            temp_file(
                "gripper.toml",
                &format!(
                    "site = \"{site}\"\nnode = \"edge-gripper\"\n[zenoh]\nconnect = [\"{}\"]\n\
                     [sim]\npreset = \"gripper\"\n",
                    endpoint(port)
                ),
            )
            .display()
            .to_string(),
        ],
    );

    // Phase 1: both processes fuse j1, j2, the chain and the grasp; pair
    // their outputs by key and inputs.
    let mut by_source: BTreeMap<String, BTreeMap<String, Fused>> = BTreeMap::new();
    let pairs = |by_source: &BTreeMap<String, BTreeMap<String, Fused>>| {
        let (Some(a), Some(l)) = (by_source.get("auto"), by_source.get("listed")) else {
            return Vec::new();
        };
        a.iter()
            .filter_map(|(k, f)| l.get(k).map(|g| (f.clone(), g.clone())))
            .collect::<Vec<_>>()
    };
    let kinds_paired = |pairs: &[(Fused, Fused)]| {
        [
            "/j1/pose",
            "/j2/pose",
            "/j2/wrench",
            "/arm/chain",
            "/gripper/grasp",
        ]
        .iter()
        .all(|k| pairs.iter().filter(|(a, _)| a.key.ends_with(k)).count() >= 20)
    };
    // Start-up of four processes and discovery take seconds here; 120 s
    // runs out only when a kind is never fused by both.
    let paired = eventually(Duration::from_secs(120), || {
        for e in received(&mut outputs, Duration::from_millis(20)) {
            if let Some(f) = fused(&e.key, &e.payload) {
                if f.quality == Quality::Ok {
                    by_source
                        .entry(f.source.clone())
                        .or_default()
                        .insert(format!("{} {:?}", f.key, f.inputs), f);
                }
            }
        }
        let pairs = pairs(&by_source);
        kinds_paired(&pairs).then_some(pairs)
    })
    .unwrap_or_else(|| {
        panic!(
            "both processes never fused every kind from the same inputs: {:?}",
            by_source
                .iter()
                .map(|(s, m)| (s, m.len()))
                .collect::<Vec<_>>()
        )
    });
    let differing: Vec<&(Fused, Fused)> = paired
        .iter()
        .filter(|(a, l)| a.normalised != l.normalised)
        .collect();
    assert!(
        differing.is_empty(),
        "{} of {} outputs fused from the same inputs differ, first: {:?}",
        differing.len(),
        paired.len(),
        differing.first()
    );
    println!(
        "zero-config vs explicit config: {} outputs from the same inputs, all bit-identical",
        paired.len()
    );

    // Phase 2: a third joint on j2 appears in the chain.
    let started = Instant::now();
    let third = agent(
        &site,
        port,
        "edge-third",
        THIRD_JOINT,
        "[[device]]\ndevice = \"j3\"\nparent = \"j2\"\n",
    );
    let (mut first_j3_pose, mut chain3) = (None, None);
    let grown = eventually(Duration::from_secs(120), || {
        for f in drain(&mut outputs, "auto") {
            if f.key.ends_with("/j3/pose") {
                first_j3_pose.get_or_insert_with(Instant::now);
            }
            if f.key.ends_with("/arm/chain") && f.joints_in_chain == 3 {
                chain3.get_or_insert(f);
            }
        }
        (first_j3_pose.is_some() && chain3.is_some()).then_some(())
    });
    assert!(
        grown.is_some(),
        "j3 is fused and the chain grows to j1, j2, j3"
    );
    let chain3 = chain3.expect("a chain of three");
    assert_eq!(chain3.inputs.len(), 3);
    let token_at = j3_token.lock().unwrap().expect("j3's token was seen");
    let fused_at = first_j3_pose.expect("j3 was fused");
    println!(
        "j3: agent started to token {:?}; token to first fused pose {:?}",
        token_at.duration_since(started),
        fused_at.saturating_duration_since(token_at)
    );
    for line in auto_fusion.log().lines().filter(|l| l.contains("j3")) {
        println!("  {line}");
    }

    // Phase 3: j3's agent stops: its pose goes degraded, then the device
    // is dropped (drop_after_s = 2) and the chain is j1, j2 again.
    drop(third);
    let degraded = eventually(Duration::from_secs(60), || {
        drain(&mut outputs, "auto")
            .into_iter()
            .find(|f| f.key.ends_with("/j3/pose") && f.quality == Quality::Degraded)
    });
    assert!(
        degraded.is_some(),
        "j3 goes degraded once its agent is gone"
    );
    let dropped = eventually(Duration::from_secs(60), || {
        let e = health.recv_timeout(Duration::from_millis(100)).unwrap()?;
        let report: Health = codec::decode(&e.payload).unwrap();
        let listed = |d: &str| report.stream(&format!("discovered.{d}")).is_some();
        (listed("j1") && listed("gripper") && !listed("j3")).then_some(report)
    });
    assert!(
        dropped.is_some(),
        "health lists j3 no more after drop_after"
    );
    let chain2 = eventually(Duration::from_secs(30), || {
        drain(&mut outputs, "auto")
            .into_iter()
            .find(|f| f.key.ends_with("/arm/chain") && f.quality == Quality::Ok)
    })
    .expect("the chain goes on without j3");
    assert_eq!(chain2.joints_in_chain, 2);
}
