//! The simulated robot, the edge agent and the fusion process as separate
//! processes; a Python client using only the eclipse-zenoh package queries
//! the fused state as JSON, and every value it gets is within the
//! documented accuracy of the simulator's ground truth (README, "Accuracy").

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use serde_json::Value;
use softmesh_schema::codec::{decode_any, AnyMessage};
use softmesh_schema::keys::{self, ParsedKey};
use softmesh_schema::{KeyExpr, ResistanceSample};
use softmesh_tests::{
    endpoint, free_port, python, spawn_fusion, spawn_sim_edge, temp_file, test_router, unique_site,
};
use softmesh_transport::{Subscriber, Transport};

/// Documented accuracy bounds of one estimate (README, "Accuracy").
const POSITION_M: f64 = 0.005;
const CHAIN_TIP_M: f64 = 0.010;
const FORCE_N: f64 = 20.0;
const TORQUE_NM: f64 = 0.6;
const FINGER_TIP_M: f64 = 0.010;
const SIZE_FRACTION: f64 = 0.30;

/// R0 per segment of each finger: the mean of its first samples, while the
/// gripper is open at zero pressure (a tare, as on real hardware).
fn tare(raw: &mut impl Subscriber) -> BTreeMap<String, Vec<f64>> {
    let mut sums: BTreeMap<String, (Vec<f64>, u32)> = BTreeMap::new();
    // A slow machine delays the first samples by seconds, not minutes.
    let deadline = Instant::now() + Duration::from_secs(120);
    while Instant::now() < deadline && sums.values().map(|s| s.1).min().unwrap_or(0) < 8
        || sums.len() < 2
    {
        assert!(Instant::now() < deadline, "no finger samples to tare on");
        let Some(e) = raw.recv_timeout(Duration::from_millis(100)).unwrap() else {
            continue;
        };
        let Ok(ParsedKey::Raw { sensor, .. }) = KeyExpr::parse(&e.key) else {
            continue;
        };
        let sample: ResistanceSample = softmesh_schema::codec::decode(&e.payload).unwrap();
        if sample.pressure_pa.abs() > 500.0 {
            continue;
        }
        let entry = sums
            .entry(sensor)
            .or_insert_with(|| (vec![0.0; sample.resistances_ohm.len()], 0));
        for (s, &r) in entry.0.iter_mut().zip(&sample.resistances_ohm) {
            *s += f64::from(r);
        }
        entry.1 += 1;
    }
    sums.into_iter()
        .map(|(sensor, (sum, n))| (sensor, sum.iter().map(|s| s / f64::from(n)).collect()))
        .collect()
}

fn calibration_toml(tared: &BTreeMap<String, Vec<f64>>) -> String {
    tared
        .iter()
        .map(|(name, r0)| {
            let list: Vec<String> = r0.iter().map(|r| format!("{r}")).collect();
            format!(
                "[[finger.sensor]]\nname = \"{name}\"\nr0_ohm = [{}]\n",
                list.join(", ")
            )
        })
        .collect()
}

fn fusion_config(site: &str, listen: &str) -> String {
    let devices = softmesh_tests::DEMO_ROBOT_DEVICES;
    format!(
        r#"
calibration_file = "calibration.toml"
[zenoh]
connect = ["{listen}"]
[engine]
site = "{site}"
{devices}
"#
    )
}

fn truth_at<'a>(
    truth: &'a BTreeMap<String, Vec<AnyMessage>>,
    key: &str,
    t_ns: u64,
) -> Option<&'a AnyMessage> {
    truth
        .get(key)?
        .iter()
        .min_by_key(|m| m.stamp().timestamp_ns.abs_diff(t_ns))
        .filter(|m| m.stamp().timestamp_ns.abs_diff(t_ns) <= 15_000_000)
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// Every fused output of the demo robot, as `device/kind`.
const EVERY_KIND: &[&str] = &[
    "arm/chain",
    "gripper/grasp",
    "gripper.finger_a/contact",
    "gripper.finger_a/shape",
    "gripper.finger_b/shape",
    "j1/pose",
    "j1/wrench",
    "j2/pose",
    "j2/wrench",
];

/// `device/kind` as it ends a fused key: `fused/device/kind`.
fn fused_suffix(device_kind: &str) -> String {
    format!("fused/{device_kind}")
}

fn distance(a: &[f64], b: &Value) -> f64 {
    a.iter()
        .enumerate()
        .map(|(i, x)| (x - f(&b[i])).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn a_python_zenoh_client_gets_fused_json_within_the_documented_accuracy_of_truth() {
    let site = unique_site("pyclient");
    let port = free_port();
    // The test's own session is the router every process connects to: the
    // edge runs first (the tare needs its samples), fusion joins later.
    let observer = test_router(port);
    let mut raw = observer
        .subscriber(&keys::raw_device_all(&site, "gripper").unwrap())
        .unwrap();
    let mut truth_sub = observer
        .subscriber(&keys::truth_all(&site).unwrap())
        .unwrap();
    let _edge = spawn_sim_edge("demo", &site, port);
    let tared = tare(&mut raw);
    let config = temp_file("fusion.toml", &fusion_config(&site, &endpoint(port)));
    std::fs::write(
        config.with_file_name("calibration.toml"),
        calibration_toml(&tared),
    )
    .unwrap();
    let _fusion = spawn_fusion(&config);

    let mut truth: BTreeMap<String, Vec<AnyMessage>> = BTreeMap::new();
    let collect_truth = |sub: &mut dyn FnMut() -> Option<softmesh_transport::Envelope>,
                         truth: &mut BTreeMap<String, Vec<AnyMessage>>| {
        while let Some(e) = sub() {
            if let (Ok(ParsedKey::Truth { device, what, .. }), Ok(m)) =
                (KeyExpr::parse(&e.key), decode_any(&e.payload))
            {
                truth.entry(format!("{device}/{what}")).or_default().push(m);
            }
        }
    };
    // Query until every kind answers: the fusion process (a debug build,
    // after the tare) needs a few seconds to connect, take its co-located
    // route and fuse every device; the deadline is far beyond that and
    // only a broken mesh reaches it.
    let deadline = Instant::now() + Duration::from_secs(120);
    let replies: Vec<Value> = loop {
        let settle = Instant::now();
        while settle.elapsed() < Duration::from_secs(1) {
            std::thread::sleep(Duration::from_millis(50));
            collect_truth(&mut || truth_sub.try_recv().unwrap(), &mut truth);
        }
        let out = python("query_fused.py", &[&endpoint(port), &site]);
        collect_truth(&mut || truth_sub.try_recv().unwrap(), &mut truth);
        // Exit 1 is "no reply yet"; anything else but success is fatal
        // (3: eclipse-zenoh missing).
        assert!(
            matches!(out.status.code(), Some(0 | 1)),
            "query_fused.py: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let replies: Vec<Value> = String::from_utf8_lossy(&out.stdout)
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        let answered: Vec<&str> = replies.iter().filter_map(|r| r["key"].as_str()).collect();
        let missing: Vec<&str> = EVERY_KIND
            .iter()
            .copied()
            .filter(|want| {
                !answered
                    .iter()
                    .any(|k| k.ends_with(&format!("/{}", fused_suffix(want))))
            })
            .collect();
        if missing.is_empty() {
            break replies;
        }
        assert!(
            Instant::now() < deadline,
            "no reply for {missing:?} within 120 s: {answered:?}"
        );
    };
    let mut kinds_checked = Vec::new();
    for reply in &replies {
        let key = reply["key"].as_str().unwrap();
        let m = &reply["message"];
        let Ok(ParsedKey::Fused { device, kind, .. }) = KeyExpr::parse(key) else {
            panic!("{key}")
        };
        assert!(
            reply["age_ns"].as_u64().is_some(),
            "every reply says how old its data is"
        );
        let t = m["stamp"]["timestamp_ns"].as_u64().unwrap();
        let truth_kind = if kind.as_str() == "contact" {
            "shape"
        } else {
            kind.as_str()
        };
        let Some(want) = truth_at(&truth, &format!("{device}/{truth_kind}"), t) else {
            panic!("no truth near {key} at {t}");
        };
        match want {
            AnyMessage::JointPose(w) => {
                let e = distance(&w.position_m, &m["position_m"]);
                assert!(e < POSITION_M, "{key}: position off by {e} m");
            }
            AnyMessage::JointWrench(w) => {
                assert!(
                    (f(&m["force_z_n"]) - w.force_z_n).abs() < FORCE_N,
                    "{key}: {m} vs {w:?}"
                );
                assert!(
                    (f(&m["torque_x_nm"]) - w.torque_x_nm).abs() < TORQUE_NM,
                    "{key}: {m} vs {w:?}"
                );
                assert!(
                    (f(&m["torque_y_nm"]) - w.torque_y_nm).abs() < TORQUE_NM,
                    "{key}: {m} vs {w:?}"
                );
            }
            AnyMessage::ChainPose(w) => {
                let e = distance(&w.tip.position_m, &m["tip"]["position_m"]);
                assert!(e < CHAIN_TIP_M, "{key}: tip off by {e} m");
                // Each joint's top plate, the same point in truth and estimate.
                let joints = m["joints"].as_array().unwrap();
                assert_eq!(joints.len(), w.joints.len(), "{key}");
                for (i, (truth, estimate)) in w.joints.iter().zip(joints).enumerate() {
                    let e = distance(&truth.position_m, &estimate["position_m"]);
                    assert!(e < CHAIN_TIP_M, "{key}: joints[{i}] off by {e} m");
                }
            }
            AnyMessage::FingerShape(w) if kind.as_str() == "shape" => {
                let e = distance(&w.tip_m, &m["tip_m"]);
                assert!(e < FINGER_TIP_M, "{key}: fingertip off by {e} m");
            }
            AnyMessage::FingerShape(w) => {
                let flags = m["segments_held_back"].as_array().unwrap();
                assert_eq!(flags.len(), w.segments.len(), "{key}");
            }
            AnyMessage::GraspState(w) => {
                if let (Some(size), Some(true_size)) = (m["size_m"].as_f64(), w.size_m) {
                    assert!(
                        ((size - true_size) / true_size).abs() < SIZE_FRACTION,
                        "{key}: size {size} vs {true_size}"
                    );
                }
            }
            other => panic!("unexpected truth {other:?}"),
        }
        kinds_checked.push(format!("{device}/{kind}"));
    }
    kinds_checked.sort();
    for want in EVERY_KIND {
        assert!(
            kinds_checked.iter().any(|k| k == *want),
            "no reply for {want}: {kinds_checked:?}"
        );
    }
}
