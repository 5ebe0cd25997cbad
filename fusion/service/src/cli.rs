//! Command line of `softmesh-fusion`.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use clap::Parser;
use softmesh_schema::mesh::{choose_domain, DOMAIN_ENV};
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
    /// Domain of the mesh, overriding the config's `[engine] domain`
    /// [default: the config's, else $SOFTMESH_DOMAIN, else none].
    #[arg(long)]
    pub domain: Option<String>,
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

/// The mesh's domain: the flag, else the config's, else the environment.
fn apply_domain(raw: &mut RawServiceConfig, flag: Option<&str>, env: Option<&str>) {
    raw.engine.domain = choose_domain(flag, raw.engine.domain.as_deref(), env).map(str::to_owned);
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
    let env = std::env::var(DOMAIN_ENV).ok();
    apply_domain(&mut raw, args.domain.as_deref(), env.as_deref());
    let base = args
        .config
        .parent()
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("."));
    let config = raw.resolve(&base)?;
    if args.check_config {
        // A reader that stops early (`| head`) is no error.
        let text = format!("{config:#?}\n");
        let _ = std::io::Write::write_all(&mut std::io::stdout().lock(), text.as_bytes());
        return Ok(None);
    }
    Ok(Some(crate::run(config, shutdown)?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn domain(flag: Option<&str>, config: &str, env: Option<&str>) -> Option<String> {
        let mut raw = RawServiceConfig::from_toml_str(config, Path::new("x.toml")).unwrap();
        apply_domain(&mut raw, flag, env);
        let config = raw.resolve(Path::new(".")).unwrap();
        config.engine.mesh.domain().map(|d| d.as_str().to_owned())
    }

    #[test]
    fn the_domain_comes_from_the_flag_then_the_config_then_the_environment() {
        let with = "[engine]\ndomain = \"c\"\n";
        assert_eq!(domain(Some("f"), with, Some("e")).as_deref(), Some("f"));
        assert_eq!(domain(None, with, Some("e")).as_deref(), Some("c"));
        assert_eq!(domain(None, "", Some("e")).as_deref(), Some("e"));
        assert_eq!(domain(None, "", Some("")), None);
        assert_eq!(domain(None, "", None), None);
        let args =
            FusionArgs::try_parse_from(["softmesh-fusion", "--config", "x.toml", "--domain", "7"])
                .unwrap();
        assert_eq!(args.domain.as_deref(), Some("7"));
    }
}
