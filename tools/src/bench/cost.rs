//! Instructions per sample: a cost figure that does not depend on the
//! machine's speed or load, so a 10 % change shows on a noisy 2-core VM
//! where timings move ±30 % between runs.
//!
//! `softmesh bench-cost-kernel --samples N` (hidden) runs the sans-I/O
//! fusion node — decode, clock, aligner, estimator, models, history and
//! the fused messages' encoding, everything the fusion process does to a
//! sample but the transports — over `N` synthetic actuator samples of nine
//! joints at 100 Hz, stamped by a counter (no clock, no I/O, the same
//! instructions every run). The bench runs it under valgrind's callgrind
//! for two sample counts and divides the difference in instructions by
//! the difference in samples, so start-up and set-up cancel out.

use std::path::Path;
use std::process::Command;

use clap::Args;
use softmesh_fusion::model::ModelCalibration;
use softmesh_fusion::node::{Arrival, FusionNode, Via};
use softmesh_fusion::FusionEngine;
use softmesh_schema::{codec, keys, Mesh, SourceId};

use super::load::{bench_sample, ACTUATORS};
use super::report::CostFigures;
use super::{progress, Context};
use crate::ToolError;

/// Joints of the kernel (a bus's worth).
const JOINTS: usize = 9;
/// One cycle every 10 ms, as the boards.
const PERIOD_NS: u64 = 10_000_000;
/// The kernel's first stamp (any fixed time).
const T0_NS: u64 = 1_800_000_000_000_000_000;
/// Sample counts of the two callgrind runs.
const RUNS: [usize; 2] = [JOINTS * ACTUATORS * 200, JOINTS * ACTUATORS * 1000];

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
            while node.poll_transmit().is_some() {
                fused += 1;
            }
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
    Ok(CostFigures {
        valgrind: Some(version),
        engine_instructions_per_sample: Some(per_sample),
    })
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
}
