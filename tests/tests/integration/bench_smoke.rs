//! `softmesh bench`, shortened: the real fusion and edge binaries run, and
//! every part reports measured figures (not placeholders). Speed targets
//! are the benchmark's business, not this test's: it checks only that each
//! figure was measured and is plausible.

use std::process::Command;

use serde_json::Value;
use softmesh_tests::bin;

fn number(v: &Value, path: &str) -> f64 {
    v.pointer(path)
        .and_then(Value::as_f64)
        .unwrap_or_else(|| panic!("{path} is not a number in {v:#}"))
}

#[test]
fn a_short_bench_measures_latency_throughput_and_edge_cost_with_real_processes() {
    let softmesh = bin("softmesh");
    let out = Command::new(&softmesh)
        .args([
            "bench",
            "--only",
            "models,latency,throughput,edge",
            "--hops",
            "zenoh-p2p",
            "--duration",
            "0.5",
            "--joints",
            "2",
            "--step",
            "0.3",
            "--footprint-joints",
            "2",
            "--json",
        ])
        .output()
        .expect("softmesh bench runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "softmesh bench failed:\n{stderr}");
    let report: Value = serde_json::from_slice(&out.stdout).expect("--json prints JSON");

    assert!(number(&report, "/sample_bytes") > 0.0);
    assert!(number(&report, "/models/joint_update_us") > 0.0);
    assert!(number(&report, "/models/finger_update_us") > 0.0);

    // Zenoh p2p at 36 x 100 Hz: the pose of (almost) every set arrives,
    // through the fusion process and through the bare relay.
    let rows = report["latency"].as_array().expect("latency rows");
    let realistic = rows
        .iter()
        .find(|r| r["transport"] == "zenoh-p2p" && r["load"] == "36x100Hz" && r["batched"] == false)
        .expect("the realistic per-sample row");
    assert!(
        number(realistic, "/pipeline_delivered") > 0.9,
        "{realistic:#}"
    );
    assert!(number(realistic, "/bare_delivered") > 0.9, "{realistic:#}");
    let p50 = number(realistic, "/pipeline/p50_us");
    assert!(p50 > 0.0 && p50 < 1e6, "p50 {p50} µs");
    assert!(number(realistic, "/pipeline/max_us") >= p50);
    assert!(number(realistic, "/ratio_p50") > 0.0);
    let batched = rows
        .iter()
        .find(|r| r["batched"] == true)
        .expect("a batched row");
    assert!(number(batched, "/pipeline_delivered") > 0.9, "{batched:#}");

    // Two joints take at least the first step's rate without loss, each
    // way of publishing: per sample, per joint cycle, per bus cycle.
    let throughput = report["throughput"].as_array().expect("throughput rows");
    let batches: Vec<&str> = throughput
        .iter()
        .filter_map(|r| r["batch"].as_str())
        .collect();
    assert_eq!(batches, ["sample", "cycle", "bus"], "{throughput:#?}");
    for row in throughput {
        assert!(
            number(row, "/max_lossless_samples_per_s") >= 5_000.0,
            "{row:#}"
        );
        assert!(number(row, "/fusion_cpu_us_per_sample") > 0.0, "{row:#}");
        assert!(number(row, "/fusion_rss_mib") > 1.0, "{row:#}");
        // On loopback a sample costs at least its own payload.
        assert!(number(row, "/wire_bytes_per_sample") >= 20.0, "{row:#}");
    }

    // The footprint run kept up with 2 joints at 100 Hz and used memory.
    assert!(
        number(&report, "/footprint/accepted_share") > 0.99,
        "{report:#}"
    );
    assert!(number(&report, "/footprint/rss_mib") > 1.0);

    // The edge agent used some CPU, and no more than the machine has: its
    // threads may together exceed one core (a debug build under a parallel
    // test run does), so the bound is every core, not one.
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get()) as f64;
    let edge = report["edge"].as_array().expect("edge rows");
    let kinds: Vec<(&str, &str)> = edge
        .iter()
        .filter_map(|r| Some((r["batch"].as_str()?, r["fusion_wait"].as_str()?)))
        .collect();
    assert_eq!(
        kinds,
        [
            ("sample", "event"),
            ("cycle", "event"),
            ("bus", "event"),
            ("bus", "spin")
        ]
    );
    for row in edge {
        let share = number(row, "/core_percent");
        assert!(share > 0.0 && share <= 100.0 * cores, "{row:#}");
    }

    // The table went to stderr with the targets beside the figures.
    assert!(stderr.contains("target <= 32 B"), "{stderr}");
    assert!(stderr.contains("target <= 2 %"), "{stderr}");
}
