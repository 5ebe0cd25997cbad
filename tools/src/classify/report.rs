//! Printing classifier results: text tables or one JSON object.

use std::io::Write;
use std::path::Path;

use serde::Serialize;

use super::evaluation::Evaluation;
use crate::ToolError;

/// Output of `softmesh classify train`.
#[derive(Debug, Serialize)]
pub struct TrainReport<'a> {
    pub data: &'a Path,
    pub model: &'a Path,
    pub folds: usize,
    /// Cross-validated accuracy of each k tried, in the order given.
    pub k_accuracy: Vec<KAccuracy>,
    pub best_k: usize,
    /// Held-out predictions of the best k.
    pub cross_validation: Evaluation,
}

#[derive(Debug, Serialize)]
pub struct KAccuracy {
    pub k: usize,
    pub accuracy: f64,
}

/// Output of `softmesh classify eval`.
#[derive(Debug, Serialize)]
pub struct EvalReport<'a> {
    pub data: &'a Path,
    pub model: &'a Path,
    pub k: usize,
    #[serde(flatten)]
    pub evaluation: Evaluation,
}

pub fn write_json(report: &impl Serialize, out: &mut impl Write) -> Result<(), ToolError> {
    serde_json::to_writer_pretty(&mut *out, report)?;
    writeln!(out)?;
    Ok(())
}

pub fn write_train_text(report: &TrainReport, out: &mut impl Write) -> Result<(), ToolError> {
    writeln!(
        out,
        "Cross-validation of {} samples from {}, {} folds:",
        report.cross_validation.samples,
        report.data.display(),
        report.folds
    )?;
    writeln!(out, "{:>5} {:>10}", "k", "accuracy")?;
    for row in &report.k_accuracy {
        let mark = if row.k == report.best_k {
            "  <- chosen"
        } else {
            ""
        };
        writeln!(out, "{:>5} {:>10.4}{mark}", row.k, row.accuracy)?;
    }
    writeln!(out)?;
    writeln!(out, "Held-out predictions with k = {}:", report.best_k)?;
    write_evaluation(&report.cross_validation, out)?;
    writeln!(out)?;
    writeln!(
        out,
        "Model (k = {}, trained on all samples) written to {}",
        report.best_k,
        report.model.display()
    )?;
    Ok(())
}

pub fn write_eval_text(report: &EvalReport, out: &mut impl Write) -> Result<(), ToolError> {
    writeln!(
        out,
        "Model {} (k = {}) on {}:",
        report.model.display(),
        report.k,
        report.data.display()
    )?;
    write_evaluation(&report.evaluation, out)
}

/// Confusion matrix, then accuracy with its interval.
fn write_evaluation(evaluation: &Evaluation, out: &mut impl Write) -> Result<(), ToolError> {
    let confusion = &evaluation.confusion;
    writeln!(out, "confusion matrix (rows true, columns predicted):")?;
    write!(out, "{:>10}", "")?;
    for name in confusion.classes {
        write!(out, " {name:>9}")?;
    }
    writeln!(out)?;
    for (name, row) in confusion.classes.iter().zip(&confusion.counts) {
        write!(out, "{name:>10}")?;
        for count in row {
            write!(out, " {count:>9}")?;
        }
        writeln!(out)?;
    }
    writeln!(
        out,
        "accuracy {}/{} = {:.1} % (Wilson 95 % interval {:.1}–{:.1} %)",
        evaluation.correct,
        evaluation.samples,
        100.0 * evaluation.accuracy,
        100.0 * evaluation.wilson_95.low,
        100.0 * evaluation.wilson_95.high
    )?;
    Ok(())
}
