//! The README's first command, shortened: `softmesh demo` runs the whole
//! mesh to its summary, and the summary's figures are measured (joint
//! estimates were scored against truth).

use std::process::Command;

#[test]
fn the_demo_runs_the_mesh_to_a_measured_accuracy_summary() {
    let site = format!("demosmoke{}", std::process::id());
    let out = Command::new(env!("CARGO_BIN_EXE_softmesh"))
        .args([
            "demo",
            "--duration",
            "6",
            "--train",
            "4",
            "--json",
            "--no-live",
            "--site",
            &site,
        ])
        .output()
        .expect("softmesh runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "demo failed:\n{stderr}");
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "summary is JSON ({e}):\n{}",
            String::from_utf8_lossy(&out.stdout)
        )
    });
    let samples = summary["position_samples"].as_u64().unwrap();
    assert!(
        samples > 50,
        "joint poses were scored against truth: {summary}"
    );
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
