//! What every kind of device the engine fuses — a joint, a gripper, a
//! chain — says about itself through one trait, so that the engine builds
//! the per-device rules (ageing, staleness and degraded repeats:
//! [`crate::aging::DeviceAging`]) for every kind the same way: a rule
//! added there holds for all of them.

use crate::chain_channel::ChainChannel;
use crate::gripper_channel::GripperChannel;
use crate::joint_channel::JointChannel;

/// The engine's input streams, as the device kinds look them up.
pub(crate) struct InputStreams<'a> {
    /// Each joint's actuator streams.
    pub joints: &'a [Vec<usize>],
    /// Each gripper's two finger streams.
    pub fingers: &'a [[usize; 2]],
}

/// Output devices of one gripper: its two fingers, then the grasp.
pub(crate) const GRIPPER_OUTPUTS: usize = 3;

/// One kind of device channel of the engine.
pub(crate) trait DeviceKind {
    /// The output devices channel `index` of this kind makes, in the order
    /// the engine keeps their rules, each with the input streams it ages
    /// on.
    fn output_devices(&self, index: usize, inputs: &InputStreams<'_>) -> Vec<(String, Vec<usize>)>;
}

impl DeviceKind for JointChannel {
    /// The joint itself (pose and wrench), fed by its actuators.
    fn output_devices(&self, index: usize, inputs: &InputStreams<'_>) -> Vec<(String, Vec<usize>)> {
        vec![(self.device.device.clone(), inputs.joints[index].clone())]
    }
}

impl DeviceKind for GripperChannel {
    /// Each finger (shape and contact), fed by its own stream, then the
    /// grasp, fed by both.
    fn output_devices(&self, index: usize, inputs: &InputStreams<'_>) -> Vec<(String, Vec<usize>)> {
        let streams = inputs.fingers[index];
        let outputs = vec![
            (self.finger_devices[0].clone(), vec![streams[0]]),
            (self.finger_devices[1].clone(), vec![streams[1]]),
            (self.device.device.clone(), streams.to_vec()),
        ];
        debug_assert_eq!(outputs.len(), GRIPPER_OUTPUTS);
        outputs
    }
}

impl DeviceKind for ChainChannel {
    /// The chain, fed by every actuator of its joints.
    fn output_devices(
        &self,
        _index: usize,
        inputs: &InputStreams<'_>,
    ) -> Vec<(String, Vec<usize>)> {
        let streams = self
            .joints()
            .iter()
            .flat_map(|&j| inputs.joints[j].iter().copied())
            .collect();
        vec![(self.device.device.clone(), streams)]
    }
}
