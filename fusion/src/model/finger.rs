//! Finger model: piecewise variable curvature (PVC) from pressure and from
//! segment resistances, which segments contact holds back (a noise-scaled
//! test on Δκ), where along the finger the contact is, and the two-finger
//! size estimate.
//!
//! Frame: the finger base is at the origin heading +y and bends toward +x.
//! A [`PlanarPose`]'s heading is measured from +y toward +x.

use super::{ensure_finite, FingerCalibration, GripperGeometry, ModelError};

/// Relative pressure of absolute vacuum [Pa]: no pneumatic finger goes below it.
pub const VACUUM_PA: f64 = -101_325.0;

/// One segment bent into a circular arc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentArc {
    /// Bending angle θ of the segment [rad].
    pub bend_rad: f64,
    /// Centreline arc length of the segment [m].
    pub length_m: f64,
    /// Centreline curvature κ = θ / L [1/m]; positive bends toward +x.
    pub curvature_per_m: f64,
}

/// A point and heading in the finger (or palm) plane.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlanarPose {
    pub x_m: f64,
    pub y_m: f64,
    /// Heading from +y toward +x [rad].
    pub heading_rad: f64,
}

/// Both curvature branches of one segment and the held-back decision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentEstimate {
    /// Free-bending arc predicted from pressure (wrong under contact).
    pub pressure: SegmentArc,
    /// Arc measured by the strain sensor (right under contact).
    pub resistance: SegmentArc,
    /// Δκ = κ_p − κ_r [1/m]: how much contact holds the segment back.
    pub delta_curvature_per_m: f64,
    /// Standard deviation of Δκ without contact [1/m]: the resistance and
    /// pressure noise carried through both branches and the free-bending
    /// model's error.
    pub delta_sigma_per_m: f64,
    /// Δκ above `held_back_sigmas` · σ: a contact at or beyond this
    /// segment holds it back.
    pub held_back: bool,
}

/// Where a contact touches one finger.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactLocation {
    /// Sensing segment holding the contact point (0 = base).
    pub segment: usize,
    /// Arc length from the base along the unstretched finger [m].
    pub position_m: f64,
}

/// The state of one finger from one pressure and one resistance per segment.
#[derive(Debug, Clone, PartialEq)]
pub struct FingerEstimate {
    /// Base to tip.
    pub segments: Vec<SegmentEstimate>,
    /// Fingertip of the measured (resistance-branch) shape, finger frame.
    pub tip: PlanarPose,
    /// Where the object touches, when any segment is held back.
    pub contact: Option<ContactLocation>,
}

impl FingerEstimate {
    /// Whether the finger touches something (a segment is held back).
    pub fn in_contact(&self) -> bool {
        self.contact.is_some()
    }

    /// The contact point on the measured centreline, finger frame: the pose
    /// reached at the contact position's share of each measured arc.
    pub fn contact_point(&self, cal: &FingerCalibration) -> Option<PlanarPose> {
        let contact = self.contact?;
        let l0 = cal.segment_rest_length_m();
        let arcs = self.segments.iter().enumerate().map(|(i, s)| {
            let share = ((contact.position_m - i as f64 * l0) / l0).clamp(0.0, 1.0);
            (s.resistance.curvature_per_m, s.resistance.length_m * share)
        });
        Some(tip_along(PlanarPose::default(), arcs))
    }

    /// The measured arcs (resistance branch), base to tip.
    pub fn measured_arcs(&self) -> Vec<SegmentArc> {
        self.segments.iter().map(|s| s.resistance).collect()
    }
}

/// Which finger of a two-finger gripper.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FingerSide {
    /// Base at x = −q/2.
    A,
    /// Base at x = +q/2, mirrored.
    B,
}

/// Centreline stretch λ' of the inflated finger at relative pressure `p`.
///
/// Solves 2·C10·(1 − λ⁻³) + 2·C01·(λ⁻¹ − λ⁻⁴) = p; closed form for C01 = 0.
pub fn centreline_stretch(pressure_pa: f64, cal: &FingerCalibration) -> Result<f64, ModelError> {
    let p = ensure_finite("finger pressure", pressure_pa)?;
    let (c10, c01) = (cal.c10_pa, cal.c01_pa);
    let peak = if c01 == 0.0 {
        None
    } else {
        Some(peak_stretch(c10, c01))
    };
    let max_pa = peak.map_or(2.0 * c10, |l| hyperelastic_pressure(l, c10, c01));
    if !(p > VACUUM_PA && p < max_pa) {
        return Err(ModelError::PressureOutOfRange {
            pressure_pa: p,
            min_pa: VACUUM_PA,
            max_pa,
            c10_pa: c10,
            c01_pa: c01,
        });
    }
    match peak {
        None => Ok((2.0 * c10 / (2.0 * c10 - p)).cbrt()),
        Some(peak) => Ok(solve_increasing(
            |l| hyperelastic_pressure(l, c10, c01) - p,
            lower_bracket(p, c10, c01),
            peak,
        )),
    }
}

/// Pressure that holds the centreline at stretch λ (the forward model).
pub fn hyperelastic_pressure(stretch: f64, c10_pa: f64, c01_pa: f64) -> f64 {
    let inv = 1.0 / stretch;
    2.0 * c10_pa * (1.0 - inv.powi(3)) + 2.0 * c01_pa * (inv - inv.powi(4))
}

/// Stretch at which the C01 > 0 pressure curve peaks: root of
/// 2·C01·λ³ − 6·C10·λ − 8·C01 = 0 (the curve rises monotonically below it).
fn peak_stretch(c10: f64, c01: f64) -> f64 {
    let g = |l: f64| 2.0 * c01 * l.powi(3) - 6.0 * c10 * l - 8.0 * c01;
    let mut hi = 2.0;
    while g(hi) < 0.0 {
        hi *= 2.0;
    }
    solve_increasing(g, 1.0, hi)
}

fn lower_bracket(p: f64, c10: f64, c01: f64) -> f64 {
    let mut lo = 0.5;
    while hyperelastic_pressure(lo, c10, c01) > p {
        lo *= 0.5;
    }
    lo
}

/// Root of a function increasing on [lo, hi] with f(lo) ≤ 0 ≤ f(hi), by bisection
/// to the last bit (64 halvings of a bracket inside (0, 2^64) are enough).
fn solve_increasing(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Free-bending arc of one segment at relative pressure `p` (pressure branch).
///
/// θ_p = l0·(λ' − 1)/(H1 + H0), L_p = l0·λ', κ_p = θ_p / L_p.
pub fn pressure_arc(pressure_pa: f64, cal: &FingerCalibration) -> Result<SegmentArc, ModelError> {
    let stretch = centreline_stretch(pressure_pa, cal)?;
    let l0 = cal.segment_rest_length_m();
    let bend_rad = l0 * (stretch - 1.0) / (cal.centreline_offset_m + cal.constraint_thickness_m);
    let length_m = l0 * stretch;
    Ok(SegmentArc {
        bend_rad,
        length_m,
        curvature_per_m: bend_rad / length_m,
    })
}

/// Normalised resistance R̂ = (R − R_lead) / R0 of segment `segment`.
pub fn normalised_resistance(
    resistance_ohm: f64,
    segment: usize,
    cal: &FingerCalibration,
) -> Result<f64, ModelError> {
    let r = ensure_finite("segment resistance", resistance_ohm)?;
    let seg = segment_calibration(segment, cal)?;
    Ok((r - seg.lead_ohm) / seg.r0_ohm)
}

/// Forward resistance model (eq 15): R̂ = γ·λ² + (1 − γ)/λ.
pub fn resistance_ratio_from_stretch(stretch: f64, gamma: f64) -> f64 {
    gamma * stretch * stretch + (1.0 - gamma) / stretch
}

/// Smallest sensor stretch the model accepts for a finger: above the minimum
/// of the resistance curve and where the centreline arc stays positive.
fn min_sensor_stretch(gamma: f64, cal: &FingerCalibration) -> f64 {
    let curve_min = ((1.0 - gamma) / (2.0 * gamma)).cbrt();
    let arc_min =
        1.0 - cal.constraint_thickness_m / (cal.centreline_offset_m + cal.constraint_thickness_m);
    curve_min.max(arc_min)
}

/// Sensor stretch λ_s of segment `segment` from its normalised resistance:
/// the root near 1 of γ·λ³ − R̂·λ + (1 − γ) = 0, solved exactly (the
/// trigonometric form of the cubic, polished by one Newton step).
pub fn sensor_stretch(
    ratio: f64,
    segment: usize,
    cal: &FingerCalibration,
) -> Result<f64, ModelError> {
    let gamma = segment_calibration(segment, cal)?.gamma;
    stretch_above_minimum(ratio, segment, gamma, min_sensor_ratio(gamma, cal))
}

/// Smallest normalised resistance a segment of gain `gamma` accepts.
fn min_sensor_ratio(gamma: f64, cal: &FingerCalibration) -> f64 {
    resistance_ratio_from_stretch(min_sensor_stretch(gamma, cal), gamma)
}

/// [`sensor_stretch`] with the segment's smallest ratio already known.
fn stretch_above_minimum(
    ratio: f64,
    segment: usize,
    gamma: f64,
    min_ratio: f64,
) -> Result<f64, ModelError> {
    let ratio = ensure_finite("normalised resistance", ratio)?;
    if ratio <= min_ratio {
        return Err(ModelError::ResistanceOutOfRange {
            segment,
            ratio,
            gamma,
            min_ratio,
        });
    }
    Ok(largest_cubic_root(gamma, ratio))
}

/// Largest real root of γ·λ³ − R̂·λ + (1 − γ) = 0, for R̂ above the curve's
/// minimum (so three real roots exist, or a double one).
///
/// f(λ) = γ·λ³ − R̂·λ + (1 − γ) is convex for λ > 0 and its largest root lies
/// right of its minimum at λm = √(R̂/3γ). The tangent at λ = 1 meets zero at
/// or right of that root (convexity), and Newton's method from any point
/// right of the root descends onto it monotonically: a few multiplications
/// instead of acos and cos. Near the double root, where Newton slows, the
/// trigonometric form answers.
fn largest_cubic_root(gamma: f64, ratio: f64) -> f64 {
    largest_cubic_root_newton(gamma, ratio)
        .unwrap_or_else(|| largest_cubic_root_trigonometric(gamma, ratio))
}

/// [`largest_cubic_root`] by Newton's method from the tangent at λ = 1;
/// `None` where that start is not right of the root or Newton is slow.
fn largest_cubic_root_newton(gamma: f64, ratio: f64) -> Option<f64> {
    const MAX_STEPS: usize = 12;
    let slope_at_one = 3.0 * gamma - ratio;
    // Inputs are finite (checked by the caller); only a zero slope is left out.
    if slope_at_one <= 0.0 {
        return None;
    }
    let mut root = 1.0 + (ratio - 1.0) / slope_at_one;
    if root <= (ratio / (3.0 * gamma)).sqrt() {
        return None;
    }
    for _ in 0..MAX_STEPS {
        let f = (gamma * root * root - ratio) * root + (1.0 - gamma);
        let df = 3.0 * gamma * root * root - ratio;
        let step = f / df;
        if step.is_nan() {
            return None;
        }
        // Monotone from the right: done when the step no longer moves the
        // root down (rounding) or is below the last bit.
        if step <= f64::EPSILON * root {
            return Some(if step > 0.0 { root - step } else { root });
        }
        root -= step;
    }
    None
}

/// [`largest_cubic_root`] by the trigonometric form of the cubic, polished
/// by one Newton step.
fn largest_cubic_root_trigonometric(gamma: f64, ratio: f64) -> f64 {
    // Depressed cubic λ³ + pλ + q = 0.
    let p = -ratio / gamma;
    let q = (1.0 - gamma) / gamma;
    let m = 2.0 * (-p / 3.0).sqrt();
    let arg = (3.0 * q / (p * m)).clamp(-1.0, 1.0);
    let root = m * (arg.acos() / 3.0).cos();
    // One Newton step removes the rounding of acos/cos near the double root.
    let f = gamma * root.powi(3) - ratio * root + (1.0 - gamma);
    let df = 3.0 * gamma * root * root - ratio;
    if df > f64::EPSILON * ratio {
        root - f / df
    } else {
        root
    }
}

/// Measured arc of one segment from its normalised resistance (resistance
/// branch) at finger pressure `pressure_pa`.
///
/// The bottom layer stretches with pressure by ε = `axial_strain_per_pa` · p,
/// to l_b = l0·(1 + ε); the sensor, H0 above it, is l0·λ_s long, so
/// θ_r = (l0·λ_s − l_b)/H0, L_r = l_b + θ_r·(H1 + H0), κ_r = θ_r / L_r
/// (MODELS.md's form at ε = 0).
pub fn resistance_arc(
    ratio: f64,
    segment: usize,
    pressure_pa: f64,
    cal: &FingerCalibration,
) -> Result<SegmentArc, ModelError> {
    let p = ensure_finite("finger pressure", pressure_pa)?;
    let gamma = segment_calibration(segment, cal)?.gamma;
    let min_ratio = min_sensor_ratio(gamma, cal);
    let stretch = stretch_above_minimum(ratio, segment, gamma, min_ratio)?;
    positive_arc(
        arc_from_sensor_stretch(stretch, bottom_strain(p, cal), cal),
        (segment, ratio, gamma, min_ratio),
    )
}

/// `arc` if its centreline length is positive (a bottom layer stretched by
/// pressure can leave none at the smallest accepted R̂), else the range
/// error of the segment `(index, R̂, γ, smallest R̂)`.
fn positive_arc(
    arc: SegmentArc,
    (segment, ratio, gamma, min_ratio): (usize, f64, f64, f64),
) -> Result<SegmentArc, ModelError> {
    if arc.length_m > 0.0 && arc.curvature_per_m.is_finite() {
        Ok(arc)
    } else {
        Err(ModelError::ResistanceOutOfRange {
            segment,
            ratio,
            gamma,
            min_ratio,
        })
    }
}

/// Strain of the bottom layer at relative pressure `pressure_pa`.
pub fn bottom_strain(pressure_pa: f64, cal: &FingerCalibration) -> f64 {
    cal.axial_strain_per_pa * pressure_pa
}

/// θ_r, L_r and κ_r from the sensor stretch λ_s and the bottom-layer strain ε.
fn arc_from_sensor_stretch(stretch: f64, strain: f64, cal: &FingerCalibration) -> SegmentArc {
    let l0 = cal.segment_rest_length_m();
    let bottom = l0 * (1.0 + strain);
    let bend_rad = (l0 * stretch - bottom) / cal.constraint_thickness_m;
    let length_m = bottom + bend_rad * (cal.centreline_offset_m + cal.constraint_thickness_m);
    SegmentArc {
        bend_rad,
        length_m,
        curvature_per_m: bend_rad / length_m,
    }
}

/// Segment `seg`'s free-bending curvature from the PVC pressure branch's
/// κ_p: `free_bend_gain` · κ_p + `free_bend_quadratic_m` · κ_p·|κ_p|.
pub fn free_curvature(kappa_p: f64, seg: &super::SegmentCalibration) -> f64 {
    seg.free_bend_gain * kappa_p + seg.free_bend_quadratic_m * kappa_p * kappa_p.abs()
}

/// Least-squares free-bending curve of one segment, `(gain, quadratic)`,
/// from free-motion readings `(κ_p, κ_r)` (pressure-branch and measured
/// curvature, no contact): κ_r ≈ gain · κ_p + quadratic · κ_p·|κ_p|.
/// `None` when the readings cannot tell the two terms apart (fewer than
/// two distinct pressures) or the gain is not positive.
pub fn fit_free_bending(readings: &[(f64, f64)]) -> Option<(f64, f64)> {
    let (mut aa, mut ab, mut bb, mut ay, mut by) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &(kp, kr) in readings {
        if !(kp.is_finite() && kr.is_finite()) {
            continue;
        }
        let (a, b) = (kp, kp * kp.abs());
        aa += a * a;
        ab += a * b;
        bb += b * b;
        ay += a * kr;
        by += b * kr;
    }
    let det = aa * bb - ab * ab;
    // NaN compares false, so it is refused too.
    if det.is_nan() || det <= 1e-12 * aa * bb {
        return None;
    }
    let gain = (ay * bb - by * ab) / det;
    let quadratic = (aa * by - ab * ay) / det;
    (gain > 0.0 && quadratic.is_finite()).then_some((gain, quadratic))
}

/// Standard deviation of Δκ of one segment without contact [1/m]: the
/// resistance noise through the resistance branch (∂κ_r/∂R̂ · σ_R/R0), the
/// pressure noise through the pressure branch (∂κ_p/∂p · σ_p) and the
/// free-bending model's relative error (`free_bending_error` · |κ_p|),
/// independent, added in quadrature. Derivatives by central differences.
pub fn delta_curvature_sigma(
    pressure_pa: f64,
    ratio: f64,
    segment: usize,
    cal: &FingerCalibration,
) -> Result<f64, ModelError> {
    let seg = segment_calibration(segment, cal)?;
    let ratio_sigma = cal.resistance_noise_ohm / seg.r0_ohm;
    let kr = |r: f64| resistance_arc(r, segment, pressure_pa, cal).map(|a| a.curvature_per_m);
    let dkr = (kr(ratio + ratio_sigma)? - kr(ratio - ratio_sigma)?) / 2.0;
    let sp = cal.pressure_noise_pa;
    let kp = |p: f64| pressure_arc(p, cal).map(|a| a.curvature_per_m);
    let dkp = match (kp(pressure_pa + sp), kp(pressure_pa - sp)) {
        (Ok(hi), Ok(lo)) => (free_curvature(hi, seg) - free_curvature(lo, seg)) / 2.0,
        _ => 0.0,
    };
    let model = cal.free_bending_error * free_curvature(kp(pressure_pa)?, seg).abs();
    Ok((dkr * dkr + dkp * dkp + model * model).sqrt())
}

/// Where a contact is from the Δκ pattern along the finger.
///
/// A force at arc position s_c bends every element before s_c back in
/// proportion to its lever arm s_c − s (and none beyond), so segment i's
/// mean Δκ is c · g_i(s_c), g_i = mean over the segment of max(s_c − s, 0).
/// The position minimising Σ ((Δκ_i − c·g_i)/σ_i)², c ≥ 0 at its best for
/// each s_c, over a grid of `CONTACT_GRID` points along (0, L]. The segment
/// is the one holding s_c. With one segment held back the pattern places
/// the contact only within it: the segment's far end is reported.
///
/// A contact is there when a segment is held back, or when the fitted
/// force's significance c/σ_c = Σ w·g·Δκ / √(Σ w·g²) (w = 1/σ_i²) exceeds
/// `sigmas`: a force holds back every segment before it, so their Δκ
/// together show a contact none of them shows alone. `None` otherwise.
pub fn locate_contact(
    segments: &[SegmentEstimate],
    length_m: f64,
    sigmas: f64,
) -> Option<ContactLocation> {
    if segments.is_empty() {
        return None;
    }
    let n = segments.len();
    let l0 = length_m / n as f64;
    let lever = |i: usize, sc: f64| -> f64 {
        let (a, b) = (i as f64 * l0, (i + 1) as f64 * l0);
        if sc <= a {
            0.0
        } else if sc >= b {
            sc - 0.5 * (a + b)
        } else {
            (sc - a).powi(2) / (2.0 * l0)
        }
    };
    // (misfit, significance of the fitted force) at s_c.
    let fit = |sc: f64| -> (f64, f64) {
        let (mut sgy, mut sgg) = (0.0, 0.0);
        for (i, s) in segments.iter().enumerate() {
            let w = 1.0 / s.delta_sigma_per_m.max(f64::MIN_POSITIVE).powi(2);
            let g = lever(i, sc);
            sgy += w * g * s.delta_curvature_per_m;
            sgg += w * g * g;
        }
        let c = if sgg > 0.0 { (sgy / sgg).max(0.0) } else { 0.0 };
        let misfit = segments
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let r = s.delta_curvature_per_m - c * lever(i, sc);
                r * r / s.delta_sigma_per_m.max(f64::MIN_POSITIVE).powi(2)
            })
            .sum();
        let significance = if sgg > 0.0 { sgy / sgg.sqrt() } else { 0.0 };
        (misfit, significance)
    };
    let fits: Vec<(f64, (f64, f64))> = (1..=CONTACT_GRID)
        .map(|k| length_m * k as f64 / CONTACT_GRID as f64)
        .map(|sc| (sc, fit(sc)))
        .collect();
    let best = fits.iter().map(|f| f.1 .0).fold(f64::INFINITY, f64::min);
    // Where the pattern cannot tell positions apart (one held-back
    // segment fits any s_c inside it), the most distal of them.
    let &(position_m, (_, significance)) = fits
        .iter()
        .rev()
        .find(|f| f.1 .0 <= best + 1e-9 * (1.0 + best))?;
    if !(segments.iter().any(|s| s.held_back) || significance > sigmas) {
        return None;
    }
    let segment = (((position_m / l0).ceil() as usize).max(1) - 1).min(n - 1);
    Some(ContactLocation {
        segment,
        position_m,
    })
}

/// Points along the finger [`locate_contact`] tries.
pub const CONTACT_GRID: usize = 200;

/// Where the contact of `estimate` is, placed on `averaged_delta_per_m`
/// (each segment's Δκ averaged over the last few samples) instead of the
/// sample's own Δκ: whether there is a contact is the sample's own
/// decision ([`FingerEstimate::contact`]), so a touch or a release is seen
/// at once, while where it is, which a sample's noise moves by millimetres,
/// comes from the average. `None` when the sample has no contact; the
/// sample's own location when the average cannot place one (or has
/// another length).
pub fn averaged_contact(
    estimate: &FingerEstimate,
    averaged_delta_per_m: &[f64],
    length_m: f64,
) -> Option<ContactLocation> {
    let own = estimate.contact?;
    if averaged_delta_per_m.len() != estimate.segments.len() {
        return Some(own);
    }
    let averaged: Vec<SegmentEstimate> = estimate
        .segments
        .iter()
        .zip(averaged_delta_per_m)
        .map(|(s, &delta)| SegmentEstimate {
            delta_curvature_per_m: delta,
            // The sample has a contact: the average only places it.
            held_back: true,
            ..*s
        })
        .collect();
    Some(locate_contact(&averaged, length_m, 0.0).unwrap_or(own))
}

/// Moves along one arc of curvature `curvature` and length `length`.
///
/// Closed form of x += (cos a − cos(a + κs))/κ, y += (sin(a + κs) − sin a)/κ,
/// written with sinc so it is exact and smooth through κ = 0.
pub fn advance_along_arc(start: PlanarPose, curvature: f64, length: f64) -> PlanarPose {
    let half = 0.5 * curvature * length;
    let chord = length * sinc(half);
    let (sin, cos) = (start.heading_rad + half).sin_cos();
    PlanarPose {
        x_m: start.x_m + chord * sin,
        y_m: start.y_m + chord * cos,
        heading_rad: start.heading_rad + 2.0 * half,
    }
}

fn sinc(t: f64) -> f64 {
    sinc_of(t, t.sin())
}

/// sin(t)/t given sin(t), exact and smooth through t = 0.
fn sinc_of(t: f64, sin_t: f64) -> f64 {
    if t.abs() < 1e-4 {
        1.0 - t * t / 6.0
    } else {
        sin_t / t
    }
}

/// End pose after the arcs, base to tip, starting at `base`: the fold of
/// [`advance_along_arc`], turning a unit heading instead of evaluating the
/// heading's sine and cosine again for every arc.
pub fn finger_tip(base: PlanarPose, arcs: &[SegmentArc]) -> PlanarPose {
    tip_along(base, arcs.iter().map(|a| (a.curvature_per_m, a.length_m)))
}

/// [`finger_tip`] over arcs given as (κ, L).
fn tip_along(base: PlanarPose, arcs: impl Iterator<Item = (f64, f64)>) -> PlanarPose {
    let mut heading = base.heading_rad.sin_cos();
    let mut tip = base;
    for (curvature, length) in arcs {
        let half = 0.5 * curvature * length;
        let (half_sin, half_cos) = half.sin_cos();
        let chord = length * sinc_of(half, half_sin);
        let (dx, dy) = turned(heading, (half_sin, half_cos));
        tip.x_m += chord * dx;
        tip.y_m += chord * dy;
        tip.heading_rad += 2.0 * half;
        heading = turned(heading, double_angle(half_sin, half_cos));
    }
    tip
}

/// (sin 2a, cos 2a) from (sin a, cos a).
fn double_angle(sin_a: f64, cos_a: f64) -> (f64, f64) {
    (2.0 * sin_a * cos_a, cos_a * cos_a - sin_a * sin_a)
}

/// Centreline points: the base, then `points_per_segment` evenly spaced
/// points along each arc (the last of each is the segment's end).
///
/// Every step along one arc has the same chord, turned by the same angle
/// κ·Δs from the last, so the points come from one sine and cosine per
/// segment and rotations; they agree with [`advance_along_arc`] from the
/// base to within 1e-14 m over a finger.
pub fn sample_centreline(
    base: PlanarPose,
    arcs: &[SegmentArc],
    points_per_segment: usize,
) -> Vec<[f64; 2]> {
    let per = points_per_segment.max(1);
    let mut points = Vec::with_capacity(arcs.len() * per + 1);
    let (mut x, mut y) = (base.x_m, base.y_m);
    points.push([x, y]);
    // Unit heading (sin h, cos h): h is measured from +y toward +x.
    let mut heading = base.heading_rad.sin_cos();
    for arc in arcs {
        let ds = arc.length_m / per as f64;
        let half = 0.5 * arc.curvature_per_m * ds;
        let (half_sin, half_cos) = half.sin_cos();
        let chord = ds * sinc_of(half, half_sin);
        // The whole step's turn by the double-angle formulas.
        let turn = (
            2.0 * half_sin * half_cos,
            half_cos * half_cos - half_sin * half_sin,
        );
        for _ in 0..per {
            let (dx, dy) = turned(heading, (half_sin, half_cos));
            x += chord * dx;
            y += chord * dy;
            points.push([x, y]);
            heading = turned(heading, turn);
        }
    }
    points
}

/// The unit heading `(sin h, cos h)` turned by an angle given as `(sin a, cos a)`.
fn turned((sin_h, cos_h): (f64, f64), (sin_a, cos_a): (f64, f64)) -> (f64, f64) {
    (sin_h * cos_a + cos_h * sin_a, cos_h * cos_a - sin_h * sin_a)
}

/// Both branches, Δκ and contact for every segment of one finger, and the
/// measured fingertip. `ratios` holds R̂ per segment, base to tip.
///
/// Derives the calibration's constants on every call; a caller estimating
/// many samples of one finger keeps a [`FingerModel`] instead.
pub fn estimate_finger(
    pressure_pa: f64,
    ratios: &[f64],
    cal: &FingerCalibration,
) -> Result<FingerEstimate, ModelError> {
    FingerModel::new(cal)?.estimate(pressure_pa, ratios)
}

/// One finger's calibration with what depends on it alone worked out once:
/// each segment's smallest accepted R̂.
#[derive(Debug, Clone, PartialEq)]
pub struct FingerModel {
    calibration: FingerCalibration,
    /// (γ, smallest R̂) per segment.
    segments: Vec<(f64, f64)>,
}

impl FingerModel {
    /// Works out the constants of `cal`.
    pub fn new(cal: &FingerCalibration) -> Result<Self, ModelError> {
        cal.validate()?;
        Ok(Self {
            calibration: cal.clone(),
            segments: cal
                .segments
                .iter()
                .map(|seg| (seg.gamma, min_sensor_ratio(seg.gamma, cal)))
                .collect(),
        })
    }

    /// The calibration this model was made from.
    pub fn calibration(&self) -> &FingerCalibration {
        &self.calibration
    }

    /// What [`estimate_finger`] gives for this calibration.
    pub fn estimate(&self, pressure_pa: f64, ratios: &[f64]) -> Result<FingerEstimate, ModelError> {
        let cal = &self.calibration;
        if ratios.len() != self.segments.len() {
            return Err(ModelError::CountMismatch {
                what: "segment resistance ratios",
                expected: self.segments.len(),
                got: ratios.len(),
            });
        }
        let pressure = pressure_arc(pressure_pa, cal)?;
        let strain = bottom_strain(pressure_pa, cal);
        let segments = ratios
            .iter()
            .zip(&self.segments)
            .enumerate()
            .map(|(i, (&ratio, &(gamma, min_ratio)))| {
                let stretch = stretch_above_minimum(ratio, i, gamma, min_ratio)?;
                let resistance = positive_arc(
                    arc_from_sensor_stretch(stretch, strain, cal),
                    (i, ratio, gamma, min_ratio),
                )?;
                let free = free_curvature(pressure.curvature_per_m, &cal.segments[i]);
                let delta = free - resistance.curvature_per_m;
                let sigma = delta_curvature_sigma(pressure_pa, ratio, i, cal)?;
                Ok(SegmentEstimate {
                    pressure,
                    resistance,
                    delta_curvature_per_m: delta,
                    delta_sigma_per_m: sigma,
                    held_back: delta > cal.held_back_sigmas * sigma,
                })
            })
            .collect::<Result<Vec<_>, ModelError>>()?;
        // `finger_tip` over the measured arcs, without collecting them first.
        let tip = tip_along(
            PlanarPose::default(),
            segments
                .iter()
                .map(|s| (s.resistance.curvature_per_m, s.resistance.length_m)),
        );
        let contact = locate_contact(&segments, cal.length_m, cal.held_back_sigmas);
        Ok(FingerEstimate {
            tip,
            segments,
            contact,
        })
    }
}

/// Pose of a finger-frame pose in the palm frame (finger bases on the x axis,
/// fingers bending toward each other, each tilted outward by β).
pub fn finger_to_palm(
    side: FingerSide,
    local: PlanarPose,
    geometry: &GripperGeometry,
) -> PlanarPose {
    // Tilt outward: finger a turns toward −x, which lowers its heading.
    let c = geometry.inclination_rad.cos();
    let s = geometry.inclination_rad.sin();
    let x = local.x_m * c - local.y_m * s;
    let y = local.x_m * s + local.y_m * c;
    let heading = local.heading_rad - geometry.inclination_rad;
    let half = 0.5 * geometry.palm_gap_m;
    match side {
        FingerSide::A => PlanarPose {
            x_m: -half + x,
            y_m: y,
            heading_rad: heading,
        },
        FingerSide::B => PlanarPose {
            x_m: half - x,
            y_m: y,
            heading_rad: -heading,
        },
    }
}

/// Separation across the palm of the two fingers' contact points (eq 32
/// with the contact points in place of the fingertips): |x_b − x_a| minus
/// the pad thickness, while both fingers touch the object; `None`
/// otherwise. `cal_a`, `cal_b` are the fingers' calibrations (their
/// segment rest lengths place the contact points).
///
/// Where the fingers touch an object above or below its widest point, this
/// is less than the object's size by a factor that depends on its shape;
/// [`crate::classify::ShapeClassifier::size_from_separation`] turns it into
/// a size with the object's class.
pub fn contact_separation(
    a: &FingerEstimate,
    b: &FingerEstimate,
    cals: [&FingerCalibration; 2],
    geometry: &GripperGeometry,
) -> Option<f64> {
    let point_a = finger_to_palm(FingerSide::A, a.contact_point(cals[0])?, geometry);
    let point_b = finger_to_palm(FingerSide::B, b.contact_point(cals[1])?, geometry);
    Some((point_b.x_m - point_a.x_m).abs() - geometry.pad_thickness_m)
}

fn segment_calibration(
    segment: usize,
    cal: &FingerCalibration,
) -> Result<&super::SegmentCalibration, ModelError> {
    cal.segments.get(segment).ok_or(ModelError::CountMismatch {
        what: "finger segments",
        expected: cal.segment_count(),
        got: segment + 1,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn held(delta: f64, sigma: f64) -> SegmentEstimate {
        let arc = SegmentArc {
            bend_rad: 0.0,
            length_m: 0.1 / 3.0,
            curvature_per_m: 0.0,
        };
        SegmentEstimate {
            pressure: arc,
            resistance: arc,
            delta_curvature_per_m: delta,
            delta_sigma_per_m: sigma,
            held_back: delta > 3.0 * sigma,
        }
    }

    #[test]
    fn an_averaged_contact_is_placed_on_the_average_but_only_when_the_sample_touches() {
        // The sample's own Δκ (a noisy one) points to the middle segment;
        // the average to a contact near the tip.
        let tip_pattern = lever_pattern(0.09, 30.0);
        let own: Vec<SegmentEstimate> = [1.0, 0.2, 0.0].iter().map(|&d| held(d, 0.05)).collect();
        let own_contact = locate_contact(&own, 0.1, 3.0).expect("held back");
        assert_eq!(own_contact.segment, 1);
        let estimate = FingerEstimate {
            segments: own,
            tip: PlanarPose::default(),
            contact: Some(own_contact),
        };
        let placed = averaged_contact(&estimate, &tip_pattern, 0.1).unwrap();
        assert_eq!(placed.segment, 2);
        assert!((placed.position_m - 0.09).abs() < 1e-3, "{placed:?}");
        // A sample without contact has none, whatever the average says.
        let free = FingerEstimate {
            contact: None,
            ..estimate.clone()
        };
        assert_eq!(averaged_contact(&free, &tip_pattern, 0.1), None);
        // An average of another length: the sample's own.
        assert_eq!(averaged_contact(&estimate, &[1.0], 0.1), Some(own_contact));
    }

    /// Segment means of a lever-arm pattern c·max(s_c − s, 0) along a
    /// finger of three segments, by numerical integration.
    fn lever_pattern(contact_m: f64, c: f64) -> Vec<f64> {
        let l0 = 0.1 / 3.0;
        (0..3)
            .map(|i| {
                let steps = 1000;
                (0..steps)
                    .map(|k| {
                        let s = (i as f64 + (k as f64 + 0.5) / steps as f64) * l0;
                        c * (contact_m - s).max(0.0)
                    })
                    .sum::<f64>()
                    / steps as f64
            })
            .collect()
    }

    #[test]
    fn a_free_bending_curve_is_fitted_back_from_its_readings() {
        let seg = crate::model::SegmentCalibration {
            free_bend_gain: 1.07,
            free_bend_quadratic_m: -0.012,
            ..Default::default()
        };
        let readings: Vec<(f64, f64)> = (-5..=30)
            .map(|k| {
                let kp = f64::from(k) * 0.1;
                (kp, free_curvature(kp, &seg))
            })
            .collect();
        let (gain, quadratic) = fit_free_bending(&readings).unwrap();
        assert!((gain - 1.07).abs() < 1e-9 && (quadratic + 0.012).abs() < 1e-9);
        // One pressure cannot separate the two terms.
        assert_eq!(fit_free_bending(&[(1.0, 1.1), (1.0, 1.1)]), None);
    }

    #[test]
    fn the_contact_is_located_where_the_delta_kappa_pattern_of_its_lever_arms_ends() {
        for contact_m in [0.02, 0.05, 0.07, 0.09, 0.1] {
            let segments: Vec<SegmentEstimate> = lever_pattern(contact_m, 40.0)
                .into_iter()
                .map(|d| held(d, 0.01))
                .collect();
            let found = locate_contact(&segments, 0.1, 3.0).expect("held back");
            let segment = ((contact_m / (0.1 / 3.0)).ceil() as usize - 1).min(2);
            assert_eq!(found.segment, segment, "{contact_m}");
            if segment == 0 {
                // One held-back segment: only the segment is known.
                continue;
            }
            assert!(
                (found.position_m - contact_m).abs() <= 0.1 / CONTACT_GRID as f64,
                "{contact_m}: {found:?}"
            );
        }
        // Nothing held back and a pattern within the noise: no contact.
        let free: Vec<SegmentEstimate> = [0.02, 0.01, 0.0].iter().map(|&d| held(d, 0.01)).collect();
        assert_eq!(locate_contact(&free, 0.1, 3.0), None);
        // No segment held back alone (each Δκ under 3σ), but together the
        // lever-arm pattern of a tip contact is 3.25σ: a contact at the tip.
        let faint: Vec<SegmentEstimate> = lever_pattern(0.1, 0.33)
            .into_iter()
            .map(|d| held(d, 0.01))
            .collect();
        assert!(faint.iter().all(|s| !s.held_back), "{faint:?}");
        let found = locate_contact(&faint, 0.1, 3.0).expect("the pattern together is significant");
        assert_eq!(found.segment, 2);
    }

    #[test]
    fn newton_and_trigonometric_roots_agree_from_the_double_root_up() {
        for gamma in [0.5001f64, 0.6, 0.75, 0.9, 0.99, 1.0] {
            let double_root = ((1.0 - gamma) / (2.0 * gamma)).cbrt();
            let start = double_root.max(0.5);
            for i in 1..=400 {
                let stretch = start + 1.5 * f64::from(i) / 400.0;
                let ratio = resistance_ratio_from_stretch(stretch, gamma);
                let newton = largest_cubic_root(gamma, ratio);
                let trig = largest_cubic_root_trigonometric(gamma, ratio);
                // The fast path answers over the working range of stretch.
                if (1.0..=1.3).contains(&stretch) {
                    assert!(
                        largest_cubic_root_newton(gamma, ratio).is_some(),
                        "γ {gamma} λ {stretch}: Newton did not answer"
                    );
                }
                assert!(
                    (newton - trig).abs() <= 1e-13 * trig,
                    "γ {gamma} λ {stretch}: newton {newton} trig {trig}"
                );
                assert!(
                    (newton - stretch).abs() <= 1e-12 * stretch,
                    "γ {gamma} λ {stretch}"
                );
            }
        }
    }
}
