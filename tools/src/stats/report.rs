//! Printing a MANOVA: a table like paper 000's Table 2, or JSON.

use std::io::Write;

use serde::Serialize;

use super::manova::{Dimensions, Manova, MultivariateTest};
use crate::ToolError;

/// JSON output of `softmesh stats manova`.
#[derive(Debug, Serialize)]
pub struct ManovaReport<'a> {
    pub group_column: &'a str,
    pub features: &'a [String],
    pub samples: usize,
    pub groups: Vec<GroupReport<'a>>,
    #[serde(flatten)]
    pub dimensions: Dimensions,
    /// Eigenvalues of W⁻¹B, largest first.
    pub eigenvalues: &'a [f64],
    /// Row-major.
    pub within_sscp: Vec<Vec<f64>>,
    /// Row-major.
    pub between_sscp: Vec<Vec<f64>>,
    pub tests: TestsReport<'a>,
}

#[derive(Debug, Serialize)]
pub struct GroupReport<'a> {
    pub label: &'a str,
    pub count: usize,
    pub mean: &'a [f64],
}

#[derive(Debug, Serialize)]
pub struct TestsReport<'a> {
    pub wilks_lambda: &'a MultivariateTest,
    pub pillai_trace: &'a MultivariateTest,
    pub hotelling_lawley_trace: &'a MultivariateTest,
    pub roy_greatest_root: &'a MultivariateTest,
}

impl<'a> ManovaReport<'a> {
    pub fn new(manova: &'a Manova, group_column: &'a str, features: &'a [String]) -> Self {
        let rows = |m: &nalgebra::DMatrix<f64>| -> Vec<Vec<f64>> {
            m.row_iter().map(|r| r.iter().copied().collect()).collect()
        };
        let [wilks, pillai, hl, roy] = &manova.tests;
        ManovaReport {
            group_column,
            features,
            samples: manova.group_means.iter().map(|(_, n, _)| n).sum(),
            groups: manova
                .group_means
                .iter()
                .map(|(label, count, mean)| GroupReport {
                    label,
                    count: *count,
                    mean,
                })
                .collect(),
            dimensions: manova.dimensions,
            eigenvalues: &manova.eigenvalues,
            within_sscp: rows(&manova.within),
            between_sscp: rows(&manova.between),
            tests: TestsReport {
                wilks_lambda: wilks,
                pillai_trace: pillai,
                hotelling_lawley_trace: hl,
                roy_greatest_root: roy,
            },
        }
    }
}

/// Writes the report as one JSON object.
pub fn write_json(report: &ManovaReport, out: &mut impl Write) -> Result<(), ToolError> {
    serde_json::to_writer_pretty(&mut *out, report)?;
    writeln!(out)?;
    Ok(())
}

/// Writes the human-readable report: group means, eigenvalues, test table.
pub fn write_table(report: &ManovaReport, out: &mut impl Write) -> Result<(), ToolError> {
    let d = report.dimensions;
    writeln!(
        out,
        "One-way MANOVA of {} samples in {} groups (column {:?}), {} features",
        report.samples,
        report.groups.len(),
        report.group_column,
        d.features
    )?;
    writeln!(out)?;
    write_group_means(report, out)?;
    writeln!(out)?;
    let eigenvalues: Vec<String> = report
        .eigenvalues
        .iter()
        .map(|l| format!("{l:.4}"))
        .collect();
    writeln!(out, "Eigenvalues of W^-1 B: {}", eigenvalues.join(", "))?;
    writeln!(
        out,
        "p = {} features, q = {} hypothesis df, v = {} error df",
        d.features, d.hypothesis_df, d.error_df
    )?;
    writeln!(out)?;
    let t = &report.tests;
    write_test_table(
        &[
            t.wilks_lambda,
            t.pillai_trace,
            t.hotelling_lawley_trace,
            t.roy_greatest_root,
        ],
        out,
    )
}

fn write_group_means(report: &ManovaReport, out: &mut impl Write) -> Result<(), ToolError> {
    let label_width = report
        .groups
        .iter()
        .map(|g| g.label.chars().count())
        .chain(["group".len()])
        .max()
        .unwrap_or(5);
    write!(out, "{:<label_width$} {:>5}", "group", "n")?;
    for name in report.features {
        write!(out, " {name:>10}")?;
    }
    writeln!(out)?;
    for group in &report.groups {
        write!(out, "{:<label_width$} {:>5}", group.label, group.count)?;
        for mean in group.mean {
            write!(out, " {mean:>10.4}")?;
        }
        writeln!(out)?;
    }
    Ok(())
}

fn write_test_table(tests: &[&MultivariateTest], out: &mut impl Write) -> Result<(), ToolError> {
    writeln!(
        out,
        "{:<24} {:>10} {:>8} {:>9} {:>10} {:>10}",
        "statistic", "value", "num df", "den df", "F value", "Pr > F"
    )?;
    for test in tests {
        let f = test.f_value.map_or("-".to_owned(), |f| format!("{f:.4}"));
        let p = test.p_value.map_or("-".to_owned(), format_p_value);
        writeln!(
            out,
            "{:<24} {:>10.4} {:>8} {:>9} {:>10} {:>10}",
            test.statistic.title(),
            test.value,
            format_df(test.num_df),
            format_df(test.den_df),
            f,
            p
        )?;
    }
    Ok(())
}

/// Integers without decimals, others to 2 places.
fn format_df(df: f64) -> String {
    if df.fract() == 0.0 {
        format!("{df:.0}")
    } else {
        format!("{df:.2}")
    }
}

fn format_p_value(p: f64) -> String {
    if p >= 1e-4 {
        format!("{p:.4}")
    } else {
        format!("{p:.2e}")
    }
}
