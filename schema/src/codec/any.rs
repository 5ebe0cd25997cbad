//! [`AnyMessage`]: one enum over every wire message, for consumers that
//! receive several kinds on one subscription.

use super::json::{envelope_body, parse_object};
use super::{decode_body, peek_kind, CodecError, MessageKind, WireMessage, HEADER_LEN};
use std::sync::LazyLock;

use crate::ids::{SourceId, Stamp};
use crate::{
    ActuatorCycle, ActuatorSample, BusCycle, ChainPose, ContactState, DeviceDescription,
    FingerShape, GraspState, Health, JointPose, JointWrench, ResistanceSample,
};

/// The stamp of a message, for [`AnyMessage::stamp`].
trait Stamped {
    fn stamp_of(&self) -> &Stamp;
}

macro_rules! stamped_by_field {
    ($($name:ident),+ $(,)?) => {
        $(
            impl Stamped for $name {
                fn stamp_of(&self) -> &Stamp {
                    &self.stamp
                }
            }
        )+
    };
}

stamped_by_field!(
    ActuatorSample,
    ResistanceSample,
    JointPose,
    JointWrench,
    FingerShape,
    ContactState,
    GraspState,
    ChainPose,
    Health,
    DeviceDescription,
);

/// What [`AnyMessage::stamp`] gives for an empty (invalid) cycle.
static EMPTY_CYCLE_STAMP: LazyLock<Stamp> = LazyLock::new(|| Stamp {
    source: SourceId::new("empty-cycle").expect("a valid literal source id"),
    timestamp_ns: 0,
    sequence: 0,
});

impl Stamped for ActuatorCycle {
    fn stamp_of(&self) -> &Stamp {
        self.stamp().unwrap_or(&EMPTY_CYCLE_STAMP)
    }
}

impl Stamped for BusCycle {
    fn stamp_of(&self) -> &Stamp {
        self.stamp().unwrap_or(&EMPTY_CYCLE_STAMP)
    }
}

macro_rules! any_message {
    ($($name:ident),+ $(,)?) => {
        $(
            impl WireMessage for $name {
                const KIND: MessageKind = MessageKind::$name;
                const SCHEMA_NAME: &'static str = MessageKind::$name.schema_name();
            }

            impl From<$name> for AnyMessage {
                fn from(msg: $name) -> Self {
                    Self::$name(msg)
                }
            }
        )+

        /// Any softmesh wire message.
        #[derive(Debug, Clone, PartialEq)]
        pub enum AnyMessage {
            $(
                #[doc = concat!("A [`", stringify!($name), "`].")]
                $name($name),
            )+
        }

        impl AnyMessage {
            /// The message kind.
            pub fn kind(&self) -> MessageKind {
                match self {
                    $(Self::$name(_) => MessageKind::$name,)+
                }
            }

            /// The message's stamp. An [`ActuatorCycle`] or [`BusCycle`]
            /// has none of its own: it gives its first sample's stamp (and
            /// an empty cycle,
            /// which never passes the codec, a placeholder stamp with
            /// source `empty-cycle` at time 0).
            pub fn stamp(&self) -> &Stamp {
                match self {
                    $(Self::$name(m) => m.stamp_of(),)+
                }
            }

            /// Encodes with [`super::encode`].
            pub fn encode(&self) -> Result<Vec<u8>, CodecError> {
                match self {
                    $(Self::$name(m) => super::encode(m),)+
                }
            }

            /// Encodes with [`super::to_json`].
            pub fn to_json(&self) -> Result<String, CodecError> {
                match self {
                    $(Self::$name(m) => super::to_json(m),)+
                }
            }
        }

        /// Strictly decodes whichever message the header names.
        pub fn decode_any(bytes: &[u8]) -> Result<AnyMessage, CodecError> {
            let body = || &bytes[HEADER_LEN..];
            match peek_kind(bytes)? {
                $(MessageKind::$name => decode_body::<$name>(body()).map(AnyMessage::$name),)+
            }
        }

        /// Decodes the JSON form of whichever message its `schema` names.
        pub fn from_json_any(json: &str) -> Result<AnyMessage, CodecError> {
            let mut object = parse_object(json)?;
            let kind = super::json::envelope_kind(&mut object)?;
            match kind {
                $(MessageKind::$name => envelope_body::<$name>(object).map(AnyMessage::$name),)+
            }
        }
    };
}

any_message!(
    ActuatorSample,
    ResistanceSample,
    ActuatorCycle,
    BusCycle,
    JointPose,
    JointWrench,
    FingerShape,
    ContactState,
    GraspState,
    ChainPose,
    Health,
    DeviceDescription,
);
