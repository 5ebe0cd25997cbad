//! The sans-I/O core of `softmesh refuse`: a recording's raw samples
//! through a [`FusionNode`], in receive-time order, with time taken from
//! the recorded receive times alone, so that the same recording and
//! configuration always give the same fused messages.

use std::collections::{BTreeMap, BTreeSet};

use softmesh_fusion::engine_config::{EngineConfig, RawGripperDevice, RawJointDevice};
use softmesh_fusion::node::{Arrival, FusionNode, Via};
use softmesh_schema::keys::ParsedKey;
use softmesh_schema::{AnyMessage, KeyExpr, Mesh};

use crate::record::RecordedMessage;

/// One message of the re-fused recording.
#[derive(Debug, Clone, PartialEq)]
pub struct RefusedMessage {
    pub topic: String,
    /// The receive time it is written with [ns since the Unix epoch]: a
    /// copied message keeps its own, a fused one takes that of the sample
    /// that completed it.
    pub log_time_ns: u64,
    pub message: AnyMessage,
}

/// What a re-fusion did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RefuseStats {
    /// Raw payloads handed to the fusion node.
    pub raw: u64,
    /// Raw payloads the node refused (undecodable, wrong kind on a key).
    pub refused: u64,
    /// Fused messages of the recording left out (replaced by the new ones).
    pub replaced: u64,
    /// Fused messages the node made.
    pub fused: u64,
    /// Messages copied as they were (truth, health, ...).
    pub copied: u64,
}

/// What a key carries, for re-fusion.
enum Role {
    /// Raw samples: fed to the node and copied.
    Raw,
    /// Fused output of the recorded fusion process: left out.
    Fused,
    /// Anything else (truth, health): copied.
    Other,
}

fn role(topic: &str) -> Role {
    match KeyExpr::parse(topic) {
        Ok(ParsedKey::Raw { .. } | ParsedKey::RawCycle { .. } | ParsedKey::BusCycle { .. }) => {
            Role::Raw
        }
        Ok(ParsedKey::Fused { .. }) => Role::Fused,
        _ => Role::Other,
    }
}

/// Runs `messages` (a recording, any order) through `node` in receive-time
/// order (file order among equal times): before each raw payload the node
/// is given its receive time as "now" (the staleness sweep), then the
/// payload with that receive time, and every fused message it hands out is
/// written at that time. The recording's own fused messages are left out;
/// every other message is copied.
pub fn refuse(
    node: &mut FusionNode,
    messages: &[RecordedMessage],
) -> (Vec<RefusedMessage>, RefuseStats) {
    let mut ordered: Vec<&RecordedMessage> = messages.iter().collect();
    // A stable sort: equal receive times keep their file order.
    ordered.sort_by_key(|m| m.log_time_ns);
    let mut stats = RefuseStats::default();
    let mut out = Vec::with_capacity(ordered.len());
    for recorded in ordered {
        let role = role(&recorded.topic);
        match role {
            Role::Fused => {
                stats.replaced += 1;
                continue;
            }
            Role::Other => stats.copied += 1,
            Role::Raw => {}
        }
        out.push(RefusedMessage {
            topic: recorded.topic.clone(),
            log_time_ns: recorded.log_time_ns,
            message: recorded.message.clone(),
        });
        if matches!(role, Role::Raw) {
            stats.raw += 1;
            if !feed(node, recorded) {
                stats.refused += 1;
            }
            while let Some(transmit) = node.poll_transmit() {
                stats.fused += 1;
                out.push(RefusedMessage {
                    topic: transmit.key.into_string(),
                    log_time_ns: recorded.log_time_ns,
                    message: transmit.message.into(),
                });
            }
        }
    }
    (out, stats)
}

/// Hands one raw message to the node the way the fusion process does:
/// its time first, then its bytes. `false` when the node refused it.
fn feed(node: &mut FusionNode, recorded: &RecordedMessage) -> bool {
    let Ok(payload) = recorded.message.encode() else {
        return false;
    };
    node.handle_timeout(recorded.log_time_ns);
    node.handle_payload(Arrival {
        key: &recorded.topic,
        payload: &payload,
        received_ns: recorded.log_time_ns,
        via: Via::Zenoh,
    })
    .is_ok()
}

/// Why no device list could be read off a recording.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum InferError {
    #[error("the recording holds no raw samples (record the raw keys, or give --config)")]
    NoRawSamples,
    #[error("the recording's raw samples come from more than one mesh: {0} and {1}")]
    TwoMeshes(String, String),
}

/// The devices a recording's raw samples come from, as an engine
/// configuration: every device with actuator samples (alone, in cycles or
/// bus cycles) a joint with those sensors in name order (`a2` before
/// `a10`), every device with exactly two finger streams a gripper, on the
/// mesh of the raw keys. Chains cannot be read off raw samples: give them
/// in a `--config` file.
pub fn devices_of(messages: &[RecordedMessage]) -> Result<EngineConfig, InferError> {
    let mut mesh: Option<Mesh> = None;
    let mut joints: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut fingers: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for recorded in messages {
        let Ok(key) = KeyExpr::parse(&recorded.topic) else {
            continue;
        };
        let found = match (&key, &recorded.message) {
            (ParsedKey::Raw { device, sensor, .. }, AnyMessage::ActuatorSample(_)) => {
                joints
                    .entry(device.clone())
                    .or_default()
                    .insert(sensor.clone());
                true
            }
            (ParsedKey::Raw { device, sensor, .. }, AnyMessage::ResistanceSample(_)) => {
                fingers
                    .entry(device.clone())
                    .or_default()
                    .insert(sensor.clone());
                true
            }
            (ParsedKey::RawCycle { device, .. }, AnyMessage::ActuatorCycle(cycle)) => {
                let sensors = joints.entry(device.clone()).or_default();
                sensors.extend(cycle.samples.iter().map(|e| e.sensor.clone()));
                true
            }
            (ParsedKey::BusCycle { .. }, AnyMessage::BusCycle(bus)) => {
                for entry in &bus.devices {
                    let sensors = joints.entry(entry.device.clone()).or_default();
                    sensors.extend(entry.cycle.samples.iter().map(|e| e.sensor.clone()));
                }
                true
            }
            _ => false,
        };
        if !found {
            continue;
        }
        match &mesh {
            None => mesh = Some(key.mesh().clone()),
            Some(seen) if seen != key.mesh() => {
                return Err(InferError::TwoMeshes(
                    seen.to_string(),
                    key.mesh().to_string(),
                ))
            }
            Some(_) => {}
        }
    }
    let mesh = mesh.ok_or(InferError::NoRawSamples)?;
    Ok(EngineConfig {
        site: Some(mesh.site().to_string()),
        domain: mesh.domain().map(ToString::to_string),
        joints: joints
            .into_iter()
            .map(|(device, sensors)| RawJointDevice {
                device,
                actuators: Some(in_name_order(sensors)),
            })
            .collect(),
        grippers: fingers
            .into_iter()
            .filter(|(_, sensors)| sensors.len() == 2)
            .map(|(device, sensors)| RawGripperDevice {
                device,
                fingers: Some(in_name_order(sensors)),
            })
            .collect(),
        ..EngineConfig::default()
    })
}

/// Sensor names in natural order: by their text with the digits at the
/// end read as a number (`a2` before `a10`).
fn in_name_order(names: BTreeSet<String>) -> Vec<String> {
    let mut names: Vec<String> = names.into_iter().collect();
    names.sort_by(|a, b| natural_key(a).cmp(&natural_key(b)));
    names
}

fn natural_key(name: &str) -> (&str, u128, &str) {
    let prefix = name.trim_end_matches(|c: char| c.is_ascii_digit());
    let digits = &name[prefix.len()..];
    (prefix, digits.parse().unwrap_or(0), digits)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sensor_names_are_ordered_by_their_trailing_number() {
        let names: BTreeSet<String> = ["a10", "a2", "a1", "b", "finger_a"]
            .map(String::from)
            .into();
        assert_eq!(
            in_name_order(names),
            ["a1", "a2", "a10", "b", "finger_a"].map(String::from)
        );
    }

    #[test]
    fn a_recording_without_raw_samples_names_no_devices() {
        assert_eq!(devices_of(&[]), Err(InferError::NoRawSamples));
    }
}
