//! Loading labelled grasp features for the shape classifier.

use std::path::{Path, PathBuf};

use softmesh_fusion::model::ModelCalibration;
use softmesh_schema::ShapeClass;

use crate::feature_table::{read_feature_csv, LabelledRow};
use crate::ToolError;

/// The classes, in the order the confusion matrix lists them.
pub const CLASSES: [ShapeClass; 3] = [ShapeClass::Circle, ShapeClass::Triangle, ShapeClass::Square];

/// Lower-case name of a class, as in data files and model files.
pub fn class_name(class: ShapeClass) -> &'static str {
    match class {
        ShapeClass::Circle => "circle",
        ShapeClass::Triangle => "triangle",
        ShapeClass::Square => "square",
    }
}

/// Labelled feature vectors (finger a's segments, then finger b's) from a
/// data file, chosen by extension: `.csv` feature tables, or `.mcap`
/// recordings of a simulated robot (truth grasps label the raw finger
/// samples, whose R̂ comes from `calibration`; see
/// [`super::recording::load_recording`]).
pub fn load_labelled_features(
    path: &Path,
    calibration: &ModelCalibration,
) -> Result<Vec<(Vec<f64>, ShapeClass)>, ToolError> {
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match extension.as_deref() {
        Some("csv") => load_csv(path),
        Some("mcap") => super::recording::load_recording(path, calibration),
        _ => Err(ToolError::Usage(format!(
            "{}: unknown data file type; expected a .csv or .mcap file",
            path.display()
        ))),
    }
}

/// CSV: numeric feature columns and a `label` (or `class`, else last
/// non-numeric) column of circle | triangle | square.
fn load_csv(path: &Path) -> Result<Vec<(Vec<f64>, ShapeClass)>, ToolError> {
    let table = read_feature_csv(path, None)?;
    table
        .rows
        .into_iter()
        .map(|row| {
            labelled_sample(row).map_err(|detail| ToolError::File {
                path: PathBuf::from(path),
                detail,
            })
        })
        .collect()
}

fn labelled_sample(row: LabelledRow) -> Result<(Vec<f64>, ShapeClass), String> {
    let class = parse_class(&row.label).ok_or_else(|| {
        format!(
            "line {}: label {:?} is not circle, triangle or square",
            row.line, row.label
        )
    })?;
    Ok((row.features, class))
}

/// A class from its name, any case.
pub fn parse_class(name: &str) -> Option<ShapeClass> {
    CLASSES
        .into_iter()
        .find(|&c| class_name(c).eq_ignore_ascii_case(name.trim()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn class_names_round_trip_in_any_case() {
        for class in CLASSES {
            assert_eq!(parse_class(class_name(class)), Some(class));
            assert_eq!(parse_class(&class_name(class).to_uppercase()), Some(class));
            let json = serde_json::to_string(&class).unwrap();
            assert_eq!(json, format!("\"{}\"", class_name(class)));
        }
        assert_eq!(parse_class("hexagon"), None);
    }

    #[test]
    fn missing_mcap_is_a_file_error_and_unknown_extensions_are_usage_errors() {
        let cal = ModelCalibration::default();
        let err = load_labelled_features(Path::new("no-such-grasps.mcap"), &cal).unwrap_err();
        assert!(matches!(&err, ToolError::File { .. }), "{err}");
        assert!(err.is_bad_input());
        let err = load_labelled_features(Path::new("grasps.xlsx"), &cal).unwrap_err();
        assert!(matches!(err, ToolError::Usage(_)));
    }
}
