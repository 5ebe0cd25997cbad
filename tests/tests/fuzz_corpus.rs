//! Replays the fuzzers' kept corpus and every regression (a crash or hang
//! a fuzzer once found, kept after its fix) through the fuzz targets'
//! own functions (`tests/fuzz/harness.rs`), plus seeds built here from
//! real messages and files, so `cargo test` keeps every finding fixed
//! without nightly. `SOFTMESH_WRITE_FUZZ_SEEDS=1` writes those seeds into
//! `tests/fuzz/corpus/` for a fuzzer to start from.

#[path = "../fuzz/harness.rs"]
mod harness;

use std::path::{Path, PathBuf};

use softmesh_schema::codec;
use softmesh_schema::{
    ActuatorCycle, ActuatorSample, CycleEntry, ResistanceSample, SampleStatus, SourceId, Stamp,
};

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz")
}

fn stamp(source: &str) -> Stamp {
    Stamp::new(
        SourceId::new(source).unwrap(),
        1_700_000_000_123_456_789,
        123_456,
    )
}

fn actuator(sensor: &str) -> ActuatorSample {
    ActuatorSample {
        stamp: stamp(&format!("j1.{sensor}")),
        pressure_pa: 20_000.0,
        range_m: 0.0485,
        status: SampleStatus::VALID,
    }
}

/// Inputs as the real producers write them, per target.
fn seeds(target: &str) -> Vec<Vec<u8>> {
    let text = |s: &str| s.as_bytes().to_vec();
    let file =
        |p: &str| std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(p)).unwrap();
    match target {
        "wire" => {
            let cycle = ActuatorCycle {
                samples: ["a1", "a2", "a3", "a4"]
                    .iter()
                    .map(|s| CycleEntry {
                        sensor: (*s).to_owned(),
                        sample: actuator(s),
                    })
                    .collect(),
            };
            let finger = ResistanceSample {
                stamp: stamp("gripper.finger_a"),
                resistances_ohm: vec![2.0, 2.1, 2.2],
                pressure_pa: 15_000.0,
                status: SampleStatus::VALID,
            };
            vec![
                codec::encode(&actuator("a1")).unwrap(),
                codec::encode(&cycle).unwrap(),
                codec::encode(&finger).unwrap(),
            ]
        }
        "candump" => vec![
            text("(1700000000.000100) can0 181#204E1F0901000000\n(1700000000.010100) can0 182#204E1F0902000000\n"),
            text("(1700000000.000100) can0 20000080#0000000000000000\n\n(17.5) vcan0 181#00 R\n"),
        ],
        "serial_board" => vec![
            text("t_ms,a1,a2,a3,b1,b2,b3,pressure\n0,512,520,530,515,518,522,300\n10,513,521,529,514,519,523,301\n"),
            text("t_ms,a1,a2,a3,b1,b2,b3,pressure\n0,512,x,530\n\n1023,1023,1023,1023,1023,1023,1023,1023\n"),
        ],
        "state_query" => vec![
            text("format=json;at=-0.5"),
            text("at=1700000000.25"),
            text("format=postcard"),
            text(""),
        ],
        "calibration_file" => vec![file("deploy/calibration.toml")],
        "engine_config" => vec![text(
            "[[joints]]\ndevice = \"j1\"\n[[joints]]\ndevice = \"j2\"\n[[chains]]\ndevice = \"arm\"\njoints = [\"j1\", \"j2\"]\n[[grippers]]\ndevice = \"gripper\"\n",
        )],
        other => panic!("no seeds for {other}"),
    }
}

/// The files kept under `tests/fuzz/<kind>/<target>/`.
fn kept(kind: &str, target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = fuzz_dir().join(kind).join(target);
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return Vec::new();
    };
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.file_name().is_some_and(|n| n != ".gitkeep"))
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let bytes = std::fs::read(&p).unwrap();
            (p, bytes)
        })
        .collect()
}

#[test]
fn every_seed_corpus_entry_and_regression_runs_through_its_target_without_panicking() {
    let write = std::env::var_os("SOFTMESH_WRITE_FUZZ_SEEDS").is_some();
    for (target, run) in harness::TARGETS {
        let seeds = seeds(target);
        assert!(!seeds.is_empty(), "{target} has seeds");
        for (i, seed) in seeds.iter().enumerate() {
            run(seed);
            if write {
                let dir = fuzz_dir().join("corpus").join(target);
                std::fs::create_dir_all(&dir).unwrap();
                std::fs::write(dir.join(format!("seed-{i}")), seed).unwrap();
            }
        }
        let corpus = kept("corpus", target);
        assert!(
            !corpus.is_empty(),
            "tests/fuzz/corpus/{target} is kept in the repository"
        );
        for (path, bytes) in corpus.iter().chain(&kept("regressions", target)) {
            let outcome = std::panic::catch_unwind(|| run(bytes));
            assert!(outcome.is_ok(), "{target} panicked on {}", path.display());
        }
    }
}

#[test]
fn an_accepted_wire_message_with_bytes_after_it_is_refused() {
    let mut bytes = codec::encode(&actuator("a1")).unwrap();
    harness::wire(&bytes);
    bytes.push(0);
    assert!(codec::decode_any(&bytes).is_err(), "trailing byte refused");
}
