//! Quasi-static contact of a finger with a rigid object.
//!
//! Frictionless unilateral contact solved as a small complementarity
//! problem: contact forces `f ≥ 0` at finger points, gaps `g ≥ 0`, `f·g = 0`.
//! Candidates are the finger's contact-surface nodes against the object
//! and the object's corners against the finger's surface polyline (so a
//! triangle's vertex cannot slip between two nodes). Each outer iteration
//! linearises gap versus force through the element compliances (the
//! force's moment bends every element between the base and the contact
//! point), solves that linear problem by projected Gauss–Seidel, applies
//! the forces and integrates the shape again, until nothing penetrates.

use super::finger::{FingerModel, FingerPose};

/// Largest accepted penetration at convergence [m].
pub const PENETRATION_TOLERANCE_M: f64 = 1e-8;
/// Candidates closer than this take part in the linear problem [m].
const ACTIVATION_GAP_M: f64 = 1e-5;
/// A corner deeper than this behind the finger surface is not in contact [m].
const CORNER_BAND_M: f64 = 0.03;
/// Outer (geometric) iterations.
const MAX_ITERATIONS: usize = 80;
/// Projected Gauss–Seidel sweeps per outer iteration.
const PGS_SWEEPS: usize = 200;

/// A rigid object in a finger's frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Obstacle {
    /// A disc.
    Circle { centre: [f64; 2], radius: f64 },
    /// A convex polygon, vertices counter-clockwise.
    Polygon { vertices: Vec<[f64; 2]> },
}

impl Obstacle {
    /// Signed distance from `p` to the boundary (negative inside) and the
    /// outward unit normal at the nearest boundary point.
    pub fn signed_distance(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        match self {
            Obstacle::Circle { centre, radius } => {
                let d = sub(p, *centre);
                let r = norm(d);
                let normal = if r > 0.0 {
                    scale(d, 1.0 / r)
                } else {
                    [1.0, 0.0]
                };
                (r - radius, normal)
            }
            Obstacle::Polygon { vertices } => polygon_distance(vertices, p),
        }
    }

    /// The boundary feature nearest to `p`.
    pub fn nearest_feature(&self, p: [f64; 2]) -> Feature {
        match self {
            Obstacle::Circle { .. } => Feature::Round,
            Obstacle::Polygon { vertices } => nearest_polygon_feature(vertices, p),
        }
    }

    /// Gap and normal of `p` measured against one boundary feature: an
    /// edge's supporting line while `p` projects onto the edge, a vertex
    /// while `p` is outside; otherwise the plain signed distance.
    ///
    /// A point that pressed into an edge keeps being pushed out along that
    /// edge's normal even when it has got closer to another edge.
    pub fn gap_to(&self, p: [f64; 2], feature: Feature) -> (f64, [f64; 2]) {
        let (Obstacle::Polygon { vertices }, Feature::Edge(_) | Feature::Vertex(_)) =
            (self, feature)
        else {
            return self.signed_distance(p);
        };
        let n = vertices.len();
        match feature {
            Feature::Edge(i) => {
                let (a, b) = (vertices[i % n], vertices[(i + 1) % n]);
                let along = sub(b, a);
                let length = norm(along);
                let t = dot(sub(p, a), along) / (length * length);
                if (0.0..=1.0).contains(&t) {
                    let outward = [along[1] / length, -along[0] / length];
                    return (dot(sub(p, a), outward), outward);
                }
                self.signed_distance(p)
            }
            Feature::Vertex(i) => {
                let (gap, normal) = self.signed_distance(p);
                let d = sub(p, vertices[i % n]);
                let r = norm(d);
                if gap < 0.0 || r == 0.0 {
                    (gap, normal)
                } else {
                    (r, scale(d, 1.0 / r))
                }
            }
            Feature::Round => self.signed_distance(p),
        }
    }

    /// The corners (none for a circle).
    pub fn corners(&self) -> &[[f64; 2]] {
        match self {
            Obstacle::Circle { .. } => &[],
            Obstacle::Polygon { vertices } => vertices,
        }
    }
}

/// A part of an object's boundary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feature {
    /// A circle's boundary.
    Round,
    /// Polygon edge from vertex `i` to vertex `i + 1`.
    Edge(usize),
    /// Polygon vertex `i`.
    Vertex(usize),
}

/// Which finger point a contact acts on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactKind {
    /// Surface node `n` (end of element `n − 1`) against the object.
    Node(usize),
    /// Object corner `k` against the finger surface.
    Corner(usize),
}

/// One contact of a finger with the object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    pub kind: ContactKind,
    /// Element the contact point lies on, and the fraction along it.
    pub element: usize,
    pub fraction: f64,
    /// Contact point on the finger surface [m].
    pub point: [f64; 2],
    /// Direction of the force on the finger (the gap grows along it).
    pub normal: [f64; 2],
    /// Gap (negative: penetration) [m].
    pub gap_m: f64,
    /// Normal force on the finger [N].
    pub force_n: f64,
}

/// The equilibrium of one finger.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactSolution {
    pub pose: FingerPose,
    /// Contacts that carry force.
    pub contacts: Vec<Contact>,
    /// Deepest penetration left [m] (0 when none).
    pub penetration_m: f64,
    /// Outer iterations used (over all continuation steps).
    pub iterations: usize,
    /// The last step met the tolerances.
    pub converged: bool,
    /// Penetration of the last step's first guess [m].
    pub start_penetration_m: f64,
}

/// Where a quasi-static solve ended: enough to continue from it at the
/// next pressure against the same object.
#[derive(Debug, Clone, PartialEq)]
pub struct Continuation {
    pub pressure_pa: f64,
    pose: FingerPose,
    loaded: Vec<Contact>,
}

/// Solves the finger's shape at `pressure_pa`, resting on `obstacle`
/// (from scratch; see [`solve_continued`]).
pub fn solve(
    finger: &FingerModel,
    pressure_pa: f64,
    obstacle: Option<&Obstacle>,
) -> ContactSolution {
    solve_continued(finger, pressure_pa, obstacle, None).0
}

/// Solves the finger's shape at `pressure_pa`, continuing from `from` (a
/// previous solve against the same object) when given.
///
/// Quasi-static continuation: from the previous loaded state — or from the
/// pressure at which the free finger first touches — the pressure moves in
/// steps of at most [`MAX_PRESSURE_STEP_PA`], each solved from the previous
/// step's forces, so every step starts from a shallow penetration whose
/// nearest boundary feature is the one the finger actually pressed into.
pub fn solve_continued(
    finger: &FingerModel,
    pressure_pa: f64,
    obstacle: Option<&Obstacle>,
    from: Option<&Continuation>,
) -> (ContactSolution, Continuation) {
    let Some(obstacle) = obstacle else {
        return free(finger, pressure_pa);
    };
    if let Some(from) = from.filter(|c| !c.loaded.is_empty()) {
        return march(finger, obstacle, from.clone(), pressure_pa);
    }
    if !penetrates_free(finger, pressure_pa, obstacle) {
        return free(finger, pressure_pa);
    }
    let touch = touching_pressure(finger, pressure_pa, obstacle);
    let start = free(finger, touch).1;
    march(finger, obstacle, start, pressure_pa)
}

/// The free finger at `pressure_pa`.
fn free(finger: &FingerModel, pressure_pa: f64) -> (ContactSolution, Continuation) {
    let pose = finger.pose(
        finger.free_bends(pressure_pa),
        finger.axial_strain(pressure_pa),
    );
    let solution = ContactSolution {
        pose: pose.clone(),
        contacts: Vec::new(),
        penetration_m: 0.0,
        iterations: 0,
        converged: true,
        start_penetration_m: 0.0,
    };
    let state = Continuation {
        pressure_pa,
        pose,
        loaded: Vec::new(),
    };
    (solution, state)
}

/// Moves the pressure from `state` to `target` in adaptive steps.
fn march(
    finger: &FingerModel,
    obstacle: &Obstacle,
    mut state: Continuation,
    target: f64,
) -> (ContactSolution, Continuation) {
    let mut step = MAX_PRESSURE_STEP_PA;
    let mut iterations = 0;
    let mut solution = None;
    while solution.is_none() || state.pressure_pa != target {
        let remaining = target - state.pressure_pa;
        let next = if remaining.abs() <= step {
            target
        } else {
            state.pressure_pa + step.copysign(remaining)
        };
        let (trial, loaded) = solve_at(finger, next, obstacle, &state.pose, state.loaded.clone());
        iterations += trial.iterations;
        let too_far = trial.start_penetration_m > MAX_STEP_PENETRATION_M || !trial.converged;
        if too_far && step > MIN_PRESSURE_STEP_PA {
            step /= 2.0;
            continue;
        }
        state = Continuation {
            pressure_pa: next,
            pose: trial.pose.clone(),
            loaded,
        };
        solution = Some(trial);
        step = (2.0 * step).min(MAX_PRESSURE_STEP_PA);
    }
    let mut solution = solution.unwrap_or_else(|| free(finger, target).0);
    solution.iterations = iterations;
    (solution, state)
}

/// A continuation step is halved when its first guess penetrates deeper
/// than this [m] (deep points may pick the wrong nearest edge).
const MAX_STEP_PENETRATION_M: f64 = 2e-4;
/// Smallest pressure step of the continuation [Pa].
const MIN_PRESSURE_STEP_PA: f64 = 5.0;

/// Largest pressure step of the continuation [Pa].
pub const MAX_PRESSURE_STEP_PA: f64 = 1500.0;

/// Whether the free finger at `pressure_pa` penetrates the object.
fn penetrates_free(finger: &FingerModel, pressure_pa: f64, obstacle: &Obstacle) -> bool {
    let pose = finger.pose(
        finger.free_bends(pressure_pa),
        finger.axial_strain(pressure_pa),
    );
    let features = node_features(finger, &pose, obstacle);
    find_candidates(finger, &pose, obstacle, &features)
        .iter()
        .any(|c| c.gap_m < 0.0)
}

/// The pressure between 0 and `pressure_pa` at which the free finger
/// first touches (0 if it already penetrates unpressurised).
fn touching_pressure(finger: &FingerModel, pressure_pa: f64, obstacle: &Obstacle) -> f64 {
    if penetrates_free(finger, 0.0, obstacle) {
        return 0.0;
    }
    let (mut free, mut touching) = (0.0, pressure_pa);
    for _ in 0..30 {
        let mid = 0.5 * (free + touching);
        if penetrates_free(finger, mid, obstacle) {
            touching = mid;
        } else {
            free = mid;
        }
    }
    free
}

/// One equilibrium at `pressure_pa`, starting from the forces `loaded`.
fn solve_at(
    finger: &FingerModel,
    pressure_pa: f64,
    obstacle: &Obstacle,
    reference: &FingerPose,
    mut loaded: Vec<Contact>,
) -> (ContactSolution, Vec<Contact>) {
    let features = node_features(finger, reference, obstacle);
    let free = finger.free_bends(pressure_pa);
    let strain = finger.axial_strain(pressure_pa);
    let mut pose = finger.pose(free.clone(), strain);
    if !loaded.is_empty() {
        let previous = find_candidates(finger, &pose, obstacle, &features);
        let warm: Vec<Contact> = loaded
            .iter()
            .filter_map(|l| {
                previous.iter().find(|c| c.kind == l.kind).map(|c| Contact {
                    force_n: l.force_n,
                    ..*c
                })
            })
            .collect();
        pose = finger.pose(loaded_bends(finger, &pose, &free, &warm), strain);
        loaded = warm;
    }
    let mut iterations = 0;
    let mut candidates = find_candidates(finger, &pose, obstacle, &features);
    let start_penetration_m = max_penetration(&candidates);
    while iterations < MAX_ITERATIONS && !converged(&candidates, &loaded) {
        iterations += 1;
        let mut active: Vec<Contact> = candidates
            .iter()
            .filter(|c| c.gap_m < ACTIVATION_GAP_M || carried_force(&loaded, c.kind) > 0.0)
            .map(|c| Contact {
                force_n: carried_force(&loaded, c.kind),
                ..*c
            })
            .collect();
        let coupling = gap_compliance(finger, &pose, &active);
        projected_gauss_seidel(&coupling, &mut active);
        loaded = active.into_iter().filter(|c| c.force_n > 0.0).collect();
        pose = finger.pose(loaded_bends(finger, &pose, &free, &loaded), strain);
        candidates = find_candidates(finger, &pose, obstacle, &features);
    }
    let converged = converged(&candidates, &loaded);
    let penetration_m = max_penetration(&candidates);
    let contacts = candidates
        .iter()
        .filter_map(|c| {
            let force_n = carried_force(&loaded, c.kind);
            (force_n > 0.0).then_some(Contact { force_n, ..*c })
        })
        .collect();
    let solution = ContactSolution {
        pose,
        contacts,
        penetration_m,
        iterations,
        converged,
        start_penetration_m,
    };
    (solution, loaded)
}

/// Deepest penetration among the candidates (0 when none).
fn max_penetration(candidates: &[Contact]) -> f64 {
    candidates.iter().map(|c| -c.gap_m).fold(0.0, f64::max)
}

/// No candidate penetrates and no loaded contact has come off.
fn converged(candidates: &[Contact], loaded: &[Contact]) -> bool {
    let no_penetration = candidates
        .iter()
        .all(|c| c.gap_m >= -PENETRATION_TOLERANCE_M);
    let loads_touch = candidates
        .iter()
        .all(|c| carried_force(loaded, c.kind) <= 0.0 || c.gap_m <= 1e3 * PENETRATION_TOLERANCE_M);
    no_penetration && loads_touch
}

fn carried_force(loaded: &[Contact], kind: ContactKind) -> f64 {
    loaded
        .iter()
        .find(|c| c.kind == kind)
        .map_or(0.0, |c| c.force_n)
}

/// The boundary feature each surface node is nearest to in `pose`.
fn node_features(finger: &FingerModel, pose: &FingerPose, obstacle: &Obstacle) -> Vec<Feature> {
    (0..=finger.elements())
        .map(|i| obstacle.nearest_feature(finger.surface_node(pose, i)))
        .collect()
}

/// Every possible contact in `pose`; node gaps are measured against the
/// features in `features` (one per node).
fn find_candidates(
    finger: &FingerModel,
    pose: &FingerPose,
    obstacle: &Obstacle,
    features: &[Feature],
) -> Vec<Contact> {
    let n = finger.elements();
    let surface: Vec<[f64; 2]> = (0..=n).map(|i| finger.surface_node(pose, i)).collect();
    let mut out: Vec<Contact> = (1..=n)
        .map(|node| {
            let (gap_m, normal) = obstacle.gap_to(surface[node], features[node]);
            Contact {
                kind: ContactKind::Node(node),
                element: node - 1,
                fraction: 1.0,
                point: surface[node],
                normal,
                gap_m,
                force_n: 0.0,
            }
        })
        .collect();
    out.extend(
        obstacle
            .corners()
            .iter()
            .enumerate()
            .filter_map(|(k, &corner)| corner_contact(&surface, k, corner)),
    );
    out
}

/// Contact of an object corner with the finger surface polyline, if the
/// corner lies over the finger (not beyond base or tip) and within the band.
fn corner_contact(surface: &[[f64; 2]], index: usize, corner: [f64; 2]) -> Option<Contact> {
    let last = surface.len() - 2;
    let (element, fraction, point) = (0..=last)
        .map(|e| {
            let (t, p) = project_on_segment(surface[e], surface[e + 1], corner);
            (e, t, p)
        })
        .min_by(|a, b| dist2(a.2, corner).total_cmp(&dist2(b.2, corner)))?;
    let off_base = element == 0 && fraction <= 0.0;
    let off_tip = element == last && fraction >= 1.0;
    if off_base || off_tip || dist2(point, corner).sqrt() > CORNER_BAND_M {
        return None;
    }
    let along = sub(surface[element + 1], surface[element]);
    let length = norm(along);
    if length <= 0.0 {
        return None;
    }
    // Bending-side normal of the segment (the tangent turned clockwise).
    let inward = [along[1] / length, -along[0] / length];
    let gap_m = dot(sub(corner, point), inward);
    Some(Contact {
        kind: ContactKind::Corner(index),
        element,
        fraction,
        point,
        normal: scale(inward, -1.0),
        gap_m,
        force_n: 0.0,
    })
}

/// Whether element `i` lies between the base and the contact (its midpoint
/// comes before the contact point).
fn upstream(contact: &Contact, i: usize) -> bool {
    i < contact.element || (i == contact.element && contact.fraction >= 0.5)
}

/// d gap_j / d force_k through the element compliances.
fn gap_compliance(finger: &FingerModel, pose: &FingerPose, active: &[Contact]) -> Vec<Vec<f64>> {
    let arms: Vec<Vec<f64>> = active
        .iter()
        .map(|c| {
            (0..finger.elements())
                .map(|i| {
                    if upstream(c, i) {
                        cross(sub(c.point, pose.midpoints[i]), c.normal)
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();
    arms.iter()
        .map(|row_j| {
            arms.iter()
                .map(|row_k| {
                    (0..finger.elements())
                        .map(|i| finger.compliance(i) * row_j[i] * row_k[i])
                        .sum()
                })
                .collect()
        })
        .collect()
}

/// Solves `g + C·(f − f₀) ≥ 0`, `f ≥ 0`, complementary, in place.
fn projected_gauss_seidel(coupling: &[Vec<f64>], active: &mut [Contact]) {
    let start: Vec<f64> = active.iter().map(|c| c.force_n).collect();
    for _ in 0..PGS_SWEEPS {
        let mut change: f64 = 0.0;
        for j in 0..active.len() {
            let diagonal = coupling[j][j];
            if diagonal <= 1e-12 {
                continue;
            }
            let gap: f64 = active[j].gap_m
                + (0..active.len())
                    .map(|k| coupling[j][k] * (active[k].force_n - start[k]))
                    .sum::<f64>();
            let next = (active[j].force_n - gap / diagonal).max(0.0);
            change = change.max((next - active[j].force_n).abs() * diagonal);
            active[j].force_n = next;
        }
        if change < 1e-12 {
            break;
        }
    }
}

/// Element bends under pressure plus the moments of the loaded contacts
/// (lever arms from `pose`).
fn loaded_bends(
    finger: &FingerModel,
    pose: &FingerPose,
    free: &[f64],
    loaded: &[Contact],
) -> Vec<f64> {
    free.iter()
        .enumerate()
        .map(|(i, &bend)| {
            let moment: f64 = loaded
                .iter()
                .filter(|c| upstream(c, i))
                .map(|c| cross(sub(c.point, pose.midpoints[i]), scale(c.normal, c.force_n)))
                .sum();
            // A counter-clockwise moment opens the finger (bends it toward −x).
            bend - finger.compliance(i) * moment
        })
        .collect()
}

/// Signed distance to a convex counter-clockwise polygon.
fn polygon_distance(vertices: &[[f64; 2]], p: [f64; 2]) -> (f64, [f64; 2]) {
    let n = vertices.len();
    let edges = (0..n).map(|i| (vertices[i], vertices[(i + 1) % n]));
    let mut deepest = (f64::NEG_INFINITY, [1.0, 0.0]);
    let mut nearest = (f64::INFINITY, [1.0, 0.0]);
    for (a, b) in edges {
        let along = sub(b, a);
        let length = norm(along);
        let outward = [along[1] / length, -along[0] / length];
        let side = dot(sub(p, a), outward);
        if side > deepest.0 {
            deepest = (side, outward);
        }
        let (_, q) = project_on_segment(a, b, p);
        let d = norm(sub(p, q));
        if d < nearest.0 {
            let normal = if d > 0.0 {
                scale(sub(p, q), 1.0 / d)
            } else {
                outward
            };
            nearest = (d, normal);
        }
    }
    if deepest.0 <= 0.0 {
        deepest
    } else {
        nearest
    }
}

/// The edge (or, outside past an edge's end, the vertex) nearest to `p`.
fn nearest_polygon_feature(vertices: &[[f64; 2]], p: [f64; 2]) -> Feature {
    let n = vertices.len();
    let mut best = (f64::INFINITY, Feature::Edge(0));
    for i in 0..n {
        let (a, b) = (vertices[i], vertices[(i + 1) % n]);
        let (t, q) = project_on_segment(a, b, p);
        let d = norm(sub(p, q));
        let feature = if t <= 0.0 {
            Feature::Vertex(i)
        } else if t >= 1.0 {
            Feature::Vertex((i + 1) % n)
        } else {
            Feature::Edge(i)
        };
        if d < best.0 {
            best = (d, feature);
        }
    }
    best.1
}

/// Closest point of segment `a`–`b` to `p`, with its fraction along it.
fn project_on_segment(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> (f64, [f64; 2]) {
    let ab = sub(b, a);
    let length2 = dot(ab, ab);
    let t = if length2 > 0.0 {
        (dot(sub(p, a), ab) / length2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (t, [a[0] + t * ab[0], a[1] + t * ab[1]])
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}
fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}
fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}
fn norm(a: [f64; 2]) -> f64 {
    dot(a, a).sqrt()
}
fn scale(a: [f64; 2], s: f64) -> [f64; 2] {
    [a[0] * s, a[1] * s]
}
fn dist2(a: [f64; 2], b: [f64; 2]) -> f64 {
    let d = sub(a, b);
    dot(d, d)
}
