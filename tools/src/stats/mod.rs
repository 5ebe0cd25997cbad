//! `softmesh stats manova`: one-way MANOVA of labelled feature vectors.

mod distributions;
mod manova;
mod report;

use std::io::Write;
use std::path::PathBuf;

use clap::{Args, Subcommand};

use crate::feature_table::{read_feature_csv, FeatureTable};
use crate::ToolError;

pub use distributions::{f_cdf, f_survival, regularized_incomplete_beta, DistributionError};
pub use manova::{one_way_manova, Group, Manova, ManovaError, MultivariateTest, Statistic};

/// `softmesh stats ...`
#[derive(Debug, Subcommand)]
pub enum StatsCommand {
    /// One-way MANOVA: do the groups' mean feature vectors differ?
    ///
    /// Reads a CSV file (for a recording, `softmesh export features REC.mcap
    /// -o F.csv` first) with a header row, numeric feature columns and one label
    /// column. Prints the group means, the eigenvalues of W⁻¹B (W within-,
    /// B between-group SSCP) and Wilks' lambda, Pillai's trace, the
    /// Hotelling-Lawley trace and Roy's greatest root with their F
    /// approximations (as SAS and statsmodels compute them) and p-values.
    ///
    /// Example: softmesh stats manova grasps.csv --group-column label --json
    Manova(ManovaArgs),
}

/// `softmesh stats manova`
#[derive(Debug, Args)]
pub struct ManovaArgs {
    /// CSV file: header row, numeric feature columns, one label column.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Column holding the group labels [default: the column named `label`
    /// or `class`, else the last non-numeric column].
    #[arg(long, value_name = "NAME")]
    pub group_column: Option<String>,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    pub json: bool,
}

pub fn run(command: StatsCommand) -> Result<(), ToolError> {
    match command {
        StatsCommand::Manova(args) => run_manova(&args, &mut std::io::stdout().lock()),
    }
}

fn run_manova(args: &ManovaArgs, out: &mut impl Write) -> Result<(), ToolError> {
    let table = read_feature_csv(&args.file, args.group_column.as_deref())?;
    let groups = groups_by_label(&table);
    let manova = one_way_manova(&groups).map_err(|e| ToolError::File {
        path: args.file.clone(),
        detail: describe_manova_error(&e, &table),
    })?;
    let report = report::ManovaReport::new(&manova, &table.label_name, &table.feature_names);
    if args.json {
        report::write_json(&report, out)
    } else {
        report::write_table(&report, out)
    }
}

/// The error, naming the feature column when one is at fault.
fn describe_manova_error(err: &ManovaError, table: &FeatureTable) -> String {
    match err {
        ManovaError::SingularWithin { feature } => match table.feature_names.get(*feature) {
            Some(name) => format!("{err} (feature {feature} is column {name:?})"),
            None => err.to_string(),
        },
        _ => err.to_string(),
    }
}

/// Rows grouped by label, groups in order of first appearance.
fn groups_by_label(table: &FeatureTable) -> Vec<Group> {
    let mut groups: Vec<Group> = Vec::new();
    for row in &table.rows {
        match groups.iter_mut().find(|g| g.label == row.label) {
            Some(group) => group.samples.push(row.features.clone()),
            None => groups.push(Group {
                label: row.label.clone(),
                samples: vec![row.features.clone()],
            }),
        }
    }
    groups
}
