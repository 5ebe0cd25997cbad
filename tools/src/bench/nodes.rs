//! The processes a benchmark runs: the real `softmesh-fusion` and
//! `softmesh-edge` binaries (beside this executable), a Zenoh router and
//! the bare relay (this executable's hidden `bench-relay`), each in its own
//! process; and what `/proc` says they cost.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::ToolError;

/// A child process, stopped when dropped; its stderr goes to a log file.
pub struct Node {
    name: String,
    child: Child,
    log: PathBuf,
}

impl Node {
    /// Starts `program args`, its stderr kept in `log` (a file in the
    /// benchmark's directory, named in errors).
    pub fn start(
        name: &str,
        program: &Path,
        args: &[String],
        log: &Path,
    ) -> Result<Self, ToolError> {
        Self::start_logging(name, program, args, log, "warn")
    }

    /// [`Node::start`] with `RUST_LOG` set to `rust_log`.
    pub fn start_logging(
        name: &str,
        program: &Path,
        args: &[String],
        log: &Path,
        rust_log: &str,
    ) -> Result<Self, ToolError> {
        let stderr = std::fs::File::create(log).map_err(|e| ToolError::File {
            path: log.to_owned(),
            detail: e.to_string(),
        })?;
        let child = Command::new(program)
            .args(args)
            .env("RUST_LOG", rust_log)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(stderr)
            .spawn()
            .map_err(|e| {
                ToolError::Failed(format!("cannot start {name} ({}): {e}", program.display()))
            })?;
        Ok(Self {
            name: name.to_owned(),
            child,
            log: log.to_owned(),
        })
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Where its stderr goes.
    pub fn log(&self) -> &Path {
        &self.log
    }

    /// An error if the process has already exited.
    pub fn check_running(&mut self) -> Result<(), ToolError> {
        match self.child.try_wait() {
            Ok(None) => Ok(()),
            Ok(Some(status)) => Err(ToolError::Failed(format!(
                "{} exited early ({status}); its log: {}\n{}",
                self.name,
                self.log.display(),
                tail(&self.log)
            ))),
            Err(e) => Err(ToolError::Failed(format!("{}: {e}", self.name))),
        }
    }

    /// Waits until the process accepts TCP connections on
    /// 127.0.0.1:`port`; an error if it exits or nothing listens in 30 s
    /// (a debug build on a busy machine listens within a few seconds).
    pub fn wait_listening(&mut self, port: u16) -> Result<(), ToolError> {
        if wait_for_port(port, Duration::from_secs(30)) {
            return Ok(());
        }
        self.check_running()?;
        Err(ToolError::Failed(format!(
            "{} does not listen on 127.0.0.1:{port} after 30 s; its log: {}",
            self.name,
            self.log.display()
        )))
    }

    /// CPU time and memory of the process now.
    pub fn usage(&self) -> ProcessUsage {
        ProcessUsage::of(self.pid())
    }
}

impl Node {
    /// Interrupts the process as Ctrl-C would and waits up to `grace` for
    /// it to exit (a process under valgrind writes its output then);
    /// whether it exited by itself.
    pub fn interrupt_and_wait(&mut self, grace: Duration) -> bool {
        let interrupted = Command::new("kill")
            .args(["-INT", &self.child.id().to_string()])
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        let deadline = Instant::now() + grace;
        while interrupted && Instant::now() < deadline {
            if let Ok(Some(_)) = self.child.try_wait() {
                return true;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        false
    }
}

impl Drop for Node {
    /// Interrupts the process (as Ctrl-C would: it releases its iceoryx2
    /// resources and Zenoh sessions), killing it if it has not exited
    /// within two seconds.
    fn drop(&mut self) {
        let interrupted = Command::new("kill")
            .args(["-INT", &self.child.id().to_string()])
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        let deadline = Instant::now() + Duration::from_secs(2);
        while interrupted && Instant::now() < deadline {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn tail(log: &Path) -> String {
    let text = std::fs::read_to_string(log).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(10)..].join("\n")
}

/// CPU time (all live threads) and memory of one process, from `/proc`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ProcessUsage {
    /// Time on a CPU, summed over threads [ns] (`/proc/<pid>/task/*/schedstat`).
    pub cpu_ns: u64,
    /// Resident set size [bytes].
    pub rss_bytes: u64,
    /// Peak resident set size [bytes].
    pub peak_rss_bytes: u64,
}

impl ProcessUsage {
    /// Reads the usage of `pid`; zeros for what cannot be read.
    ///
    /// CPU time is the nanosecond `schedstat` of every live thread plus
    /// the time of threads that have exited, which only the process's
    /// tick counters keep (`/proc/<pid>/stat` minus its live threads',
    /// in 10 ms ticks): a sum over live threads alone falls when a thread
    /// exits.
    pub fn of(pid: u32) -> Self {
        let mut usage = Self::default();
        let mut live_ticks = 0u64;
        if let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) {
            for task in tasks.flatten() {
                let stat =
                    std::fs::read_to_string(task.path().join("schedstat")).unwrap_or_default();
                usage.cpu_ns += stat
                    .split_whitespace()
                    .next()
                    .and_then(|n| n.parse::<u64>().ok())
                    .unwrap_or(0);
                live_ticks += cpu_ticks(&task.path().join("stat"));
            }
        }
        let all_ticks = cpu_ticks(Path::new(&format!("/proc/{pid}/stat")));
        usage.cpu_ns += all_ticks.saturating_sub(live_ticks) * NS_PER_TICK;
        let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
        usage.rss_bytes = status_kib(&status, "VmRSS:") * 1024;
        usage.peak_rss_bytes = status_kib(&status, "VmHWM:") * 1024;
        usage
    }

    /// This process.
    #[cfg(test)]
    pub fn own() -> Self {
        Self::of(std::process::id())
    }
}

/// Nanoseconds per tick of `/proc/*/stat` (USER_HZ, 100 on Linux).
const NS_PER_TICK: u64 = 10_000_000;

/// User plus system ticks of a `/proc/.../stat` file (fields 14 and 15,
/// counted after the parenthesised command name); 0 when unreadable.
fn cpu_ticks(stat: &Path) -> u64 {
    let text = std::fs::read_to_string(stat).unwrap_or_default();
    let Some((_, after_name)) = text.rsplit_once(')') else {
        return 0;
    };
    let fields: Vec<&str> = after_name.split_whitespace().collect();
    let field = |i: usize| {
        fields
            .get(i)
            .and_then(|f| f.parse::<u64>().ok())
            .unwrap_or(0)
    };
    field(11) + field(12)
}

fn status_kib(status: &str, field: &str) -> u64 {
    status
        .lines()
        .find_map(|l| l.strip_prefix(field))
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or(0)
}

/// Bytes the loopback interface has carried so far (`/proc/net/dev`,
/// received side: every byte sent on `lo` is received once), or `None`
/// where it cannot be read.
pub fn loopback_bytes() -> Option<u64> {
    let dev = std::fs::read_to_string("/proc/net/dev").ok()?;
    dev.lines()
        .find_map(|l| l.trim_start().strip_prefix("lo:"))
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|n| n.parse().ok())
}

/// CPU used between two readings, as a share of one core.
pub fn core_share(before: ProcessUsage, after: ProcessUsage, wall: Duration) -> f64 {
    let cpu = after.cpu_ns.saturating_sub(before.cpu_ns) as f64;
    cpu / wall.as_nanos().max(1) as f64
}

/// Where the binaries are: beside this executable (`target/release/`
/// after `cargo build --release --bins`).
pub fn sibling_binary(name: &str) -> Result<PathBuf, ToolError> {
    let exe = std::env::current_exe()
        .map_err(|e| ToolError::Failed(format!("cannot find this executable: {e}")))?;
    let path = exe.with_file_name(name);
    if path.is_file() {
        Ok(path)
    } else {
        Err(ToolError::Usage(format!(
            "{} not found beside {}: build every binary first \
             (cargo build --release --bins) and run target/release/softmesh bench",
            name,
            exe.display()
        )))
    }
}

/// A free TCP port on 127.0.0.1.
pub fn free_port() -> Result<u16, ToolError> {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .map_err(|e| ToolError::Failed(format!("no free loopback port: {e}")))
}

/// Waits until something accepts TCP connections on 127.0.0.1:`port`.
fn wait_for_port(port: u16, timeout: Duration) -> bool {
    let deadline = Instant::now() + timeout;
    while Instant::now() < deadline {
        if std::net::TcpStream::connect(("127.0.0.1", port)).is_ok() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    false
}

/// How a benchmark process reaches Zenoh.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ZenohLink {
    /// `peer` or `client`.
    pub mode: &'static str,
    pub listen: Vec<String>,
    pub connect: Vec<String>,
}

impl ZenohLink {
    /// A peer listening on 127.0.0.1:`port` only.
    pub fn listening_on(port: u16) -> Self {
        Self {
            mode: "peer",
            listen: vec![format!("tcp/127.0.0.1:{port}")],
            connect: vec![],
        }
    }

    /// A peer connecting to 127.0.0.1:`port` (listening on an ephemeral
    /// loopback port itself).
    pub fn peer_of(port: u16) -> Self {
        Self {
            mode: "peer",
            listen: vec!["tcp/127.0.0.1:0".into()],
            connect: vec![format!("tcp/127.0.0.1:{port}")],
        }
    }

    /// A client of the router on 127.0.0.1:`port`.
    pub fn client_of(port: u16) -> Self {
        Self {
            mode: "client",
            listen: vec![],
            connect: vec![format!("tcp/127.0.0.1:{port}")],
        }
    }

    pub fn toml(&self) -> String {
        let list = |v: &[String]| {
            let quoted: Vec<String> = v.iter().map(|e| format!("{e:?}")).collect();
            format!("[{}]", quoted.join(", "))
        };
        format!(
            "[zenoh]\nmode = {:?}\nlisten = {}\nconnect = {}\nmulticast_scouting = false\n",
            self.mode,
            list(&self.listen),
            list(&self.connect)
        )
    }

    pub fn settings(&self) -> softmesh_transport::ZenohSettings {
        softmesh_transport::ZenohSettings {
            mode: if self.mode == "client" {
                softmesh_transport::ZenohMode::Client
            } else {
                softmesh_transport::ZenohMode::Peer
            },
            listen: self.listen.clone(),
            connect: self.connect.clone(),
            ..Default::default()
        }
    }

    /// The same link as command-line flags of the softmesh binaries.
    pub fn args(&self) -> Vec<String> {
        let mut args = vec!["--zenoh-mode".to_owned(), self.mode.to_owned()];
        for e in &self.listen {
            args.extend(["--zenoh-listen".to_owned(), e.clone()]);
        }
        for e in &self.connect {
            args.extend(["--zenoh-connect".to_owned(), e.clone()]);
        }
        args
    }
}

/// Health period of the throughput part's fusion processes [ms]: it reads
/// its accepted counts from these reports, so it bounds how long after a
/// step a backlog may still drain (see `throughput::SETTLE`).
pub const HEALTH_PERIOD_MS: u64 = 50;

/// How often a benchmark's fusion process reports its health.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HealthReports {
    /// The config's default (1 s), as users run it: latency and cost are
    /// measured so, since every report is work on the fusion loop.
    Default,
    /// Every [`HEALTH_PERIOD_MS`], for the throughput part's counts.
    Frequent,
}

/// The fusion config of a benchmark: `joints` joints j1.. with actuators a1..a4.
pub fn fusion_config(
    site: &str,
    joints: usize,
    (ingest, ingest_wait): (&str, &str),
    publish_iceoryx2: bool,
    link: &ZenohLink,
    health: HealthReports,
) -> String {
    let health_line = match health {
        HealthReports::Default => String::new(),
        HealthReports::Frequent => format!("health_period_ms = {HEALTH_PERIOD_MS}\n"),
    };
    let mut text = format!(
        "node = \"bench-fusion\"\n{health_line}ingest = {ingest:?}\n\
         ingest_wait = {ingest_wait:?}\npublish_iceoryx2 = {publish_iceoryx2}\n\n{}\n[engine]\nsite = {site:?}\n",
        link.toml()
    );
    for j in 1..=joints {
        let _ = write!(
            text,
            "\n[[engine.joints]]\ndevice = \"j{j}\"\nactuators = [\"a1\", \"a2\", \"a3\", \"a4\"]\n"
        );
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    /// CPU time of the calling thread [ns] (first field of its `schedstat`).
    fn own_thread_cpu_ns() -> u64 {
        std::fs::read_to_string("/proc/thread-self/schedstat")
            .ok()
            .and_then(|s| s.split_whitespace().next()?.parse().ok())
            .unwrap_or(0)
    }

    #[test]
    fn cpu_time_of_exited_threads_still_counts() {
        let before = ProcessUsage::own();
        let spun_ns = std::thread::spawn(|| {
            // Spins until this thread itself has had 200 ms of CPU, however
            // long that takes in wall time (a busy or slow machine only makes
            // it take longer); the wall deadline only guards against a
            // schedstat that never grows, and then the assertion below fails.
            let guard = Instant::now() + Duration::from_secs(120);
            let mut x = 0u64;
            while own_thread_cpu_ns() < 200_000_000 && Instant::now() < guard {
                for _ in 0..10_000 {
                    x = std::hint::black_box(x.wrapping_mul(31).wrapping_add(1));
                }
            }
            own_thread_cpu_ns()
        })
        .join()
        .unwrap();
        let after = ProcessUsage::own();
        // The thread had >= 200 ms of CPU and is gone; only the process's
        // 10 ms tick counters keep it, so allow a few ticks of rounding.
        assert!(spun_ns >= 200_000_000, "the thread spun {spun_ns} ns");
        assert!(
            after.cpu_ns >= before.cpu_ns + 150_000_000,
            "{before:?} {after:?}"
        );
    }

    #[test]
    fn own_usage_reads_cpu_and_memory_from_proc() {
        let before = ProcessUsage::own();
        let mut x = 0u64;
        for i in 0..5_000_000u64 {
            x = std::hint::black_box(x.wrapping_mul(31).wrapping_add(i));
        }
        let after = ProcessUsage::own();
        assert!(after.cpu_ns > before.cpu_ns, "{before:?} {after:?} {x}");
        assert!(after.rss_bytes > 0 && after.peak_rss_bytes >= after.rss_bytes);
    }

    #[test]
    fn loopback_bytes_grow_when_bytes_cross_loopback() {
        let Some(before) = loopback_bytes() else {
            panic!("/proc/net/dev has no lo line");
        };
        let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let mut out = std::net::TcpStream::connect(listener.local_addr().unwrap()).unwrap();
        let (mut inn, _) = listener.accept().unwrap();
        std::io::Write::write_all(&mut out, &[7u8; 100_000]).unwrap();
        let mut got = vec![0u8; 100_000];
        std::io::Read::read_exact(&mut inn, &mut got).unwrap();
        let after = loopback_bytes().unwrap();
        assert!(after >= before + 100_000, "{before} -> {after}");
    }

    #[test]
    fn fusion_config_parses_as_the_fusion_process_would() {
        let link = ZenohLink::listening_on(7000);
        let text = fusion_config(
            "benchsite",
            3,
            ("zenoh", "spin"),
            false,
            &link,
            HealthReports::Frequent,
        );
        let raw = softmesh_fusion_service::RawServiceConfig::from_toml_str(
            &text,
            Path::new("bench.toml"),
        )
        .expect("the bench's fusion config parses");
        let config = raw.resolve(Path::new(".")).expect("and resolves");
        assert_eq!(config.engine.joints.len(), 3);
        assert_eq!(config.engine.mesh.site().as_str(), "benchsite");
        assert!(!config.publish_iceoryx2);
        assert_eq!(
            config.ingest_wait,
            softmesh_fusion_service::IngestWait::Spin
        );
    }
}
