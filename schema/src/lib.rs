//! softmesh wire schema.
//!
//! Plain data shared by every softmesh process: raw samples, fused
//! estimates, health reports, key expressions, and the one codec that puts
//! them on the wire. No I/O, no async, no transport.
//!
//! Conventions (see `MODELS.md`): SI units everywhere — m, Pa relative to
//! ambient, N, N·m, rad, Ω — and timestamps in ns since the Unix epoch.
//! Every message has a [`Stamp`]; every float on the wire is finite; every
//! collection is bounded. The binary layout is documented in `WIRE.md`.
//!
//! ```
//! use softmesh_schema::{codec, keys, ActuatorSample, SampleStatus, SourceId, Stamp};
//!
//! let sample = ActuatorSample {
//!     stamp: Stamp::new(SourceId::new("j1.a1")?, 1_700_000_000_000_000_000, 1),
//!     pressure_pa: 20_000.0,
//!     range_m: 0.05,
//!     status: SampleStatus::VALID,
//! };
//! let bytes = codec::encode(&sample)?;
//! assert_eq!(codec::decode::<ActuatorSample>(&bytes)?, sample);
//! let key = keys::raw(keys::DEFAULT_SITE, "j1", "a1")?;
//! assert_eq!(key.as_str(), "softmesh/lab/raw/j1/a1");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod codec;
pub mod device;
pub mod error;
pub mod fused;
pub mod health;
pub mod ids;
pub mod keys;
pub mod mesh;
pub mod samples;
pub mod units;
pub mod validate;

pub use codec::{
    decode, decode_any, encode, encoding_name, from_json, from_json_any, peek_kind, to_json,
    AnyMessage, CodecError, MessageKind, WireMessage, JSON_ENCODING, SCHEMA_VERSION,
};
pub use device::{DescribedKind, DeviceDescription, GripperGeometry, JointGeometry};
pub use error::{NameViolation, SchemaError};
pub use fused::{
    ChainPose, ContactState, FingerShape, GraspState, InputRef, JointFrame, JointPose, JointWrench,
    Quality, SegmentState, ShapeClass, ShapeEstimate,
};
pub use health::{BusHealth, BusState, Health, StreamHealth};
pub use ids::{CalibrationId, SourceId, Stamp};
pub use keys::{FusedKind, KeyExpr, ParsedKey, Site};
pub use mesh::{Domain, KeyScope, Mesh};
pub use samples::{
    ActuatorCycle, ActuatorSample, BusCycle, CycleEntry, DeviceCycle, ResistanceSample,
    SampleStatus,
};
pub use validate::Validate;
