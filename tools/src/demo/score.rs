//! `softmesh score`: the demo's accuracy scorer on a recording, so two
//! calibrations can be compared on the same run (re-fuse it with each,
//! score both).

use std::path::PathBuf;

use clap::Args;
use softmesh_schema::keys::ParsedKey;
use softmesh_schema::{KeyExpr, Mesh};

use super::accuracy::Accuracy;
use crate::record::{read_recording_file, RecordedMessage};
use crate::ToolError;

/// `softmesh score`
#[derive(Debug, Args)]
pub struct ScoreArgs {
    /// An MCAP recording holding fused messages and the simulator's truth
    /// (`softmesh record` of a simulated run, or `softmesh refuse`'s output).
    #[arg(value_name = "REC.mcap")]
    pub file: PathBuf,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// What scoring a recording gave.
#[derive(Debug, Clone, Default)]
pub struct Score {
    pub accuracy: Accuracy,
    /// Truth messages used.
    pub truth: u64,
    /// Fused messages scored.
    pub estimates: u64,
    /// Receive time of the first and last message scored [ns].
    pub span_ns: Option<(u64, u64)>,
    /// The mesh of the first fused or truth key.
    pub mesh: Option<Mesh>,
}

/// How long after its receive time an estimate is scored [ns]: by then
/// the truth around it has been read, whichever arrived first.
pub const SCORE_AFTER_NS: u64 = 1_000_000_000;

/// Scores every fused message of `messages` against the truth nearest it
/// in time, as the demo does live, reading the recording in receive-time
/// order with each estimate held back [`SCORE_AFTER_NS`].
pub fn score(messages: &[RecordedMessage]) -> Score {
    let mut ordered: Vec<&RecordedMessage> = messages.iter().collect();
    ordered.sort_by_key(|m| {
        let held_back = if matches!(KeyExpr::parse(&m.topic), Ok(ParsedKey::Fused { .. })) {
            SCORE_AFTER_NS
        } else {
            0
        };
        m.log_time_ns.saturating_add(held_back)
    });
    let mut score = Score::default();
    for recorded in ordered {
        let (device, kind, is_truth, mesh) = match KeyExpr::parse(&recorded.topic) {
            Ok(ParsedKey::Fused { device, kind, mesh }) => (device, kind, false, mesh),
            Ok(ParsedKey::Truth { device, what, mesh }) => match what.parse() {
                Ok(kind) => (device, kind, true, mesh),
                Err(_) => continue,
            },
            _ => continue,
        };
        score.mesh.get_or_insert(mesh);
        let t = recorded.log_time_ns;
        score.span_ns = Some(score.span_ns.map_or((t, t), |(a, b)| (a.min(t), b.max(t))));
        if is_truth {
            score.truth += 1;
            score
                .accuracy
                .add_truth(&device, kind, recorded.message.clone());
        } else {
            score.estimates += 1;
            score
                .accuracy
                .add_estimate(&device, kind, &recorded.message);
        }
    }
    score
}

pub fn run(args: ScoreArgs) -> Result<(), ToolError> {
    let readout = read_recording_file(&args.file).map_err(|e| ToolError::File {
        path: args.file.clone(),
        detail: e.to_string(),
    })?;
    let score = score(&readout.messages);
    if score.truth == 0 || score.estimates == 0 {
        return Err(ToolError::Usage(format!(
            "{}: {} fused and {} truth messages; scoring needs both (record the fused and \
             truth keys of a simulated run)",
            args.file.display(),
            score.estimates,
            score.truth
        )));
    }
    let elapsed_s = score
        .span_ns
        .map_or(0.0, |(first, last)| (last - first) as f64 / 1e9);
    let mesh = score
        .mesh
        .clone()
        .ok_or_else(|| ToolError::Failed("a scored message has a mesh".into()))?;
    super::view::print_summary(
        "softmesh score",
        &score.accuracy,
        &mesh,
        elapsed_s,
        false,
        args.json,
    );
    Ok(())
}
