//! Joint fits against recorded truth: the laser range offset of each
//! actuator and the actuator stiffness polynomial k(Δl).

use nalgebra::{DMatrix, DVector};
use softmesh_fusion::model::joint::{attenuation, effective_area};
use softmesh_fusion::model::ActuatorCalibration;

use super::data::{ActuatorReading, CalibrationData, TimeSeries, TruthJoint};
use super::quality::{mean, r_squared, rms, FitQuality, Skipped};

const MM_PER_M: f64 = 1e3;
/// Smallest singular value, relative to the largest, of a determined
/// stiffness fit.
const STIFFNESS_CONDITION: f64 = 1e-10;

/// The range offset correction of one actuator.
#[derive(Debug, Clone, PartialEq)]
pub struct OffsetFit {
    pub device: String,
    /// 0-based actuator index (sensor `a<index + 1>`).
    pub actuator: usize,
    /// Mean of (true chord − recorded chord) [mm].
    pub offset_mm: f64,
    pub quality: FitQuality,
}

/// The fitted stiffness polynomial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StiffnessFit {
    /// k = c0 + c1·Δl + c2·Δl², Δl in mm, k in N/mm.
    pub stiffness_n_per_mm: [f64; 3],
    pub quality: FitQuality,
}

/// tan(x)/x, smooth through 0.
fn tan_over_x(x: f64) -> f64 {
    if x.abs() < 1e-4 {
        1.0 + x * x / 3.0
    } else {
        x.tan() / x
    }
}

/// The laser chord of an actuator of arc length `arc_m` in a joint bent by
/// `bend_rad`: l_m = l·tan β / β.
pub fn true_chord(arc_m: f64, bend_rad: f64) -> f64 {
    arc_m * tan_over_x(bend_rad)
}

/// One offset per actuator with truth poses of its joint: the mean of the
/// true chord minus the recorded chord (which already holds the offset the
/// edge applied while recording, so this is the correction to add).
pub fn range_offsets(data: &CalibrationData) -> Result<Vec<OffsetFit>, Skipped> {
    let fits: Vec<OffsetFit> = data
        .actuators
        .iter()
        .filter_map(|((device, actuator), stream)| {
            let truth = data.truth_joints.get(device)?;
            offset_of(device, *actuator, stream, truth)
        })
        .collect();
    if fits.is_empty() {
        return Err(Skipped(
            "range offsets: no actuator samples with a truth joint pose near them".into(),
        ));
    }
    Ok(fits)
}

fn offset_of(
    device: &str,
    actuator: usize,
    stream: &TimeSeries<ActuatorReading>,
    truth: &TimeSeries<TruthJoint>,
) -> Option<OffsetFit> {
    let differences: Vec<f64> = stream
        .points()
        .iter()
        .filter_map(|(t, reading)| {
            let range = reading.range_m?;
            let joint = truth.near(*t)?;
            let arc = *joint.arc_lengths_m.get(actuator)?;
            Some((true_chord(arc, joint.bend_rad) - range) * MM_PER_M)
        })
        .collect();
    let offset_mm = mean(&differences)?;
    let residuals: Vec<f64> = differences.iter().map(|d| d - offset_mm).collect();
    Some(OffsetFit {
        device: device.to_owned(),
        actuator,
        offset_mm,
        quality: FitQuality {
            residual_rms: rms(&residuals),
            unit: "mm",
            r_squared: None,
            samples: differences.len(),
        },
    })
}

/// One row of the stiffness system: F_z − Σ f(β)·A·P_i = −Σ (c0·d + c1·d² + c2·d³),
/// d = Δl_i in mm.
fn stiffness_row(
    force_z_n: f64,
    joint: &TruthJoint,
    pressures_pa: &[f64],
    actuator: &ActuatorCalibration,
) -> ([f64; 3], f64) {
    let pressure_force = attenuation(joint.bend_rad, actuator) * effective_area(actuator);
    let mut row = [0.0; 3];
    let mut rhs = force_z_n;
    for (&arc, &p) in joint.arc_lengths_m.iter().zip(pressures_pa) {
        let d = (arc - actuator.rest_length_m) * MM_PER_M;
        rhs -= pressure_force * p;
        row[0] -= d;
        row[1] -= d * d;
        row[2] -= d * d * d;
    }
    (row, rhs)
}

/// Rows of every truth wrench with a truth pose and every actuator's
/// pressure near it.
fn stiffness_rows(data: &CalibrationData, actuator: &ActuatorCalibration) -> Vec<([f64; 3], f64)> {
    let mut rows = Vec::new();
    for (device, forces) in &data.truth_forces {
        let Some(poses) = data.truth_joints.get(device) else {
            continue;
        };
        for (t, force) in forces.points() {
            let Some(joint) = poses.near(*t) else {
                continue;
            };
            let pressures: Option<Vec<f64>> = (0..joint.arc_lengths_m.len())
                .map(|i| {
                    data.actuators
                        .get(&(device.clone(), i))
                        .and_then(|s| s.near(*t))
                        .and_then(|r| r.pressure_pa)
                })
                .collect();
            if let Some(pressures) = pressures {
                rows.push(stiffness_row(*force, joint, &pressures, actuator));
            }
        }
    }
    rows
}

/// c0, c1, c2 by linear least squares over every truth wrench sample, with
/// the attenuation f(α) held at `actuator`'s.
pub fn fit_stiffness(
    data: &CalibrationData,
    actuator: &ActuatorCalibration,
) -> Result<StiffnessFit, Skipped> {
    if data.truth_forces.is_empty() {
        return Err(Skipped(
            "stiffness: no truth wrench (force reference) recorded".into(),
        ));
    }
    let rows = stiffness_rows(data, actuator);
    if rows.len() < 3 {
        return Err(Skipped(format!(
            "stiffness: {} truth wrench samples with pose and pressures, need 3",
            rows.len()
        )));
    }
    let a = DMatrix::from_fn(rows.len(), 3, |i, j| rows[i].0[j]);
    let b = DVector::from_iterator(rows.len(), rows.iter().map(|r| r.1));
    let svd = a.clone().svd(true, true);
    let (max, min) = (svd.singular_values.max(), svd.singular_values.min());
    if min.is_nan() || min <= STIFFNESS_CONDITION * max {
        return Err(Skipped(
            "stiffness: the actuator extensions vary too little to determine c0, c1, c2".into(),
        ));
    }
    let c = svd
        .solve(&b, STIFFNESS_CONDITION * max)
        .map_err(|e| Skipped(format!("stiffness: {e}")))?;
    let residuals: Vec<f64> = (&a * &c - &b).iter().copied().collect();
    let observed: Vec<f64> = b.iter().copied().collect();
    Ok(StiffnessFit {
        stiffness_n_per_mm: [c[0], c[1], c[2]],
        quality: FitQuality {
            residual_rms: rms(&residuals),
            unit: "N",
            r_squared: r_squared(&residuals, &observed),
            samples: rows.len(),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use softmesh_fusion::model::joint::{arc_lengths, arcs_from_chords, JointConfiguration};
    use softmesh_fusion::model::JointGeometry;

    #[test]
    fn true_chords_invert_the_models_chord_correction() {
        let geometry = JointGeometry::default();
        let config = JointConfiguration {
            length_m: 0.052,
            curvature_per_m: 0.4 / 0.052,
            bend_rad: 0.4,
            direction_rad: 0.7,
        };
        let arcs = arc_lengths(&config, &geometry);
        let chords: Vec<f64> = arcs.iter().map(|&l| true_chord(l, 0.4)).collect();
        let back = arcs_from_chords(&chords, &geometry).unwrap();
        for (a, b) in arcs.iter().zip(&back) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
        assert_eq!(true_chord(0.05, 0.0), 0.05);
    }

    #[test]
    fn a_stiffness_row_reproduces_the_wrench_model() {
        let actuator = ActuatorCalibration::default();
        let joint = TruthJoint {
            bend_rad: 0.2,
            arc_lengths_m: vec![0.055, 0.05, 0.047, 0.052],
        };
        let pressures = [20e3, 15e3, 10e3, 12e3];
        let fz: f64 = joint
            .arc_lengths_m
            .iter()
            .zip(&pressures)
            .map(|(&l, &p)| {
                softmesh_fusion::model::joint::actuator_load(p, l, 0.2, &actuator)
                    .unwrap()
                    .force_n
            })
            .sum();
        let (row, rhs) = stiffness_row(fz, &joint, &pressures, &actuator);
        let c = actuator.stiffness_n_per_mm;
        let predicted: f64 = row.iter().zip(c).map(|(r, c)| r * c).sum();
        assert!((predicted - rhs).abs() < 1e-9, "{predicted} vs {rhs}");
    }
}
