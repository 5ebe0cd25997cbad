//! Zero-config fusion as a pure plan: from the devices the site's agents
//! describe ([`DeviceDescription`]) and the configured devices, the device
//! set an engine fuses ([`DeviceSet`]). No I/O: the fusion process watches
//! the announcements and puts the plan in force
//! ([`crate::FusionEngine::set_devices`]).
//!
//! Rules:
//! - a configured device is fused as configured; a described device of
//!   the same name is ignored (the configuration wins);
//! - with a configured device list, described devices beyond it are
//!   ignored unless [`Extras::Add`]; with none, every described device is
//!   fused;
//! - a described joint is fused with its sensors as its actuators, in
//!   order; a gripper with its two sensors as fingers a and b. One the
//!   calibration cannot fuse (another actuator count, another number of
//!   finger segments) is refused and named ([`Refusal`]);
//! - a chain is a described joint with no parent followed by its
//!   descendants, base to tip: each joint's one child (the one whose
//!   `parent` names it). It is named by its base joint's `chain`, else
//!   `<base>-chain`, and computed with its joints' announced plate
//!   offsets. A joint with two or more children ends its chain there (the
//!   branch is refused, named). A chain needs at least two joints; a joint
//!   whose parent is not described (yet) is fused alone, in no chain;
//! - the names of every device (joints, grippers, their fingers' outputs
//!   `<gripper>.<finger>`, chains) are unique: a described device whose
//!   name is taken is refused.

use std::collections::{BTreeMap, BTreeSet};

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use softmesh_schema::{keys, DescribedKind, DeviceDescription};

use crate::engine::DeviceSet;
use crate::engine_config::{finger_device, ChainDevice, GripperDevice, JointDevice};
use crate::model::{ChainGeometry, ModelCalibration};

/// What to do with described devices beyond a configured device list.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Extras {
    /// Fuse only the configured devices (default).
    #[default]
    Ignore,
    /// Fuse the configured devices and every other described one.
    Add,
}

/// A described device (or chain) that is not fused, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Refusal {
    pub device: String,
    pub reason: String,
}

/// What the plan fuses and what it refuses.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DiscoveryPlan {
    pub devices: DeviceSet,
    pub refused: Vec<Refusal>,
}

/// Most joints of one chain (a [`softmesh_schema::ChainPose`]'s).
pub const MAX_CHAIN_JOINTS: usize = softmesh_schema::ChainPose::MAX_JOINTS;

/// Suffix of a chain's default name, after its base joint's.
pub const CHAIN_SUFFIX: &str = "-chain";

/// The device set for `configured` devices and the `described` ones (any
/// order; one per device name, the last of a name winning). See the
/// module documentation for the rules.
pub fn plan_devices(
    configured: &DeviceSet,
    described: &[DeviceDescription],
    extras: Extras,
    calibration: &ModelCalibration,
) -> DiscoveryPlan {
    let mut plan = DiscoveryPlan {
        devices: configured.clone(),
        refused: Vec::new(),
    };
    let has_config = !configured.names().is_empty();
    if has_config && extras == Extras::Ignore {
        return plan;
    }
    let mut taken = output_names(configured);
    let by_name: BTreeMap<&str, &DeviceDescription> =
        described.iter().map(|d| (d.device.as_str(), d)).collect();
    let mut joints: BTreeMap<&str, &DeviceDescription> = BTreeMap::new();
    for (name, description) in &by_name {
        if configured.names().contains(name) {
            continue;
        }
        match fusable(description, calibration) {
            Err(reason) => plan.refused.push(refusal(name, reason)),
            Ok(()) => match description.kind {
                DescribedKind::Joint => {
                    if claim(&mut taken, &mut plan.refused, [name.to_string()]) {
                        plan.devices.joints.push(JointDevice {
                            device: (*name).to_owned(),
                            actuators: description.sensors.clone(),
                        });
                        joints.insert(name, description);
                    }
                }
                DescribedKind::Gripper => {
                    if let Some(gripper) = gripper_of(description, &mut plan.refused) {
                        let outputs = [
                            gripper.device.clone(),
                            gripper.finger_device(0),
                            gripper.finger_device(1),
                        ];
                        if claim(&mut taken, &mut plan.refused, outputs) {
                            plan.devices.grippers.push(gripper);
                        }
                    }
                }
            },
        }
    }
    for chain in chains_of(&joints, &mut plan.refused) {
        if claim(&mut taken, &mut plan.refused, [chain.device.clone()]) {
            plan.devices.chains.push(chain);
        }
    }
    plan
}

fn refusal(device: &str, reason: String) -> Refusal {
    Refusal {
        device: device.to_owned(),
        reason,
    }
}

/// Every output device name of a device set.
fn output_names(devices: &DeviceSet) -> BTreeSet<String> {
    let mut names: BTreeSet<String> = devices.names().into_iter().map(str::to_owned).collect();
    for gripper in &devices.grippers {
        names.insert(gripper.finger_device(0));
        names.insert(gripper.finger_device(1));
    }
    names
}

/// Takes every name of `outputs` (all or none); a name already taken
/// refuses the first of them.
fn claim<const N: usize>(
    taken: &mut BTreeSet<String>,
    refused: &mut Vec<Refusal>,
    outputs: [String; N],
) -> bool {
    if let Some(clash) = outputs.iter().find(|n| taken.contains(*n)) {
        refused.push(refusal(
            &outputs[0],
            format!("the output name {clash:?} is already another device's"),
        ));
        return false;
    }
    taken.extend(outputs);
    true
}

/// Whether the calibration can fuse the device as described.
fn fusable(description: &DeviceDescription, calibration: &ModelCalibration) -> Result<(), String> {
    match (&description.kind, &description.gripper) {
        (DescribedKind::Joint, _) => {
            let expected = calibration.joint.actuators;
            let got = description.sensors.len();
            if got != expected {
                return Err(format!(
                    "{got} actuators described, the calibration's joints have {expected}"
                ));
            }
        }
        (DescribedKind::Gripper, Some(geometry)) => {
            let expected = calibration.finger.segment_count();
            let got = usize::from(geometry.finger_segments);
            if got != expected {
                return Err(format!(
                    "{got} finger segments described, the calibration's fingers have {expected}"
                ));
            }
        }
        (DescribedKind::Gripper, None) => return Err("a gripper without its geometry".into()),
    }
    Ok(())
}

fn gripper_of(
    description: &DeviceDescription,
    refused: &mut Vec<Refusal>,
) -> Option<GripperDevice> {
    let [a, b] = description.sensors.as_slice() else {
        refused.push(refusal(
            &description.device,
            "a gripper needs two fingers".into(),
        ));
        return None;
    };
    for finger in [a, b] {
        let name = finger_device(&description.device, finger);
        if keys::validate_segment("device", &name).is_err() {
            refused.push(refusal(
                &description.device,
                format!("finger output name {name:?} is not a valid key segment"),
            ));
            return None;
        }
    }
    Some(GripperDevice {
        device: description.device.clone(),
        fingers: [a.clone(), b.clone()],
    })
}

/// The chains the described joints form (see the module documentation).
fn chains_of(
    joints: &BTreeMap<&str, &DeviceDescription>,
    refused: &mut Vec<Refusal>,
) -> Vec<ChainDevice> {
    let mut children: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    for (name, description) in joints {
        if let Some(parent) = description.parent() {
            children.entry(parent).or_default().push(name);
        }
    }
    let mut chains = Vec::new();
    for (base, description) in joints.iter().filter(|(_, d)| d.parent().is_none()) {
        let mut members = vec![*base];
        let mut at = *base;
        while let Some(next) = children.get(at) {
            if next.len() > 1 {
                refused.push(refusal(
                    at,
                    format!(
                        "joints {} all stand on {at}: the chain of {base} ends at {at}",
                        next.join(", ")
                    ),
                ));
                break;
            }
            if members.len() == MAX_CHAIN_JOINTS {
                refused.push(refusal(
                    next[0],
                    format!(
                        "the chain of {base} has {MAX_CHAIN_JOINTS} joints, the most a chain holds"
                    ),
                ));
                break;
            }
            // Each joint has one parent and a base none: the walk down
            // from a base never comes back, so this ends.
            at = next[0];
            members.push(at);
        }
        if members.len() < 2 {
            continue;
        }
        let name = description
            .joint
            .as_ref()
            .and_then(|j| j.chain.clone())
            .unwrap_or_else(|| format!("{base}{CHAIN_SUFFIX}"));
        if keys::validate_segment("device", &name).is_err() {
            refused.push(refusal(
                base,
                format!("chain name {name:?} is not a valid key segment"),
            ));
            continue;
        }
        let plate_offsets = members
            .iter()
            .map(|m| {
                let plate = joints[m].joint.as_ref().map_or(0.0, |j| j.plate_offset_m);
                Isometry3::from_parts(
                    Translation3::new(0.0, 0.0, plate),
                    UnitQuaternion::identity(),
                )
            })
            .collect();
        chains.push(ChainDevice {
            device: name,
            joints: members.iter().map(|m| (*m).to_owned()).collect(),
            geometry: Some(ChainGeometry { plate_offsets }),
        });
    }
    chains
}

#[cfg(test)]
#[path = "discovery_tests.rs"]
mod tests;
