//! Errors of the `softmesh` command.

use std::path::PathBuf;

use softmesh_fusion::calibration_file::CalibrationFileError;
use softmesh_fusion::model::ModelError;

/// What went wrong, and whose fault it was.
#[derive(Debug, thiserror::Error)]
pub enum ToolError {
    /// An input value is outside what the model accepts.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A config file could not be read.
    #[error("cannot read config file {path}: {source}")]
    ReadConfig {
        path: PathBuf,
        source: std::io::Error,
    },
    /// A config file was read but refused.
    #[error("config file {path}: {source}")]
    Config {
        path: PathBuf,
        source: CalibrationFileError,
    },
    /// Command-line values that contradict each other or the config.
    #[error("{0}")]
    Usage(String),
    /// Writing the output failed.
    #[error("cannot write output: {0}")]
    Output(#[from] std::io::Error),
    /// Output could not be serialised.
    #[error("cannot encode output: {0}")]
    Encode(#[from] serde_json::Error),
    /// Nothing answered at the endpoints given.
    #[error(
        "cannot reach the mesh at {endpoints}: nothing answered within {waited_s} s \
         (is the router or fusion process running and listening there?)"
    )]
    Unreachable { endpoints: String, waited_s: f64 },
    /// The mesh could not be reached or used.
    #[error(transparent)]
    Transport(#[from] softmesh_transport::TransportError),
    /// A file given on the command line could not be read or written.
    #[error("{path}: {detail}")]
    File { path: PathBuf, detail: String },
    /// Something failed while running.
    #[error("{0}")]
    Failed(String),
}

impl ToolError {
    /// Whether the user's input (arguments, files) caused this error.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            ToolError::Model(_)
                | ToolError::ReadConfig { .. }
                | ToolError::Config { .. }
                | ToolError::Usage(_)
                | ToolError::File { .. }
        )
    }
}
