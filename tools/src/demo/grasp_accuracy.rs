//! The demo's finger and grasp figures: where contact is (held-back
//! segments, the contact segment and position per finger) and the shape
//! class over grasps. Pure: matched estimate and truth in, figures out.

use std::collections::BTreeMap;

use softmesh_fusion::classify::majority;
use softmesh_schema::{ContactState, GraspState, ShapeClass};

use super::accuracy::{ErrorSeries, Proportion};

/// Finger contact and grasp scoring.
#[derive(Debug, Clone, Default)]
pub struct GraspAccuracy {
    /// Held-back flag per segment against the truth's (a contact on or
    /// beyond the segment), every segment of every finger sample.
    pub held_back: Proportion,
    /// Contact segment per finger sample against the truth's (the segment
    /// holding the most distal loaded contact), over the samples where the
    /// estimate or the truth has a contact (a free finger called free is
    /// not counted: it would flatter the figure).
    pub contact_location: Proportion,
    /// Contact position error along the finger [m], where both have one.
    pub contact_position: ErrorSeries,
    /// Timestamps at which the truth's grasps begin (an object comes into
    /// place), oldest first; grasp `i` runs from `starts[i]` to the next.
    starts: Vec<u64>,
    /// Whether the newest truth grasp state had an object in place.
    object_in_place: bool,
    /// Per grasp: its true class and the classes estimated during it.
    votes: BTreeMap<usize, (ShapeClass, Vec<ShapeClass>)>,
}

impl GraspAccuracy {
    /// Notes a truth grasp state (in time order): a new grasp begins when
    /// an object comes into place.
    pub fn add_truth_grasp(&mut self, truth: &GraspState) {
        let in_place = truth.shape.is_some();
        if in_place && !self.object_in_place {
            self.starts.push(truth.stamp.timestamp_ns);
        }
        self.object_in_place = in_place;
    }

    /// Scores a contact estimate against the truth nearest it in time.
    pub fn add_contact(&mut self, estimate: &ContactState, truth: &ContactState) {
        for (e, t) in estimate
            .segments_held_back
            .iter()
            .zip(&truth.segments_held_back)
        {
            self.held_back.add(e == t);
        }
        if estimate.contact_segment.is_some() || truth.contact_segment.is_some() {
            self.contact_location
                .add(estimate.contact_segment == truth.contact_segment);
        }
        if let (Some(e), Some(t)) = (estimate.contact_position_m, truth.contact_position_m) {
            self.contact_position.add(e - t, t);
        }
    }

    /// Notes the class of a grasp estimate whose matched truth `truth`
    /// holds an object in contact.
    pub fn add_grasp(&mut self, estimate: &GraspState, truth: &GraspState) {
        let (Some(e), Some(t)) = (&estimate.shape, &truth.shape) else {
            return;
        };
        if !truth.contact {
            return;
        }
        let Some(grasp) = self.grasp_at(truth.stamp.timestamp_ns) else {
            return;
        };
        self.votes
            .entry(grasp)
            .or_insert_with(|| (t.class, Vec::new()))
            .1
            .push(e.class);
    }

    /// The grasp under way at `t_ns`.
    fn grasp_at(&self, t_ns: u64) -> Option<usize> {
        self.starts.partition_point(|&s| s <= t_ns).checked_sub(1)
    }

    /// Grasps whose majority estimated class is their true class, out of
    /// the grasps that were classified at all: each grasp one trial.
    pub fn class_over_grasps(&self) -> Proportion {
        let mut p = Proportion::default();
        for (truth, estimates) in self.votes.values() {
            p.add(majority(estimates) == Some(*truth));
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use softmesh_schema::{Quality, ShapeEstimate, SourceId, Stamp};

    fn stamp(t: u64) -> Stamp {
        Stamp::new(SourceId::new("s").unwrap(), t, 0)
    }

    fn grasp(t: u64, class: Option<ShapeClass>, contact: bool) -> GraspState {
        GraspState {
            calibration: softmesh_schema::CalibrationId::NONE,
            stamp: stamp(t),
            inputs: vec![],
            quality: Quality::Ok,
            contact,
            fingers_in_contact: vec![contact; 2],
            size_m: class.map(|_| 0.05),
            shape: class.map(|class| ShapeEstimate {
                class,
                confidence: 1.0,
            }),
        }
    }

    fn contact(held: [bool; 3], segment: Option<u8>, position: Option<f64>) -> ContactState {
        ContactState {
            calibration: softmesh_schema::CalibrationId::NONE,
            stamp: stamp(0),
            inputs: vec![],
            quality: Quality::Ok,
            segments_held_back: held.to_vec(),
            delta_curvature_per_m: vec![0.0; 3],
            contact_segment: segment,
            contact_position_m: position,
        }
    }

    #[test]
    fn the_class_is_scored_once_per_grasp_by_the_majority_of_its_estimates() {
        use ShapeClass::*;
        let mut acc = GraspAccuracy::default();
        // Grasp 0 (a circle): three estimates, two right.
        acc.add_truth_grasp(&grasp(10, Some(Circle), false));
        for (t, class) in [(11, Circle), (12, Square), (13, Circle)] {
            acc.add_grasp(&grasp(t, Some(class), true), &grasp(t, Some(Circle), true));
        }
        // Between grasps, then grasp 1 (a square): called a triangle.
        acc.add_truth_grasp(&grasp(20, None, false));
        acc.add_truth_grasp(&grasp(30, Some(Square), false));
        for t in [31, 32] {
            acc.add_grasp(
                &grasp(t, Some(Triangle), true),
                &grasp(t, Some(Square), true),
            );
        }
        // Estimates whose truth is not in contact are not votes.
        acc.add_grasp(
            &grasp(33, Some(Square), true),
            &grasp(33, Some(Square), false),
        );
        let p = acc.class_over_grasps();
        assert_eq!((p.successes, p.trials), (1, 2));
    }

    #[test]
    fn contact_location_counts_samples_where_either_side_has_a_contact() {
        let mut acc = GraspAccuracy::default();
        // Both free: held-back flags scored, location not.
        acc.add_contact(
            &contact([false; 3], None, None),
            &contact([false; 3], None, None),
        );
        // Right segment, 2 mm off.
        acc.add_contact(
            &contact([true; 3], Some(2), Some(0.098)),
            &contact([true; 3], Some(2), Some(0.1)),
        );
        // A contact missed: wrong, and its held-back flags are too.
        acc.add_contact(
            &contact([false; 3], None, None),
            &contact([true, true, false], Some(1), Some(0.06)),
        );
        assert_eq!(
            (acc.contact_location.successes, acc.contact_location.trials),
            (1, 2)
        );
        assert_eq!((acc.held_back.successes, acc.held_back.trials), (7, 9));
        assert_eq!(acc.contact_position.count, 1);
        assert!((acc.contact_position.mean().unwrap() + 0.002).abs() < 1e-12);
    }
}
