//! `softmesh plot fingers`: a gripper's two fingers as one picture with
//! their object ([`super::gripper`]); other fingers each in their own frame
//! (base at the origin heading +y, bending toward +x), one colour per
//! segment, contact segments marked, the truth centreline dashed.

use plotters::prelude::*;
use softmesh_schema::{FingerShape, FusedKind};

use super::canvas::{
    self, colour, dashed, legend_dashes, legend_line, render_png, Area, Bounds, TRUTH,
};
use super::gripper::{as_shape, two_fingers_of_one_gripper, GripperPicture};
use super::recording::{file_error, nearest, Recording};
use super::FingersArgs;
use crate::ToolError;

/// Pixels per finger panel.
const PANEL_PX: (u32, u32) = (520, 640);
/// Pixels of a gripper's picture.
const GRIPPER_PX: (u32, u32) = (900, 700);
const MM_PER_M: f64 = 1e3;

/// What one finger's panel shows.
struct FingerPanel<'a> {
    device: &'a str,
    /// The fused shape nearest the instant and its stamp.
    fused: Option<(&'a FingerShape, u64)>,
    /// The truth shape nearest the instant.
    truth: Option<&'a FingerShape>,
}

/// Draws the picture and says what it drew.
pub fn run(fingers: &FingersArgs) -> Result<String, ToolError> {
    let args = &fingers.snapshot;
    if !(fingers.finger_spacing.is_finite() && fingers.finger_spacing > 0.0) {
        return Err(ToolError::Usage(format!(
            "--finger-spacing must be a positive length in metres, not {}",
            fingers.finger_spacing
        )));
    }
    let recording = Recording::load(&args.recording)?;
    let t_ns = recording.instant(args.at)?;
    let panels = finger_panels(&recording, t_ns);
    if panels.is_empty() {
        return Err(file_error(
            &args.recording,
            "no finger shapes recorded (FingerShape on softmesh/<site>/fused/<device>/shape \
             or truth/<device>/shape)",
        ));
    }
    let devices: Vec<&str> = panels.iter().map(|p| p.device).collect();
    if let Some((gripper, pair)) = two_fingers_of_one_gripper(&devices) {
        let picture = GripperPicture::at(&recording, gripper, pair, fingers.finger_spacing, t_ns);
        render_png(&args.output, GRIPPER_PX, |root| {
            picture.draw(root, &recording, t_ns)
        })?;
        let object = if picture.grasp.and_then(|g| picture.object(g)).is_some() {
            " with the object"
        } else {
            ""
        };
        return Ok(format!(
            "drew {gripper}'s two fingers{object} at {:.3} s into {}",
            recording.seconds(t_ns),
            args.output.display()
        ));
    }
    let count = panels.len() as u32;
    let size = (PANEL_PX.0 * count, PANEL_PX.1);
    render_png(&args.output, size, |root| {
        for (area, panel) in root.split_evenly((1, panels.len())).iter().zip(&panels) {
            draw_finger(area, panel, &recording)?;
        }
        Ok(())
    })?;
    Ok(format!(
        "drew {count} finger(s) at {:.3} s into {}",
        recording.seconds(t_ns),
        args.output.display()
    ))
}

/// One panel per device with a fused or truth shape, by device name.
fn finger_panels(recording: &Recording, t_ns: u64) -> Vec<FingerPanel<'_>> {
    recording
        .by_device(FusedKind::Shape)
        .into_iter()
        .map(|(device, streams)| FingerPanel {
            device,
            fused: nearest(&streams.fused, t_ns)
                .and_then(|e| as_shape(&e.message).map(|s| (s, e.t_ns))),
            truth: nearest(&streams.truth, t_ns).and_then(|e| as_shape(&e.message)),
        })
        .collect()
}

fn mm(points: &[[f64; 2]]) -> Vec<(f64, f64)> {
    points
        .iter()
        .map(|p| (p[0] * MM_PER_M, p[1] * MM_PER_M))
        .collect()
}

/// The centreline cut into its segments (the message samples the same
/// number of points along each), or whole when it cannot be cut evenly.
fn segment_pieces(shape: &FingerShape) -> Vec<Vec<(f64, f64)>> {
    let points = mm(&shape.centreline_m);
    let n = shape.segments.len();
    if points.len() < 2 || !(points.len() - 1).is_multiple_of(n) {
        return vec![points];
    }
    let per = (points.len() - 1) / n;
    (0..n)
        .map(|k| points[k * per..=(k + 1) * per].to_vec())
        .collect()
}

/// "held back: segments 1, 2", or "no contact".
fn contact_text(shape: &FingerShape) -> String {
    let touching: Vec<String> = (1..)
        .zip(&shape.segments)
        .filter(|(_, s)| s.held_back)
        .map(|(i, _)| i.to_string())
        .collect();
    if touching.is_empty() {
        "no contact".into()
    } else {
        format!("held back: segment {}", touching.join(", "))
    }
}

fn caption(panel: &FingerPanel<'_>, recording: &Recording) -> String {
    match panel.fused {
        Some((shape, t_ns)) => format!(
            "{} at {:.3} s, {:?}, {}",
            panel.device,
            recording.seconds(t_ns),
            shape.quality,
            contact_text(shape)
        ),
        None => format!("{} (truth only)", panel.device),
    }
}

fn panel_bounds(panel: &FingerPanel<'_>, area: &Area<'_>) -> Bounds {
    let fused = panel
        .fused
        .map(|(s, _)| mm(&s.centreline_m))
        .unwrap_or_default();
    let truth = panel.truth.map(|s| mm(&s.centreline_m)).unwrap_or_default();
    let tips = [
        panel.fused.map(|(s, _)| s.tip_m),
        panel.truth.map(|s| s.tip_m),
    ];
    let points = fused
        .into_iter()
        .chain(truth)
        .chain(mm(&tips.into_iter().flatten().collect::<Vec<_>>()))
        .chain([(0.0, 0.0)]);
    Bounds::around(points)
        .unwrap_or(Bounds {
            x: (0.0, 0.0),
            y: (0.0, 0.0),
        })
        .padded(0.08, 20.0)
        .equal_aspect(area)
}

fn draw_finger(
    area: &Area<'_>,
    panel: &FingerPanel<'_>,
    recording: &Recording,
) -> Result<(), ToolError> {
    let bounds = panel_bounds(panel, area);
    let mut chart = canvas::chart(
        area,
        &caption(panel, recording),
        bounds,
        ("x [mm]", "y [mm]"),
    )?;
    if let Some(truth) = panel.truth {
        chart
            .draw_series(dashed(mm(&truth.centreline_m), TRUTH.stroke_width(2)))
            .map_err(canvas::drawing)?
            .label("truth")
            .legend(legend_dashes(TRUTH, 2));
    }
    if let Some((shape, _)) = panel.fused {
        draw_estimate(&mut chart, shape)?;
    }
    canvas::legend(&mut chart)
}

/// The fused centreline segment by segment, contact segments ringed in red,
/// and the fingertip.
fn draw_estimate(chart: &mut canvas::Chart<'_, '_>, shape: &FingerShape) -> Result<(), ToolError> {
    let pieces = segment_pieces(shape);
    let whole = pieces.len() != shape.segments.len();
    for (k, piece) in pieces.iter().enumerate() {
        let label = if whole {
            "centreline".to_owned()
        } else {
            format!("segment {}", k + 1)
        };
        chart
            .draw_series(LineSeries::new(piece.clone(), colour(k).stroke_width(3)))
            .map_err(canvas::drawing)?
            .label(label)
            .legend(legend_line(colour(k), 3));
    }
    let touching: Vec<(f64, f64)> = pieces
        .iter()
        .zip(&shape.segments)
        .filter(|_| !whole)
        .filter(|(_, s)| s.held_back)
        .flat_map(|(piece, _)| piece.iter().copied())
        .collect();
    canvas::draw_contact_rings(chart, touching, 5)?;
    let tip = (shape.tip_m[0] * MM_PER_M, shape.tip_m[1] * MM_PER_M);
    chart
        .draw_series([Cross::new(tip, 7, BLACK.stroke_width(2))])
        .map_err(canvas::drawing)?
        .label("tip")
        .legend(|(x, y)| Cross::new((x + 10, y), 5, BLACK.stroke_width(2)));
    Ok(())
}
