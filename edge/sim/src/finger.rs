//! A planar PneuNet finger discretised into elements along its length.
//!
//! Physics (independent of the estimator's closed forms):
//! - the chambers turn pressure into a bending moment distributed along the
//!   finger — larger in the middle chambers, rippled chamber by chamber —
//!   that grows slightly faster than linearly with pressure;
//! - each element is a rotational spring with its own bending stiffness
//!   (a smooth seeded variation of ±`stiffness_variation` along the length),
//!   so free bending gives a near-constant but not constant curvature;
//! - the bottom (constraint) layer is nearly inextensible: it stretches a
//!   little with pressure, which the strain sensors see as extra bending;
//! - the centreline lies `centreline_height_m` and the sensor
//!   `sensor_height_m` above the bottom layer, on the convex side, so each
//!   layer's length follows from the element bends;
//! - contact forces (see [`super::contact`]) add moments to the elements
//!   between the base and the contact point.
//!
//! Frame: base at the origin, heading +y, bending toward +x (MODELS.md).

use rand_chacha::ChaCha8Rng;

use super::noise::SmoothProfile;
use super::scenario::FingerBuild;

/// Total free bend of the reference finger per kPa [rad/kPa].
const BEND_PER_KPA: f64 = 0.008_17;
/// Quadratic term of the total free bend [rad/kPa²].
const BEND_PER_KPA2: f64 = 8.33e-5;
/// Bottom-layer strain per kPa.
const AXIAL_STRAIN_PER_KPA: f64 = 1.7e-5;
/// Flexural rigidity of the reference element EI [N·m²].
const FLEXURAL_RIGIDITY_NM2: f64 = 0.004;
/// Chambers along the finger (the moment ripples once per chamber).
const CHAMBERS: f64 = 10.0;
/// Relative depth of the chamber ripple.
const CHAMBER_RIPPLE: f64 = 0.05;
/// Cosine modes of the stiffness variation.
const STIFFNESS_MODES: usize = 3;

/// The built finger: geometry plus per-element stiffness and moment share.
#[derive(Debug, Clone)]
pub struct FingerModel {
    length_m: f64,
    segments: usize,
    sensor_height_m: f64,
    centreline_height_m: f64,
    contact_offset_m: f64,
    bend_gain: f64,
    /// Element rest length / EI_i [rad per N·m].
    compliance: Vec<f64>,
    /// Share of the pressure moment on each element, relative to EI_i
    /// (mean of the moment profile is 1).
    bend_share: Vec<f64>,
}

/// The finger's shape for a given set of element bends.
#[derive(Debug, Clone, PartialEq)]
pub struct FingerPose {
    /// Bend of each element toward +x [rad], base to tip.
    pub bends: Vec<f64>,
    /// Bottom-layer length of every element [m].
    pub bottom_length_m: f64,
    /// Centreline length of each element [m].
    pub centreline_lengths_m: Vec<f64>,
    /// Centreline nodes (element boundaries), base to tip [m].
    pub nodes: Vec<[f64; 2]>,
    /// Heading at each node, from +y toward +x [rad].
    pub headings: Vec<f64>,
    /// Centreline midpoint of each element [m].
    pub midpoints: Vec<[f64; 2]>,
}

impl FingerModel {
    /// Builds a finger, drawing its stiffness variation from `rng`.
    pub fn build(build: &FingerBuild, contact_offset_m: f64, rng: &mut ChaCha8Rng) -> Self {
        let n = build.elements;
        let element_m = build.length_m / n as f64;
        let variation = SmoothProfile::draw(rng, STIFFNESS_MODES);
        let centres: Vec<f64> = (0..n).map(|i| (i as f64 + 0.5) / n as f64).collect();
        let stiffness: Vec<f64> = centres
            .iter()
            .map(|&u| 1.0 + build.stiffness_variation * variation.at(u))
            .collect();
        let moment = normalised_moment_profile(&centres);
        Self {
            length_m: build.length_m,
            segments: build.segments,
            sensor_height_m: build.sensor_height_m,
            centreline_height_m: build.centreline_height_m,
            contact_offset_m,
            bend_gain: build.bend_gain,
            compliance: stiffness
                .iter()
                .map(|s| element_m / (FLEXURAL_RIGIDITY_NM2 * s))
                .collect(),
            bend_share: moment.iter().zip(&stiffness).map(|(m, s)| m / s).collect(),
        }
    }

    /// Number of elements.
    pub fn elements(&self) -> usize {
        self.compliance.len()
    }

    /// Number of sensing segments.
    pub fn segments(&self) -> usize {
        self.segments
    }

    /// Rest length of one sensing segment [m].
    pub fn segment_length_m(&self) -> f64 {
        self.length_m / self.segments as f64
    }

    /// Element compliance: bend per unit moment [rad/(N·m)].
    pub fn compliance(&self, element: usize) -> f64 {
        self.compliance[element]
    }

    /// Element bends without contact at pressure `pressure_pa`.
    pub fn free_bends(&self, pressure_pa: f64) -> Vec<f64> {
        let total = self.bend_gain * total_bend_rad(pressure_pa / 1000.0);
        let per_element = total / self.elements() as f64;
        self.bend_share
            .iter()
            .map(|share| per_element * share)
            .collect()
    }

    /// Bottom-layer strain at pressure `pressure_pa`.
    pub fn axial_strain(&self, pressure_pa: f64) -> f64 {
        AXIAL_STRAIN_PER_KPA * pressure_pa / 1000.0
    }

    /// Integrates the centreline for the given element bends.
    pub fn pose(&self, bends: Vec<f64>, axial_strain: f64) -> FingerPose {
        let n = bends.len();
        let bottom = self.length_m / n as f64 * (1.0 + axial_strain);
        let mut nodes = Vec::with_capacity(n + 1);
        let mut headings = Vec::with_capacity(n + 1);
        let mut midpoints = Vec::with_capacity(n);
        let mut lengths = Vec::with_capacity(n);
        let (mut position, mut heading) = ([0.0, 0.0], 0.0);
        nodes.push(position);
        headings.push(heading);
        for &bend in &bends {
            let length = bottom + bend * self.centreline_height_m;
            midpoints.push(arc_point(position, heading, length / 2.0, bend / 2.0));
            position = arc_point(position, heading, length, bend);
            heading += bend;
            nodes.push(position);
            headings.push(heading);
            lengths.push(length);
        }
        FingerPose {
            bends,
            bottom_length_m: bottom,
            centreline_lengths_m: lengths,
            nodes,
            headings,
            midpoints,
        }
    }

    /// The contact surface at node `node`: the centreline point moved
    /// `contact_offset_m` toward the bending side.
    pub fn surface_node(&self, pose: &FingerPose, node: usize) -> [f64; 2] {
        let inward = inward_normal(pose.headings[node]);
        let p = pose.nodes[node];
        [
            p[0] + self.contact_offset_m * inward[0],
            p[1] + self.contact_offset_m * inward[1],
        ]
    }

    /// Element indices of sensing segment `segment`.
    pub fn segment_elements(&self, segment: usize) -> std::ops::Range<usize> {
        let per = self.elements() / self.segments;
        segment * per..(segment + 1) * per
    }

    /// The sensing segment an element belongs to.
    pub fn segment_of(&self, element: usize) -> usize {
        (element / (self.elements() / self.segments)).min(self.segments - 1)
    }

    /// True stretch of each segment's strain sensor: its length (bottom
    /// layer plus bend × sensor height, element by element) over its rest
    /// length.
    pub fn sensor_stretches(&self, pose: &FingerPose) -> Vec<f64> {
        let rest = self.segment_length_m();
        (0..self.segments)
            .map(|s| {
                let length: f64 = self
                    .segment_elements(s)
                    .map(|i| pose.bottom_length_m + pose.bends[i] * self.sensor_height_m)
                    .sum();
                length / rest
            })
            .collect()
    }

    /// True mean centreline curvature of each segment [1/m]: total bend
    /// over centreline length.
    pub fn segment_curvatures(&self, pose: &FingerPose) -> Vec<f64> {
        (0..self.segments)
            .map(|s| {
                let range = self.segment_elements(s);
                let bend: f64 = pose.bends[range.clone()].iter().sum();
                let length: f64 = pose.centreline_lengths_m[range].iter().sum();
                bend / length
            })
            .collect()
    }
}

/// Total free bend of the reference finger at `p_kpa` [rad]; odd in p so
/// that vacuum bends the other way.
fn total_bend_rad(p_kpa: f64) -> f64 {
    BEND_PER_KPA * p_kpa + BEND_PER_KPA2 * p_kpa * p_kpa.abs()
}

/// Pressure-moment profile at element centres `u` (0 base, 1 tip): larger
/// in the middle chambers, rippled per chamber, scaled to mean 1.
fn normalised_moment_profile(centres: &[f64]) -> Vec<f64> {
    use std::f64::consts::PI;
    let raw: Vec<f64> = centres
        .iter()
        .map(|&u| {
            (0.8 + 0.35 * (PI * u).sin()) * (1.0 + CHAMBER_RIPPLE * (2.0 * PI * CHAMBERS * u).cos())
        })
        .collect();
    let mean = raw.iter().sum::<f64>() / raw.len() as f64;
    raw.iter().map(|m| m / mean).collect()
}

/// The point reached from `start` with heading `heading` along an arc of
/// length `length` that turns by `bend` toward +x (exact, robust at 0).
fn arc_point(start: [f64; 2], heading: f64, length: f64, bend: f64) -> [f64; 2] {
    let half = bend / 2.0;
    let chord = if half.abs() < 1e-9 {
        length * (1.0 - half * half / 6.0)
    } else {
        length * half.sin() / half
    };
    let direction = heading + half;
    [
        start[0] + chord * direction.sin(),
        start[1] + chord * direction.cos(),
    ]
}

/// Unit normal toward the bending side for a heading (from +y toward +x).
pub(crate) fn inward_normal(heading: f64) -> [f64; 2] {
    [heading.cos(), -heading.sin()]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::noise::stream_rng;

    fn finger() -> FingerModel {
        FingerModel::build(&FingerBuild::default(), 0.0, &mut stream_rng(5, 0))
    }

    #[test]
    fn unbent_finger_is_a_straight_line_of_its_length() {
        let f = finger();
        let pose = f.pose(f.free_bends(0.0), 0.0);
        let tip = pose.nodes[f.elements()];
        assert!(tip[0].abs() < 1e-15);
        assert!((tip[1] - 0.1).abs() < 1e-12);
        assert!(f
            .sensor_stretches(&pose)
            .iter()
            .all(|&s| (s - 1.0).abs() < 1e-12));
    }

    #[test]
    fn constant_bends_trace_a_circular_arc() {
        let f = finger();
        let n = f.elements();
        let pose = f.pose(vec![0.5 / n as f64; n], 0.0);
        // Centreline length L + 0.5 · H_c, total turn 0.5 rad: radius = length / 0.5.
        let radius = (0.1 + 0.5 * 0.015) / 0.5;
        for p in &pose.nodes {
            let d = ((p[0] - radius).powi(2) + p[1].powi(2)).sqrt();
            assert!((d - radius).abs() < 1e-12, "{d} vs {radius}");
        }
    }

    #[test]
    fn free_bend_at_30_kpa_is_about_a_third_of_a_radian() {
        let f = finger();
        let total: f64 = f.free_bends(30_000.0).iter().sum();
        assert!((0.27..0.37).contains(&total), "{total}");
    }
}
