//! `softmesh plot fingers` for a two-finger gripper: one picture in the
//! palm frame, both fingers and the object they hold.
//!
//! Fingers `<gripper>.<a>` and `<gripper>.<b>` (in name order) are placed
//! as the simulator places them: finger a's base at x = −spacing/2, finger
//! b mirrored at +spacing/2, both heading +y (a gripper's inclination is not
//! in the fused data and is left out). The object is a circle of the fused
//! grasp's size between the fingers at the height of their contact points,
//! the truth's dashed.

use plotters::prelude::*;
use softmesh_schema::{AnyMessage, ContactState, FingerShape, FusedKind, GraspState};

use super::canvas::{self, colour, dashed, legend_dashes, legend_line, Area, Bounds, TRUTH};
use super::recording::{nearest, Recording};
use crate::ToolError;

const MM_PER_M: f64 = 1e3;
/// Points of a drawn circle.
const CIRCLE_POINTS: usize = 72;

/// What one finger of the picture shows.
pub struct GripperFinger<'a> {
    pub device: &'a str,
    pub fused: Option<&'a FingerShape>,
    pub truth: Option<&'a FingerShape>,
    pub contact: Option<&'a ContactState>,
}

/// A gripper at one instant.
pub struct GripperPicture<'a> {
    pub gripper: &'a str,
    /// Distance between the finger bases [m].
    pub spacing_m: f64,
    /// Finger a, then finger b.
    pub fingers: [GripperFinger<'a>; 2],
    pub grasp: Option<&'a GraspState>,
    pub truth_grasp: Option<&'a GraspState>,
}

impl<'a> GripperPicture<'a> {
    /// The picture of `gripper`'s two finger devices (`<gripper>.<finger>`,
    /// in name order) nearest `t_ns`.
    pub fn at(
        recording: &'a Recording,
        gripper: &'a str,
        finger_devices: [&'a str; 2],
        spacing_m: f64,
        t_ns: u64,
    ) -> Self {
        let shapes = recording.by_device(FusedKind::Shape);
        let contacts = recording.by_device(FusedKind::Contact);
        let grasps = recording.by_device(FusedKind::Grasp);
        let finger = |device: &'a str| GripperFinger {
            device,
            fused: shapes
                .get(device)
                .and_then(|s| nearest(&s.fused, t_ns))
                .and_then(|e| as_shape(&e.message)),
            truth: shapes
                .get(device)
                .and_then(|s| nearest(&s.truth, t_ns))
                .and_then(|e| as_shape(&e.message)),
            contact: contacts
                .get(device)
                .and_then(|s| nearest(&s.fused, t_ns))
                .and_then(|e| match &e.message {
                    AnyMessage::ContactState(c) => Some(c),
                    _ => None,
                }),
        };
        let grasp = |entry: Option<&'a super::recording::Entry>| match entry.map(|e| &e.message) {
            Some(AnyMessage::GraspState(g)) => Some(g),
            _ => None,
        };
        let streams = grasps.get(gripper);
        Self {
            gripper,
            spacing_m,
            fingers: [finger(finger_devices[0]), finger(finger_devices[1])],
            grasp: grasp(streams.and_then(|s| nearest(&s.fused, t_ns))),
            truth_grasp: grasp(streams.and_then(|s| nearest(&s.truth, t_ns))),
        }
    }

    /// Finger `index`'s point `p` (its own frame, m) in the palm frame, mm.
    pub fn to_palm(&self, index: usize, p: [f64; 2]) -> (f64, f64) {
        let half = self.spacing_m / 2.0;
        let x = if index == 0 { p[0] - half } else { half - p[0] };
        (x * MM_PER_M, p[1] * MM_PER_M)
    }

    fn palm_line(&self, index: usize, shape: &FingerShape) -> Vec<(f64, f64)> {
        shape
            .centreline_m
            .iter()
            .map(|&p| self.to_palm(index, p))
            .collect()
    }

    /// Where finger `index` touches, in the palm frame (mm): the fused
    /// centreline point at the contact's arc length from the base.
    pub fn contact_point(&self, index: usize) -> Option<(f64, f64)> {
        let finger = &self.fingers[index];
        let (shape, position) = (finger.fused?, finger.contact?.contact_position_m?);
        let mut travelled = 0.0;
        for pair in shape.centreline_m.windows(2) {
            let step = (pair[1][0] - pair[0][0]).hypot(pair[1][1] - pair[0][1]);
            if travelled + step >= position {
                return Some(self.to_palm(index, pair[1]));
            }
            travelled += step;
        }
        shape.centreline_m.last().map(|&p| self.to_palm(index, p))
    }

    /// The object's outline (mm) for a grasp with a size: a circle of that
    /// diameter centred between the fingers at their contact height (the
    /// palm's middle at the mean contact height of the fingers that touch).
    pub fn object(&self, grasp: &GraspState) -> Option<Vec<(f64, f64)>> {
        let size = grasp.size_m.filter(|s| *s > 0.0)? * MM_PER_M;
        let heights: Vec<f64> = (0..2)
            .filter_map(|i| self.contact_point(i))
            .map(|p| p.1)
            .collect();
        let height = if heights.is_empty() {
            size / 2.0
        } else {
            heights.iter().sum::<f64>() / heights.len() as f64
        };
        Some(
            (0..=CIRCLE_POINTS)
                .map(|i| {
                    let angle = std::f64::consts::TAU * i as f64 / CIRCLE_POINTS as f64;
                    (size / 2.0 * angle.cos(), height + size / 2.0 * angle.sin())
                })
                .collect(),
        )
    }

    fn caption(&self, recording: &Recording, t_ns: u64) -> String {
        let state = match self.grasp {
            Some(g) => {
                let class = g.shape.map_or_else(
                    || "no class".to_owned(),
                    |s| format!("{:?} ({:.0} %)", s.class, s.confidence * 100.0).to_lowercase(),
                );
                let size = g.size_m.map_or_else(
                    || "size unknown".to_owned(),
                    |s| format!("{:.1} mm", s * MM_PER_M),
                );
                let held = if g.contact { "grasped" } else { "open" };
                format!("{held}: {class}, {size}")
            }
            None => "no grasp estimate".to_owned(),
        };
        format!(
            "{} at {:.3} s, {state}",
            self.gripper,
            recording.seconds(t_ns)
        )
    }

    fn bounds(&self, area: &Area<'_>) -> Bounds {
        let mut points: Vec<(f64, f64)> = Vec::new();
        for (i, finger) in self.fingers.iter().enumerate() {
            for shape in [finger.fused, finger.truth].into_iter().flatten() {
                points.extend(self.palm_line(i, shape));
                points.push(self.to_palm(i, [0.0, 0.0]));
            }
        }
        for grasp in [self.grasp, self.truth_grasp].into_iter().flatten() {
            points.extend(self.object(grasp).unwrap_or_default());
        }
        Bounds::around(points)
            .unwrap_or(Bounds {
                x: (0.0, 0.0),
                y: (0.0, 0.0),
            })
            .padded(0.08, 20.0)
            .equal_aspect(area)
    }

    /// Draws the picture on `area`.
    pub fn draw(&self, area: &Area<'_>, recording: &Recording, t_ns: u64) -> Result<(), ToolError> {
        let mut chart = canvas::chart(
            area,
            &self.caption(recording, t_ns),
            self.bounds(area),
            ("x [mm] (palm)", "y [mm]"),
        )?;
        let mut truth_labelled = false;
        for (i, finger) in self.fingers.iter().enumerate() {
            if let Some(truth) = finger.truth {
                let series = chart
                    .draw_series(dashed(self.palm_line(i, truth), TRUTH.stroke_width(2)))
                    .map_err(canvas::drawing)?;
                if !truth_labelled {
                    series.label("truth").legend(legend_dashes(TRUTH, 2));
                    truth_labelled = true;
                }
            }
            if let Some(shape) = finger.fused {
                let name = finger
                    .device
                    .rsplit_once('.')
                    .map_or(finger.device, |(_, f)| f);
                chart
                    .draw_series(LineSeries::new(
                        self.palm_line(i, shape),
                        colour(i).stroke_width(3),
                    ))
                    .map_err(canvas::drawing)?
                    .label(name.to_owned())
                    .legend(legend_line(colour(i), 3));
                let tip = self.to_palm(i, shape.tip_m);
                chart
                    .draw_series([Cross::new(tip, 6, BLACK.stroke_width(2))])
                    .map_err(canvas::drawing)?;
            }
        }
        let touching: Vec<(f64, f64)> = (0..2).filter_map(|i| self.contact_point(i)).collect();
        canvas::draw_contact_rings(&mut chart, touching, 6)?;
        if let Some(outline) = self.truth_grasp.and_then(|g| self.object(g)) {
            chart
                .draw_series(dashed(outline, TRUTH.mix(0.6).stroke_width(1)))
                .map_err(canvas::drawing)?
                .label("object (truth)")
                .legend(legend_dashes(TRUTH, 1));
        }
        if let Some(outline) = self.grasp.and_then(|g| self.object(g)) {
            let fill = colour(2);
            chart
                .draw_series([Polygon::new(outline.clone(), fill.mix(0.25).filled())])
                .map_err(canvas::drawing)?;
            chart
                .draw_series(LineSeries::new(outline, fill.stroke_width(2)))
                .map_err(canvas::drawing)?
                .label("object (estimate)")
                .legend(legend_line(fill, 2));
        }
        canvas::legend(&mut chart)
    }
}

/// The finger shape `message` holds, if it is one.
pub fn as_shape(message: &AnyMessage) -> Option<&FingerShape> {
    match message {
        AnyMessage::FingerShape(shape) => Some(shape),
        _ => None,
    }
}

/// The gripper and its two finger devices when `devices` (sorted) are
/// exactly two fingers `<gripper>.<finger>` of one gripper.
pub fn two_fingers_of_one_gripper<'a>(devices: &[&'a str]) -> Option<(&'a str, [&'a str; 2])> {
    let [a, b] = devices else {
        return None;
    };
    let (ga, _) = a.rsplit_once('.')?;
    let (gb, _) = b.rsplit_once('.')?;
    (ga == gb).then_some((ga, [*a, *b]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn finger(centreline_m: Vec<[f64; 2]>, contact_position_m: f64) -> (FingerShape, ContactState) {
        use softmesh_schema::{Quality, SegmentState, SourceId, Stamp};
        let stamp = Stamp::new(SourceId::new("f").unwrap(), 1, 1);
        let segment = SegmentState {
            pressure_curvature_per_m: 0.0,
            resistance_curvature_per_m: 0.0,
            delta_curvature_per_m: 0.0,
            held_back: false,
        };
        let tip_m = *centreline_m.last().unwrap();
        let shape = FingerShape {
            calibration: softmesh_schema::CalibrationId::NONE,
            stamp: stamp.clone(),
            inputs: vec![],
            quality: Quality::Ok,
            segments: vec![segment; 2],
            centreline_m,
            tip_m,
        };
        let contact = ContactState {
            calibration: softmesh_schema::CalibrationId::NONE,
            stamp,
            inputs: vec![],
            quality: Quality::Ok,
            segments_held_back: vec![true, false],
            delta_curvature_per_m: vec![1.0, 0.0],
            contact_segment: Some(1),
            contact_position_m: Some(contact_position_m),
        };
        (shape, contact)
    }

    #[test]
    fn fingers_face_each_other_and_the_object_sits_between_them_at_contact_height() {
        // Straight fingers along +y, touching 30 mm up.
        let line: Vec<[f64; 2]> = (0..=5).map(|i| [0.0, 0.01 * i as f64]).collect();
        let (shape, contact) = finger(line, 0.03);
        let grasp = GraspState {
            calibration: softmesh_schema::CalibrationId::NONE,
            stamp: shape.stamp.clone(),
            inputs: vec![],
            quality: softmesh_schema::Quality::Ok,
            contact: true,
            fingers_in_contact: vec![true, true],
            size_m: Some(0.02),
            shape: None,
        };
        let side = |device| GripperFinger {
            device,
            fused: Some(&shape),
            truth: None,
            contact: Some(&contact),
        };
        let picture = GripperPicture {
            gripper: "g",
            spacing_m: 0.08,
            fingers: [side("g.a"), side("g.b")],
            grasp: Some(&grasp),
            truth_grasp: None,
        };
        // Bending toward +x in its own frame is toward the middle for both.
        assert_eq!(picture.to_palm(0, [0.001, 0.0]), (-39.0, 0.0));
        assert_eq!(picture.to_palm(1, [0.001, 0.0]), (39.0, 0.0));
        assert_eq!(picture.contact_point(0), Some((-40.0, 30.0)));
        let outline = picture.object(&grasp).unwrap();
        let (xs, ys): (Vec<f64>, Vec<f64>) = outline.iter().copied().unzip();
        let span = |v: &[f64]| {
            v.iter().copied().fold(f64::MIN, f64::max) - v.iter().copied().fold(f64::MAX, f64::min)
        };
        assert!((span(&xs) - 20.0).abs() < 1e-9 && (span(&ys) - 20.0).abs() < 1e-9);
        let centre_y = ys.iter().copied().fold(f64::MIN, f64::max) - 10.0;
        assert!((centre_y - 30.0).abs() < 1e-9, "{centre_y}");
    }

    #[test]
    fn two_fingers_of_one_gripper_make_one_picture_and_others_do_not() {
        assert_eq!(
            two_fingers_of_one_gripper(&["gripper.finger_a", "gripper.finger_b"]),
            Some(("gripper", ["gripper.finger_a", "gripper.finger_b"]))
        );
        assert_eq!(two_fingers_of_one_gripper(&["left.a", "right.b"]), None);
        assert_eq!(
            two_fingers_of_one_gripper(&["finger-left", "finger-right"]),
            None
        );
        assert_eq!(two_fingers_of_one_gripper(&["g.a"]), None);
    }
}
