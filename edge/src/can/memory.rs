//! A [`Source`] over CAN frames handed in through a channel (tests, the
//! simulator).

use tokio::sync::mpsc;

use softmesh_codec::can::decoder::CanDecoder;
use softmesh_codec::can::protocol::CanFrame;
use softmesh_codec::source::{Source, SourceError, SourceEvent, SourceInfo};

/// Decodes frames received on a `tokio::sync::mpsc` channel; ends once
/// every sender is dropped and the channel is drained.
#[derive(Debug)]
pub struct MemoryFrameSource {
    name: String,
    frames: mpsc::Receiver<CanFrame>,
    decoder: CanDecoder,
}

impl MemoryFrameSource {
    /// A source reading `frames`.
    pub fn new(
        name: impl Into<String>,
        frames: mpsc::Receiver<CanFrame>,
        decoder: CanDecoder,
    ) -> Self {
        Self {
            name: name.into(),
            frames,
            decoder,
        }
    }

    /// A sender and the source reading from it (channel of `capacity`).
    pub fn channel(
        name: impl Into<String>,
        capacity: usize,
        decoder: CanDecoder,
    ) -> (mpsc::Sender<CanFrame>, Self) {
        let (tx, rx) = mpsc::channel(capacity.max(1));
        (tx, Self::new(name, rx, decoder))
    }

    /// A source that yields exactly `frames`, then ends.
    pub fn from_frames(
        name: impl Into<String>,
        frames: Vec<CanFrame>,
        decoder: CanDecoder,
    ) -> Self {
        let (tx, source) = Self::channel(name, frames.len(), decoder);
        for frame in frames {
            tx.try_send(frame)
                .expect("the channel has room for every frame");
        }
        source
    }

    /// The decoder (bus state, mapping).
    pub fn decoder(&self) -> &CanDecoder {
        &self.decoder
    }
}

impl Source for MemoryFrameSource {
    fn info(&self) -> SourceInfo {
        SourceInfo {
            name: self.name.clone(),
            actuator_streams: self.decoder.streams(),
            finger_streams: Vec::new(),
        }
    }

    async fn next_events(&mut self, out: &mut Vec<SourceEvent>) -> Result<bool, SourceError> {
        let start_len = out.len();
        while out.len() == start_len {
            let Some(frame) = self.frames.recv().await else {
                return Ok(false);
            };
            self.decoder.decode(&frame, None, out);
        }
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use softmesh_codec::can::mapping::CanMapping;
    use softmesh_codec::can::protocol::{encode_board_frame, BoardFrame};

    fn board_frame(seq: u8) -> CanFrame {
        encode_board_frame(&BoardFrame {
            node: 1,
            pressure_kpa: 1.0,
            range_mm: 2.0,
            seq,
            status: 0,
        })
    }

    #[tokio::test]
    async fn memory_source_yields_every_frame_then_ends_when_the_sender_drops() {
        let decoder = CanDecoder::new("sim", CanMapping::joint("j1", &[1]).unwrap());
        let (tx, mut source) = MemoryFrameSource::channel("sim", 4, decoder);
        let producer = tokio::spawn(async move {
            for seq in 0..10 {
                tx.send(board_frame(seq)).await.unwrap();
            }
        });
        let mut out = Vec::new();
        while source.next_events(&mut out).await.unwrap() {}
        producer.await.unwrap();
        let seqs: Vec<u64> = out
            .iter()
            .map(|e| match e {
                SourceEvent::Actuator { sample, .. } => sample.stamp.sequence,
                other => panic!("{other:?}"),
            })
            .collect();
        assert_eq!(seqs, (0..10).collect::<Vec<_>>());
        assert_eq!(
            source.info().actuator_streams,
            vec![("j1".into(), "a1".into())]
        );
    }

    #[tokio::test]
    async fn from_frames_ends_after_the_last_frame() {
        let decoder = CanDecoder::new("t", CanMapping::joint("j1", &[1]).unwrap());
        let mut source = MemoryFrameSource::from_frames("t", vec![board_frame(0)], decoder);
        let mut out = Vec::new();
        assert!(source.next_events(&mut out).await.unwrap());
        assert!(!source.next_events(&mut out).await.unwrap());
        assert_eq!(out.len(), 1);
    }
}
