//! A two-finger gripper's serial board on a pseudo-terminal, driven by
//! another process (`tests/reference/serial_board.py`: the standard
//! library's pty, rows in uneven pieces, faults on purpose), read by
//! `softmesh-edge` and fused by `softmesh-fusion`, both on their default
//! configuration (`ingest = "auto"`, co-located, so the gripper comes over
//! iceoryx2 shared memory), at board speeds 1 and 10 (100 Hz and 1 kHz).
//!
//! A Python client (`check_serial_trace.py`, eclipse-zenoh and the
//! independent finger model of `models_reference.py`) asks for both
//! fingers' shapes and the grasp at every row's instant: each row the agent
//! kept gave both shapes and one grasp, marked ok, from exactly that row's
//! two samples (one row identity), equal to the model of the row; no
//! dropped row reached the wire; once the board falls silent, the latest
//! shapes and grasp answer degraded with their true age. The fusion's
//! health accounts for every sample it received.

use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use serde_json::{json, Value};
use softmesh_schema::codec;
use softmesh_schema::{keys, Health, ResistanceSample};
use softmesh_tests::{
    bin, endpoint, free_port, fusion_health, python, spawn_fusion, temp_file, test_session,
    unique_site, workspace, Proc,
};
use softmesh_transport::{Subscriber, Transport};

/// Clean rows before the faults, per unit of speed: 3 s of wall time, for
/// the fusion process to hear the agent and route its gripper over shared
/// memory (it re-decides every second).
const LEAD_ROWS_PER_SPEED: u32 = 300;
/// Rows with a fault every 20, per unit of speed.
const FAULT_ROWS_PER_SPEED: u32 = 200;
/// The fusion's default `stale_after_ms`.
const STALE_AFTER_MS: u64 = 300;

/// The board process: owns the pty, writes its rows on "go".
struct Board {
    child: Child,
    stdin: Option<ChildStdin>,
    stdout: BufReader<ChildStdout>,
}

impl Board {
    fn spawn(rows: &Path, speed: u32) -> (Board, String) {
        let script = workspace().join("tests/reference/serial_board.py");
        let mut child = Command::new("python3")
            .arg(script)
            .arg(rows)
            .arg(speed.to_string())
            .arg((LEAD_ROWS_PER_SPEED * speed).to_string())
            .arg((FAULT_ROWS_PER_SPEED * speed).to_string())
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("python3 is needed for the serial board");
        let stdin = child.stdin.take();
        let mut stdout = BufReader::new(child.stdout.take().unwrap());
        let mut slave = String::new();
        stdout.read_line(&mut slave).unwrap();
        assert!(
            slave.starts_with("/dev/"),
            "no pty from the board: {slave:?}"
        );
        let board = Board {
            child,
            stdin,
            stdout,
        };
        (board, slave.trim().to_owned())
    }

    fn go(&mut self) {
        let stdin = self.stdin.as_mut().unwrap();
        stdin.write_all(b"go\n").unwrap();
        stdin.flush().unwrap();
    }

    /// Blocks until the board has written its last row.
    fn wait_done(&mut self) {
        let mut line = String::new();
        self.stdout.read_line(&mut line).unwrap();
        assert_eq!(line.trim(), "done", "the board did not finish");
    }
}

impl Drop for Board {
    fn drop(&mut self) {
        drop(self.stdin.take());
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn gripper_fusion(site: &str, port: u16) -> Proc {
    // Everything default but the site, the port and a history long enough
    // to ask for every row afterwards.
    let config = temp_file(
        "fusion.toml",
        &format!(
            "[zenoh]\nlisten = [\"{}\"]\n[engine]\nsite = \"{site}\"\nhistory_s = 600\n\
             [[engine.grippers]]\ndevice = \"gripper\"\nfingers = [\"finger_a\", \"finger_b\"]\n",
            endpoint(port)
        ),
    );
    spawn_fusion(&config)
}

fn serial_edge(site: &str, port: u16, pty: &str) -> Proc {
    let config = temp_file(
        "edge.toml",
        &format!(
            "site = \"{site}\"\nnode = \"edge-gripper\"\n[zenoh]\nconnect = [\"{}\"]\n\
             [[serial]]\npath = \"{pty}\"\n",
            endpoint(port)
        ),
    );
    Proc::spawn(
        "edge",
        &bin("softmesh-edge"),
        &["--config".into(), config.display().to_string()],
    )
}

/// Collects every raw gripper sample the agent publishes on Zenoh, as JSON
/// for the Python client, until `stop`.
fn collect_raw(
    mut raw: impl Subscriber + 'static,
    stop: Arc<AtomicBool>,
) -> std::thread::JoinHandle<Vec<Value>> {
    std::thread::spawn(move || {
        let mut samples = Vec::new();
        while !stop.load(Ordering::Relaxed) {
            let Some(e) = raw.recv_timeout(Duration::from_millis(100)).unwrap() else {
                continue;
            };
            let sample: ResistanceSample = codec::decode(&e.payload).unwrap();
            let sensor = e.key.rsplit('/').next().unwrap().to_owned();
            samples.push(json!({
                "sensor": sensor,
                "source": sample.stamp.source.as_str(),
                "sequence": sample.stamp.sequence,
                "timestamp_ns": sample.stamp.timestamp_ns,
                "resistances_ohm": sample.resistances_ohm.iter().map(|&r| f64::from(r)).collect::<Vec<_>>(),
                "pressure_pa": f64::from(sample.pressure_pa),
            }));
        }
        samples
    })
}

fn serial_board_through_the_mesh(speed: u32) {
    let site = unique_site("serialtrace");
    let port = free_port();
    let mut fusion = gripper_fusion(&site, port);
    assert!(
        fusion.wait_for_log("fusion running", Duration::from_secs(120)),
        "fusion did not start:\n{}",
        fusion.log()
    );
    let observer = test_session(&endpoint(port));
    let health = observer
        .subscriber(&keys::health(&site, "fusion").unwrap())
        .unwrap();
    let raw = observer
        .subscriber(&keys::raw_device_all(&site, "gripper").unwrap())
        .unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let collector = collect_raw(raw, stop.clone());
    let rows = temp_file("rows.json", "");
    let (mut board, pty) = Board::spawn(&rows, speed);
    let mut edge = serial_edge(&site, port, &pty);
    assert!(
        edge.wait_for_log("serial port open", Duration::from_secs(120)),
        "the agent did not open the pty:\n{}",
        edge.log()
    );
    board.go();
    board.wait_done();
    // Silent for well over stale_after_ms, with everything delivered.
    std::thread::sleep(Duration::from_millis(4 * STALE_AFTER_MS));
    stop.store(true, Ordering::Relaxed);
    let raw = collector.join().unwrap();
    let raw_path = temp_file("raw.json", &serde_json::to_string(&raw).unwrap());
    let health = every_sample_accounted(health, raw.len() as u64);
    let out = python(
        "check_serial_trace.py",
        &[
            &endpoint(port),
            &site,
            rows.to_str().unwrap(),
            raw_path.to_str().unwrap(),
            &STALE_AFTER_MS.to_string(),
        ],
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let result: Value = serde_json::from_str(stdout.trim()).unwrap_or_else(|e| {
        panic!(
            "check_serial_trace.py printed no JSON ({e}):\n{stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    let table: Value = serde_json::from_str(&std::fs::read_to_string(&rows).unwrap()).unwrap();
    let kept = table["rows"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["fault"].is_null() || r["fault"] == "clock")
        .count() as u64;
    assert_eq!(result["rows"].as_u64(), Some(kept), "{result}");
    assert_eq!(
        result["exact"].as_u64(),
        Some(kept),
        "every row the agent kept fused exactly, both fingers and the grasp from that row: \
         {result}\nedge:\n{}\nfusion:\n{}\nits health: {health:#?}",
        edge.log(),
        fusion.log()
    );
    assert_eq!(result["dropped_published"], json!([]), "{result}");
    assert!(
        out.status.success(),
        "a silent board's fingers and grasp answer degraded with their true age: {result}"
    );
}

/// The fusion's health, once every sample the agent published is in: most
/// came over shared memory (the default route of a co-located agent), and
/// each ended once, on its stream or as a named drop.
fn every_sample_accounted(mut health: impl Subscriber, published: u64) -> Health {
    let report = fusion_health::once_settled(&mut health, published);
    let via_shm = report.stream("ingest.iceoryx2").map_or(0, |s| s.good);
    assert!(
        via_shm * 2 > published,
        "the default route of a co-located gripper is shared memory: {report:#?}"
    );
    let streams = ["in.gripper/finger_a", "in.gripper/finger_b"];
    fusion_health::assert_each_sample_ends_once(&report, &streams);
    assert_eq!(
        fusion_health::accepted(&report, &streams),
        published,
        "every sample taken once, none twice: {report:#?}"
    );
    report
}

#[test]
fn a_serial_board_on_a_pty_at_100_hz_gives_every_rows_shapes_and_grasp_exactly() {
    serial_board_through_the_mesh(1);
}

#[test]
fn a_serial_board_on_a_pty_at_1_khz_gives_every_rows_shapes_and_grasp_exactly() {
    serial_board_through_the_mesh(10);
}
