//! Command line of `softmesh-fusion`.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use clap::Parser;
use softmesh_transport::ZenohArgs;

use crate::config::{IngestTransport, RawServiceConfig};
use crate::{ServiceError, ServiceSummary};

/// softmesh-fusion: turns raw samples into joint pose and wrench, finger
/// shape and contact, grasp state and chain pose.
///
/// Subscribes to the raw samples of the devices in its config — over
/// iceoryx2 shared memory when their edge agent runs on this host, over
/// Zenoh otherwise — publishes `softmesh/<site>/fused/<device>/<kind>` and
/// answers queries for the latest state or the state at a past time
/// (`softmesh query softmesh/lab/fused/j1/pose --at -0.5`).
///
/// Example: softmesh-fusion --config deploy/fusion.toml
#[derive(Debug, Parser)]
#[command(name = "softmesh-fusion", version)]
pub struct FusionArgs {
    /// Config file (TOML); see deploy/fusion.toml for every key and its default.
    #[arg(long, value_name = "FILE")]
    pub config: PathBuf,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
    /// Where raw samples come from: auto (default), zenoh or iceoryx2.
    #[arg(long, value_name = "TRANSPORT")]
    pub ingest: Option<IngestTransport>,
    /// Print the resolved configuration and exit.
    #[arg(long)]
    pub check_config: bool,
}

/// Errors of the command, with their exit codes.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error(transparent)]
    Config(Box<crate::config::ConfigError>),
    #[error(transparent)]
    Service(#[from] ServiceError),
}

impl From<crate::config::ConfigError> for CliError {
    fn from(e: crate::config::ConfigError) -> Self {
        CliError::Config(Box::new(e))
    }
}

impl CliError {
    /// 2 for a bad config, 1 for a failure while running.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Config(_) => 2,
            CliError::Service(_) => 1,
        }
    }
}

/// Loads the config, applies the overrides and runs until `shutdown`.
pub fn run(
    args: FusionArgs,
    shutdown: Arc<AtomicBool>,
) -> Result<Option<ServiceSummary>, CliError> {
    let mut raw = RawServiceConfig::from_file(&args.config)?;
    args.zenoh.apply_to(&mut raw.zenoh);
    if let Some(ingest) = args.ingest {
        raw.ingest = Some(ingest);
    }
    let base = args
        .config
        .parent()
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("."));
    let config = raw.resolve(&base)?;
    if args.check_config {
        println!("{config:#?}");
        return Ok(None);
    }
    Ok(Some(crate::run(config, shutdown)?))
}
