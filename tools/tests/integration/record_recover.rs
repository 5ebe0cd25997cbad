//! `softmesh recover CUT.mcap -o OK.mcap`: a recording cut off mid-write,
//! which Python's seeking `mcap` reader refuses, becomes a whole file that
//! reader opens, holding every message before the cut.
//!
//! This test FAILS (it does not skip) when python3 or the `mcap` package
//! is missing: `pip install -r tests/requirements.txt`.

use std::io::Cursor;
use std::process::{Command, Output};

use serde_json::Value;
use softmesh_tools::record::{read_recording_file, Recorder};

use crate::record_support::every_kind;
use crate::synthetic_features::{describe, softmesh, temp_path};

fn read_mcap_py(path: &std::path::Path) -> Output {
    Command::new(softmesh_tests::python::python3())
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../tests/reference/read_mcap.py"
        ))
        .arg(path)
        .output()
        .unwrap_or_else(|e| {
            panic!("cannot run python3 ({e}): pip install -r tests/requirements.txt")
        })
}

/// A recording flushed every 10 messages (so chunks close before any cut).
fn flushed_recording() -> Vec<u8> {
    let mut recorder = Recorder::new(Cursor::new(Vec::new())).unwrap();
    for (i, (topic, received, message)) in every_kind(30).iter().enumerate() {
        recorder.record(topic, *received, message).unwrap();
        if i % 10 == 9 {
            recorder.flush().unwrap();
        }
    }
    recorder.finish().unwrap().0.into_inner()
}

#[test]
fn a_cut_recording_recovered_opens_whole_in_python_s_seeking_reader() {
    let whole = flushed_recording();
    let cut = temp_path("recover-cut.mcap");
    std::fs::write(&cut, &whole[..whole.len() * 6 / 10]).unwrap();
    let refused = read_mcap_py(&cut);
    assert_ne!(
        refused.status.code(),
        Some(0),
        "the seeking reader opens a cut file as is: the test shows nothing\n{}",
        describe(&refused)
    );
    let before = read_recording_file(&cut).unwrap();
    assert!(before.truncated && !before.messages.is_empty());

    let ok = temp_path("recover-ok.mcap");
    let out = softmesh(&["recover", cut.to_str().unwrap(), "-o", ok.to_str().unwrap()]);
    assert!(out.status.success(), "{}", describe(&out));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("the input is cut off"), "{stderr}");

    let opened = read_mcap_py(&ok);
    assert!(opened.status.success(), "{}", describe(&opened));
    let summary: Value = serde_json::from_slice(&opened.stdout).unwrap();
    assert_eq!(summary["problem_count"], 0, "{}", describe(&opened));
    assert_eq!(
        summary["messages"].as_u64().unwrap() as usize,
        before.messages.len() + before.other,
        "every message before the cut, softmesh's and Foxglove's"
    );
    let after = read_recording_file(&ok).unwrap();
    assert!(!after.truncated);
    assert_eq!(after.messages, before.messages);
    assert_eq!(after.other, before.other);
    assert_eq!(after.bad, 0);
}

#[test]
fn recover_refuses_to_overwrite_its_input_and_a_file_that_is_not_mcap() {
    let cut = temp_path("recover-self.mcap");
    std::fs::write(&cut, &flushed_recording()[..2000]).unwrap();
    let out = softmesh(&[
        "recover",
        cut.to_str().unwrap(),
        "-o",
        cut.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
    let text = temp_path("recover-text.mcap");
    std::fs::write(&text, "not an mcap file").unwrap();
    let ok = temp_path("recover-text-ok.mcap");
    let out = softmesh(&[
        "recover",
        text.to_str().unwrap(),
        "-o",
        ok.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not an MCAP file"));
}
