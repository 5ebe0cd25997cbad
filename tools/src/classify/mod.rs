//! `softmesh classify train|eval`: the k-nearest-neighbour shape classifier
//! on the six segment features of a two-finger grasp.

mod data;
mod evaluation;
mod recording;
mod report;

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use softmesh_fusion::calibration_file::parse_calibration;
use softmesh_fusion::classify::ClassifyError;
use softmesh_fusion::model::ModelCalibration;
use softmesh_fusion::{cross_validate, ShapeClassifier};

use crate::ToolError;

pub use data::{class_name, load_labelled_features, parse_class, CLASSES};
pub use evaluation::{cross_validated_predictions, predict_all, ConfusionMatrix, Evaluation};
pub use recording::{load_recording, SUBSAMPLE as RECORDING_SUBSAMPLE};

/// k values tried when neither --k nor --k-candidates is given.
const DEFAULT_K_CANDIDATES: [usize; 5] = [1, 3, 5, 7, 9];

/// `softmesh classify ...`
#[derive(Debug, Subcommand)]
pub enum ClassifyCommand {
    /// Choose k by cross-validation, train on all samples, write the model.
    ///
    /// DATA is a CSV file with a header, e.g. a1,a2,a3,b1,b2,b3,label: the
    /// normalised segment resistances R̂ (or curvatures κ_r) of fingers a
    /// and b at the hold of a grasp, and the label circle | triangle |
    /// square. Prints the cross-validated accuracy per k, then the confusion
    /// matrix (rows true, columns predicted) and accuracy with its Wilson
    /// 95 % interval of the held-out predictions for the chosen k.
    ///
    /// DATA may also be a recording (`softmesh record`) of a simulated
    /// robot: every truth grasp with contact and a shape is labelled with
    /// the R̂ of the latest raw sample of each finger at or before it
    /// (R̂ from --calibration), every 5th kept.
    ///
    /// Example: softmesh classify train grasps.csv --output knn.json --folds 5
    ///
    /// Example: softmesh classify train sim.mcap --calibration cal.toml --output knn.json
    Train(TrainArgs),
    /// Score a model on labelled data: confusion matrix and accuracy.
    ///
    /// Example: softmesh classify eval grasps.csv --model knn.json
    Eval(EvalArgs),
}

/// `softmesh classify train`
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Labelled features: .csv, or a .mcap recording of a simulated robot
    /// (raw finger samples labelled by the truth grasp; every 5th grasp
    /// with contact and a shape).
    #[arg(value_name = "DATA")]
    pub data: PathBuf,
    /// Calibration file for R̂ of recorded finger samples (.mcap data only)
    /// [default: the built-in calibration].
    #[arg(long, value_name = "FILE")]
    pub calibration: Option<PathBuf>,
    /// Where to write the model (JSON).
    #[arg(long, value_name = "FILE")]
    pub output: PathBuf,
    /// Use this k (still cross-validated for the report).
    #[arg(long, value_name = "K", conflicts_with = "k_candidates")]
    pub k: Option<usize>,
    /// k values to cross-validate; the most accurate (smallest on a tie)
    /// wins [default: 1,3,5,7,9].
    #[arg(long, value_name = "K1,K2,...", value_delimiter = ',')]
    pub k_candidates: Option<Vec<usize>>,
    /// Cross-validation folds (sample i is held out in fold i mod folds).
    #[arg(long, value_name = "N", default_value_t = 5)]
    pub folds: usize,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    pub json: bool,
}

/// `softmesh classify eval`
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Labelled features: .csv, or a .mcap recording of a simulated robot
    /// (raw finger samples labelled by the truth grasp; every 5th grasp
    /// with contact and a shape).
    #[arg(value_name = "DATA")]
    pub data: PathBuf,
    /// Calibration file for R̂ of recorded finger samples (.mcap data only)
    /// [default: the built-in calibration].
    #[arg(long, value_name = "FILE")]
    pub calibration: Option<PathBuf>,
    /// Model file written by `softmesh classify train`.
    #[arg(long, value_name = "FILE")]
    pub model: PathBuf,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    pub json: bool,
}

pub fn run(command: ClassifyCommand) -> Result<(), ToolError> {
    let out = &mut std::io::stdout().lock();
    match command {
        ClassifyCommand::Train(args) => run_train(&args, out),
        ClassifyCommand::Eval(args) => run_eval(&args, out),
    }
}

fn run_train(args: &TrainArgs, out: &mut impl Write) -> Result<(), ToolError> {
    let calibration = read_calibration(args.calibration.as_deref())?;
    let samples = load_labelled_features(&args.data, &calibration)?;
    let ks = match (&args.k, &args.k_candidates) {
        (Some(k), _) => vec![*k],
        (None, Some(ks)) => ks.clone(),
        (None, None) => DEFAULT_K_CANDIDATES.to_vec(),
    };
    let cv = cross_validate(&samples, &ks, args.folds).map_err(training_error)?;
    let held_out =
        cross_validated_predictions(&samples, cv.best_k, args.folds).map_err(training_error)?;
    let model = ShapeClassifier::train(&samples, cv.best_k).map_err(training_error)?;
    write_model(&model, &args.output)?;
    let report = report::TrainReport {
        data: &args.data,
        model: &args.output,
        folds: args.folds,
        k_accuracy: cv
            .accuracy
            .iter()
            .map(|&(k, accuracy)| report::KAccuracy { k, accuracy })
            .collect(),
        best_k: cv.best_k,
        cross_validation: Evaluation::of_predictions(&samples, &held_out),
    };
    if args.json {
        report::write_json(&report, out)
    } else {
        report::write_train_text(&report, out)
    }
}

fn run_eval(args: &EvalArgs, out: &mut impl Write) -> Result<(), ToolError> {
    let model = read_model(&args.model)?;
    let calibration = read_calibration(args.calibration.as_deref())?;
    let samples = load_labelled_features(&args.data, &calibration)?;
    let features = samples[0].0.len();
    if features != model.feature_count() {
        return Err(ToolError::Usage(format!(
            "{} has {features} feature columns but the model {} expects {}",
            args.data.display(),
            args.model.display(),
            model.feature_count()
        )));
    }
    let predicted = predict_all(&model, &samples).map_err(training_error)?;
    let report = report::EvalReport {
        data: &args.data,
        model: &args.model,
        k: model.k(),
        evaluation: Evaluation::of_predictions(&samples, &predicted),
    };
    if args.json {
        report::write_json(&report, out)
    } else {
        report::write_eval_text(&report, out)
    }
}

/// The data cannot train or test a model (too few samples for the folds or
/// k, …): the user's input.
fn training_error(err: ClassifyError) -> ToolError {
    ToolError::Usage(format!("shape classifier: {err}"))
}

fn write_model(model: &ShapeClassifier, path: &Path) -> Result<(), ToolError> {
    let json = model
        .to_json()
        .map_err(|e| ToolError::Failed(format!("cannot encode the model: {e}")))?;
    std::fs::write(path, json + "\n").map_err(|e| ToolError::File {
        path: path.to_owned(),
        detail: format!("cannot write the model: {e}"),
    })
}

fn read_model(path: &Path) -> Result<ShapeClassifier, ToolError> {
    let file_error = |detail: String| ToolError::File {
        path: path.to_owned(),
        detail,
    };
    let text = std::fs::read_to_string(path)
        .map_err(|e| file_error(format!("cannot read the model: {e}")))?;
    ShapeClassifier::from_json(&text).map_err(|e| file_error(e.to_string()))
}

/// The calibration in `path`, or the built-in one.
pub(crate) fn read_calibration(path: Option<&Path>) -> Result<ModelCalibration, ToolError> {
    let Some(path) = path else {
        return Ok(ModelCalibration::default());
    };
    let text = std::fs::read_to_string(path).map_err(|source| ToolError::ReadConfig {
        path: path.to_owned(),
        source,
    })?;
    parse_calibration(&text).map_err(|source| ToolError::Config {
        path: path.to_owned(),
        source,
    })
}
