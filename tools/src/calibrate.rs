//! `softmesh calibrate`.

use clap::Args;

use crate::ToolError;

/// `softmesh calibrate`
#[derive(Debug, Args)]
pub struct CalibrateArgs {}

pub fn run(_args: CalibrateArgs) -> Result<(), ToolError> {
    Err(ToolError::Failed(
        "softmesh calibrate is not built yet".into(),
    ))
}
