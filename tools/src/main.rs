//! `softmesh`: thin entry point. Parses the command line, runs it, maps the
//! outcome to an exit code (0 ok, 1 failure, 2 bad input; 0 and no message
//! when stdout's reader went away).

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = softmesh_tools::cli::Cli::parse();
    // Errors of in-process components (the demo's agent and fusion process)
    // reach stderr, and the warning that a second mesh shares this host's
    // shared-memory names; RUST_LOG=info shows their progress too.
    softmesh_transport::init_logging(
        "error,softmesh_transport::shm::foreign=warn,softmesh_fusion_service::ingest=warn",
    );
    match softmesh_tools::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        // A reader that stopped reading (`softmesh watch ... | head`) ends
        // the command quietly.
        Err(err) if softmesh_tools::is_broken_pipe(&err) => ExitCode::SUCCESS,
        Err(err) => {
            let err = anyhow::Error::from(err);
            eprintln!("softmesh: error: {}", softmesh_tools::error_report(&err));
            ExitCode::from(softmesh_tools::exit_code(&err))
        }
    }
}
