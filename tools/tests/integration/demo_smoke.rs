//! The README's first command, shortened: `softmesh demo` runs the whole
//! mesh to its summary, and the summary's figures are measured (joint
//! estimates were scored against truth).

use std::time::Duration;

use crate::record_support::Watched;

/// A `--no-live` progress line once joint positions have been scored (before
/// that it ends in `position RMSE -`).
fn scored(line: &str) -> bool {
    line.contains("position RMSE ") && !line.ends_with("position RMSE -")
}

#[test]
fn the_demo_runs_the_mesh_to_a_measured_accuracy_summary() {
    let site = format!("demosmoke{}", std::process::id());
    // A run far longer than the test: it ends on Ctrl-C, once scored.
    let mut demo = Watched::spawn(&[
        "demo",
        "--duration",
        "3600",
        "--train",
        "4",
        "--json",
        "--no-live",
        "--site",
        &site,
    ]);
    // Cannot flake: waits for the demo's own progress lines (one per 5 s of
    // the run), not for a time: the first that shows a position RMSE proves
    // scoring started, the next one follows 5 s of further scoring (~15 s
    // from the start here, mesh start-up included; 180 s deadline).
    let mut scored_lines = 0;
    let ran = demo.wait_for_line(Duration::from_secs(180), |line| {
        scored_lines += usize::from(scored(line));
        scored_lines == 2
    });
    assert!(
        ran,
        "two progress lines with a position RMSE:\n{}",
        demo.stderr()
    );
    demo.interrupt();
    // Waits for the exit itself (the mesh stops in a few seconds); 60 s deadline.
    let out = demo.wait(Duration::from_secs(60));
    let stderr = out.stderr;
    assert!(out.status.success(), "demo failed:\n{stderr}");
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "summary is JSON ({e}):\n{}",
            String::from_utf8_lossy(&out.stdout)
        )
    });
    assert_eq!(
        summary["interrupted"], true,
        "the mesh ran until Ctrl-C: {summary}"
    );
    let samples = summary["position_samples"].as_u64().unwrap();
    assert!(
        samples > 0,
        "joint poses were scored against truth: {summary}"
    );
    // The error of estimates against the truth of the same instant (matched
    // by stamp, not by arrival), ~0.6 mm here; not a matter of speed.
    let rmse = summary["position_rmse_mm"].as_f64().unwrap();
    assert!(
        rmse > 0.0 && rmse < 5.0,
        "position RMSE {rmse} mm: {summary}"
    );
    assert!(
        stderr.contains("tared") && stderr.contains("labelled grasps"),
        "{stderr}"
    );
}
