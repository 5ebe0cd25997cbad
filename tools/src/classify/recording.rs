//! Labelled grasp features from an MCAP recording of a simulated robot:
//! the truth grasp says which shape the fingers hold, the raw finger
//! samples give the features.

use std::collections::BTreeMap;
use std::path::Path;

use softmesh_fusion::classify::features_from_ratios;
use softmesh_fusion::model::finger::normalised_resistance;
use softmesh_fusion::model::ModelCalibration;
use softmesh_schema::{AnyMessage, KeyExpr, ParsedKey, ResistanceSample, ShapeClass};

use crate::record::read_recording_file;
use crate::ToolError;

/// One labelled feature vector every this many truth grasps with contact.
pub const SUBSAMPLE: usize = 5;

/// Sample stamps and R̂ of one finger, in stamp order.
type FingerTrack = Vec<(u64, Vec<f64>)>;

/// For every truth `GraspState` with contact and a shape (every
/// [`SUBSAMPLE`]th kept), the R̂ of the latest raw sample of both fingers of
/// that device at or before the grasp's stamp: finger a's segments, then
/// finger b's (fingers in name order, e.g. `finger_a`, `finger_b`).
pub fn load_recording(
    path: &Path,
    calibration: &ModelCalibration,
) -> Result<Vec<(Vec<f64>, ShapeClass)>, ToolError> {
    let file_error = |detail: String| ToolError::File {
        path: path.to_owned(),
        detail,
    };
    let readout = read_recording_file(path).map_err(|e| file_error(e.to_string()))?;
    // device → sensor → samples
    let mut fingers: BTreeMap<String, BTreeMap<String, FingerTrack>> = BTreeMap::new();
    // (device, stamp, class)
    let mut grasps: Vec<(String, u64, ShapeClass)> = Vec::new();
    let mut grasp_truths = 0usize;
    for recorded in &readout.messages {
        let Ok(parsed) = KeyExpr::parse(&recorded.topic) else {
            continue;
        };
        match (parsed, &recorded.message) {
            (ParsedKey::Raw { device, sensor, .. }, AnyMessage::ResistanceSample(sample)) => {
                let ratios = ratios(sample, &sensor, calibration)
                    .map_err(|e| file_error(format!("{}: {e}", recorded.topic)))?;
                fingers
                    .entry(device)
                    .or_default()
                    .entry(sensor)
                    .or_default()
                    .push((sample.stamp.timestamp_ns, ratios));
            }
            (ParsedKey::Truth { device, .. }, AnyMessage::GraspState(grasp)) => {
                grasp_truths += 1;
                if let (true, Some(shape)) = (grasp.contact, &grasp.shape) {
                    grasps.push((device, grasp.stamp.timestamp_ns, shape.class));
                }
            }
            _ => {}
        }
    }
    if grasp_truths == 0 {
        return Err(file_error(format!(
            "the recording ({} messages) has no grasp truth (GraspState on \
             softmesh/<site>/truth/<gripper>/grasp): record a simulated robot",
            readout.messages.len()
        )));
    }
    for tracks in fingers.values_mut() {
        for track in tracks.values_mut() {
            track.sort_by_key(|(t, _)| *t);
        }
    }
    let mut data = Vec::new();
    let mut held = 0usize;
    let mut devices_without_fingers = Vec::new();
    for (device, stamp_ns, class) in &grasps {
        let tracks = fingers.get(device).map(|t| t.values().collect::<Vec<_>>());
        let Some([a, b]) = tracks.as_deref() else {
            if !devices_without_fingers.contains(device) {
                devices_without_fingers.push(device.clone());
            }
            continue;
        };
        let (Some(a), Some(b)) = (latest_at(a, *stamp_ns), latest_at(b, *stamp_ns)) else {
            continue;
        };
        held += 1;
        if held.is_multiple_of(SUBSAMPLE) {
            data.push((features_from_ratios(a, b), *class));
        }
    }
    if held == 0 {
        let lacking = if devices_without_fingers.is_empty() {
            "finger samples at or before any grasp with contact".to_owned()
        } else {
            format!(
                "raw samples (ResistanceSample) of two fingers of {}",
                devices_without_fingers.join(", ")
            )
        };
        return Err(file_error(format!(
            "the recording has {} truth grasps with contact and a shape but no {lacking}",
            grasps.len()
        )));
    }
    Ok(data)
}

/// R̂ of each segment of a finger sample.
fn ratios(
    sample: &ResistanceSample,
    sensor: &str,
    calibration: &ModelCalibration,
) -> Result<Vec<f64>, String> {
    let finger = calibration.finger_for(sensor);
    sample
        .resistances_ohm
        .iter()
        .enumerate()
        .map(|(i, &r)| normalised_resistance(f64::from(r), i, &finger).map_err(|e| e.to_string()))
        .collect()
}

/// The latest entry of `track` stamped at or before `stamp_ns`.
fn latest_at(track: &FingerTrack, stamp_ns: u64) -> Option<&Vec<f64>> {
    let after = track.partition_point(|(t, _)| *t <= stamp_ns);
    after.checked_sub(1).map(|i| &track[i].1)
}
