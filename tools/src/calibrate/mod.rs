//! `softmesh calibrate`: fits calibration from recordings and writes the
//! calibration file the agents and fusion read.
//!
//! From raw samples, and truth (reference) streams where recorded:
//! * R0 per segment of each finger (`[[finger.sensor]] r0_ohm`): the mean
//!   resistance, less the lead, while the finger pressure is below 0.5 kPa;
//! * C10 (C01 = 0): the least-squares agreement of the pressure branch with
//!   the resistance branch during free bending, by golden section over
//!   [20 kPa, 1 MPa];
//! * range offsets per actuator, where truth joint poses are recorded:
//!   printed as an edge-config snippet (they are edge-side calibration);
//! * each joint actuator's stiffness from free motion (no force sensor, no
//!   truth: the wrench balances to zero; `[[actuator.joint]]
//!   stiffness_n_per_mm` and `stiffness_std_fraction`; see
//!   [`free_motion_fit`]);
//! * the stiffness polynomial, where a truth wrench is recorded, with the
//!   attenuation f(α) held at the base's.
//!
//! Segment γ is not fitted. Every fit prints its residual RMS, R² (where it
//! means something) and sample count.

pub(crate) mod data;
mod finger_fit;
pub(crate) mod free_motion_fit;
mod joint_fit;
mod output;
mod quality;

use std::path::{Path, PathBuf};

use clap::Args;
use softmesh_fusion::calibration_file::{parse_calibration, CalibrationFile};
use softmesh_fusion::engine_config::DEFAULT_PRESSURE_LAG_S;
use softmesh_fusion::model::ModelCalibration;

use crate::ToolError;

use data::CalibrationData;

/// `softmesh calibrate`
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// MCAP recordings (`softmesh record`) holding raw samples, and truth
    /// streams for the fits that need them.
    #[arg(value_name = "RECORDING.mcap", required = true, num_args = 1..)]
    pub recordings: Vec<PathBuf>,
    /// The calibration file to write (TOML, replaced if it exists).
    #[arg(long, short = 'o', value_name = "FILE.toml")]
    pub output: PathBuf,
    /// Calibration to start from: unfitted keys are kept, and its geometry,
    /// lead resistances and γ are used by the fits [default: MODELS.md's].
    #[arg(long, value_name = "FILE.toml")]
    pub base: Option<PathBuf>,
}

/// The recordings a calibration was fitted from, as its file names them
/// (`fitted_from`, served with the calibration): their file names, `, `
/// apart.
fn fitted_from(recordings: &[PathBuf]) -> String {
    let names: Vec<String> = recordings
        .iter()
        .map(|p| {
            p.file_name().map_or_else(
                || p.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            )
        })
        .collect();
    names.join(", ")
}

/// Runs `softmesh calibrate`.
pub fn run(args: CalibrateArgs) -> Result<(), ToolError> {
    let mut file = match &args.base {
        Some(path) => read_base(path)?,
        None => CalibrationFile::default(),
    };
    let data = CalibrationData::load(&args.recordings)?;
    fit_segment_count(&mut file, &data, args.base.as_deref())?;
    let base = resolve(&file, args.base.as_deref())?;
    let fits = fit_all(&data, &base);
    if fits.is_empty() {
        return Err(ToolError::Usage(no_data_message(
            &args.recordings,
            &data,
            &fits,
        )));
    }
    let mut fitted = output::calibration_file(file, &fits);
    fitted.fitted_from = Some(fitted_from(&args.recordings));
    let text = write_calibration(fitted, &args.output)?;
    for line in output::report(&fits) {
        println!("{line}");
    }
    if !fits.offsets.is_empty() {
        println!("\n{}", output::offsets_snippet(&fits.offsets));
    }
    eprintln!(
        "wrote {} ({} lines)",
        args.output.display(),
        text.lines().count()
    );
    Ok(())
}

fn read_base(path: &Path) -> Result<CalibrationFile, ToolError> {
    let text = std::fs::read_to_string(path).map_err(|source| ToolError::ReadConfig {
        path: path.to_owned(),
        source,
    })?;
    CalibrationFile::from_toml_str(&text).map_err(|source| ToolError::Config {
        path: path.to_owned(),
        source,
    })
}

fn resolve(file: &CalibrationFile, base: Option<&Path>) -> Result<ModelCalibration, ToolError> {
    file.resolve().map_err(|source| ToolError::Config {
        path: base.map_or_else(|| PathBuf::from("(defaults)"), Path::to_owned),
        source,
    })
}

/// Makes the base's finger segment count the recorded one when the base
/// leaves it open (no `[[finger.segment]]` tables); a contradiction is an error.
fn fit_segment_count(
    file: &mut CalibrationFile,
    data: &CalibrationData,
    base: Option<&Path>,
) -> Result<(), ToolError> {
    let mut counts: Vec<usize> = data
        .fingers
        .values()
        .filter_map(|s| s.points().first().map(|(_, r)| r.resistances_ohm.len()))
        .collect();
    counts.dedup();
    let recorded = match counts.as_slice() {
        [] => return Ok(()),
        [n] => *n,
        _ => {
            return Err(ToolError::Usage(format!(
                "the recorded fingers have different segment counts {counts:?}"
            )))
        }
    };
    let configured = resolve(file, base)?.finger.segment_count();
    let finger = file.finger.get_or_insert_with(Default::default);
    if recorded != configured {
        if !finger.segment.is_empty() {
            return Err(ToolError::Usage(format!(
                "the recorded fingers have {recorded} segments but the base calibration \
                 gives {configured} [[finger.segment]] tables"
            )));
        }
        finger.segments = Some(recorded);
    }
    Ok(())
}

/// Every fit the data allows.
fn fit_all(data: &CalibrationData, base: &ModelCalibration) -> output::Fits {
    let mut fits = output::Fits::default();
    for (finger, stream) in &data.fingers {
        let cal = base.finger_for(&finger.sensor);
        match finger_fit::tare(finger, stream, &cal) {
            Ok(tare) => fits.tares.push(tare),
            Err(skip) => fits.skipped.push(skip),
        }
    }
    if !data.fingers.is_empty() {
        match finger_fit::fit_c10(data, &fits.tares, base) {
            Ok(c10) => fits.c10 = Some(c10),
            Err(skip) => fits.skipped.push(skip),
        }
    }
    match joint_fit::range_offsets(data) {
        Ok(offsets) => fits.offsets = offsets,
        Err(skip) => fits.skipped.push(skip),
    }
    match free_motion_fit::fit_free_motion(data, base, DEFAULT_PRESSURE_LAG_S) {
        Ok(joints) => fits.free_motion = joints,
        Err(skip) => fits.skipped.push(skip),
    }
    match joint_fit::fit_stiffness(data, &base.actuator) {
        Ok(stiffness) => fits.stiffness = Some(stiffness),
        Err(skip) => fits.skipped.push(skip),
    }
    fits
}

fn no_data_message(paths: &[PathBuf], data: &CalibrationData, fits: &output::Fits) -> String {
    let names: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    let why: Vec<String> = fits.skipped.iter().map(ToString::to_string).collect();
    format!(
        "nothing to calibrate from {} ({} messages): calibration needs raw finger \
         samples (ResistanceSample) or raw actuator samples with truth joint poses; {}",
        names.join(", "),
        data.messages,
        why.join("; ")
    )
}

/// Renders `file`, checks it reads back as a valid calibration, writes it.
fn write_calibration(file: CalibrationFile, path: &Path) -> Result<String, ToolError> {
    let text = file
        .to_toml_string()
        .map_err(|e| ToolError::Failed(format!("cannot render the calibration: {e}")))?;
    parse_calibration(&text)
        .map_err(|e| ToolError::Failed(format!("the fitted calibration is not valid: {e}")))?;
    let header =
        "# Written by `softmesh calibrate`; see deploy/calibration.toml for every key.\n\n";
    let newline = if text.ends_with('\n') { "" } else { "\n" };
    let text = format!("{header}{text}{newline}");
    std::fs::write(path, &text).map_err(|e| ToolError::File {
        path: path.to_owned(),
        detail: format!("cannot write the calibration: {e}"),
    })?;
    Ok(text)
}
