//! Cross-checks `softmesh model` against the independent pure-Python reference
//! implementation of MODELS.md in `tests/reference/`.
//!
//! This test deliberately FAILS (it does not skip) when `python3` is missing:
//! the reference comparison is part of the verification of the model code.

use std::path::PathBuf;
use std::process::{Command, Output};

fn workspace_root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

fn python3(args: &[&str]) -> Output {
    match Command::new("python3")
        .args(args)
        .current_dir(workspace_root())
        .output()
    {
        Ok(out) => out,
        Err(e) => panic!(
            "could not run python3 (required for the reference model comparison): {e}. \
             Install Python 3 (standard library only) and re-run."
        ),
    }
}

fn report(what: &str, out: &Output) -> String {
    format!(
        "{what}: exit status {:?}\n--- stdout ---\n{}\n--- stderr ---\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

#[test]
fn cli_agrees_with_independent_python_reference() {
    let self_test = python3(&["tests/reference/models_reference.py"]);
    let text = report("python3 tests/reference/models_reference.py", &self_test);
    println!("{text}");
    assert!(
        self_test.status.success(),
        "reference self test failed\n{text}"
    );

    let exe = env!("CARGO_BIN_EXE_softmesh");
    let compare = python3(&[
        "tests/reference/compare_cli.py",
        "--bin",
        exe,
        "--cases",
        "150",
        "--seed",
        "7",
    ]);
    let text = report("python3 tests/reference/compare_cli.py", &compare);
    println!("{text}");
    assert!(
        compare.status.success(),
        "softmesh model disagrees with the Python reference\n{text}"
    );
}
