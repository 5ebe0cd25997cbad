//! Every reference number of `MODELS.md`, reproduced by the models.

use softmesh_fusion::model::finger::{
    centreline_stretch, estimate_finger, pressure_arc, resistance_arc,
    resistance_ratio_from_stretch,
};
use softmesh_fusion::model::joint::{
    actuator_load, actuator_stiffness, attenuation, configuration_from_arcs, effective_area,
    inverse_kinematics, joint_pose, joint_wrench,
};
use softmesh_fusion::model::{ActuatorCalibration, FingerCalibration, JointGeometry};

/// Relative closeness at the precision a table prints.
fn assert_close(name: &str, got: f64, want: f64, rel: f64) {
    let err = ((got - want) / want).abs();
    assert!(
        err <= rel,
        "{name}: got {got}, want {want} (relative error {err:e} > {rel:e})"
    );
}

#[test]
fn finger_pressure_branch_matches_models_md_table() {
    let cal = FingerCalibration::default();
    // p [kPa], λ', θ [rad], r = 1/κ_p [mm]
    let table = [
        (10.0, 1.014288, 0.031750, 1064.858),
        (20.0, 1.029428, 0.065397, 524.710),
        (30.0, 1.045516, 0.101146, 344.555),
    ];
    for (p_kpa, stretch, theta, radius_mm) in table {
        let p = p_kpa * 1e3;
        assert_close(
            "stretch",
            centreline_stretch(p, &cal).unwrap(),
            stretch,
            1e-6,
        );
        let arc = pressure_arc(p, &cal).unwrap();
        assert_close("theta", arc.bend_rad, theta, 2e-5);
        assert_close("radius", 1e3 / arc.curvature_per_m, radius_mm, 1e-6);
    }
}

#[test]
fn actuator_force_and_torque_match_models_md_at_20_kpa_5_mm_10_deg() {
    let act = ActuatorCalibration::default();
    let beta = 10f64.to_radians();
    assert_close("A_eff [mm²]", effective_area(&act) * 1e6, 1037.02, 1e-5);
    assert_close("f", attenuation(beta, &act), 0.7830, 1e-9);
    assert_close(
        "k [N/mm]",
        actuator_stiffness(0.005, &act) / 1e3,
        2.9828,
        1e-9,
    );
    let load = actuator_load(20e3, 0.055, beta, &act).unwrap();
    // F_a is a small difference of two large terms (16.24 N − 14.91 N).
    assert_close("F_a [N]", load.force_n, 1.3257, 5e-5);
    assert_close("T_a [N·mm]", load.torque_nm * 1e3, 109.39, 5e-5);
}

#[test]
fn joint_55_50_45_50_mm_matches_models_md_and_ik_returns_the_lengths() {
    let geom = JointGeometry::default();
    let lengths = [0.055, 0.050, 0.045, 0.050];
    let c = configuration_from_arcs(&lengths, &geom).unwrap();
    assert_close("L", c.length_m, 0.050, 1e-12);
    assert_close("kappa", c.curvature_per_m, 3.4493, 2e-5);
    assert_close("beta [deg]", c.bend_rad.to_degrees(), 9.8815, 1e-5);
    assert_close("phi [deg]", c.direction_rad.to_degrees(), 180.0, 1e-12);
    let p = joint_pose(&c).translation.vector * 1e3;
    assert_close("x [mm]", p.x, -4.3010, 5e-5);
    assert!(p.y.abs() < 1e-12, "y = {} mm", p.y);
    assert_close("z [mm]", p.z, 49.7525, 1e-6);
    let back = inverse_kinematics(joint_pose(&c).translation.vector, &geom).unwrap();
    for (got, want) in back.iter().zip(lengths) {
        assert!((got - want).abs() < 1e-12, "IK gave {back:?}");
    }
}

#[test]
fn joint_wrench_for_four_actuators_equals_eq21_closed_form() {
    let geom = JointGeometry::default();
    let act = ActuatorCalibration::default();
    let lengths = [0.056, 0.051, 0.047, 0.049];
    let pressures = [21e3, 18e3, 12e3, 15e3];
    let c = configuration_from_arcs(&lengths, &geom).unwrap();
    let w = joint_wrench(&c, &lengths, &pressures, &geom, &act).unwrap();
    let f: Vec<_> = lengths
        .iter()
        .zip(pressures)
        .map(|(&l, p)| actuator_load(p, l, c.bend_rad, &act).unwrap())
        .collect();
    let sum_t: f64 = f.iter().map(|l| l.torque_nm).sum();
    let half = geom.pitch_diameter_m / 2.0;
    let tx = sum_t * c.direction_rad.sin() + half * (f[1].force_n - f[3].force_n);
    let ty = -sum_t * c.direction_rad.cos() - half * (f[0].force_n - f[2].force_n);
    let fz: f64 = f.iter().map(|l| l.force_n).sum();
    assert!((w.force_z_n - fz).abs() < 1e-12);
    assert!(
        (w.torque_x_nm - tx).abs() < 1e-12,
        "{} vs {tx}",
        w.torque_x_nm
    );
    assert!(
        (w.torque_y_nm - ty).abs() < 1e-12,
        "{} vs {ty}",
        w.torque_y_nm
    );
}

#[test]
fn pressure_at_or_above_2_c10_is_a_range_error_not_nan() {
    let cal = FingerCalibration::default();
    for p in [240e3, 250e3, 1e9, f64::INFINITY, f64::NAN, -2e5] {
        assert!(centreline_stretch(p, &cal).is_err(), "p = {p} accepted");
    }
    assert!(centreline_stretch(239_999.0, &cal).unwrap().is_finite());
}

#[test]
fn free_bending_finger_shows_no_contact_and_held_back_segment_does() {
    // MODELS.md's forms: an inextensible bottom layer.
    let cal = FingerCalibration {
        axial_strain_per_pa: 0.0,
        ..FingerCalibration::default()
    };
    let p = 20e3;
    // The sensor stretch of free bending at this pressure: the sensor sits
    // H0 above the bottom arc, the centreline H1 + H0.
    let theta = pressure_arc(p, &cal).unwrap().bend_rad;
    let l0 = cal.segment_rest_length_m();
    let stretch = 1.0 + theta * cal.constraint_thickness_m / l0;
    let free = resistance_ratio_from_stretch(stretch, 0.9);
    let held = resistance_ratio_from_stretch(1.0 + 0.3 * (stretch - 1.0), 0.9);
    let est = estimate_finger(p, &[free, held, free], &cal).unwrap();
    assert!((est.segments[0].delta_curvature_per_m).abs() < 1e-9);
    assert_eq!(
        est.segments.iter().map(|s| s.held_back).collect::<Vec<_>>(),
        [false, true, false]
    );
    let s = &est.segments[1];
    assert!(s.delta_curvature_per_m > cal.held_back_sigmas * s.delta_sigma_per_m);
}

#[test]
fn the_bottom_layers_axial_strain_is_not_read_as_bend() {
    // A free-bending segment whose bottom layer stretches by ε = a·p: its
    // sensor, H0 above, is l0·(1 + ε) + θ·H0 long. With the axial term the
    // resistance branch returns the true θ; without it, θ + l0·ε/H0.
    let cal = FingerCalibration::default();
    let p = 30e3;
    let eps = cal.axial_strain_per_pa * p;
    assert!(
        (eps - 5.1e-4).abs() < 1e-12,
        "default strain at 30 kPa: {eps}"
    );
    let l0 = cal.segment_rest_length_m();
    let theta = 0.1011;
    let stretch = 1.0 + eps + theta * cal.constraint_thickness_m / l0;
    let ratio = resistance_ratio_from_stretch(stretch, 0.9);
    let arc = resistance_arc(ratio, 0, p, &cal).unwrap();
    assert!((arc.bend_rad - theta).abs() < 1e-12, "{}", arc.bend_rad);
    let length = l0 * (1.0 + eps) + theta * (cal.centreline_offset_m + cal.constraint_thickness_m);
    assert!((arc.length_m - length).abs() < 1e-15);
    let rigid = FingerCalibration {
        axial_strain_per_pa: 0.0,
        ..cal.clone()
    };
    let without = resistance_arc(ratio, 0, p, &rigid).unwrap();
    let extra = l0 * eps / cal.constraint_thickness_m;
    assert!((without.bend_rad - theta - extra).abs() < 1e-12);
    // At zero pressure the bottom layer is at rest: MODELS.md's θ_r.
    let at_rest = resistance_arc(ratio, 0, 0.0, &cal).unwrap();
    assert!((at_rest.bend_rad - (stretch - 1.0) * l0 / cal.constraint_thickness_m).abs() < 1e-12);
}

#[test]
fn held_back_is_decided_against_the_noise_of_delta_kappa_not_a_fixed_fraction() {
    let quiet = FingerCalibration {
        axial_strain_per_pa: 0.0,
        free_bending_error: 0.0,
        resistance_noise_ohm: 1e-5,
        pressure_noise_pa: 1.0,
        ..FingerCalibration::default()
    };
    let noisy = FingerCalibration {
        free_bending_error: 0.2,
        ..quiet.clone()
    };
    let p = 20e3;
    let l0 = quiet.segment_rest_length_m();
    let theta = pressure_arc(p, &quiet).unwrap().bend_rad;
    // The base segment held back by 8 % of its free bend.
    let stretch = 1.0 + 0.92 * theta * quiet.constraint_thickness_m / l0;
    let ratio = resistance_ratio_from_stretch(stretch, 0.9);
    let free = resistance_ratio_from_stretch(1.0 + theta * quiet.constraint_thickness_m / l0, 0.9);
    let ratios = [ratio, free, free];
    let q = estimate_finger(p, &ratios, &quiet).unwrap();
    let n = estimate_finger(p, &ratios, &noisy).unwrap();
    assert_eq!(
        q.segments[0].delta_curvature_per_m,
        n.segments[0].delta_curvature_per_m
    );
    // Within 3σ of a 20 % model error it is noise; against a quiet model it is contact.
    assert!(q.segments[0].held_back && !n.segments[0].held_back);
    assert!(n.segments[0].delta_sigma_per_m > 10.0 * q.segments[0].delta_sigma_per_m);
    assert_eq!(q.contact.map(|c| c.segment), Some(0));
    assert_eq!(n.contact, None);
}
