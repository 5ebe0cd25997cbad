//! The `paper` preset's loads: the demo robot under loads of the size the
//! OSPJ paper calibrated against (about ±20 N axial, ±0.5 N·m bending), so
//! that a normalised error is taken over a range like the paper's, not the
//! demo's few newtons.

use super::scenario::LoadEvent;

/// One load on `joint` repeating every 30 s.
fn load(joint: &str, start_s: f64, duration_s: f64, wrench: [f64; 3]) -> LoadEvent {
    LoadEvent {
        joint: joint.into(),
        start_s,
        duration_s,
        ramp_s: 0.8,
        force_z_n: wrench[0],
        torque_x_nm: wrench[1],
        torque_y_nm: wrench[2],
        every_s: Some(30.0),
    }
}

/// Paper-like loads on the first and last of `joints` joints: each of
/// F_z = ±20 N, T_x = ±0.5 N·m and T_y = ±0.5 N·m alone and in pairs,
/// within a 30 s cycle.
pub fn paper_loads(joints: usize) -> Vec<LoadEvent> {
    let last = format!("j{joints}");
    vec![
        load("j1", 2.0, 3.0, [20.0, 0.0, 0.0]),
        load("j1", 8.0, 3.0, [-18.0, 0.0, 0.0]),
        load("j1", 14.0, 3.0, [0.0, 0.5, 0.0]),
        load("j1", 20.0, 3.0, [10.0, 0.0, -0.5]),
        load("j1", 25.5, 2.5, [-10.0, -0.4, 0.3]),
        load(&last, 4.0, 3.0, [15.0, 0.0, 0.45]),
        load(&last, 11.0, 3.0, [0.0, -0.5, 0.0]),
        load(&last, 17.0, 3.0, [-20.0, 0.0, 0.0]),
        load(&last, 23.0, 3.0, [8.0, 0.3, -0.4]),
    ]
}
