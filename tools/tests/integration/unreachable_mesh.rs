//! A mesh command pointed at an endpoint where nothing listens fails with
//! exit code 1 and a message naming the endpoint, instead of reporting
//! "0 messages" as if the mesh were quiet.

use std::process::Command;

use crate::record_support::free_endpoint;

#[test]
fn watch_query_and_record_fail_when_their_endpoint_does_not_answer() {
    let endpoint = free_endpoint();
    let output =
        std::env::temp_dir().join(format!("softmesh-unreachable-{}.mcap", std::process::id()));
    let commands: Vec<Vec<String>> = vec![
        vec!["watch".into(), "softmesh/lab/fused/**".into()],
        vec!["query".into(), "softmesh/lab/fused/**".into()],
        vec![
            "record".into(),
            "--output".into(),
            output.display().to_string(),
        ],
    ];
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
