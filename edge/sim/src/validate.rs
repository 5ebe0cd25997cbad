//! Range checks of the manipulator and gripper parts of a scenario.

use softmesh_schema::keys::validate_segment;

use super::joint::ACTUATORS;
use super::scenario::{
    invalid, positive, within, GripperScenario, JointScenario, LoadEvent, ManipulatorScenario,
    PressureProgram, ScenarioError,
};

/// Largest number of joints (36 CAN nodes / 4 actuators).
const MAX_JOINTS: usize = 9;
/// Highest CAN node of a board.
const MAX_NODE: u8 = 36;

/// Checks a manipulator: joints, node ranges, programs, loads, sensors.
pub(crate) fn manipulator(m: &ManipulatorScenario) -> Result<(), ScenarioError> {
    name("manipulator.device", &m.device)?;
    within("manipulator.plate_offset_m", m.plate_offset_m, 0.0, 0.5)?;
    if m.joints.is_empty() || m.joints.len() > MAX_JOINTS {
        return Err(invalid(
            "manipulator.joints",
            format!("needs 1..={MAX_JOINTS} joints, got {}", m.joints.len()),
        ));
    }
    let mut nodes = Vec::new();
    for (j, joint_scenario) in m.joints.iter().enumerate() {
        joint(&format!("manipulator.joints[{j}]"), joint_scenario)?;
        nodes.extend((0..ACTUATORS as u8).map(|i| joint_scenario.first_node + i));
    }
    let count = nodes.len();
    nodes.sort_unstable();
    nodes.dedup();
    if nodes.len() != count {
        return Err(invalid("manipulator.joints", "two joints share a CAN node"));
    }
    let mut devices: Vec<&str> = m.joints.iter().map(|j| j.device.as_str()).collect();
    devices.sort_unstable();
    devices.dedup();
    if devices.len() != m.joints.len() {
        return Err(invalid(
            "manipulator.joints",
            "two joints share a device name",
        ));
    }
    for (k, load_event) in m.loads.iter().enumerate() {
        load(&format!("manipulator.loads[{k}]"), load_event, &devices)?;
    }
    let s = &m.sensors;
    within("manipulator.sensors.valve_lag_s", s.valve_lag_s, 0.0, 10.0)?;
    within(
        "manipulator.sensors.pressure_lag_s",
        s.pressure_lag_s,
        0.0,
        10.0,
    )?;
    within(
        "manipulator.sensors.pressure_noise_kpa",
        s.pressure_noise_kpa,
        0.0,
        10.0,
    )?;
    within("manipulator.sensors.range_lag_s", s.range_lag_s, 0.0, 10.0)?;
    within(
        "manipulator.sensors.range_noise_mm",
        s.range_noise_mm,
        0.0,
        10.0,
    )?;
    within(
        "manipulator.sensors.range_resolution_mm",
        s.range_resolution_mm,
        0.0,
        10.0,
    )?;
    within(
        "manipulator.sensors.beam_tilt_rad",
        s.beam_tilt_rad,
        0.0,
        0.1,
    )
}

fn joint(field: &str, j: &JointScenario) -> Result<(), ScenarioError> {
    name(&format!("{field}.device"), &j.device)?;
    let last = j.first_node.saturating_add(ACTUATORS as u8 - 1);
    if j.first_node == 0 || last > MAX_NODE {
        return Err(invalid(
            format!("{field}.first_node"),
            format!(
                "nodes {}..={last} must lie within 1..={MAX_NODE}",
                j.first_node
            ),
        ));
    }
    within(
        &format!("{field}.pitch_diameter_m"),
        j.pitch_diameter_m,
        0.01,
        0.5,
    )?;
    within(
        &format!("{field}.rest_length_m"),
        j.rest_length_m,
        0.01,
        0.5,
    )?;
    within(
        &format!("{field}.stiffness_spread"),
        j.stiffness_spread,
        0.0,
        0.5,
    )?;
    within(
        &format!("{field}.bend_nonuniformity"),
        j.bend_nonuniformity,
        0.0,
        0.9,
    )?;
    within(
        &format!("{field}.range_offset_mm"),
        j.range_offset_mm,
        -20.0,
        20.0,
    )?;
    within(
        &format!("{field}.range_offset_spread_mm"),
        j.range_offset_spread_mm,
        0.0,
        10.0,
    )?;
    if j.actuators.len() != ACTUATORS {
        return Err(invalid(
            format!("{field}.actuators"),
            format!(
                "needs {ACTUATORS} pressure programs, got {}",
                j.actuators.len()
            ),
        ));
    }
    for (i, program) in j.actuators.iter().enumerate() {
        pressure(&format!("{field}.actuators[{i}]"), program)?;
    }
    Ok(())
}

fn pressure(field: &str, p: &PressureProgram) -> Result<(), ScenarioError> {
    within(&format!("{field}.min_kpa"), p.min_kpa, -60.0, 60.0)?;
    within(&format!("{field}.max_kpa"), p.max_kpa, p.min_kpa, 60.0)?;
    within(&format!("{field}.mean_kpa"), p.mean_kpa, -100.0, 100.0)?;
    for (k, sine) in p.sines.iter().enumerate() {
        within(
            &format!("{field}.sines[{k}].amplitude_kpa"),
            sine.amplitude_kpa,
            -100.0,
            100.0,
        )?;
        positive(&format!("{field}.sines[{k}].period_s"), sine.period_s)?;
        within(
            &format!("{field}.sines[{k}].phase_rad"),
            sine.phase_rad,
            -1e3,
            1e3,
        )?;
    }
    Ok(())
}

fn load(field: &str, l: &LoadEvent, devices: &[&str]) -> Result<(), ScenarioError> {
    if !devices.contains(&l.joint.as_str()) {
        return Err(invalid(
            format!("{field}.joint"),
            format!("no joint named {:?}", l.joint),
        ));
    }
    within(&format!("{field}.start_s"), l.start_s, 0.0, 1e9)?;
    within(&format!("{field}.duration_s"), l.duration_s, 0.0, 1e9)?;
    within(&format!("{field}.ramp_s"), l.ramp_s, 0.0, 1e3)?;
    within(&format!("{field}.force_z_n"), l.force_z_n, -30.0, 30.0)?;
    within(&format!("{field}.torque_x_nm"), l.torque_x_nm, -1.0, 1.0)?;
    within(&format!("{field}.torque_y_nm"), l.torque_y_nm, -1.0, 1.0)?;
    if let Some(every) = l.every_s {
        within(
            &format!("{field}.every_s"),
            every,
            l.duration_s + 2.0 * l.ramp_s,
            1e9,
        )?;
    }
    Ok(())
}

/// Checks a gripper: geometry, finger build, board and grasps.
pub(crate) fn gripper(g: &GripperScenario) -> Result<(), ScenarioError> {
    name("gripper.device", &g.device)?;
    name("gripper.fingers[0]", &g.fingers[0])?;
    name("gripper.fingers[1]", &g.fingers[1])?;
    if g.fingers[0] == g.fingers[1] {
        return Err(invalid(
            "gripper.fingers",
            "the two fingers need different names",
        ));
    }
    within("gripper.finger_spacing_m", g.finger_spacing_m, 0.01, 0.5)?;
    within("gripper.inclination_rad", g.inclination_rad, -0.5, 0.5)?;
    within("gripper.contact_offset_m", g.contact_offset_m, 0.0, 0.03)?;
    let f = &g.finger;
    within("gripper.finger.length_m", f.length_m, 0.01, 0.5)?;
    if f.segments == 0 || f.segments > 16 || f.elements < f.segments || f.elements > 600 {
        return Err(invalid(
            "gripper.finger.elements",
            "needs 1..=16 segments and segments..=600 elements",
        ));
    }
    if !f.elements.is_multiple_of(f.segments) {
        return Err(invalid(
            "gripper.finger.elements",
            format!(
                "{} elements do not split into {} segments",
                f.elements, f.segments
            ),
        ));
    }
    within(
        "gripper.finger.sensor_height_m",
        f.sensor_height_m,
        1e-4,
        0.05,
    )?;
    within(
        "gripper.finger.centreline_height_m",
        f.centreline_height_m,
        f.sensor_height_m,
        0.05,
    )?;
    within(
        "gripper.finger.stiffness_variation",
        f.stiffness_variation,
        0.0,
        0.5,
    )?;
    within("gripper.finger.bend_gain", f.bend_gain, 0.0, 10.0)?;
    within("gripper.finger.r0_ohm", f.r0_ohm, 1e-3, 1e4)?;
    within("gripper.finger.r0_spread", f.r0_spread, 0.0, 0.5)?;
    within("gripper.finger.gamma", f.gamma, 0.0, 1.0)?;
    within("gripper.finger.gamma_spread", f.gamma_spread, 0.0, 0.2)?;
    within("gripper.finger.lead_ohm", f.lead_ohm, 0.0, 1e3)?;
    let s = &g.sensors;
    positive("gripper.sensors.supply_v", s.supply_v)?;
    positive("gripper.sensors.divider_ohm", s.divider_ohm)?;
    positive("gripper.sensors.gain", s.gain)?;
    within("gripper.sensors.offset_v", s.offset_v, -1e3, 1e3)?;
    positive("gripper.sensors.adc_reference_v", s.adc_reference_v)?;
    within(
        "gripper.sensors.resistance_noise_mohm",
        s.resistance_noise_mohm,
        0.0,
        1e3,
    )?;
    within(
        "gripper.sensors.pressure_noise_kpa",
        s.pressure_noise_kpa,
        0.0,
        10.0,
    )?;
    within("gripper.sensors.valve_lag_s", s.valve_lag_s, 0.0, 10.0)?;
    if g.grasps.is_empty() {
        return Err(invalid("gripper.grasps", "needs at least one grasp"));
    }
    for (k, grasp) in g.grasps.iter().enumerate() {
        let field = format!("gripper.grasps[{k}]");
        within(
            &format!("{field}.size_m"),
            grasp.size_m,
            0.005,
            g.finger_spacing_m,
        )?;
        within(
            &format!("{field}.centre_m[0]"),
            grasp.centre_m[0],
            -0.1,
            0.1,
        )?;
        within(&format!("{field}.centre_m[1]"), grasp.centre_m[1], 0.0, 0.5)?;
        within(
            &format!("{field}.orientation_rad"),
            grasp.orientation_rad,
            -10.0,
            10.0,
        )?;
        within(&format!("{field}.jitter_m"), grasp.jitter_m, 0.0, 0.01)?;
        within(
            &format!("{field}.pressure_kpa"),
            grasp.pressure_kpa,
            0.0,
            60.0,
        )?;
        for (key, value) in [
            ("approach_s", grasp.approach_s),
            ("close_s", grasp.close_s),
            ("hold_s", grasp.hold_s),
            ("open_s", grasp.open_s),
            ("clear_s", grasp.clear_s),
        ] {
            within(&format!("{field}.{key}"), value, 0.0, 1e6)?;
        }
        positive(&format!("{field} cycle length"), grasp.cycle_s())?;
    }
    Ok(())
}

fn name(field: &str, value: &str) -> Result<(), ScenarioError> {
    validate_segment("device", value).map_err(|e| invalid(field, e.to_string()))
}
