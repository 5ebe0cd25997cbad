//! One origami soft parallel joint (OSPJ): four origami actuators between
//! a base plate and a top plate, in quasi-static equilibrium with their
//! pressures and an external load.
//!
//! Physics (independent of the estimator's closed forms):
//! - configuration: length L and bend vector b = β(cos φ, sin φ); the
//!   joint bends in one plane with a curvature that varies along its
//!   height (`bend_nonuniformity`), the plates perpendicular to the
//!   backbone, so actuator i's arc length is L − r·b·(cos ψᵢ, sin ψᵢ) while
//!   the plate position comes from integrating the varying curvature;
//! - actuator axial force: pressure × an effective area that shrinks with
//!   bending and grows a little with pressure (ballooning), minus a
//!   nonlinear spring whose coefficients differ per actuator by a seeded
//!   spread; bending moment from the actuator wall (an origami tube whose
//!   effective wall radius is below the outer radius);
//! - equilibrium: the generalised forces of actuators, bending resistance
//!   and the external wrench (virtual work on the plate's position and
//!   rotation) balance; solved by damped Newton;
//! - laser: a ray from the actuator's base along its (slightly misaligned)
//!   axis to the top plate's plane, less a mounting offset.

use rand_chacha::ChaCha8Rng;

use super::noise::symmetric;
use super::scenario::{JointScenario, JointSensors};

/// Actuators per joint.
pub const ACTUATORS: usize = 4;
/// Nominal stiffness polynomial k = c0 + c1·Δl + c2·Δl² [N/mm, Δl in mm]
/// (the datasheet curve the real actuators scatter around).
const NOMINAL_STIFFNESS: [f64; 3] = [2.7148, 0.0511, 0.0005];
/// Measured effective area of the reference actuator at rest [m²].
const REFERENCE_AREA_M2: f64 = 1.05e-3;
/// Effective area loss with bending: g(β) = 0.968 − 1.02 β + 0.12 β² (β in rad).
const AREA_BEND: [f64; 3] = [0.968, -1.02, 0.12];
/// Relative area growth per kPa (ballooning).
const AREA_PER_KPA: f64 = 8e-4;
/// Outer actuator diameter [m].
const ACTUATOR_DIAMETER_M: f64 = 0.041;
/// Effective wall radius over outer radius of the origami tube.
const WALL_RADIUS_RATIO: f64 = 0.92;
/// Spread of the effective area between actuators (uniform ±).
const AREA_SPREAD: f64 = 0.03;
/// Intervals of the backbone integration (even, Simpson's rule).
const BACKBONE_INTERVALS: usize = 32;
/// Newton iterations of the equilibrium.
const MAX_NEWTON: usize = 50;

/// Why no equilibrium was found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JointError {
    /// Newton's method did not converge.
    #[error("joint equilibrium did not converge (residual {residual:.3e})")]
    NoEquilibrium { residual: f64 },
    /// The equilibrium lies outside the actuators' range.
    #[error("joint left its workspace: length {length_m:.4} m, bend {bend_rad:.3} rad")]
    OutOfWorkspace { length_m: f64, bend_rad: f64 },
}

/// The external wrench a joint balances (MODELS.md eq 21's sign: a weight
/// resting on the top plate is a positive `force_z_n`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Wrench {
    pub force_z_n: f64,
    pub torque_x_nm: f64,
    pub torque_y_nm: f64,
}

/// Joint configuration: length and bend vector β(cos φ, sin φ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointConfig {
    pub length_m: f64,
    pub bend: [f64; 2],
}

impl JointConfig {
    /// Straight at length `length_m`.
    pub fn straight(length_m: f64) -> Self {
        Self {
            length_m,
            bend: [0.0, 0.0],
        }
    }

    /// Bend angle β [rad].
    pub fn bend_rad(&self) -> f64 {
        self.bend[0].hypot(self.bend[1])
    }

    /// Bend direction φ [rad] (0 when straight).
    pub fn direction_rad(&self) -> f64 {
        self.bend[1].atan2(self.bend[0])
    }

    fn as_vector(&self) -> [f64; 3] {
        [self.length_m, self.bend[0], self.bend[1]]
    }

    fn from_vector(q: [f64; 3]) -> Self {
        Self {
            length_m: q[0],
            bend: [q[1], q[2]],
        }
    }
}

/// The true build of one actuator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorBuild {
    /// Scale of the whole stiffness polynomial.
    pub stiffness_scale: f64,
    /// Extra scale of its linear coefficient.
    pub linear_scale: f64,
    /// Scale of the effective area.
    pub area_scale: f64,
    /// Laser mounting offset: chord = range + offset [m].
    pub range_offset_m: f64,
    /// Laser beam direction error (x, y components of the unit beam) [rad].
    pub beam_tilt: [f64; 2],
}

impl ActuatorBuild {
    /// True spring force at elongation `dl_m` [N] (positive: resists extension).
    pub fn spring_force_n(&self, dl_m: f64) -> f64 {
        let dl = dl_m * 1000.0;
        let [c0, c1, c2] = NOMINAL_STIFFNESS;
        self.stiffness_scale * (c0 + c1 * self.linear_scale * dl + c2 * dl * dl) * dl
    }

    /// True secant axial stiffness at `dl_m` [N/m].
    pub fn stiffness_n_per_m(&self, dl_m: f64) -> f64 {
        let dl = dl_m * 1000.0;
        let [c0, c1, c2] = NOMINAL_STIFFNESS;
        self.stiffness_scale * (c0 + c1 * self.linear_scale * dl + c2 * dl * dl) * 1000.0
    }

    /// True effective area at bend `bend_rad` and pressure `pressure_pa` [m²].
    pub fn area_m2(&self, bend_rad: f64, pressure_pa: f64) -> f64 {
        let [g0, g1, g2] = AREA_BEND;
        let bend_factor = g0 + g1 * bend_rad + g2 * bend_rad * bend_rad;
        REFERENCE_AREA_M2
            * self.area_scale
            * bend_factor
            * (1.0 + AREA_PER_KPA * pressure_pa / 1000.0)
    }

    /// Bending stiffness of the actuator wall at `dl_m` [N·m/rad].
    pub fn bending_stiffness_nm_per_rad(&self, dl_m: f64) -> f64 {
        let wall = WALL_RADIUS_RATIO * ACTUATOR_DIAMETER_M / 2.0;
        self.stiffness_n_per_m(dl_m) * wall * wall / 2.0
    }
}

/// One built joint.
#[derive(Debug, Clone, PartialEq)]
pub struct JointModel {
    pitch_radius_m: f64,
    rest_length_m: f64,
    angles: [f64; ACTUATORS],
    actuators: [ActuatorBuild; ACTUATORS],
    /// Amplitude of the curvature variation along the height.
    nonuniformity: f64,
}

impl JointModel {
    /// Builds a joint, drawing its manufacturing spread from `rng`.
    pub fn build(scenario: &JointScenario, sensors: &JointSensors, rng: &mut ChaCha8Rng) -> Self {
        let actuators = [(); ACTUATORS].map(|_| ActuatorBuild {
            stiffness_scale: 1.0 + symmetric(rng, scenario.stiffness_spread),
            linear_scale: 1.0 + symmetric(rng, 2.0 * scenario.stiffness_spread),
            area_scale: 1.0 + symmetric(rng, AREA_SPREAD),
            range_offset_m: (scenario.range_offset_mm
                + symmetric(rng, scenario.range_offset_spread_mm))
                / 1000.0,
            beam_tilt: [
                symmetric(rng, sensors.beam_tilt_rad),
                symmetric(rng, sensors.beam_tilt_rad),
            ],
        });
        let sign = if symmetric(rng, 1.0) < 0.0 { -1.0 } else { 1.0 };
        let nonuniformity = sign * scenario.bend_nonuniformity * (0.5 + symmetric(rng, 0.5).abs());
        Self {
            pitch_radius_m: scenario.pitch_diameter_m / 2.0,
            rest_length_m: scenario.rest_length_m,
            angles: std::array::from_fn(|i| std::f64::consts::FRAC_PI_2 * i as f64),
            actuators,
            nonuniformity,
        }
    }

    /// The true actuator builds.
    pub fn actuators(&self) -> &[ActuatorBuild; ACTUATORS] {
        &self.actuators
    }

    /// Rest length l0 [m].
    pub fn rest_length_m(&self) -> f64 {
        self.rest_length_m
    }

    /// Arc length of each actuator [m].
    pub fn arc_lengths(&self, config: &JointConfig) -> [f64; ACTUATORS] {
        std::array::from_fn(|i| {
            let (s, c) = self.angles[i].sin_cos();
            config.length_m - self.pitch_radius_m * (config.bend[0] * c + config.bend[1] * s)
        })
    }

    /// Bend accumulated at height fraction `u` (0 base, 1 top) over the total.
    fn bend_fraction(&self, u: f64) -> f64 {
        use std::f64::consts::TAU;
        u + self.nonuniformity * (TAU * u).sin() / TAU
    }

    /// Top-plate origin and orientation in the joint's base frame.
    pub fn plate_pose(&self, config: &JointConfig) -> ([f64; 3], [[f64; 3]; 3]) {
        let beta = config.bend_rad();
        let (sin_phi, cos_phi) = config.direction_rad().sin_cos();
        let n = BACKBONE_INTERVALS;
        let (mut lateral, mut axial) = (0.0, 0.0);
        for k in 0..=n {
            let weight = match k {
                0 => 1.0,
                k if k == n => 1.0,
                k if k % 2 == 1 => 4.0,
                _ => 2.0,
            };
            let angle = beta * self.bend_fraction(k as f64 / n as f64);
            lateral += weight * angle.sin();
            axial += weight * angle.cos();
        }
        let h = config.length_m / (3.0 * n as f64);
        let position = [h * lateral * cos_phi, h * lateral * sin_phi, h * axial];
        (position, bend_rotation(beta, cos_phi, sin_phi))
    }

    /// True laser distance of each actuator: from its base along its beam
    /// to the top plate's plane [m] (before the mounting offset).
    pub fn laser_distances(&self, config: &JointConfig) -> [f64; ACTUATORS] {
        let (position, rotation) = self.plate_pose(config);
        let normal = column(&rotation, 2);
        std::array::from_fn(|i| {
            let (s, c) = self.angles[i].sin_cos();
            let anchor = [self.pitch_radius_m * c, self.pitch_radius_m * s, 0.0];
            let top = add(position, mat_vec(&rotation, anchor));
            let [tx, ty] = self.actuators[i].beam_tilt;
            let beam = normalise([tx, ty, 1.0]);
            dot(normal, sub(top, anchor)) / dot(normal, beam)
        })
    }

    /// Net axial force of each actuator on the plates [N].
    pub fn actuator_forces(
        &self,
        config: &JointConfig,
        pressures_pa: &[f64; ACTUATORS],
    ) -> [f64; ACTUATORS] {
        let lengths = self.arc_lengths(config);
        let beta = config.bend_rad();
        std::array::from_fn(|i| {
            let a = &self.actuators[i];
            let dl = lengths[i] - self.rest_length_m;
            a.area_m2(beta, pressures_pa[i]) * pressures_pa[i] - a.spring_force_n(dl)
        })
    }

    /// Generalised force residual at `config` (zero at equilibrium).
    fn residual(
        &self,
        config: &JointConfig,
        pressures_pa: &[f64; ACTUATORS],
        load: &Wrench,
    ) -> [f64; 3] {
        let forces = self.actuator_forces(config, pressures_pa);
        let lengths = self.arc_lengths(config);
        let mut r = [0.0; 3];
        for i in 0..ACTUATORS {
            let (s, c) = self.angles[i].sin_cos();
            let bending =
                self.actuators[i].bending_stiffness_nm_per_rad(lengths[i] - self.rest_length_m);
            r[0] += forces[i];
            r[1] += -self.pitch_radius_m * c * forces[i] - bending * config.bend[0];
            r[2] += -self.pitch_radius_m * s * forces[i] - bending * config.bend[1];
        }
        let external = self.external_generalised_force(config, load);
        [r[0] + external[0], r[1] + external[1], r[2] + external[2]]
    }

    /// Virtual work of the load on the plate per unit change of L, b_x, b_y.
    fn external_generalised_force(&self, config: &JointConfig, load: &Wrench) -> [f64; 3] {
        let force = [0.0, 0.0, -load.force_z_n];
        let torque = [-load.torque_x_nm, -load.torque_y_nm, 0.0];
        let (p0, r0) = self.plate_pose(config);
        let q = config.as_vector();
        std::array::from_fn(|k| {
            let step = if k == 0 { 1e-7 } else { 1e-6 };
            let mut qk = q;
            qk[k] += step;
            let (p1, r1) = self.plate_pose(&JointConfig::from_vector(qk));
            let dp = scale(sub(p1, p0), 1.0 / step);
            let omega = scale(rotation_delta(&r0, &r1), 1.0 / step);
            dot(force, dp) + dot(torque, omega)
        })
    }

    /// The configuration where pressures and load balance, starting from `guess`.
    pub fn equilibrium(
        &self,
        pressures_pa: &[f64; ACTUATORS],
        load: &Wrench,
        guess: JointConfig,
    ) -> Result<JointConfig, JointError> {
        let mut q = guess.as_vector();
        let mut r = self.residual(&guess, pressures_pa, load);
        for _ in 0..MAX_NEWTON {
            let jacobian = self.residual_jacobian(q, pressures_pa, load);
            let step = solve3(jacobian, [-r[0], -r[1], -r[2]])
                .ok_or(JointError::NoEquilibrium { residual: norm3(r) })?;
            let step = limit_step(step);
            let (next_q, next_r) = self.line_search(q, step, r, pressures_pa, load);
            let moved = (next_q[0] - q[0])
                .abs()
                .max((next_q[1] - q[1]).abs())
                .max((next_q[2] - q[2]).abs());
            q = next_q;
            r = next_r;
            if norm3(r) < 1e-9 || (moved < 1e-12 && norm3(r) < 1e-6) {
                return self.checked(JointConfig::from_vector(q));
            }
            if moved < 1e-12 {
                break;
            }
        }
        if norm3(r) < 1e-6 {
            return self.checked(JointConfig::from_vector(q));
        }
        Err(JointError::NoEquilibrium { residual: norm3(r) })
    }

    fn residual_jacobian(
        &self,
        q: [f64; 3],
        pressures_pa: &[f64; ACTUATORS],
        load: &Wrench,
    ) -> [[f64; 3]; 3] {
        let mut jacobian = [[0.0; 3]; 3];
        for k in 0..3 {
            let h = if k == 0 { 1e-6 } else { 1e-5 };
            let (mut plus, mut minus) = (q, q);
            plus[k] += h;
            minus[k] -= h;
            let rp = self.residual(&JointConfig::from_vector(plus), pressures_pa, load);
            let rm = self.residual(&JointConfig::from_vector(minus), pressures_pa, load);
            for (row, (p, m)) in jacobian.iter_mut().zip(rp.iter().zip(rm)) {
                row[k] = (p - m) / (2.0 * h);
            }
        }
        jacobian
    }

    /// Halves the Newton step until the residual shrinks (at most 20 times).
    fn line_search(
        &self,
        q: [f64; 3],
        step: [f64; 3],
        r: [f64; 3],
        pressures_pa: &[f64; ACTUATORS],
        load: &Wrench,
    ) -> ([f64; 3], [f64; 3]) {
        let mut t = 1.0;
        for _ in 0..20 {
            let trial = [q[0] + t * step[0], q[1] + t * step[1], q[2] + t * step[2]];
            let tr = self.residual(&JointConfig::from_vector(trial), pressures_pa, load);
            if norm3(tr) < norm3(r) || t < 1e-5 {
                return (trial, tr);
            }
            t *= 0.5;
        }
        (q, r)
    }

    /// Rejects configurations outside the physical actuator range.
    fn checked(&self, config: JointConfig) -> Result<JointConfig, JointError> {
        let lengths = self.arc_lengths(&config);
        let short = lengths.iter().cloned().fold(f64::INFINITY, f64::min);
        let bend = config.bend_rad();
        if short <= 0.2 * self.rest_length_m || bend > 1.2 || !config.length_m.is_finite() {
            return Err(JointError::OutOfWorkspace {
                length_m: config.length_m,
                bend_rad: bend,
            });
        }
        Ok(config)
    }
}

/// Caps a Newton step at 5 mm in length and 0.05 rad in bend.
fn limit_step(step: [f64; 3]) -> [f64; 3] {
    let factor = (step[0].abs() / 0.005)
        .max(step[1].hypot(step[2]) / 0.05)
        .max(1.0);
    scale(step, 1.0 / factor)
}

/// Rotation by `beta` about the horizontal axis (−sin φ, cos φ, 0)
/// (Rodrigues' formula): tips +z toward (cos φ, sin φ).
pub(crate) fn bend_rotation(beta: f64, cos_phi: f64, sin_phi: f64) -> [[f64; 3]; 3] {
    let axis = [-sin_phi, cos_phi, 0.0];
    let (s, c) = beta.sin_cos();
    let v = 1.0 - c;
    let [x, y, z] = axis;
    [
        [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
        [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
        [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
    ]
}

/// Small rotation vector taking `from` to `to` (to · fromᵀ ≈ I + [ω]×).
fn rotation_delta(from: &[[f64; 3]; 3], to: &[[f64; 3]; 3]) -> [f64; 3] {
    let d = mat_mul(to, &transpose(from));
    [
        (d[2][1] - d[1][2]) / 2.0,
        (d[0][2] - d[2][0]) / 2.0,
        (d[1][0] - d[0][1]) / 2.0,
    ]
}

/// Solves a 3×3 system by Cramer's rule (None when singular).
fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(&a);
    if d.abs() < 1e-300 || !d.is_finite() {
        return None;
    }
    Some(std::array::from_fn(|k| {
        let mut m = a;
        for (row, value) in m.iter_mut().zip(b) {
            row[k] = value;
        }
        det(&m) / d
    }))
}

pub(crate) fn mat_mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}

pub(crate) fn mat_vec(a: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| (0..3).map(|k| a[i][k] * v[k]).sum())
}

fn transpose(a: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| a[j][i]))
}

fn column(a: &[[f64; 3]; 3], j: usize) -> [f64; 3] {
    [a[0][j], a[1][j], a[2][j]]
}

pub(crate) fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm3(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

fn normalise(a: [f64; 3]) -> [f64; 3] {
    scale(a, 1.0 / norm3(a))
}
