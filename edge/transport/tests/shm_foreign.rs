//! A second mesh on the same names is seen: `other_publishers` counts the
//! live nodes other than the transport's own that publish a key's service.

use softmesh_schema::keys;
use softmesh_transport::shm::{IceoryxTransport, ShmLimits};
use softmesh_transport::Transport;

fn open() -> IceoryxTransport {
    IceoryxTransport::open(ShmLimits::default()).expect("iceoryx2 opens")
}

#[test]
fn other_publishers_counts_live_publishers_of_other_nodes_only() {
    let key = keys::raw(format!("foreign{}", std::process::id()), "j1", "a1").unwrap();
    let (mine, theirs, watcher) = (open(), open(), open());
    assert_eq!(
        watcher.other_publishers(&key).unwrap(),
        0,
        "nobody publishes yet"
    );
    let my_publisher = mine.publisher(&key, "test").unwrap();
    assert_eq!(
        mine.other_publishers(&key).unwrap(),
        0,
        "a transport's own publisher is not another mesh"
    );
    assert_eq!(watcher.other_publishers(&key).unwrap(), 1);
    let their_publisher = theirs.publisher(&key, "test").unwrap();
    assert_eq!(
        mine.other_publishers(&key).unwrap(),
        1,
        "the second publisher is seen"
    );
    assert_eq!(
        theirs.other_publishers(&key).unwrap(),
        1,
        "and sees the first"
    );
    assert_eq!(watcher.other_publishers(&key).unwrap(), 2);
    drop(their_publisher);
    assert_eq!(
        mine.other_publishers(&key).unwrap(),
        0,
        "gone when it stops"
    );
    drop(my_publisher);
    assert_eq!(watcher.other_publishers(&key).unwrap(), 0);
}
