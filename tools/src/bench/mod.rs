//! `softmesh bench`: the whole pipeline with real processes and real
//! transports. The benchmark process stands in for an edge agent (sample
//! sets stamped when "decoded", published as the agent publishes them) and
//! for the controller (it receives the fused poses); between them runs the
//! real `softmesh-fusion` binary — or, for the bare transport, a relay
//! doing no softmesh work — over iceoryx2, Zenoh peer to peer, or a Zenoh
//! router. It also sweeps the raw rate one fusion process takes without
//! loss and measures the real `softmesh-edge` replaying 36 boards.

pub mod cost;
mod edge_share;
mod latency;
mod load;
mod models;
mod nodes;
mod realtime;
pub mod relay;
mod report;
mod throughput;

use std::path::PathBuf;
use std::sync::atomic::{AtomicU32, Ordering};

use clap::{Args, ValueEnum};

pub use latency::Hops;
pub use report::BenchReport;

use crate::ToolError;

/// Parts of the benchmark.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Part {
    /// Wire sizes and the joint and finger model updates, in-process.
    Models,
    /// End-to-end latency over iceoryx2, Zenoh p2p and a Zenoh router, with the bare transport beside it.
    Latency,
    /// Highest lossless raw rate into one fusion process, for 1..1000 joints.
    Throughput,
    /// CPU share of the edge agent replaying 36 boards at 100 Hz.
    Edge,
    /// Instructions per sample through the fusion node (valgrind's callgrind).
    Cost,
}

/// `softmesh bench`
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Seconds each latency measurement records (after a warm-up).
    #[arg(long, default_value_t = 5.0, value_name = "SECONDS")]
    pub duration: f64,
    /// Transports of the latency part (default: all).
    #[arg(long, value_delimiter = ',', value_name = "HOPS,...")]
    pub hops: Vec<latency::Hops>,
    /// Joint counts of the throughput sweep.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "1,10,100,1000",
        value_name = "N,..."
    )]
    pub joints: Vec<usize>,
    /// Joints of the fusion process whose memory and CPU are measured at
    /// 100 Hz (part of the throughput part).
    #[arg(long, default_value_t = 100, value_name = "N")]
    pub footprint_joints: usize,
    /// Seconds each step of the throughput sweep offers its rate.
    #[arg(long, default_value_t = 1.0, value_name = "SECONDS")]
    pub step: f64,
    /// Only these parts (default: all).
    #[arg(long, value_delimiter = ',', value_name = "PART,...")]
    pub only: Vec<Part>,
    /// Where the child processes' configs, logs and candump file go
    /// [default: a new directory under the system temp dir].
    #[arg(long, value_name = "DIR")]
    pub work_dir: Option<PathBuf>,
    /// Print the report as JSON on stdout (the table goes to stderr).
    #[arg(long)]
    pub json: bool,
    /// Run the benchmark and every process it starts under real-time
    /// scheduling (SCHED_FIFO at this priority, 1-99), as a robot's
    /// control processes would run: on a machine busy with other work the
    /// latency tail is then the pipeline's, not the time-sharing
    /// scheduler's. Needs root or CAP_SYS_NICE. The latency part's
    /// saturation search is skipped under it (real-time threads at full
    /// load starve each other and the kernel throttles them).
    ///
    /// Example: sudo target/release/softmesh bench --only latency --hops iceoryx2 --realtime 50
    #[arg(long, value_name = "PRIORITY")]
    pub realtime: Option<i32>,
}

/// What every measurement needs: the binaries and a scratch directory.
pub struct Context {
    pub fusion_bin: PathBuf,
    pub edge_bin: PathBuf,
    pub self_bin: PathBuf,
    pub dir: PathBuf,
    pub duration_s: f64,
    pub step_s: f64,
    /// SCHED_FIFO priority the benchmark runs at (`--realtime`).
    pub realtime: Option<i32>,
}

impl Context {
    /// Length of each latency measurement window.
    pub fn duration(&self) -> std::time::Duration {
        std::time::Duration::from_secs_f64(self.duration_s)
    }

    /// Writes a fusion config for `site` (`joints` joints j1.. of a1..a4)
    /// and starts `softmesh-fusion` on it.
    pub fn start_fusion(
        &self,
        site: &str,
        joints: usize,
        (ingest, ingest_wait): (&str, &str),
        publish_iceoryx2: bool,
        (link, health): (&nodes::ZenohLink, nodes::HealthReports),
    ) -> Result<nodes::Node, ToolError> {
        let config = self.dir.join(format!("{site}-fusion.toml"));
        let text = nodes::fusion_config(
            site,
            joints,
            (ingest, ingest_wait),
            publish_iceoryx2,
            link,
            health,
        );
        std::fs::write(&config, text).map_err(|e| ToolError::File {
            path: config.clone(),
            detail: e.to_string(),
        })?;
        let log = self.dir.join(format!("{site}-fusion.log"));
        let args = ["--config".to_owned(), config.display().to_string()];
        nodes::Node::start("softmesh-fusion", &self.fusion_bin, &args, &log)
    }

    /// A site (key prefix, iceoryx2 service names) no other measurement uses.
    pub fn fresh_site(&self) -> String {
        static NEXT: AtomicU32 = AtomicU32::new(0);
        format!(
            "bench{}x{}",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        )
    }
}

/// A progress line on stderr.
pub fn progress(line: &str) {
    eprintln!("softmesh bench: {line}");
}

fn machine(realtime: Option<i32>) -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find_map(|l| l.strip_prefix("model name"))
                .map(|r| r.trim_start_matches([' ', '\t', ':']).trim().to_owned())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease").unwrap_or_default();
    let build = if cfg!(debug_assertions) {
        "debug build"
    } else {
        "release build"
    };
    let scheduling = match realtime {
        Some(p) => format!(", SCHED_FIFO priority {p}"),
        None => String::new(),
    };
    format!(
        "{cpu}, {cores} cores, Linux {}, {build}{scheduling}",
        kernel.trim()
    )
}

/// Runs the selected parts and prints the report.
pub fn run(args: BenchArgs) -> Result<(), ToolError> {
    if !(args.duration > 0.0 && args.step > 0.0) {
        return Err(ToolError::Usage(
            "--duration and --step must be positive seconds".into(),
        ));
    }
    if args.joints.iter().any(|&n| n == 0 || n > 4096) {
        return Err(ToolError::Usage(
            "--joints: each count must be 1..=4096".into(),
        ));
    }
    if let Some(priority) = args.realtime {
        realtime::run_at_fifo_priority(priority)?;
        progress(&format!(
            "running under SCHED_FIFO priority {priority}, and so does every process started"
        ));
    }
    let wants = |p: Part| args.only.is_empty() || args.only.contains(&p);
    let dir = match &args.work_dir {
        Some(d) => d.clone(),
        None => std::env::temp_dir().join(format!("softmesh-bench-{}", std::process::id())),
    };
    std::fs::create_dir_all(&dir).map_err(|e| ToolError::File {
        path: dir.clone(),
        detail: e.to_string(),
    })?;
    let ctx = Context {
        fusion_bin: nodes::sibling_binary("softmesh-fusion")?,
        edge_bin: nodes::sibling_binary("softmesh-edge")?,
        self_bin: std::env::current_exe().map_err(|e| ToolError::Failed(e.to_string()))?,
        dir: dir.clone(),
        duration_s: args.duration,
        step_s: args.step,
        realtime: args.realtime,
    };
    if cfg!(debug_assertions) {
        progress("this is a debug build: figures are not representative (use --release)");
    }
    progress(&format!("scratch directory {}", dir.display()));
    let mut report = BenchReport {
        machine: machine(args.realtime),
        sample_bytes: load::sample_bytes(),
        cycle_bytes_per_sample: load::cycle_bytes() as f64 / load::ACTUATORS as f64,
        bus_bytes_per_sample: load::bus_cycle_bytes() as f64
            / (load::BUS_JOINTS * load::ACTUATORS) as f64,
        models: None,
        cost: None,
        latency: Vec::new(),
        throughput: Vec::new(),
        footprint: None,
        edge: Vec::new(),
    };
    if wants(Part::Models) {
        progress("timing the joint and finger model updates");
        report.models = Some(models::model_timings()?);
    }
    if wants(Part::Cost) {
        report.cost = Some(cost::measure(&ctx)?);
    }
    if wants(Part::Latency) {
        let hops = if args.hops.is_empty() {
            latency::Hops::ALL.to_vec()
        } else {
            args.hops.clone()
        };
        report.latency = latency::run_all(&ctx, &hops)?;
    }
    if wants(Part::Throughput) {
        report.throughput = throughput::sweep(&ctx, &args.joints)?;
        report.footprint = Some(throughput::realistic_footprint(
            &ctx,
            args.footprint_joints,
        )?);
    }
    if wants(Part::Edge) {
        report.edge = edge_share::measure_all(&ctx)?;
    }
    if args.json {
        eprint!("{}", report.table());
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", report.table());
    }
    if args.work_dir.is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
    Ok(())
}
