//! `softmesh plot`.

use clap::Subcommand;

use crate::ToolError;

/// `softmesh plot ...`
#[derive(Debug, Subcommand)]
pub enum PlotCommand {
    /// Finger centrelines.
    Finger,
}

pub fn run(_command: PlotCommand) -> Result<(), ToolError> {
    Err(ToolError::Failed("softmesh plot is not built yet".into()))
}
