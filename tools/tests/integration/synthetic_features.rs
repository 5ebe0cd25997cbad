//! Seeded synthetic grasp features and helpers to run the `softmesh` binary,
//! shared by the integration tests of `softmesh stats` and `softmesh classify`.

#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

pub const HEADER: &str = "a1,a2,a3,b1,b2,b3,label";
pub const CLASSES: [&str; 3] = ["circle", "triangle", "square"];

/// `per_class` six-feature samples of each class, class by class: R̂-like
/// values near 1, class means `separation` standard deviations apart along
/// a class-specific direction, features correlated within a class.
pub fn synthetic_grasps(
    seed: u64,
    per_class: usize,
    separation: f64,
) -> Vec<(Vec<f64>, &'static str)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 0.02).expect("valid normal");
    let directions: [[f64; 6]; 3] = [
        [1.0, 0.5, 0.0, 1.0, 0.5, 0.0],
        [0.0, 1.0, 0.5, 0.0, -1.0, 0.5],
        [0.5, 0.0, -1.0, 0.5, 0.0, 1.0],
    ];
    let mut samples = Vec::new();
    for (class, direction) in CLASSES.iter().zip(directions) {
        for _ in 0..per_class {
            let z: Vec<f64> = (0..6).map(|_| noise.sample(&mut rng)).collect();
            let features = (0..6)
                .map(|i| {
                    // Mix neighbouring noise terms so W is not diagonal.
                    let mixed = z[i] + 0.4 * z[(i + 1) % 6] - 0.2 * z[(i + 3) % 6];
                    1.0 + 0.02 * separation * direction[i] + mixed
                })
                .collect();
            samples.push((features, *class));
        }
    }
    samples
}

/// CSV text with [`HEADER`].
pub fn to_csv(samples: &[(Vec<f64>, &str)]) -> String {
    let mut text = format!("{HEADER}\n");
    for (features, label) in samples {
        let values: Vec<String> = features.iter().map(|v| format!("{v:.17e}")).collect();
        text.push_str(&format!("{},{label}\n", values.join(",")));
    }
    text
}

/// A fresh path in Cargo's per-test temporary directory.
pub fn temp_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("{}-{name}", std::process::id()))
}

/// Writes `text` to a fresh temporary file and returns its path.
pub fn temp_file(name: &str, text: &str) -> PathBuf {
    let path = temp_path(name);
    std::fs::write(&path, text).expect("write temporary file");
    path
}

/// Runs the `softmesh` binary built for these tests.
pub fn softmesh(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_softmesh"))
        .args(args)
        .output()
        .expect("run the softmesh binary")
}

/// Exit status, stdout and stderr, for assertion messages.
pub fn describe(out: &Output) -> String {
    format!(
        "exit status {:?}\n--- stdout ---\n{}\n--- stderr ---\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// Parses stdout as JSON, failing with the whole output on error.
pub fn stdout_json(out: &Output) -> serde_json::Value {
    assert!(out.status.success(), "softmesh failed\n{}", describe(out));
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("stdout is not JSON: {e}\n{}", describe(out)))
}
