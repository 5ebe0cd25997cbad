//! `softmesh plot series`: one field of a stream over time, with the same
//! field of the truth stream of the same device and kind (a fused key
//! `softmesh/<site>/fused/<device>/<kind>` is compared with
//! `softmesh/<site>/truth/<device>/<kind>`). The y axis carries the
//! field's unit from its name (`_m` drawn in mm, `_n` N, `_nm` N·m, ...);
//! entries where a nullable field is null are skipped and counted.

use plotters::prelude::*;
use softmesh_schema::{keys, KeyExpr, ParsedKey};

use super::canvas::{self, colour, dashed, legend_dashes, legend_line, render_png, Bounds, TRUTH};
use super::recording::{field_value, file_error, parse_field_path, Entry, FieldStep, Recording};
use super::SeriesArgs;
use crate::ToolError;

const SIZE_PX: (u32, u32) = (1000, 560);
/// Streams with at most this many points also get a marker per point.
const MARKED_POINTS: usize = 200;

/// (seconds from the recording's first stamp, value).
type Points = Vec<(f64, f64)>;

/// Draws the picture and says what it drew.
pub fn run(args: &SeriesArgs) -> Result<String, ToolError> {
    let key = KeyExpr::parse(&args.key)
        .map_err(|e| ToolError::Usage(format!("bad --key {:?}: {e}", args.key)))?;
    let path = parse_field_path(&args.field)?;
    let unit = FieldUnit::of(&path);
    let recording = Recording::load(&args.recording)?;
    let entries = recording.on_topic(&args.key);
    if entries.is_empty() {
        return Err(file_error(
            &args.recording,
            format!("nothing recorded on {}", args.key),
        ));
    }
    let estimate = field_series(&recording, &entries, &path, args, unit)?;
    if estimate.points.is_empty() {
        return Err(file_error(
            &args.recording,
            format!(
                "{} is null in all {} messages on {}",
                args.field, estimate.nulls, args.key
            ),
        ));
    }
    let truth = match truth_topic(&key) {
        Some(topic) => field_series(&recording, &recording.on_topic(&topic), &path, args, unit)?,
        None => Series::default(),
    };
    let y_label = unit.axis_label(&args.field);
    render_png(&args.output, SIZE_PX, |root| {
        draw_series(root, args, &y_label, &estimate.points, &truth.points)
    })?;
    let mut said = format!(
        "drew {} points of {} {y_label}",
        estimate.points.len(),
        args.key,
    );
    if estimate.nulls > 0 {
        said.push_str(&format!(" ({} null values skipped)", estimate.nulls));
    }
    if let Some(rms) = rms_against(&estimate.points, &truth.points) {
        said.push_str(&format!(
            " and {} truth points (RMS error {rms:.6e}{})",
            truth.points.len(),
            unit.suffix()
        ));
    }
    said.push_str(&format!(" into {}", args.output.display()));
    Ok(said)
}

/// The truth key of a fused key.
fn truth_topic(key: &ParsedKey) -> Option<String> {
    match key {
        ParsedKey::Fused { mesh, device, kind } => keys::truth(mesh, device, kind.as_str())
            .ok()
            .map(KeyExpr::into_string),
        _ => None,
    }
}

/// A field over time, in the unit it is drawn in, and how many entries had
/// it null.
#[derive(Debug, Default)]
struct Series {
    points: Points,
    nulls: usize,
}

/// The field of every entry, in stamp order, in `unit`'s drawing scale;
/// null values are counted, not drawn.
fn field_series(
    recording: &Recording,
    entries: &[&Entry],
    path: &[FieldStep],
    args: &SeriesArgs,
    unit: FieldUnit,
) -> Result<Series, ToolError> {
    let mut series = Series::default();
    for e in entries {
        let value = field_value(&e.message, path).map_err(|why| {
            ToolError::Usage(format!("--field {} on {}: {why}", args.field, e.topic))
        })?;
        match value {
            Some(v) => series
                .points
                .push((recording.seconds(e.t_ns), v * unit.scale)),
            None => series.nulls += 1,
        }
    }
    Ok(series)
}

/// The unit a field is drawn in, from the suffix of its name.
#[derive(Debug, Clone, Copy, PartialEq)]
struct FieldUnit {
    /// Drawn value per stored (SI) value.
    scale: f64,
    /// Unit of the drawn value; empty for a number without one.
    name: &'static str,
}

impl FieldUnit {
    /// Name suffixes and their units, longest first where one ends another.
    const SUFFIXES: [(&'static str, f64, &'static str); 9] = [
        ("_per_m", 1.0, "1/m"),
        ("_nm", 1.0, "N·m"),
        ("_ns", 1.0, "ns"),
        ("_m", 1e3, "mm"),
        ("_n", 1.0, "N"),
        ("_rad", 1.0, "rad"),
        ("_pa", 1.0, "Pa"),
        ("_ohm", 1.0, "Ω"),
        ("_s", 1.0, "s"),
    ];

    /// The unit of the last named field of `path`.
    fn of(path: &[FieldStep]) -> Self {
        let name = path.iter().rev().find_map(|step| match step {
            FieldStep::Name(name) => Some(name.as_str()),
            FieldStep::Index(_) => None,
        });
        Self::SUFFIXES
            .iter()
            .find(|(suffix, ..)| name.is_some_and(|n| n.ends_with(suffix)))
            .map_or(
                Self {
                    scale: 1.0,
                    name: "",
                },
                |&(_, scale, name)| Self { scale, name },
            )
    }

    /// The y axis label of `field`: `field [unit]`.
    fn axis_label(self, field: &str) -> String {
        if self.name.is_empty() {
            field.to_owned()
        } else {
            format!("{field} [{}]", self.name)
        }
    }

    /// ` unit`, to follow a number.
    fn suffix(self) -> String {
        if self.name.is_empty() {
            String::new()
        } else {
            format!(" {}", self.name)
        }
    }
}

/// Root mean square of the estimate minus the truth nearest in time.
fn rms_against(estimate: &Points, truth: &Points) -> Option<f64> {
    if truth.is_empty() {
        return None;
    }
    let sum: f64 = estimate
        .iter()
        .map(|&(t, v)| {
            let after = truth.partition_point(|&(tt, _)| tt < t);
            let near = [after.checked_sub(1), Some(after)]
                .into_iter()
                .flatten()
                .filter_map(|i| truth.get(i))
                .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
                .map_or(v, |&(_, tv)| tv);
            (v - near).powi(2)
        })
        .sum();
    Some((sum / estimate.len() as f64).sqrt())
}

fn draw_series(
    root: &canvas::Area<'_>,
    args: &SeriesArgs,
    y_label: &str,
    estimate: &Points,
    truth: &Points,
) -> Result<(), ToolError> {
    let bounds =
        Bounds::around(estimate.iter().chain(truth).copied()).expect("the estimate is not empty");
    let scale = bounds.y.0.abs().max(bounds.y.1.abs()).max(1e-9);
    let bounds = bounds.padded_each(0.05, (1e-3, 0.1 * scale));
    let caption = format!("{} {}", args.key, args.field);
    let mut chart = canvas::chart(root, &caption, bounds, ("t [s]", y_label))?;
    if !truth.is_empty() {
        chart
            .draw_series(dashed(truth.clone(), TRUTH.stroke_width(2)))
            .map_err(canvas::drawing)?
            .label("truth")
            .legend(legend_dashes(TRUTH, 2));
    }
    let line = colour(0);
    chart
        .draw_series(LineSeries::new(
            estimate.iter().copied(),
            line.stroke_width(2),
        ))
        .map_err(canvas::drawing)?
        .label("estimate")
        .legend(legend_line(line, 2));
    if estimate.len() <= MARKED_POINTS {
        chart
            .draw_series(estimate.iter().map(|&p| Circle::new(p, 3, line.filled())))
            .map_err(canvas::drawing)?;
    }
    canvas::legend(&mut chart)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_truth_of_a_fused_key_is_the_same_device_and_kind() {
        let key = KeyExpr::parse("softmesh/lab/fused/j1/pose").unwrap();
        assert_eq!(
            truth_topic(&key).as_deref(),
            Some("softmesh/lab/truth/j1/pose")
        );
        let raw = KeyExpr::parse("softmesh/lab/raw/j1/a1").unwrap();
        assert_eq!(truth_topic(&raw), None);
    }

    #[test]
    fn a_field_s_unit_comes_from_its_name_and_metres_are_drawn_in_millimetres() {
        let unit = |field: &str| FieldUnit::of(&parse_field_path(field).unwrap());
        assert_eq!(
            unit("position_m[2]").axis_label("position_m[2]"),
            "position_m[2] [mm]"
        );
        assert_eq!(unit("position_m[2]").scale, 1e3);
        assert_eq!(unit("curvature_per_m").name, "1/m");
        assert_eq!(unit("torque_x_nm").name, "N·m");
        assert_eq!(unit("force_z_n").name, "N");
        assert_eq!(
            unit("shape.confidence").axis_label("shape.confidence"),
            "shape.confidence"
        );
    }

    #[test]
    fn rms_compares_with_the_nearest_truth() {
        let estimate = vec![(0.0, 1.0), (1.0, 2.0), (2.0, 3.0)];
        let truth = vec![(0.1, 1.0), (0.9, 2.0), (2.2, 2.0)];
        let rms = rms_against(&estimate, &truth).unwrap();
        assert!((rms - (1.0f64 / 3.0).sqrt()).abs() < 1e-12, "{rms}");
        assert_eq!(rms_against(&estimate, &Vec::new()), None);
    }
}
