//! The one way messages go on and come off the wire.
//!
//! Binary layout (see `schema/WIRE.md` for every message's body):
//!
//! ```text
//! byte 0   schema version (SCHEMA_VERSION = 3)
//! byte 1   MessageKind code
//! byte 2.. postcard body, nothing after it
//! ```
//!
//! Decoding is strict: the header must match, the body must be consumed
//! exactly, every collection must be within its bound (checked before
//! allocation), every float must be finite, and the bytes must be the
//! canonical encoding of the decoded value (so a message has exactly one
//! valid encoding). Encoding validates first and refuses invalid messages.
//!
//! The JSON form is an object with `"schema"` and `"version"` keys followed
//! by the message fields, e.g.
//! `{"schema":"softmesh.ActuatorSample","version":3,"stamp":{...},...}`.

mod any;
mod bounds;
mod json;
mod kind;

use serde::de::DeserializeOwned;
use serde::Serialize;
use thiserror::Error;

use crate::error::SchemaError;
use crate::validate::{take_recorded, Validate};

pub use any::{decode_any, from_json_any, AnyMessage};
pub use bounds::max_encoded_len;
pub use json::{from_json, to_json};
pub use kind::MessageKind;

/// Version byte written by this crate and the only one it accepts.
///
/// 2: `JointPose.position_std_m` and `JointWrench`'s `*_std_*` fields
/// (the joint estimator's uncertainty).
/// 3: every fused message ends with `calibration`, the content hash of the
/// calibration it was computed with.
pub const SCHEMA_VERSION: u8 = 3;
/// Bytes before the postcard body: version and kind.
pub const HEADER_LEN: usize = 2;
/// Media type of the binary form (without parameters).
pub const POSTCARD_ENCODING: &str = "application/postcard";
/// Media type of the JSON form.
pub const JSON_ENCODING: &str = "application/json";

/// A message type that can be sent on the wire.
///
/// Besides serde and [`Validate`], every wire message is plain data that
/// can be cloned, compared and printed.
pub trait WireMessage:
    Serialize + DeserializeOwned + Validate + Clone + PartialEq + std::fmt::Debug
{
    /// Kind code written in byte 1.
    const KIND: MessageKind;
    /// Schema name, e.g. `"softmesh.ActuatorSample"`.
    const SCHEMA_NAME: &'static str;
}

/// Everything that can go wrong going on or off the wire.
#[derive(Debug, Error)]
pub enum CodecError {
    /// The input has no bytes at all.
    #[error("empty input: expected a {HEADER_LEN}-byte header and a body")]
    Empty,
    /// The input is shorter than the header.
    #[error("input is {len} byte(s), shorter than the {HEADER_LEN}-byte header")]
    ShortHeader {
        /// Input length.
        len: usize,
    },
    /// The version byte (or JSON `version`) is not [`SCHEMA_VERSION`].
    #[error("unsupported schema version {found}; this decoder supports version {supported}")]
    UnsupportedVersion {
        /// Version found in the input.
        found: u64,
        /// The version this crate speaks.
        supported: u8,
    },
    /// The kind byte is not a known [`MessageKind`] code.
    #[error("unknown message kind code {code}")]
    UnknownKind {
        /// The kind byte.
        code: u8,
    },
    /// The input holds a different message kind than the one requested.
    #[error("expected a {expected:?} message, found {found:?}")]
    KindMismatch {
        /// Requested kind.
        expected: MessageKind,
        /// Kind found in the header.
        found: MessageKind,
    },
    /// The postcard body is malformed (truncated, bad varint, bad bool,
    /// bad enum tag, invalid UTF-8, ...).
    #[error("malformed postcard body: {0}")]
    Postcard(#[source] postcard::Error),
    /// Bytes remain after the body.
    #[error("{count} trailing byte(s) after the message body")]
    TrailingBytes {
        /// Number of unread bytes.
        count: usize,
    },
    /// The body decodes, but is not the canonical encoding of the value it
    /// decodes to (for example an over-long varint).
    #[error("body is not in canonical postcard form")]
    NonCanonical,
    /// The message breaks a schema rule (non-finite float, over-long
    /// collection, bad source id, unknown status bits, ...).
    #[error("invalid message: {0}")]
    Invalid(#[from] SchemaError),
    /// The JSON text is malformed or does not match the message type.
    #[error("JSON error: {0}")]
    Json(#[source] serde_json::Error),
    /// The JSON value is not an object.
    #[error("JSON message must be an object")]
    JsonNotObject,
    /// A JSON envelope key (`schema` or `version`) is missing.
    #[error("JSON message has no `{field}` key")]
    MissingEnvelopeField {
        /// The missing key.
        field: &'static str,
    },
    /// A JSON envelope key has the wrong type.
    #[error("JSON key `{field}` has an invalid value {found}")]
    InvalidEnvelopeField {
        /// The key.
        field: &'static str,
        /// The value found, as JSON.
        found: String,
    },
    /// The JSON `schema` names another (or an unknown) message type.
    #[error("JSON schema is {found:?}, expected {expected:?}")]
    SchemaMismatch {
        /// The schema requested (or `"any softmesh schema"`).
        expected: &'static str,
        /// The schema found.
        found: String,
    },
}

/// Media type tag for transports, e.g.
/// `application/postcard; schema=softmesh.ActuatorSample; version=2`.
pub fn encoding_name<M: WireMessage>() -> String {
    encoding_name_of(M::KIND)
}

/// [`encoding_name`] for a kind known only at run time.
pub fn encoding_name_of(kind: MessageKind) -> String {
    format!(
        "{POSTCARD_ENCODING}; schema={}; version={SCHEMA_VERSION}",
        kind.schema_name()
    )
}

/// The kind an [`encoding_name`] tag names (`None` for any other tag,
/// the JSON form's included).
pub fn kind_of_encoding(encoding: &str) -> Option<MessageKind> {
    let mut parts = encoding.split(';').map(str::trim);
    if parts.next() != Some(POSTCARD_ENCODING) {
        return None;
    }
    parts
        .find_map(|p| p.strip_prefix("schema="))
        .and_then(MessageKind::from_schema_name)
}

/// Like [`encoding_name`] for the JSON form.
pub fn json_encoding_name<M: WireMessage>() -> String {
    json_encoding_name_of(M::KIND)
}

/// [`json_encoding_name`] for a kind known only at run time.
pub fn json_encoding_name_of(kind: MessageKind) -> String {
    format!(
        "{JSON_ENCODING}; schema={}; version={SCHEMA_VERSION}",
        kind.schema_name()
    )
}

/// Validates `msg` and encodes header + postcard body.
pub fn encode<M: WireMessage>(msg: &M) -> Result<Vec<u8>, CodecError> {
    let mut out = Vec::with_capacity(64);
    encode_into(msg, &mut out)?;
    Ok(out)
}

/// Like [`encode`], appending to `out` (which is left unchanged on error).
pub fn encode_into<M: WireMessage>(msg: &M, out: &mut Vec<u8>) -> Result<(), CodecError> {
    msg.validate()?;
    let start = out.len();
    out.push(SCHEMA_VERSION);
    out.push(M::KIND.code());
    let buf = std::mem::take(out);
    match postcard::to_extend(msg, buf) {
        Ok(buf) => {
            *out = buf;
            Ok(())
        }
        Err(e) => Err(CodecError::Postcard(e)).inspect_err(|_| out.truncate(start)),
    }
}

/// Reads and checks the header, returning the message kind.
pub fn peek_kind(bytes: &[u8]) -> Result<MessageKind, CodecError> {
    match bytes {
        [] => Err(CodecError::Empty),
        [version, ..] if *version != SCHEMA_VERSION => Err(CodecError::UnsupportedVersion {
            found: (*version).into(),
            supported: SCHEMA_VERSION,
        }),
        [_] => Err(CodecError::ShortHeader { len: 1 }),
        [_, code, ..] => {
            MessageKind::from_code(*code).ok_or(CodecError::UnknownKind { code: *code })
        }
    }
}

/// Strictly decodes one `M` (see the module docs for what is rejected).
pub fn decode<M: WireMessage>(bytes: &[u8]) -> Result<M, CodecError> {
    let found = peek_kind(bytes)?;
    if found != M::KIND {
        return Err(CodecError::KindMismatch {
            expected: M::KIND,
            found,
        });
    }
    decode_body(&bytes[HEADER_LEN..])
}

/// Decodes a body whose header has already been checked.
fn decode_body<M: WireMessage>(body: &[u8]) -> Result<M, CodecError> {
    let _ = take_recorded();
    let (msg, rest) =
        postcard::take_from_bytes::<M>(body).map_err(|e| match (e, take_recorded()) {
            (postcard::Error::SerdeDeCustom, Some(schema)) => CodecError::Invalid(schema),
            (e, _) => CodecError::Postcard(e),
        })?;
    if !rest.is_empty() {
        return Err(CodecError::TrailingBytes { count: rest.len() });
    }
    msg.validate()?;
    match postcard::serialize_with_flavor(&msg, canonical::Compare::new(body)) {
        Ok(true) => Ok(msg),
        Ok(false) | Err(_) => Err(CodecError::NonCanonical),
    }
}

mod canonical {
    //! A postcard flavor that, instead of writing, compares the encoding
    //! byte by byte with the input it came from.

    use postcard::ser_flavors::Flavor;

    pub(super) struct Compare<'a> {
        expected: &'a [u8],
        pos: usize,
    }

    impl<'a> Compare<'a> {
        pub(super) fn new(expected: &'a [u8]) -> Self {
            Self { expected, pos: 0 }
        }
    }

    impl Flavor for Compare<'_> {
        /// `true` when the encoding equals the expected bytes exactly.
        type Output = bool;

        fn try_push(&mut self, byte: u8) -> postcard::Result<()> {
            if self.expected.get(self.pos) == Some(&byte) {
                self.pos += 1;
                Ok(())
            } else {
                Err(postcard::Error::SerializeBufferFull)
            }
        }

        fn finalize(self) -> postcard::Result<bool> {
            Ok(self.pos == self.expected.len())
        }
    }
}

#[cfg(test)]
mod tests;
