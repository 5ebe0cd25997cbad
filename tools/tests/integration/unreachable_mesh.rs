//! A mesh command pointed at an endpoint where nothing listens fails with
//! exit code 1 and a message naming the endpoint, instead of reporting
//! "0 messages" as if the mesh were quiet; one pointed at an endpoint that
//! cannot be an address is refused at once with exit code 2, and no error
//! names a source file of the machine Zenoh was built on; every error's
//! text is printed once.

use std::process::Command;

use crate::record_support::{every_kind, free_endpoint, record_in_memory};

/// A small finished recording in a temporary file.
fn recording(name: &str) -> std::path::PathBuf {
    let path = std::env::temp_dir().join(format!("softmesh-{name}-{}.mcap", std::process::id()));
    std::fs::write(&path, record_in_memory(&every_kind(1))).unwrap();
    path
}

/// Every mesh-facing command, with its arguments before the Zenoh options.
fn mesh_commands(output: &std::path::Path, replayed: &std::path::Path) -> Vec<Vec<String>> {
    vec![
        vec!["watch".into(), "softmesh/lab/fused/**".into()],
        vec!["query".into(), "softmesh/lab/fused/**".into()],
        vec![
            "record".into(),
            "--output".into(),
            output.display().to_string(),
        ],
        vec![
            "replay".into(),
            replayed.display().to_string(),
            "--start-delay".into(),
            "0".into(),
        ],
        vec!["view".into(), "--port".into(), "0".into()],
    ]
}

#[test]
fn watch_query_record_replay_and_view_fail_when_their_endpoint_does_not_answer() {
    let endpoint = free_endpoint();
    let output =
        std::env::temp_dir().join(format!("softmesh-unreachable-{}.mcap", std::process::id()));
    let replayed = recording("unreachable-replay");
    let commands = mesh_commands(&output, &replayed);
    // All at once: each waits the same 10 s for an answer.
    let children: Vec<_> = commands
        .iter()
        .map(|args| {
            Command::new(env!("CARGO_BIN_EXE_softmesh"))
                .args(args)
                .args(["--zenoh-connect", &endpoint])
                .stdin(std::process::Stdio::null())
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for (args, child) in commands.iter().zip(children) {
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.contains(&format!("cannot reach the mesh at {endpoint}")),
            "{args:?}: {stderr}"
        );
    }
}

#[test]
fn an_endpoint_that_cannot_be_an_address_is_refused_with_exit_2_and_no_source_paths() {
    let output =
        std::env::temp_dir().join(format!("softmesh-badendpoint-{}.mcap", std::process::id()));
    let replayed = recording("badendpoint-replay");
    for args in mesh_commands(&output, &replayed) {
        for option in ["--zenoh-connect", "--zenoh-listen"] {
            let out = Command::new(env!("CARGO_BIN_EXE_softmesh"))
                .args(&args)
                .args([option, "tcp/999.1.1.1:7447"])
                .output()
                .unwrap();
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{args:?} {option}: {stderr}");
            assert!(
                stderr.contains("bad Zenoh endpoint \"tcp/999.1.1.1:7447\": \"999.1.1.1\" is not an IPv4 address"),
                "{args:?} {option}: {stderr}"
            );
            assert!(!stderr.contains(".rs:"), "{args:?} {option}: {stderr}");
        }
    }
    std::fs::remove_file(&replayed).unwrap();
}

#[test]
fn an_error_and_its_cause_are_printed_once() {
    let out = Command::new(env!("CARGO_BIN_EXE_softmesh"))
        .args(["model", "joint", "--lengths", "0.05,0.05,0.05", "--config"])
        .arg(std::env::temp_dir().join("softmesh-no-such-calibration.toml"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_eq!(
        stderr.matches("No such file or directory").count(),
        1,
        "{stderr}"
    );
}
