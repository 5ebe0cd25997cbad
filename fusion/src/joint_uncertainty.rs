//! Standard deviations of a joint's pose and wrench from those of its
//! readings and calibration: first-order propagation through the models
//! (numerical Jacobians), each actuator's chord, pressure and stiffness
//! errors taken as independent. Pure.

use crate::model::joint::{
    configuration_from_chords_into, joint_wrench_of_actuators, plate_position, JointWrench,
};
use crate::model::{ActuatorCalibration, JointGeometry};

/// Most actuators of a joint: the perturbed copies stay on the stack.
const MAX: usize = JointGeometry::MAX_ACTUATORS;

/// Chord step of the numerical Jacobian [m] (the chord noise is ~0.5 mm).
const CHORD_STEP_M: f64 = 1e-6;
/// Pressure step of the numerical Jacobian [Pa] (the model is linear in it).
const PRESSURE_STEP_PA: f64 = 1.0;

/// The uncertainty of one actuator's inputs to the models.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ActuatorSpread {
    /// Chord standard deviation [m].
    pub chord_std_m: f64,
    /// Pressure standard deviation [Pa].
    pub pressure_std_pa: f64,
    /// Relative standard deviation of the stiffness polynomial.
    pub stiffness_std_fraction: f64,
}

/// Standard deviations of a pose and wrench.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct JointStd {
    /// Of the top-plate position, per axis [m].
    pub position_m: [f64; 3],
    pub force_z_n: f64,
    pub torque_x_nm: f64,
    pub torque_y_nm: f64,
}

#[derive(Debug, Clone, Copy, Default)]
struct Variances {
    position: [f64; 3],
    wrench: [f64; 3],
}

impl Variances {
    fn add_position(&mut self, base: &[f64; 3], moved: &[f64; 3], scale: f64) {
        for ((var, m), b) in self.position.iter_mut().zip(moved).zip(base) {
            *var += ((m - b) * scale).powi(2);
        }
    }

    fn add_wrench(&mut self, base: &JointWrench, moved: &JointWrench, scale: f64) {
        let d = [
            moved.force_z_n - base.force_z_n,
            moved.torque_x_nm - base.torque_x_nm,
            moved.torque_y_nm - base.torque_y_nm,
        ];
        for (var, d) in self.wrench.iter_mut().zip(d) {
            *var += (d * scale).powi(2);
        }
    }

    fn std(&self) -> JointStd {
        let root = |v: f64| if v.is_finite() { v.sqrt() } else { 0.0 };
        JointStd {
            position_m: self.position.map(root),
            force_z_n: root(self.wrench[0]),
            torque_x_nm: root(self.wrench[1]),
            torque_y_nm: root(self.wrench[2]),
        }
    }
}

/// Position and (with pressures) wrench at these chords; `None` where the
/// model refuses them.
fn evaluate(
    chords: &[f64],
    pressures: Option<&[f64]>,
    geometry: &JointGeometry,
    actuators: &[ActuatorCalibration],
) -> Option<([f64; 3], Option<JointWrench>)> {
    let mut arcs = [0.0; MAX];
    let config = configuration_from_chords_into(chords, geometry, &mut arcs).ok()?;
    let arcs = &arcs[..chords.len()];
    let position: [f64; 3] = plate_position(&config).into();
    let wrench = pressures
        .and_then(|p| joint_wrench_of_actuators(&config, arcs, p, geometry, actuators).ok());
    Some((position, wrench))
}

/// The standard deviations of pose and wrench at `chords` and `pressures`
/// (`None`: no wrench, its deviations are 0). A perturbation the model
/// refuses (at its range limit) adds nothing.
pub fn propagate(
    chords: &[f64],
    pressures: Option<&[f64]>,
    spread: &[ActuatorSpread],
    geometry: &JointGeometry,
    actuators: &[ActuatorCalibration],
) -> JointStd {
    let Some((position, wrench)) = evaluate(chords, pressures, geometry, actuators) else {
        return JointStd::default();
    };
    let mut var = Variances::default();
    // On the stack: the perturbed copies allocate nothing.
    let n = chords.len();
    if n > MAX || actuators.len() > MAX || pressures.is_some_and(|p| p.len() > MAX) {
        return JointStd::default();
    }
    let mut moved = [0.0; MAX];
    moved[..n].copy_from_slice(chords);
    let moved_chords = &mut moved[..n];
    for (i, s) in spread.iter().enumerate().take(chords.len()) {
        moved_chords[i] += CHORD_STEP_M;
        if let Some((p, w)) = evaluate(moved_chords, pressures, geometry, actuators) {
            let scale = s.chord_std_m / CHORD_STEP_M;
            var.add_position(&position, &p, scale);
            if let (Some(base), Some(w)) = (&wrench, &w) {
                var.add_wrench(base, w, scale);
            }
        }
        moved_chords[i] = chords[i];
    }
    let (Some(base), Some(pressures)) = (wrench, pressures) else {
        return var.std();
    };
    let mut moved = [0.0; MAX];
    moved[..pressures.len()].copy_from_slice(pressures);
    let moved_pressures = &mut moved[..pressures.len()];
    let mut moved_calibrations = [ActuatorCalibration::default(); MAX];
    moved_calibrations[..actuators.len()].copy_from_slice(actuators);
    let moved_actuators = &mut moved_calibrations[..actuators.len()];
    for (i, s) in spread.iter().enumerate().take(pressures.len()) {
        moved_pressures[i] += PRESSURE_STEP_PA;
        if let Some((_, Some(w))) = evaluate(chords, Some(moved_pressures), geometry, actuators) {
            var.add_wrench(&base, &w, s.pressure_std_pa / PRESSURE_STEP_PA);
        }
        moved_pressures[i] = pressures[i];
        if s.stiffness_std_fraction > 0.0 {
            let original = moved_actuators[i];
            moved_actuators[i].stiffness_n_per_mm = original
                .stiffness_n_per_mm
                .map(|c| c * (1.0 + s.stiffness_std_fraction));
            if let Some((_, Some(w))) = evaluate(chords, Some(pressures), geometry, moved_actuators)
            {
                var.add_wrench(&base, &w, 1.0);
            }
            moved_actuators[i] = original;
        }
    }
    var.std()
}

/// Output change per unit change of one input: position [3] then wrench [3].
type Sensitivity = [f64; 6];

fn sensitivity(
    base: &([f64; 3], Option<JointWrench>),
    moved: Option<([f64; 3], Option<JointWrench>)>,
    step: f64,
) -> Sensitivity {
    let mut s = [0.0; 6];
    let Some((p, w)) = moved else {
        return s;
    };
    for k in 0..3 {
        s[k] = (p[k] - base.0[k]) / step;
    }
    if let (Some(b), Some(w)) = (&base.1, &w) {
        s[3] = (w.force_z_n - b.force_z_n) / step;
        s[4] = (w.torque_x_nm - b.torque_x_nm) / step;
        s[5] = (w.torque_y_nm - b.torque_y_nm) / step;
    }
    s
}

/// Σᵢⱼ Jᵢ·C[i,j]·Jⱼ per output.
fn quadratic_form(jacobian: &[Sensitivity], covariance: &[f64], var: &mut [f64; 6]) {
    let n = jacobian.len();
    for i in 0..n {
        for j in 0..n {
            let c = covariance[i * n + j];
            if c == 0.0 || !c.is_finite() {
                continue;
            }
            for k in 0..6 {
                var[k] += jacobian[i][k] * c * jacobian[j][k];
            }
        }
    }
}

/// [`propagate`] for readings whose errors are correlated across
/// actuators (a joint-level filter's): `chord_covariance` and
/// `pressure_covariance` are n × n, row-major; the stiffness errors stay
/// independent per actuator.
pub fn propagate_covariance(
    chords: &[f64],
    chord_covariance: &[f64],
    pressures: Option<(&[f64], &[f64])>,
    stiffness_std_fraction: &[f64],
    geometry: &JointGeometry,
    actuators: &[ActuatorCalibration],
) -> JointStd {
    let n = chords.len();
    let p = pressures.map(|(p, _)| p);
    let Some(base) = evaluate(chords, p, geometry, actuators) else {
        return JointStd::default();
    };
    if chord_covariance.len() != n * n || n > MAX || actuators.len() < n {
        return JointStd::default();
    }
    // The perturbed copies live on the stack: no allocation per update.
    let mut moved = [0.0; MAX];
    moved[..n].copy_from_slice(chords);
    let mut chord_j = [[0.0; 6]; MAX];
    for (i, j) in chord_j.iter_mut().enumerate().take(n) {
        moved[i] += CHORD_STEP_M;
        *j = sensitivity(
            &base,
            evaluate(&moved[..n], p, geometry, actuators),
            CHORD_STEP_M,
        );
        moved[i] = chords[i];
    }
    let mut var = [0.0; 6];
    quadratic_form(&chord_j[..n], chord_covariance, &mut var);
    if let (Some(_), Some((pressures, covariance))) = (&base.1, pressures) {
        if covariance.len() == n * n && pressures.len() == n {
            let mut moved = [0.0; MAX];
            moved[..n].copy_from_slice(pressures);
            let mut pressure_j = [[0.0; 6]; MAX];
            for (i, j) in pressure_j.iter_mut().enumerate().take(n) {
                moved[i] += PRESSURE_STEP_PA;
                *j = sensitivity(
                    &base,
                    evaluate(chords, Some(&moved[..n]), geometry, actuators),
                    PRESSURE_STEP_PA,
                );
                moved[i] = pressures[i];
            }
            quadratic_form(&pressure_j[..n], covariance, &mut var);
            let mut moved_actuators = [ActuatorCalibration::default(); MAX];
            moved_actuators[..n].copy_from_slice(&actuators[..n]);
            for (i, &fraction) in stiffness_std_fraction.iter().enumerate().take(n) {
                if fraction > 0.0 {
                    let original = moved_actuators[i];
                    moved_actuators[i].stiffness_n_per_mm =
                        original.stiffness_n_per_mm.map(|c| c * (1.0 + fraction));
                    let s = sensitivity(
                        &base,
                        evaluate(chords, Some(pressures), geometry, &moved_actuators[..n]),
                        1.0,
                    );
                    for k in 3..6 {
                        var[k] += s[k] * s[k];
                    }
                    moved_actuators[i] = original;
                }
            }
        }
    }
    let root = |v: f64| {
        if v.is_finite() {
            v.max(0.0).sqrt()
        } else {
            0.0
        }
    };
    JointStd {
        position_m: [root(var[0]), root(var[1]), root(var[2])],
        force_z_n: root(var[3]),
        torque_x_nm: root(var[4]),
        torque_y_nm: root(var[5]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn joint() -> (JointGeometry, Vec<ActuatorCalibration>) {
        (
            JointGeometry::default(),
            vec![ActuatorCalibration::default(); 4],
        )
    }

    #[test]
    fn no_spread_gives_zero_deviations() {
        let (g, a) = joint();
        let s = propagate(
            &[0.05, 0.051, 0.052, 0.051],
            Some(&[20e3; 4]),
            &[ActuatorSpread::default(); 4],
            &g,
            &a,
        );
        assert_eq!(s, JointStd::default());
    }

    #[test]
    fn pressure_spread_gives_the_area_force_in_fz() {
        // F_z = Σ f(β)·A·p_i − ...: at β = 0 each pressure's σ adds
        // f(0)·A·σ in quadrature.
        let (g, a) = joint();
        let sigma = 100.0;
        let spread = [ActuatorSpread {
            pressure_std_pa: sigma,
            ..ActuatorSpread::default()
        }; 4];
        let s = propagate(&[0.05; 4], Some(&[20e3; 4]), &spread, &g, &a);
        let area = crate::model::joint::effective_area(&a[0]);
        let expected = 2.0 * 0.971 * area * sigma;
        assert!(
            (s.force_z_n - expected).abs() < 1e-6 * expected,
            "{} vs {expected}",
            s.force_z_n
        );
        assert_eq!(s.position_m, [0.0; 3]);
    }

    #[test]
    fn chord_spread_moves_the_axial_position_by_its_mean() {
        // Straight joint: z = mean chord, so σ_z = σ/√n·... = σ/2 for four.
        let (g, a) = joint();
        let spread = [ActuatorSpread {
            chord_std_m: 0.0005,
            ..ActuatorSpread::default()
        }; 4];
        let s = propagate(&[0.05; 4], None, &spread, &g, &a);
        assert!(
            (s.position_m[2] - 0.00025).abs() < 1e-8,
            "{:?}",
            s.position_m
        );
        assert_eq!(s.force_z_n, 0.0, "no pressures, no wrench deviation");
    }
}
