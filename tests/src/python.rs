//! The Python the tests compare against: a virtual environment under the
//! target directory, made on first use from `tests/requirements.txt`, so
//! `cargo test --workspace` prepares it itself on a fresh machine (it needs
//! `python3` with its `venv` module, and the network the first time).
//!
//! The environment sees the system's packages (`--system-site-packages`):
//! where the pinned versions are installed already, pip installs nothing.
//! It is made again when `tests/requirements.txt` changes. A test using it
//! fails, never skips, when it cannot be made.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use crate::workspace;

/// The interpreter of the tests' Python environment (made on first use).
pub fn python3() -> PathBuf {
    static PYTHON: OnceLock<PathBuf> = OnceLock::new();
    PYTHON.get_or_init(prepare).clone()
}

fn target_dir() -> PathBuf {
    std::env::var("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|_| workspace().join("target"))
}

/// Makes the environment unless one for these requirements exists.
fn prepare() -> PathBuf {
    let requirements_file = workspace().join("tests/requirements.txt");
    let requirements = std::fs::read(&requirements_file).expect("tests/requirements.txt");
    let dir = target_dir().join("python-venv");
    let stamp = |dir: &Path| dir.join("requirements.installed");
    if std::fs::read(stamp(&dir)).ok().as_deref() == Some(&requirements[..]) {
        return dir.join("bin/python3");
    }
    // Built beside the final place and moved there whole, so a test process
    // never sees (or leaves) a half-made environment.
    let building = target_dir().join(format!("python-venv.building-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&building);
    run(
        Command::new("python3")
            .args(["-m", "venv", "--system-site-packages"])
            .arg(&building),
        "python3 -m venv (install Python 3 with its venv module, e.g. apt install python3-venv)",
    );
    run(
        Command::new(building.join("bin/python3"))
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
                "-r",
            ])
            .arg(&requirements_file),
        "pip install -r tests/requirements.txt into the tests' Python environment",
    );
    std::fs::write(stamp(&building), &requirements).expect("requirements stamp");
    let _ = std::fs::remove_dir_all(&dir);
    if std::fs::rename(&building, &dir).is_err() {
        // Another test process moved its own in first: use that one.
        let _ = std::fs::remove_dir_all(&building);
    }
    dir.join("bin/python3")
}

fn run(command: &mut Command, what: &str) {
    let out = command
        .output()
        .unwrap_or_else(|e| panic!("cannot run {what}: {e}"));
    assert!(
        out.status.success(),
        "{what} failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
