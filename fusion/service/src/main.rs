//! `softmesh-fusion`: parse, run, map errors to exit codes (0 ok, 1 failed
//! while running, 2 bad config).

use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use clap::Parser;
use softmesh_fusion_service::cli::{run, FusionArgs};

fn main() -> ExitCode {
    let args = FusionArgs::parse();
    softmesh_transport::init_logging("info,zenoh=warn");
    let shutdown = Arc::new(AtomicBool::new(false));
    let flag = shutdown.clone();
    if let Err(e) = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed)) {
        eprintln!("softmesh-fusion: warning: no Ctrl-C handler: {e}");
    }
    match run(args, shutdown) {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            let code = e.exit_code();
            eprintln!("softmesh-fusion: error: {:#}", anyhow::Error::new(e));
            ExitCode::from(code)
        }
    }
}
