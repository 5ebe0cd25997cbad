//! `softmesh refuse`: re-fuses a recording's raw samples with the fusion
//! library, as fast as possible and deterministically, into a new
//! recording.
//!
//! Time comes from the recording alone (each raw message's receive time is
//! the node's "now" and the sample's receive time, as in the live fusion
//! process), never from the wall clock: the same recording, configuration
//! and calibration give a byte-identical output file. The output holds
//! every message of the input except its fused ones, which are replaced by
//! the new fusion's, each written at the receive time of the sample that
//! completed it.

mod fuse;

use std::io::Cursor;
use std::path::{Path, PathBuf};

use clap::Args;
use softmesh_fusion::node::FusionNode;
use softmesh_fusion::FusionEngine;
use softmesh_fusion_service::{RawServiceConfig, ServiceConfig};

pub use fuse::{devices_of, refuse, InferError, RefuseStats, RefusedMessage};

use crate::record::{read_recording_file, RecordedMessage, Recorder};
use crate::ToolError;

/// `softmesh refuse`
#[derive(Debug, Args)]
pub struct RefuseArgs {
    /// The MCAP recording whose raw samples are fused again.
    #[arg(value_name = "REC.mcap")]
    pub file: PathBuf,
    /// The re-fused recording to write (replaced if it exists).
    #[arg(long, short = 'o', value_name = "OUT.mcap")]
    pub output: PathBuf,
    /// Calibration to fuse with [default: the --config file's, else the
    /// built-in MODELS.md values].
    #[arg(long, value_name = "FILE.toml")]
    pub calibration: Option<PathBuf>,
    /// A fusion process config (deploy/fusion.toml): its [engine] devices,
    /// chains and timing, calibration and classifier [default: the joints
    /// and grippers the recording's raw samples come from, no chains, no
    /// classifier].
    #[arg(long, value_name = "FUSION.toml")]
    pub config: Option<PathBuf>,
    /// Shape-classifier model (from `softmesh classify train`) [default:
    /// the --config file's, else none].
    #[arg(long, value_name = "MODEL.json")]
    pub classifier: Option<PathBuf>,
}

pub fn run(args: RefuseArgs) -> Result<(), ToolError> {
    let readout = read_recording_file(&args.file).map_err(|e| file_error(&args.file, e))?;
    let config = service_config(&args, &readout.messages)?;
    let (bytes, stats) = refuse_recording(&config, &readout.messages)?;
    std::fs::write(&args.output, &bytes).map_err(|e| file_error(&args.output, e))?;
    let mut line = format!(
        "refused {}: {} raw messages in, {} fused messages out ({} recorded fused messages \
         replaced, {} other messages copied) into {}",
        args.file.display(),
        stats.raw,
        stats.fused,
        stats.replaced,
        stats.copied,
        args.output.display()
    );
    if stats.refused > 0 {
        line.push_str(&format!(
            "; {} raw payloads refused by fusion",
            stats.refused
        ));
    }
    if readout.truncated {
        line.push_str("; the input is cut off: used every message before the cut");
    }
    if readout.bad > 0 {
        line.push_str(&format!("; {} bad records skipped", readout.bad));
    }
    if readout.older_schema > 0 {
        line.push_str(&format!(
            "; {} messages of schema version 2 read as version 3",
            readout.older_schema
        ));
    }
    eprintln!("{line}");
    Ok(())
}

/// Re-fuses `messages` with `config` into the bytes of a new MCAP file.
pub fn refuse_recording(
    config: &ServiceConfig,
    messages: &[RecordedMessage],
) -> Result<(Vec<u8>, RefuseStats), ToolError> {
    let mut engine = FusionEngine::new(config.engine.clone(), config.calibration.clone())
        .map_err(|e| ToolError::Usage(e.to_string()))?;
    engine.set_classifier(config.classifier.clone());
    let mut node = FusionNode::new(engine).map_err(|e| ToolError::Usage(e.to_string()))?;
    let (refused, stats) = refuse(&mut node, messages);
    let failed = |e: crate::record::RecordingError| ToolError::Failed(e.to_string());
    let mut recorder = Recorder::new(Cursor::new(Vec::new())).map_err(failed)?;
    for m in &refused {
        recorder
            .record(&m.topic, m.log_time_ns, &m.message)
            .map_err(failed)?;
    }
    let (cursor, _) = recorder.finish().map_err(failed)?;
    Ok((cursor.into_inner(), stats))
}

/// The fusion configuration of a re-fusion: `--config`'s (or the devices
/// of the recording), with `--calibration` and `--classifier` in place of
/// its own.
fn service_config(
    args: &RefuseArgs,
    messages: &[RecordedMessage],
) -> Result<ServiceConfig, ToolError> {
    let (mut raw, base) = match &args.config {
        Some(path) => (
            RawServiceConfig::from_file(path).map_err(|e| file_error(path, e))?,
            path.parent().map(Path::to_owned).unwrap_or_default(),
        ),
        None => {
            let engine = devices_of(messages).map_err(|e| file_error(&args.file, e))?;
            let raw = RawServiceConfig {
                engine,
                ..RawServiceConfig::default()
            };
            (raw, PathBuf::from("."))
        }
    };
    let here = std::env::current_dir().map_err(ToolError::Output)?;
    if let Some(calibration) = &args.calibration {
        raw.calibration_file = Some(here.join(calibration));
    }
    if let Some(classifier) = &args.classifier {
        raw.classifier_file = Some(here.join(classifier));
    }
    let shown = args.config.as_deref().unwrap_or(&args.file);
    raw.resolve(&base).map_err(|e| file_error(shown, e))
}

fn file_error(path: &Path, e: impl std::fmt::Display) -> ToolError {
    ToolError::File {
        path: path.to_owned(),
        detail: e.to_string(),
    }
}
