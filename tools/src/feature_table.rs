//! Labelled feature tables in CSV: a header row, numeric feature columns and
//! one label column. Shared by `softmesh stats` and `softmesh classify`.
//!
//! The format is deliberately plain: fields are separated by commas and
//! trimmed; a field wrapped in double quotes loses them, but quoted commas
//! are not supported. Blank lines and lines starting with `#` are skipped.
//! Every error names the file and the 1-based line.

use std::path::{Path, PathBuf};

use crate::ToolError;

/// Header names picked as the label column when none is given (any case).
const LABEL_NAMES: [&str; 2] = ["label", "class"];

/// One data row.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledRow {
    /// 1-based line in the file.
    pub line: usize,
    /// Feature values in header order (label column left out).
    pub features: Vec<f64>,
    pub label: String,
}

/// A parsed table.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureTable {
    /// Feature column names in header order.
    pub feature_names: Vec<String>,
    /// Name of the label column.
    pub label_name: String,
    pub rows: Vec<LabelledRow>,
}

/// Reads a CSV file. `label_column` names the label column; without it the
/// column called `label` or `class` is used, else the last column whose
/// first data value is not a number.
pub fn read_feature_csv(
    path: &Path,
    label_column: Option<&str>,
) -> Result<FeatureTable, ToolError> {
    let text = std::fs::read_to_string(path).map_err(|e| file_error(path, e.to_string()))?;
    parse_feature_csv(&text, label_column).map_err(|detail| file_error(path, detail))
}

fn file_error(path: &Path, detail: String) -> ToolError {
    ToolError::File {
        path: PathBuf::from(path),
        detail,
    }
}

/// Parses CSV text; the error is a message that starts with the line.
pub fn parse_feature_csv(text: &str, label_column: Option<&str>) -> Result<FeatureTable, String> {
    let mut lines = content_lines(text);
    let (header_line, header) = lines.next().ok_or("empty file: no header row")?;
    let names = header_names(header_line, header)?;
    let mut data = lines.peekable();
    let first_data = data.peek().map(|(_, text)| split_fields(text));
    let label_index = label_column_index(&names, label_column, first_data.as_deref())
        .map_err(|e| format!("line {header_line}: {e}"))?;
    let rows = data
        .map(|(line, text)| parse_row(line, text, &names, label_index))
        .collect::<Result<Vec<_>, String>>()?;
    if rows.is_empty() {
        return Err(format!("line {header_line}: header but no data rows"));
    }
    let label_name = names[label_index].clone();
    let feature_names = names
        .into_iter()
        .enumerate()
        .filter(|&(i, _)| i != label_index)
        .map(|(_, n)| n)
        .collect();
    Ok(FeatureTable {
        feature_names,
        label_name,
        rows,
    })
}

/// Non-blank, non-comment lines with their 1-based numbers (BOM stripped).
fn content_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.trim_start_matches('\u{feff}')
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l))
        .filter(|(_, l)| {
            let t = l.trim();
            !t.is_empty() && !t.starts_with('#')
        })
}

fn split_fields(line: &str) -> Vec<&str> {
    line.split(',').map(unquote).collect()
}

fn unquote(field: &str) -> &str {
    let t = field.trim();
    t.strip_prefix('"')
        .and_then(|s| s.strip_suffix('"'))
        .map(str::trim)
        .unwrap_or(t)
}

fn header_names(line: usize, header: &str) -> Result<Vec<String>, String> {
    let names: Vec<String> = split_fields(header)
        .into_iter()
        .map(str::to_owned)
        .collect();
    if names.len() < 2 {
        return Err(format!(
            "line {line}: header needs feature columns and a label column, got {:?}",
            header.trim()
        ));
    }
    for (i, name) in names.iter().enumerate() {
        if name.is_empty() {
            return Err(format!("line {line}: header column {} has no name", i + 1));
        }
        if names[..i].contains(name) {
            return Err(format!("line {line}: header names column {name:?} twice"));
        }
    }
    Ok(names)
}

fn label_column_index(
    names: &[String],
    requested: Option<&str>,
    first_row: Option<&[&str]>,
) -> Result<usize, String> {
    if let Some(name) = requested {
        return names.iter().position(|n| n == name).ok_or_else(|| {
            format!(
                "no column {name:?} in the header (columns: {})",
                names.join(", ")
            )
        });
    }
    if let Some(i) = names
        .iter()
        .position(|n| LABEL_NAMES.iter().any(|l| n.eq_ignore_ascii_case(l)))
    {
        return Ok(i);
    }
    let non_numeric = first_row.and_then(|fields| {
        fields
            .iter()
            .take(names.len())
            .rposition(|f| f.parse::<f64>().is_err())
    });
    non_numeric.ok_or_else(|| {
        "cannot tell which column is the label: name it \"label\" or \"class\" \
         (or give the column name)"
            .to_owned()
    })
}

fn parse_row(
    line: usize,
    text: &str,
    names: &[String],
    label_index: usize,
) -> Result<LabelledRow, String> {
    let fields = split_fields(text);
    if fields.len() != names.len() {
        return Err(format!(
            "line {line}: {} fields, the header has {} columns",
            fields.len(),
            names.len()
        ));
    }
    let label = fields[label_index];
    if label.is_empty() {
        return Err(format!(
            "line {line}: missing label in column {:?}",
            names[label_index]
        ));
    }
    let features = fields
        .iter()
        .zip(names)
        .enumerate()
        .filter(|&(i, _)| i != label_index)
        .map(|(_, (field, name))| parse_value(line, field, name))
        .collect::<Result<Vec<_>, String>>()?;
    Ok(LabelledRow {
        line,
        features,
        label: label.to_owned(),
    })
}

fn parse_value(line: usize, field: &str, column: &str) -> Result<f64, String> {
    match field.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!(
            "line {line}: column {column:?}: {field:?} is not a finite number"
        )),
        Err(_) => Err(format!(
            "line {line}: column {column:?}: {field:?} is not a number"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn label_column_named_label_is_found_anywhere() {
        let t = parse_feature_csv("label,x,y\na,1,2\nb,3,4\n", None).unwrap();
        assert_eq!(t.label_name, "label");
        assert_eq!(t.feature_names, vec!["x", "y"]);
        assert_eq!(t.rows[1].features, vec![3.0, 4.0]);
        assert_eq!(t.rows[1].label, "b");
        assert_eq!(t.rows[1].line, 3);
    }

    #[test]
    fn last_non_numeric_column_is_the_default_label() {
        let t = parse_feature_csv("x,species,y\n1,setosa,2\n", None).unwrap();
        assert_eq!(t.label_name, "species");
        assert_eq!(t.rows[0].features, vec![1.0, 2.0]);
    }

    #[test]
    fn requested_column_wins_and_must_exist() {
        let t = parse_feature_csv("g,x,label\n1,2,3\n", Some("g")).unwrap();
        assert_eq!(t.label_name, "g");
        assert_eq!(t.feature_names, vec!["x", "label"]);
        let err = parse_feature_csv("x,y\n1,a\n", Some("z")).unwrap_err();
        assert!(err.contains("line 1") && err.contains("\"z\""), "{err}");
    }

    #[test]
    fn comments_blank_lines_quotes_and_bom_are_handled() {
        let text = "\u{feff}# made by hand\n\"x\", \"label\"\n\n1.5, \"circle\"\n";
        let t = parse_feature_csv(text, None).unwrap();
        assert_eq!(
            t.rows,
            vec![LabelledRow {
                line: 4,
                features: vec![1.5],
                label: "circle".into()
            }]
        );
    }

    #[test]
    fn errors_name_the_line() {
        let cases = [
            ("x,label\n1,a\n2\n", "line 3: 1 fields"),
            (
                "x,label\n1,a\nfoo,b\n",
                "line 3: column \"x\": \"foo\" is not a number",
            ),
            ("x,label\n1,a\n2,\n", "line 3: missing label"),
            (
                "x,label\nNaN,a\n",
                "line 2: column \"x\": \"NaN\" is not a finite number",
            ),
            ("x,label\n", "line 1: header but no data rows"),
            ("x,x\n1,a\n", "line 1: header names column \"x\" twice"),
            (
                "x,y\n1,2\n",
                "line 1: cannot tell which column is the label",
            ),
        ];
        for (text, expected) in cases {
            let err = parse_feature_csv(text, None).unwrap_err();
            assert!(err.starts_with(expected), "{text:?}: {err}");
        }
    }
}
