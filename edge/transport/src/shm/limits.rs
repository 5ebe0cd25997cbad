//! How large each iceoryx2 service and publisher is.
//!
//! Memory follows what is sent. A publisher preallocates, in shared
//! memory, one slot per sample that can be in flight at once:
//! `max_subscribers × (subscriber_buffer + 1 borrowed) + 1 loaned`, each
//! slot as long as the largest message of the publisher's kind
//! ([`softmesh_schema::codec::max_encoded_len`]: an `ActuatorSample` is at
//! most 96 bytes). Slots are allocated once (no growth: iceoryx2 keeps a
//! per-slot reference count for each of up to 255 growth segments, which
//! is what made every publisher cost about 34 MB of private memory with
//! 16 × 1024-sample queues), so the private cost per publisher is 8 bytes
//! a slot and the shared memory touched is the slots actually written.
//!
//! The queue depth and port counts belong to the service, which the first
//! process to use a key creates: every process must ask for the same (or
//! less), so they are chosen from the key alone, never from the payload.

use softmesh_schema::codec::{self, max_encoded_len};
use softmesh_schema::{KeyExpr, ParsedKey};

/// Queue depth and port counts of one service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServiceLimits {
    /// Messages buffered per subscriber before the oldest is overwritten.
    pub subscriber_buffer: usize,
    /// Publishers at once (a restarted agent's new publisher and its dead
    /// predecessor's, until that is cleaned up, count twice).
    pub max_publishers: usize,
    /// Subscribers at once (fusion processes, benches, tests).
    pub max_subscribers: usize,
}

/// Sizing of every softmesh service; all processes on a host must agree.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ShmLimits {
    /// Per-sensor samples, device cycles, fused outputs: every key but a
    /// bus cycle's. 128 messages per subscriber: 1.28 s of a 100 Hz
    /// stream that a stalled subscriber can catch up on, or a burst of 100
    /// sent before the subscriber runs.
    pub streams: ServiceLimits,
    /// `softmesh/<site>/bus/<node>`: one message per bus period, each
    /// slot as long as the largest `BusCycle` (640 KiB), so fewer of them.
    pub bus_cycles: ServiceLimits,
    /// Slot length of a publisher whose encoding names no softmesh message
    /// kind (benches, tests); known kinds take their largest encoding.
    pub max_payload: usize,
}

impl Default for ShmLimits {
    fn default() -> Self {
        Self {
            streams: ServiceLimits {
                subscriber_buffer: 128,
                max_publishers: 4,
                max_subscribers: 8,
            },
            bus_cycles: ServiceLimits {
                subscriber_buffer: 16,
                max_publishers: 2,
                max_subscribers: 4,
            },
            max_payload: 16 * 1024,
        }
    }
}

/// Samples a subscriber holds at once (it copies each out and drops it).
pub(crate) const BORROWED_PER_SUBSCRIBER: usize = 1;
/// Samples a publisher loans at once (one `publish` at a time).
pub(crate) const LOANED_PER_PUBLISHER: usize = 1;

impl ShmLimits {
    /// The service limits of `key`.
    pub fn for_key(&self, key: &KeyExpr) -> ServiceLimits {
        match KeyExpr::parse(key.as_str()) {
            Ok(ParsedKey::BusCycle { .. }) => self.bus_cycles,
            _ => self.streams,
        }
    }

    /// The slot length of a publisher of `encoding` (a codec encoding name).
    pub fn slot_len(&self, encoding: &str) -> usize {
        codec::kind_of_encoding(encoding).map_or(self.max_payload, max_encoded_len)
    }

    /// Shared memory one publisher of `encoding` on `key` preallocates, in
    /// bytes (slots only; iceoryx2 adds a small header to each).
    pub fn publisher_bytes(&self, key: &KeyExpr, encoding: &str) -> usize {
        let service = self.for_key(key);
        let slots = service.max_subscribers * (service.subscriber_buffer + BORROWED_PER_SUBSCRIBER)
            + LOANED_PER_PUBLISHER;
        slots * self.slot_len(encoding)
    }
}

#[cfg(test)]
mod tests {
    use softmesh_schema::codec::{encoding_name_of, MessageKind};
    use softmesh_schema::keys;

    use super::*;

    #[test]
    fn bus_cycle_keys_take_the_bus_limits_and_every_other_key_the_stream_limits() {
        let limits = ShmLimits::default();
        let bus = keys::bus_cycle("lab", "edge-1").unwrap();
        let raw = keys::raw("lab", "j1", "a1").unwrap();
        let cycle = keys::raw_cycle("lab", "j1").unwrap();
        let fused = keys::fused("lab", "j1", softmesh_schema::FusedKind::Pose).unwrap();
        assert_eq!(limits.for_key(&bus), limits.bus_cycles);
        for key in [raw, cycle, fused] {
            assert_eq!(limits.for_key(&key), limits.streams, "{}", key.as_str());
        }
    }

    #[test]
    fn slots_are_as_long_as_the_kinds_largest_message() {
        let limits = ShmLimits::default();
        for kind in MessageKind::ALL {
            assert_eq!(
                limits.slot_len(&encoding_name_of(kind)),
                max_encoded_len(kind)
            );
        }
        assert_eq!(limits.slot_len("bench"), limits.max_payload);
    }

    #[test]
    fn a_per_sensor_publisher_preallocates_tens_of_kilobytes_not_megabytes() {
        let limits = ShmLimits::default();
        let key = keys::raw("lab", "j1", "a1").unwrap();
        let bytes = limits.publisher_bytes(&key, &encoding_name_of(MessageKind::ActuatorSample));
        // 8 subscribers × 129 slots + 1, 96 bytes each: 99 KB.
        assert_eq!(bytes, (8 * 129 + 1) * 96);
    }
}
