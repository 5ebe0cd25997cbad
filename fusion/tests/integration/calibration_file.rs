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

#[test]
fn a_joint_can_list_each_actuators_own_stiffness_area_offset_and_noise() {
    let text = r#"
[actuator]
stiffness_n_per_mm = [2.7, 0.05, 0.0005]
[[actuator.joint]]
device = "j1"
stiffness_n_per_mm = [[2.5, 0.05, 0.0005], [2.6, 0.05, 0.0005], [2.8, 0.05, 0.0005], [2.9, 0.05, 0.0005]]
stiffness_std_fraction = [0.01, 0.01, 0.02, 0.02]
effective_area_m2 = [1.0e-3, 1.01e-3, 1.02e-3, 1.03e-3]
range_offset_m = [0.0, 0.0005, -0.0005, 0.0]
pressure_noise_pa = [100.0, 150.0, 200.0, 250.0]
[estimator]
range_noise_m = 0.0004
"#;
    let cal = parse_calibration(text).unwrap();
    let j1 = cal.actuators_for("j1");
    assert_eq!(j1.len(), 4);
    assert_eq!(j1[2].actuator.stiffness_n_per_mm, [2.8, 0.05, 0.0005]);
    assert_eq!(j1[1].actuator.effective_area_m2, Some(1.01e-3));
    assert_eq!(j1[2].range_offset_m, -0.0005);
    assert_eq!(j1[3].noise.pressure_noise_pa, 250.0);
    assert_eq!(j1[3].noise.range_noise_m, 0.0004, "unlisted: [estimator]'s");
    assert_eq!(j1[3].stiffness_std_fraction, 0.02);
    // A joint not listed shares [actuator] and [estimator].
    let j2 = cal.actuators_for("j2");
    assert_eq!(j2.len(), 4);
    assert_eq!(j2[0].actuator, cal.actuator);
    assert_eq!(j2[0].noise, cal.estimator);
    assert_eq!(j2[0].range_offset_m, 0.0);
}

#[test]
fn a_single_actuator_file_still_loads_and_per_actuator_lists_are_checked() {
    let old = "[actuator]\nstiffness_n_per_mm = [2.7148, 0.0511, 0.0005]\n";
    let cal = parse_calibration(old).unwrap();
    assert!(cal.joint_actuators.is_empty());
    assert_eq!(cal.actuators_for("j1")[3].actuator, cal.actuator);
    let short = "[[actuator.joint]]\ndevice = \"j1\"\nrange_offset_m = [0.0, 0.0]\n";
    let err = parse_calibration(short).unwrap_err().to_string();
    assert!(
        err.contains("range_offset_m has 2 values for 4 actuators"),
        "{err}"
    );
    let twice = "[[actuator.joint]]\ndevice = \"j1\"\n[[actuator.joint]]\ndevice = \"j1\"\n";
    assert!(parse_calibration(twice).is_err());
    let negative = "[estimator]\npressure_noise_pa = -1.0\n";
    assert!(parse_calibration(negative).is_err());
}
