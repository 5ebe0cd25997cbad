//! Shared helpers for softmesh integration tests.
