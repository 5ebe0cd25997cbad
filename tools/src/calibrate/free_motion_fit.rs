//! Per-actuator stiffness from free motion, with no force sensor.
//!
//! With nothing touching the joint its wrench is zero, so at every instant
//! the actuators' forces balance: Σ F_i = 0 and the two torques vanish
//! (MODELS.md eq 21). With each actuator's stiffness a scale s_i of the
//! base polynomial, F_i = f(β)·A·P_i − s_i·k(Δl_i)·Δl_i and
//! T_i = s_i·k(Δl_i)·d_a²·β/8, three equations per instant are linear in
//! the s_i: least squares over the run gives them. The area A is held at
//! its geometric value (free motion cannot tell area from stiffness), and
//! the pressures and chords are the joint estimator's (the sensor lag
//! undone causally, the noise filtered), as fusion will see them.
//!
//! Chord offsets are not fitted: in free motion a constant force per
//! actuator is confounded with the area's dependence on pressure and bend,
//! and on the simulated robot such a fit got the offsets' signs wrong.

use std::collections::BTreeMap;

use nalgebra::{DMatrix, DVector};
use softmesh_fusion::joint_estimator::{ChordFilter, PressureFilter};
use softmesh_fusion::model::joint::{
    actuator_direction, actuator_stiffness, attenuation, configuration_from_chords, geometric_area,
};
use softmesh_fusion::model::{ActuatorCalibration, ModelCalibration};

use super::data::{ActuatorReading, CalibrationData, TimeSeries};
use super::quality::{rms, FitQuality, Skipped};

/// Filter settling time skipped at the start of each stream [s].
const SETTLE_S: f64 = 1.0;
/// One instant in this many is used (neighbours are strongly correlated).
const EVERY: usize = 5;
/// A recorded truth force above this means the joint is loaded [N].
const LOADED_N: f64 = 0.01;
/// Fewest instants a fit needs.
const MIN_INSTANTS: usize = 50;

/// The stiffness of each actuator of one joint.
#[derive(Debug, Clone, PartialEq)]
pub struct JointStiffnessFit {
    pub device: String,
    /// Scale of the base stiffness polynomial, per actuator.
    pub scale: Vec<f64>,
    /// Its standard deviation (residual-based, instants taken as independent).
    pub scale_std: Vec<f64>,
    /// The base polynomial `[c0, c1, c2]` (N/mm, Δl in mm) the scales apply to.
    pub base_n_per_mm: [f64; 3],
    /// Residual of the balance equations [N] (torques divided by d_s/2).
    pub quality: FitQuality,
}

impl JointStiffnessFit {
    /// Actuator `i`'s polynomial.
    pub fn stiffness_n_per_mm(&self, i: usize) -> [f64; 3] {
        self.base_n_per_mm.map(|c| c * self.scale[i])
    }
}

/// One stream's estimates at its sample times: (t, chord, pressure).
fn estimates(
    stream: &TimeSeries<ActuatorReading>,
    calibration: &ModelCalibration,
    lag_s: f64,
) -> TimeSeries<(f64, f64)> {
    let mut chord = ChordFilter::new(&calibration.estimator);
    let mut pressure = PressureFilter::new(lag_s, &calibration.estimator);
    let mut out = TimeSeries::default();
    let Some(&(start, _)) = stream.points().first() else {
        return out;
    };
    for &(t, reading) in stream.points() {
        let (Some(range), Some(p)) = (reading.range_m, reading.pressure_pa) else {
            continue;
        };
        let c = chord.update(t, range);
        let p = pressure.update(t, p);
        if (t - start) as f64 * 1e-9 >= SETTLE_S {
            out.push(t, (c.value, p.value));
        }
    }
    out
}

/// The three balance equations of one instant: rows of the s_i
/// coefficients and their right-hand sides.
fn balance_rows(
    chords: &[f64],
    pressures: &[f64],
    calibration: &ModelCalibration,
) -> Option<[(Vec<f64>, f64); 3]> {
    let (config, arcs) = configuration_from_chords(chords, &calibration.joint).ok()?;
    let actuator: &ActuatorCalibration = &calibration.actuator;
    let n = arcs.len();
    let h = 0.5 * calibration.joint.pitch_diameter_m;
    let pressure_force = attenuation(config.bend_rad, actuator) * geometric_area(actuator);
    let (sin_phi, cos_phi) = config.direction_rad.sin_cos();
    let mut rows = [
        (vec![0.0; n], 0.0),
        (vec![0.0; n], 0.0),
        (vec![0.0; n], 0.0),
    ];
    for i in 0..n {
        let dl = arcs[i] - actuator.rest_length_m;
        let k = actuator_stiffness(dl, actuator);
        let spring = k * dl;
        let bending = k * actuator.diameter_m * actuator.diameter_m * config.bend_rad / 8.0;
        let a = pressure_force * pressures[i];
        let (cos, sin) = actuator_direction(i, n);
        // Σ F_i = 0, with F_i = a_i − s_i·spring_i.
        rows[0].0[i] = spring;
        rows[0].1 += a;
        // T_x / h = 0 and T_y / h = 0.
        rows[1].0[i] = sin * spring - bending * sin_phi / h;
        rows[1].1 += sin * a;
        rows[2].0[i] = cos * spring - bending * cos_phi / h;
        rows[2].1 += cos * a;
    }
    Some(rows)
}

/// Fits every joint with a full set of actuator streams.
pub fn fit_free_motion(
    data: &CalibrationData,
    calibration: &ModelCalibration,
    lag_s: f64,
) -> Result<Vec<JointStiffnessFit>, Skipped> {
    let mut joints: BTreeMap<&str, Vec<TimeSeries<(f64, f64)>>> = BTreeMap::new();
    let n = calibration.joint.actuators;
    for ((device, index), stream) in &data.actuators {
        let list = joints.entry(device).or_default();
        if *index == list.len() {
            list.push(estimates(stream, calibration, lag_s));
        }
    }
    let fits: Vec<JointStiffnessFit> = joints
        .into_iter()
        .filter(|(_, streams)| streams.len() == n)
        .filter_map(|(device, streams)| {
            fit_joint(device, &streams, calibration, data.truth_forces.get(device)).ok()
        })
        .collect();
    if fits.is_empty() {
        return Err(Skipped(format!(
            "per-actuator stiffness: no joint with {n} actuator streams of at least \
             {MIN_INSTANTS} usable instants"
        )));
    }
    Ok(fits)
}

fn fit_joint(
    device: &str,
    streams: &[TimeSeries<(f64, f64)>],
    calibration: &ModelCalibration,
    truth_force: Option<&TimeSeries<f64>>,
) -> Result<JointStiffnessFit, Skipped> {
    // Where a truth wrench was recorded, instants under load are left out.
    let loaded = |t: u64| {
        truth_force
            .and_then(|f| f.near(t))
            .is_some_and(|f| f.abs() > LOADED_N)
    };
    let n = streams.len();
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut rhs: Vec<f64> = Vec::new();
    for &(t, _) in streams[0].points().iter().step_by(EVERY) {
        if loaded(t) {
            continue;
        }
        let readings: Option<Vec<(f64, f64)>> =
            streams.iter().map(|s| s.near(t).copied()).collect();
        let Some(readings) = readings else { continue };
        let chords: Vec<f64> = readings.iter().map(|r| r.0).collect();
        let pressures: Vec<f64> = readings.iter().map(|r| r.1).collect();
        if let Some(eqs) = balance_rows(&chords, &pressures, calibration) {
            for (row, b) in eqs {
                rows.push(row);
                rhs.push(b);
            }
        }
    }
    let instants = rows.len() / 3;
    if instants < MIN_INSTANTS {
        return Err(Skipped(format!(
            "{device}: {instants} usable instants, need {MIN_INSTANTS}"
        )));
    }
    let a = DMatrix::from_fn(rows.len(), n, |r, c| rows[r][c]);
    let b = DVector::from_vec(rhs);
    let normal = a.transpose() * &a;
    let inverse = normal.try_inverse().ok_or_else(|| {
        Skipped(format!(
            "{device}: the motion does not separate the actuators"
        ))
    })?;
    let solution = &inverse * (a.transpose() * &b);
    if (0..n).any(|i| !(solution[i].is_finite() && solution[i] > 0.0)) {
        return Err(Skipped(format!(
            "{device}: the motion does not separate the actuators' stiffness"
        )));
    }
    let residuals: Vec<f64> = (&a * &solution - &b).iter().copied().collect();
    let dof = (residuals.len().saturating_sub(n)).max(1) as f64;
    let sigma2 = residuals.iter().map(|r| r * r).sum::<f64>() / dof;
    let scale_std = (0..n)
        .map(|i| (sigma2 * inverse[(i, i)]).max(0.0).sqrt())
        .collect();
    Ok(JointStiffnessFit {
        device: device.to_owned(),
        scale: (0..n).map(|i| solution[i]).collect(),
        scale_std,
        base_n_per_mm: calibration.actuator.stiffness_n_per_mm,
        quality: FitQuality {
            residual_rms: rms(&residuals),
            unit: "N",
            r_squared: None,
            samples: instants,
        },
    })
}
