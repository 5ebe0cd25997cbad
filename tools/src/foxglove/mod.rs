//! The fused state in Foxglove's terms, live (`softmesh view`, a Foxglove
//! WebSocket server) and recorded (the `foxglove.*` channels of every
//! recording).
//!
//! Two channels carry the 3D picture, in Foxglove's own protobuf schemas:
//! [`TRANSFORMS_TOPIC`] (`foxglove.FrameTransforms`: joint plates, the chain,
//! the fingers' bases) and [`SCENE_TOPIC`] (`foxglove.SceneUpdate`: finger
//! centrelines coloured by contact, the grasped object with its size and
//! class, joint wrenches as arrows); [`scene::SceneBuilder`] makes them. The
//! live server also sends every fused message as plain JSON on its own key
//! ([`plain_json`]) for plots, with each time as seconds + nanoseconds.

pub mod scene;
mod view;

use serde_json::{Map, Value};
use softmesh_schema::{AnyMessage, CodecError};

pub use scene::{timestamp, FoxgloveUpdate, SceneBuilder};
pub use view::{run_view, ViewArgs};

/// Topic of the `foxglove.FrameTransforms` channel.
pub const TRANSFORMS_TOPIC: &str = "/softmesh/transforms";
/// Topic of the `foxglove.SceneUpdate` channel.
pub const SCENE_TOPIC: &str = "/softmesh/scene";

/// Integers above this lose precision as JavaScript numbers (2^53 − 1).
const JS_MAX_SAFE_INTEGER: u64 = (1 << 53) - 1;

/// The message's JSON form as JavaScript reads it exactly: beside every
/// `<name>_ns` time field an object `<name>` = `{sec, nsec}` (`timestamp_ns`
/// gives `timestamp`), and every integer above 2^53 − 1 as a string.
pub fn plain_json(message: &AnyMessage) -> Result<String, CodecError> {
    let mut value: Value = serde_json::from_str(&message.to_json()?).map_err(CodecError::Json)?;
    javascript_safe(&mut value);
    serde_json::to_string(&value).map_err(CodecError::Json)
}

fn javascript_safe(value: &mut Value) {
    match value {
        Value::Object(fields) => {
            let times: Vec<(String, u64)> = fields
                .iter()
                .filter_map(|(name, v)| {
                    let base = name.strip_suffix("_ns")?;
                    let ns = v.as_u64()?;
                    (ns > JS_MAX_SAFE_INTEGER).then(|| (base.to_owned(), ns))
                })
                .collect();
            fields.values_mut().for_each(javascript_safe);
            for (base, ns) in times {
                let mut time = Map::new();
                time.insert("sec".into(), Value::from(ns / 1_000_000_000));
                time.insert("nsec".into(), Value::from(ns % 1_000_000_000));
                fields.entry(base).or_insert(Value::Object(time));
            }
        }
        Value::Array(items) => items.iter_mut().for_each(javascript_safe),
        Value::Number(n) => {
            if let Some(big) = n.as_u64().filter(|v| *v > JS_MAX_SAFE_INTEGER) {
                *value = Value::String(big.to_string());
            }
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests;
