//! Handing a [`FusionEngine`]'s outputs to a fusion node without an
//! allocation per output: queued with their device by index, their
//! vectors given back once published.

use std::collections::VecDeque;

use super::{FusionEngine, Now};
use crate::emitter::Queued;
use crate::output::FusedMessage;

impl FusionEngine {
    /// [`FusionEngine::take_outputs`] without naming each output's device
    /// (see [`FusionEngine::output_device`]): no allocation once `out`
    /// has room.
    pub(crate) fn take_queued(&mut self, out: &mut VecDeque<Queued>) {
        self.outputs += self.emitter.move_queued(out) as u64;
    }

    /// [`FusionEngine::poll_received`] into a queue, as
    /// [`FusionEngine::take_queued`].
    pub(crate) fn poll_received_queued(&mut self, now_ns: u64, out: &mut VecDeque<Queued>) {
        self.age_devices(Now::Host(now_ns));
        self.take_queued(out);
    }

    /// The device of a queued output.
    pub(crate) fn output_device(&self, index: usize) -> &str {
        self.emitter.device_name(index)
    }

    /// Gives back a message handed out: its vectors serve the next ones.
    pub(crate) fn recycle(&mut self, message: FusedMessage) {
        self.emitter.recycled.recycle(message);
    }
}
