//! The documented calibration file and the strictness of its parser.

use softmesh_fusion::calibration_file::{parse_calibration, CalibrationFileError};
use softmesh_fusion::model::ModelCalibration;

const EXAMPLE: &str = include_str!("../../../deploy/calibration.toml");

#[test]
fn documented_example_parses_to_the_defaults() {
    let parsed = parse_calibration(EXAMPLE).expect("deploy/calibration.toml must parse");
    assert_eq!(parsed, ModelCalibration::default());
}

#[test]
fn empty_file_means_all_defaults() {
    assert_eq!(parse_calibration("").unwrap(), ModelCalibration::default());
}

#[test]
fn unknown_key_is_rejected_with_its_name() {
    let err = parse_calibration("[finger]\nlenght_m = 0.1\n").unwrap_err();
    assert!(matches!(err, CalibrationFileError::Syntax(_)));
    assert!(err.to_string().contains("lenght_m"), "{err}");
}

#[test]
fn out_of_range_value_is_rejected_with_its_key() {
    let err = parse_calibration("[finger]\ngamma = 0.2\n").unwrap_err();
    assert!(matches!(err, CalibrationFileError::Range(_)));
    assert!(err.to_string().contains("gamma"), "{err}");
    let err = parse_calibration("[joint]\nactuators = 2\n").unwrap_err();
    assert!(err.to_string().contains("actuators"), "{err}");
}

#[test]
fn per_segment_tables_set_the_segment_count_and_override_defaults() {
    let text = "[finger]\ngamma = 0.8\n[[finger.segment]]\nr0_ohm = 3.0\n[[finger.segment]]\ngamma = 0.95\n";
    let cal = parse_calibration(text).unwrap();
    assert_eq!(cal.finger.segment_count(), 2);
    assert_eq!(
        (cal.finger.segments[0].r0_ohm, cal.finger.segments[0].gamma),
        (3.0, 0.8)
    );
    assert_eq!(cal.finger.segments[1].gamma, 0.95);
    assert!(parse_calibration("[finger]\nsegments = 3\n[[finger.segment]]\n").is_err());
}

#[test]
fn written_calibration_reads_back_identically() {
    use softmesh_fusion::calibration_file::CalibrationFile;
    let file = CalibrationFile::from_toml_str(EXAMPLE).unwrap();
    let text = file.to_toml_string().unwrap();
    assert_eq!(CalibrationFile::from_toml_str(&text).unwrap(), file);
}

#[test]
fn each_finger_can_have_its_own_segment_sensors() {
    let text = "[[finger.sensor]]\nname = \"finger_a\"\nr0_ohm = [2.1, 2.0, 1.9]\n";
    let cal = parse_calibration(text).unwrap();
    let a = cal.finger_for("finger_a");
    assert_eq!(
        a.segments.iter().map(|s| s.r0_ohm).collect::<Vec<_>>(),
        [2.1, 2.0, 1.9]
    );
    assert_eq!(
        a.segments[0].gamma, 0.9,
        "unset keys keep the finger defaults"
    );
    assert_eq!(
        *cal.finger_for("finger_b"),
        cal.finger,
        "an unlisted finger uses the defaults"
    );
    let err =
        parse_calibration("[[finger.sensor]]\nname = \"finger_a\"\nr0_ohm = [2.1]\n").unwrap_err();
    assert!(err.to_string().contains("3 segments"), "{err}");
}

#[test]
fn free_bending_curves_and_noise_levels_are_read_per_segment_and_per_finger() {
    let text = "[finger]\nheld_back_sigmas = 2.5\nresistance_noise_ohm = 0.0002\n\
                axial_strain_per_pa = 0.0\n\
                [[finger.sensor]]\nname = \"finger_a\"\n\
                free_bend_gain = [0.95, 1.1, 0.97]\nfree_bend_quadratic_m = [0.0, -0.01, 0.002]\n";
    let cal = parse_calibration(text).unwrap();
    assert_eq!(cal.finger.held_back_sigmas, 2.5);
    assert_eq!(cal.finger.resistance_noise_ohm, 0.0002);
    assert_eq!(cal.finger.axial_strain_per_pa, 0.0);
    let a = cal.finger_for("finger_a");
    let gains: Vec<f64> = a.segments.iter().map(|s| s.free_bend_gain).collect();
    assert_eq!(gains, [0.95, 1.1, 0.97]);
    assert_eq!(a.segments[1].free_bend_quadratic_m, -0.01);
    // Another finger keeps the PVC model itself.
    assert_eq!(cal.finger_for("finger_b").segments[0].free_bend_gain, 1.0);
    assert!(parse_calibration("[[finger.segment]]\nfree_bend_gain = 0.0\n").is_err());
    assert!(parse_calibration("[finger]\nheld_back_sigmas = -1.0\n").is_err());
}
