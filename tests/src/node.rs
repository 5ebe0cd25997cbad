//! Node.js clients written by others (npm packages pinned in
//! `tests/reference/foxglove/package.json`): installed under the target
//! directory on first use, run with `node`. A test using them fails, never
//! skips, when node, npm or the install fails.

use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::Mutex;

use crate::workspace;

/// The scripts and their manifest, in the source tree.
fn source_dir() -> PathBuf {
    workspace().join("tests/reference/foxglove")
}

/// Where the packages are installed: `<target>/foxglove-client`.
fn install_dir() -> PathBuf {
    let target = std::env::var("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|_| workspace().join("target"));
    target.join("foxglove-client")
}

/// Installs the packages (once; again when package.json changed) and
/// copies the scripts beside them; returns the directory.
pub fn install_foxglove_clients() -> PathBuf {
    // Parallel tests share the directory: one install at a time.
    static INSTALL: Mutex<()> = Mutex::new(());
    let _one = INSTALL.lock().unwrap_or_else(|e| e.into_inner());
    let (source, dir) = (source_dir(), install_dir());
    std::fs::create_dir_all(&dir).expect("client directory");
    let manifest = std::fs::read(source.join("package.json")).expect("package.json");
    let installed = std::fs::read(dir.join("package.json")).ok();
    if installed.as_deref() != Some(&manifest[..])
        || !dir.join("node_modules/@foxglove/ws-protocol").exists()
    {
        std::fs::write(dir.join("package.json"), &manifest).expect("copy package.json");
        let out = Command::new("npm")
            .args(["install", "--no-audit", "--no-fund", "--ignore-scripts"])
            .current_dir(&dir)
            .output()
            .unwrap_or_else(|e| {
                panic!("npm is required for this test ({e}): install node and npm")
            });
        assert!(
            out.status.success(),
            "npm install of the Foxglove clients in {} failed:\n{}",
            dir.display(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    for entry in std::fs::read_dir(&source).expect("tests/reference/foxglove") {
        let path = entry.expect("directory entry").path();
        if path.extension().is_some_and(|e| e == "cjs") {
            std::fs::copy(&path, dir.join(path.file_name().unwrap())).expect("copy a client");
        }
    }
    dir
}

/// Runs the client `script` (a `.cjs` file of tests/reference/foxglove)
/// with `args`, installing the clients first.
pub fn run_foxglove_client(script: &str, args: &[&str]) -> Output {
    let dir = install_foxglove_clients();
    Command::new("node")
        .arg(dir.join(script))
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("node is required for this test ({e}): install node"))
}
