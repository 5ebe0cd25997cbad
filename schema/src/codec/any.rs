//! [`AnyMessage`]: one enum over every wire message, for consumers that
//! receive several kinds on one subscription.

use super::json::{envelope_body, parse_object};
use super::{decode_body, peek_kind, CodecError, MessageKind, WireMessage, HEADER_LEN};
use crate::ids::Stamp;
use crate::{
    ActuatorSample, ChainPose, ContactState, FingerShape, GraspState, Health, JointPose,
    JointWrench, ResistanceSample,
};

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

            /// The message's stamp.
            pub fn stamp(&self) -> &Stamp {
                match self {
                    $(Self::$name(m) => &m.stamp,)+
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
    JointPose,
    JointWrench,
    FingerShape,
    ContactState,
    GraspState,
    ChainPose,
    Health,
);
