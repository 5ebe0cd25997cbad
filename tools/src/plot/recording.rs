//! What the pictures read from a recording: messages by key and stamp, the
//! instant `--at` names, the nearest message of a stream, and fields of a
//! message's JSON form.

use std::collections::BTreeMap;
use std::path::Path;

use serde_json::Value;
use softmesh_schema::{AnyMessage, FusedKind, KeyExpr, ParsedKey};

use crate::record::read_recording_file;
use crate::ToolError;

/// One message of a recording with its parsed key and stamp time.
#[derive(Debug, Clone)]
pub struct Entry {
    /// The message stamp, ns since the Unix epoch.
    pub t_ns: u64,
    /// The topic it was recorded on.
    pub topic: String,
    /// The topic taken apart.
    pub key: ParsedKey,
    pub message: AnyMessage,
}

/// The messages of one recording on softmesh keys, in stamp order.
#[derive(Debug, Clone)]
pub struct Recording {
    pub entries: Vec<Entry>,
}

/// The fused and the truth messages of one device and kind, in stamp order.
#[derive(Debug, Default)]
pub struct DeviceStreams<'a> {
    pub fused: Vec<&'a Entry>,
    pub truth: Vec<&'a Entry>,
}

impl Recording {
    /// Reads `path`; topics that are not softmesh keys are left out.
    pub fn load(path: &Path) -> Result<Self, ToolError> {
        let readout = read_recording_file(path).map_err(|e| file_error(path, e))?;
        let mut entries: Vec<Entry> = readout
            .messages
            .into_iter()
            .filter_map(|m| {
                let key = KeyExpr::parse(&m.topic).ok()?;
                Some(Entry {
                    t_ns: m.message.stamp().timestamp_ns,
                    topic: m.topic,
                    key,
                    message: m.message,
                })
            })
            .collect();
        if entries.is_empty() {
            return Err(file_error(path, "the recording holds no softmesh messages"));
        }
        entries.sort_by_key(|e| e.t_ns);
        Ok(Self { entries })
    }

    /// The instant `--at` names: seconds from the first stamp, negative
    /// from the last, `None` for the last. Clamped into the recording.
    pub fn instant(&self, at: Option<f64>) -> Result<u64, ToolError> {
        let first = self.entries.first().map_or(0, |e| e.t_ns);
        let last = self.entries.last().map_or(0, |e| e.t_ns);
        let Some(at) = at else { return Ok(last) };
        if !at.is_finite() {
            return Err(ToolError::Usage(format!(
                "--at must be a finite number of seconds, got {at}"
            )));
        }
        let offset_ns = (at.abs() * 1e9).round() as u64;
        Ok(if at >= 0.0 {
            first.saturating_add(offset_ns).min(last)
        } else {
            last.saturating_sub(offset_ns).max(first)
        })
    }

    /// Seconds of `t_ns` after the recording's first stamp.
    pub fn seconds(&self, t_ns: u64) -> f64 {
        let first = self.entries.first().map_or(0, |e| e.t_ns);
        (t_ns as f64 - first as f64) * 1e-9
    }

    /// Fused and truth streams of `kind`, by device (the truth of a device is
    /// published under `truth/<device>/<kind>`).
    pub fn by_device(&self, kind: FusedKind) -> BTreeMap<&str, DeviceStreams<'_>> {
        let mut devices: BTreeMap<&str, DeviceStreams<'_>> = BTreeMap::new();
        for entry in &self.entries {
            if entry.message.kind() != kind.message_kind() {
                continue;
            }
            match &entry.key {
                ParsedKey::Fused {
                    device, kind: k, ..
                } if *k == kind => {
                    devices.entry(device).or_default().fused.push(entry);
                }
                ParsedKey::Truth { device, what, .. } if what == kind.as_str() => {
                    devices.entry(device).or_default().truth.push(entry);
                }
                _ => {}
            }
        }
        devices
    }

    /// The messages recorded on `topic`.
    pub fn on_topic(&self, topic: &str) -> Vec<&Entry> {
        self.entries.iter().filter(|e| e.topic == topic).collect()
    }
}

/// The entry of `stream` (in stamp order) whose stamp is nearest `t_ns`.
pub fn nearest<'a>(stream: &[&'a Entry], t_ns: u64) -> Option<&'a Entry> {
    let after = stream.partition_point(|e| e.t_ns < t_ns);
    let candidates = [after.checked_sub(1), Some(after)];
    candidates
        .into_iter()
        .flatten()
        .filter_map(|i| stream.get(i).copied())
        .min_by_key(|e| e.t_ns.abs_diff(t_ns))
}

/// One step of a field path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FieldStep {
    /// An object member.
    Name(String),
    /// An array element.
    Index(usize),
}

/// Parses `position_m[2]`, `tip.position_m[0]`, `segments[1].held_back`.
pub fn parse_field_path(text: &str) -> Result<Vec<FieldStep>, ToolError> {
    let bad = |why: &str| ToolError::Usage(format!("bad --field {text:?}: {why}"));
    let mut steps = Vec::new();
    for part in text.split('.') {
        let (name, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
        if name.is_empty() {
            return Err(bad("every step needs a field name"));
        }
        steps.push(FieldStep::Name(name.to_owned()));
        while !rest.is_empty() {
            let close = rest.find(']').ok_or_else(|| bad("unclosed `[`"))?;
            let index = rest[1..close]
                .parse::<usize>()
                .map_err(|_| bad("an index must be a whole number"))?;
            steps.push(FieldStep::Index(index));
            rest = &rest[close + 1..];
            if !rest.is_empty() && !rest.starts_with('[') {
                return Err(bad("expected `.` or `[` after `]`"));
            }
        }
    }
    Ok(steps)
}

/// The number at `path` in `message`'s JSON form (booleans count 0 or 1);
/// the error says what was found instead.
/// The number at `path` in the message's JSON form (a boolean as 0 or 1);
/// `None` where the field is null (a nullable field with no value then).
pub fn field_value(message: &AnyMessage, path: &[FieldStep]) -> Result<Option<f64>, String> {
    let json = message.to_json().map_err(|e| e.to_string())?;
    let root: Value = serde_json::from_str(&json).map_err(|e| e.to_string())?;
    let mut value = &root;
    for step in path {
        value = match (step, value) {
            (FieldStep::Name(name), Value::Object(map)) => map.get(name).ok_or_else(|| {
                let names: Vec<&str> = map.keys().map(String::as_str).collect();
                format!("no field `{name}` (fields: {})", names.join(", "))
            })?,
            (FieldStep::Index(i), Value::Array(items)) => items
                .get(*i)
                .ok_or_else(|| format!("index {i} past the {} elements", items.len()))?,
            (step, other) => return Err(format!("cannot take {step:?} of {other}")),
        };
    }
    match value {
        Value::Number(n) => n
            .as_f64()
            .map(Some)
            .ok_or_else(|| format!("{n} is not a number")),
        Value::Bool(b) => Ok(Some(f64::from(u8::from(*b)))),
        Value::Null => Ok(None),
        other => Err(format!("{other} is not a number")),
    }
}

pub fn file_error(path: &Path, e: impl std::fmt::Display) -> ToolError {
    ToolError::File {
        path: path.to_owned(),
        detail: e.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use softmesh_schema::{JointFrame, JointPose, Quality, SourceId, Stamp};

    fn pose(t_ns: u64, z: f64) -> AnyMessage {
        JointPose {
            calibration: softmesh_schema::CalibrationId::NONE,
            stamp: Stamp::new(SourceId::new("j1").unwrap(), t_ns, 1),
            inputs: vec![],
            quality: Quality::Ok,
            length_m: 0.05,
            curvature_per_m: 0.0,
            bend_rad: 0.0,
            direction_rad: 0.0,
            position_m: [0.0, 0.0, z],
            position_std_m: [0.0; 3],
            rotation: JointFrame::IDENTITY.rotation,
            arc_lengths_m: vec![0.05; 4],
        }
        .into()
    }

    #[test]
    fn field_paths_parse_names_and_indices() {
        use FieldStep::{Index, Name};
        assert_eq!(
            parse_field_path("position_m[2]").unwrap(),
            vec![Name("position_m".into()), Index(2)]
        );
        assert_eq!(
            parse_field_path("rotation[1][2]").unwrap(),
            vec![Name("rotation".into()), Index(1), Index(2)]
        );
        assert_eq!(
            parse_field_path("tip.position_m[0]").unwrap(),
            vec![Name("tip".into()), Name("position_m".into()), Index(0)]
        );
        for bad in ["", "a.", "[0]", "a[x]", "a[1", "a[1]b", ".a"] {
            assert!(parse_field_path(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn field_values_come_from_the_json_form() {
        let msg = pose(5, 0.049);
        let z = field_value(&msg, &parse_field_path("position_m[2]").unwrap()).unwrap();
        assert_eq!(z, Some(0.049));
        let r = field_value(&msg, &parse_field_path("rotation[1][1]").unwrap()).unwrap();
        assert_eq!(r, Some(1.0));
        let missing = field_value(&msg, &parse_field_path("nope").unwrap()).unwrap_err();
        assert!(missing.contains("position_m"), "{missing}");
        assert!(field_value(&msg, &parse_field_path("position_m[3]").unwrap()).is_err());
        assert!(field_value(&msg, &parse_field_path("quality").unwrap()).is_err());
    }

    #[test]
    fn nearest_picks_the_closest_stamp_on_either_side() {
        let entries: Vec<Entry> = [10u64, 20, 30]
            .iter()
            .map(|&t| Entry {
                t_ns: t,
                topic: "softmesh/lab/fused/j1/pose".into(),
                key: KeyExpr::parse("softmesh/lab/fused/j1/pose").unwrap(),
                message: pose(t, 0.0),
            })
            .collect();
        let refs: Vec<&Entry> = entries.iter().collect();
        let at = |t| nearest(&refs, t).unwrap().t_ns;
        assert_eq!(
            (at(0), at(14), at(16), at(26), at(99)),
            (10, 10, 20, 30, 30)
        );
        assert!(nearest(&[], 5).is_none());
    }
}
