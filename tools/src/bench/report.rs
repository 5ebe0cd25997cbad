//! Figures of a benchmark run: latency percentiles, throughput steps,
//! costs, each with its target; printed as a table or as JSON.

use std::fmt::Write as _;

use serde::Serialize;

use super::load::Batch;
use super::throughput::REFERENCE_RATE;

/// Latency percentiles of one scenario [µs].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Percentiles {
    pub count: usize,
    pub p50_us: f64,
    pub p99_us: f64,
    pub p999_us: f64,
    pub max_us: f64,
}

impl Percentiles {
    /// Nearest-rank percentiles of latencies in ns; `None` when empty.
    pub fn of(latencies_ns: &mut [u64]) -> Option<Self> {
        if latencies_ns.is_empty() {
            return None;
        }
        latencies_ns.sort_unstable();
        let n = latencies_ns.len();
        let rank = |q: f64| {
            let r = (q * n as f64).ceil() as usize;
            latencies_ns[r.clamp(1, n) - 1] as f64 / 1e3
        };
        Some(Self {
            count: n,
            p50_us: rank(0.50),
            p99_us: rank(0.99),
            p999_us: rank(0.999),
            max_us: latencies_ns[n - 1] as f64 / 1e3,
        })
    }
}

/// One latency scenario: a transport at a rate, pipeline and bare.
#[derive(Debug, Clone, Serialize)]
pub struct LatencyRow {
    /// `iceoryx2`, `iceoryx2-spin`, `zenoh-p2p` or `zenoh-router`.
    pub transport: String,
    /// `36x100Hz` or `saturation`.
    pub load: String,
    /// Samples per cycle published.
    pub batched: bool,
    /// Raw samples per second offered.
    pub offered_samples_per_s: f64,
    /// The most the benchmark's publisher fell behind its schedule in the
    /// pipeline window [ms]: the machine not running it. A latency tail
    /// about as long is the machine's, not the pipeline's.
    pub publisher_behind_ms: f64,
    pub pipeline: Option<Percentiles>,
    /// Share of sample sets whose pose arrived.
    pub pipeline_delivered: f64,
    pub bare: Option<Percentiles>,
    pub bare_delivered: f64,
    /// pipeline p50 / bare p50.
    pub ratio_p50: Option<f64>,
}

/// One step of a throughput sweep.
#[derive(Debug, Clone, Serialize)]
pub struct ThroughputRow {
    pub joints: usize,
    pub batch: Batch,
    /// Highest offered rate with zero loss [raw samples/s] (0: none).
    pub max_lossless_samples_per_s: f64,
    /// Fusion CPU per sample at that rate [µs] (all its threads).
    pub fusion_cpu_us_per_sample: Option<f64>,
    /// Fusion CPU per sample at the reference rate, the same for every
    /// joint count ([`super::throughput::REFERENCE_RATE`]) [µs]; `None`
    /// when that step lost samples.
    pub fusion_cpu_us_per_sample_at_reference: Option<f64>,
    /// Bytes on loopback per sample at that rate: the sample's payload,
    /// Zenoh's framing and TCP/IP headers (all loopback traffic in the step).
    pub wire_bytes_per_sample: Option<f64>,
    /// Fusion resident memory at the end [MiB].
    pub fusion_rss_mib: f64,
    /// Every rate tried, in order, with what it measured.
    pub steps: Vec<ThroughputStep>,
}

/// One step of a throughput sweep, lossless or not: every figure is
/// measured for every step, so the report has them whatever rate the
/// machine sustains.
#[derive(Debug, Clone, Serialize)]
pub struct ThroughputStep {
    /// Rate the step aimed at [samples/s].
    pub target_samples_per_s: f64,
    /// Rate the publisher reached [samples/s].
    pub offered_samples_per_s: f64,
    /// Share of the offered samples the engine accepted within the settle
    /// time after the step (1: lossless).
    pub accepted_share: f64,
    pub lossless: bool,
    /// Fusion CPU over the step per offered sample [µs].
    pub fusion_cpu_us_per_sample: f64,
    /// Loopback bytes over the step per offered sample (`None` where
    /// `/proc/net/dev` cannot be read).
    pub wire_bytes_per_sample: Option<f64>,
}

/// The fusion process at the realistic rate with many joints.
#[derive(Debug, Clone, Serialize)]
pub struct FootprintRow {
    pub joints: usize,
    pub samples_per_s: f64,
    pub seconds: f64,
    /// Share of the offered samples the engine accepted.
    pub accepted_share: f64,
    /// Resident memory at the end [MiB].
    pub rss_mib: f64,
    /// CPU share of one core, in percent.
    pub core_percent: f64,
    pub cpu_us_per_sample: f64,
}

/// CPU share of the edge agent replaying 36 boards at 100 Hz.
#[derive(Debug, Clone, Serialize)]
pub struct EdgeRow {
    pub batch: Batch,
    /// How the co-located fusion process waits for shared-memory samples
    /// (`event`: the agent signals it per message; `spin`: it polls).
    pub fusion_wait: String,
    /// Share of one core, in percent.
    pub core_percent: f64,
    pub samples_per_s: f64,
    /// Peak resident set of the edge agent over the replay [bytes]
    /// (`VmHWM`, shared memory it maps included).
    pub edge_peak_rss_bytes: u64,
    /// Peak resident set of the co-located fusion process [bytes].
    pub fusion_peak_rss_bytes: u64,
}

/// The in-process model timings [µs].
#[derive(Debug, Clone, Serialize)]
pub struct ModelTimings {
    pub joint_update_us: f64,
    pub finger_update_us: f64,
}

/// Instruction counts ([`super::cost`]): the same on any machine of one
/// CPU architecture and build, however loaded.
#[derive(Debug, Clone, Serialize)]
pub struct CostFigures {
    /// `valgrind --version`, or `None` when it is not installed.
    pub valgrind: Option<String>,
    /// Instructions per actuator sample through the fusion node (decode
    /// to encoded fused messages), nine joints at 100 Hz.
    pub engine_instructions_per_sample: Option<f64>,
    /// Instructions per sample of the whole `softmesh-fusion` process
    /// taking nine joints' samples over Zenoh at 3600 samples/s.
    pub process_instructions_per_sample: Option<f64>,
    /// Of the samples published in the longer run's extra seconds, how
    /// many the process received (taken, sent).
    pub process_samples_taken: Option<(u64, u64)>,
}

/// Everything one run measured.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    pub machine: String,
    pub sample_bytes: usize,
    pub cycle_bytes_per_sample: f64,
    /// Per sample inside a BusCycle of nine joints.
    pub bus_bytes_per_sample: f64,
    pub models: Option<ModelTimings>,
    pub cost: Option<CostFigures>,
    pub latency: Vec<LatencyRow>,
    pub throughput: Vec<ThroughputRow>,
    pub footprint: Option<FootprintRow>,
    pub edge: Vec<EdgeRow>,
}

fn verdict(met: bool) -> &'static str {
    if met {
        "met"
    } else {
        "MISSED"
    }
}

fn us(p: Option<f64>) -> String {
    p.map(|v| format!("{v:.1}")).unwrap_or_else(|| "-".into())
}

impl BenchReport {
    /// The human table, each figure with its target.
    pub fn table(&self) -> String {
        let mut t = String::new();
        let _ = writeln!(t, "softmesh bench on {}", self.machine);
        let _ = writeln!(t, "\nWire size");
        let _ = writeln!(
            t,
            "  actuator sample        {:>6} B      target <= 32 B   {}",
            self.sample_bytes,
            verdict(self.sample_bytes <= 32)
        );
        let _ = writeln!(
            t,
            "  in a 4-sample cycle    {:>6.1} B/sample",
            self.cycle_bytes_per_sample
        );
        let _ = writeln!(
            t,
            "  in a 9-joint bus cycle {:>6.1} B/sample",
            self.bus_bytes_per_sample
        );
        if let Some(m) = &self.models {
            let _ = writeln!(
                t,
                "\nModel updates (in-process timing loop; criterion: cargo bench)"
            );
            let _ = writeln!(
                t,
                "  joint update           {:>6.3} µs     target <= 0.5 µs {}",
                m.joint_update_us,
                verdict(m.joint_update_us <= 0.5)
            );
            let _ = writeln!(
                t,
                "  finger update          {:>6.3} µs     target <= 0.5 µs {}",
                m.finger_update_us,
                verdict(m.finger_update_us <= 0.5)
            );
        }
        if let Some(c) = &self.cost {
            let _ = writeln!(t, "\nCost in instructions (callgrind; machine-independent)");
            match (&c.valgrind, c.engine_instructions_per_sample) {
                (Some(version), Some(n)) => {
                    let _ = writeln!(
                        t,
                        "  per sample through the fusion node    {n:>9.0} instructions   ({version})"
                    );
                    if let (Some(p), Some((taken, sent))) =
                        (c.process_instructions_per_sample, c.process_samples_taken)
                    {
                        let _ = writeln!(
                            t,
                            "  per sample through softmesh-fusion    {p:>9.0} instructions   \
                             (Zenoh, 3600 samples/s; received {taken} of {sent})"
                        );
                    }
                }
                _ => {
                    let _ = writeln!(t, "  not measured: valgrind is not installed");
                }
            }
        }
        self.latency_table(&mut t);
        self.throughput_table(&mut t);
        if !self.edge.is_empty() {
            let _ = writeln!(
                t,
                "\nEdge agent replaying 36 boards x 100 Hz (candump, real time)"
            );
            for e in &self.edge {
                let _ = writeln!(
                    t,
                    "  per {:<7} fusion {:<5} {:>6.2} % of a core ({:.0} samples/s)   target <= 2 %   {}",
                    e.batch.as_str(),
                    e.fusion_wait,
                    e.core_percent,
                    e.samples_per_s,
                    verdict(e.core_percent <= 2.0)
                );
            }
            let mib = |b: u64| b as f64 / (1024.0 * 1024.0);
            let edge_peak = self
                .edge
                .iter()
                .map(|e| e.edge_peak_rss_bytes)
                .max()
                .unwrap_or(0);
            let fusion_peak = self
                .edge
                .iter()
                .map(|e| e.fusion_peak_rss_bytes)
                .max()
                .unwrap_or(0);
            let _ = writeln!(
                t,
                "  peak RSS with iceoryx2 on: edge agent {:.1} MiB, fusion process (9 joints) {:.1} MiB   target <= 64 MiB   {}",
                mib(edge_peak),
                mib(fusion_peak),
                verdict(mib(edge_peak) <= 64.0 && mib(fusion_peak) <= 64.0)
            );
        }
        t
    }

    fn latency_table(&self, t: &mut String) {
        if self.latency.is_empty() {
            return;
        }
        let _ = writeln!(
            t,
            "\nEnd-to-end latency [µs]: decoded sample set -> fused pose received (bare: same two hops, no softmesh work)"
        );
        let _ = writeln!(
            t,
            "  {:<13} {:<11} {:<8} {:>9} | {:>8} {:>8} {:>8} {:>9} {:>6} | {:>8} {:>8} {:>8} {:>6} | {:>5} {:>8}  target",
            "transport", "load", "batch", "samples/s", "p50", "p99", "p99.9", "max", "deliv", "bare p50", "p99", "max", "deliv", "ratio", "pub late"
        );
        for r in &self.latency {
            let p = r.pipeline;
            let b = r.bare;
            let target = match (r.transport.as_str(), r.load.as_str()) {
                ("iceoryx2" | "iceoryx2-spin", "36x100Hz") => p
                    .map(|p| {
                        format!(
                            "p99 <= 100 µs {}, p99.9 <= 1 ms (no stall) {}",
                            verdict(p.p99_us <= 100.0),
                            verdict(p.p999_us <= 1000.0)
                        )
                    })
                    .unwrap_or_default(),
                (_, "36x100Hz") => r
                    .ratio_p50
                    .map(|x| format!("p50 <= 1.5x bare {}", verdict(x <= 1.5)))
                    .unwrap_or_default(),
                _ => String::new(),
            };
            let _ = writeln!(
                t,
                "  {:<13} {:<11} {:<8} {:>9.0} | {:>8} {:>8} {:>8} {:>9} {:>5.1}% | {:>8} {:>8} {:>8} {:>5.1}% | {:>5} {:>6.1}ms  {}",
                r.transport,
                r.load,
                if r.batched { "cycle" } else { "sample" },
                r.offered_samples_per_s,
                us(p.map(|p| p.p50_us)),
                us(p.map(|p| p.p99_us)),
                us(p.map(|p| p.p999_us)),
                us(p.map(|p| p.max_us)),
                100.0 * r.pipeline_delivered,
                us(b.map(|b| b.p50_us)),
                us(b.map(|b| b.p99_us)),
                us(b.map(|b| b.max_us)),
                100.0 * r.bare_delivered,
                r.ratio_p50.map(|x| format!("{x:.2}")).unwrap_or_else(|| "-".into()),
                r.publisher_behind_ms,
                target
            );
        }
    }

    /// How much CPU per sample at the reference rate grows across the
    /// joint counts swept with `batch`: most over least costly (`None`
    /// with fewer than two figures).
    pub fn cost_growth(&self, batch: Batch) -> Option<f64> {
        let costs: Vec<f64> = self
            .throughput
            .iter()
            .filter(|r| r.batch == batch)
            .filter_map(|r| r.fusion_cpu_us_per_sample_at_reference)
            .collect();
        if costs.len() < 2 {
            return None;
        }
        let (lo, hi) = costs
            .iter()
            .fold((f64::MAX, 0.0f64), |(lo, hi), &c| (lo.min(c), hi.max(c)));
        Some(hi / lo)
    }

    fn throughput_table(&self, t: &mut String) {
        if self.throughput.is_empty() {
            return;
        }
        let _ = writeln!(
            t,
            "\nThroughput into one fusion process over Zenoh (highest offered rate with zero loss)"
        );
        let _ = writeln!(
            t,
            "  {:>6} {:<8} {:>14} {:>16} {:>16} {:>14} {:>14}",
            "joints",
            "batch",
            "samples/s",
            "CPU µs/sample",
            format!("at {}k/s", REFERENCE_RATE / 1e3),
            "wire B/sample",
            "RSS MiB after"
        );
        let cell = |v: Option<f64>, digits: usize| {
            v.map(|v| format!("{v:.digits$}"))
                .unwrap_or_else(|| "-".into())
        };
        for r in &self.throughput {
            let _ = writeln!(
                t,
                "  {:>6} {:<8} {:>14.0} {:>16} {:>16} {:>14} {:>14.1}",
                r.joints,
                r.batch.as_str(),
                r.max_lossless_samples_per_s,
                cell(r.fusion_cpu_us_per_sample, 2),
                cell(r.fusion_cpu_us_per_sample_at_reference, 2),
                cell(r.wire_bytes_per_sample, 1),
                r.fusion_rss_mib
            );
        }
        let best = self
            .throughput
            .iter()
            .map(|r| r.max_lossless_samples_per_s)
            .fold(0.0, f64::max);
        let _ = writeln!(
            t,
            "  best {best:.0} samples/s   target >= 1,000,000 samples/s   {}",
            verdict(best >= 1e6)
        );
        for batch in [Batch::Sample, Batch::Cycle, Batch::Bus] {
            if let Some(growth) = self.cost_growth(batch) {
                let _ = writeln!(
                    t,
                    "  CPU per sample at {}k samples/s (per {}) grows {:.2}x from fewest to most costly joint count   target <= 2x   {}",
                    REFERENCE_RATE / 1e3,
                    batch.as_str(),
                    growth,
                    verdict(growth <= 2.0)
                );
            }
        }
        if let Some(f) = &self.footprint {
            let _ = writeln!(
                t,
                "\nFusion process with {} joints x 4 actuators x 100 Hz ({:.0} samples/s, {:.0} s, default 10 s history)",
                f.joints, f.samples_per_s, f.seconds
            );
            let target = if f.joints == 100 {
                format!("target <= 64 MiB   {}", verdict(f.rss_mib <= 64.0))
            } else {
                "(the 64 MiB target is for 100 joints)".to_owned()
            };
            let _ = writeln!(t, "  RSS {:.1} MiB   {target}", f.rss_mib);
            let _ = writeln!(
                t,
                "  CPU {:.1} % of a core, {:.2} µs per sample, {:.2} % of samples accepted",
                f.core_percent,
                f.cpu_us_per_sample,
                100.0 * f.accepted_share
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_are_nearest_rank() {
        let mut v: Vec<u64> = (1..=1000).map(|i| i * 1000).collect();
        v.reverse();
        let p = Percentiles::of(&mut v).unwrap();
        assert_eq!(p.count, 1000);
        assert_eq!(p.p50_us, 500.0);
        assert_eq!(p.p99_us, 990.0);
        assert_eq!(p.p999_us, 999.0);
        assert_eq!(p.max_us, 1000.0);
        assert!(Percentiles::of(&mut []).is_none());
        let p = Percentiles::of(&mut [7_000]).unwrap();
        assert_eq!((p.p50_us, p.p999_us, p.max_us), (7.0, 7.0, 7.0));
    }

    #[test]
    fn the_table_names_each_target_and_its_verdict() {
        let report = BenchReport {
            machine: "test".into(),
            sample_bytes: 29,
            cycle_bytes_per_sample: 20.0,
            bus_bytes_per_sample: 19.0,
            cost: None,
            models: Some(ModelTimings {
                joint_update_us: 0.2,
                finger_update_us: 0.9,
            }),
            latency: vec![LatencyRow {
                transport: "iceoryx2".into(),
                load: "36x100Hz".into(),
                batched: false,
                offered_samples_per_s: 3600.0,
                publisher_behind_ms: 0.4,
                pipeline: Percentiles::of(&mut [50_000, 60_000, 200_000]),
                pipeline_delivered: 1.0,
                bare: Percentiles::of(&mut [10_000]),
                bare_delivered: 1.0,
                ratio_p50: Some(6.0),
            }],
            throughput: vec![],
            footprint: None,
            edge: vec![],
        };
        let table = report.table();
        assert!(table.contains("target <= 32 B   met"), "{table}");
        assert!(
            table.contains("joint update") && table.contains("0.200"),
            "{table}"
        );
        assert!(
            table.contains("finger update") && table.contains("MISSED"),
            "{table}"
        );
        assert!(table.contains("p99 <= 100 µs MISSED"), "{table}");
    }

    fn row(joints: usize, batch: Batch, at_reference: Option<f64>) -> ThroughputRow {
        ThroughputRow {
            joints,
            batch,
            max_lossless_samples_per_s: 100_000.0 * joints as f64,
            fusion_cpu_us_per_sample: Some(1.0),
            fusion_cpu_us_per_sample_at_reference: at_reference,
            wire_bytes_per_sample: None,
            fusion_rss_mib: 30.0,
            steps: vec![],
        }
    }

    #[test]
    fn cost_growth_compares_the_reference_rate_figures_of_one_batch_kind() {
        let report = BenchReport {
            machine: "test".into(),
            sample_bytes: 31,
            cycle_bytes_per_sample: 32.0,
            bus_bytes_per_sample: 31.0,
            models: None,
            cost: None,
            latency: vec![],
            throughput: vec![
                row(1, Batch::Sample, Some(4.0)),
                row(1000, Batch::Sample, Some(10.0)),
                row(1, Batch::Bus, Some(2.0)),
                row(10, Batch::Bus, None),
                row(1000, Batch::Bus, Some(3.0)),
                row(1, Batch::Cycle, Some(2.0)),
            ],
            footprint: None,
            edge: vec![],
        };
        assert_eq!(report.cost_growth(Batch::Sample), Some(2.5));
        assert_eq!(
            report.cost_growth(Batch::Bus),
            Some(1.5),
            "a lossy step is left out"
        );
        assert_eq!(
            report.cost_growth(Batch::Cycle),
            None,
            "one figure is no growth"
        );
        let table = report.table();
        assert!(table.contains("(per sample) grows 2.50x"), "{table}");
        assert!(
            table.contains("(per bus) grows 1.50x") && table.contains("target <= 2x   met"),
            "{table}"
        );
        assert!(table.contains("best 100000000 samples/s"), "{table}");
    }
}
