//! `softmesh record` and `softmesh replay`: the mesh to and from MCAP files.
//!
//! A recording holds one channel per key (topic = the key), messages in the
//! codec's JSON form (message encoding `json`) and one JSON Schema per
//! message kind (schema encoding `jsonschema`), which Foxglove reads as is.
//! The sans-I/O core, [`Recorder`] and [`read_recording`], needs no mesh;
//! [`run_record`] and [`run_replay`] connect it to Zenoh.

mod durable;
mod error;
pub mod json_schema;
mod live;
mod readout;
mod recorder;
mod recover;
mod replay;

use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use clap::Args;
use softmesh_schema::KeyExpr;
use softmesh_transport::MeshOutput;

use crate::mesh_args::MeshArgs;
use crate::watch::interrupt_flag;
use crate::ToolError;

pub use durable::DurableFile;
pub use error::RecordingError;
pub use live::{progress_line, subscription_keys};
pub use readout::{read_recording, read_recording_file, RecordedMessage, RecordingReadout};
pub use recorder::{RecordStats, Recorder, CHUNK_SIZE, LIBRARY};
pub use recover::{recover, Recovered};
pub use replay::{check_speed, due_after, playlist, selected, PlaybackStats};

/// `softmesh record`
#[derive(Debug, Args)]
pub struct RecordArgs {
    /// The MCAP file to write (replaced if it exists).
    #[arg(long, short = 'o', value_name = "FILE.mcap")]
    pub output: PathBuf,
    /// Key expressions to record [default: every raw, fused, health and
    /// truth key of the site].
    #[arg(long, value_name = "KEYEXPR", num_args = 1..)]
    pub keys: Vec<String>,
    /// Stop after this many seconds [default: until Ctrl-C].
    #[arg(long, value_name = "SECONDS")]
    pub duration: Option<f64>,
    #[command(flatten)]
    pub mesh: MeshArgs,
}

/// `softmesh replay`
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The MCAP recording to play (a file cut off mid-write plays up to the cut).
    #[arg(value_name = "FILE.mcap")]
    pub file: PathBuf,
    /// Playback speed: 1 = recorded pace, 2 = twice as fast, 0 = as fast as possible.
    #[arg(long, default_value_t = 1.0, value_name = "X")]
    pub speed: f64,
    /// Only replay topics matching these key expressions.
    #[arg(long, value_name = "KEYEXPR", num_args = 1..)]
    pub keys: Vec<String>,
    /// Start again from the beginning when done, until Ctrl-C.
    #[arg(long = "loop")]
    pub repeat: bool,
    /// Seconds to wait after connecting before the first message, so
    /// subscribers can discover the publishers.
    #[arg(long, default_value_t = 0.5, value_name = "SECONDS")]
    pub start_delay: f64,
    #[command(flatten)]
    pub mesh: MeshArgs,
}

/// `softmesh recover`
#[derive(Debug, Args)]
pub struct RecoverArgs {
    /// The recording cut off mid-write.
    #[arg(value_name = "CUT.mcap")]
    pub file: PathBuf,
    /// The whole MCAP file to write (replaced if it exists; not the input).
    #[arg(long, short = 'o', value_name = "OK.mcap")]
    pub output: PathBuf,
}

/// Rewrites a cut-off recording into a whole one.
pub fn run_recover(args: RecoverArgs) -> Result<(), ToolError> {
    let same_file = std::fs::canonicalize(&args.file)
        .ok()
        .zip(std::fs::canonicalize(&args.output).ok())
        .is_some_and(|(a, b)| a == b);
    if same_file {
        return Err(ToolError::Usage(format!(
            "--output {} is the input: write the recovered file elsewhere",
            args.output.display()
        )));
    }
    let bytes = std::fs::read(&args.file).map_err(|e| file_error(&args.file, e))?;
    let out = DurableFile::create(&args.output).map_err(|e| file_error(&args.output, e))?;
    let (mut out, recovered) = recover(&bytes, out).map_err(|e| match e {
        RecordingError::NotMcap(_) => file_error(&args.file, e),
        other => file_error(&args.output, other),
    })?;
    out.sync().map_err(|e| file_error(&args.output, e))?;
    let mut line = format!(
        "recovered {} messages on {} channels from {} into {}",
        recovered.messages,
        recovered.channels,
        args.file.display(),
        args.output.display()
    );
    line.push_str(if recovered.truncated {
        " (the input is cut off: everything before the cut)"
    } else {
        " (the input was whole)"
    });
    if recovered.bad > 0 {
        line.push_str(&format!("; {} bad records skipped", recovered.bad));
    }
    eprintln!("{line}");
    Ok(())
}

/// Records the mesh into an MCAP file until Ctrl-C or `--duration`.
pub fn run_record(args: RecordArgs) -> Result<(), ToolError> {
    let keys = subscription_keys(&args.keys, &args.mesh.mesh()?)?;
    let duration = args
        .duration
        .map(|s| seconds("--duration", s))
        .transpose()?;
    let zenoh = args.mesh.open()?;
    let file = DurableFile::create(&args.output).map_err(|e| file_error(&args.output, e))?;
    let mut recorder = Recorder::new(file).map_err(|e| file_error(&args.output, e))?;
    let subscriptions = live::Subscriptions::open(&zenoh, &keys)?;
    let interrupted = interrupt_flag();
    let stop = live::StopWhen {
        interrupted: &interrupted,
        deadline: duration.map(|d| Instant::now() + d),
    };
    let names: Vec<&str> = keys.iter().map(KeyExpr::as_str).collect();
    eprintln!(
        "recording {} into {} (Ctrl-C to stop)",
        names.join(" "),
        args.output.display()
    );
    let mut undecodable = live::Undecodable::default();
    let outcome =
        live::record_until_stopped(&mut recorder, &subscriptions, &stop, &mut undecodable);
    let dropped = subscriptions.dropped();
    drop(subscriptions);
    finish_recording(recorder, &args.output, &undecodable)?;
    if dropped > 0 {
        eprintln!("{dropped} messages dropped: the recorder fell behind what it received");
    }
    outcome
}

/// Writes the summary and footer, syncs the file and reports the totals.
fn finish_recording(
    recorder: Recorder<DurableFile>,
    path: &Path,
    undecodable: &live::Undecodable,
) -> Result<(), ToolError> {
    let (mut file, stats) = recorder.finish().map_err(|e| file_error(path, e))?;
    file.sync().map_err(|e| file_error(path, e))?;
    eprintln!(
        "{} into {}",
        progress_line(stats, undecodable.count),
        path.display()
    );
    if let Some(first) = &undecodable.first {
        eprintln!("first undecodable payload: {first}");
    }
    Ok(())
}

/// Plays a recording back onto the mesh (Zenoh only).
pub fn run_replay(args: ReplayArgs) -> Result<(), ToolError> {
    let speed = check_speed(args.speed)?;
    let start_delay = seconds("--start-delay", args.start_delay)?;
    let filters = key_filters(&args.keys)?;
    let readout = read_recording_file(&args.file).map_err(|e| file_error(&args.file, e))?;
    eprintln!("{}", readout_line(&readout, &args.file));
    let playlist = playlist(&readout.messages, &filters);
    if playlist.is_empty() {
        eprintln!("nothing to replay");
        return Ok(());
    }
    let zenoh = args.mesh.open()?;
    let mut output = MeshOutput::new(args.mesh.mesh()?, Some(zenoh), None);
    let interrupted = interrupt_flag();
    replay::sleep_until(Instant::now() + start_delay, &interrupted);
    let mut passes = 0u64;
    while !interrupted.load(Ordering::Relaxed) {
        let stats = replay::play_once(&mut output, &playlist, speed, &interrupted);
        passes += 1;
        eprintln!("{}", playback_line(&stats, passes));
        if !args.repeat {
            break;
        }
    }
    Ok(())
}

/// What was read from a recording, for stderr.
fn readout_line(readout: &RecordingReadout, path: &Path) -> String {
    let mut line = format!(
        "read {} messages from {}",
        readout.messages.len(),
        path.display()
    );
    if readout.truncated {
        line.push_str(" (the file is cut off: recovered every message before the cut)");
    }
    if readout.bad > 0 {
        line.push_str(&format!("; {} bad records skipped", readout.bad));
    }
    line
}

fn playback_line(stats: &PlaybackStats, pass: u64) -> String {
    let mut line = format!("pass {pass}: replayed {} messages", stats.published);
    if stats.skipped > 0 {
        line.push_str(&format!(", skipped {}", stats.skipped));
    }
    if let Some(problem) = &stats.first_problem {
        line.push_str(&format!(" (first: {problem})"));
    }
    line
}

fn key_filters(texts: &[String]) -> Result<Vec<KeyExpr>, ToolError> {
    texts
        .iter()
        .map(|text| {
            KeyExpr::from_user(text)
                .map_err(|e| ToolError::Usage(format!("bad key expression {text:?}: {e}")))
        })
        .collect()
}

/// A non-negative, finite number of seconds given as `option`.
fn seconds(option: &str, value: f64) -> Result<Duration, ToolError> {
    Duration::try_from_secs_f64(value).map_err(|_| {
        ToolError::Usage(format!(
            "{option} must be a finite number of seconds >= 0, got {value}"
        ))
    })
}

fn file_error(path: &Path, e: impl std::fmt::Display) -> ToolError {
    ToolError::File {
        path: path.to_owned(),
        detail: e.to_string(),
    }
}
