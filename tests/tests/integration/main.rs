//! The crate's integration tests, one test binary (one link) for all of them.
mod bench_smoke;
mod bus_cycles;
mod candump_mesh;
mod colocated_iceoryx2;
mod fault_trace;
mod flood;
mod fusion_degraded;
mod netns_router;
mod other_mesh;
mod python_client;
mod router_restart;
mod routing_auto;
mod serial_trace;
mod shm_restart;
mod stalled_edge;
mod three_hosts;
mod two_demos;
