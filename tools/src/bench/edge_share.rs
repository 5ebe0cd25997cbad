//! The edge agent's CPU share at 36 boards × 100 Hz: the real
//! `softmesh-edge` replays a candump log of 36 boards in real time (CAN
//! decoding, calibration, publishing on iceoryx2 and Zenoh) while a real
//! fusion process consumes it; its CPU time is read from `/proc` over a
//! window in the middle of the replay.

use std::fmt::Write as _;
use std::path::Path;
use std::time::{Duration, Instant};

use softmesh_codec::can::protocol::{encode_board_frame, BoardFrame};

use super::latency::REALISTIC_JOINTS;
use super::load::Batch;
use super::nodes::{core_share, free_port, HealthReports, Node, ZenohLink};
use super::report::EdgeRow;
use super::{progress, Context};
use crate::ToolError;

const BOARDS: u8 = 36;
const RATE_HZ: u32 = 100;
/// Length of the replayed log [s].
const LOG_S: u32 = 10;
/// Measurement window, after the agent's start-up.
const WINDOW_START: Duration = Duration::from_secs(2);
const WINDOW: Duration = Duration::from_secs(6);

/// Per sample, per joint cycle and per bus cycle to a fusion process
/// waiting for iceoryx2 events; then per bus cycle to one busy-polling (the
/// agent then has no listener to signal).
pub fn measure_all(ctx: &Context) -> Result<Vec<EdgeRow>, ToolError> {
    let log = ctx.dir.join("36-boards-100hz.log");
    write_candump(&log)?;
    [
        (Batch::Sample, "event"),
        (Batch::Cycle, "event"),
        (Batch::Bus, "event"),
        (Batch::Bus, "spin"),
    ]
    .into_iter()
    .map(|(batch, fusion_wait)| measure(ctx, &log, batch, fusion_wait))
    .collect()
}

/// A candump -L log of 36 boards at 100 Hz, joints bending slowly.
fn write_candump(path: &Path) -> Result<(), ToolError> {
    let mut text = String::new();
    let t0 = 1_700_000_000.0_f64;
    for cycle in 0..(LOG_S * RATE_HZ) {
        let t = f64::from(cycle) / f64::from(RATE_HZ);
        for node in 1..=BOARDS {
            let phase = f64::from(node % 4) * std::f64::consts::FRAC_PI_2;
            let frame = encode_board_frame(&BoardFrame {
                node,
                pressure_kpa: 20.0 + 5.0 * (t + phase).sin(),
                range_mm: 45.0 + 3.0 * (t + phase).sin(),
                seq: (cycle % 256) as u8,
                status: 0,
            });
            let data: String = frame.payload().iter().map(|b| format!("{b:02X}")).collect();
            let stamp = t0 + t + f64::from(node) * 20e-6;
            let _ = writeln!(text, "({stamp:.6}) can0 {:03X}#{data}", frame.id);
        }
    }
    std::fs::write(path, text).map_err(|e| ToolError::File {
        path: path.to_owned(),
        detail: e.to_string(),
    })
}

fn measure(
    ctx: &Context,
    candump: &Path,
    batch: Batch,
    fusion_wait: &str,
) -> Result<EdgeRow, ToolError> {
    progress(&format!(
        "edge agent replaying 36 boards x 100 Hz per {}, fusion waiting by {fusion_wait}",
        batch.as_str()
    ));
    let site = ctx.fresh_site();
    let port = free_port()?;
    let link = ZenohLink::listening_on(port);
    let mut fusion = ctx.start_fusion(
        &site,
        REALISTIC_JOINTS,
        ("auto", fusion_wait),
        true,
        (&link, HealthReports::Default),
    )?;
    fusion.wait_listening(port)?;
    let mut args: Vec<String> = vec![
        "--replay-candump".into(),
        candump.display().to_string(),
        "--speed".into(),
        "1".into(),
        "--site".into(),
        site.clone(),
        "--node".into(),
        "bench-edge".into(),
    ];
    args.extend(ZenohLink::peer_of(port).args());
    match batch {
        Batch::Sample => {}
        Batch::Cycle => args.extend(["--batching".into(), "joint".into()]),
        Batch::Bus => args.extend(["--batching".into(), "bus".into()]),
    }
    let edge_log = ctx.dir.join(format!("{site}-edge.log"));
    let mut edge = Node::start("softmesh-edge", &ctx.edge_bin, &args, &edge_log)?;
    std::thread::sleep(WINDOW_START);
    edge.check_running()?;
    let (before, t0) = (edge.usage(), Instant::now());
    std::thread::sleep(WINDOW);
    let (after, wall) = (edge.usage(), t0.elapsed());
    edge.check_running()?;
    fusion.check_running()?;
    Ok(EdgeRow {
        batch,
        fusion_wait: fusion_wait.to_owned(),
        core_percent: 100.0 * core_share(before, after, wall),
        samples_per_s: f64::from(BOARDS) * f64::from(RATE_HZ),
        edge_peak_rss_bytes: after.peak_rss_bytes,
        fusion_peak_rss_bytes: fusion.usage().peak_rss_bytes,
    })
}
