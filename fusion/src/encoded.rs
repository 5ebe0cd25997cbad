//! Fused messages handed to the transports together, each encoded once:
//! [`crate::node::FusionNode::drain_encoded`] writes every output of a bus
//! cycle (of everything ingested since the last drain) back to back into one
//! reusable buffer, with its key and device, and every transport publishes
//! those same bytes.

use std::sync::Arc;

use softmesh_schema::codec::{CodecError, MessageKind};
use softmesh_schema::KeyExpr;

use crate::output::FusedMessage;

/// One encoded fused message of a batch.
#[derive(Debug, Clone, PartialEq)]
pub struct EncodedEntry {
    /// The key it is published on (shared with the node's key table).
    pub key: Arc<KeyExpr>,
    /// The device it belongs to.
    pub device: Arc<str>,
    /// Its wire kind (its encoding tag and iceoryx2 slot size follow it).
    pub kind: MessageKind,
    start: usize,
    end: usize,
}

/// Encoded fused messages, in the order they were fused. Reused from one
/// drain to the next: once its buffers have grown to a cycle's size,
/// filling it allocates nothing.
#[derive(Debug, Default)]
pub struct EncodedBatch {
    bytes: Vec<u8>,
    entries: Vec<EncodedEntry>,
}

impl EncodedBatch {
    /// An empty batch.
    pub fn new() -> Self {
        Self::default()
    }

    /// Messages in the batch.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether the batch holds no message.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Empties the batch, keeping its room.
    pub fn clear(&mut self) {
        self.bytes.clear();
        self.entries.clear();
    }

    /// Each message with its encoded bytes (the schema codec's, as
    /// published), in order.
    pub fn iter(&self) -> impl Iterator<Item = (&EncodedEntry, &[u8])> {
        self.entries
            .iter()
            .map(|e| (e, &self.bytes[e.start..e.end]))
    }

    /// Appends `message`, encoded; on error (a message the codec refuses)
    /// nothing is appended.
    pub(crate) fn push(
        &mut self,
        key: &Arc<KeyExpr>,
        device: &Arc<str>,
        message: &FusedMessage,
    ) -> Result<(), CodecError> {
        let start = self.bytes.len();
        message.encode_into(&mut self.bytes)?;
        self.entries.push(EncodedEntry {
            key: Arc::clone(key),
            device: Arc::clone(device),
            kind: message.wire_kind(),
            start,
            end: self.bytes.len(),
        });
        Ok(())
    }
}
