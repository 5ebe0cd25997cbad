use foxglove::schemas::{FrameTransform, SceneEntity};
use softmesh_schema::{
    AnyMessage, ChainPose, ContactState, FingerShape, GraspState, JointFrame, JointPose,
    JointWrench, Quality, SegmentState, ShapeClass, ShapeEstimate, SourceId, Stamp,
};

use super::scene::{FREE, HELD_BACK, TOUCHING, WORLD_FRAME};
use super::*;

/// A stamp above 2^53 ns, where a JavaScript number would round it.
const T_NS: u64 = 1_765_432_109_876_543_211;

fn stamp() -> Stamp {
    Stamp::new(SourceId::new("fusion").unwrap(), T_NS, 7)
}

fn pose() -> JointPose {
    // A quarter turn about z, placed at (0.01, -0.02, 0.05).
    JointPose {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: stamp(),
        inputs: Vec::new(),
        quality: Quality::Ok,
        length_m: 0.05,
        curvature_per_m: 1.0,
        bend_rad: 0.05,
        direction_rad: 0.0,
        position_m: [0.01, -0.02, 0.05],
        position_std_m: [0.0; 3],
        rotation: [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
        arc_lengths_m: vec![0.05; 4],
    }
}

fn shape() -> FingerShape {
    FingerShape {
        calibration: softmesh_schema::CalibrationId::NONE,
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
            3
        ],
        centreline_m: (0..6)
            .map(|i| [0.001 * i as f64, 0.01 * i as f64])
            .collect(),
        tip_m: [0.005, 0.05],
    }
}

fn contact() -> ContactState {
    ContactState {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: stamp(),
        inputs: Vec::new(),
        quality: Quality::Ok,
        segments_held_back: vec![true, false, false],
        delta_curvature_per_m: vec![3.0, 0.1, 0.0],
        contact_segment: Some(1),
        contact_position_m: Some(0.03),
    }
}

fn transform_to<'a>(update: &'a FoxgloveUpdate, child: &str) -> &'a FrameTransform {
    let transforms = &update.transforms.as_ref().expect("transforms").transforms;
    transforms
        .iter()
        .find(|t| t.child_frame_id == child)
        .unwrap_or_else(|| panic!("no transform to {child} in {transforms:?}"))
}

fn entity<'a>(update: &'a FoxgloveUpdate, id: &str) -> &'a SceneEntity {
    let entities = &update.scene.as_ref().expect("scene update").entities;
    entities
        .iter()
        .find(|e| e.id == id)
        .unwrap_or_else(|| panic!("no entity {id} in {entities:?}"))
}

#[test]
fn a_joint_pose_becomes_the_plate_transform_with_its_position_rotation_and_exact_time() {
    let update = SceneBuilder::default().update("j1", &AnyMessage::JointPose(pose()));
    let plate = transform_to(&update, "j1/plate");
    assert_eq!(plate.parent_frame_id, "j1");
    let t = plate.translation.unwrap();
    assert_eq!([t.x, t.y, t.z], [0.01, -0.02, 0.05]);
    let q = plate.rotation.unwrap();
    let half = std::f64::consts::FRAC_1_SQRT_2;
    for (got, want) in [(q.x, 0.0), (q.y, 0.0), (q.z, half), (q.w, half)] {
        assert!((got - want).abs() < 1e-12, "{q:?}");
    }
    let time = plate.timestamp.unwrap();
    assert_eq!((time.sec(), time.nsec()), (1_765_432_109, 876_543_211));
}

#[test]
fn a_chain_becomes_one_frame_per_joint_plate_and_the_tip_under_the_world() {
    let frame = |z: f64| JointFrame {
        position_m: [0.0, 0.0, z],
        ..JointFrame::IDENTITY
    };
    let chain = ChainPose {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: stamp(),
        inputs: Vec::new(),
        quality: Quality::Ok,
        joints: vec![frame(0.05), frame(0.11)],
        tip: frame(0.13),
    };
    let update = SceneBuilder::default().update("arm", &AnyMessage::ChainPose(chain));
    assert_eq!(transform_to(&update, "arm").parent_frame_id, WORLD_FRAME);
    for (child, z) in [
        ("arm/joint1", 0.05),
        ("arm/joint2", 0.11),
        ("arm/tip", 0.13),
    ] {
        let t = transform_to(&update, child);
        assert_eq!(t.parent_frame_id, "arm");
        assert_eq!(t.translation.unwrap().z, z, "{child}");
    }
}

#[test]
fn a_finger_centreline_is_coloured_by_its_contact_segment_and_held_back_segments() {
    let mut builder = SceneBuilder::default();
    let before = builder.update("gripper.finger_a", &AnyMessage::FingerShape(shape()));
    let line = &entity(&before, "gripper.finger_a/centreline").lines[0];
    assert_eq!(line.points.len(), 6);
    assert!(
        line.colors.iter().all(|c| *c == FREE),
        "no contact known yet"
    );
    assert_eq!(
        transform_to(&before, "gripper.finger_a").parent_frame_id,
        "gripper"
    );

    let after = builder.update("gripper.finger_a", &AnyMessage::ContactState(contact()));
    let line = &entity(&after, "gripper.finger_a/centreline").lines[0];
    // Six points over three segments: two per segment, base to tip.
    assert_eq!(
        line.colors,
        vec![HELD_BACK, HELD_BACK, TOUCHING, TOUCHING, FREE, FREE]
    );
    assert_eq!(line.points[3].y, 0.03);
}

#[test]
fn the_second_finger_faces_the_first_across_the_spacing() {
    let mut builder = SceneBuilder::new(0.08);
    builder.update("gripper.finger_a", &AnyMessage::FingerShape(shape()));
    let b = builder.update("gripper.finger_b", &AnyMessage::FingerShape(shape()));
    let a = builder.update("gripper.finger_a", &AnyMessage::FingerShape(shape()));
    assert_eq!(
        transform_to(&a, "gripper.finger_a").translation.unwrap().x,
        -0.04
    );
    let b = transform_to(&b, "gripper.finger_b");
    assert_eq!(b.translation.unwrap().x, 0.04);
    // A half turn about y: +x of the finger points back toward -x.
    assert!((b.rotation.unwrap().y.abs() - 1.0).abs() < 1e-12);
}

#[test]
fn the_grasped_object_has_its_estimated_size_and_class_at_the_contact_height() {
    let mut builder = SceneBuilder::default();
    builder.update("gripper.finger_a", &AnyMessage::ContactState(contact()));
    let grasp = GraspState {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: stamp(),
        inputs: Vec::new(),
        quality: Quality::Ok,
        contact: true,
        fingers_in_contact: vec![true, true],
        size_m: Some(0.04),
        shape: Some(ShapeEstimate {
            class: ShapeClass::Square,
            confidence: 0.9,
        }),
    };
    let update = builder.update("gripper", &AnyMessage::GraspState(grasp.clone()));
    let object = entity(&update, "gripper/object");
    assert_eq!(object.frame_id, "gripper");
    let sphere = object.spheres[0];
    assert_eq!(sphere.size.unwrap().x, 0.04);
    assert_eq!(sphere.pose.unwrap().position.unwrap().y, 0.03);
    assert_eq!(object.texts[0].text, "grasped: square (90 %), 40.0 mm");

    let unknown = GraspState {
        size_m: None,
        shape: None,
        contact: false,
        ..grasp
    };
    let update = builder.update("gripper", &AnyMessage::GraspState(unknown));
    let object = entity(&update, "gripper/object");
    assert!(object.spheres.is_empty(), "no size, no sphere");
    assert_eq!(object.texts[0].text, "open: no class, size unknown");
}

#[test]
fn a_wrench_is_a_force_arrow_along_the_plate_axis_and_a_torque_arrow_in_its_plane() {
    let wrench = JointWrench {
        calibration: softmesh_schema::CalibrationId::NONE,
        stamp: stamp(),
        inputs: Vec::new(),
        quality: Quality::Ok,
        force_z_n: -10.0,
        torque_x_nm: 0.0,
        torque_y_nm: 0.5,
        force_z_std_n: 0.0,
        torque_x_std_nm: 0.0,
        torque_y_std_nm: 0.0,
    };
    let update = SceneBuilder::new(0.07).update("j2", &AnyMessage::JointWrench(wrench.clone()));
    let arrows = &entity(&update, "j2/wrench").arrows;
    assert_eq!(entity(&update, "j2/wrench").frame_id, "j2/plate");
    // The second joint of a known chain: drawn on the chain's second plate.
    let chained = SceneBuilder::new(0.07)
        .with_chain("arm", &["j1", "j2"])
        .update("j2", &AnyMessage::JointWrench(wrench));
    assert_eq!(entity(&chained, "j2/wrench").frame_id, "arm/joint2");
    assert_eq!(arrows.len(), 2);
    let length = |a: &foxglove::schemas::ArrowPrimitive| a.shaft_length + a.head_length;
    assert!((length(&arrows[0]) - 10.0 * scene::FORCE_ARROW_M_PER_N).abs() < 1e-12);
    assert!((length(&arrows[1]) - 0.5 * scene::TORQUE_ARROW_M_PER_NM).abs() < 1e-12);
    // A negative axial force points down the plate's axis (-z).
    let q = arrows[0].pose.unwrap().orientation.unwrap();
    let rotation =
        nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z));
    assert!((rotation * nalgebra::Vector3::x()).z < -0.99);
    // The torque about +y points along +y.
    let q = arrows[1].pose.unwrap().orientation.unwrap();
    let rotation =
        nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z));
    assert!((rotation * nalgebra::Vector3::x()).y > 0.99);
}

#[test]
fn plain_json_gives_each_nanosecond_time_as_seconds_and_nanoseconds_and_big_integers_as_text() {
    let json: serde_json::Value =
        serde_json::from_str(&plain_json(&AnyMessage::JointPose(pose())).unwrap()).unwrap();
    let stamp = &json["stamp"];
    assert_eq!(stamp["timestamp"]["sec"], 1_765_432_109u64);
    assert_eq!(stamp["timestamp"]["nsec"], 876_543_211u64);
    assert_eq!(stamp["timestamp_ns"], "1765432109876543211");
    assert_eq!(stamp["sequence"], 7);
    assert_eq!(json["position_m"][2], 0.05);
}

#[test]
fn times_past_2106_have_no_foxglove_timestamp() {
    assert!(timestamp(u64::MAX).is_none());
    let t = timestamp(T_NS).unwrap();
    assert_eq!(t.total_nanos(), T_NS);
}

/// deploy/foxglove-layout.json, which users import into Foxglove.
const LAYOUT: &str = include_str!("../../../deploy/foxglove-layout.json");

#[test]
fn the_deploy_layout_shows_the_served_3d_topics_from_the_world_frame_and_plots_real_fields() {
    let layout: serde_json::Value = serde_json::from_str(LAYOUT).unwrap();
    let panels = layout["configById"].as_object().unwrap();
    let three_d = &panels["3D!softmesh"];
    assert_eq!(three_d["followTf"], WORLD_FRAME);
    let topics = three_d["topics"].as_object().unwrap();
    let mut shown: Vec<&str> = topics.keys().map(String::as_str).collect();
    shown.sort();
    assert_eq!(shown, [SCENE_TOPIC, TRANSFORMS_TOPIC]);

    // Every plotted path is `"<fused key of site lab>".<field>` of a field
    // the message's JSON form has.
    let examples = [
        ("pose", AnyMessage::JointPose(pose())),
        (
            "wrench",
            AnyMessage::JointWrench(JointWrench {
                calibration: softmesh_schema::CalibrationId::NONE,
                stamp: stamp(),
                inputs: Vec::new(),
                quality: Quality::Ok,
                force_z_n: 1.0,
                torque_x_nm: 0.0,
                torque_y_nm: 0.0,
                force_z_std_n: 0.0,
                torque_x_std_nm: 0.0,
                torque_y_std_nm: 0.0,
            }),
        ),
        (
            "grasp",
            AnyMessage::GraspState(GraspState {
                calibration: softmesh_schema::CalibrationId::NONE,
                stamp: stamp(),
                inputs: Vec::new(),
                quality: Quality::Ok,
                contact: false,
                fingers_in_contact: vec![false, false],
                size_m: None,
                shape: None,
            }),
        ),
    ];
    let mut plotted = 0;
    for (id, panel) in panels.iter().filter(|(id, _)| id.starts_with("Plot!")) {
        for path in panel["paths"].as_array().unwrap() {
            let value = path["value"].as_str().unwrap();
            let (key, field) = value
                .strip_prefix('"')
                .and_then(|v| v.split_once("\"."))
                .unwrap_or_else(|| panic!("{id}: {value}"));
            let Ok(softmesh_schema::keys::ParsedKey::Fused { kind, .. }) =
                softmesh_schema::KeyExpr::parse(key)
            else {
                panic!("{id}: {key} is not a fused key");
            };
            let (_, example) = examples
                .iter()
                .find(|(k, _)| *k == kind.as_str())
                .unwrap_or_else(|| panic!("{id}: no example of {kind}"));
            let json: serde_json::Value =
                serde_json::from_str(&plain_json(example).unwrap()).unwrap();
            let name = field.split('[').next().unwrap();
            assert!(json.get(name).is_some(), "{id}: {value}: no field {name}");
            plotted += 1;
        }
    }
    assert!(
        plotted >= 4,
        "the layout plots joints, wrenches and the grasp"
    );
}
