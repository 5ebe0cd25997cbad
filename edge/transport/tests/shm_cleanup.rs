//! A service whose creator died half-way (its static config written but
//! never finalized) makes every later open wait iceoryx2's creation
//! timeout and fail with `HangsInCreation`, until someone deletes the file
//! by hand. The transport removes it itself and opens the key again.

use std::os::unix::fs::PermissionsExt;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

use iceoryx2::prelude::*;
use softmesh_schema::keys;
use softmesh_transport::shm::{IceoryxTransport, ShmLimits};
use softmesh_transport::{Publisher, Subscriber, Transport};

fn unique_key(case: &str) -> softmesh_schema::KeyExpr {
    static NEXT: AtomicU32 = AtomicU32::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    keys::raw(format!("clean{}x{n}", std::process::id()), case, "a1").expect("valid key")
}

/// Leaves behind what a creator killed while creating `key`'s data service
/// leaves: the static config file, still with its while-being-written
/// permissions (0600; a finished one is 0400).
fn leave_half_made_service(key: &softmesh_schema::KeyExpr) -> std::path::PathBuf {
    let config = Config::global_config();
    let node = NodeBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc_threadsafe::Service>()
        .unwrap();
    let name = ServiceName::new(key.as_str()).unwrap();
    let service = node
        .service_builder(&name)
        .publish_subscribe::<[u8]>()
        .create()
        .unwrap();
    let hash = service.service_hash().as_str().to_owned();
    drop(service); // the last user: iceoryx2 removes the service's files
    drop(node);
    let dir = config.global.service_dir().to_string();
    let file = std::path::Path::new(&dir).join(format!(
        "{}{hash}{}",
        config.global.prefix, config.global.service.static_config_storage_suffix
    ));
    assert!(!file.exists(), "the finished service was removed");
    std::fs::write(&file, b"half-written").unwrap();
    std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o600)).unwrap();
    file
}

#[test]
fn a_service_its_creator_left_half_made_is_removed_and_the_key_opens() {
    let key = unique_key("stuck");
    let stuck = leave_half_made_service(&key);
    let shm = IceoryxTransport::open(ShmLimits::default()).unwrap();
    let publisher = shm
        .publisher(&key, "test")
        .expect("the key opens after the stuck service is removed");
    let stats = shm.stats();
    assert_eq!(stats.service_retries, 1, "{stats:?}");
    assert!(stats.stuck_services_removed >= 1, "{stats:?}");
    assert_eq!(stats.service_failures, 0, "{stats:?}");
    let perms = std::fs::metadata(&stuck).map(|m| m.permissions().mode() & 0o777);
    assert_eq!(
        perms.ok(),
        Some(0o400),
        "the service file is a finished one now"
    );
    // And it works: another process's subscriber gets what is published.
    let mut subscriber = IceoryxTransport::open(ShmLimits::default())
        .unwrap()
        .subscriber(&key)
        .unwrap();
    publisher.publish(b"after").unwrap();
    let got = subscriber
        .recv_timeout(Duration::from_secs(20))
        .unwrap()
        .expect("a message");
    assert_eq!(got.payload, b"after");
}
