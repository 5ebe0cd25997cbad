//! Why a recording could not be written or read.

use softmesh_schema::CodecError;

/// What went wrong with an MCAP recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The bytes do not start like an MCAP file.
    #[error("not an MCAP file: {0}")]
    NotMcap(&'static str),
    /// The MCAP library refused an operation (too many channels, ...).
    #[error("MCAP: {0}")]
    Mcap(#[from] mcap::McapError),
    /// Reading or writing the file failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// A message could not be rendered as JSON (it breaks a schema rule).
    #[error("cannot record a message on {topic}: {source}")]
    Render {
        /// The topic it was received on.
        topic: String,
        /// Why the codec refused it.
        source: CodecError,
    },
    /// A Foxglove message could not be encoded.
    #[error("cannot encode a Foxglove message: {0}")]
    Foxglove(String),
}
