//! softmesh's fused state as ROS 2 messages (README, "ROS 2"), as plain
//! code: no clock, socket or file. The fusion process publishes these over
//! Zenoh the way rmw_zenoh does (`[ros2]` in its config), and
//! `softmesh export ros2` writes them into a rosbag2 bag.
//!
//! - [`naming`]: topics and frame ids for softmesh's devices;
//! - [`mapping`]: which fused message becomes which ROS 2 messages, and
//!   their CDR payloads;
//! - [`messages`]: the standard message types, as serde structs;
//! - [`description`]: the same types as data, their RIHS01 type hashes and
//!   `ros2msg` schema text;
//! - [`rmw`]: rmw_zenoh's key expressions, attachments and liveliness
//!   tokens.
//!
//! **Encoding decision.** CDR is written by the `cdr-encoding` crate
//! (RustDDS's serde serializer for OMG CDR, Apache-2.0): the message
//! structs derive `Serialize` with their fields in `.msg` order and the
//! serializer does the alignment and sequence lengths; this crate only adds
//! the 4-byte encapsulation header. No ROS 2 message crate is used: those
//! (r2r, rclrs, ros2-client's generated types) need a ROS 2 install or
//! bring a DDS stack, and these five types are a few lines each. The type
//! hashes are computed from [`description`] with `sha2` (the RIHS01
//! algorithm), and tested against the values ROS 2 publishes.

pub mod description;
pub mod mapping;
pub mod messages;
pub mod naming;
pub mod rmw;

pub use mapping::{
    from_cdr, to_cdr, to_ros, topics_of, EncodeError, RosMessage, RosTopic, RosType,
};
pub use naming::{NameError, Naming, TF_TOPIC};
