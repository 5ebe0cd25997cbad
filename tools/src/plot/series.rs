//! `softmesh plot series`: one field of a stream over time, with the same
//! field of the truth stream of the same device and kind (a fused key
//! `softmesh/<site>/fused/<device>/<kind>` is compared with
//! `softmesh/<site>/truth/<device>/<kind>`).

use plotters::prelude::*;
use softmesh_schema::{keys, KeyExpr, ParsedKey};

use super::canvas::{self, colour, dashed, legend_line, render_png, Bounds, TRUTH};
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
    let recording = Recording::load(&args.recording)?;
    let estimate = field_series(&recording, &recording.on_topic(&args.key), &path, args)?;
    if estimate.is_empty() {
        return Err(file_error(
            &args.recording,
            format!("nothing recorded on {}", args.key),
        ));
    }
    let truth = match truth_topic(&key) {
        Some(topic) => field_series(&recording, &recording.on_topic(&topic), &path, args)?,
        None => Vec::new(),
    };
    render_png(&args.output, SIZE_PX, |root| {
        draw_series(root, args, &estimate, &truth)
    })?;
    let mut said = format!(
        "drew {} points of {} {}",
        estimate.len(),
        args.key,
        args.field
    );
    if let Some(rms) = rms_against(&estimate, &truth) {
        said.push_str(&format!(
            " and {} truth points (RMS error {rms:.6e})",
            truth.len()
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

/// The field of every entry, in stamp order.
fn field_series(
    recording: &Recording,
    entries: &[&Entry],
    path: &[FieldStep],
    args: &SeriesArgs,
) -> Result<Points, ToolError> {
    entries
        .iter()
        .map(|e| {
            let value = field_value(&e.message, path).map_err(|why| {
                ToolError::Usage(format!("--field {} on {}: {why}", args.field, e.topic))
            })?;
            Ok((recording.seconds(e.t_ns), value))
        })
        .collect()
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
    estimate: &Points,
    truth: &Points,
) -> Result<(), ToolError> {
    let bounds =
        Bounds::around(estimate.iter().chain(truth).copied()).expect("the estimate is not empty");
    let scale = bounds.y.0.abs().max(bounds.y.1.abs()).max(1e-9);
    let bounds = bounds.padded_each(0.05, (1e-3, 0.1 * scale));
    let caption = format!("{} {}", args.key, args.field);
    let mut chart = canvas::chart(root, &caption, bounds, ("t [s]", &args.field))?;
    if !truth.is_empty() {
        chart
            .draw_series(dashed(truth.clone(), TRUTH.stroke_width(2)))
            .map_err(canvas::drawing)?
            .label("truth")
            .legend(legend_line(TRUTH, 2));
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
    fn rms_compares_with_the_nearest_truth() {
        let estimate = vec![(0.0, 1.0), (1.0, 2.0), (2.0, 3.0)];
        let truth = vec![(0.1, 1.0), (0.9, 2.0), (2.2, 2.0)];
        let rms = rms_against(&estimate, &truth).unwrap();
        assert!((rms - (1.0f64 / 3.0).sqrt()).abs() < 1e-12, "{rms}");
        assert_eq!(rms_against(&estimate, &Vec::new()), None);
    }
}
