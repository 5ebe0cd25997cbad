//! The documented agent configs in deploy/examples parse, name valid
//! identities, and their sources are what they say.

use std::path::{Path, PathBuf};

use softmesh_edge::config::{mapping, RawAgentConfig};

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../deploy/examples")
        .join(name)
}

#[test]
fn joint_on_can_example_parses_with_four_boards_of_j1() {
    let raw = RawAgentConfig::from_file(&example("joint-can.toml")).unwrap();
    assert_eq!(raw.options().unwrap().node, "edge-joint");
    assert_eq!(raw.can.len(), 1);
    let boards = mapping(&raw.can[0].board).unwrap();
    let streams: Vec<_> = boards.streams().into_iter().collect();
    assert_eq!(streams.len(), 4, "{streams:?}");
    // Opening the live bus fails here (no SocketCAN), with a message saying so.
    let err = match raw.sources(Path::new(".")) {
        Err(e) => e.to_string(),
        Ok(_) => String::from("opened"),
    };
    assert!(err.contains("SocketCAN") || err == "opened", "{err}");
}

#[test]
fn gripper_on_serial_example_parses_and_opens_its_board() {
    let raw = RawAgentConfig::from_file(&example("gripper-serial.toml")).unwrap();
    assert_eq!(raw.serial.len(), 1);
    let sources = raw
        .sources(Path::new("."))
        .expect("a serial source opens lazily");
    let streams = &sources.infos()[0].finger_streams;
    assert_eq!(streams.len(), 2, "{streams:?}");
    // The example says its profile is the default one, written out.
    assert_eq!(
        raw.serial[0].profile,
        softmesh_codec::serial::BoardProfileConfig::default()
    );
}

#[test]
fn sim_example_parses_and_builds_the_demo_robot() {
    let raw = RawAgentConfig::from_file(&example("sim.toml")).unwrap();
    let sources = raw.sources(Path::new(".")).unwrap();
    let devices: std::collections::BTreeSet<_> = sources.infos()[0]
        .streams()
        .map(|(d, _)| d.clone())
        .collect();
    assert_eq!(
        devices.into_iter().collect::<Vec<_>>(),
        ["gripper", "j1", "j2"]
    );
}

#[test]
fn an_unknown_key_in_an_agent_config_is_an_error_naming_it() {
    let err = RawAgentConfig::from_toml_str("nod = \"x\"\n", Path::new("x.toml")).unwrap_err();
    assert!(err.to_string().contains("nod"), "{err}");
}

#[test]
fn replaying_a_log_with_the_can_example_replaces_its_live_bus() {
    // No SocketCAN here: opening can0 would fail. The log takes its place,
    // decoded with the example's board mapping.
    let dir = std::env::temp_dir().join(format!("softmesh-replay-example-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("trace.log");
    let mut text = String::new();
    for k in 0..10u64 {
        for node in 1..=4u8 {
            text.push_str(&format!(
                "(1702468800.{:06}) can0 10{node}#88132C01{:02X}00\n",
                k * 10_000 + u64::from(node) * 100,
                k
            ));
        }
    }
    std::fs::write(&log, text).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_softmesh-edge"))
        .args(["--config"])
        .arg(example("joint-can.toml"))
        .arg("--replay-candump")
        .arg(&log)
        .args(["--speed", "0", "--no-iceoryx2", "--site"])
        .arg(format!("replayexample{}", std::process::id()))
        .env("RUST_LOG", "info,zenoh=warn")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    let logs = format!("{stdout}{stderr}");
    assert!(
        logs.contains("replaces the config's live CAN buses"),
        "{logs}"
    );
    assert!(
        logs.contains("samples=40"),
        "every frame decoded with the example's mapping: {logs}"
    );
}
