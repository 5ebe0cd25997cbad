//! Properties of the models over their whole working range.

use nalgebra::Vector3;
use proptest::prelude::*;
use softmesh_fusion::model::finger::{
    advance_along_arc, estimate_finger, finger_tip, pressure_arc, resistance_arc,
    resistance_ratio_from_stretch, sample_centreline, sensor_stretch, PlanarPose, SegmentArc,
};
use softmesh_fusion::model::joint::{
    arc_lengths, arcs_from_chords, configuration_for_position, configuration_from_arcs,
    configuration_from_chords, inverse_kinematics, joint_pose, joint_wrench, JointConfiguration,
};
use softmesh_fusion::model::{ActuatorCalibration, FingerCalibration, JointGeometry, ModelError};

/// A configuration in the paper's workspace: ±25 mm axial, β ≤ 30°.
fn workspace_config() -> impl Strategy<Value = JointConfiguration> {
    (
        0.025f64..0.075,
        0.0f64..30f64.to_radians(),
        (1e-5 - std::f64::consts::PI)..(std::f64::consts::PI - 1e-5),
    )
        .prop_map(|(length_m, bend_rad, direction_rad)| JointConfiguration {
            length_m,
            curvature_per_m: bend_rad / length_m,
            bend_rad,
            direction_rad,
        })
}

fn geometry(n: usize) -> JointGeometry {
    JointGeometry {
        actuators: n,
        ..JointGeometry::default()
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// Every centreline point lies where the closed form puts it: point k
    /// of a segment is the segment's start advanced by k/n of its length
    /// (the sampler rotates one step chord instead of evaluating each point).
    #[test]
    fn centreline_points_are_the_closed_form_along_each_arc(
        arcs in prop::collection::vec((0.005f64..0.06, -60.0f64..60.0), 1..5),
        per in 1usize..12,
        heading in -3.0f64..3.0,
        near_straight in any::<bool>(),
    ) {
        let arcs: Vec<SegmentArc> = arcs
            .into_iter()
            .map(|(length_m, k)| {
                let curvature_per_m = if near_straight { k * 1e-7 } else { k };
                SegmentArc { bend_rad: curvature_per_m * length_m, length_m, curvature_per_m }
            })
            .collect();
        let base = PlanarPose { x_m: 0.01, y_m: -0.02, heading_rad: heading };
        let points = sample_centreline(base, &arcs, per);
        prop_assert_eq!(points.len(), 1 + arcs.len() * per);
        prop_assert_eq!(points[0], [base.x_m, base.y_m]);
        let mut start = base;
        for (i, arc) in arcs.iter().enumerate() {
            for k in 1..=per {
                let s = arc.length_m * k as f64 / per as f64;
                let want = advance_along_arc(start, arc.curvature_per_m, s);
                let got = points[1 + i * per + k - 1];
                let err = (got[0] - want.x_m).hypot(got[1] - want.y_m);
                prop_assert!(err < 1e-14, "segment {} point {}: off by {:e} m", i, k, err);
            }
            start = advance_along_arc(start, arc.curvature_per_m, arc.length_m);
        }
        // The tip is the closed-form fold too, and the centreline ends there.
        let tip = finger_tip(base, &arcs);
        prop_assert!((tip.x_m - start.x_m).hypot(tip.y_m - start.y_m) < 1e-14);
        prop_assert!((tip.heading_rad - start.heading_rad).abs() < 1e-12);
        let last = points.last().unwrap();
        prop_assert!((last[0] - tip.x_m).hypot(last[1] - tip.y_m) < 1e-14);
    }

    #[test]
    fn ik_of_fk_returns_the_arc_lengths(config in workspace_config(), n in 3usize..8) {
        let geom = geometry(n);
        let lengths = arc_lengths(&config, &geom);
        let fk = configuration_from_arcs(&lengths, &geom).unwrap();
        let position = joint_pose(&fk).translation.vector;
        let back = inverse_kinematics(position, &geom).unwrap();
        for (a, b) in back.iter().zip(&lengths) {
            prop_assert!((a - b).abs() < 1e-10, "{:?} vs {:?}", back, lengths);
        }
    }

    #[test]
    fn fk_of_ik_returns_the_position(config in workspace_config()) {
        let geom = JointGeometry::default();
        let target = joint_pose(&config).translation.vector;
        let lengths = inverse_kinematics(target, &geom).unwrap();
        let reached = joint_pose(&configuration_from_arcs(&lengths, &geom).unwrap());
        prop_assert!((reached.translation.vector - target).norm() < 1e-12);
    }

    #[test]
    fn configuration_recovers_bend_and_direction(config in workspace_config()) {
        prop_assume!(config.bend_rad > 1e-6);
        let geom = JointGeometry::default();
        let fk = configuration_from_arcs(&arc_lengths(&config, &geom), &geom).unwrap();
        prop_assert!((fk.bend_rad - config.bend_rad).abs() < 1e-12);
        let dphi = (fk.direction_rad - config.direction_rad).sin().abs();
        prop_assert!(dphi < 1e-9);
    }

    #[test]
    fn curvature_is_invariant_under_uniform_chord_scaling(
        config in workspace_config(), scale in 0.5f64..2.0,
    ) {
        let geom = JointGeometry::default();
        let chords = arc_lengths(&config, &geom);
        let scaled: Vec<f64> = chords.iter().map(|c| c * scale).collect();
        let (a, _) = configuration_from_chords(&chords, &geom).unwrap();
        let (b, _) = configuration_from_chords(&scaled, &geom).unwrap();
        prop_assert!((a.curvature_per_m - b.curvature_per_m).abs() <= 1e-12 * a.curvature_per_m.max(1.0));
        // The direction is only as sharp as the bend is large (it is the
        // angle of a vector of length ~bend): compare the bend-weighted
        // lateral difference, which is what the pose depends on.
        let lateral = (a.direction_rad - b.direction_rad).sin().abs() * a.bend_rad;
        prop_assert!(lateral < 1e-13, "direction {} vs {} at bend {}", a.direction_rad, b.direction_rad, a.bend_rad);
    }

    #[test]
    fn chord_correction_satisfies_tan_beta_equals_kappa_times_chord_mean(config in workspace_config()) {
        let geom = JointGeometry::default();
        let chords = arc_lengths(&config, &geom);
        let arcs = arcs_from_chords(&chords, &geom).unwrap();
        let c = configuration_from_arcs(&arcs, &geom).unwrap();
        let chord_mean = chords.iter().sum::<f64>() / chords.len() as f64;
        prop_assert!((c.bend_rad.tan() - c.curvature_per_m * chord_mean).abs() < 1e-12);
    }

    #[test]
    fn joint_outputs_are_finite_in_the_workspace(
        config in workspace_config(),
        pressures in prop::collection::vec(-60e3f64..60e3, 4),
    ) {
        let geom = JointGeometry::default();
        let lengths = arc_lengths(&config, &geom);
        let c = configuration_from_arcs(&lengths, &geom).unwrap();
        let pose = joint_pose(&c);
        prop_assert!(pose.translation.vector.iter().all(|v| v.is_finite()));
        prop_assert!(pose.rotation.coords.iter().all(|v| v.is_finite()));
        let w = joint_wrench(&c, &lengths, &pressures, &geom, &ActuatorCalibration::default()).unwrap();
        prop_assert!(w.force_z_n.is_finite() && w.torque_x_nm.is_finite() && w.torque_y_nm.is_finite());
    }

    #[test]
    fn joint_rejects_out_of_range_inputs_with_a_typed_error(
        good in prop::collection::vec(0.03f64..0.07, 4),
        bad_index in 0usize..4,
        bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(-0.01), Just(0.0)],
    ) {
        let mut lengths = good;
        lengths[bad_index] = bad;
        let r = configuration_from_arcs(&lengths, &JointGeometry::default());
        let typed = matches!(r, Err(ModelError::NonFinite { .. } | ModelError::NonPositiveLength { .. }));
        prop_assert!(typed, "{:?}", r);
    }

    #[test]
    fn resistance_inverse_of_forward_is_identity(gamma in 0.5001f64..=1.0, stretch in 0.9f64..1.5) {
        let cal = FingerCalibration {
            segments: vec![softmesh_fusion::model::SegmentCalibration { gamma, ..Default::default() }; 3],
            ..FingerCalibration::default()
        };
        let ratio = resistance_ratio_from_stretch(stretch, gamma);
        let back = sensor_stretch(ratio, 0, &cal).unwrap();
        prop_assert!((back - stretch).abs() < 1e-12 * stretch, "{} vs {}", back, stretch);
    }

    #[test]
    fn finger_outputs_are_finite_for_in_range_inputs(
        p in -100e3f64..239e3,
        ratios in prop::collection::vec(0.8f64..3.0, 3),
    ) {
        let est = estimate_finger(p, &ratios, &FingerCalibration::default()).unwrap();
        prop_assert!(est.tip.x_m.is_finite() && est.tip.y_m.is_finite());
        for s in &est.segments {
            prop_assert!(s.delta_curvature_per_m.is_finite());
            prop_assert!(s.resistance.curvature_per_m.is_finite());
        }
    }

    #[test]
    fn finger_rejects_out_of_range_inputs_with_a_typed_error(
        p in prop_oneof![240e3f64..1e12, Just(f64::NAN), -1e9f64..-101_325.0],
        ratio in prop_oneof![Just(f64::NAN), -5.0f64..0.3],
    ) {
        let cal = FingerCalibration::default();
        let pressure_err = matches!(pressure_arc(p, &cal), Err(ModelError::PressureOutOfRange { .. } | ModelError::NonFinite { .. }));
        prop_assert!(pressure_err);
        let resistance_err = matches!(resistance_arc(ratio, 0, 0.0, &cal), Err(ModelError::ResistanceOutOfRange { .. } | ModelError::NonFinite { .. }));
        prop_assert!(resistance_err);
    }

    #[test]
    fn arc_integration_is_continuous_as_curvature_goes_to_zero(
        length in 0.01f64..0.05, heading in -1.0f64..1.0, tiny in 1e-9f64..1e-5,
    ) {
        let start = PlanarPose { x_m: 0.0, y_m: 0.0, heading_rad: heading };
        let straight = advance_along_arc(start, 0.0, length);
        for k in [tiny, -tiny] {
            let bent = advance_along_arc(start, k, length);
            // Deviation of an arc from its tangent is κ·s²/2.
            let bound = k.abs() * length * length;
            prop_assert!((bent.x_m - straight.x_m).abs() <= bound);
            prop_assert!((bent.y_m - straight.y_m).abs() <= bound);
        }
        prop_assert!((straight.x_m - length * heading.sin()).abs() < 1e-15);
    }

    #[test]
    fn joint_pose_is_continuous_as_bend_goes_to_zero(length in 0.03f64..0.07, phi in -3.0f64..3.0, tiny in 1e-10f64..1e-6) {
        let straight = JointConfiguration { length_m: length, curvature_per_m: 0.0, bend_rad: 0.0, direction_rad: 0.0 };
        let bent = JointConfiguration { length_m: length, curvature_per_m: tiny / length, bend_rad: tiny, direction_rad: phi };
        let d = joint_pose(&bent).translation.vector - joint_pose(&straight).translation.vector;
        prop_assert!(d.norm() <= tiny * length);
        prop_assert!((joint_pose(&straight).translation.vector - Vector3::new(0.0, 0.0, length)).norm() < 1e-15);
    }
}

#[test]
fn exact_resistance_inverse_reads_more_strain_than_the_papers_eq16() {
    // Eq 16 drops the perpendicular term: λ ≈ √((R̂ − 1)/γ + 1).
    let cal = FingerCalibration::default();
    let stretch = 1.05;
    let ratio = resistance_ratio_from_stretch(stretch, 0.9);
    let eq16 = ((ratio - 1.0) / 0.9 + 1.0).sqrt();
    let exact = sensor_stretch(ratio, 0, &cal).unwrap();
    assert!((exact - stretch).abs() < 1e-12);
    let under_read = 1.0 - (eq16 - 1.0) / (exact - 1.0);
    assert!(
        (0.04..0.07).contains(&under_read),
        "eq16 under-reads by {under_read}"
    );
}

#[test]
fn straight_segments_give_a_straight_finger_of_the_summed_length() {
    let arcs = [SegmentArc {
        bend_rad: 0.0,
        length_m: 0.03,
        curvature_per_m: 0.0,
    }; 3];
    let tip = finger_tip(PlanarPose::default(), &arcs);
    assert!(tip.x_m.abs() < 1e-15 && (tip.y_m - 0.09).abs() < 1e-15);
}

#[test]
fn a_half_circle_of_segments_ends_at_its_diameter() {
    // Three arcs of radius r each turning 60° make a half circle: tip at (2r, 0).
    let r = 0.02;
    let arc = SegmentArc {
        bend_rad: std::f64::consts::FRAC_PI_3,
        length_m: r * std::f64::consts::FRAC_PI_3,
        curvature_per_m: 1.0 / r,
    };
    let tip = finger_tip(PlanarPose::default(), &[arc; 3]);
    assert!(
        (tip.x_m - 2.0 * r).abs() < 1e-15 && tip.y_m.abs() < 1e-15,
        "{tip:?}"
    );
    assert!((tip.heading_rad - std::f64::consts::PI).abs() < 1e-15);
}

#[test]
fn ik_on_the_axis_and_off_the_x_axis_has_no_zero_over_zero() {
    let geom = JointGeometry::default();
    let straight = configuration_for_position(Vector3::new(0.0, 0.0, 0.05), &geom).unwrap();
    assert_eq!((straight.length_m, straight.bend_rad), (0.05, 0.0));
    // φ = ±90°, where the paper's eq 22 is 0/0.
    for y in [0.004, -0.004] {
        let c = configuration_for_position(Vector3::new(0.0, y, 0.049), &geom).unwrap();
        assert!(c.length_m.is_finite() && c.bend_rad > 0.0);
        assert!((c.direction_rad.abs() - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    }
    assert!(configuration_for_position(Vector3::new(0.01, 0.0, -0.01), &geom).is_err());
}
