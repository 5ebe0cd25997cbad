//! One-line human-readable renderings of schema messages, for `watch`,
//! `query` and the demo's live view.

use softmesh_schema::codec::AnyMessage;
use softmesh_schema::{Quality, ShapeClass};

fn quality(q: Quality) -> &'static str {
    match q {
        Quality::Ok => "ok",
        Quality::Degraded => "DEGRADED",
        Quality::Invalid => "INVALID",
    }
}

/// The shape class's name.
pub fn class_name(class: ShapeClass) -> &'static str {
    match class {
        ShapeClass::Circle => "circle",
        ShapeClass::Triangle => "triangle",
        ShapeClass::Square => "square",
    }
}

fn mm(v: f64) -> String {
    format!("{:+.1}", v * 1e3)
}

fn flags(values: &[bool]) -> String {
    values.iter().map(|&c| if c { '#' } else { '.' }).collect()
}

/// A short line describing the message.
pub fn describe(message: &AnyMessage) -> String {
    match message {
        AnyMessage::ActuatorSample(m) => format!(
            "pressure {:.2} kPa  chord {:.2} mm  status {}  seq {}",
            m.pressure_pa * 1e-3,
            m.range_m * 1e3,
            m.status,
            m.stamp.sequence
        ),
        AnyMessage::ActuatorCycle(m) => format!(
            "cycle of {}: {}",
            m.samples.len(),
            m.samples
                .iter()
                .map(|e| format!(
                    "{} {:.2} kPa {:.2} mm",
                    e.sensor,
                    e.sample.pressure_pa * 1e-3,
                    e.sample.range_m * 1e3
                ))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        AnyMessage::BusCycle(m) => format!(
            "bus cycle of {} joints, {} samples: {}",
            m.devices.len(),
            m.sample_count(),
            m.devices
                .iter()
                .map(|d| d.device.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ),
        AnyMessage::ResistanceSample(m) => format!(
            "R [{}] Ω  pressure {:.2} kPa  seq {}",
            m.resistances_ohm
                .iter()
                .map(|r| format!("{r:.4}"))
                .collect::<Vec<_>>()
                .join(", "),
            m.pressure_pa * 1e-3,
            m.stamp.sequence
        ),
        AnyMessage::JointPose(m) => format!(
            "p = ({}, {}, {}) mm  bend {:.2}°  dir {:.1}°  L {:.2} mm  [{}]",
            mm(m.position_m[0]),
            mm(m.position_m[1]),
            mm(m.position_m[2]),
            m.bend_rad.to_degrees(),
            m.direction_rad.to_degrees(),
            m.length_m * 1e3,
            quality(m.quality)
        ),
        AnyMessage::JointWrench(m) => format!(
            "Fz {:+.3} N  Tx {:+.4} N·m  Ty {:+.4} N·m  [{}]",
            m.force_z_n,
            m.torque_x_nm,
            m.torque_y_nm,
            quality(m.quality)
        ),
        AnyMessage::FingerShape(m) => format!(
            "κr [{}] 1/m  contact {}  tip ({}, {}) mm  [{}]",
            m.segments
                .iter()
                .map(|s| format!("{:.2}", s.resistance_curvature_per_m))
                .collect::<Vec<_>>()
                .join(", "),
            flags(&m.segments.iter().map(|s| s.held_back).collect::<Vec<_>>()),
            mm(m.tip_m[0]),
            mm(m.tip_m[1]),
            quality(m.quality)
        ),
        AnyMessage::ContactState(m) => format!(
            "contact {}  Δκ [{}] 1/m",
            flags(&m.segments_held_back),
            m.delta_curvature_per_m
                .iter()
                .map(|d| format!("{d:+.2}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        AnyMessage::GraspState(m) => format!(
            "contact {} ({})  size {}  class {}  [{}]",
            if m.contact { "yes" } else { "no" },
            flags(&m.fingers_in_contact),
            m.size_m
                .map(|s| format!("{:.1} mm", s * 1e3))
                .unwrap_or_else(|| "-".into()),
            m.shape
                .as_ref()
                .map(|s| format!("{} ({:.0} %)", class_name(s.class), s.confidence * 100.0))
                .unwrap_or_else(|| "-".into()),
            quality(m.quality)
        ),
        AnyMessage::ChainPose(m) => format!(
            "tip ({}, {}, {}) mm  {} joints  [{}]",
            mm(m.tip.position_m[0]),
            mm(m.tip.position_m[1]),
            mm(m.tip.position_m[2]),
            m.joints.len(),
            quality(m.quality)
        ),
        AnyMessage::Health(m) => {
            let bad: u64 = m.streams.iter().map(|s| s.bad).sum();
            format!(
                "node {}  up {:.0} s  {} streams  {} bad  {} buses",
                m.node,
                m.uptime_s,
                m.streams.len(),
                bad,
                m.buses.len()
            )
        }
        AnyMessage::DeviceDescription(m) => {
            let geometry = match (&m.joint, &m.gripper) {
                (Some(j), _) => format!(
                    "pitch Ø {:.1} mm  plate {:.1} mm  parent {}{}",
                    j.pitch_diameter_m * 1e3,
                    j.plate_offset_m * 1e3,
                    j.parent.as_deref().unwrap_or("-"),
                    j.chain
                        .as_deref()
                        .map(|c| format!("  chain {c}"))
                        .unwrap_or_default()
                ),
                (None, Some(g)) => format!("{} segments per finger", g.finger_segments),
                (None, None) => String::new(),
            };
            format!(
                "{} {}  sensors [{}]  {geometry}  tag {}",
                m.kind.as_str(),
                m.device,
                m.sensors.join(", "),
                m.tag()
            )
        }
    }
}
