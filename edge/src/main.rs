//! `softmesh-edge`: parse, run, map errors to exit codes (0 ok, 1 failed
//! while running, 2 bad config or arguments).

use std::process::ExitCode;

use clap::Parser;
use softmesh_edge::cli::{run, EdgeArgs};

fn main() -> ExitCode {
    let args = EdgeArgs::parse();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| "info,zenoh=warn".into()),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
    {
        Ok(runtime) => runtime,
        Err(e) => {
            eprintln!("softmesh-edge: error: cannot start the async runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    match runtime.block_on(run(args)) {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            let code = e.exit_code();
            eprintln!("softmesh-edge: error: {:#}", anyhow::Error::new(e));
            ExitCode::from(code)
        }
    }
}
