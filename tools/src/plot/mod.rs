//! `softmesh plot`: PNG pictures drawn from an MCAP recording.
//!
//! * `fingers`: each finger's centreline, segment by segment, at one time;
//! * `chain`: side views (x–z and y–z) of the joint plates and chain tip;
//! * `series`: one field of a stream over time, against its truth stream.
//!
//! Times are the messages' stamps. `--at` counts seconds from the first
//! stamp of the recording (negative: back from the last); without it the
//! pictures show the end of the recording. Estimates are drawn solid, the
//! truth (`softmesh/<site>/truth/...`, where recorded) dashed.

mod canvas;
mod chain;
mod fingers;
mod gripper;
mod recording;
mod series;

use std::path::PathBuf;

use clap::{Args, Subcommand};

use crate::ToolError;

/// `softmesh plot ...`
#[derive(Debug, Subcommand)]
pub enum PlotCommand {
    /// Finger centrelines per segment from the fused finger shapes nearest
    /// a time; contact segments marked, the truth shape dashed.
    ///
    /// Two fingers of one gripper (`<gripper>.<finger>`) are drawn as one
    /// picture in the palm frame with the object they hold (the fused
    /// grasp's size at their contact height, the truth's dashed); other
    /// fingers one panel each.
    ///
    /// Example: softmesh plot fingers run.mcap --output fingers.png --at 2.5
    Fingers(FingersArgs),
    /// Joint plates and chain tip in side views x–z and y–z, from the chain
    /// pose (or the joint poses) nearest a time; the truth dashed.
    ///
    /// Example: softmesh plot chain run.mcap --output chain.png --at 2.5
    Chain(SnapshotArgs),
    /// One field of a stream over time, against the truth stream of the
    /// same device and kind.
    ///
    /// Example: softmesh plot series run.mcap --key softmesh/lab/fused/j1/pose
    /// --field 'position_m[2]' --output z.png
    Series(SeriesArgs),
}

/// Arguments of the pictures of one instant.
#[derive(Debug, Args)]
pub struct SnapshotArgs {
    /// The MCAP recording (`softmesh record`).
    #[arg(value_name = "RECORDING.mcap")]
    pub recording: PathBuf,
    /// The PNG file to write (replaced if it exists).
    #[arg(long, short = 'o', value_name = "FILE.png")]
    pub output: PathBuf,
    /// Seconds from the recording's first stamp; negative counts back from
    /// its last [default: the end of the recording].
    #[arg(long, value_name = "SECONDS", allow_hyphen_values = true)]
    pub at: Option<f64>,
}

/// Arguments of `softmesh plot fingers`.
#[derive(Debug, Args)]
pub struct FingersArgs {
    #[command(flatten)]
    pub snapshot: SnapshotArgs,
    /// Distance between a gripper's finger bases [m] (the simulator's 0.07).
    #[arg(long, default_value_t = 0.070, value_name = "METRES")]
    pub finger_spacing: f64,
}

/// Arguments of `softmesh plot series`.
#[derive(Debug, Args)]
pub struct SeriesArgs {
    /// The MCAP recording (`softmesh record`).
    #[arg(value_name = "RECORDING.mcap")]
    pub recording: PathBuf,
    /// The key of the stream, e.g. softmesh/lab/fused/j1/pose.
    #[arg(long, value_name = "KEY")]
    pub key: String,
    /// The field, as a path into the message's JSON form: names joined by
    /// `.`, array indices in brackets, e.g. `position_m[2]`,
    /// `tip.position_m[0]`, `segments[1].delta_curvature_per_m`.
    #[arg(long, value_name = "PATH")]
    pub field: String,
    /// The PNG file to write (replaced if it exists).
    #[arg(long, short = 'o', value_name = "FILE.png")]
    pub output: PathBuf,
}

/// Runs one `plot` subcommand.
pub fn run(command: PlotCommand) -> Result<(), ToolError> {
    let written = match command {
        PlotCommand::Fingers(args) => fingers::run(&args)?,
        PlotCommand::Chain(args) => chain::run(&args)?,
        PlotCommand::Series(args) => series::run(&args)?,
    };
    eprintln!("{written}");
    Ok(())
}
