//! The `softmesh` command, as a library: `main` only parses and calls [`run`].

pub mod cli;
mod error;
mod model_cmd;

pub use error::ToolError;

/// Runs one parsed command line.
pub fn run(cli: cli::Cli) -> Result<(), ToolError> {
    match cli.command {
        cli::Command::Model(model) => model_cmd::run(model, &mut std::io::stdout().lock()),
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
