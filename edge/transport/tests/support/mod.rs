//! Helpers shared by the transport's test binaries.

use softmesh_transport::{ZenohSettings, ZenohTransport};

/// A loopback port nothing listens on right now.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free loopback port")
}

/// A connected (listening side, connecting side) pair of Zenoh sessions on
/// loopback, multicast scouting off.
pub fn zenoh_pair() -> (ZenohTransport, ZenohTransport) {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let a = ZenohTransport::open(&ZenohSettings::loopback(vec![endpoint.clone()], vec![]))
        .expect("listening session");
    let b = ZenohTransport::open(&ZenohSettings::loopback(vec![], vec![endpoint]))
        .expect("connecting session");
    (a, b)
}

/// A Zenoh session on loopback that connects to nothing and that nothing
/// connects to (multicast scouting off).
#[allow(dead_code)]
pub fn zenoh_lone() -> ZenohTransport {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    ZenohTransport::open(&ZenohSettings::loopback(vec![endpoint], vec![])).expect("lone session")
}
