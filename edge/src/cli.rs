//! Command line of `softmesh-edge`.

use std::path::PathBuf;
use std::time::Duration;

use clap::Parser;
use softmesh_codec::can::decoder::CanDecoder;
use softmesh_schema::mesh::{choose_domain, DOMAIN_ENV};
use softmesh_transport::ZenohArgs;
use tracing::info;

use crate::agent::{run_agent, AgentError, AgentSummary, Batching};
use crate::can::replay::CandumpReplay;
use crate::config::{mapping, pace, ConfigError, RawAgentConfig, RawSim};

/// softmesh-edge: the agent beside the hardware.
///
/// Reads CAN sensor boards (live SocketCAN or a candump log), serial finger
/// boards or the simulated robot, and publishes every sample on
/// `softmesh/<site>/raw/<device>/<sensor>` over Zenoh and iceoryx2 shared
/// memory, with a liveliness token per device and health once a second.
///
/// Examples:
///   softmesh-edge --sim demo                      # simulated manipulator + gripper
///   softmesh-edge --replay-candump run1.log --speed 0
///   softmesh-edge --config deploy/examples/joint-can.toml
#[derive(Debug, Parser)]
#[command(name = "softmesh-edge", version, verbatim_doc_comment)]
pub struct EdgeArgs {
    /// Agent config (TOML); see deploy/examples/ for documented examples.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Replay a candump log (candump -L or python-can format) instead of
    /// live CAN; uses the config's board mapping, else nodes 1-4 = j1 a1-a4, ...
    #[arg(long, value_name = "FILE")]
    pub replay_candump: Option<PathBuf>,
    /// Replay pace: 1 = as recorded, 10 = ten times faster, 0 = as fast as possible.
    #[arg(long, default_value_t = 1.0, value_name = "X")]
    pub speed: f64,
    /// Run the simulated robot with a built-in preset (demo, joint, gripper).
    #[arg(long, value_name = "PRESET")]
    pub sim: Option<String>,
    /// Site segment of every key [default: from the config, else lab].
    #[arg(long)]
    pub site: Option<String>,
    /// Domain of the mesh: scopes every key and shared-memory service, so
    /// meshes with different domains never exchange samples [default: from
    /// the config, else $SOFTMESH_DOMAIN, else none].
    #[arg(long)]
    pub domain: Option<String>,
    /// Node name [default: from the config, else edge].
    #[arg(long)]
    pub node: Option<String>,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
    /// Do not publish on iceoryx2 shared memory.
    #[arg(long)]
    pub no_iceoryx2: bool,
    /// Publish raw samples on shared memory only (health and truth still go to Zenoh).
    #[arg(long)]
    pub no_zenoh_raw: bool,
    /// How joints' actuator samples are grouped into messages: sample (one
    /// ActuatorSample per softmesh/<site>/raw/<device>/<sensor>), joint (one
    /// ActuatorCycle per joint and bus cycle on raw/<device>/cycle) or bus
    /// (one BusCycle per bus cycle, every joint in it, on
    /// softmesh/<site>/bus/<node>) [default: from the config, else sample].
    #[arg(long, value_enum, value_name = "HOW")]
    pub batching: Option<Batching>,
    /// Stop after this many seconds [default: run until the sources end or Ctrl-C].
    #[arg(long, value_name = "SECONDS")]
    pub duration: Option<f64>,
    /// Check the config and the options given without opening any bus,
    /// port or log: print the resolved agent options and every source
    /// with the streams it feeds, and exit (0, or 2 with the error).
    #[arg(long)]
    pub check_config: bool,
}

/// Errors of the command, with their exit codes.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Agent(#[from] AgentError),
}

impl CliError {
    /// 2 for bad config or arguments, 1 for a failure while running.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Config(_) => 2,
            CliError::Agent(_) => 1,
        }
    }
}

/// Builds the agent from the arguments and runs it on the current runtime;
/// with `--check-config`, prints what it would run instead (`None`).
pub async fn run(args: EdgeArgs) -> Result<Option<AgentSummary>, CliError> {
    let (mut raw, base) = match &args.config {
        Some(path) => (
            RawAgentConfig::from_file(path)?,
            path.parent().map(PathBuf::from).unwrap_or_default(),
        ),
        None => (RawAgentConfig::default(), PathBuf::from(".")),
    };
    apply_overrides(&mut raw, &args);
    // `[zenoh.tls]` files are named relative to the config file.
    raw.zenoh = raw.zenoh.relative_to(&base);
    apply_domain_env(&mut raw, std::env::var(DOMAIN_ENV).ok().as_deref());
    // A replayed log takes the place of the config's live buses; their
    // first bus's board mapping decodes it.
    let replay_boards = args
        .replay_candump
        .as_ref()
        .map(|_| raw.can.first().map(|c| c.board.clone()).unwrap_or_default());
    if args.replay_candump.is_some() && !raw.can.is_empty() {
        info!(
            buses = raw.can.len(),
            "--replay-candump: the log replaces the config's live CAN buses"
        );
        raw.can.clear();
    }
    let options = raw.options()?;
    let only_flag_sources = raw.can.is_empty()
        && raw.candump.is_empty()
        && raw.serial.is_empty()
        && raw.sim.is_none()
        && (args.replay_candump.is_some() || args.sim.is_some());
    if args.check_config {
        print_check(&args, &raw, &base, &options, only_flag_sources)?;
        return Ok(None);
    }
    let mut sources = if only_flag_sources {
        crate::agent::SourceSet::default()
    } else {
        raw.sources(&base)?
    };
    if let (Some(log), Some(boards)) = (&args.replay_candump, replay_boards) {
        let decoder = CanDecoder::new(log.display().to_string(), mapping(&boards)?);
        sources
            .add(CandumpReplay::open(log, decoder, pace(args.speed)?).map_err(ConfigError::from)?);
    }
    if let Some(preset) = &args.sim {
        sources.add_sim(RawSim::preset(preset).robot(&base)?);
    }
    let shutdown = shutdown_signal(args.duration);
    Ok(Some(run_agent(options, sources, shutdown).await?))
}

/// `--check-config`: the resolved options and every source, validated,
/// none opened.
fn print_check(
    args: &EdgeArgs,
    raw: &RawAgentConfig,
    base: &std::path::Path,
    options: &crate::agent::AgentOptions,
    only_flag_sources: bool,
) -> Result<(), CliError> {
    let mut lines = Vec::new();
    if !only_flag_sources {
        lines.extend(raw.plan(base)?.iter().map(|s| s.describe()));
    }
    if let Some(log) = &args.replay_candump {
        pace(args.speed)?;
        lines.push(format!(
            "candump replay {} at speed {}",
            log.display(),
            args.speed
        ));
    }
    if let Some(preset) = &args.sim {
        let robot = RawSim::preset(preset).robot(base)?;
        lines.push(crate::config::PlannedSource::Sim(Box::new(robot)).describe());
    }
    let mut text = format!("{options:#?}\nsources (validated, none opened):\n");
    for line in lines {
        text.push_str(&format!("  {line}\n"));
    }
    // A reader that stops early (`| head`) is no error.
    let _ = std::io::Write::write_all(&mut std::io::stdout().lock(), text.as_bytes());
    Ok(())
}

fn apply_overrides(raw: &mut RawAgentConfig, args: &EdgeArgs) {
    if let Some(site) = &args.site {
        raw.site = Some(site.clone());
    }
    if let Some(domain) = &args.domain {
        raw.domain = Some(domain.clone());
    }
    if let Some(node) = &args.node {
        raw.node = Some(node.clone());
    }
    args.zenoh.apply_to(&mut raw.zenoh);
    if args.no_iceoryx2 {
        raw.iceoryx2 = Some(false);
    }
    if args.no_zenoh_raw {
        raw.raw_on_zenoh = Some(false);
    }
    if let Some(batching) = args.batching {
        raw.batching = Some(batching);
    }
}

/// The domain from the environment ([`DOMAIN_ENV`]) when neither the flag
/// nor the config set one.
fn apply_domain_env(raw: &mut RawAgentConfig, env: Option<&str>) {
    raw.domain = choose_domain(None, raw.domain.as_deref(), env).map(str::to_owned);
}

/// Completes on Ctrl-C, or after `duration` seconds when given.
async fn shutdown_signal(duration: Option<f64>) {
    let timer = async {
        match duration {
            Some(s) if s.is_finite() && s >= 0.0 => {
                tokio::time::sleep(Duration::from_secs_f64(s)).await
            }
            _ => std::future::pending().await,
        }
    };
    tokio::select! {
        _ = tokio::signal::ctrl_c() => {}
        () = timer => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options(argv: &[&str], config: &str) -> crate::agent::AgentOptions {
        let args = EdgeArgs::try_parse_from(argv).unwrap();
        let mut raw =
            RawAgentConfig::from_toml_str(config, std::path::Path::new("x.toml")).unwrap();
        apply_overrides(&mut raw, &args);
        raw.options().unwrap()
    }

    #[test]
    fn the_domain_comes_from_the_flag_then_the_config_then_the_environment() {
        let domain = |argv: &[&str], config: &str, env: Option<&str>| {
            let args = EdgeArgs::try_parse_from(argv).unwrap();
            let mut raw =
                RawAgentConfig::from_toml_str(config, std::path::Path::new("x.toml")).unwrap();
            apply_overrides(&mut raw, &args);
            apply_domain_env(&mut raw, env);
            let mesh = raw.options().unwrap().mesh;
            mesh.domain().map(|d| d.as_str().to_owned())
        };
        let flag = ["softmesh-edge", "--sim", "demo", "--domain", "f"];
        let none = ["softmesh-edge", "--sim", "demo"];
        assert_eq!(
            domain(&flag, "domain = \"c\"\n", Some("e")).as_deref(),
            Some("f")
        );
        assert_eq!(
            domain(&none, "domain = \"c\"\n", Some("e")).as_deref(),
            Some("c")
        );
        assert_eq!(domain(&none, "", Some("e")).as_deref(), Some("e"));
        assert_eq!(domain(&none, "", Some("")), None);
        assert_eq!(domain(&none, "", None), None);
        let args = EdgeArgs::try_parse_from(["softmesh-edge", "--domain", "a b"]).unwrap();
        let mut raw = RawAgentConfig::default();
        apply_overrides(&mut raw, &args);
        assert!(
            matches!(raw.options(), Err(ConfigError::Name { what: "domain", .. })),
            "a bad domain is a config error"
        );
    }

    #[test]
    fn the_batching_flag_overrides_the_config() {
        let argv = ["softmesh-edge", "--sim", "demo"];
        assert_eq!(options(&argv, "").batching, Batching::Sample);
        assert_eq!(
            options(&argv, "batching = \"joint\"\n").batching,
            Batching::Joint
        );
        let argv = ["softmesh-edge", "--sim", "demo", "--batching", "bus"];
        assert_eq!(
            options(&argv, "batching = \"joint\"\n").batching,
            Batching::Bus
        );
        assert!(EdgeArgs::try_parse_from(["softmesh-edge", "--batching", "cycle"]).is_err());
    }
}
