//! softmesh's fused messages as ROS 2 messages: which topics, which types,
//! which frames, and the CDR payloads.
//!
//! | softmesh (`fused/<device>/...`) | ROS 2 topic | type | `frame_id` |
//! |---|---|---|---|
//! | `pose` ([`JointPose`]) | `<ns>/<device>/pose` | `geometry_msgs/msg/PoseStamped` | `<device>_base` |
//! | `wrench` ([`JointWrench`]) | `<ns>/<device>/wrench` | `geometry_msgs/msg/WrenchStamped` | `<device>_top` |
//! | `chain` ([`ChainPose`]) | `<ns>/<device>/tip` | `geometry_msgs/msg/PoseStamped` | `<device>_base` |
//! | `shape` ([`FingerShape`]) | `<ns>/<gripper>/<finger>/centreline` | `nav_msgs/msg/Path` | `<gripper>_<finger>_base` |
//! | `contact` ([`ContactState`]) | `<ns>/<gripper>/<finger>/contact` | `std_msgs/msg/Float64MultiArray` | — |
//! | `grasp` ([`GraspState`]) | `<ns>/<gripper>/grasp` | `std_msgs/msg/Float64MultiArray` | — |
//!
//! and on `/tf` (`tf2_msgs/msg/TFMessage`): a joint's `<device>_base` →
//! `<device>_top` (its top plate), a chain's `<device>_base` →
//! `<device>_joint<i>` (joint i's top plate, from 1 at the base) and →
//! `<device>_tip` (the tool frame). Each joint's and each chain's frames
//! are a tree of their own: a chain's base is its first joint's base, and a
//! static transform names it so where one tree is wanted.
//!
//! Contact and grasp carry no geometry of their own for a standard type to
//! fit, so they are `Float64MultiArray`s whose layout labels name each
//! entry in order (one dimension per field, `size` entries each):
//! contact `[contact_segment (-1: none), contact_position_m (NaN: none),
//! delta_curvature_per_m × n]`; grasp `[contact (0 | 1), size_m (NaN: none),
//! shape (0 circle, 1 triangle, 2 square, -1 none), shape_confidence (NaN:
//! none), fingers_in_contact × n (0 | 1)]`.
//!
//! Stamps are the fused messages' own (`stamp.timestamp_ns`). A message of
//! quality `invalid` ("not usable") has no ROS 2 form: ROS 2 messages carry
//! no verdict, so it is not published; `degraded` ones are.

use serde::Serialize;
use softmesh_schema::{
    AnyMessage, ChainPose, ContactState, FingerShape, FusedKind, GraspState, JointFrame, JointPose,
    JointWrench, Quality, ShapeClass,
};

use crate::description;
use crate::messages::*;
use crate::naming::{Naming, TF_TOPIC};

/// A ROS 2 message type softmesh publishes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RosType {
    PoseStamped,
    WrenchStamped,
    TfMessage,
    Path,
    Float64MultiArray,
}

impl RosType {
    /// Every type.
    pub const ALL: [Self; 5] = [
        Self::PoseStamped,
        Self::WrenchStamped,
        Self::TfMessage,
        Self::Path,
        Self::Float64MultiArray,
    ];

    /// Its full name, `pkg/msg/Name`.
    pub const fn name(self) -> &'static str {
        match self {
            Self::PoseStamped => "geometry_msgs/msg/PoseStamped",
            Self::WrenchStamped => "geometry_msgs/msg/WrenchStamped",
            Self::TfMessage => "tf2_msgs/msg/TFMessage",
            Self::Path => "nav_msgs/msg/Path",
            Self::Float64MultiArray => "std_msgs/msg/Float64MultiArray",
        }
    }

    /// Its RIHS01 type hash.
    pub fn hash(self) -> String {
        description::rihs01(self.name())
    }

    /// Its `ros2msg` definition text (rosbag2's MCAP schema).
    pub fn ros2msg(self) -> String {
        description::ros2msg_text(self.name())
    }
}

/// A topic and the type on it.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct RosTopic {
    pub name: String,
    pub ros_type: RosType,
}

/// One ROS 2 message ready to send: topic, type, stamp and CDR payload
/// (encapsulation header included).
#[derive(Debug, Clone, PartialEq)]
pub struct RosMessage {
    pub topic: String,
    pub ros_type: RosType,
    /// The fused message's stamp, ns since the Unix epoch.
    pub stamp_ns: u64,
    pub cdr: Vec<u8>,
}

/// Why a message could not be encoded.
#[derive(Debug, thiserror::Error)]
pub enum EncodeError {
    #[error("CDR encoding of {ros_type}: {detail}")]
    Cdr {
        ros_type: &'static str,
        detail: String,
    },
    #[error("CDR payload of {len} bytes: too short, or not plain little-endian CDR (header {header:02x?})")]
    Encapsulation { len: usize, header: Vec<u8> },
}

/// CDR's encapsulation header: plain CDR, little endian.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// `value` as a ROS 2 payload: the encapsulation header, then its fields in
/// little-endian CDR (cdr-encoding's serde serializer, alignment counted
/// from after the header as in ROS 2).
pub fn to_cdr<T: Serialize>(value: &T, ros_type: RosType) -> Result<Vec<u8>, EncodeError> {
    let body = cdr_encoding::to_vec::<T, byteorder::LittleEndian>(value).map_err(|e| {
        EncodeError::Cdr {
            ros_type: ros_type.name(),
            detail: e.to_string(),
        }
    })?;
    let mut out = Vec::with_capacity(4 + body.len());
    out.extend_from_slice(&CDR_LE_HEADER);
    out.extend_from_slice(&body);
    Ok(out)
}

/// A ROS 2 payload read back (little-endian plain CDR only).
pub fn from_cdr<T: serde::de::DeserializeOwned>(payload: &[u8]) -> Result<T, EncodeError> {
    let body =
        payload
            .strip_prefix(&CDR_LE_HEADER[..])
            .ok_or_else(|| EncodeError::Encapsulation {
                len: payload.len(),
                header: payload.iter().take(4).copied().collect(),
            })?;
    cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(body)
        .map(|(value, _)| value)
        .map_err(|e| EncodeError::Cdr {
            ros_type: std::any::type_name::<T>(),
            detail: e.to_string(),
        })
}

/// The topics a device's fused output of `kind` appears on.
pub fn topics_of(naming: &Naming, device: &str, kind: FusedKind) -> Vec<RosTopic> {
    let topic = |leaf: &str, ros_type| RosTopic {
        name: naming.topic(device, leaf),
        ros_type,
    };
    let tf = RosTopic {
        name: TF_TOPIC.to_owned(),
        ros_type: RosType::TfMessage,
    };
    match kind {
        FusedKind::Pose => vec![topic("pose", RosType::PoseStamped), tf],
        FusedKind::Wrench => vec![topic("wrench", RosType::WrenchStamped)],
        FusedKind::Chain => vec![topic("tip", RosType::PoseStamped), tf],
        FusedKind::Shape => vec![topic("centreline", RosType::Path)],
        FusedKind::Contact => vec![topic("contact", RosType::Float64MultiArray)],
        FusedKind::Grasp => vec![topic("grasp", RosType::Float64MultiArray)],
    }
}

/// The ROS 2 messages of `device`'s fused `message`: none for a message
/// that is not fused output, or is of quality `invalid`.
pub fn to_ros(
    naming: &Naming,
    device: &str,
    message: &AnyMessage,
) -> Result<Vec<RosMessage>, EncodeError> {
    let mapper = Mapper { naming, device };
    match message {
        AnyMessage::JointPose(m) if usable(m.quality) => mapper.joint_pose(m),
        AnyMessage::JointWrench(m) if usable(m.quality) => mapper.joint_wrench(m),
        AnyMessage::ChainPose(m) if usable(m.quality) => mapper.chain(m),
        AnyMessage::FingerShape(m) if usable(m.quality) => mapper.shape(m),
        AnyMessage::ContactState(m) if usable(m.quality) => mapper.contact(m),
        AnyMessage::GraspState(m) if usable(m.quality) => mapper.grasp(m),
        _ => Ok(Vec::new()),
    }
}

fn usable(quality: Quality) -> bool {
    quality != Quality::Invalid
}

/// One device's messages under one naming.
struct Mapper<'a> {
    naming: &'a Naming,
    device: &'a str,
}

impl Mapper<'_> {
    fn header(&self, stamp_ns: u64, frame: &str) -> Header {
        Header {
            stamp: Time::from_unix_ns(stamp_ns),
            frame_id: self.naming.frame(self.device, frame),
        }
    }

    fn message<T: Serialize>(
        &self,
        leaf: &str,
        ros_type: RosType,
        stamp_ns: u64,
        value: &T,
    ) -> Result<RosMessage, EncodeError> {
        let topic = if ros_type == RosType::TfMessage {
            TF_TOPIC.to_owned()
        } else {
            self.naming.topic(self.device, leaf)
        };
        Ok(RosMessage {
            topic,
            ros_type,
            stamp_ns,
            cdr: to_cdr(value, ros_type)?,
        })
    }

    fn transform(&self, stamp_ns: u64, child: &str, frame: &JointFrame) -> TransformStamped {
        let [x, y, z] = frame.position_m;
        TransformStamped {
            header: self.header(stamp_ns, "base"),
            child_frame_id: self.naming.frame(self.device, child),
            transform: Transform {
                translation: Vector3 { x, y, z },
                rotation: Quaternion::from_rotation(&frame.rotation),
            },
        }
    }

    fn joint_pose(&self, m: &JointPose) -> Result<Vec<RosMessage>, EncodeError> {
        let t = m.stamp.timestamp_ns;
        let top = JointFrame {
            position_m: m.position_m,
            rotation: m.rotation,
        };
        let pose = PoseStamped {
            header: self.header(t, "base"),
            pose: pose_of(&top),
        };
        let tf = TfMessage {
            transforms: vec![self.transform(t, "top", &top)],
        };
        Ok(vec![
            self.message("pose", RosType::PoseStamped, t, &pose)?,
            self.message("", RosType::TfMessage, t, &tf)?,
        ])
    }

    fn joint_wrench(&self, m: &JointWrench) -> Result<Vec<RosMessage>, EncodeError> {
        let t = m.stamp.timestamp_ns;
        let wrench = WrenchStamped {
            header: self.header(t, "top"),
            wrench: Wrench {
                force: Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: m.force_z_n,
                },
                torque: Vector3 {
                    x: m.torque_x_nm,
                    y: m.torque_y_nm,
                    z: 0.0,
                },
            },
        };
        Ok(vec![self.message(
            "wrench",
            RosType::WrenchStamped,
            t,
            &wrench,
        )?])
    }

    fn chain(&self, m: &ChainPose) -> Result<Vec<RosMessage>, EncodeError> {
        let t = m.stamp.timestamp_ns;
        let tip = PoseStamped {
            header: self.header(t, "base"),
            pose: pose_of(&m.tip),
        };
        let mut transforms: Vec<TransformStamped> = m
            .joints
            .iter()
            .enumerate()
            .map(|(i, joint)| self.transform(t, &format!("joint{}", i + 1), joint))
            .collect();
        transforms.push(self.transform(t, "tip", &m.tip));
        Ok(vec![
            self.message("tip", RosType::PoseStamped, t, &tip)?,
            self.message("", RosType::TfMessage, t, &TfMessage { transforms })?,
        ])
    }

    fn shape(&self, m: &FingerShape) -> Result<Vec<RosMessage>, EncodeError> {
        let t = m.stamp.timestamp_ns;
        let header = self.header(t, "base");
        let points = &m.centreline_m;
        let poses = points
            .iter()
            .enumerate()
            .map(|(i, &[x, y])| {
                // Heading along the centreline: toward the next point (the
                // last one keeps its predecessor's).
                let (from, to) = match (i.checked_sub(1), points.get(i + 1)) {
                    (_, Some(next)) => ([x, y], *next),
                    (Some(prev), None) => (points[prev], [x, y]),
                    (None, None) => ([x, y], [x, y + 1.0]),
                };
                PoseStamped {
                    header: header.clone(),
                    pose: Pose {
                        position: Point { x, y, z: 0.0 },
                        orientation: Quaternion::from_yaw((to[1] - from[1]).atan2(to[0] - from[0])),
                    },
                }
            })
            .collect();
        let path = Path { header, poses };
        Ok(vec![self.message("centreline", RosType::Path, t, &path)?])
    }

    fn contact(&self, m: &ContactState) -> Result<Vec<RosMessage>, EncodeError> {
        let mut data = vec![
            m.contact_segment.map_or(-1.0, f64::from),
            m.contact_position_m.unwrap_or(f64::NAN),
        ];
        data.extend(&m.delta_curvature_per_m);
        let array = labelled(
            &[
                ("contact_segment", 1),
                ("contact_position_m", 1),
                ("delta_curvature_per_m", m.delta_curvature_per_m.len()),
            ],
            data,
        );
        Ok(vec![self.message(
            "contact",
            RosType::Float64MultiArray,
            m.stamp.timestamp_ns,
            &array,
        )?])
    }

    fn grasp(&self, m: &GraspState) -> Result<Vec<RosMessage>, EncodeError> {
        let mut data = vec![
            if m.contact { 1.0 } else { 0.0 },
            m.size_m.unwrap_or(f64::NAN),
            m.shape.map_or(-1.0, |s| shape_code(s.class)),
            m.shape.map_or(f64::NAN, |s| s.confidence),
        ];
        data.extend(
            m.fingers_in_contact
                .iter()
                .map(|&touching| if touching { 1.0 } else { 0.0 }),
        );
        let array = labelled(
            &[
                ("contact", 1),
                ("size_m", 1),
                ("shape", 1),
                ("shape_confidence", 1),
                ("fingers_in_contact", m.fingers_in_contact.len()),
            ],
            data,
        );
        Ok(vec![self.message(
            "grasp",
            RosType::Float64MultiArray,
            m.stamp.timestamp_ns,
            &array,
        )?])
    }
}

/// The grasp array's shape code.
pub fn shape_code(class: ShapeClass) -> f64 {
    match class {
        ShapeClass::Circle => 0.0,
        ShapeClass::Triangle => 1.0,
        ShapeClass::Square => 2.0,
    }
}

fn pose_of(frame: &JointFrame) -> Pose {
    let [x, y, z] = frame.position_m;
    Pose {
        position: Point { x, y, z },
        orientation: Quaternion::from_rotation(&frame.rotation),
    }
}

/// An array whose layout names its entries: one dimension per field.
fn labelled(fields: &[(&str, usize)], data: Vec<f64>) -> Float64MultiArray {
    let dim = fields
        .iter()
        .map(|&(label, size)| MultiArrayDimension {
            label: label.to_owned(),
            size: size as u32,
            stride: size as u32,
        })
        .collect();
    Float64MultiArray {
        layout: MultiArrayLayout {
            dim,
            data_offset: 0,
        },
        data,
    }
}

#[cfg(test)]
#[path = "mapping_tests.rs"]
mod tests;
