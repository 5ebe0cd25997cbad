//! The crate's integration tests, one test binary (one link) for all of them.
mod aligner_properties;
mod calibration_file;
mod engine_chain;
mod engine_classify;
mod engine_devices;
mod engine_finger;
mod engine_free_running;
mod engine_history;
mod engine_joint;
mod engine_lag;
mod engine_staleness;
mod model_properties;
mod model_reference_numbers;
mod node_properties;
mod support;
