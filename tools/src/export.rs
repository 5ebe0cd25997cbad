//! `softmesh export features`: a recording's labelled grasp features as a
//! CSV feature table, what `softmesh stats manova` and `softmesh classify`
//! read; `softmesh export ros2`: its fused messages as a rosbag2 bag
//! ([`crate::ros2_bag`]).

use std::path::PathBuf;

use clap::{Args, Subcommand};

use crate::classify::{class_name, load_recording, read_calibration};
use crate::feature_table::write_feature_csv;
use crate::ToolError;

/// `softmesh export ...`
#[derive(Debug, Subcommand)]
pub enum ExportCommand {
    /// A recording's labelled grasp features as CSV.
    ///
    /// The recording is of a simulated robot (`softmesh record` beside
    /// `softmesh demo` or `softmesh-edge --sim`): every 5th truth grasp
    /// with contact and a shape labels the R̂ of the latest raw sample of
    /// each finger at or before it (R̂ from --calibration), the same
    /// features `classify train` takes from a recording. Columns a1..an
    /// (finger a's segments, base to tip), b1..bn, label (circle | triangle
    /// | square).
    ///
    /// Example: softmesh export features sim.mcap -o grasps.csv
    ///
    /// Example: softmesh stats manova grasps.csv
    Features(FeaturesArgs),
    /// A recording's fused messages as a ROS 2 bag (rosbag2: MCAP, CDR).
    ///
    /// The same topics, types and frames the fusion process publishes with
    /// `[ros2]` on (README, "ROS 2"): PoseStamped per joint and chain tip,
    /// WrenchStamped per joint, /tf, each finger's centreline as a Path,
    /// contact and grasp as Float64MultiArray, at the recorded receive
    /// times, laid out as Jazzy's rosbag2 writes a bag (for `ros2 bag play
    /// BAG_DIR` and PlotJuggler; checked with the rosbags library).
    ///
    /// Example: softmesh export ros2 run.mcap -o run_bag
    ///
    /// Example: ros2 bag info run_bag
    Ros2(crate::ros2_bag::Ros2Args),
}

/// `softmesh export features`
#[derive(Debug, Args)]
pub struct FeaturesArgs {
    /// The recording.
    #[arg(value_name = "REC.mcap")]
    pub recording: PathBuf,
    /// The CSV file to write (replaced if it exists).
    #[arg(long, short = 'o', value_name = "FILE.csv")]
    pub output: PathBuf,
    /// Calibration file for R̂ of the recorded finger samples [default: the
    /// built-in calibration].
    #[arg(long, value_name = "FILE")]
    pub calibration: Option<PathBuf>,
}

/// Runs `softmesh export ...`.
pub fn run(command: ExportCommand) -> Result<(), ToolError> {
    match command {
        ExportCommand::Features(args) => export_features(&args),
        ExportCommand::Ros2(args) => crate::ros2_bag::export_ros2(&args),
    }
}

fn export_features(args: &FeaturesArgs) -> Result<(), ToolError> {
    let calibration = read_calibration(args.calibration.as_deref())?;
    let samples = load_recording(&args.recording, &calibration)?;
    let width = samples.first().map_or(0, |(features, _)| features.len());
    let names = feature_names(width);
    let rows: Vec<(Vec<f64>, String)> = samples
        .into_iter()
        .map(|(features, class)| (features, class_name(class).to_owned()))
        .collect();
    let file_error = |e: &dyn std::fmt::Display| ToolError::File {
        path: args.output.clone(),
        detail: e.to_string(),
    };
    let file = std::fs::File::create(&args.output).map_err(|e| file_error(&e))?;
    let out = write_feature_csv(std::io::BufWriter::new(file), &names, "label", &rows)
        .map_err(|e| file_error(&e))?;
    out.into_inner()
        .map_err(|e| file_error(&e))?
        .sync_all()
        .map_err(|e| file_error(&e))?;
    eprintln!(
        "wrote {} labelled feature vectors ({} features each) to {}",
        rows.len(),
        width,
        args.output.display()
    );
    Ok(())
}

/// Column names of `width` features, finger a's segments then finger b's:
/// `a1..`, `b1..`.
fn feature_names(width: usize) -> Vec<String> {
    let per_finger = width.div_ceil(2);
    (0..width)
        .map(|i| {
            let finger = if i < per_finger { 'a' } else { 'b' };
            format!("{finger}{}", i % per_finger + 1)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::feature_names;

    #[test]
    fn columns_name_each_finger_s_segments_base_to_tip() {
        assert_eq!(feature_names(6), ["a1", "a2", "a3", "b1", "b2", "b3"]);
        assert_eq!(feature_names(0), Vec::<String>::new());
    }
}
