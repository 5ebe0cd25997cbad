//! Labelled feature tables in CSV: a header row, numeric feature columns and
//! one label column. Shared by `softmesh stats` and `softmesh classify`.
//!
//! RFC 4180 CSV through the `csv` crate: fields separated by commas and
//! trimmed, quoted where they hold a comma, a quote or a line break (a
//! quoted field may; `""` is a quote). Blank lines and lines starting with
//! `#` are skipped, a leading byte-order mark too. Every error names the
//! file and the 1-based line. [`write_feature_csv`] writes what
//! [`parse_feature_csv`] reads.

use std::io::Write;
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
    let records = records(text)?;
    let mut lines = records.iter();
    let (header_line, header) = lines.next().ok_or("empty file: no header row")?;
    let names = header_names(*header_line, header)?;
    let mut data = lines.peekable();
    let first_data = data.peek().map(|(_, fields)| fields.as_slice());
    let label_index = label_column_index(&names, label_column, first_data)
        .map_err(|e| format!("line {header_line}: {e}"))?;
    let rows = data
        .map(|(line, fields)| parse_row(*line, fields, &names, label_index))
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

/// Writes a feature table `parse_feature_csv` reads back: the header
/// (`feature_names`, then `label_name`), then one row per sample, fields
/// quoted where they need it; numbers in their shortest exact form.
pub fn write_feature_csv<W: Write>(
    out: W,
    feature_names: &[String],
    label_name: &str,
    rows: &[(Vec<f64>, String)],
) -> Result<W, csv::Error> {
    let mut writer = csv::WriterBuilder::new()
        .quote_style(csv::QuoteStyle::Necessary)
        .from_writer(out);
    writer.write_record(feature_names.iter().map(String::as_str).chain([label_name]))?;
    for (features, label) in rows {
        let fields = features.iter().map(|v| v.to_string());
        writer.write_record(fields.chain([label.clone()]))?;
    }
    writer
        .into_inner()
        .map_err(|e| csv::Error::from(e.into_error()))
}

/// The records of `text` with their 1-based line numbers, fields trimmed
/// (and a field quoted after its leading blanks unquoted); blank lines,
/// `#` comments and a byte-order mark skipped.
fn records(text: &str) -> Result<Vec<(usize, Vec<String>)>, String> {
    let text = text.trim_start_matches('\u{feff}');
    // The reader's own line count leaves out comment lines, and a record's
    // position is where the reader stood before the blank and comment lines
    // it skipped: count lines here, past those.
    let line_at = |p: &csv::Position| {
        let mut start = usize::try_from(p.byte()).map_or(text.len(), |b| b.min(text.len()));
        while let Some(end) = text[start..].find('\n') {
            let line = &text[start..start + end];
            if !(line.trim().is_empty() || line.starts_with('#')) {
                break;
            }
            start += end + 1;
        }
        1 + text.as_bytes()[..start]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
    };
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let mut records = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| match e.position() {
            Some(p) => format!("line {}: {e}", line_at(p)),
            None => e.to_string(),
        })?;
        if record.iter().all(str::is_empty) {
            continue;
        }
        let line = record.position().map_or(0, line_at);
        records.push((line, record.iter().map(|f| unquote(f).to_owned()).collect()));
    }
    Ok(records)
}

/// A field hand-written as `, "text"` (blank before the quote, so not a
/// CSV quoted field) without its quotes.
fn unquote(field: &str) -> &str {
    field
        .strip_prefix('"')
        .and_then(|s| s.strip_suffix('"'))
        .map(str::trim)
        .unwrap_or(field)
}

fn header_names(line: usize, header: &[String]) -> Result<Vec<String>, String> {
    let names = header.to_vec();
    if names.len() < 2 {
        return Err(format!(
            "line {line}: header needs feature columns and a label column, got {:?}",
            header.join(",")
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
    first_row: Option<&[String]>,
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
    fields: &[String],
    names: &[String],
    label_index: usize,
) -> Result<LabelledRow, String> {
    if fields.len() != names.len() {
        return Err(format!(
            "line {line}: {} fields, the header has {} columns",
            fields.len(),
            names.len()
        ));
    }
    let label = &fields[label_index];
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
        label: label.clone(),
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
    fn quoted_fields_keep_their_commas_and_quotes() {
        let text = "x,\"size, mm\",label\n1,2,\"round, \"\"big\"\"\"\n";
        let t = parse_feature_csv(text, None).unwrap();
        assert_eq!(t.feature_names, vec!["x", "size, mm"]);
        assert_eq!(t.rows[0].label, "round, \"big\"");
        assert_eq!(t.rows[0].features, vec![1.0, 2.0]);
    }

    #[test]
    fn what_is_written_reads_back_with_labels_that_need_quotes() {
        let names = vec!["a1".to_owned(), "b, 1".to_owned()];
        let rows = vec![
            (vec![1.0, 0.1 + 0.2], "circle".to_owned()),
            (vec![-2.5e-7, 3.0], "odd \"one\", here".to_owned()),
        ];
        let bytes = write_feature_csv(Vec::new(), &names, "label", &rows).unwrap();
        let text = String::from_utf8(bytes).unwrap();
        assert!(text.starts_with("a1,\"b, 1\",label\n"), "{text}");
        let t = parse_feature_csv(&text, None).unwrap();
        assert_eq!(t.feature_names, names);
        let back: Vec<(Vec<f64>, String)> =
            t.rows.into_iter().map(|r| (r.features, r.label)).collect();
        assert_eq!(back, rows);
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
