//! `softmesh-fusion`: parse, run, map errors to exit codes (0 ok, 1 failed
//! while running, 2 bad config).

use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use clap::Parser;
use softmesh_fusion_service::cli::{run, FusionArgs};

fn main() -> ExitCode {
    let args = FusionArgs::parse();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| "info,zenoh=warn".into()),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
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
