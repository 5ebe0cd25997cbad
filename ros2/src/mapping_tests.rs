use softmesh_schema::{
    AnyMessage, CalibrationId, ChainPose, ContactState, FingerShape, GraspState, JointFrame,
    JointPose, JointWrench, Quality, SegmentState, ShapeClass, ShapeEstimate, SourceId, Stamp,
};

use super::*;

const T_NS: u64 = 1_765_432_109_876_543_211;

fn stamp() -> Stamp {
    Stamp::new(SourceId::new("fusion").unwrap(), T_NS, 7)
}

/// A quarter turn about z, at (0.01, -0.02, 0.05).
const QUARTER_TURN: [[f64; 3]; 3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];

fn pose(quality: Quality) -> JointPose {
    JointPose {
        calibration: CalibrationId::NONE,
        stamp: stamp(),
        inputs: Vec::new(),
        quality,
        length_m: 0.05,
        curvature_per_m: 1.0,
        bend_rad: 0.05,
        direction_rad: 0.0,
        position_m: [0.01, -0.02, 0.05],
        position_std_m: [0.0; 3],
        rotation: QUARTER_TURN,
        arc_lengths_m: vec![0.05; 4],
    }
}

fn naming() -> Naming {
    Naming::for_site("lab")
}

fn decoded<T: serde::de::DeserializeOwned>(m: &RosMessage) -> T {
    from_cdr(&m.cdr).unwrap()
}

/// The bytes rosbags 0.11 (`Typestore.serialize_cdr`, ROS 2 Jazzy store)
/// writes for this PoseStamped: stamp 1 s 2 ns, frame `j1_base`, position
/// (1, 2, 3), no rotation.
#[test]
fn a_pose_stamped_is_the_cdr_ros_2_writes() {
    let message = PoseStamped {
        header: Header {
            stamp: Time { sec: 1, nanosec: 2 },
            frame_id: "j1_base".into(),
        },
        pose: Pose {
            position: Point {
                x: 1.0,
                y: 2.0,
                z: 3.0,
            },
            orientation: Quaternion::IDENTITY,
        },
    };
    let hex: String = to_cdr(&message, RosType::PoseStamped)
        .unwrap()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(
        hex,
        "000100000100000002000000080000006a315f626173650000000000000000000000f03f\
         00000000000000400000000000000840000000000000000000000000000000000000000000\
         000000000000000000f03f"
    );
}

#[test]
fn a_joint_pose_is_a_pose_stamped_in_its_base_frame_and_a_transform_to_its_top_plate() {
    let out = to_ros(&naming(), "j1", &AnyMessage::JointPose(pose(Quality::Ok))).unwrap();
    assert_eq!(out.len(), 2);
    assert_eq!(out[0].topic, "/softmesh/lab/j1/pose");
    assert_eq!(out[0].ros_type, RosType::PoseStamped);
    let p: PoseStamped = decoded(&out[0]);
    assert_eq!(p.header.frame_id, "j1_base");
    assert_eq!(p.header.stamp.to_unix_ns(), T_NS);
    assert_eq!(
        [p.pose.position.x, p.pose.position.y, p.pose.position.z],
        [0.01, -0.02, 0.05]
    );
    let half = std::f64::consts::FRAC_1_SQRT_2;
    let q = p.pose.orientation;
    for (got, want) in [(q.x, 0.0), (q.y, 0.0), (q.z, half), (q.w, half)] {
        assert!((got - want).abs() < 1e-12, "{q:?}");
    }
    assert_eq!(out[1].topic, "/tf");
    let tf: TfMessage = decoded(&out[1]);
    assert_eq!(tf.transforms.len(), 1);
    assert_eq!(tf.transforms[0].header.frame_id, "j1_base");
    assert_eq!(tf.transforms[0].child_frame_id, "j1_top");
    assert_eq!(tf.transforms[0].transform.translation.z, 0.05);
}

#[test]
fn an_invalid_estimate_has_no_ros_form_and_a_degraded_one_does() {
    let invalid = AnyMessage::JointPose(pose(Quality::Invalid));
    assert!(to_ros(&naming(), "j1", &invalid).unwrap().is_empty());
    let degraded = AnyMessage::JointPose(pose(Quality::Degraded));
    assert_eq!(to_ros(&naming(), "j1", &degraded).unwrap().len(), 2);
}

#[test]
fn a_wrench_is_force_along_and_torques_about_the_top_plate_axes() {
    let wrench = JointWrench {
        calibration: CalibrationId::NONE,
        stamp: stamp(),
        inputs: Vec::new(),
        quality: Quality::Ok,
        force_z_n: 12.5,
        torque_x_nm: 0.25,
        torque_y_nm: -0.5,
        force_z_std_n: 1.0,
        torque_x_std_nm: 0.1,
        torque_y_std_nm: 0.1,
    };
    let out = to_ros(&naming(), "j2", &AnyMessage::JointWrench(wrench)).unwrap();
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].topic, "/softmesh/lab/j2/wrench");
    let w: WrenchStamped = decoded(&out[0]);
    assert_eq!(w.header.frame_id, "j2_top");
    assert_eq!(
        [w.wrench.force.x, w.wrench.force.y, w.wrench.force.z],
        [0.0, 0.0, 12.5]
    );
    assert_eq!(
        [w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z],
        [0.25, -0.5, 0.0]
    );
}

#[test]
fn a_chain_is_its_tip_pose_and_a_transform_per_joint_and_to_the_tip() {
    let frame = |z: f64| JointFrame {
        position_m: [0.0, 0.0, z],
        rotation: JointFrame::IDENTITY.rotation,
    };
    let chain = ChainPose {
        calibration: CalibrationId::NONE,
        stamp: stamp(),
        inputs: Vec::new(),
        quality: Quality::Ok,
        joints: vec![frame(0.05), frame(0.12)],
        tip: frame(0.15),
    };
    let out = to_ros(&naming(), "arm", &AnyMessage::ChainPose(chain)).unwrap();
    assert_eq!(out[0].topic, "/softmesh/lab/arm/tip");
    let tip: PoseStamped = decoded(&out[0]);
    assert_eq!(tip.header.frame_id, "arm_base");
    assert_eq!(tip.pose.position.z, 0.15);
    let tf: TfMessage = decoded(&out[1]);
    let children: Vec<&str> = tf
        .transforms
        .iter()
        .map(|t| t.child_frame_id.as_str())
        .collect();
    assert_eq!(children, ["arm_joint1", "arm_joint2", "arm_tip"]);
    assert!(tf
        .transforms
        .iter()
        .all(|t| t.header.frame_id == "arm_base"));
    assert_eq!(tf.transforms[1].transform.translation.z, 0.12);
}

#[test]
fn a_finger_shape_is_a_path_of_its_centreline_headed_along_it() {
    let shape = FingerShape {
        calibration: CalibrationId::NONE,
        stamp: stamp(),
        inputs: Vec::new(),
        quality: Quality::Ok,
        segments: vec![
            SegmentState {
                pressure_curvature_per_m: 1.0,
                resistance_curvature_per_m: 1.0,
                delta_curvature_per_m: 0.0,
                held_back: false,
            };
            2
        ],
        centreline_m: vec![[0.0, 0.0], [0.0, 0.01], [0.01, 0.02]],
        tip_m: [0.01, 0.02],
    };
    let out = to_ros(
        &naming(),
        "gripper.finger_a",
        &AnyMessage::FingerShape(shape),
    )
    .unwrap();
    assert_eq!(out[0].topic, "/softmesh/lab/gripper/finger_a/centreline");
    let path: Path = decoded(&out[0]);
    assert_eq!(path.header.frame_id, "gripper_finger_a_base");
    let xy: Vec<[f64; 2]> = path
        .poses
        .iter()
        .map(|p| [p.pose.position.x, p.pose.position.y])
        .collect();
    assert_eq!(xy, [[0.0, 0.0], [0.0, 0.01], [0.01, 0.02]]);
    // The first point heads +y (a quarter turn), the last along the last
    // step (45°).
    let yaw = |q: Quaternion| 2.0 * q.z.atan2(q.w);
    assert!((yaw(path.poses[0].pose.orientation) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    assert!((yaw(path.poses[2].pose.orientation) - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
}

#[test]
fn contact_and_grasp_arrays_name_their_entries_in_the_layout() {
    let contact = ContactState {
        calibration: CalibrationId::NONE,
        stamp: stamp(),
        inputs: Vec::new(),
        quality: Quality::Ok,
        segments_held_back: vec![true, false, false],
        delta_curvature_per_m: vec![3.0, 0.1, 0.0],
        contact_segment: Some(1),
        contact_position_m: None,
    };
    let out = to_ros(
        &naming(),
        "gripper.finger_b",
        &AnyMessage::ContactState(contact),
    )
    .unwrap();
    assert_eq!(out[0].topic, "/softmesh/lab/gripper/finger_b/contact");
    let array: Float64MultiArray = decoded(&out[0]);
    let labels: Vec<(&str, u32)> = array
        .layout
        .dim
        .iter()
        .map(|d| (d.label.as_str(), d.size))
        .collect();
    assert_eq!(
        labels,
        [
            ("contact_segment", 1),
            ("contact_position_m", 1),
            ("delta_curvature_per_m", 3)
        ]
    );
    assert_eq!(array.data[0], 1.0);
    assert!(array.data[1].is_nan());
    assert_eq!(&array.data[2..], &[3.0, 0.1, 0.0]);

    let grasp = GraspState {
        calibration: CalibrationId::NONE,
        stamp: stamp(),
        inputs: Vec::new(),
        quality: Quality::Ok,
        contact: true,
        fingers_in_contact: vec![true, false],
        size_m: Some(0.04),
        shape: Some(ShapeEstimate {
            class: ShapeClass::Square,
            confidence: 0.75,
        }),
    };
    let out = to_ros(&naming(), "gripper", &AnyMessage::GraspState(grasp)).unwrap();
    assert_eq!(out[0].topic, "/softmesh/lab/gripper/grasp");
    let array: Float64MultiArray = decoded(&out[0]);
    assert_eq!(array.data, [1.0, 0.04, 2.0, 0.75, 1.0, 0.0]);
    assert_eq!(array.layout.dim.len(), 5);
}

#[test]
fn every_kind_s_topics_are_those_its_messages_go_to() {
    let n = naming();
    let topics = topics_of(&n, "j1", FusedKind::Pose);
    let sent = to_ros(&n, "j1", &AnyMessage::JointPose(pose(Quality::Ok))).unwrap();
    let sent: Vec<RosTopic> = sent
        .into_iter()
        .map(|m| RosTopic {
            name: m.topic,
            ros_type: m.ros_type,
        })
        .collect();
    assert_eq!(topics, sent);
}

#[test]
fn a_payload_without_the_little_endian_header_is_refused() {
    assert!(from_cdr::<Time>(&[0x00, 0x00, 0x00, 0x00, 1, 0, 0, 0, 2, 0, 0, 0]).is_err());
    assert!(from_cdr::<Time>(&[0x00]).is_err());
}

#[test]
fn a_rotation_matrix_and_its_quaternion_agree_for_every_branch() {
    // Half turns about x, y and z take the three non-trace branches.
    for r in [
        [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]],
        [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]],
        [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]],
        QUARTER_TURN,
    ] {
        let q = Quaternion::from_rotation(&r);
        // Back to a matrix.
        let (x, y, z, w) = (q.x, q.y, q.z, q.w);
        let back = [
            [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y - z * w),
                2.0 * (x * z + y * w),
            ],
            [
                2.0 * (x * y + z * w),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z - x * w),
            ],
            [
                2.0 * (x * z - y * w),
                2.0 * (y * z + x * w),
                1.0 - 2.0 * (x * x + y * y),
            ],
        ];
        for i in 0..3 {
            for j in 0..3 {
                assert!((back[i][j] - r[i][j]).abs() < 1e-12, "{r:?} -> {q:?}");
            }
        }
    }
}
