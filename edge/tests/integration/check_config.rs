//! `softmesh-edge --check-config`: the config and options are resolved and
//! every source validated without opening any bus, port or log.

use std::path::{Path, PathBuf};
use std::process::Command;

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../deploy/examples")
        .join(name)
}

fn edge(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_softmesh-edge"))
        .args(args)
        .output()
        .expect("runs softmesh-edge")
}

#[test]
fn a_live_can_config_is_checked_without_opening_the_bus() {
    // No SocketCAN here: opening can0 would fail, checking must not.
    let config = example("joint-can.toml");
    let out = edge(&["--config", config.to_str().unwrap(), "--check-config"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("live CAN can0: j1/a1 j1/a2 j1/a3 j1/a4"),
        "{stdout}"
    );
    assert!(stdout.contains("node: \"edge-joint\""), "{stdout}");
}

#[test]
fn a_serial_config_is_checked_without_opening_the_port_and_a_bad_one_exits_2() {
    let config = example("gripper-serial.toml");
    let out = edge(&["--config", config.to_str().unwrap(), "--check-config"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert!(
        stdout.contains("serial /dev/ttyACM0: gripper/finger_a gripper/finger_b"),
        "{stdout}"
    );
    let dir = std::env::temp_dir().join(format!("edge-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        "[[serial]]\npath = \"/dev/ttyACM0\"\n[serial.profile]\nfingers = []\n",
    )
    .unwrap();
    let out = edge(&["--config", bad.to_str().unwrap(), "--check-config"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("the profile lists no finger"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_reader_that_stops_early_is_no_error() {
    // `softmesh-edge --check-config | head -1`: the pipe is closed before
    // anything is written.
    let config = example("joint-can.toml");
    let mut child = Command::new(env!("CARGO_BIN_EXE_softmesh-edge"))
        .args(["--config", config.to_str().unwrap(), "--check-config"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("runs softmesh-edge");
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("it ends");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}
