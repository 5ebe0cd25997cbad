//! Instructions per sample: a cost figure that does not depend on the
//! machine's speed or load, so a 10 % change shows on a noisy 2-core VM
//! where timings move ±30 % between runs.
//!
//! Two figures:
//!
//! * **through the fusion node**: `softmesh bench-cost-kernel --samples N`
//!   (hidden) runs the sans-I/O fusion node — decode, clock, aligner,
//!   estimator, models, history and the fused messages' encoding,
//!   everything the fusion process does to a sample but the transports —
//!   over `N` synthetic actuator samples of nine joints at 100 Hz, stamped
//!   by a counter (no clock, no I/O: the same instructions every run, to
//!   0.01 %, as hash seeds differ);
//! * **through the fusion process**: the real `softmesh-fusion` under
//!   callgrind, taking nine joints' samples over Zenoh at their real rate
//!   (3600 samples/s) from the benchmark: the node's work plus Zenoh's
//!   receiving and publishing, the ingest queue, the health reports (at
//!   the default 1 s) and
//!   whatever the process does while it waits.
//!
//! Each runs for two sample counts, and the figure is the difference in
//! instructions over the difference in samples, so start-up and set-up
//! cancel out.

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use clap::Args;
use softmesh_fusion::encoded::EncodedBatch;
use softmesh_fusion::model::ModelCalibration;
use softmesh_fusion::node::{Arrival, FusionNode, Via};
use softmesh_fusion::FusionEngine;
use softmesh_schema::{codec, keys, Mesh, SourceId};

use super::load::{bench_sample, offer, Batch, SetPublisher, ACTUATORS};
use super::nodes::{free_port, fusion_config, HealthReports, Node, ZenohLink};
use super::report::CostFigures;
use super::{progress, Context};
use crate::ToolError;

/// Joints of the kernel (a bus's worth).
const JOINTS: usize = 9;
/// One cycle every 10 ms, as the boards.
const PERIOD_NS: u64 = 10_000_000;
/// The kernel's first stamp (any fixed time).
const T0_NS: u64 = 1_800_000_000_000_000_000;
/// Sample counts of the two callgrind runs of the node.
const RUNS: [usize; 2] = [JOINTS * ACTUATORS * 200, JOINTS * ACTUATORS * 1000];
/// The fusion process's input rate: nine joints at 100 Hz [samples/s].
const PROCESS_RATE: f64 = (JOINTS * ACTUATORS * 100) as f64;
/// Seconds of input of the two callgrind runs of the process.
const PROCESS_RUNS_S: [f64; 2] = [5.0, 15.0];

/// `softmesh bench-cost-kernel` (started by `softmesh bench`).
#[derive(Debug, Args)]
pub struct KernelArgs {
    /// Actuator samples to fuse (whole cycles of nine joints).
    #[arg(long)]
    pub samples: usize,
}

/// Fuses `args.samples` samples and prints how many fused messages came out.
pub fn run_kernel(args: KernelArgs) -> Result<(), ToolError> {
    let fused = fuse_samples(args.samples)?;
    println!("{} samples, {fused} fused messages", args.samples);
    Ok(())
}

/// Feeds `samples` synthetic samples (whole cycles of nine joints, in
/// actuator order) through a fusion node; returns the fused messages made.
pub fn fuse_samples(samples: usize) -> Result<u64, ToolError> {
    let usage = |e: String| ToolError::Failed(format!("cost kernel: {e}"));
    let site = "benchcost";
    let mut config = String::from("site = \"benchcost\"\n");
    for j in 1..=JOINTS {
        config.push_str(&format!("[[joints]]\ndevice = \"j{j}\"\n"));
    }
    let calibration = ModelCalibration::default();
    let resolved = softmesh_fusion::engine_config::parse_engine_config(&config, &calibration)
        .map_err(|e| usage(e.to_string()))?;
    let engine = FusionEngine::new(resolved, calibration).map_err(|e| usage(e.to_string()))?;
    let mut node = FusionNode::new(engine).map_err(|e| usage(e.to_string()))?;
    let mesh = Mesh::new(site, None).map_err(|e| usage(e.to_string()))?;
    let streams: Vec<(String, SourceId)> = (1..=JOINTS)
        .flat_map(|j| (1..=ACTUATORS).map(move |a| (j, a)))
        .map(|(j, a)| {
            let key = keys::raw(&mesh, format!("j{j}"), format!("a{a}"))
                .map_err(|e| usage(e.to_string()))?;
            let source =
                SourceId::new(&format!("ospj-{j}-{a}")).map_err(|e| usage(e.to_string()))?;
            Ok((key.as_str().to_owned(), source))
        })
        .collect::<Result<_, ToolError>>()?;
    let mut payload = Vec::new();
    let mut batch = EncodedBatch::new();
    let mut fused = 0u64;
    let cycles = samples / streams.len();
    for cycle in 0..cycles as u64 {
        let stamp_ns = T0_NS + cycle * PERIOD_NS;
        for (i, (key, source)) in streams.iter().enumerate() {
            let sample = bench_sample(source.clone(), i % ACTUATORS, stamp_ns, cycle + 1);
            payload.clear();
            codec::encode_into(&sample, &mut payload).map_err(|e| usage(e.to_string()))?;
            // Received 1 ms after the stamp, as over a quiet link.
            let received_ns = stamp_ns + 1_000_000;
            node.handle_timeout(received_ns);
            node.handle_payload(Arrival {
                key,
                payload: &payload,
                received_ns,
                via: Via::Zenoh,
            })
            .map_err(|e| usage(e.to_string()))?;
            // As the fusion service: every output encoded once, together.
            batch.clear();
            node.drain_encoded(&mut batch);
            fused += batch.len() as u64;
        }
    }
    Ok(fused)
}

/// Instructions per sample through the engine, measured with callgrind;
/// `None` figures (and a reason) where valgrind is not installed.
pub fn measure(ctx: &Context) -> Result<CostFigures, ToolError> {
    let version = match Command::new("valgrind").arg("--version").output() {
        Ok(out) if out.status.success() => String::from_utf8_lossy(&out.stdout).trim().to_owned(),
        _ => {
            progress("valgrind not found: no instruction counts (apt-get install valgrind)");
            return Ok(CostFigures {
                valgrind: None,
                engine_instructions_per_sample: None,
                process_instructions_per_sample: None,
                process_samples_taken: None,
            });
        }
    };
    let mut counts = Vec::with_capacity(RUNS.len());
    for samples in RUNS {
        progress(&format!(
            "counting instructions: the fusion node over {samples} samples under callgrind"
        ));
        counts.push(kernel_instructions(ctx, samples)?);
    }
    let per_sample = (counts[1] as f64 - counts[0] as f64) / (RUNS[1] - RUNS[0]) as f64;
    let mut runs = Vec::with_capacity(PROCESS_RUNS_S.len());
    for seconds in PROCESS_RUNS_S {
        progress(&format!(
            "counting instructions: softmesh-fusion under callgrind, {seconds} s of nine joints' samples"
        ));
        runs.push(process_instructions(ctx, seconds)?);
    }
    let (sent, taken) = (
        runs[1].sent - runs[0].sent,
        runs[1].taken.saturating_sub(runs[0].taken),
    );
    Ok(CostFigures {
        valgrind: Some(version),
        engine_instructions_per_sample: Some(per_sample),
        process_instructions_per_sample: Some(
            (runs[1].instructions as f64 - runs[0].instructions as f64) / sent.max(1) as f64,
        ),
        process_samples_taken: Some((taken, sent)),
    })
}

/// One callgrind run of the fusion process.
struct ProcessRun {
    instructions: u64,
    /// Samples the benchmark published.
    sent: u64,
    /// Payloads the process says it received (its `fusion stopped` line).
    taken: u64,
}

/// Runs `softmesh-fusion` under callgrind while `seconds` of samples are
/// published to it over Zenoh, then stops it and reads its count.
fn process_instructions(ctx: &Context, seconds: f64) -> Result<ProcessRun, ToolError> {
    let site = ctx.fresh_site();
    let port = free_port()?;
    let config = ctx.dir.join(format!("{site}-fusion.toml"));
    let text = fusion_config(
        &site,
        JOINTS,
        ("zenoh", "event"),
        false,
        &ZenohLink::listening_on(port),
        HealthReports::Default,
    );
    std::fs::write(&config, text).map_err(|e| ToolError::File {
        path: config.clone(),
        detail: e.to_string(),
    })?;
    let out_file = ctx.dir.join(format!("{site}-callgrind.out"));
    let log = ctx.dir.join(format!("{site}-fusion.log"));
    let args = [
        "--tool=callgrind".to_owned(),
        format!("--callgrind-out-file={}", out_file.display()),
        ctx.fusion_bin.display().to_string(),
        "--config".to_owned(),
        config.display().to_string(),
    ];
    let mut fusion = Node::start_logging(
        "softmesh-fusion (callgrind)",
        Path::new("valgrind"),
        &args,
        &log,
        "info",
    )?;
    fusion.wait_listening(port)?;
    let zenoh = softmesh_transport::ZenohTransport::open(&ZenohLink::peer_of(port).settings())?;
    let mut publisher = SetPublisher::new(&site, JOINTS, Some(zenoh), None, Batch::Sample)?;
    // The same settling time in both runs: it cancels in the difference.
    std::thread::sleep(Duration::from_secs(2));
    let offered = offer(
        &mut publisher,
        PROCESS_RATE,
        Duration::from_secs_f64(seconds),
    );
    std::thread::sleep(Duration::from_secs(2));
    if !fusion.interrupt_and_wait(Duration::from_secs(60)) {
        return Err(ToolError::Failed(format!(
            "softmesh-fusion under callgrind did not stop within 60 s; its log: {}",
            log.display()
        )));
    }
    let taken = std::fs::read_to_string(&log)
        .ok()
        .and_then(|text| received_payloads(&text))
        .unwrap_or(0);
    Ok(ProcessRun {
        instructions: total_instructions(&out_file)?,
        sent: offered.sets * ACTUATORS as u64,
        taken,
    })
}

/// The `received=` count of the fusion process's `fusion stopped` line.
fn received_payloads(log: &str) -> Option<u64> {
    let line = log.lines().rev().find(|l| l.contains("fusion stopped"))?;
    let rest = &line[line.find("received=")? + "received=".len()..];
    rest.split(|c: char| !c.is_ascii_digit())
        .next()?
        .parse()
        .ok()
}

/// Instructions (callgrind's `Ir`) of one kernel run over `samples`.
fn kernel_instructions(ctx: &Context, samples: usize) -> Result<u64, ToolError> {
    let out_file = ctx.dir.join(format!("callgrind-{samples}.out"));
    let output = Command::new("valgrind")
        .arg("--tool=callgrind")
        .arg(format!("--callgrind-out-file={}", out_file.display()))
        .arg(&ctx.self_bin)
        .args(["bench-cost-kernel", "--samples", &samples.to_string()])
        .output()
        .map_err(|e| ToolError::Failed(format!("valgrind: {e}")))?;
    if !output.status.success() {
        return Err(ToolError::Failed(format!(
            "the cost kernel under callgrind failed: {}",
            String::from_utf8_lossy(&output.stderr)
        )));
    }
    total_instructions(&out_file)
}

/// The `summary:` (or `totals:`) line of a callgrind output file.
fn total_instructions(path: &Path) -> Result<u64, ToolError> {
    let text = std::fs::read_to_string(path).map_err(|e| ToolError::File {
        path: path.to_owned(),
        detail: e.to_string(),
    })?;
    parse_total(&text).ok_or_else(|| ToolError::File {
        path: path.to_owned(),
        detail: "no `summary:` or `totals:` line: not a callgrind output file".into(),
    })
}

fn parse_total(text: &str) -> Option<u64> {
    text.lines()
        .find_map(|l| {
            l.strip_prefix("summary:")
                .or_else(|| l.strip_prefix("totals:"))
        })
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|n| n.parse().ok())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_kernel_fuses_every_joint_each_cycle_the_same_way_every_run() {
        let cycles = 50;
        let fused = fuse_samples(JOINTS * ACTUATORS * cycles).unwrap();
        // A pose and a wrench per joint per complete cycle (the last
        // cycle's sets may still wait for their successor).
        assert!(
            fused >= (2 * JOINTS * (cycles - 2)) as u64,
            "{fused} fused messages for {cycles} cycles of {JOINTS} joints"
        );
        assert_eq!(fuse_samples(JOINTS * ACTUATORS * cycles).unwrap(), fused);
    }

    #[test]
    fn the_instruction_total_is_read_from_callgrind_s_summary_line() {
        let text = "version: 1\ncreator: callgrind-3.19.0\nevents: Ir\nsummary: 123456789\n";
        assert_eq!(parse_total(text), Some(123_456_789));
        assert_eq!(parse_total("events: Ir\ntotals: 42 7\n"), Some(42));
        assert_eq!(parse_total("events: Ir\n"), None);
    }

    #[test]
    fn the_received_count_is_read_from_the_fusion_process_s_last_line() {
        let log =
            "INFO fusion running\nINFO received=12 published=3 undecodable=0 fusion stopped\n";
        assert_eq!(received_payloads(log), Some(12));
        assert_eq!(received_payloads("INFO fusion running\n"), None);
    }
}
