//! [`SceneBuilder`]: fused state → Foxglove's 3D messages (`FrameTransforms`,
//! `SceneUpdate`), with no I/O. The live server (`softmesh view`) and the
//! recorder both feed it each fused message and publish what it returns.
//!
//! Frames (all in metres, z of a joint along its unbent axis):
//!
//! - `<joint>` → `<joint>/plate`: a joint's top plate in its base frame
//!   (`JointPose`). Its wrench is drawn as arrows on its top plate: in
//!   `<chain>/joint<i>` when the joint is the i-th of a chain the builder
//!   knows ([`SceneBuilder::with_chain`]; by default the demo robot's `arm`
//!   of `j1`, `j2`, as in deploy/fusion.toml), else in `<joint>/plate`.
//! - [`WORLD_FRAME`] → `<chain>` (identity), `<chain>` → `<chain>/joint<i>`
//!   (i from 1, base to tip) and `<chain>` → `<chain>/tip` (`ChainPose`).
//! - [`WORLD_FRAME`] → `<gripper>` (identity, the palm), `<gripper>` →
//!   `<gripper>.<finger>`: the fingers' bases, the first at x = −spacing/2,
//!   the second mirrored at +spacing/2, both heading +y (as in the
//!   simulator's palm frame); each finger's centreline is drawn in its own
//!   frame (base at the origin heading +y, bending toward +x), coloured by
//!   contact, and the grasped object (its estimated size and class) in the
//!   palm frame.

use std::collections::BTreeMap;

use foxglove::schemas::{
    ArrowPrimitive, Color, Duration, FrameTransform, FrameTransforms, LinePrimitive, Point3, Pose,
    Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, TextPrimitive, Timestamp, Vector3,
};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion};
use softmesh_schema::{
    AnyMessage, ChainPose, ContactState, FingerShape, GraspState, JointFrame, JointPose,
    JointWrench,
};

/// Root frame every chain and gripper hangs from.
pub const WORLD_FRAME: &str = "world";
/// Arrow length per newton of axial force [m/N].
pub const FORCE_ARROW_M_PER_N: f64 = 0.005;
/// Arrow length per newton-metre of bending torque [m/(N·m)].
pub const TORQUE_ARROW_M_PER_NM: f64 = 0.2;
/// Default distance between the two fingers' bases [m] (the simulator's).
pub const DEFAULT_FINGER_SPACING_M: f64 = 0.070;
/// The chain the builder knows by default: the demo robot's (deploy/fusion.toml).
pub const DEFAULT_CHAIN: (&str, [&str; 2]) = ("arm", ["j1", "j2"]);

/// Colour of a finger's free segments.
pub const FREE: Color = rgba(0.20, 0.55, 0.90, 1.0);
/// Colour of a held-back segment (between the base and the contact).
pub const HELD_BACK: Color = rgba(0.95, 0.60, 0.10, 1.0);
/// Colour of the segment where the object touches.
pub const TOUCHING: Color = rgba(0.90, 0.10, 0.10, 1.0);
const OBJECT: Color = rgba(0.55, 0.55, 0.55, 0.6);
const FORCE: Color = rgba(0.10, 0.75, 0.25, 1.0);
const TORQUE: Color = rgba(0.70, 0.20, 0.80, 1.0);
const TEXT: Color = rgba(1.0, 1.0, 1.0, 1.0);

/// An entity's lifetime: zero, which Foxglove reads as "until replaced"
/// (by the next update of its id).
fn until_replaced() -> Option<Duration> {
    Some(Duration::default())
}

const fn rgba(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { r, g, b, a }
}

/// The Foxglove messages one fused message turns into (each carries only
/// what that message changed: Foxglove keeps the other frames and entities).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FoxgloveUpdate {
    pub transforms: Option<FrameTransforms>,
    pub scene: Option<SceneUpdate>,
}

/// Foxglove time (seconds + nanoseconds, so JavaScript reads it exactly)
/// of a time in ns since the Unix epoch; `None` past 2106.
pub fn timestamp(ns: u64) -> Option<Timestamp> {
    let sec = u32::try_from(ns / 1_000_000_000).ok()?;
    Timestamp::new_checked(sec, (ns % 1_000_000_000) as u32)
}

/// The latest contact of each finger and the gripper layout: what drawing a
/// finger or the grasped object needs beyond the message at hand.
#[derive(Debug, Clone)]
pub struct SceneBuilder {
    finger_spacing_m: f64,
    /// The frame of each chained joint's top plate, `<chain>/joint<i>`.
    chained_plates: BTreeMap<String, String>,
    contacts: BTreeMap<String, ContactState>,
    shapes: BTreeMap<String, FingerShape>,
}

impl Default for SceneBuilder {
    /// The demo robot: [`DEFAULT_FINGER_SPACING_M`], [`DEFAULT_CHAIN`].
    fn default() -> Self {
        let (chain, joints) = DEFAULT_CHAIN;
        Self::new(DEFAULT_FINGER_SPACING_M).with_chain(chain, &joints)
    }
}

impl SceneBuilder {
    /// A builder for a gripper whose finger bases are `finger_spacing_m` apart.
    pub fn new(finger_spacing_m: f64) -> Self {
        Self {
            finger_spacing_m,
            chained_plates: BTreeMap::new(),
            contacts: BTreeMap::new(),
            shapes: BTreeMap::new(),
        }
    }

    /// Also knows that the chain `chain` stacks `joints`, base to tip: their
    /// wrenches are drawn on the chain's plate frames.
    pub fn with_chain(mut self, chain: &str, joints: &[impl AsRef<str>]) -> Self {
        for (i, joint) in joints.iter().enumerate() {
            self.chained_plates
                .insert(joint.as_ref().to_owned(), format!("{chain}/joint{}", i + 1));
        }
        self
    }

    /// The Foxglove messages of the fused `message` of `device` (the key's
    /// device segment).
    pub fn update(&mut self, device: &str, message: &AnyMessage) -> FoxgloveUpdate {
        let stamp = timestamp(message.stamp().timestamp_ns);
        match message {
            AnyMessage::JointPose(pose) => FoxgloveUpdate {
                transforms: Some(joint_transforms(device, pose, stamp)),
                scene: None,
            },
            AnyMessage::JointWrench(wrench) => FoxgloveUpdate {
                transforms: None,
                scene: Some(scene_of(vec![wrench_entity(
                    device,
                    self.plate_frame(device),
                    wrench,
                    stamp,
                )])),
            },
            AnyMessage::ChainPose(chain) => FoxgloveUpdate {
                transforms: Some(chain_transforms(device, chain, stamp)),
                scene: None,
            },
            AnyMessage::FingerShape(shape) => {
                self.shapes.insert(device.to_owned(), shape.clone());
                FoxgloveUpdate {
                    transforms: self.finger_transforms(device, stamp),
                    scene: Some(scene_of(vec![self.finger_entity(device, shape, stamp)])),
                }
            }
            AnyMessage::ContactState(contact) => {
                self.contacts.insert(device.to_owned(), contact.clone());
                let shape = self.shapes.get(device);
                FoxgloveUpdate {
                    transforms: None,
                    scene: shape.map(|s| scene_of(vec![self.finger_entity(device, s, stamp)])),
                }
            }
            AnyMessage::GraspState(grasp) => FoxgloveUpdate {
                transforms: Some(FrameTransforms {
                    transforms: vec![transform(
                        WORLD_FRAME,
                        device,
                        [0.0; 3],
                        UnitQuaternion::identity(),
                        stamp,
                    )],
                }),
                scene: Some(scene_of(vec![self.object_entity(device, grasp, stamp)])),
            },
            _ => FoxgloveUpdate::default(),
        }
    }

    /// The frame of a joint's top plate where its wrench is drawn.
    fn plate_frame(&self, joint: &str) -> String {
        self.chained_plates
            .get(joint)
            .cloned()
            .unwrap_or_else(|| format!("{joint}/plate"))
    }

    /// `<gripper>` → `<gripper>.<finger>` for a finger device named
    /// `<gripper>.<finger>`; `None` for a finger without a gripper prefix.
    fn finger_transforms(&self, device: &str, stamp: Option<Timestamp>) -> Option<FrameTransforms> {
        let (gripper, _) = device.rsplit_once('.')?;
        let index = self.finger_index(device);
        let half = self.finger_spacing_m / 2.0;
        // The second finger faces the first: mirrored about the palm's y axis
        // (a half turn about y keeps +y and turns +x toward the first finger).
        let (x, rotation) = if index == 0 {
            (-half, UnitQuaternion::identity())
        } else {
            (
                half,
                UnitQuaternion::from_axis_angle(&nalgebra::Vector3::y_axis(), std::f64::consts::PI),
            )
        };
        Some(FrameTransforms {
            transforms: vec![transform(gripper, device, [x, 0.0, 0.0], rotation, stamp)],
        })
    }

    /// A finger's place among the fingers seen so far of its gripper, by name
    /// (`finger_a` before `finger_b`).
    fn finger_index(&self, device: &str) -> usize {
        let gripper = device.rsplit_once('.').map_or("", |(g, _)| g);
        self.shapes
            .keys()
            .filter(|d| d.rsplit_once('.').map_or("", |(g, _)| g) == gripper)
            .position(|d| d == device)
            .unwrap_or(0)
    }

    /// The finger's centreline in its own frame, one colour per point:
    /// [`TOUCHING`] on the contact segment, [`HELD_BACK`] between the base
    /// and it, [`FREE`] elsewhere (all free without a contact message yet).
    fn finger_entity(
        &self,
        device: &str,
        shape: &FingerShape,
        stamp: Option<Timestamp>,
    ) -> SceneEntity {
        let contact = self.contacts.get(device);
        let points: Vec<Point3> = shape
            .centreline_m
            .iter()
            .map(|p| Point3 {
                x: p[0],
                y: p[1],
                z: 0.0,
            })
            .collect();
        let count = points.len();
        let colors = (0..count)
            .map(|i| segment_colour(contact, segment_of_point(i, count, shape.segments.len())))
            .collect();
        let mut texts = Vec::new();
        if let Some(position) = contact.and_then(|c| c.contact_position_m) {
            texts.push(text_at(
                [shape.tip_m[0], shape.tip_m[1] + 0.01, 0.0],
                format!("contact at {:.1} mm", position * 1e3),
            ));
        }
        SceneEntity {
            timestamp: stamp,
            frame_id: device.to_owned(),
            id: format!("{device}/centreline"),
            frame_locked: true,
            lifetime: until_replaced(),
            lines: vec![LinePrimitive {
                r#type: foxglove::schemas::line_primitive::Type::LineStrip as i32,
                pose: Some(identity_pose([0.0; 3])),
                thickness: 4.0,
                scale_invariant: true,
                points,
                color: Some(FREE),
                colors,
                indices: Vec::new(),
            }],
            texts,
            ..SceneEntity::default()
        }
    }

    /// The grasped object in the palm frame: a sphere of the estimated size
    /// between the fingers at the height of their contacts, and its class.
    fn object_entity(
        &self,
        device: &str,
        grasp: &GraspState,
        stamp: Option<Timestamp>,
    ) -> SceneEntity {
        let prefix = format!("{device}.");
        let heights: Vec<f64> = self
            .contacts
            .iter()
            .filter(|(d, _)| d.starts_with(&prefix))
            .filter_map(|(_, c)| c.contact_position_m)
            .collect();
        let height = if heights.is_empty() {
            0.0
        } else {
            heights.iter().sum::<f64>() / heights.len() as f64
        };
        let mut spheres = Vec::new();
        if let Some(size) = grasp.size_m.filter(|s| *s > 0.0) {
            spheres.push(SpherePrimitive {
                pose: Some(identity_pose([0.0, height, 0.0])),
                size: Some(Vector3 {
                    x: size,
                    y: size,
                    z: size,
                }),
                color: Some(OBJECT),
            });
        }
        let class = grasp.shape.map_or_else(
            || "no class".to_owned(),
            |s| format!("{:?} ({:.0} %)", s.class, s.confidence * 100.0).to_lowercase(),
        );
        let size = grasp.size_m.map_or_else(
            || "size unknown".to_owned(),
            |s| format!("{:.1} mm", s * 1e3),
        );
        let state = if grasp.contact { "grasped" } else { "open" };
        SceneEntity {
            timestamp: stamp,
            frame_id: device.to_owned(),
            id: format!("{device}/object"),
            frame_locked: true,
            lifetime: until_replaced(),
            spheres,
            texts: vec![text_at(
                [0.0, height + 0.03, 0.0],
                format!("{state}: {class}, {size}"),
            )],
            ..SceneEntity::default()
        }
    }
}

/// The segment a centreline point lies on, when the points are spread evenly
/// along the finger, base to tip.
fn segment_of_point(point: usize, points: usize, segments: usize) -> usize {
    if points <= 1 || segments == 0 {
        return 0;
    }
    (point * segments / points).min(segments - 1)
}

fn segment_colour(contact: Option<&ContactState>, segment: usize) -> Color {
    let Some(contact) = contact else {
        return FREE;
    };
    if contact.contact_segment == Some(segment as u8) {
        TOUCHING
    } else if contact
        .segments_held_back
        .get(segment)
        .copied()
        .unwrap_or(false)
    {
        HELD_BACK
    } else {
        FREE
    }
}

fn scene_of(entities: Vec<SceneEntity>) -> SceneUpdate {
    SceneUpdate {
        deletions: Vec::new(),
        entities,
    }
}

fn text_at(position: [f64; 3], text: String) -> TextPrimitive {
    TextPrimitive {
        pose: Some(identity_pose(position)),
        billboard: true,
        font_size: 14.0,
        scale_invariant: true,
        color: Some(TEXT),
        text,
    }
}

fn identity_pose(position: [f64; 3]) -> Pose {
    pose(position, UnitQuaternion::identity())
}

fn pose(position: [f64; 3], rotation: UnitQuaternion<f64>) -> Pose {
    Pose {
        position: Some(Vector3 {
            x: position[0],
            y: position[1],
            z: position[2],
        }),
        orientation: Some(quaternion(rotation)),
    }
}

fn quaternion(rotation: UnitQuaternion<f64>) -> Quaternion {
    Quaternion {
        x: rotation.i,
        y: rotation.j,
        z: rotation.k,
        w: rotation.w,
    }
}

/// The rotation of a row-major matrix (`rows[i][j]` = R_ij), made orthonormal
/// first (an estimate is close to, not exactly, a rotation).
pub fn rotation_of(rows: &[[f64; 3]; 3]) -> UnitQuaternion<f64> {
    let matrix = Matrix3::from_fn(|i, j| rows[i][j]);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(&matrix))
}

fn transform(
    parent: &str,
    child: &str,
    translation: [f64; 3],
    rotation: UnitQuaternion<f64>,
    stamp: Option<Timestamp>,
) -> FrameTransform {
    FrameTransform {
        timestamp: stamp,
        parent_frame_id: parent.to_owned(),
        child_frame_id: child.to_owned(),
        translation: Some(Vector3 {
            x: translation[0],
            y: translation[1],
            z: translation[2],
        }),
        rotation: Some(quaternion(rotation)),
    }
}

fn joint_transforms(device: &str, pose: &JointPose, stamp: Option<Timestamp>) -> FrameTransforms {
    FrameTransforms {
        transforms: vec![transform(
            device,
            &format!("{device}/plate"),
            pose.position_m,
            rotation_of(&pose.rotation),
            stamp,
        )],
    }
}

fn chain_transforms(device: &str, chain: &ChainPose, stamp: Option<Timestamp>) -> FrameTransforms {
    let frame = |child: String, f: &JointFrame| {
        transform(
            device,
            &child,
            f.position_m,
            rotation_of(&f.rotation),
            stamp,
        )
    };
    let mut transforms = vec![transform(
        WORLD_FRAME,
        device,
        [0.0; 3],
        UnitQuaternion::identity(),
        stamp,
    )];
    transforms.extend(
        chain
            .joints
            .iter()
            .enumerate()
            .map(|(i, f)| frame(format!("{device}/joint{}", i + 1), f)),
    );
    transforms.push(frame(format!("{device}/tip"), &chain.tip));
    FrameTransforms { transforms }
}

/// The wrench at a joint's top plate as arrows in `plate_frame`: the axial
/// force the actuators exert along the plate's axis ([`FORCE_ARROW_M_PER_N`];
/// +z for a positive `force_z_n`, −z for a negative one)
/// and the bending torque vector (torque_x, torque_y) in the plate's plane
/// ([`TORQUE_ARROW_M_PER_NM`]).
fn wrench_entity(
    device: &str,
    plate_frame: String,
    wrench: &JointWrench,
    stamp: Option<Timestamp>,
) -> SceneEntity {
    let mut arrows = Vec::new();
    let along_z = if wrench.force_z_n >= 0.0 {
        -std::f64::consts::FRAC_PI_2
    } else {
        std::f64::consts::FRAC_PI_2
    };
    arrows.push(arrow(
        UnitQuaternion::from_axis_angle(&nalgebra::Vector3::y_axis(), along_z),
        wrench.force_z_n.abs() * FORCE_ARROW_M_PER_N,
        FORCE,
    ));
    let torque = wrench.torque_x_nm.hypot(wrench.torque_y_nm);
    if torque > 0.0 {
        let heading = wrench.torque_y_nm.atan2(wrench.torque_x_nm);
        arrows.push(arrow(
            UnitQuaternion::from_axis_angle(&nalgebra::Vector3::z_axis(), heading),
            torque * TORQUE_ARROW_M_PER_NM,
            TORQUE,
        ));
    }
    SceneEntity {
        timestamp: stamp,
        frame_id: plate_frame,
        id: format!("{device}/wrench"),
        frame_locked: true,
        lifetime: until_replaced(),
        arrows,
        texts: vec![text_at(
            [0.0, 0.0, 0.01],
            format!(
                "F_z {:.2} N, T ({:.3}, {:.3}) N·m",
                wrench.force_z_n, wrench.torque_x_nm, wrench.torque_y_nm
            ),
        )],
        ..SceneEntity::default()
    }
}

/// An arrow from the frame origin along the rotated +x axis.
fn arrow(rotation: UnitQuaternion<f64>, length_m: f64, color: Color) -> ArrowPrimitive {
    let head = (length_m * 0.25).min(0.01);
    ArrowPrimitive {
        pose: Some(pose([0.0; 3], rotation)),
        shaft_length: (length_m - head).max(0.0),
        shaft_diameter: 0.002,
        head_length: head,
        head_diameter: 0.005,
        color: Some(color),
    }
}
