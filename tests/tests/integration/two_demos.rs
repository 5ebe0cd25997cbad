//! Two `softmesh demo` runs on one host at once, with default mesh flags
//! (no `--site`, no `--domain`): each picks a fresh mesh identity, so each
//! reports the accuracy of a demo running alone. Without that isolation the
//! iceoryx2 service names (the keys) are shared and a fusion process fuses
//! the other robot's samples too: in five runs of this test with the key
//! scoping removed, one demo of each run had a fingertip RMSE of 12.1–12.5
//! mm (solo 0.6), or chain top-plate RMSE 1.86–3.84 mm (solo 1.5).
//!
//! The second demo starts once the first one's robot runs, as a second
//! user's would, and the robots differ (`--seed`): two identical robots
//! started at the same instant publish nearly the same samples, and
//! mixing those could go unseen.

use std::time::Duration;

use serde_json::Value;
use softmesh_tests::{bin, Proc};

/// Demos alone or isolated (12 s, `--train 4`, seeds 7 and 11) measured
/// 0.63–0.64 mm joint position RMSE, 0.59–0.74 mm fingertip RMSE and
/// 1.48–1.52 mm chain top-plate RMSE; mixed ones up to 1.34, 12.5 and
/// 3.84 mm, each run at least one figure beyond these bounds.
const SOLO_POSITION_RMSE_MM: f64 = 1.0;
const SOLO_FINGERTIP_RMSE_MM: f64 = 1.5;
const SOLO_CHAIN_JOINT_RMSE_MM: f64 = 1.75;

/// `softmesh demo` for 12 s of robot, robot `seed`, and `extra` flags.
fn demo(name: &str, seed: &str, extra: &[&str]) -> Proc {
    let mut args: Vec<String> = [
        "demo",
        "--duration",
        "12",
        "--train",
        "4",
        "--seed",
        seed,
        "--json",
        "--no-live",
    ]
    .map(String::from)
    .to_vec();
    args.extend(extra.iter().map(|a| (*a).to_owned()));
    Proc::spawn(name, &bin("softmesh"), &args)
}

/// The demo's JSON summary: the last line of its log that is a JSON object.
fn summary(demo: &mut Proc) -> Value {
    // The demo ends by itself after its 12 s (plus training and start-up);
    // a generous deadline for a slow, shared machine.
    let status = demo.wait(Duration::from_secs(300));
    let log = demo.log();
    assert!(
        status.is_some_and(|s| s.success()),
        "{} did not finish cleanly ({status:?}):\n{log}",
        demo.name
    );
    log.lines()
        .rev()
        .find_map(|line| serde_json::from_str::<Value>(line.trim()).ok())
        .filter(Value::is_object)
        .unwrap_or_else(|| panic!("{} printed no JSON summary:\n{log}", demo.name))
}

fn figure(summary: &Value, name: &str, demo: &str) -> f64 {
    summary[name]
        .as_f64()
        .unwrap_or_else(|| panic!("{demo}: no {name} (nothing scored?): {summary}"))
}

/// The figures of a demo that ran alone.
fn assert_solo_accuracy(name: &str, summary: &Value) {
    assert!(
        summary["position_samples"].as_u64().unwrap_or(0) > 0,
        "{name}: joint poses were scored: {summary}"
    );
    let position = figure(summary, "position_rmse_mm", name);
    let fingertip = figure(summary, "fingertip_rmse_mm", name);
    let chain_joints = figure(summary, "chain_joint_rmse_mm", name);
    assert!(
        position < SOLO_POSITION_RMSE_MM,
        "{name}: joint position RMSE {position:.2} mm, a solo demo gives ~0.64: {summary}"
    );
    assert!(
        fingertip < SOLO_FINGERTIP_RMSE_MM,
        "{name}: fingertip RMSE {fingertip:.2} mm, a solo demo gives ~0.65: {summary}"
    );
    assert!(
        chain_joints < SOLO_CHAIN_JOINT_RMSE_MM,
        "{name}: chain top-plate RMSE {chain_joints:.2} mm, a solo demo gives ~1.5: {summary}"
    );
}

#[test]
fn two_demos_at_once_with_default_flags_each_report_the_accuracy_of_one_demo() {
    let mut first = demo("demo-a", "7", &[]);
    // Not a timing assumption: waits for the first demo's own line (any
    // time up to the deadline), so the runs overlap by most of their 12 s.
    assert!(
        first.wait_for_log("fusion process running", Duration::from_secs(240)),
        "the first demo starts its mesh:\n{}",
        first.log()
    );
    let mut second = demo("demo-b", "11", &[]);
    let summaries = [
        ("demo-a", summary(&mut first)),
        ("demo-b", summary(&mut second)),
    ];
    for (name, summary) in &summaries {
        eprintln!("{name}: {summary}");
    }
    for (name, summary) in &summaries {
        assert_solo_accuracy(name, summary);
    }
    let domain = |s: &Value| s["domain"].as_str().map(str::to_owned);
    let (a, b) = (domain(&summaries[0].1), domain(&summaries[1].1));
    assert!(
        a.is_some() && b.is_some() && a != b,
        "each demo picked its own domain: {a:?} {b:?}"
    );
}

/// Two demos told to use the same site (and no domain) share the
/// shared-memory names: each notices the other, warns naming a key and the
/// remedy, keeps the other's samples out (taking its devices over Zenoh,
/// where the two meshes are apart) and still reports a solo demo's
/// accuracy. Without that, such runs gave fingertip RMSEs of 2–12 mm.
#[test]
fn two_demos_told_the_same_site_warn_and_still_each_report_the_accuracy_of_one_demo() {
    let site = softmesh_tests::unique_site("samesite");
    let mut first = demo("demo-a", "7", &["--site", &site]);
    assert!(
        first.wait_for_log("fusion process running", Duration::from_secs(240)),
        "the first demo starts its mesh:\n{}",
        first.log()
    );
    let mut second = demo("demo-b", "11", &["--site", &site]);
    let summaries = [
        ("demo-a", summary(&mut first)),
        ("demo-b", summary(&mut second)),
    ];
    for (name, summary) in &summaries {
        assert_solo_accuracy(name, summary);
        assert_eq!(summary["site"].as_str(), Some(site.as_str()), "{summary}");
        assert!(
            summary["domain"].is_null(),
            "told a site, no domain: {summary}"
        );
    }
    for demo in [&first, &second] {
        let log = demo.log();
        let warning = log.lines().find(|l| l.contains("a second mesh publishes"));
        assert!(
            warning.is_some_and(
                |w| w.contains(&format!("softmesh/{site}/raw/")) && w.contains("domain")
            ),
            "{} warns naming the key and the remedy:\n{log}",
            demo.name
        );
    }
}
