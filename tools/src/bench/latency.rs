//! End-to-end latency: decoded sample set → fused pose received, over each
//! transport at 36 actuators × 100 Hz and at saturation, with the bare
//! two-hop transport measured the same way right after.

use std::time::{Duration, Instant};

use softmesh_transport::shm::{IceoryxTransport, ShmLimits};
use softmesh_transport::ZenohTransport;

use super::load::{offer, sample_bytes, Echo, Probe, SetPublisher, ACTUATORS};
use super::nodes::{free_port, HealthReports, Node, ZenohLink};
use super::report::{LatencyRow, Percentiles};
use super::{progress, Context};
use crate::ToolError;

/// 36 actuators: nine joints of four.
pub const REALISTIC_JOINTS: usize = 9;
/// Bus cycle of the sensor boards.
const CYCLE: Duration = Duration::from_millis(10);

/// Longest wait for the first echo (a failure only past it: a working
/// pipeline echoes within a second or two even as a debug build).
const WARM_UP_TIMEOUT: Duration = Duration::from_secs(60);
/// Shortest warm-up, after the first echo.
const WARM_UP: Duration = Duration::from_secs(2);
/// Time left for in-flight messages after the last publish.
const DRAIN: Duration = Duration::from_millis(500);

/// How the two hops are made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Hops {
    /// Shared memory between co-located processes (fused poses too); every
    /// receiver waits for iceoryx2 events.
    Iceoryx2,
    /// The same, with the fusion loop (or bare relay) and the probe
    /// busy-polling their subscriptions instead (`ingest_wait = "spin"`).
    Iceoryx2Spin,
    /// Zenoh peers on TCP loopback.
    ZenohP2p,
    /// Zenoh clients of a Zenoh router on TCP loopback.
    ZenohRouter,
}

impl Hops {
    pub const ALL: [Hops; 4] = [
        Hops::Iceoryx2,
        Hops::Iceoryx2Spin,
        Hops::ZenohP2p,
        Hops::ZenohRouter,
    ];

    pub fn is_iceoryx2(self) -> bool {
        matches!(self, Hops::Iceoryx2 | Hops::Iceoryx2Spin)
    }

    pub fn name(self) -> &'static str {
        match self {
            Hops::Iceoryx2 => "iceoryx2",
            Hops::Iceoryx2Spin => "iceoryx2-spin",
            Hops::ZenohP2p => "zenoh-p2p",
            Hops::ZenohRouter => "zenoh-router",
        }
    }
}

/// The offered load.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Load {
    /// 36 actuators at 100 Hz.
    Realistic,
    /// The highest rate (doubling from the realistic one) at which the
    /// pipeline still delivers the pose of every set.
    Saturation,
}

impl Load {
    fn name(self) -> &'static str {
        match self {
            Load::Realistic => "36x100Hz",
            Load::Saturation => "saturation",
        }
    }
}

/// What sits between the publisher and the probe.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Middle {
    Fusion,
    /// The bare relay, echoing payloads of this size.
    Relay {
        echo_bytes: usize,
    },
}

/// One measurement window.
struct Measurement {
    latencies_ns: Vec<u64>,
    sets: u64,
    offered_samples_per_s: f64,
    target_samples_per_s: f64,
    /// The most the benchmark's own publisher fell behind its schedule [ms].
    publisher_behind_ms: f64,
}

impl Measurement {
    fn delivered(&self) -> f64 {
        if self.sets == 0 {
            0.0
        } else {
            (self.latencies_ns.len() as f64 / self.sets as f64).min(1.0)
        }
    }

    fn lossless(&self) -> bool {
        self.sets > 0 && self.latencies_ns.len() as u64 >= self.sets
    }
}

/// Every transport at both loads (pipeline and bare), then every transport
/// at the realistic load with samples batched per cycle.
pub fn run_all(ctx: &Context, all_hops: &[Hops]) -> Result<Vec<LatencyRow>, ToolError> {
    let mut rows = Vec::new();
    for &hops in all_hops {
        rows.extend(per_sample_rows(ctx, hops)?);
    }
    for &hops in all_hops {
        progress(&format!(
            "latency {} 36x100Hz batched: pipeline",
            hops.name()
        ));
        let mut session = Session::open(ctx, hops, true, Middle::Fusion)?;
        let pipeline = session.window(REALISTIC_RATE, ctx.duration())?;
        rows.push(row(hops, Load::Realistic, true, pipeline, None));
    }
    Ok(rows)
}

/// The realistic and the saturation row of one transport, per sample.
fn per_sample_rows(ctx: &Context, hops: Hops) -> Result<Vec<LatencyRow>, ToolError> {
    let name = hops.name();
    progress(&format!("latency {name} 36x100Hz: pipeline"));
    let mut session = Session::open(ctx, hops, false, Middle::Fusion)?;
    let realistic = session.window(REALISTIC_RATE, ctx.duration())?;
    // Real-time threads at full load starve each other: no saturation
    // figure under --realtime.
    let saturated = if ctx.realtime.is_none() {
        progress(&format!(
            "latency {name} saturation: pipeline, doubling the rate"
        ));
        Some(session.saturate(ctx.duration())?)
    } else {
        None
    };
    let echo_bytes = session.probe.echo_bytes().max(sample_bytes());
    drop(session);
    progress(&format!("latency {name}: bare transport"));
    let mut bare = Session::open(ctx, hops, false, Middle::Relay { echo_bytes })?;
    let bare_realistic = bare.window(REALISTIC_RATE, ctx.duration())?;
    let mut rows = vec![row(
        hops,
        Load::Realistic,
        false,
        realistic,
        Some(bare_realistic),
    )];
    if let Some(saturated) = saturated {
        let bare_saturated = bare.window(saturated.target_samples_per_s, ctx.duration())?;
        rows.push(row(
            hops,
            Load::Saturation,
            false,
            saturated,
            Some(bare_saturated),
        ));
    }
    Ok(rows)
}

fn row(
    hops: Hops,
    load: Load,
    batched: bool,
    mut pipeline: Measurement,
    mut bare: Option<Measurement>,
) -> LatencyRow {
    let pipeline_p = Percentiles::of(&mut pipeline.latencies_ns);
    let bare_p = bare
        .as_mut()
        .and_then(|b| Percentiles::of(&mut b.latencies_ns));
    LatencyRow {
        transport: hops.name().into(),
        load: load.name().into(),
        batched,
        offered_samples_per_s: pipeline.offered_samples_per_s,
        publisher_behind_ms: pipeline.publisher_behind_ms,
        pipeline: pipeline_p,
        pipeline_delivered: pipeline.delivered(),
        bare: bare_p,
        bare_delivered: bare.as_ref().map_or(0.0, Measurement::delivered),
        ratio_p50: match (pipeline_p, bare_p) {
            (Some(p), Some(b)) if b.p50_us > 0.0 => Some(p.p50_us / b.p50_us),
            _ => None,
        },
    }
}

/// 36 actuators × 100 Hz [samples/s].
const REALISTIC_RATE: f64 = (REALISTIC_JOINTS * ACTUATORS) as f64 * 100.0;

/// The processes of one measurement, warmed up.
struct Session {
    nodes: Vec<Node>,
    publisher: SetPublisher,
    probe: Probe,
}

impl Session {
    /// Starts the router (if any) and the middle process, opens the
    /// benchmark's publisher and probe, and warms up.
    fn open(ctx: &Context, hops: Hops, batched: bool, middle: Middle) -> Result<Self, ToolError> {
        let site = ctx.fresh_site();
        let joints = REALISTIC_JOINTS;
        let port = free_port()?;
        let mut nodes = Vec::new();
        let (middle_link, bench_link) = match hops {
            Hops::Iceoryx2 | Hops::Iceoryx2Spin | Hops::ZenohP2p => {
                (ZenohLink::listening_on(port), ZenohLink::peer_of(port))
            }
            Hops::ZenohRouter => {
                let log = ctx.dir.join(format!("{site}-router.log"));
                let args = ["router".to_owned(), "--listen".to_owned(), loopback(port)];
                let mut router = Node::start("zenoh router", &ctx.self_bin, &args, &log)?;
                // Zenoh clients fail at once when nothing listens yet.
                router.wait_listening(port)?;
                nodes.push(router);
                (ZenohLink::client_of(port), ZenohLink::client_of(port))
            }
        };
        let transport = if hops.is_iceoryx2() {
            "iceoryx2"
        } else {
            "zenoh"
        };
        let spin = hops == Hops::Iceoryx2Spin;
        let mut middle_node = match middle {
            Middle::Fusion => ctx.start_fusion(
                &site,
                joints,
                (transport, if spin { "spin" } else { "event" }),
                hops.is_iceoryx2(),
                (&middle_link, HealthReports::Default),
            )?,
            Middle::Relay { echo_bytes } => {
                let mut args: Vec<String> = [
                    "bench-relay",
                    "--site",
                    &site,
                    "--joints",
                    &joints.to_string(),
                    "--transport",
                    transport,
                    "--echo-bytes",
                    &echo_bytes.to_string(),
                ]
                .map(str::to_owned)
                .to_vec();
                if spin {
                    args.push("--spin".into());
                }
                args.extend(middle_link.args());
                let log = ctx.dir.join(format!("{site}-relay.log"));
                Node::start("bench relay", &ctx.self_bin, &args, &log)?
            }
        };
        if hops != Hops::ZenohRouter {
            middle_node.wait_listening(port)?;
        }
        nodes.push(middle_node);
        let zenoh = ZenohTransport::open(&bench_link.settings())?;
        let echo = match middle {
            Middle::Fusion => Echo::Pose,
            Middle::Relay { .. } => Echo::Bare,
        };
        let (probe, publisher) = if hops.is_iceoryx2() {
            let probe_shm = IceoryxTransport::open(ShmLimits::default())?;
            let probe = Probe::iceoryx2(&probe_shm, &site, joints, echo, spin)?;
            let shm = IceoryxTransport::open(ShmLimits::default())?;
            let publisher = SetPublisher::new(&site, joints, None, Some(shm), batch_of(batched))?;
            (probe, publisher)
        } else {
            let probe = Probe::zenoh(&zenoh, &site, echo)?;
            let publisher =
                SetPublisher::new(&site, joints, Some(zenoh.clone()), None, batch_of(batched))?;
            (probe, publisher)
        };
        let mut session = Self {
            nodes,
            publisher,
            probe,
        };
        session.warm_up()?;
        Ok(session)
    }

    fn check_running(&mut self) -> Result<(), ToolError> {
        self.nodes.iter_mut().try_for_each(Node::check_running)
    }

    /// Offers `rate` for `duration` and keeps what arrives.
    fn window(&mut self, rate: f64, duration: Duration) -> Result<Measurement, ToolError> {
        self.probe.start_recording();
        let offered = offer(&mut self.publisher, rate, duration);
        std::thread::sleep(DRAIN);
        let latencies_ns = self.probe.take_recording();
        self.check_running()?;
        Ok(Measurement {
            latencies_ns,
            sets: offered.sets,
            offered_samples_per_s: (offered.sets * ACTUATORS as u64) as f64
                / offered.elapsed.as_secs_f64(),
            target_samples_per_s: rate,
            publisher_behind_ms: offered.most_behind.as_secs_f64() * 1e3,
        })
    }

    /// Doubles the rate from the realistic one while every set's echo
    /// arrives (1 s steps), then measures the highest such rate for
    /// `duration`; that window is the saturation figure.
    fn saturate(&mut self, duration: Duration) -> Result<Measurement, ToolError> {
        let mut best = REALISTIC_RATE;
        let mut rate = 2.0 * REALISTIC_RATE;
        for _ in 0..14 {
            let step = self.window(rate, SATURATION_STEP)?;
            let kept_pace = step.offered_samples_per_s >= 0.9 * rate;
            progress(&format!(
                "  {:.0} samples/s offered, {:.2} % of the poses arrived",
                step.offered_samples_per_s,
                100.0 * step.delivered()
            ));
            if !step.lossless() {
                break;
            }
            best = rate;
            if !kept_pace {
                break;
            }
            rate *= 2.0;
        }
        self.window(best, duration)
    }

    /// Offers the realistic rate until echoes flow (and at least [`WARM_UP`]).
    fn warm_up(&mut self) -> Result<(), ToolError> {
        let start = Instant::now();
        let mut first_echo: Option<Instant> = None;
        while first_echo.is_none_or(|t| t.elapsed() < WARM_UP) {
            offer(&mut self.publisher, REALISTIC_RATE, CYCLE);
            if first_echo.is_none() && self.probe.received() > 0 {
                first_echo = Some(Instant::now());
            }
            if start.elapsed() > WARM_UP_TIMEOUT {
                self.check_running()?;
                let logs: Vec<String> = self
                    .nodes
                    .iter()
                    .map(|n| n.log().display().to_string())
                    .collect();
                return Err(ToolError::Failed(format!(
                    "no echo arrived within {} s of publishing; logs: {}",
                    WARM_UP_TIMEOUT.as_secs(),
                    logs.join(", ")
                )));
            }
        }
        Ok(())
    }
}

/// Length of each doubling step of the saturation search.
const SATURATION_STEP: Duration = Duration::from_secs(1);

fn loopback(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

/// The latency part publishes per sample or per joint cycle.
fn batch_of(batched: bool) -> super::load::Batch {
    if batched {
        super::load::Batch::Cycle
    } else {
        super::load::Batch::Sample
    }
}
