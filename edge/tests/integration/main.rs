//! The crate's integration tests, one test binary (one link) for all of them.
mod can_dbc_layout;
mod can_replay;
mod candump_independent;
mod check_config;
mod deploy_examples;
mod serial_pty;
