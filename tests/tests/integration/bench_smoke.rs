//! `softmesh bench`, shortened: the real fusion and edge binaries run, and
//! every part reports measured figures (not placeholders). Speed targets
//! are the benchmark's business, not this test's: it checks only that each
//! figure was measured and is plausible.

use std::process::Command;

use serde_json::Value;
use softmesh_tests::bin;

fn number(v: &Value, path: &str) -> f64 {
    let x = v
        .pointer(path)
        .and_then(Value::as_f64)
        .unwrap_or_else(|| panic!("{path} is not a number in {v:#}"));
    assert!(x.is_finite(), "{path} = {x} in {v:#}");
    x
}

/// p50 <= p99 <= p99.9 <= max, all positive, over at least one sample.
fn assert_percentiles_ordered(row: &Value, at: &str) {
    assert!(number(row, &format!("{at}/count")) >= 1.0, "{row:#}");
    let p: Vec<f64> = ["p50_us", "p99_us", "p999_us", "max_us"]
        .iter()
        .map(|q| number(row, &format!("{at}/{q}")))
        .collect();
    assert!(p[0] > 0.0, "{at}: {row:#}");
    assert!(p.windows(2).all(|w| w[0] <= w[1]), "{at}: {p:?} in {row:#}");
}

/// A throughput row's steps each carry their figures, and the row's
/// summary is its fastest lossless step.
fn assert_throughput_row_consistent(row: &Value) {
    let steps = row["steps"].as_array().expect("steps");
    assert!(!steps.is_empty(), "{row:#}");
    for step in steps {
        assert!(number(step, "/offered_samples_per_s") > 0.0, "{step:#}");
        let share = number(step, "/accepted_share");
        assert!((0.0..=1.0).contains(&share), "{step:#}");
        assert_eq!(step["lossless"].as_bool(), Some(share >= 1.0), "{step:#}");
        assert!(number(step, "/fusion_cpu_us_per_sample") > 0.0, "{step:#}");
        let wire = number(step, "/wire_bytes_per_sample");
        if share >= 1.0 {
            // Every sample crossed loopback: each cost at least its payload.
            assert!(wire >= 20.0, "{step:#}");
        } else {
            // A publisher that drops under congestion sends fewer bytes
            // than samples offered; something still crossed.
            assert!(wire > 0.0, "{step:#}");
        }
    }
    // The fusion process ingests at all: the first step (10,000 samples/s)
    // had part of its samples accepted, however slow the machine.
    assert!(number(&steps[0], "/accepted_share") > 0.0, "{row:#}");
    let best = steps
        .iter()
        .filter(|s| s["lossless"] == true)
        .max_by(|a, b| {
            number(a, "/offered_samples_per_s").total_cmp(&number(b, "/offered_samples_per_s"))
        });
    let max_lossless = number(row, "/max_lossless_samples_per_s");
    match best {
        Some(best) => {
            assert_eq!(
                max_lossless,
                number(best, "/offered_samples_per_s"),
                "{row:#}"
            );
            assert_eq!(
                number(row, "/fusion_cpu_us_per_sample"),
                number(best, "/fusion_cpu_us_per_sample"),
                "{row:#}"
            );
        }
        None => {
            assert_eq!(max_lossless, 0.0, "{row:#}");
            assert!(row["fusion_cpu_us_per_sample"].is_null(), "{row:#}");
        }
    }
    assert!(number(row, "/fusion_rss_mib") > 1.0, "{row:#}");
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

    // No assertion below asks the machine for a rate, a latency or a CPU
    // share: a debug build on a slow or busy machine delivers less, and
    // that is the benchmark's figure to print, not this test's to judge.
    // What is checked is that every figure was measured, is finite, has
    // its unit's sign and agrees with the others.

    // Latency: every row measured something, and its percentiles are
    // ordered. A pose that arrives at all gives percentiles; none arriving
    // at 3,600 samples/s over loopback means the pipeline is broken.
    let rows = report["latency"].as_array().expect("latency rows");
    let realistic = rows
        .iter()
        .find(|r| r["transport"] == "zenoh-p2p" && r["load"] == "36x100Hz" && r["batched"] == false)
        .expect("the realistic per-sample row");
    let batched = rows
        .iter()
        .find(|r| r["batched"] == true)
        .expect("a batched row");
    for row in [realistic, batched] {
        let delivered = number(row, "/pipeline_delivered");
        assert!(delivered > 0.0 && delivered <= 1.0, "{row:#}");
        assert_percentiles_ordered(row, "/pipeline");
    }
    let bare = number(realistic, "/bare_delivered");
    assert!(bare > 0.0 && bare <= 1.0, "{realistic:#}");
    assert_percentiles_ordered(realistic, "/bare");
    assert!(number(realistic, "/ratio_p50") > 0.0);

    // Throughput: one row per way of publishing, every step with its
    // figures; the row's best rate is its fastest lossless step (0 when
    // none was), and the CPU and wire figures are that step's.
    let throughput = report["throughput"].as_array().expect("throughput rows");
    let batches: Vec<&str> = throughput
        .iter()
        .filter_map(|r| r["batch"].as_str())
        .collect();
    assert_eq!(batches, ["sample", "cycle", "bus"], "{throughput:#?}");
    for row in throughput {
        assert_throughput_row_consistent(row);
    }

    // The footprint run offered 2 joints at 100 Hz and measured what the
    // engine accepted and the memory it used.
    let share = number(&report, "/footprint/accepted_share");
    assert!(share > 0.0 && share <= 1.0, "{report:#}");
    assert!(number(&report, "/footprint/rss_mib") > 1.0);
    assert!(number(&report, "/footprint/core_percent") > 0.0);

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
