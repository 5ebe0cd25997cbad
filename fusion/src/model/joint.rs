//! Joint model: the origami soft parallel joint (OSPJ) of n ≥ 3 actuators.
//!
//! Frame: z along the unbent joint axis, actuator i at angle
//! ψ_i = 2π(i − 1)/n from +x on a circle of diameter d_s. The joint bends
//! toward direction φ (toward its shortest actuator) by angle β = κ·L.

use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::{ensure_finite, ActuatorCalibration, JointGeometry, JointWorkspace, ModelError};

/// Constant-curvature configuration of one joint's backbone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointConfiguration {
    /// Backbone arc length L [m].
    pub length_m: f64,
    /// Backbone curvature κ ≥ 0 [1/m].
    pub curvature_per_m: f64,
    /// Bending angle β = κ·L ≥ 0 [rad].
    pub bend_rad: f64,
    /// Bending direction φ in (−π, π] [rad]; 0 when straight.
    pub direction_rad: f64,
}

/// Force and bending torque of one actuator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorLoad {
    /// Axial force F_i [N].
    pub force_n: f64,
    /// Bending torque T_i [N·m].
    pub torque_nm: f64,
}

/// External wrench on a joint, in its top plate's frame (see [`joint_wrench`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointWrench {
    pub force_z_n: f64,
    pub torque_x_nm: f64,
    pub torque_y_nm: f64,
}

/// Angle ψ_i of actuator `index` (0-based) of `count`.
pub fn actuator_angle(index: usize, count: usize) -> f64 {
    std::f64::consts::TAU * index as f64 / count as f64
}

/// (cos ψ_i, sin ψ_i), exact at quarter turns so a symmetric joint has no
/// round-off bending vector (cos 90° is 6e-17 in floating point).
pub fn actuator_direction(index: usize, count: usize) -> (f64, f64) {
    let quarter_turns = 4 * index;
    if quarter_turns.is_multiple_of(count) {
        match (quarter_turns / count) % 4 {
            0 => (1.0, 0.0),
            1 => (0.0, 1.0),
            2 => (-1.0, 0.0),
            _ => (0.0, -1.0),
        }
    } else {
        let (sin, cos) = actuator_angle(index, count).sin_cos();
        (cos, sin)
    }
}

fn check_lengths(
    what: &'static str,
    lengths: &[f64],
    geometry: &JointGeometry,
) -> Result<(), ModelError> {
    if lengths.len() < 3 {
        return Err(ModelError::TooFewActuators { got: lengths.len() });
    }
    if lengths.len() != geometry.actuators {
        return Err(ModelError::CountMismatch {
            what,
            expected: geometry.actuators,
            got: lengths.len(),
        });
    }
    for (index, &value) in lengths.iter().enumerate() {
        ensure_finite(what, value)?;
        if value <= 0.0 {
            return Err(ModelError::NonPositiveLength { what, index, value });
        }
    }
    Ok(())
}

/// Mean length and the bending vector (u, v) of a set of actuator lengths:
/// u = −(2/n) Σ l_i cos ψ_i, v = −(2/n) Σ l_i sin ψ_i.
fn mean_and_bending_vector(lengths: &[f64]) -> (f64, f64, f64) {
    let n = lengths.len();
    let scale = 2.0 / n as f64;
    let (mut sum, mut u, mut v) = (0.0, 0.0, 0.0);
    for (i, &l) in lengths.iter().enumerate() {
        let (cos, sin) = actuator_direction(i, n);
        sum += l;
        u -= scale * l * cos;
        v -= scale * l * sin;
    }
    (sum / n as f64, u, v)
}

/// Joint configuration from actuator arc lengths (least squares over all n).
pub fn configuration_from_arcs(
    arc_lengths_m: &[f64],
    geometry: &JointGeometry,
) -> Result<JointConfiguration, ModelError> {
    check_lengths("actuator arc length", arc_lengths_m, geometry)?;
    let (length_m, u, v) = mean_and_bending_vector(arc_lengths_m);
    let bend_rad = 2.0 / geometry.pitch_diameter_m * u.hypot(v);
    check_bend(bend_rad, geometry)?;
    let direction_rad = if bend_rad > 0.0 { v.atan2(u) } else { 0.0 };
    Ok(JointConfiguration {
        length_m,
        curvature_per_m: bend_rad / length_m,
        bend_rad,
        direction_rad: normalise_direction(direction_rad),
    })
}

/// Actuator arc lengths from laser chords l_mi (range + offset).
///
/// κ is invariant under a uniform scale of the lengths, so the chords give κ
/// directly; then β = atan(κ_m·L_m) and l_i = l_mi · β / tan β.
pub fn arcs_from_chords(
    chords_m: &[f64],
    geometry: &JointGeometry,
) -> Result<Vec<f64>, ModelError> {
    let mut arcs = vec![0.0; chords_m.len()];
    arcs_from_chords_into(chords_m, geometry, &mut arcs)?;
    Ok(arcs)
}

/// [`arcs_from_chords`] written into `arcs_m` (its first `chords_m.len()`
/// values; the rest is left as it is), allocating nothing.
pub fn arcs_from_chords_into(
    chords_m: &[f64],
    geometry: &JointGeometry,
    arcs_m: &mut [f64],
) -> Result<(), ModelError> {
    check_lengths("laser chord", chords_m, geometry)?;
    let (_, u, v) = mean_and_bending_vector(chords_m);
    // κ_m · L_m is the chord-space bend β_m.
    let chord_bend = 2.0 / geometry.pitch_diameter_m * u.hypot(v);
    let scale = atan_over_x(chord_bend);
    for (arc, &chord) in arcs_m.iter_mut().zip(chords_m) {
        *arc = chord * scale;
    }
    Ok(())
}

/// atan(x)/x, smooth through 0 (= β / tan β for β = atan x).
fn atan_over_x(x: f64) -> f64 {
    if x.abs() < 1e-4 {
        1.0 - x * x / 3.0
    } else {
        x.atan() / x
    }
}

/// Joint configuration straight from laser chords.
pub fn configuration_from_chords(
    chords_m: &[f64],
    geometry: &JointGeometry,
) -> Result<(JointConfiguration, Vec<f64>), ModelError> {
    let arcs = arcs_from_chords(chords_m, geometry)?;
    let config = configuration_from_arcs(&arcs, geometry)?;
    Ok((config, arcs))
}

/// [`configuration_from_chords`] with the arc lengths written into
/// `arcs_m` (at least as long as `chords_m`; its first `chords_m.len()`
/// values are the arcs), allocating nothing.
pub fn configuration_from_chords_into(
    chords_m: &[f64],
    geometry: &JointGeometry,
    arcs_m: &mut [f64],
) -> Result<JointConfiguration, ModelError> {
    let n = chords_m.len();
    if arcs_m.len() < n {
        return Err(ModelError::CountMismatch {
            what: "arc length slot",
            expected: n,
            got: arcs_m.len(),
        });
    }
    arcs_from_chords_into(chords_m, geometry, &mut arcs_m[..n])?;
    configuration_from_arcs(&arcs_m[..n], geometry)
}

fn check_bend(bend_rad: f64, geometry: &JointGeometry) -> Result<(), ModelError> {
    if bend_rad > geometry.max_bend_rad {
        Err(ModelError::BendOutOfRange {
            bend_rad,
            limit_rad: geometry.max_bend_rad,
        })
    } else {
        Ok(())
    }
}

fn normalise_direction(phi: f64) -> f64 {
    // atan2 already returns (−π, π]; fold −π (from −0.0) onto π.
    if phi <= -std::f64::consts::PI {
        phi + std::f64::consts::TAU
    } else {
        phi
    }
}

/// Rotation of the top plate: R = Rz(φ) · Ry(β) · Rz(−φ).
pub fn plate_rotation(config: &JointConfiguration) -> Rotation3<f64> {
    let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), config.direction_rad);
    let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), config.bend_rad);
    rz * ry * rz.inverse()
}

/// Position of the top-plate centre (eq 7), exact and smooth through κ = 0:
/// (1 − cos β)/κ = L·sin(β/2)·sinc(β/2), sin β / κ = L·sinc(β).
pub fn plate_position(config: &JointConfiguration) -> Vector3<f64> {
    let l = config.length_m;
    let half = 0.5 * config.bend_rad;
    let radial = l * half.sin() * sinc(half);
    let axial = l * sinc(config.bend_rad);
    Vector3::new(
        config.direction_rad.cos() * radial,
        config.direction_rad.sin() * radial,
        axial,
    )
}

fn sinc(t: f64) -> f64 {
    if t.abs() < 1e-4 {
        1.0 - t * t / 6.0
    } else {
        t.sin() / t
    }
}

/// Pose of the top plate in the joint base frame.
pub fn joint_pose(config: &JointConfiguration) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(plate_position(config)),
        UnitQuaternion::from_rotation_matrix(&plate_rotation(config)),
    )
}

/// Actuator arc lengths of a configuration: l_i = L − (d_s/2)·β·cos(ψ_i − φ).
pub fn arc_lengths(config: &JointConfiguration, geometry: &JointGeometry) -> Vec<f64> {
    let n = geometry.actuators;
    let (sin_phi, cos_phi) = config.direction_rad.sin_cos();
    (0..n)
        .map(|i| {
            // cos(ψ_i − φ) = cos ψ_i cos φ + sin ψ_i sin φ
            let (cos, sin) = actuator_direction(i, n);
            config.length_m
                - 0.5
                    * geometry.pitch_diameter_m
                    * config.bend_rad
                    * (cos * cos_phi + sin * sin_phi)
        })
        .collect()
}

/// Inverse kinematics: the configuration whose top plate is at `position`.
pub fn configuration_for_position(
    position_m: Vector3<f64>,
    geometry: &JointGeometry,
) -> Result<JointConfiguration, ModelError> {
    let (x, y, z) = (
        ensure_finite("x", position_m.x)?,
        ensure_finite("y", position_m.y)?,
        ensure_finite("z", position_m.z)?,
    );
    let unreachable = |reason| ModelError::Unreachable { x, y, z, reason };
    if z <= 0.0 {
        return Err(unreachable(
            "z must be positive (the joint bends less than 90°)",
        ));
    }
    let rho = x.hypot(y);
    let curvature = 2.0 * rho / (rho * rho + z * z);
    let bend_rad = (curvature * z).atan2(1.0 - curvature * rho);
    check_bend(bend_rad, geometry)?;
    let length_m = if curvature > 0.0 {
        bend_rad / curvature
    } else {
        z
    };
    let direction_rad = if rho > 0.0 {
        normalise_direction(y.atan2(x))
    } else {
        0.0
    };
    Ok(JointConfiguration {
        length_m,
        curvature_per_m: curvature,
        bend_rad,
        direction_rad,
    })
}

/// Inverse kinematics down to actuator arc lengths.
pub fn inverse_kinematics(
    position_m: Vector3<f64>,
    geometry: &JointGeometry,
) -> Result<Vec<f64>, ModelError> {
    let config = configuration_for_position(position_m, geometry)?;
    let lengths = arc_lengths(&config, geometry);
    for (index, &value) in lengths.iter().enumerate() {
        if value <= 0.0 {
            return Err(ModelError::NonPositiveLength {
                what: "actuator arc length",
                index,
                value,
            });
        }
    }
    Ok(lengths)
}

/// Whether a configuration lies in the calibrated workspace.
pub fn within_workspace(
    config: &JointConfiguration,
    actuator: &ActuatorCalibration,
    workspace: &JointWorkspace,
) -> bool {
    config.bend_rad <= workspace.max_bend_rad
        && (config.length_m - actuator.rest_length_m).abs() <= workspace.axial_travel_m
}

/// Effective area [m²]: the calibrated one, else the geometric
/// A_eff = √3·(2a² + 5ab + 2b²)/6.
pub fn effective_area(actuator: &ActuatorCalibration) -> f64 {
    if let Some(area) = actuator.effective_area_m2 {
        return area;
    }
    geometric_area(actuator)
}

/// The geometric effective area √3·(2a² + 5ab + 2b²)/6 of the edges [m²].
pub fn geometric_area(actuator: &ActuatorCalibration) -> f64 {
    let (a, b) = (actuator.short_edge_m, actuator.long_edge_m);
    3f64.sqrt() * (2.0 * a * a + 5.0 * a * b + 2.0 * b * b) / 6.0
}

/// Axial stiffness k(Δl) [N/m] at extension `extension_m` = l − l0.
pub fn actuator_stiffness(extension_m: f64, actuator: &ActuatorCalibration) -> f64 {
    let dl_mm = extension_m * 1e3;
    let [c0, c1, c2] = actuator.stiffness_n_per_mm;
    (c0 + c1 * dl_mm + c2 * dl_mm * dl_mm) * 1e3
}

/// Pressure attenuation f(β) at bend `bend_rad` (calibrated per degree).
pub fn attenuation(bend_rad: f64, actuator: &ActuatorCalibration) -> f64 {
    let [f0, f1] = actuator.attenuation_per_deg;
    f0 + f1 * bend_rad.to_degrees()
}

/// How far one actuator's length moves per pascal of its pressure under an
/// unchanged load [m/Pa], at extension `extension_m` and joint bend
/// `bend_rad`: f(β)·A_eff / (d(k·Δl)/dΔl), from F = f(β)·A_eff·P − k(Δl)·Δl.
pub fn pressure_compliance(extension_m: f64, bend_rad: f64, actuator: &ActuatorCalibration) -> f64 {
    let dl_mm = extension_m * 1e3;
    let [c0, c1, c2] = actuator.stiffness_n_per_mm;
    // d/dΔl of (c0 + c1·Δl + c2·Δl²)·Δl, in N/mm per mm → N/m.
    let slope = (c0 + 2.0 * c1 * dl_mm + 3.0 * c2 * dl_mm * dl_mm) * 1e3;
    if slope.is_finite() && slope > 0.0 {
        attenuation(bend_rad, actuator) * effective_area(actuator) / slope
    } else {
        0.0
    }
}

/// Force and torque of one actuator at pressure `pressure_pa`, arc length
/// `arc_length_m` and joint bend `bend_rad`:
/// F = f(β)·A_eff·P − k(Δl)·Δl, T = k(Δl)·d_a²·β/8.
pub fn actuator_load(
    pressure_pa: f64,
    arc_length_m: f64,
    bend_rad: f64,
    actuator: &ActuatorCalibration,
) -> Result<ActuatorLoad, ModelError> {
    let p = ensure_finite("actuator pressure", pressure_pa)?;
    let l = ensure_finite("actuator arc length", arc_length_m)?;
    let beta = ensure_finite("bend angle", bend_rad)?;
    let extension = l - actuator.rest_length_m;
    let k = actuator_stiffness(extension, actuator);
    Ok(ActuatorLoad {
        force_n: attenuation(beta, actuator) * effective_area(actuator) * p - k * extension,
        torque_nm: k * actuator.diameter_m * actuator.diameter_m * beta / 8.0,
    })
}

/// External wrench on a joint (eq 21, general n):
/// F_z = Σ F_i, T = Σ (d_s/2)(sin ψ_i, −cos ψ_i)·F_i + Σ T_i·(sin φ, −cos φ).
///
/// In the top plate's frame, about its centre: the actuators push along the
/// plate's normal at their mounting points (d_s/2)(cos ψ_i, sin ψ_i) on the
/// plate, and the bending axis (−sin φ, cos φ, 0) is the same in both plates'
/// frames (see `softmesh_schema::fused::meaning`).
pub fn joint_wrench(
    config: &JointConfiguration,
    arc_lengths_m: &[f64],
    pressures_pa: &[f64],
    geometry: &JointGeometry,
    actuator: &ActuatorCalibration,
) -> Result<JointWrench, ModelError> {
    let actuators = [*actuator; JointGeometry::MAX_ACTUATORS];
    let n = arc_lengths_m.len().min(JointGeometry::MAX_ACTUATORS);
    joint_wrench_of_actuators(
        config,
        arc_lengths_m,
        pressures_pa,
        geometry,
        &actuators[..n],
    )
}

/// [`joint_wrench`] with each actuator's own calibration, in actuator order.
pub fn joint_wrench_of_actuators(
    config: &JointConfiguration,
    arc_lengths_m: &[f64],
    pressures_pa: &[f64],
    geometry: &JointGeometry,
    actuators: &[ActuatorCalibration],
) -> Result<JointWrench, ModelError> {
    check_lengths("actuator arc length", arc_lengths_m, geometry)?;
    if actuators.len() != arc_lengths_m.len() {
        return Err(ModelError::CountMismatch {
            what: "actuator calibrations",
            expected: arc_lengths_m.len(),
            got: actuators.len(),
        });
    }
    if pressures_pa.len() != arc_lengths_m.len() {
        return Err(ModelError::CountMismatch {
            what: "actuator pressures",
            expected: arc_lengths_m.len(),
            got: pressures_pa.len(),
        });
    }
    let n = arc_lengths_m.len();
    let half_ds = 0.5 * geometry.pitch_diameter_m;
    let (mut fz, mut tx, mut ty, mut bending) = (0.0, 0.0, 0.0, 0.0);
    for (i, ((&l, &p), actuator)) in arc_lengths_m
        .iter()
        .zip(pressures_pa)
        .zip(actuators)
        .enumerate()
    {
        let load = actuator_load(p, l, config.bend_rad, actuator)?;
        let (cos, sin) = actuator_direction(i, n);
        fz += load.force_n;
        tx += half_ds * sin * load.force_n;
        ty -= half_ds * cos * load.force_n;
        bending += load.torque_nm;
    }
    Ok(JointWrench {
        force_z_n: fz,
        torque_x_nm: tx + bending * config.direction_rad.sin(),
        torque_y_nm: ty - bending * config.direction_rad.cos(),
    })
}
