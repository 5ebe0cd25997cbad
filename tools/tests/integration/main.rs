//! The crate's integration tests, one test binary (one link) for all of them.
mod calibrate_cli;
mod chain_truth;
mod classify_cli;
mod classify_recording;
mod demo_smoke;
mod manova_statsmodels;
mod model_reference;
mod plot_cli;
mod record_garbage;
mod record_live_mesh;
mod record_python_reader;
mod record_replay;
mod record_round_trip;
mod record_support;
mod record_truncated;
mod synthetic_features;
mod unreachable_mesh;
