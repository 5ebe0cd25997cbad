//! The `softmesh` command, as a library: `main` only parses and calls [`run`].

pub mod bench;
pub mod calibrate;
pub mod classify;
pub mod cli;
pub mod demo;
mod error;
pub mod export;
mod feature_table;
pub mod foxglove;
pub mod mesh_args;
mod model_cmd;
pub mod plot;
pub mod record;
pub mod refuse;
mod render;
pub mod ros2_bag;
pub mod secure;
mod spinner;
pub mod stats;
pub mod watch;

pub use error::{error_report, is_broken_pipe, ToolError};

/// Runs one parsed command line.
pub fn run(cli: cli::Cli) -> Result<(), ToolError> {
    match cli.command {
        cli::Command::Model(model) => model_cmd::run(model, &mut std::io::stdout().lock()),
        cli::Command::Demo(args) => demo::run(args),
        cli::Command::Watch(args) => watch::run_watch(args),
        cli::Command::View(args) => foxglove::run_view(args),
        cli::Command::Query(args) => watch::run_query(args),
        cli::Command::Router(args) => watch::run_router(args),
        cli::Command::Bench(args) => bench::run(args),
        cli::Command::BenchRelay(args) => bench::relay::run(args),
        cli::Command::BenchCostKernel(args) => bench::cost::run_kernel(args),
        cli::Command::Record(args) => record::run_record(args),
        cli::Command::Replay(args) => record::run_replay(args),
        cli::Command::Recover(args) => record::run_recover(args),
        cli::Command::Refuse(args) => refuse::run(args),
        cli::Command::Score(args) => demo::run_score(args),
        cli::Command::Calibrate(args) => calibrate::run(args),
        cli::Command::Classify(command) => classify::run(command),
        cli::Command::Stats(command) => stats::run(command),
        cli::Command::Export(command) => export::run(command),
        cli::Command::Plot(command) => plot::run(command),
        cli::Command::Secure(command) => secure::run(command),
    }
}

/// Exit code for an error: 2 for bad input (arguments, files, values out of
/// the model's range), 1 for everything else.
pub fn exit_code(err: &anyhow::Error) -> u8 {
    match err.downcast_ref::<ToolError>() {
        Some(e) if e.is_bad_input() => 2,
        _ => 1,
    }
}
