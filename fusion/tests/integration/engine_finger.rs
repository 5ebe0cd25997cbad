//! Fingers and grasps: shape and contact per finger sample, grasp size only
//! while both fingers touch, class only from a classifier.

use crate::support::*;
use softmesh_fusion::classify::ShapeClassifier;
use softmesh_fusion::model::finger::{contact_separation, estimate_finger, normalised_resistance};
use softmesh_fusion::model::ModelCalibration;
use softmesh_fusion::{FusedMessage, FusedOutput, FusionEngine, Ingest};
use softmesh_schema::{FusedKind, GraspState, SampleStatus, ShapeClass};

const P: f32 = 20_000.0;

fn feed_fingers(
    e: &mut FusionEngine,
    t_ns: u64,
    seq: u64,
    share_a: f64,
    share_b: f64,
) -> Vec<FusedOutput> {
    let a = finger(
        "gripper.finger_a",
        t_ns,
        seq,
        P,
        finger_resistances(P.into(), share_a),
    );
    let b = finger(
        "gripper.finger_b",
        t_ns + 2 * MS,
        seq,
        P,
        finger_resistances(P.into(), share_b),
    );
    assert_eq!(
        e.ingest_resistance("gripper", "finger_a", &a),
        Ingest::Accepted
    );
    assert_eq!(
        e.ingest_resistance("gripper", "finger_b", &b),
        Ingest::Accepted
    );
    poll(e, t_ns + 2 * MS)
}

fn grasps(out: &[FusedOutput]) -> Vec<GraspState> {
    of_kind(out, "gripper", FusedKind::Grasp)
        .into_iter()
        .map(|m| match m {
            FusedMessage::Grasp(g) => g.clone(),
            _ => unreachable!(),
        })
        .collect()
}

#[test]
fn a_finger_sample_yields_shape_and_contact_under_gripper_dot_finger() {
    let mut e = engine(GRIPPER);
    let sample = finger(
        "gripper.finger_a",
        T0,
        1,
        P,
        finger_resistances(P.into(), 0.4),
    );
    e.ingest_resistance("gripper", "finger_a", &sample);
    let out = poll(&mut e, T0);
    let shapes = of_kind(&out, "gripper.finger_a", FusedKind::Shape);
    let contacts = of_kind(&out, "gripper.finger_a", FusedKind::Contact);
    assert_eq!((shapes.len(), contacts.len()), (1, 1));
    let (FusedMessage::Shape(shape), FusedMessage::Contact(contact)) = (shapes[0], contacts[0])
    else {
        unreachable!()
    };
    let cal = ModelCalibration::default();
    let ratios: Vec<f64> = sample
        .resistances_ohm
        .iter()
        .enumerate()
        .map(|(i, &r)| normalised_resistance(r.into(), i, &cal.finger).unwrap())
        .collect();
    let model = estimate_finger(P.into(), &ratios, &cal.finger).unwrap();
    assert_eq!(shape.segments.len(), 3);
    for (s, m) in shape.segments.iter().zip(&model.segments) {
        assert!((s.resistance_curvature_per_m - m.resistance.curvature_per_m).abs() < 1e-12);
        assert!((s.delta_curvature_per_m - m.delta_curvature_per_m).abs() < 1e-12);
        assert!(s.held_back);
    }
    assert_eq!(shape.centreline_m.len(), 3 * 8 + 1);
    assert!((shape.tip_m[0] - model.tip.x_m).abs() < 1e-12);
    let last = shape.centreline_m.last().unwrap();
    assert!((last[0] - shape.tip_m[0]).abs() < 1e-12 && (last[1] - shape.tip_m[1]).abs() < 1e-12);
    assert_eq!(contact.segments_held_back, [true, true, true]);
    assert!(softmesh_schema::keys::validate_segment("device", "gripper.finger_a").is_ok());
}

#[test]
fn a_freely_bending_finger_reports_no_contact() {
    let mut e = engine(GRIPPER);
    let sample = finger(
        "gripper.finger_b",
        T0,
        1,
        P,
        finger_resistances(P.into(), 1.0),
    );
    e.ingest_resistance("gripper", "finger_b", &sample);
    let out = poll(&mut e, T0);
    let FusedMessage::Contact(c) = of_kind(&out, "gripper.finger_b", FusedKind::Contact)[0] else {
        unreachable!()
    };
    assert_eq!(c.segments_held_back, [false, false, false]);
    assert!(c.delta_curvature_per_m.iter().all(|d| d.abs() < 1e-3));
}

#[test]
fn gripper_size_is_reported_only_while_both_fingers_touch() {
    let mut e = engine(GRIPPER);
    let both = grasps(&feed_fingers(&mut e, T0, 1, 0.4, 0.4));
    assert_eq!(both.len(), 1);
    assert!(both[0].contact);
    assert_eq!(both[0].fingers_in_contact, [true, true]);
    let cal = ModelCalibration::default();
    let est = |share: f64| {
        let r: Vec<f64> = finger_resistances(P.into(), share)
            .iter()
            .enumerate()
            .map(|(i, &r)| normalised_resistance(r.into(), i, &cal.finger).unwrap())
            .collect();
        estimate_finger(P.into(), &r, &cal.finger).unwrap()
    };
    let expected = contact_separation(
        &est(0.4),
        &est(0.4),
        [&cal.finger, &cal.finger],
        &cal.gripper,
    )
    .unwrap();
    assert!((both[0].size_m.unwrap() - expected).abs() < 1e-12);

    let one = grasps(&feed_fingers(&mut e, T0 + 20 * MS, 2, 0.4, 1.0));
    assert_eq!(one.len(), 1);
    assert!(!one[0].contact);
    assert_eq!(one[0].fingers_in_contact, [true, false]);
    assert_eq!(one[0].size_m, None);
}

#[test]
fn the_grasp_class_is_absent_without_a_classifier() {
    let mut e = engine(GRIPPER);
    let g = grasps(&feed_fingers(&mut e, T0, 1, 0.4, 0.4));
    assert!(g[0].contact);
    assert_eq!(g[0].shape, None);
}

#[test]
fn the_grasp_class_comes_from_the_classifier_when_both_fingers_touch() {
    let mut e = engine(GRIPPER);
    let cal = ModelCalibration::default();
    let features = |share: f64| -> Vec<f64> {
        let r: Vec<f64> = finger_resistances(P.into(), share)
            .iter()
            .enumerate()
            .map(|(i, &r)| normalised_resistance(r.into(), i, &cal.finger).unwrap())
            .collect();
        [r.clone(), r].concat()
    };
    let train = vec![
        (features(0.4), ShapeClass::Square),
        (features(0.45), ShapeClass::Square),
        (features(0.8), ShapeClass::Circle),
        (features(0.85), ShapeClass::Circle),
    ];
    e.set_classifier(Some(ShapeClassifier::train(&train, 1).unwrap()));
    let g = grasps(&feed_fingers(&mut e, T0, 1, 0.41, 0.41));
    let shape = g[0].shape.expect("classified");
    assert_eq!(shape.class, ShapeClass::Square);
    assert_eq!(shape.confidence, 1.0);
    // Not both in contact: no class, not guessed.
    let g = grasps(&feed_fingers(&mut e, T0 + 20 * MS, 2, 0.41, 1.0));
    assert_eq!(g[0].shape, None);
}

#[test]
fn the_grasp_class_follows_the_features_averaged_over_the_grasp_and_restarts_after_a_release() {
    let cal = ModelCalibration::default();
    let features = |share: f64| -> Vec<f64> {
        let r: Vec<f64> = finger_resistances(P.into(), share)
            .iter()
            .enumerate()
            .map(|(i, &r)| normalised_resistance(r.into(), i, &cal.finger).unwrap())
            .collect();
        [r.clone(), r].concat()
    };
    let train = vec![
        (features(0.4), ShapeClass::Square),
        (features(0.8), ShapeClass::Circle),
    ];
    let class_of_last = |tau_s: f64| {
        let mut e = engine(GRIPPER);
        let model = ShapeClassifier::train(&train, 1)
            .unwrap()
            .with_feature_smoothing(tau_s)
            .unwrap();
        e.set_classifier(Some(model));
        // A square held for 200 ms, then one sample that looks like a circle.
        for i in 0..10 {
            feed_fingers(&mut e, T0 + i * 20 * MS, i + 1, 0.4, 0.4);
        }
        let g = grasps(&feed_fingers(&mut e, T0 + 200 * MS, 11, 0.8, 0.8));
        let outlier = g[0].shape.expect("classified").class;
        // Finger b lets go, then both touch the circle: classified anew.
        feed_fingers(&mut e, T0 + 220 * MS, 12, 0.8, 1.0);
        let g = grasps(&feed_fingers(&mut e, T0 + 240 * MS, 13, 0.8, 0.8));
        (outlier, g[0].shape.expect("classified").class)
    };
    assert_eq!(
        class_of_last(0.2),
        (ShapeClass::Square, ShapeClass::Circle),
        "averaged over 0.2 s, one odd sample does not change the class"
    );
    assert_eq!(
        class_of_last(0.0),
        (ShapeClass::Circle, ShapeClass::Circle),
        "each sample on its own"
    );
}

/// Resistances of a finger whose segment i bends `shares[i]` of its free bend.
fn held_back_resistances(shares: [f64; 3]) -> Vec<f32> {
    use softmesh_fusion::model::finger::{pressure_arc, resistance_ratio_from_stretch};
    let cal = ModelCalibration::default().finger;
    let free = pressure_arc(P.into(), &cal).unwrap();
    let l0 = cal.segment_rest_length_m();
    cal.segments
        .iter()
        .zip(shares)
        .map(|(seg, share)| {
            let bottom = 1.0 + cal.axial_strain_per_pa * f64::from(P);
            let stretch = bottom + share * free.bend_rad * cal.constraint_thickness_m / l0;
            (resistance_ratio_from_stretch(stretch, seg.gamma) * seg.r0_ohm + seg.lead_ohm) as f32
        })
        .collect()
}

#[test]
fn the_contact_is_placed_on_the_fingers_recent_samples_but_touch_and_release_are_each_samples_own()
{
    // Held back as by a force near the tip (segment 3), then one sample
    // whose pattern alone points to the middle segment.
    let tip = [0.4, 0.67, 0.93];
    let middle = [0.4, 0.88, 1.0];
    let cal = ModelCalibration::default();
    let own_contact = |shares: [f64; 3]| {
        let ratios: Vec<f64> = held_back_resistances(shares)
            .iter()
            .enumerate()
            .map(|(i, &r)| normalised_resistance(r.into(), i, &cal.finger).unwrap())
            .collect();
        estimate_finger(P.into(), &ratios, &cal.finger)
            .unwrap()
            .contact
    };
    assert_eq!(own_contact(tip).map(|c| c.segment), Some(2));
    assert_eq!(own_contact(middle).map(|c| c.segment), Some(1));
    let mut e = engine(GRIPPER);
    let contact_of = |e: &mut FusionEngine, i: u64, shares: [f64; 3]| {
        let sample = finger(
            "gripper.finger_a",
            T0 + i * 20 * MS,
            i + 1,
            P,
            held_back_resistances(shares),
        );
        e.ingest_resistance("gripper", "finger_a", &sample);
        let out = poll(e, T0 + i * 20 * MS);
        match of_kind(&out, "gripper.finger_a", FusedKind::Contact)[0] {
            FusedMessage::Contact(c) => c.contact_segment,
            _ => unreachable!(),
        }
    };
    for i in 0..10 {
        assert_eq!(contact_of(&mut e, i, tip), Some(2));
    }
    assert_eq!(
        contact_of(&mut e, 10, middle),
        Some(2),
        "placed on the average"
    );
    // A release is seen at once, whatever the average.
    assert_eq!(contact_of(&mut e, 11, [1.0; 3]), None);
}

#[test]
fn fingers_beyond_max_skew_do_not_form_a_grasp() {
    let mut e = engine(GRIPPER);
    let a = finger(
        "gripper.finger_a",
        T0,
        1,
        P,
        finger_resistances(P.into(), 0.4),
    );
    let b = finger(
        "gripper.finger_b",
        T0 + 25 * MS,
        1,
        P,
        finger_resistances(P.into(), 0.4),
    );
    e.ingest_resistance("gripper", "finger_a", &a);
    e.ingest_resistance("gripper", "finger_b", &b);
    assert!(grasps(&poll(&mut e, T0 + 25 * MS)).is_empty());
}

#[test]
fn fingers_of_one_board_pair_by_row_even_when_rows_share_a_stamp_and_arrive_crossed() {
    // Two rows read in one chunk (one host stamp), their finger streams
    // interleaved as two forwarders deliver them: a1 a2 b1 b2.
    let mut e = engine(GRIPPER);
    let row = |sequence: u64, share: f64| {
        finger(
            "board",
            T0,
            sequence,
            P,
            finger_resistances(P.into(), share),
        )
    };
    let (a1, a2) = (row(1, 0.4), row(2, 0.6));
    let (b1, b2) = (row(1, 0.4), row(2, 0.6));
    for (side, s) in [("finger_a", &a1), ("finger_a", &a2), ("finger_b", &b1)] {
        assert_eq!(e.ingest_resistance("gripper", side, s), Ingest::Accepted);
    }
    let first = grasps(&poll(&mut e, T0));
    assert_eq!(
        first.len(),
        1,
        "row 1 pairs when its b comes, a of row 2 waits"
    );
    let sequences: Vec<u64> = first[0].inputs.iter().map(|i| i.sequence).collect();
    assert_eq!(sequences, [1, 1], "a of row 2 never pairs with b of row 1");
    e.ingest_resistance("gripper", "finger_b", &b2);
    let second = grasps(&poll(&mut e, T0));
    assert_eq!(second.len(), 1);
    let sequences: Vec<u64> = second[0].inputs.iter().map(|i| i.sequence).collect();
    assert_eq!(sequences, [2, 2], "one row");
    assert_eq!(e.stats().fused.grasp_unpaired, 0);
}

#[test]
fn a_row_whose_other_finger_never_comes_is_dropped_and_counted_when_a_later_row_pairs() {
    let mut e = engine(GRIPPER);
    let row = |sequence: u64| {
        finger(
            "board",
            T0 + sequence * 10 * MS,
            sequence,
            P,
            finger_resistances(P.into(), 0.5),
        )
    };
    // Finger b of row 2 was lost; a runs ahead by three rows.
    for s in [1, 2, 3, 4] {
        e.ingest_resistance("gripper", "finger_a", &row(s));
    }
    for s in [1, 3, 4] {
        e.ingest_resistance("gripper", "finger_b", &row(s));
    }
    let rows: Vec<Vec<u64>> = grasps(&poll(&mut e, T0 + 50 * MS))
        .iter()
        .map(|g| g.inputs.iter().map(|i| i.sequence).collect())
        .collect();
    assert_eq!(rows, [[1, 1], [3, 3], [4, 4]], "each grasp from one row");
    assert_eq!(e.stats().fused.grasp_unpaired, 1, "a of row 2");
}

#[test]
fn an_open_or_shorted_segment_sensor_is_refused_not_fused() {
    for (scale, what) in [(50_000.0_f32, "open"), (0.01, "shorted")] {
        let mut e = engine(GRIPPER);
        let mut r = finger_resistances(P.into(), 1.0);
        r[0] *= scale;
        let s = finger("gripper.finger_a", T0, 1, P, r);
        match e.ingest_resistance("gripper", "finger_a", &s) {
            Ingest::Invalid(reason) => assert!(reason.contains(what), "{reason}"),
            other => panic!("{other:?}"),
        }
        assert!(poll(&mut e, T0).is_empty(), "no shape, no contact");
        assert_eq!(e.stats().streams[0].implausible, 1);
    }
}

#[test]
fn one_grasp_per_pair_of_new_finger_samples() {
    let mut e = engine(GRIPPER);
    feed_fingers(&mut e, T0, 1, 0.4, 0.4);
    // A second finger_a sample alone does not repeat the grasp.
    let a = finger(
        "gripper.finger_a",
        T0 + 5 * MS,
        2,
        P,
        finger_resistances(P.into(), 0.4),
    );
    e.ingest_resistance("gripper", "finger_a", &a);
    assert!(grasps(&poll(&mut e, T0 + 5 * MS)).is_empty());
    assert_eq!(e.stats().fused.grasp, 1);
}

#[test]
fn a_wrong_segment_count_or_flagged_sample_is_invalid() {
    let mut e = engine(GRIPPER);
    let short = finger("gripper.finger_a", T0, 1, P, vec![2.0, 2.0]);
    assert!(matches!(
        e.ingest_resistance("gripper", "finger_a", &short),
        Ingest::Invalid(_)
    ));
    let mut flagged = finger(
        "gripper.finger_a",
        T0,
        2,
        P,
        finger_resistances(P.into(), 0.4),
    );
    flagged.status = SampleStatus::SENSOR_FAULT;
    assert!(matches!(
        e.ingest_resistance("gripper", "finger_a", &flagged),
        Ingest::Invalid(_)
    ));
    assert!(poll(&mut e, T0).is_empty());
    assert_eq!(e.stats().streams[0].bad, 2);
}

#[test]
fn an_actuator_sample_on_a_finger_stream_is_refused() {
    let mut e = engine(GRIPPER);
    let s = actuator("gripper.finger_a", T0, 1, 0.0, 0.05);
    assert!(matches!(
        e.ingest_actuator("gripper", "finger_a", &s),
        Ingest::Invalid(_)
    ));
}

#[test]
fn each_finger_is_normalised_with_its_own_segment_sensors() {
    // finger_a's sensors have R0 = 2.2 Ω, finger_b keeps the default 2 Ω:
    // the same 2.2 Ω reading is unstretched on a and stretched on b.
    let mut calibration = ModelCalibration::default();
    let mut tared = calibration.finger.segments.clone();
    for s in &mut tared {
        s.r0_ohm = 2.2;
    }
    calibration.finger_sensors.insert("finger_a".into(), tared);
    let mut e = FusionEngine::new(config(GRIPPER), calibration).unwrap();
    for (sensor, t) in [("finger_a", T0), ("finger_b", T0 + MS)] {
        let sample = finger(sensor, t, 1, 0.0, vec![2.2; 3]);
        assert_eq!(
            e.ingest_resistance("gripper", sensor, &sample),
            Ingest::Accepted
        );
    }
    let out = poll(&mut e, T0 + MS);
    let curvature = |device: &str| match of_kind(&out, device, FusedKind::Shape)[0] {
        FusedMessage::Shape(s) => s.segments[0].resistance_curvature_per_m,
        _ => unreachable!(),
    };
    // f32 readings: 2.2 is 2.2 + 5e-8, a curvature of a few µm⁻¹.
    let a = curvature("gripper.finger_a");
    assert!(a.abs() < 1e-4, "finger_a curvature {a}");
    let b = curvature("gripper.finger_b");
    assert!(b > 1.0, "finger_b curvature {b}");
}
