//! Throughput: the highest raw sample rate one fusion process takes with
//! zero loss, for 1..1000 joints, per sample, batched per joint cycle and
//! batched per bus cycle; with the fusion process's CPU time per sample
//! (at that rate, and at [`REFERENCE_RATE`] for every joint count alike)
//! and its memory.
//!
//! Each step offers a rate for `--step` seconds over Zenoh (TCP loopback)
//! and reads, from the fusion process's own health reports, how many
//! samples its engine accepted by 50–100 ms after the step ([`SETTLE`]). A step is lossless when every sample
//! offered was accepted; the rate doubles until one is not (or the
//! publisher cannot offer more), then the gap is bisected twice. Queues
//! are bounded (Zenoh subscriber ring of 4096 per device, ingest channel of
//! 65536), so a fusion process slower than the offered rate loses samples
//! within a step instead of hiding a backlog.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use softmesh_schema::{codec, keys, Health};
use softmesh_transport::{now_ns, Subscriber, Transport, ZenohTransport};

use super::load::{offer, Batch, SetPublisher, ACTUATORS};
use super::nodes::{core_share, free_port, loopback_bytes, HealthReports, Node, ZenohLink};
use super::report::{FootprintRow, ThroughputRow, ThroughputStep};
use super::{progress, Context};
use crate::ToolError;

/// Highest rate tried [samples/s].
const MAX_RATE: f64 = 8e6;
/// A step whose publisher reached less than this share of its target
/// rate ends the sweep: the benchmark's publisher, not fusion, is the limit.
const PUBLISHER_SHORTFALL: f64 = 0.9;
/// Time after a step for the samples still in flight to be counted. The
/// step's count is the first health report after it (reports every
/// [`super::nodes::HEALTH_PERIOD_MS`]), so every sample must have been
/// ingested within 50–100 ms of the step's end: a backlog the fusion
/// process drains more slowly than that counts as loss, however large the
/// ingest queue (65 536 messages hold 2.4 M samples in bus cycles).
const SETTLE: Duration = Duration::from_millis(50);
/// How long a health report may take before the fusion process counts as
/// no longer reporting (it reports every 50 ms; a busy debug build can be
/// late by far more than that, never by this much).
const REPORT_TIMEOUT: Duration = Duration::from_secs(10);
/// Longest wait for the fusion process's first accepted sample (a failure
/// only past it: a working one accepts within a second or two).
const WARM_UP_TIMEOUT: Duration = Duration::from_secs(60);
/// The rate every sweep starts at and doubles from [samples/s]: the first
/// steps are the same for every joint count.
const FIRST_RATE: f64 = 10_000.0;
/// The rate at which CPU per sample is compared across joint counts
/// [samples/s] (a step of every sweep: [`FIRST_RATE`] doubled three
/// times): at one rate, so that how cost grows with joints is not mixed
/// with how it falls with rate (wake-ups and transport batches amortised
/// over more samples).
pub const REFERENCE_RATE: f64 = 80_000.0;

/// Sweeps every joint count, per sample, per joint cycle and per bus cycle.
pub fn sweep(ctx: &Context, joint_counts: &[usize]) -> Result<Vec<ThroughputRow>, ToolError> {
    let mut rows = Vec::new();
    for &joints in joint_counts {
        for batch in [Batch::Sample, Batch::Cycle, Batch::Bus] {
            rows.push(highest_lossless_rate(ctx, joints, batch)?);
        }
    }
    Ok(rows)
}

/// Engine counters from the fusion process's health reports.
#[derive(Debug, Clone, Copy, Default)]
struct Counters {
    at_ns: u64,
    accepted: u64,
}

fn counters(health: &Health) -> Counters {
    Counters {
        at_ns: health.stamp.timestamp_ns,
        accepted: health.stream("in.all").map_or(0, |s| s.good),
    }
}

/// The newest health report of the fusion process, kept by a thread.
struct HealthWatch {
    latest: Arc<Mutex<Option<Counters>>>,
    stop: Arc<std::sync::atomic::AtomicBool>,
}

impl HealthWatch {
    fn start(zenoh: &ZenohTransport, site: &str) -> Result<Self, ToolError> {
        let key =
            keys::health(site, "bench-fusion").map_err(|e| ToolError::Failed(e.to_string()))?;
        let mut subscriber = zenoh.subscriber(&key)?;
        let latest = Arc::new(Mutex::new(None));
        let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let (keep, halt) = (latest.clone(), stop.clone());
        std::thread::spawn(move || {
            while !halt.load(std::sync::atomic::Ordering::Relaxed) {
                if let Ok(Some(env)) = subscriber.recv_timeout(Duration::from_millis(50)) {
                    if let Ok(health) = codec::decode::<Health>(&env.payload) {
                        *keep.lock().unwrap_or_else(|p| p.into_inner()) = Some(counters(&health));
                    }
                }
            }
        });
        Ok(Self { latest, stop })
    }

    /// The first report stamped after `after_ns`, waiting at most `timeout`.
    fn report_after(&self, after_ns: u64, timeout: Duration) -> Option<Counters> {
        let deadline = Instant::now() + timeout;
        loop {
            let latest = *self.latest.lock().unwrap_or_else(|p| p.into_inner());
            if let Some(c) = latest.filter(|c| c.at_ns > after_ns) {
                return Some(c);
            }
            if Instant::now() >= deadline {
                return None;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl HealthWatch {
    /// A report once the engine has caught up: two reports in a row with
    /// the same accepted count (so samples of an earlier phase still in
    /// flight are not counted in the next), or the last one after 30 s. A
    /// lossy step can leave a full ingest queue (65,536 messages) that a
    /// debug build on a slow machine drains in tens of seconds; a fast
    /// machine is quiescent within a few reports.
    fn quiescent_report(&self) -> Option<Counters> {
        let deadline = Instant::now() + Duration::from_secs(30);
        let mut last = self.report_after(now_ns(), REPORT_TIMEOUT)?;
        loop {
            let next = self.report_after(last.at_ns, REPORT_TIMEOUT)?;
            if next.accepted == last.accepted || Instant::now() >= deadline {
                return Some(next);
            }
            last = next;
        }
    }
}

impl Drop for HealthWatch {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
    }
}

struct Step {
    achieved: f64,
    target: f64,
    accepted_share: f64,
    lossless: bool,
    cpu_us_per_sample: f64,
    /// Loopback bytes per sample offered (payload, Zenoh and TCP/IP framing).
    wire_bytes_per_sample: Option<f64>,
}

impl Step {
    fn record(&self) -> ThroughputStep {
        ThroughputStep {
            target_samples_per_s: self.target,
            offered_samples_per_s: self.achieved,
            accepted_share: self.accepted_share,
            lossless: self.lossless,
            fusion_cpu_us_per_sample: self.cpu_us_per_sample,
            wire_bytes_per_sample: self.wire_bytes_per_sample,
        }
    }
}

/// One fusion process with `joints` joints, fed over Zenoh by the
/// benchmark's publisher, its health watched: warmed up.
struct FusionUnderLoad {
    fusion: Node,
    health: HealthWatch,
    publisher: SetPublisher,
}

impl FusionUnderLoad {
    fn start(ctx: &Context, joints: usize, batch: Batch) -> Result<Self, ToolError> {
        let site = ctx.fresh_site();
        let port = free_port()?;
        let mut fusion = ctx.start_fusion(
            &site,
            joints,
            ("zenoh", "event"),
            false,
            (&ZenohLink::listening_on(port), HealthReports::Frequent),
        )?;
        fusion.wait_listening(port)?;
        let zenoh = ZenohTransport::open(&ZenohLink::peer_of(port).settings())?;
        let health = HealthWatch::start(&zenoh, &site)?;
        let publisher = SetPublisher::new(&site, joints, Some(zenoh), None, batch)?;
        let mut under_load = Self {
            fusion,
            health,
            publisher,
        };
        under_load.warm_up()?;
        Ok(under_load)
    }

    /// Offers a low rate until the fusion process reports accepted samples.
    fn warm_up(&mut self) -> Result<(), ToolError> {
        let start = Instant::now();
        while start.elapsed() < WARM_UP_TIMEOUT {
            self.publisher.publish_cycle();
            std::thread::sleep(Duration::from_millis(10));
            let seen = self
                .health
                .report_after(0, Duration::ZERO)
                .is_some_and(|c| c.accepted > 0);
            if seen && start.elapsed() > Duration::from_secs(1) {
                return Ok(());
            }
            self.fusion.check_running()?;
        }
        Err(ToolError::Failed(format!(
            "the fusion process accepted no sample within {} s; its log: {}",
            WARM_UP_TIMEOUT.as_secs(),
            self.fusion.log().display()
        )))
    }

    /// Offers `rate` for `duration` and counts what the engine accepted.
    fn step(&mut self, rate: f64, duration: Duration) -> Result<Step, ToolError> {
        let no_report =
            || ToolError::Failed("the fusion process stopped reporting its health".into());
        let before = self.health.quiescent_report().ok_or_else(no_report)?;
        let usage_before = self.fusion.usage();
        let wire_before = loopback_bytes();
        let super::load::Offered { sets, elapsed, .. } = offer(&mut self.publisher, rate, duration);
        std::thread::sleep(SETTLE);
        let after = self
            .health
            .report_after(now_ns(), REPORT_TIMEOUT)
            .ok_or_else(no_report)?;
        let usage_after = self.fusion.usage();
        let wire = match (wire_before, loopback_bytes()) {
            (Some(b), Some(a)) => Some(a.saturating_sub(b) as f64),
            _ => None,
        };
        self.fusion.check_running()?;
        let sent = (sets * ACTUATORS as u64) as f64;
        let accepted = after.accepted.saturating_sub(before.accepted) as f64;
        let cpu_ns = usage_after.cpu_ns.saturating_sub(usage_before.cpu_ns) as f64;
        Ok(Step {
            achieved: sent / elapsed.as_secs_f64(),
            target: rate,
            accepted_share: if sent > 0.0 { accepted / sent } else { 0.0 },
            lossless: sent > 0.0 && accepted >= sent,
            cpu_us_per_sample: if sent > 0.0 { cpu_ns / sent / 1e3 } else { 0.0 },
            wire_bytes_per_sample: wire.filter(|_| sent > 0.0).map(|w| w / sent),
        })
    }
}

fn highest_lossless_rate(
    ctx: &Context,
    joints: usize,
    batch: Batch,
) -> Result<ThroughputRow, ToolError> {
    let label = format!("throughput {joints} joints per {}", batch.as_str());
    let mut under_load = FusionUnderLoad::start(ctx, joints, batch)?;
    let mut steps: Vec<Step> = Vec::new();
    let mut rate = FIRST_RATE;
    let mut bad: Option<f64> = None;
    let mut good: Option<f64> = None;
    for _ in 0..20 {
        let step = under_load.step(rate, Duration::from_secs_f64(ctx.step_s))?;
        progress(&format!(
            "{label}: offered {:.0}/s, accepted {:.2}%",
            step.achieved,
            100.0 * step.accepted_share
        ));
        let publisher_bound = step.achieved < PUBLISHER_SHORTFALL * step.target;
        if step.lossless {
            good = Some(good.map_or(rate, |g: f64| g.max(rate)));
        } else {
            bad = Some(bad.map_or(rate, |b: f64| b.min(rate)));
        }
        steps.push(step);
        rate = match (good, bad) {
            (_, None) if publisher_bound || rate >= MAX_RATE => break,
            (_, None) => rate * 2.0,
            (None, Some(_)) => break,
            (Some(g), Some(b)) if b / g <= 1.25 || publisher_bound => break,
            (Some(g), Some(b)) => (g * b).sqrt(),
        };
    }
    let best = steps
        .iter()
        .filter(|s| s.lossless)
        .max_by(|a, b| a.achieved.total_cmp(&b.achieved));
    let reference = steps
        .iter()
        .find(|s| s.target == REFERENCE_RATE && s.lossless);
    let usage = under_load.fusion.usage();
    Ok(ThroughputRow {
        joints,
        batch,
        max_lossless_samples_per_s: best.map_or(0.0, |s| s.achieved),
        fusion_cpu_us_per_sample: best.map(|s| s.cpu_us_per_sample),
        fusion_cpu_us_per_sample_at_reference: reference.map(|s| s.cpu_us_per_sample),
        wire_bytes_per_sample: best.and_then(|s| s.wire_bytes_per_sample),
        fusion_rss_mib: usage.rss_bytes as f64 / (1024.0 * 1024.0),
        steps: steps.iter().map(Step::record).collect(),
    })
}

/// The fusion process's memory and CPU with `joints` joints at 100 Hz,
/// per sample, after its default 10 s history has filled.
pub fn realistic_footprint(ctx: &Context, joints: usize) -> Result<FootprintRow, ToolError> {
    progress(&format!(
        "fusion footprint: {joints} joints x 4 actuators x 100 Hz for {} s",
        FOOTPRINT_RUN.as_secs()
    ));
    let mut under_load = FusionUnderLoad::start(ctx, joints, Batch::Sample)?;
    let rate = (joints * ACTUATORS) as f64 * 100.0;
    let start = Instant::now();
    let usage_before = under_load.fusion.usage();
    let step = under_load.step(rate, FOOTPRINT_RUN)?;
    let usage = under_load.fusion.usage();
    Ok(FootprintRow {
        joints,
        samples_per_s: step.achieved,
        seconds: FOOTPRINT_RUN.as_secs_f64(),
        accepted_share: step.accepted_share,
        rss_mib: usage.rss_bytes as f64 / (1024.0 * 1024.0),
        core_percent: 100.0 * core_share(usage_before, usage, start.elapsed()),
        cpu_us_per_sample: step.cpu_us_per_sample,
    })
}

/// Long enough for the default 10 s history to fill.
const FOOTPRINT_RUN: Duration = Duration::from_secs(12);
