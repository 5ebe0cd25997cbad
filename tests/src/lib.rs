//! Harness for softmesh's cross-process integration tests: the real
//! binaries, each test on its own Zenoh key prefix (site), iceoryx2 service
//! names (the site is part of every key) and loopback port, with multicast
//! scouting off.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

pub mod fusion_health;
pub mod hosts;
pub mod node;
pub mod python;

/// The `[engine]` device lines of the simulated demo robot (`--sim
/// demo`): joints j1 and j2 stacked into the chain `arm`, and the gripper.
pub const DEMO_ROBOT_DEVICES: &str = "[[engine.joints]]\ndevice = \"j1\"\n\
    [[engine.joints]]\ndevice = \"j2\"\n\
    [[engine.chains]]\ndevice = \"arm\"\njoints = [\"j1\", \"j2\"]\n\
    [[engine.grippers]]\ndevice = \"gripper\"\n";

/// The workspace root.
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Builds the three binaries once per test process and returns the
/// directory holding them.
pub fn bin_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let mut build = Command::new(cargo);
        // The variables cargo sets for this test process describe this
        // package; build scripts that track one (ring's tracks
        // CARGO_MANIFEST_DIR) would otherwise see a change and rebuild
        // themselves and everything above them (zenoh) on every test run.
        for (name, _) in std::env::vars_os() {
            let name = name.to_string_lossy();
            if name.starts_with("CARGO_PKG_")
                || name.starts_with("CARGO_BIN_EXE_")
                || matches!(
                    name.as_ref(),
                    "CARGO_MANIFEST_DIR"
                        | "CARGO_MANIFEST_PATH"
                        | "CARGO_CRATE_NAME"
                        | "CARGO_PRIMARY_PACKAGE"
                        | "CARGO_TARGET_TMPDIR"
                        | "OUT_DIR"
                )
            {
                build.env_remove(name.as_ref());
            }
        }
        let status = build
            .current_dir(workspace())
            .args([
                "build",
                "--quiet",
                "-p",
                "softmesh-edge",
                "-p",
                "softmesh-fusion-service",
                "-p",
                "softmesh-tools",
                "--bins",
            ])
            .status()
            .expect("cargo can be run");
        assert!(status.success(), "building the softmesh binaries failed");
        let target = std::env::var("CARGO_TARGET_DIR")
            .map(PathBuf::from)
            .unwrap_or_else(|_| workspace().join("target"));
        target.join("debug")
    })
}

/// Path of one binary (`softmesh`, `softmesh-edge`, `softmesh-fusion`).
pub fn bin(name: &str) -> PathBuf {
    bin_dir().join(name)
}

/// A site name no other test (in any process) uses.
pub fn unique_site(test: &str) -> String {
    static NEXT: AtomicU32 = AtomicU32::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let clean: String = test
        .chars()
        .filter(|c| c.is_ascii_alphanumeric())
        .take(16)
        .collect();
    format!("t{clean}{}x{n}", std::process::id())
}

/// A free TCP port on loopback.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free loopback port")
}

/// `tcp/127.0.0.1:<port>`.
pub fn endpoint(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

/// A child process killed when dropped; its stderr is kept for failures.
pub struct Proc {
    pub name: String,
    child: Option<Child>,
    log: PathBuf,
}

impl Proc {
    /// Starts `bin` with `args`, stderr and stdout to a log file, logging
    /// at `info` (`SOFTMESH_TEST_LOG` sets its `RUST_LOG` instead, e.g.
    /// `SOFTMESH_TEST_LOG=debug,zenoh_ext=trace`).
    pub fn spawn(name: &str, bin: &Path, args: &[String]) -> Proc {
        let log = std::env::temp_dir().join(format!(
            "softmesh-{name}-{}-{}.log",
            std::process::id(),
            unique_site("log")
        ));
        let file = std::fs::File::create(&log).expect("log file");
        let child = Command::new(bin)
            .args(args)
            .env(
                "RUST_LOG",
                std::env::var("SOFTMESH_TEST_LOG").unwrap_or("info,zenoh=warn".into()),
            )
            // A domain of the user's shell would put every test's
            // processes on one mesh: each test names its own.
            .env_remove("SOFTMESH_DOMAIN")
            .stdout(file.try_clone().expect("log file"))
            .stderr(file)
            .stdin(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", bin.display()));
        Proc {
            name: name.to_owned(),
            child: Some(child),
            log,
        }
    }

    /// The process id while it runs (not yet killed).
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }

    /// The process's resident memory now [KiB] (`VmRSS`); `None` once it
    /// is killed or gone.
    pub fn rss_kib(&self) -> Option<u64> {
        let status = std::fs::read_to_string(format!("/proc/{}/status", self.pid()?)).ok()?;
        status
            .lines()
            .find_map(|l| l.strip_prefix("VmRSS:"))
            .and_then(|v| v.split_whitespace().next()?.parse().ok())
    }

    /// What the process wrote so far.
    pub fn log(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// Waits for the process to exit by itself; looks at least once, so
    /// a zero `timeout` asks whether it has exited already.
    pub fn wait(&mut self, timeout: Duration) -> Option<std::process::ExitStatus> {
        let deadline = Instant::now() + timeout;
        let child = self.child.as_mut()?;
        loop {
            if let Ok(Some(status)) = child.try_wait() {
                return Some(status);
            }
            if Instant::now() >= deadline {
                return None;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Waits until the process's log contains `needle`; `false` if it has
    /// not after `timeout`, or if the process exited without writing it.
    pub fn wait_for_log(&mut self, needle: &str, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        loop {
            if self.log().contains(needle) {
                return true;
            }
            let exited = self
                .child
                .as_mut()
                .is_none_or(|c| matches!(c.try_wait(), Ok(Some(_))));
            if exited {
                // Everything it wrote is in the log now.
                return self.log().contains(needle);
            }
            if Instant::now() >= deadline {
                return false;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Stops the process (SIGKILL) now.
    pub fn kill(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.kill();
        if std::thread::panicking() {
            eprintln!("---- log of {} ----\n{}", self.name, self.log());
        }
        let _ = std::fs::remove_file(&self.log);
    }
}

/// Runs a command to completion and returns its output.
pub fn run(bin: &Path, args: &[&str]) -> Output {
    Command::new(bin)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", bin.display()))
}

/// Starts `softmesh-fusion --config <config>`, its log kept as "fusion".
pub fn spawn_fusion(config: &Path) -> Proc {
    Proc::spawn(
        "fusion",
        &bin("softmesh-fusion"),
        &["--config".into(), config.display().to_string()],
    )
}

/// Starts a fusion process for joint `j1` of `site`, listening on
/// loopback `port`; `settings` are extra top-level lines of its config
/// (`ingest = "auto"`, ...), `engine` extra lines of its `[engine]` table.
pub fn spawn_joint_fusion(site: &str, port: u16, settings: &str, engine: &str) -> Proc {
    let config = temp_file(
        "fusion.toml",
        &format!(
            "{settings}\n[zenoh]\nlisten = [\"{}\"]\n[engine]\nsite = \"{site}\"\n{engine}\n\
             [[engine.joints]]\ndevice = \"j1\"\n",
            endpoint(port)
        ),
    );
    spawn_fusion(&config)
}

/// Subscribers to joint `j1`'s fused poses and to the fusion process's
/// health reports on `site`.
pub fn joint_poses_and_health(
    observer: &softmesh_transport::ZenohTransport,
    site: &str,
) -> (
    softmesh_transport::zenoh_bus::ZenohSubscriber,
    softmesh_transport::zenoh_bus::ZenohSubscriber,
) {
    use softmesh_schema::{keys, FusedKind};
    use softmesh_transport::Transport;
    let poses = observer
        .subscriber(&keys::fused(site, "j1", FusedKind::Pose).expect("valid key"))
        .expect("pose subscriber");
    let health = observer
        .subscriber(&keys::health(site, "fusion").expect("valid key"))
        .expect("health subscriber");
    (poses, health)
}

/// The number of raw samples an edge agent published, from the
/// `samples=<n>` of its "agent stopped" log line.
pub fn agent_samples_published(log: &str) -> u64 {
    let line = log
        .lines()
        .find(|l| l.contains("agent stopped"))
        .unwrap_or_else(|| panic!("the agent logged its end:\n{log}"));
    let after = line
        .split("samples=")
        .nth(1)
        .unwrap_or_else(|| panic!("{line}"));
    let digits: String = after.chars().take_while(char::is_ascii_digit).collect();
    digits.parse().unwrap_or_else(|_| panic!("{line}"))
}

/// A Zenoh session for the test itself (another process's view of the mesh).
pub fn test_session(connect: &str) -> softmesh_transport::ZenohTransport {
    softmesh_transport::ZenohTransport::open(&softmesh_transport::ZenohSettings::loopback(
        vec![],
        vec![connect.to_owned()],
    ))
    .expect("test zenoh session")
}

/// A Zenoh router of the test's own listening on loopback `port`
/// (scouting off): the session every process of the test connects to; a
/// router, so what one of them publishes reaches the others (peers that
/// only connect to a third peer do not hear each other).
pub fn test_router(port: u16) -> softmesh_transport::ZenohTransport {
    softmesh_transport::ZenohTransport::open(&softmesh_transport::ZenohSettings {
        mode: softmesh_transport::ZenohMode::Router,
        ..softmesh_transport::ZenohSettings::loopback(vec![endpoint(port)], vec![])
    })
    .expect("test zenoh router")
}

/// `softmesh-edge --sim <scenario>` on `site`, a client of the test's
/// router on `port`.
pub fn spawn_sim_edge(scenario: &str, site: &str, port: u16) -> Proc {
    Proc::spawn(
        "edge",
        &bin("softmesh-edge"),
        &[
            "--sim".into(),
            scenario.into(),
            "--site".into(),
            site.into(),
            "--zenoh-connect".into(),
            endpoint(port),
        ],
    )
}

/// Waits until `session` knows of a subscriber on `key` in another session
/// (a process under test has subscribed and its declaration has reached
/// `session`): polls the matching status of a publisher that only counts
/// remote subscribers, so `session`'s own subscribers do not answer for
/// it. `false` if none appeared within `timeout`.
pub fn wait_for_remote_subscriber(
    session: &softmesh_transport::ZenohTransport,
    key: &softmesh_schema::KeyExpr,
    timeout: Duration,
) -> bool {
    session
        .wait_for_remote_subscriber(key, timeout)
        .expect("matching probe")
}

/// Polls `check` until it returns `Some` or `timeout` passes.
pub fn eventually<T>(timeout: Duration, mut check: impl FnMut() -> Option<T>) -> Option<T> {
    let deadline = Instant::now() + timeout;
    while Instant::now() < deadline {
        if let Some(v) = check() {
            return Some(v);
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    None
}

/// Writes `text` to a fresh temporary file and returns its path.
pub fn temp_file(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(unique_site("dir"));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join(name);
    std::fs::write(&path, text).expect("temp file");
    path
}

/// Runs a Python script from `tests/reference/`, failing (never skipping)
/// with an install hint when Python or a package is missing.
pub fn python(script: &str, args: &[&str]) -> Output {
    let path = workspace().join("tests/reference").join(script);
    let out = Command::new(python::python3())
        .arg(&path)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("python3 is required for this test ({e}); install it and `pip install -r tests/requirements.txt`"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !stderr.contains("ModuleNotFoundError"),
        "a Python package is missing: pip install -r tests/requirements.txt\n{stderr}"
    );
    out
}

/// Runs `ip ARGS` (network namespaces, veth pairs for the multi-host
/// tests); the error names the command and what `ip` said.
pub fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| format!("cannot run ip: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

/// A test standing in for a joint's agent: one Zenoh publisher and one
/// source id per actuator stream (`raw/<device>/a1..a4`, sources
/// `<prefix>.a1..a4`).
pub struct ActuatorStreams {
    pub publishers: Vec<softmesh_transport::zenoh_bus::ZenohPublisher>,
    pub sources: Vec<softmesh_schema::SourceId>,
}

impl ActuatorStreams {
    pub fn new(
        session: &softmesh_transport::ZenohTransport,
        site: &str,
        device: &str,
        prefix: &str,
    ) -> Self {
        use softmesh_transport::Transport;
        let publishers = (1..=4)
            .map(|i| {
                let key = softmesh_schema::keys::raw(site, device, format!("a{i}")).unwrap();
                session.publisher(&key, "ActuatorSample").unwrap()
            })
            .collect();
        let sources = (1..=4)
            .map(|i| softmesh_schema::SourceId::new(&format!("{prefix}.a{i}")).unwrap())
            .collect();
        Self {
            publishers,
            sources,
        }
    }
}

/// Publishes an actuator sample numbered `sequence` of `source`, stamped now.
pub fn publish_actuator_sample(
    publisher: &softmesh_transport::zenoh_bus::ZenohPublisher,
    source: &softmesh_schema::SourceId,
    sequence: u64,
) {
    use softmesh_transport::Publisher;
    let sample = softmesh_schema::ActuatorSample {
        stamp: softmesh_schema::Stamp::new(source.clone(), softmesh_transport::now_ns(), sequence),
        pressure_pa: 10_000.0,
        range_m: 0.05,
        status: softmesh_schema::SampleStatus::VALID,
    };
    publisher
        .publish(&softmesh_schema::codec::encode(&sample).unwrap())
        .unwrap();
}
