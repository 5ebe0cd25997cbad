//! An independent check of the CAN path: `tests/reference/make_candump.py`
//! encodes board frames with `cantools` from `deploy/can/ospj.dbc`, writes
//! them with python-can's `CanutilsLogWriter` (plus malformed lines), and
//! lists the samples a correct decoder produces. This test replays that
//! log through `CandumpReplay` and compares.
//!
//! Needs `python3` with `pip install cantools python-can`; it fails (does
//! not skip) without them.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde::Deserialize;
use softmesh_codec::can::{CanDecoder, CanMapping};
use softmesh_codec::source::{FaultKind, Source, SourceEvent};
use softmesh_edge::can::{CandumpReplay, ReplayPace};

const INSTALL_HINT: &str = "pip install cantools python-can";
/// Exit code of make_candump.py when its Python packages are missing.
const MISSING_DEPS_EXIT: i32 = 3;

#[derive(Debug, Deserialize)]
struct Expected {
    samples: Vec<ExpectedSample>,
    malformed: Vec<ExpectedMalformed>,
}

#[derive(Debug, Deserialize)]
struct ExpectedSample {
    node: u8,
    pressure_kpa: f64,
    range_mm: f64,
    seq: u8,
    status: u8,
    timestamp_ns: u64,
    line: u64,
}

#[derive(Debug, Deserialize)]
struct ExpectedMalformed {
    line: u64,
    kind: String,
}

/// A decoded sample, keyed for comparison.
#[derive(Debug)]
struct Got {
    device: String,
    sensor: String,
    source: String,
    timestamp_ns: u64,
    sequence: u64,
    pressure_pa: f32,
    range_m: f32,
    status: u8,
}

fn script() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/reference/make_candump.py")
}

fn run_reference_script(dir: &Path) -> (PathBuf, Expected) {
    let log = dir.join("ospj.log");
    let json = dir.join("ospj.json");
    let output = Command::new(softmesh_tests::python::python3())
        .arg(script())
        .arg(&log)
        .arg(&json)
        .output()
        .unwrap_or_else(|e| {
            panic!("cannot run python3 ({e}); install Python 3 and {INSTALL_HINT}")
        });
    let stderr = String::from_utf8_lossy(&output.stderr);
    if output.status.code() == Some(MISSING_DEPS_EXIT) {
        panic!("make_candump.py is missing its Python packages: {INSTALL_HINT}\n{stderr}");
    }
    assert!(output.status.success(), "make_candump.py failed: {stderr}");
    let text = std::fs::read_to_string(&json).expect("make_candump.py wrote the JSON");
    (
        log,
        serde_json::from_str(&text).expect("expected-samples JSON parses"),
    )
}

async fn replay(log: &Path) -> Vec<SourceEvent> {
    let mapping = CanMapping::joint("j1", &[1, 2, 3, 4]).unwrap();
    let decoder = CanDecoder::new("can0", mapping);
    let mut source = CandumpReplay::open(log, decoder, ReplayPace::AsFastAsPossible).unwrap();
    let mut events = Vec::new();
    while source.next_events(&mut events).await.unwrap() {}
    events
}

fn samples_by_source_and_time(events: &[SourceEvent]) -> BTreeMap<(String, u64), Vec<Got>> {
    let mut by_key: BTreeMap<(String, u64), Vec<Got>> = BTreeMap::new();
    for event in events {
        if let SourceEvent::Actuator {
            device,
            sensor,
            sample,
        } = event
        {
            let got = Got {
                device: device.clone(),
                sensor: sensor.clone(),
                source: sample.stamp.source.to_string(),
                timestamp_ns: sample.stamp.timestamp_ns,
                sequence: sample.stamp.sequence,
                pressure_pa: sample.pressure_pa,
                range_m: sample.range_m,
                status: sample.status.bits(),
            };
            by_key
                .entry((got.source.clone(), got.timestamp_ns))
                .or_default()
                .push(got);
        }
    }
    by_key
}

fn check_sample(want: &ExpectedSample, got: &Got, first_seq: &mut BTreeMap<u8, u64>) {
    let line = want.line;
    assert_eq!(got.device, "j1", "line {line}");
    assert_eq!(got.sensor, format!("a{}", want.node), "line {line}");
    let want_pa = want.pressure_kpa * 1_000.0;
    assert!(
        (f64::from(got.pressure_pa) - want_pa).abs() <= 0.01,
        "line {line}: pressure {} Pa, expected {want_pa}",
        got.pressure_pa
    );
    let want_m = want.range_mm / 1_000.0;
    assert!(
        (f64::from(got.range_m) - want_m).abs() <= 1e-7,
        "line {line}: range {} m, expected {want_m}",
        got.range_m
    );
    assert_eq!(got.status, want.status, "line {line}");
    assert_eq!(got.sequence % 256, u64::from(want.seq), "line {line}");
    let base = *first_seq.entry(want.node).or_insert(got.sequence);
    assert!(got.sequence >= base, "line {line}: sequence went backwards");
}

fn check_sequences_are_contiguous(by_key: &BTreeMap<(String, u64), Vec<Got>>) {
    let mut per_source: BTreeMap<&str, Vec<u64>> = BTreeMap::new();
    for got in by_key.values().flatten() {
        per_source
            .entry(&got.source)
            .or_default()
            .push(got.sequence);
    }
    for (source, seqs) in per_source {
        assert!(
            seqs.windows(2).all(|w| w[1] == w[0] + 1),
            "{source}: extended sequence not contiguous across the wrap"
        );
        assert!(seqs.len() == 100, "{source}: {} samples", seqs.len());
    }
}

fn check_faults(events: &[SourceEvent], expected: &[ExpectedMalformed]) {
    let got: Vec<(u64, &'static str)> = events
        .iter()
        .filter_map(|e| match e {
            SourceEvent::Fault(f) => {
                Some((f.line.expect("log faults have a line"), f.kind.as_str()))
            }
            _ => None,
        })
        .collect();
    let want: Vec<(u64, &str)> = expected.iter().map(|m| (m.line, m.kind.as_str())).collect();
    assert_eq!(got, want, "faults (line, kind)");
    let malformed = got
        .iter()
        .filter(|(_, kind)| *kind == FaultKind::MalformedLine.as_str())
        .count();
    assert_eq!(malformed, 7);
}

#[tokio::test]
async fn candump_from_python_can_decodes_to_the_expected_samples() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("candump_independent-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (log, expected) = run_reference_script(&dir);
    assert_eq!(expected.samples.len(), 400, "4 nodes x 100 Hz x 1 s");

    let events = replay(&log).await;
    let by_key = samples_by_source_and_time(&events);
    let total: usize = by_key.values().map(Vec::len).sum();
    assert_eq!(total, expected.samples.len(), "one sample per frame");

    let mut first_seq = BTreeMap::new();
    for want in &expected.samples {
        let key = (format!("ospj-{}", want.node), want.timestamp_ns);
        let got = by_key
            .get(&key)
            .unwrap_or_else(|| panic!("line {}: no sample for {key:?}", want.line));
        assert_eq!(
            got.len(),
            1,
            "line {}: sample arrived {} times",
            want.line,
            got.len()
        );
        check_sample(want, &got[0], &mut first_seq);
    }
    check_sequences_are_contiguous(&by_key);
    check_faults(&events, &expected.malformed);
    std::fs::remove_dir_all(&dir).ok();
}
