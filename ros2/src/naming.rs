//! ROS 2 names for softmesh's devices: topics under a namespace, frame ids
//! for tf2 (REP 103: metres, right-handed, the frames softmesh's own
//! messages are in).
//!
//! A softmesh device name may hold `.` (a gripper's finger,
//! `gripper.finger_a`) and `-`, which ROS 2 names do not: in topics `.`
//! becomes a namespace level (`gripper/finger_a`) and `-` an `_`; in frame
//! ids both become `_`. A name token starting with a digit gets a `d` in
//! front (ROS 2 tokens start with a letter or `_`, and `_` would hide it).

/// Why a namespace was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("ROS 2 namespace {0:?}: give `/` or `/token[/token...]`, each token letters, digits and `_`, not starting with a digit")]
pub struct BadNamespace(pub String);

/// Why a frame prefix was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("ROS 2 frame prefix {0:?}: letters, digits and `_` only")]
pub struct BadFramePrefix(pub String);

/// The topic tree: [`Naming::topic`] and [`Naming::frame`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Naming {
    namespace: String,
    frame_prefix: String,
}

/// tf2's topic of moving frames.
pub const TF_TOPIC: &str = "/tf";

impl Naming {
    /// Topics under `namespace` (`/` or `/a/b`), frame ids starting with
    /// `frame_prefix` (may be empty).
    pub fn new(namespace: &str, frame_prefix: &str) -> Result<Self, NameError> {
        if !valid_namespace(namespace) {
            return Err(BadNamespace(namespace.to_owned()).into());
        }
        if !frame_prefix
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_')
        {
            return Err(BadFramePrefix(frame_prefix.to_owned()).into());
        }
        Ok(Self {
            namespace: namespace.trim_end_matches('/').to_owned(),
            frame_prefix: frame_prefix.to_owned(),
        })
    }

    /// The default tree of a site: topics under `/softmesh/<site>`, frame
    /// ids without a prefix.
    pub fn for_site(site: &str) -> Self {
        Self {
            namespace: format!("/softmesh/{}", token(site)),
            frame_prefix: String::new(),
        }
    }

    /// The namespace topics are under (`""` for the root).
    pub fn namespace(&self) -> &str {
        &self.namespace
    }

    /// `<namespace>/<device as ROS names>/<leaf>`.
    pub fn topic(&self, device: &str, leaf: &str) -> String {
        let device: Vec<String> = device.split('.').map(token).collect();
        format!("{}/{}/{leaf}", self.namespace, device.join("/"))
    }

    /// `<prefix><device as one token>_<leaf>`.
    pub fn frame(&self, device: &str, leaf: &str) -> String {
        format!("{}{}_{leaf}", self.frame_prefix, token(device))
    }
}

/// Why a naming was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NameError {
    #[error(transparent)]
    Namespace(#[from] BadNamespace),
    #[error(transparent)]
    FramePrefix(#[from] BadFramePrefix),
}

/// `text` as one ROS 2 name token (a node name, a topic level).
pub fn token(text: &str) -> String {
    let mut out: String = text
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if out.is_empty() || out.starts_with(|c: char| c.is_ascii_digit()) {
        out.insert(0, 'd');
    }
    out
}

/// Whether `t` is a ROS 2 name token as it is.
pub fn valid_token(t: &str) -> bool {
    !t.is_empty()
        && !t.starts_with(|c: char| c.is_ascii_digit())
        && t.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

fn valid_namespace(namespace: &str) -> bool {
    if namespace == "/" {
        return true;
    }
    match namespace.strip_prefix('/') {
        Some(rest) => rest.split('/').all(valid_token),
        None => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_finger_device_becomes_a_namespace_level_in_topics_and_one_token_in_frames() {
        let naming = Naming::for_site("lab");
        assert_eq!(
            naming.topic("gripper.finger_a", "contact"),
            "/softmesh/lab/gripper/finger_a/contact"
        );
        assert_eq!(
            naming.frame("gripper.finger_a", "base"),
            "gripper_finger_a_base"
        );
    }

    #[test]
    fn characters_ros_refuses_become_underscores_and_digits_get_a_letter_first() {
        let naming = Naming::new("/", "r1_").unwrap();
        assert_eq!(naming.topic("arm-2", "tip"), "/arm_2/tip");
        assert_eq!(naming.topic("7dof", "tip"), "/d7dof/tip");
        assert_eq!(naming.frame("arm-2", "base"), "r1_arm_2_base");
    }

    #[test]
    fn namespaces_that_are_not_ros_names_are_refused() {
        for bad in ["", "softmesh", "/a//b", "/1a", "/a-b", "/a/"] {
            assert!(Naming::new(bad, "").is_err(), "{bad:?}");
        }
        assert_eq!(
            Naming::new("/robots/left", "").unwrap().topic("j1", "pose"),
            "/robots/left/j1/pose"
        );
        assert!(Naming::new("/", "a.b").is_err());
    }
}
