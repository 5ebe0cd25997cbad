//! Adding and removing devices of a running [`FusionEngine`].
//!
//! [`FusionEngine::set_devices`] puts a new device set in force: every
//! device that stays as it was keeps all of its state (its joints' filters
//! and pending samples, its fingers' readings, its chains' pending poses,
//! its streams' sequences and counters, its ageing), so adding or removing
//! one device never disturbs the others; a new device starts afresh, a
//! removed one is forgotten (its history stays answerable for `?at=`).

use std::collections::{BTreeSet, HashMap};

use softmesh_schema::keys;

use super::{check_against_calibration, EngineError, FusionEngine};
use crate::aging::DeviceAging;
use crate::chain_channel::ChainChannel;
use crate::engine_config::{
    check_unique_devices, ChainDevice, EngineConfigError, GripperDevice, JointDevice, MAX_DEVICES,
};
use crate::gripper_channel::GripperChannel;
use crate::joint_channel::JointChannel;
use crate::stats::StreamState;

/// The devices an engine fuses: what [`FusionEngine::set_devices`] takes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DeviceSet {
    pub joints: Vec<JointDevice>,
    pub grippers: Vec<GripperDevice>,
    pub chains: Vec<ChainDevice>,
}

impl DeviceSet {
    /// Every device name of the set (joints, grippers, chains; not the
    /// fingers' output devices).
    pub fn names(&self) -> BTreeSet<&str> {
        self.joints
            .iter()
            .map(|j| j.device.as_str())
            .chain(self.grippers.iter().map(|g| g.device.as_str()))
            .chain(self.chains.iter().map(|c| c.device.as_str()))
            .collect()
    }
}

/// Every device, sensor and finger output name is a valid key segment.
fn check_names(
    joints: &[JointDevice],
    grippers: &[GripperDevice],
    chains: &[ChainDevice],
) -> Result<(), EngineConfigError> {
    for joint in joints {
        keys::validate_segment("device", &joint.device)?;
        for sensor in &joint.actuators {
            keys::validate_sensor(sensor)?;
        }
    }
    for gripper in grippers {
        keys::validate_segment("device", &gripper.device)?;
        for (side, sensor) in gripper.fingers.iter().enumerate() {
            keys::validate_sensor(sensor)?;
            keys::validate_segment("device", &gripper.finger_device(side))?;
        }
    }
    for chain in chains {
        keys::validate_segment("device", &chain.device)?;
    }
    Ok(())
}

/// What the engine holds of each device, by name, while it rebuilds its
/// indices.
#[derive(Default)]
pub(super) struct Retained {
    joints: HashMap<String, JointChannel>,
    grippers: HashMap<String, GripperChannel>,
    chains: HashMap<String, ChainChannel>,
    pub(super) streams: HashMap<(String, String), StreamState>,
    pub(super) agings: HashMap<String, DeviceAging>,
}

impl FusionEngine {
    /// The devices in force.
    pub fn devices(&self) -> DeviceSet {
        DeviceSet {
            joints: self.config.joints.clone(),
            grippers: self.config.grippers.clone(),
            chains: self.config.chains.clone(),
        }
    }

    /// Puts `devices` in force, keeping the state of every device that is
    /// unchanged (see the module documentation). Refused, changing nothing,
    /// if the set breaks a configuration rule (duplicate names, an actuator
    /// count other than the calibration's, a chain of an unknown joint or
    /// of a length its geometry does not give).
    pub fn set_devices(&mut self, devices: DeviceSet) -> Result<(), EngineError> {
        let DeviceSet {
            joints,
            grippers,
            chains,
        } = devices;
        for (what, got) in [
            ("joints", joints.len()),
            ("grippers", grippers.len()),
            ("chains", chains.len()),
        ] {
            if got > MAX_DEVICES {
                return Err(EngineConfigError::TooMany {
                    what,
                    max: MAX_DEVICES,
                    got,
                }
                .into());
            }
        }
        check_names(&joints, &grippers, &chains)?;
        check_unique_devices(&joints, &grippers, &chains)?;
        let mut config = self.config.clone();
        config.joints = joints;
        config.grippers = grippers;
        config.chains = chains;
        check_against_calibration(&config, &self.calibration)?;
        let mut retained = self.take_devices();
        let new_grippers = config
            .grippers
            .iter()
            .map(|g| match retained.grippers.remove(&g.device) {
                Some(channel) if channel.device == *g => Ok(channel),
                _ => GripperChannel::new(g.clone(), &config, &self.calibration),
            })
            .collect::<Result<Vec<_>, _>>();
        let new_grippers = match new_grippers {
            Ok(grippers) => grippers,
            Err(e) => {
                // A finger model the calibration cannot build: the old set
                // stays in force.
                self.restore(retained);
                return Err(e.into());
            }
        };
        self.joints = config
            .joints
            .iter()
            .map(|j| match retained.joints.remove(&j.device) {
                Some(channel) if channel.device == *j => channel,
                _ => JointChannel::new(j.clone(), &config, &self.calibration),
            })
            .collect();
        self.grippers = new_grippers;
        self.config = config;
        self.build_routes_from(&mut retained.streams)?;
        self.build_chains_from(&mut retained.chains);
        self.build_agings_from(&mut retained.agings);
        let names: BTreeSet<String> = self.agings.iter().map(|a| a.device.clone()).collect();
        self.stale_devices.retain(|d| names.contains(&d.device));
        Ok(())
    }

    /// Adds one joint (see [`FusionEngine::set_devices`]).
    pub fn add_joint(&mut self, joint: JointDevice) -> Result<(), EngineError> {
        let mut devices = self.devices();
        devices.joints.push(joint);
        self.set_devices(devices)
    }

    /// Adds one gripper (see [`FusionEngine::set_devices`]).
    pub fn add_gripper(&mut self, gripper: GripperDevice) -> Result<(), EngineError> {
        let mut devices = self.devices();
        devices.grippers.push(gripper);
        self.set_devices(devices)
    }

    /// Adds one chain of joints already fused (see
    /// [`FusionEngine::set_devices`]).
    pub fn add_chain(&mut self, chain: ChainDevice) -> Result<(), EngineError> {
        let mut devices = self.devices();
        devices.chains.push(chain);
        self.set_devices(devices)
    }

    /// Removes the joint, gripper or chain named `device`, and every chain
    /// a removed joint was part of; whether there was one.
    pub fn remove_device(&mut self, device: &str) -> bool {
        let mut devices = self.devices();
        let before = devices.names().len();
        devices.joints.retain(|j| j.device != device);
        devices.grippers.retain(|g| g.device != device);
        devices
            .chains
            .retain(|c| c.device != device && !c.joints.iter().any(|j| j == device));
        if devices.names().len() == before {
            return false;
        }
        self.set_devices(devices)
            .expect("a subset of a valid device set is valid");
        true
    }

    /// Moves every device's state out, by name, leaving the engine empty.
    fn take_devices(&mut self) -> Retained {
        let mut retained = Retained::default();
        for channel in self.joints.drain(..) {
            retained
                .joints
                .insert(channel.device.device.clone(), channel);
        }
        for channel in self.grippers.drain(..) {
            retained
                .grippers
                .insert(channel.device.device.clone(), channel);
        }
        for channel in self.chains.drain(..) {
            retained
                .chains
                .insert(channel.device.device.clone(), channel);
        }
        for (_, state) in self.streams.drain(..) {
            let key = (state.stats.device.clone(), state.stats.sensor.clone());
            retained.streams.insert(key, state);
        }
        for aging in self.agings.drain(..) {
            retained.agings.insert(aging.device.clone(), aging);
        }
        self.routes.clear();
        self.joint_streams.clear();
        self.stream_agings.clear();
        retained
    }

    /// Puts back what [`FusionEngine::take_devices`] took, for the device
    /// set still in `self.config`.
    fn restore(&mut self, mut retained: Retained) {
        let config = self.config.clone();
        self.joints = config
            .joints
            .iter()
            .filter_map(|j| retained.joints.remove(&j.device))
            .collect();
        self.grippers = config
            .grippers
            .iter()
            .filter_map(|g| retained.grippers.remove(&g.device))
            .collect();
        self.build_routes_from(&mut retained.streams)
            .expect("the device set in force has valid routes");
        self.build_chains_from(&mut retained.chains);
        self.build_agings_from(&mut retained.agings);
    }

    /// The chains of the configuration, each keeping its pending poses if
    /// it is unchanged (its engine joint indices renumbered).
    fn build_chains_from(&mut self, retained: &mut HashMap<String, ChainChannel>) {
        self.build_chains();
        for chain in &mut self.chains {
            if let Some(old) = retained.remove(&chain.device.device) {
                if old.device == chain.device {
                    let joints = chain.joints().to_vec();
                    *chain = old.renumbered(joints);
                }
            }
        }
    }
}
