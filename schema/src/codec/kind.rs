//! Stable message kind codes (byte 1 of every binary message).

use std::fmt;

/// Which message follows the header. Codes are part of the wire format and
/// never change; new kinds get new codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum MessageKind {
    /// [`crate::ActuatorSample`].
    ActuatorSample = 1,
    /// [`crate::ResistanceSample`].
    ResistanceSample = 2,
    /// [`crate::ActuatorCycle`].
    ActuatorCycle = 3,
    /// [`crate::BusCycle`].
    BusCycle = 4,
    /// [`crate::JointPose`].
    JointPose = 16,
    /// [`crate::JointWrench`].
    JointWrench = 17,
    /// [`crate::FingerShape`].
    FingerShape = 18,
    /// [`crate::ContactState`].
    ContactState = 19,
    /// [`crate::GraspState`].
    GraspState = 20,
    /// [`crate::ChainPose`].
    ChainPose = 21,
    /// [`crate::Health`].
    Health = 32,
    /// [`crate::DeviceDescription`].
    DeviceDescription = 48,
}

impl MessageKind {
    /// Every kind, in code order.
    pub const ALL: [Self; 12] = [
        Self::ActuatorSample,
        Self::ResistanceSample,
        Self::ActuatorCycle,
        Self::BusCycle,
        Self::JointPose,
        Self::JointWrench,
        Self::FingerShape,
        Self::ContactState,
        Self::GraspState,
        Self::ChainPose,
        Self::Health,
        Self::DeviceDescription,
    ];

    /// Whether messages of this kind carry raw sensor samples (what an
    /// edge agent publishes), as opposed to fused estimates or health.
    pub const fn carries_raw_samples(self) -> bool {
        (self as u8) < Self::JointPose.code()
    }

    /// The wire code.
    pub const fn code(self) -> u8 {
        self as u8
    }

    /// The kind with wire code `code`, if any.
    pub const fn from_code(code: u8) -> Option<Self> {
        Some(match code {
            1 => Self::ActuatorSample,
            2 => Self::ResistanceSample,
            3 => Self::ActuatorCycle,
            4 => Self::BusCycle,
            16 => Self::JointPose,
            17 => Self::JointWrench,
            18 => Self::FingerShape,
            19 => Self::ContactState,
            20 => Self::GraspState,
            21 => Self::ChainPose,
            32 => Self::Health,
            48 => Self::DeviceDescription,
            _ => return None,
        })
    }

    /// Schema name, e.g. `"softmesh.ActuatorSample"`.
    pub const fn schema_name(self) -> &'static str {
        match self {
            Self::ActuatorSample => "softmesh.ActuatorSample",
            Self::ResistanceSample => "softmesh.ResistanceSample",
            Self::ActuatorCycle => "softmesh.ActuatorCycle",
            Self::BusCycle => "softmesh.BusCycle",
            Self::JointPose => "softmesh.JointPose",
            Self::JointWrench => "softmesh.JointWrench",
            Self::FingerShape => "softmesh.FingerShape",
            Self::ContactState => "softmesh.ContactState",
            Self::GraspState => "softmesh.GraspState",
            Self::ChainPose => "softmesh.ChainPose",
            Self::Health => "softmesh.Health",
            Self::DeviceDescription => "softmesh.DeviceDescription",
        }
    }

    /// The kind whose schema name is `name`, if any.
    pub fn from_schema_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.schema_name() == name)
    }
}

impl fmt::Display for MessageKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.schema_name())
    }
}

impl From<MessageKind> for u8 {
    fn from(kind: MessageKind) -> u8 {
        kind.code()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_sample_kinds_carry_raw_samples() {
        let raw: Vec<MessageKind> = MessageKind::ALL
            .into_iter()
            .filter(|k| k.carries_raw_samples())
            .collect();
        assert_eq!(
            raw,
            [
                MessageKind::ActuatorSample,
                MessageKind::ResistanceSample,
                MessageKind::ActuatorCycle,
                MessageKind::BusCycle
            ]
        );
    }

    #[test]
    fn kind_codes_are_the_documented_stable_values() {
        let codes: Vec<u8> = MessageKind::ALL.iter().map(|k| k.code()).collect();
        assert_eq!(codes, [1, 2, 3, 4, 16, 17, 18, 19, 20, 21, 32, 48]);
    }

    #[test]
    fn from_code_inverts_code_and_rejects_everything_else() {
        for code in 0..=u8::MAX {
            match MessageKind::from_code(code) {
                Some(kind) => assert_eq!(kind.code(), code),
                None => assert!(!MessageKind::ALL.iter().any(|k| k.code() == code)),
            }
        }
    }

    #[test]
    fn schema_names_are_unique_and_round_trip() {
        for kind in MessageKind::ALL {
            assert_eq!(
                MessageKind::from_schema_name(kind.schema_name()),
                Some(kind)
            );
        }
        assert_eq!(MessageKind::from_schema_name("softmesh.Nope"), None);
    }

    #[test]
    fn wire_md_lists_every_kind_with_its_code_and_schema_name() {
        let wire = include_str!("../../WIRE.md");
        for kind in MessageKind::ALL {
            let name = kind.schema_name();
            let short = name.trim_start_matches("softmesh.");
            let row = format!("| {:<4} | `{short}`", kind.code());
            assert!(
                wire.lines()
                    .any(|l| l.starts_with(&row) && l.contains(&format!("`{name}`"))),
                "schema/WIRE.md's kind table has no row {row} ... `{name}`"
            );
        }
    }
}
