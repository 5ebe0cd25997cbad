//! JSON Schemas (encoding `jsonschema`) of the codec's JSON form, one per
//! message kind, so Foxglove and other MCAP tools can show field types and
//! units. Written from a table of fields per message; the tests check the
//! table against the JSON the codec really produces.

use serde_json::{json, Map, Value};
use softmesh_schema::fused::{meaning, MAX_INPUTS};
use softmesh_schema::{
    health, ActuatorCycle, BusCycle, ChainPose, JointPose, MessageKind, ResistanceSample, SourceId,
    SCHEMA_VERSION,
};

/// MCAP schema encoding of these schemas.
pub const SCHEMA_ENCODING: &str = "jsonschema";
/// MCAP message encoding of the codec's JSON form.
pub const MESSAGE_ENCODING: &str = "json";

/// Segments of a finger (`softmesh_schema` keeps this bound private).
const MAX_FINGER_SEGMENTS: usize = 16;
/// Centreline points of a finger shape.
const MAX_CENTRELINE_POINTS: usize = 256;
/// Fingers of a gripper.
const MAX_FINGERS: usize = 16;

/// The JSON type of one value.
enum Shape {
    /// Any finite number.
    Number,
    /// An unsigned integer, optionally bounded above.
    Unsigned { max: Option<u64> },
    /// `true` or `false`.
    Bool,
    /// A name: 1..=64 characters of `[A-Za-z0-9_.-]`.
    Name,
    /// Free text up to `max_len` bytes.
    Text { max_len: usize },
    /// One of a fixed set of strings.
    OneOf(&'static [&'static str]),
    /// A list of `min..=max` items.
    List {
        item: Box<Shape>,
        min: usize,
        max: usize,
    },
    /// An object with exactly these fields.
    Object(Vec<Field>),
    /// The value or `null`.
    Nullable(Box<Shape>),
    /// A calibration id: 16 lowercase hex digits.
    CalibrationId,
}

/// One field of an object.
struct Field {
    name: &'static str,
    description: &'static str,
    shape: Shape,
}

fn field(name: &'static str, description: &'static str, shape: Shape) -> Field {
    Field {
        name,
        description,
        shape,
    }
}

fn list(item: Shape, min: usize, max: usize) -> Shape {
    Shape::List {
        item: Box::new(item),
        min,
        max,
    }
}

fn timestamp() -> Shape {
    Shape::Unsigned { max: None }
}

fn stamp() -> Field {
    field(
        "stamp",
        "producer, time and sequence of this message",
        Shape::Object(vec![
            field("source", "producing source id", Shape::Name),
            field("timestamp_ns", "ns since the Unix epoch", timestamp()),
            field("sequence", "per-source sequence number", timestamp()),
        ]),
    )
}

fn status() -> Field {
    field(
        "status",
        "bit set: 1 invalid pressure, 2 invalid range, 4 sensor fault",
        Shape::Unsigned { max: Some(7) },
    )
}

fn inputs() -> Field {
    let input = Shape::Object(vec![
        field("source", "source of the raw sample", Shape::Name),
        field("timestamp_ns", "the sample's timestamp, ns", timestamp()),
        field("sequence", "the sample's sequence number", timestamp()),
    ]);
    field(
        "inputs",
        "raw samples this estimate came from",
        list(input, 0, MAX_INPUTS),
    )
}

fn quality() -> Field {
    field(
        "quality",
        "trust verdict",
        Shape::OneOf(&["ok", "degraded", "invalid"]),
    )
}

fn calibration() -> Field {
    field(
        "calibration",
        "content hash of the calibration the estimate was computed with \
         (16 hex digits; 0000000000000000: not known)",
        Shape::CalibrationId,
    )
}

fn vector(n: usize) -> Shape {
    list(Shape::Number, n, n)
}

fn rotation() -> Shape {
    list(vector(3), 3, 3)
}

fn joint_frame() -> Shape {
    Shape::Object(vec![
        field("position_m", meaning::FRAME_POSITION, vector(3)),
        field("rotation", meaning::FRAME_ROTATION, rotation()),
    ])
}

/// The fields of `kind` after the `schema` and `version` envelope keys.
fn fields(kind: MessageKind) -> Vec<Field> {
    match kind {
        MessageKind::ActuatorSample => actuator_sample(),
        MessageKind::ResistanceSample => resistance_sample(),
        MessageKind::ActuatorCycle => actuator_cycle(),
        MessageKind::BusCycle => bus_cycle(),
        MessageKind::JointPose => joint_pose(),
        MessageKind::JointWrench => joint_wrench(),
        MessageKind::FingerShape => finger_shape(),
        MessageKind::ContactState => contact_state(),
        MessageKind::GraspState => grasp_state(),
        MessageKind::ChainPose => chain_pose(),
        MessageKind::Health => health(),
        MessageKind::DeviceDescription => device_description(),
    }
}

fn actuator_sample() -> Vec<Field> {
    vec![
        stamp(),
        field(
            "pressure_pa",
            "chamber pressure relative to ambient [Pa]",
            Shape::Number,
        ),
        field("range_m", "laser range [m]", Shape::Number),
        status(),
    ]
}

fn actuator_cycle() -> Vec<Field> {
    let entry = Shape::Object(vec![
        field(
            "sensor",
            "the actuator, the <sensor> of its raw key (never `cycle`)",
            Shape::Name,
        ),
        field(
            "sample",
            "the actuator's sample",
            Shape::Object(actuator_sample()),
        ),
    ]);
    vec![field(
        "samples",
        "one sample per actuator of the joint in this bus cycle, sensor names distinct",
        list(entry, 1, ActuatorCycle::MAX_ENTRIES),
    )]
}

fn bus_cycle() -> Vec<Field> {
    let device_cycle = Shape::Object(vec![
        field(
            "device",
            "the joint, the <device> of its raw keys",
            Shape::Name,
        ),
        field(
            "cycle",
            "the joint's actuator samples of this bus cycle",
            Shape::Object(actuator_cycle()),
        ),
    ]);
    vec![field(
        "devices",
        "one cycle per joint of the agent in this bus cycle, device names distinct",
        list(device_cycle, 1, BusCycle::MAX_DEVICES),
    )]
}

fn resistance_sample() -> Vec<Field> {
    vec![
        stamp(),
        field(
            "resistances_ohm",
            "segment resistances, base to tip [Ω]",
            list(Shape::Number, 1, ResistanceSample::MAX_SEGMENTS),
        ),
        field(
            "pressure_pa",
            "finger pressure relative to ambient [Pa]",
            Shape::Number,
        ),
        status(),
    ]
}

fn joint_pose() -> Vec<Field> {
    vec![
        stamp(),
        inputs(),
        quality(),
        field("length_m", "centreline length [m]", Shape::Number),
        field("curvature_per_m", "curvature [1/m]", Shape::Number),
        field("bend_rad", "bend angle [rad]", Shape::Number),
        field(
            "direction_rad",
            "bending direction from +x [rad]",
            Shape::Number,
        ),
        field("position_m", meaning::JOINT_POSITION, vector(3)),
        field(
            "position_std_m",
            "standard deviation of each axis of position_m [m] (0: unknown or exact)",
            vector(3),
        ),
        field("rotation", meaning::JOINT_ROTATION, rotation()),
        field(
            "arc_lengths_m",
            "actuator arc lengths [m]",
            list(
                Shape::Number,
                JointPose::MIN_ACTUATORS,
                JointPose::MAX_ACTUATORS,
            ),
        ),
        calibration(),
    ]
}

fn joint_wrench() -> Vec<Field> {
    vec![
        stamp(),
        inputs(),
        quality(),
        field("force_z_n", meaning::WRENCH_FORCE_Z, Shape::Number),
        field("torque_x_nm", meaning::WRENCH_TORQUE_X, Shape::Number),
        field("torque_y_nm", meaning::WRENCH_TORQUE_Y, Shape::Number),
        field(
            "force_z_std_n",
            "standard deviation of force_z_n [N] (0: unknown or exact)",
            Shape::Number,
        ),
        field(
            "torque_x_std_nm",
            "standard deviation of torque_x_nm [N·m]",
            Shape::Number,
        ),
        field(
            "torque_y_std_nm",
            "standard deviation of torque_y_nm [N·m]",
            Shape::Number,
        ),
        calibration(),
    ]
}

fn finger_shape() -> Vec<Field> {
    let segment = Shape::Object(vec![
        field(
            "pressure_curvature_per_m",
            "κ from pressure [1/m]",
            Shape::Number,
        ),
        field(
            "resistance_curvature_per_m",
            "κ from resistance [1/m]",
            Shape::Number,
        ),
        field("delta_curvature_per_m", "κ_p − κ_r [1/m]", Shape::Number),
        field(
            "held_back",
            "Δκ above its noise-scaled threshold: a contact on or beyond the segment",
            Shape::Bool,
        ),
    ]);
    vec![
        stamp(),
        inputs(),
        quality(),
        field(
            "segments",
            "per-segment curvature, base to tip",
            list(segment, 1, MAX_FINGER_SEGMENTS),
        ),
        field(
            "centreline_m",
            meaning::FINGER_CENTRELINE,
            list(vector(2), 0, MAX_CENTRELINE_POINTS),
        ),
        field("tip_m", meaning::FINGER_TIP, vector(2)),
        calibration(),
    ]
}

fn contact_state() -> Vec<Field> {
    vec![
        stamp(),
        inputs(),
        quality(),
        field(
            "segments_held_back",
            "held back per segment (Δκ above its noise-scaled threshold), base to tip",
            list(Shape::Bool, 1, MAX_FINGER_SEGMENTS),
        ),
        field(
            "delta_curvature_per_m",
            "Δκ per segment [1/m]",
            list(Shape::Number, 1, MAX_FINGER_SEGMENTS),
        ),
        field(
            "contact_segment",
            meaning::CONTACT_SEGMENT,
            Shape::Nullable(Box::new(Shape::Unsigned {
                max: Some(MAX_FINGER_SEGMENTS as u64 - 1),
            })),
        ),
        field(
            "contact_position_m",
            meaning::CONTACT_POSITION,
            Shape::Nullable(Box::new(Shape::Number)),
        ),
        calibration(),
    ]
}

fn grasp_state() -> Vec<Field> {
    let shape = Shape::Object(vec![
        field(
            "class",
            "most likely class",
            Shape::OneOf(&["circle", "triangle", "square"]),
        ),
        field("confidence", "confidence in [0, 1]", Shape::Number),
    ]);
    vec![
        stamp(),
        inputs(),
        quality(),
        field("contact", "the object is held", Shape::Bool),
        field(
            "fingers_in_contact",
            "contact per finger",
            list(Shape::Bool, 0, MAX_FINGERS),
        ),
        field(
            "size_m",
            meaning::GRASP_SIZE,
            Shape::Nullable(Box::new(Shape::Number)),
        ),
        field(
            "shape",
            "classifier verdict",
            Shape::Nullable(Box::new(shape)),
        ),
        calibration(),
    ]
}

fn chain_pose() -> Vec<Field> {
    vec![
        stamp(),
        inputs(),
        quality(),
        field(
            "joints",
            meaning::CHAIN_JOINTS,
            list(joint_frame(), 1, ChainPose::MAX_JOINTS),
        ),
        field("tip", meaning::CHAIN_TIP, joint_frame()),
        calibration(),
    ]
}

fn health() -> Vec<Field> {
    let stream = Shape::Object(vec![
        field(
            "name",
            "stream name",
            Shape::Text {
                max_len: health::MAX_NAME_LEN,
            },
        ),
        field("rate_hz", "measured rate [Hz]", Shape::Number),
        field("good", "good samples", timestamp()),
        field("bad", "bad samples", timestamp()),
    ]);
    let counter = |name, description| field(name, description, timestamp());
    let bus = Shape::Object(vec![
        field(
            "interface",
            "CAN interface",
            Shape::Text {
                max_len: health::MAX_INTERFACE_LEN,
            },
        ),
        field(
            "state",
            "controller state",
            Shape::OneOf(&["error_active", "error_passive", "bus_off", "unknown"]),
        ),
        counter("error_frames", "error frames seen"),
        counter("bus_off", "bus-off events"),
        counter("error_passive", "error-passive events"),
        counter("arbitration_lost", "lost arbitrations"),
        counter("controller_overflow", "controller overflows"),
    ]);
    vec![
        stamp(),
        field(
            "node",
            "reporting node",
            Shape::Text {
                max_len: health::MAX_NAME_LEN,
            },
        ),
        field("uptime_s", "node uptime [s]", Shape::Number),
        field(
            "streams",
            "per-stream rates",
            list(stream, 0, health::MAX_STREAMS),
        ),
        field("buses", "per-bus counters", list(bus, 0, health::MAX_BUSES)),
    ]
}

fn device_description() -> Vec<Field> {
    let joint = Shape::Object(vec![
        field(
            "pitch_diameter_m",
            "actuator pitch-circle diameter [m]",
            Shape::Number,
        ),
        field(
            "plate_offset_m",
            "top plate thickness to the next joint [m]",
            Shape::Number,
        ),
        field(
            "parent",
            "the joint this one stands on",
            Shape::Nullable(Box::new(Shape::Name)),
        ),
        field(
            "chain",
            "the chain a base joint heads",
            Shape::Nullable(Box::new(Shape::Name)),
        ),
    ]);
    let gripper = Shape::Object(vec![field(
        "finger_segments",
        "sensing segments per finger",
        Shape::Unsigned { max: Some(16) },
    )]);
    vec![
        stamp(),
        field("device", "device segment", Shape::Name),
        field(
            "kind",
            "what the device is",
            Shape::OneOf(&["joint", "gripper"]),
        ),
        field(
            "sensors",
            "sensors in order (actuators or fingers)",
            list(Shape::Name, 2, softmesh_schema::device::MAX_DEVICE_SENSORS),
        ),
        field(
            "joint",
            "a joint's geometry",
            Shape::Nullable(Box::new(joint)),
        ),
        field(
            "gripper",
            "a gripper's geometry",
            Shape::Nullable(Box::new(gripper)),
        ),
    ]
}

/// Renders one value's schema.
fn render(shape: &Shape) -> Value {
    match shape {
        Shape::Number => json!({"type": "number"}),
        Shape::Unsigned { max: None } => json!({"type": "integer", "minimum": 0}),
        Shape::Unsigned { max: Some(max) } => {
            json!({"type": "integer", "minimum": 0, "maximum": max})
        }
        Shape::Bool => json!({"type": "boolean"}),
        Shape::Name => json!({
            "type": "string",
            "pattern": format!("^[A-Za-z0-9_.-]{{1,{}}}$", SourceId::MAX_LEN),
        }),
        Shape::Text { max_len } => json!({"type": "string", "maxLength": max_len}),
        Shape::CalibrationId => json!({"type": "string", "pattern": "^[0-9a-f]{16}$"}),
        Shape::OneOf(values) => json!({"type": "string", "enum": values}),
        Shape::List { item, min, max } => json!({
            "type": "array",
            "items": render(item),
            "minItems": min,
            "maxItems": max,
        }),
        Shape::Object(fields) => render_object(fields, Map::new()),
        Shape::Nullable(inner) => json!({"anyOf": [render(inner), {"type": "null"}]}),
    }
}

/// An object schema with `leading` properties first, then `fields`; every
/// property is required and no others are allowed.
fn render_object(fields: &[Field], leading: Map<String, Value>) -> Value {
    let mut properties = leading;
    for f in fields {
        let mut schema = render(&f.shape);
        if let Value::Object(map) = &mut schema {
            map.insert("description".into(), f.description.into());
        }
        properties.insert(f.name.into(), schema);
    }
    let required: Vec<&String> = properties.keys().collect();
    json!({
        "type": "object",
        "required": required,
        "additionalProperties": false,
        "properties": properties,
    })
}

/// The JSON Schema of `kind`'s JSON form, envelope keys included.
pub fn json_schema(kind: MessageKind) -> Value {
    let mut envelope = Map::new();
    envelope.insert(
        "schema".into(),
        json!({"type": "string", "const": kind.schema_name(), "description": "schema name"}),
    );
    envelope.insert(
        "version".into(),
        json!({"type": "integer", "const": SCHEMA_VERSION, "description": "schema version"}),
    );
    let mut schema = render_object(&fields(kind), envelope);
    if let Value::Object(map) = &mut schema {
        map.insert(
            "$schema".into(),
            "https://json-schema.org/draft/2020-12/schema".into(),
        );
        map.insert("title".into(), kind.schema_name().into());
    }
    schema
}

/// [`json_schema`] as the bytes stored in the MCAP schema record.
pub fn json_schema_bytes(kind: MessageKind) -> Vec<u8> {
    json_schema(kind).to_string().into_bytes()
}
