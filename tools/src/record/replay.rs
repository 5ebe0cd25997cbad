//! The playback side of `softmesh replay`: selects recorded messages,
//! paces them by their receive times and republishes them over Zenoh.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use softmesh_schema::KeyExpr;
use softmesh_transport::{key_match, Fanout, MeshOutput};

use super::readout::RecordedMessage;
use crate::ToolError;

/// Longest single sleep, so Ctrl-C is noticed quickly.
const SLEEP_SLICE: Duration = Duration::from_millis(50);
/// How often progress is printed.
const PROGRESS_INTERVAL: Duration = Duration::from_secs(1);

/// Checks `--speed`: finite and not negative (0 = as fast as possible).
pub fn check_speed(speed: f64) -> Result<f64, ToolError> {
    if speed.is_finite() && speed >= 0.0 {
        Ok(speed)
    } else {
        Err(ToolError::Usage(format!(
            "--speed must be a finite number >= 0 (1 = recorded pace, 0 = as fast as possible), got {speed}"
        )))
    }
}

/// The time after the first message at which a message logged at `log_ns`
/// is due, or `None` when `speed` is 0 (no pacing).
pub fn due_after(first_log_ns: u64, log_ns: u64, speed: f64) -> Option<Duration> {
    if speed <= 0.0 {
        return None;
    }
    let behind_first_s = log_ns.saturating_sub(first_log_ns) as f64 / 1e9;
    Some(Duration::from_secs_f64(behind_first_s / speed))
}

/// Whether `topic` matches one of `filters` (every topic does when there are none).
/// A topic that is not a valid key expression is never selected.
pub fn selected(topic: &str, filters: &[KeyExpr]) -> bool {
    if !key_match::is_key_expr(topic) {
        return false;
    }
    filters.is_empty()
        || filters
            .iter()
            .any(|filter| key_match::includes(filter.as_str(), topic))
}

/// The messages of `messages` that `filters` select, in receive-time order.
pub fn playlist<'a>(
    messages: &'a [RecordedMessage],
    filters: &[KeyExpr],
) -> Vec<&'a RecordedMessage> {
    let mut list: Vec<&RecordedMessage> = messages
        .iter()
        .filter(|m| selected(&m.topic, filters))
        .collect();
    list.sort_by_key(|m| m.log_time_ns);
    list
}

/// What one pass over the playlist did.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct PlaybackStats {
    /// Messages published.
    pub published: u64,
    /// Messages skipped: topic not a softmesh key, or publishing failed.
    pub skipped: u64,
    /// Why the first skipped message was skipped.
    pub first_problem: Option<String>,
}

/// Publishes `playlist` once on `output` (Zenoh only), paced by `speed`,
/// until done or `interrupted`.
pub fn play_once(
    output: &mut MeshOutput,
    playlist: &[&RecordedMessage],
    speed: f64,
    interrupted: &AtomicBool,
) -> PlaybackStats {
    let mut stats = PlaybackStats::default();
    let Some(first) = playlist.first() else {
        return stats;
    };
    let start = Instant::now();
    let mut last_progress = Instant::now();
    for recorded in playlist {
        if let Some(due) = due_after(first.log_time_ns, recorded.log_time_ns, speed) {
            if !sleep_until(start + due, interrupted) {
                break;
            }
        }
        if interrupted.load(Ordering::Relaxed) {
            break;
        }
        match publish(output, recorded) {
            Ok(()) => stats.published += 1,
            Err(e) => {
                stats.skipped += 1;
                stats.first_problem.get_or_insert_with(|| e.to_string());
            }
        }
        if last_progress.elapsed() >= PROGRESS_INTERVAL {
            eprintln!(
                "replayed {} of {} messages",
                stats.published,
                playlist.len()
            );
            last_progress = Instant::now();
        }
    }
    stats
}

/// Republishes one recorded message on its topic.
fn publish(output: &mut MeshOutput, recorded: &RecordedMessage) -> Result<(), ToolError> {
    let key = KeyExpr::parse(&recorded.topic)
        .and_then(|parsed| parsed.key_expr())
        .map_err(|e| ToolError::Failed(format!("topic {:?}: {e}", recorded.topic)))?;
    output
        .publish_any(&key, &recorded.message, Fanout::ZENOH)
        .map_err(|e| ToolError::Failed(e.to_string()))
}

/// Sleeps until `when`; `false` when interrupted first.
pub fn sleep_until(when: Instant, interrupted: &AtomicBool) -> bool {
    loop {
        if interrupted.load(Ordering::Relaxed) {
            return false;
        }
        let now = Instant::now();
        if now >= when {
            return true;
        }
        std::thread::sleep((when - now).min(SLEEP_SLICE));
    }
}
