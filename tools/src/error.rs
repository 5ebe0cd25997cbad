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

/// Writing the output failed because its reader went away (a closed pipe).
pub fn is_broken_pipe(err: &ToolError) -> bool {
    matches!(err, ToolError::Output(e) if e.kind() == std::io::ErrorKind::BrokenPipe)
}

/// The text `softmesh` prints for `err`: the error and each cause it does
/// not already say (so "cannot read X: No such file" is not followed by
/// "No such file" again), without source locations of the machine the
/// libraries were built on (Zenoh's errors end "at /path/to/file.rs:62.").
pub fn error_report(err: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in err.chain() {
        let said = cause.to_string();
        if text.contains(&said) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&said);
    }
    without_source_locations(&text)
}

/// `text` without the " at <path>.rs:<line>" locations Zenoh appends to
/// its errors (and the full stop after one).
pub fn without_source_locations(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(at) = rest.find(" at ") {
        let after = &rest[at + 4..];
        let location_len = source_location_len(after);
        if location_len == 0 {
            out.push_str(&rest[..at + 4]);
            rest = after;
            continue;
        }
        out.push_str(&rest[..at]);
        rest = &after[location_len..];
        rest = rest.strip_prefix('.').unwrap_or(rest);
    }
    out.push_str(rest);
    out
}

/// Length of a `<path>.rs:<line>` at the start of `text`, 0 if there is none.
fn source_location_len(text: &str) -> usize {
    let path_len = text.find(char::is_whitespace).unwrap_or(text.len());
    let candidate = text[..path_len].trim_end_matches('.');
    let Some((path, line)) = candidate.rsplit_once(':') else {
        return 0;
    };
    let is_location = path.ends_with(".rs")
        && (path.starts_with('/') || path.contains(".cargo") || path.starts_with("src"))
        && !line.is_empty()
        && line.chars().all(|c| c.is_ascii_digit());
    if is_location {
        candidate.len()
    } else {
        0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cause_the_error_already_says_is_printed_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file or directory");
        let err = anyhow::Error::from(ToolError::ReadConfig {
            path: "/x.toml".into(),
            source: io,
        });
        assert_eq!(
            error_report(&err),
            "cannot read config file /x.toml: No such file or directory"
        );
    }

    #[test]
    fn a_cause_the_error_does_not_say_is_added() {
        let err = anyhow::anyhow!("inner").context("outer");
        assert_eq!(error_report(&err), "outer: inner");
    }

    #[test]
    fn zenoh_s_build_machine_source_locations_are_dropped() {
        let text = "cannot open zenoh: failed to lookup address information: Name or service not \
                    known at /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/\
                    zenoh-link-commons-1.10.2/src/lib.rs:62.";
        assert_eq!(
            without_source_locations(text),
            "cannot open zenoh: failed to lookup address information: Name or service not known"
        );
        let plain = "nothing answered at tcp/127.0.0.1:7447 within 10 s";
        assert_eq!(without_source_locations(plain), plain);
    }
}
