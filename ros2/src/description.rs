//! The ROS 2 message types softmesh publishes, as data: their fields (the
//! `.msg` definitions of ROS 2 Humble and Jazzy, identical for these types),
//! the RIHS01 type hash rmw_zenoh puts in key expressions and rosbag2 in
//! `metadata.yaml`, and the `ros2msg` text rosbag2's MCAP storage stores as
//! each channel's schema.
//!
//! RIHS01 (REP 2011, `rosidl_generator_type_description`): SHA-256 of the
//! type description, the type's fields and those of every type it refers
//! to (transitively, sorted by name), written as JSON with Python's
//! separators `", "` and `": "`, keys in declaration order, without default
//! values; the hash is `RIHS01_` and the 64 lower-case hex digits.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use sha2::{Digest, Sha256};

/// A field's type, as far as these messages need.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldType {
    Int32,
    UInt32,
    Float64,
    Str,
    /// Another message, by its full name (`pkg/msg/Name`).
    Nested(&'static str),
    /// An unbounded sequence of another message.
    NestedSequence(&'static str),
    /// An unbounded sequence of `float64`.
    Float64Sequence,
}

impl FieldType {
    /// `type_description_interfaces/msg/FieldType`'s id.
    fn type_id(self) -> u8 {
        match self {
            Self::Nested(_) => 1,
            Self::Int32 => 6,
            Self::UInt32 => 7,
            Self::Float64 => 11,
            Self::Str => 17,
            Self::NestedSequence(_) => 145,
            Self::Float64Sequence => 155,
        }
    }

    fn nested(self) -> Option<&'static str> {
        match self {
            Self::Nested(name) | Self::NestedSequence(name) => Some(name),
            _ => None,
        }
    }

    /// As written in a `.msg` file (`pkg/Name`, `float64[]`, ...).
    fn msg_text(self) -> String {
        match self {
            Self::Int32 => "int32".into(),
            Self::UInt32 => "uint32".into(),
            Self::Float64 => "float64".into(),
            Self::Str => "string".into(),
            Self::Nested(name) => short_name(name),
            Self::NestedSequence(name) => format!("{}[]", short_name(name)),
            Self::Float64Sequence => "float64[]".into(),
        }
    }
}

/// `pkg/msg/Name` as `.msg` files name it: `pkg/Name`.
fn short_name(full: &str) -> String {
    full.replacen("/msg/", "/", 1)
}

/// One field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    pub name: &'static str,
    pub ty: FieldType,
}

const fn field(name: &'static str, ty: FieldType) -> Field {
    Field { name, ty }
}

/// One message type's definition.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TypeDefinition {
    /// Full name, `pkg/msg/Name`.
    pub name: &'static str,
    pub fields: &'static [Field],
}

use FieldType::*;

const TIME: &str = "builtin_interfaces/msg/Time";
const HEADER: &str = "std_msgs/msg/Header";
const POINT: &str = "geometry_msgs/msg/Point";
const QUATERNION: &str = "geometry_msgs/msg/Quaternion";
const VECTOR3: &str = "geometry_msgs/msg/Vector3";
const POSE: &str = "geometry_msgs/msg/Pose";
const POSE_STAMPED: &str = "geometry_msgs/msg/PoseStamped";
const WRENCH: &str = "geometry_msgs/msg/Wrench";
const WRENCH_STAMPED: &str = "geometry_msgs/msg/WrenchStamped";
const TRANSFORM: &str = "geometry_msgs/msg/Transform";
const TRANSFORM_STAMPED: &str = "geometry_msgs/msg/TransformStamped";
const TF_MESSAGE: &str = "tf2_msgs/msg/TFMessage";
const PATH: &str = "nav_msgs/msg/Path";
const DIMENSION: &str = "std_msgs/msg/MultiArrayDimension";
const LAYOUT: &str = "std_msgs/msg/MultiArrayLayout";
const FLOAT64_MULTI_ARRAY: &str = "std_msgs/msg/Float64MultiArray";
const STRING: &str = "std_msgs/msg/String";

/// Every type definition these messages use.
const DEFINITIONS: &[TypeDefinition] = &[
    TypeDefinition {
        name: TIME,
        fields: &[field("sec", Int32), field("nanosec", UInt32)],
    },
    TypeDefinition {
        name: HEADER,
        fields: &[field("stamp", Nested(TIME)), field("frame_id", Str)],
    },
    TypeDefinition {
        name: POINT,
        fields: &[
            field("x", Float64),
            field("y", Float64),
            field("z", Float64),
        ],
    },
    TypeDefinition {
        name: QUATERNION,
        fields: &[
            field("x", Float64),
            field("y", Float64),
            field("z", Float64),
            field("w", Float64),
        ],
    },
    TypeDefinition {
        name: VECTOR3,
        fields: &[
            field("x", Float64),
            field("y", Float64),
            field("z", Float64),
        ],
    },
    TypeDefinition {
        name: POSE,
        fields: &[
            field("position", Nested(POINT)),
            field("orientation", Nested(QUATERNION)),
        ],
    },
    TypeDefinition {
        name: POSE_STAMPED,
        fields: &[field("header", Nested(HEADER)), field("pose", Nested(POSE))],
    },
    TypeDefinition {
        name: WRENCH,
        fields: &[
            field("force", Nested(VECTOR3)),
            field("torque", Nested(VECTOR3)),
        ],
    },
    TypeDefinition {
        name: WRENCH_STAMPED,
        fields: &[
            field("header", Nested(HEADER)),
            field("wrench", Nested(WRENCH)),
        ],
    },
    TypeDefinition {
        name: TRANSFORM,
        fields: &[
            field("translation", Nested(VECTOR3)),
            field("rotation", Nested(QUATERNION)),
        ],
    },
    TypeDefinition {
        name: TRANSFORM_STAMPED,
        fields: &[
            field("header", Nested(HEADER)),
            field("child_frame_id", Str),
            field("transform", Nested(TRANSFORM)),
        ],
    },
    TypeDefinition {
        name: TF_MESSAGE,
        fields: &[field("transforms", NestedSequence(TRANSFORM_STAMPED))],
    },
    TypeDefinition {
        name: PATH,
        fields: &[
            field("header", Nested(HEADER)),
            field("poses", NestedSequence(POSE_STAMPED)),
        ],
    },
    TypeDefinition {
        name: DIMENSION,
        fields: &[
            field("label", Str),
            field("size", UInt32),
            field("stride", UInt32),
        ],
    },
    TypeDefinition {
        name: LAYOUT,
        fields: &[
            field("dim", NestedSequence(DIMENSION)),
            field("data_offset", UInt32),
        ],
    },
    TypeDefinition {
        name: FLOAT64_MULTI_ARRAY,
        fields: &[
            field("layout", Nested(LAYOUT)),
            field("data", Float64Sequence),
        ],
    },
    TypeDefinition {
        name: STRING,
        fields: &[field("data", Str)],
    },
];

/// The definition named `name` (`pkg/msg/Name`), if it is one of these.
pub fn definition(name: &str) -> Option<&'static TypeDefinition> {
    DEFINITIONS.iter().find(|d| d.name == name)
}

fn known(name: &str) -> &'static TypeDefinition {
    definition(name).unwrap_or_else(|| unreachable!("{name} is in DEFINITIONS"))
}

/// Every type `name` refers to, transitively, by name (sorted, itself
/// excluded).
fn referenced(name: &str) -> BTreeMap<&'static str, &'static TypeDefinition> {
    let mut found = BTreeMap::new();
    let mut queue: Vec<&'static str> = known(name)
        .fields
        .iter()
        .filter_map(|f| f.ty.nested())
        .collect();
    while let Some(next) = queue.pop() {
        if found.contains_key(next) {
            continue;
        }
        let definition = known(next);
        found.insert(next, definition);
        queue.extend(definition.fields.iter().filter_map(|f| f.ty.nested()));
    }
    found
}

/// One type's description as RIHS01 hashes it (no default values).
fn write_description(out: &mut String, definition: &TypeDefinition) {
    let _ = write!(
        out,
        "{{\"type_name\": \"{}\", \"fields\": [",
        definition.name
    );
    for (i, f) in definition.fields.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        let _ = write!(
            out,
            "{{\"name\": \"{}\", \"type\": {{\"type_id\": {}, \"capacity\": 0, \"string_capacity\": 0, \"nested_type_name\": \"{}\"}}}}",
            f.name,
            f.ty.type_id(),
            f.ty.nested().unwrap_or("")
        );
    }
    out.push_str("]}");
}

/// The JSON text RIHS01 hashes for the type `name`.
pub fn hashable_description(name: &str) -> String {
    let mut out = String::from("{\"type_description\": ");
    write_description(&mut out, known(name));
    out.push_str(", \"referenced_type_descriptions\": [");
    for (i, definition) in referenced(name).values().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        write_description(&mut out, definition);
    }
    out.push_str("]}");
    out
}

/// The RIHS01 type hash of `name` (`RIHS01_` + 64 hex digits).
pub fn rihs01(name: &str) -> String {
    let digest = Sha256::digest(hashable_description(name).as_bytes());
    let mut hash = String::from("RIHS01_");
    for byte in digest {
        let _ = write!(hash, "{byte:02x}");
    }
    hash
}

/// The `ros2msg` text of `name` as rosbag2 stores it in an MCAP schema:
/// its own fields, then each referenced type after a line of 80 `=` and
/// `MSG: pkg/Name`, in the order a depth-first walk of the fields meets
/// them.
pub fn ros2msg_text(name: &str) -> String {
    let own = known(name);
    let mut out = fields_text(own);
    let mut seen = vec![own.name];
    let mut order = Vec::new();
    depth_first(own.name, &mut seen, &mut order);
    for nested in order {
        out.push_str(&"=".repeat(80));
        let _ = writeln!(out, "\nMSG: {}", short_name(nested));
        out.push_str(&fields_text(known(nested)));
    }
    out
}

fn depth_first(name: &'static str, seen: &mut Vec<&'static str>, order: &mut Vec<&'static str>) {
    for nested in known(name).fields.iter().filter_map(|f| f.ty.nested()) {
        if !seen.contains(&nested) {
            seen.push(nested);
            order.push(nested);
            depth_first(nested, seen, order);
        }
    }
}

fn fields_text(definition: &TypeDefinition) -> String {
    definition
        .fields
        .iter()
        .map(|f| format!("{} {}\n", f.ty.msg_text(), f.name))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// rmw_zenoh's design document (docs/design.md, "Topic and Service
    /// name mapping to Zenoh key expressions") shows the `chatter` topic's
    /// key: `0/chatter/std_msgs::msg::dds_::String_/RIHS01_df668c74...`.
    #[test]
    fn the_hash_of_std_msgs_string_is_the_one_rmw_zenoh_documents() {
        assert_eq!(
            rihs01(STRING),
            "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
        );
    }

    /// The values rosbags 0.11 (`Typestore.hash_rihs01` over its ROS 2
    /// Jazzy type store) computes; TFMessage's is also the one in the
    /// `@ros2_lv` liveliness tokens of Jazzy's tf2_ros publishers.
    #[test]
    fn the_hashes_of_the_published_types_are_those_ros_2_computes() {
        for (name, hash) in [
            (
                TF_MESSAGE,
                "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
            ),
            (
                POSE_STAMPED,
                "RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8",
            ),
            (
                WRENCH_STAMPED,
                "RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77",
            ),
            (
                PATH,
                "RIHS01_1957a5bb3cee5da65c4e52e52b65a93df227efce4c20f8458b36e73066ca334b",
            ),
            (
                FLOAT64_MULTI_ARRAY,
                "RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f",
            ),
        ] {
            assert_eq!(rihs01(name), hash, "{name}");
        }
    }

    #[test]
    fn referenced_types_are_every_nested_type_once_sorted_by_name() {
        let names: Vec<&str> = referenced(TF_MESSAGE).into_keys().collect();
        assert_eq!(
            names,
            [
                TIME,
                QUATERNION,
                TRANSFORM,
                TRANSFORM_STAMPED,
                VECTOR3,
                HEADER
            ]
        );
    }

    #[test]
    fn ros2msg_text_lists_each_nested_type_once_after_a_separator() {
        let text = ros2msg_text(POSE_STAMPED);
        assert!(
            text.starts_with("std_msgs/Header header\ngeometry_msgs/Pose pose\n"),
            "{text}"
        );
        for nested in [
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "geometry_msgs/Pose",
            "geometry_msgs/Point",
            "geometry_msgs/Quaternion",
        ] {
            assert_eq!(
                text.matches(&format!("\nMSG: {nested}\n")).count(),
                1,
                "{text}"
            );
        }
        assert!(text.contains("\nuint32 nanosec\n"), "{text}");
    }
}
