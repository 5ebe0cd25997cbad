//! `softmesh-edge`: parse, run, map errors to exit codes (0 ok, 1 failed
//! while running, 2 bad config or arguments).

use std::process::ExitCode;

use clap::Parser;
use softmesh_edge::cli::{run, EdgeArgs};

fn main() -> ExitCode {
    let args = EdgeArgs::parse();
    softmesh_transport::init_logging("info,zenoh=warn");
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
