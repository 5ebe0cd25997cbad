//! `softmesh plot chain`: side views x–z and y–z of the manipulator.
//!
//! From the chain pose (`fused/<arm>/chain`) when one is recorded: a line
//! from the chain base through each joint's top plate to the tip. Otherwise
//! from the joint poses (`fused/<joint>/pose`): each joint's backbone arc in
//! its own base frame up to its top plate. The truth is dashed.

use plotters::prelude::*;
use softmesh_fusion::model::joint::{plate_position, JointConfiguration};
use softmesh_schema::{AnyMessage, ChainPose, FusedKind, JointPose};

use super::canvas::{
    self, colour, dashed, legend_dashes, legend_line, render_png, Area, Bounds, TRUTH,
};
use super::recording::{file_error, nearest, DeviceStreams, Recording};
use super::SnapshotArgs;
use crate::ToolError;

const PANEL_PX: (u32, u32) = (560, 640);
const MM_PER_M: f64 = 1e3;
/// Points along each drawn backbone arc.
const ARC_POINTS: usize = 24;

/// One line of the picture, in the base frame [m].
struct Skeleton {
    label: String,
    truth: bool,
    colour: RGBColor,
    /// The line, base first.
    points: Vec<[f64; 3]>,
    /// Plate (and tip) markers.
    plates: Vec<[f64; 3]>,
    /// The name written beside each marker of `plates`.
    plate_names: Vec<String>,
}

/// Draws the picture and says what it drew.
pub fn run(args: &SnapshotArgs) -> Result<String, ToolError> {
    let recording = Recording::load(&args.recording)?;
    let t_ns = recording.instant(args.at)?;
    let chains = recording.by_device(FusedKind::Chain);
    let (skeletons, what) = if chains.is_empty() {
        (
            joint_skeletons(&recording.by_device(FusedKind::Pose), t_ns),
            "joint poses",
        )
    } else {
        (chain_skeletons(&chains, t_ns), "chain pose")
    };
    if skeletons.is_empty() {
        return Err(file_error(
            &args.recording,
            "no chain or joint poses recorded (ChainPose on softmesh/<site>/fused/<arm>/chain \
             or JointPose on fused/<joint>/pose, or their truth)",
        ));
    }
    let caption = format!("{what} at {:.3} s", recording.seconds(t_ns));
    render_png(&args.output, (2 * PANEL_PX.0, PANEL_PX.1), |root| {
        let panels = root.split_evenly((1, 2));
        draw_view(&panels[0], &skeletons, 0, &format!("x–z, {caption}"))?;
        draw_view(&panels[1], &skeletons, 1, &format!("y–z, {caption}"))
    })?;
    Ok(format!(
        "drew {} line(s) from the {what} at {:.3} s into {}",
        skeletons.len(),
        recording.seconds(t_ns),
        args.output.display()
    ))
}

fn as_chain(message: &AnyMessage) -> Option<&ChainPose> {
    match message {
        AnyMessage::ChainPose(chain) => Some(chain),
        _ => None,
    }
}

fn as_joint(message: &AnyMessage) -> Option<&JointPose> {
    match message {
        AnyMessage::JointPose(pose) => Some(pose),
        _ => None,
    }
}

/// The nearest fused and truth message of each device, drawn by `skeleton`.
fn skeletons_of<'a, M: 'a>(
    devices: &std::collections::BTreeMap<&'a str, DeviceStreams<'a>>,
    t_ns: u64,
    pick: impl Fn(&'a AnyMessage) -> Option<&'a M>,
    skeleton: impl Fn(&M, String, bool, RGBColor) -> Skeleton,
) -> Vec<Skeleton> {
    let mut out = Vec::new();
    for (i, (device, streams)) in devices.iter().enumerate() {
        if let Some(m) = nearest(&streams.fused, t_ns).and_then(|e| pick(&e.message)) {
            out.push(skeleton(m, (*device).to_owned(), false, colour(i)));
        }
        if let Some(m) = nearest(&streams.truth, t_ns).and_then(|e| pick(&e.message)) {
            out.push(skeleton(m, format!("{device} truth"), true, TRUTH));
        }
    }
    out
}

fn chain_skeletons(
    devices: &std::collections::BTreeMap<&str, DeviceStreams<'_>>,
    t_ns: u64,
) -> Vec<Skeleton> {
    skeletons_of(devices, t_ns, as_chain, |chain, label, truth, colour| {
        let plates: Vec<[f64; 3]> = chain
            .joints
            .iter()
            .map(|j| j.position_m)
            .chain([chain.tip.position_m])
            .collect();
        let plate_names = chain_marker_names(chain.joints.len());
        Skeleton {
            label,
            truth,
            colour,
            points: std::iter::once([0.0; 3])
                .chain(plates.iter().copied())
                .collect(),
            plates,
            plate_names,
        }
    })
}

/// The names of a chain's markers: each joint's top plate, base to tip,
/// then the tool frame.
fn chain_marker_names(joints: usize) -> Vec<String> {
    (1..=joints)
        .map(|i| format!("plate {i}"))
        .chain(["tip".to_owned()])
        .collect()
}

fn joint_skeletons(
    devices: &std::collections::BTreeMap<&str, DeviceStreams<'_>>,
    t_ns: u64,
) -> Vec<Skeleton> {
    skeletons_of(devices, t_ns, as_joint, |pose, label, truth, colour| {
        Skeleton {
            truth,
            colour,
            points: backbone(pose),
            plates: vec![pose.position_m],
            plate_names: vec![format!("{label} plate")],
            label,
        }
    })
}

/// Points along a joint's constant-curvature backbone, base to top plate.
fn backbone(pose: &JointPose) -> Vec<[f64; 3]> {
    (0..=ARC_POINTS)
        .map(|k| {
            let s = k as f64 / ARC_POINTS as f64;
            let partial = JointConfiguration {
                length_m: s * pose.length_m,
                curvature_per_m: pose.curvature_per_m,
                bend_rad: s * pose.bend_rad,
                direction_rad: pose.direction_rad,
            };
            plate_position(&partial).into()
        })
        .collect()
}

/// (horizontal, z) in mm of `p` seen along the other horizontal axis.
fn project(p: &[f64; 3], horizontal: usize) -> (f64, f64) {
    (p[horizontal] * MM_PER_M, p[2] * MM_PER_M)
}

fn draw_view(
    area: &Area<'_>,
    skeletons: &[Skeleton],
    horizontal: usize,
    caption: &str,
) -> Result<(), ToolError> {
    let points = skeletons
        .iter()
        .flat_map(|s| s.points.iter().chain(&s.plates))
        .map(|p| project(p, horizontal));
    let bounds = Bounds::around(points)
        .unwrap_or(Bounds {
            x: (0.0, 0.0),
            y: (0.0, 0.0),
        })
        .padded(0.08, 20.0)
        .equal_aspect(area);
    let axis = if horizontal == 0 { "x [mm]" } else { "y [mm]" };
    let mut chart = canvas::chart(area, caption, bounds, (axis, "z [mm]"))?;
    for skeleton in skeletons {
        draw_skeleton(&mut chart, skeleton, horizontal)?;
    }
    canvas::legend(&mut chart)
}

fn draw_skeleton(
    chart: &mut canvas::Chart<'_, '_>,
    skeleton: &Skeleton,
    horizontal: usize,
) -> Result<(), ToolError> {
    let line: Vec<(f64, f64)> = skeleton
        .points
        .iter()
        .map(|p| project(p, horizontal))
        .collect();
    let style = skeleton.colour.stroke_width(2);
    let drawn = if skeleton.truth {
        chart.draw_series(dashed(line, style))
    } else {
        chart.draw_series(LineSeries::new(line, skeleton.colour.stroke_width(3)))
    };
    let series = drawn
        .map_err(canvas::drawing)?
        .label(skeleton.label.clone());
    // The legend sample is dashed where the line is.
    if skeleton.truth {
        series.legend(legend_dashes(skeleton.colour, 2));
    } else {
        series.legend(legend_line(skeleton.colour, 3));
    }
    let marker = |p: &[f64; 3]| {
        let size = if skeleton.truth { 6 } else { 4 };
        Circle::new(
            project(p, horizontal),
            size,
            skeleton.colour.stroke_width(2),
        )
    };
    chart
        .draw_series(skeleton.plates.iter().map(marker))
        .map_err(canvas::drawing)?;
    // The estimate's markers are named (the truth's sit beside them).
    if !skeleton.truth {
        let name_at = |(p, name): (&[f64; 3], &String)| {
            EmptyElement::at(project(p, horizontal))
                + Text::new(
                    name.clone(),
                    (8, -16),
                    (canvas::FONT, 13).into_font().color(&skeleton.colour),
                )
        };
        chart
            .draw_series(
                skeleton
                    .plates
                    .iter()
                    .zip(&skeleton.plate_names)
                    .map(name_at),
            )
            .map_err(canvas::drawing)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::chain_marker_names;

    #[test]
    fn a_chain_s_markers_are_named_plate_by_plate_then_tip() {
        assert_eq!(chain_marker_names(2), ["plate 1", "plate 2", "tip"]);
        assert_eq!(chain_marker_names(0), ["tip"]);
    }
}
