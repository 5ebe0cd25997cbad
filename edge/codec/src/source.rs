//! The one abstraction every input implements.

use std::future::Future;

use softmesh_schema::{ActuatorSample, BusState, ResistanceSample};

/// A device name in a key expression (`softmesh/<site>/raw/<device>/<sensor>`),
/// e.g. a joint `j1` or the gripper `gripper`.
pub type DeviceName = String;
/// A sensor name within a device, e.g. actuator `a1` or finger `finger_a`.
pub type SensorName = String;

/// Something a source observed.
#[derive(Debug, Clone, PartialEq)]
pub enum SourceEvent {
    /// One decoded actuator sample (pressure + laser range).
    Actuator {
        device: DeviceName,
        sensor: SensorName,
        sample: ActuatorSample,
    },
    /// One decoded finger sample (segment resistances + finger pressure).
    Resistance {
        device: DeviceName,
        sensor: SensorName,
        sample: ResistanceSample,
    },
    /// Ground truth from the simulated robot.
    Truth(TruthEvent),
    /// Bad input that was skipped: counted and reported, never fatal.
    Fault(Fault),
    /// CAN controller state or an error frame.
    Bus(BusEvent),
}

/// Ground truth published by the simulator on `softmesh/<site>/truth/<device>/<what>`.
#[derive(Debug, Clone, PartialEq)]
pub struct TruthEvent {
    pub device: DeviceName,
    pub message: TruthMessage,
}

/// The true state, in the same message types the fusion process publishes,
/// so estimates and truth compare field by field.
#[derive(Debug, Clone, PartialEq)]
pub enum TruthMessage {
    Pose(softmesh_schema::JointPose),
    Wrench(softmesh_schema::JointWrench),
    Shape(softmesh_schema::FingerShape),
    /// Which segments a finger's contact holds back and where it touches.
    Contact(softmesh_schema::ContactState),
    Grasp(softmesh_schema::GraspState),
    Chain(softmesh_schema::ChainPose),
}

impl TruthMessage {
    /// The `<what>` part of the truth key (same names as the fused kinds).
    pub fn kind(&self) -> softmesh_schema::FusedKind {
        use softmesh_schema::FusedKind;
        match self {
            TruthMessage::Pose(_) => FusedKind::Pose,
            TruthMessage::Wrench(_) => FusedKind::Wrench,
            TruthMessage::Shape(_) => FusedKind::Shape,
            TruthMessage::Contact(_) => FusedKind::Contact,
            TruthMessage::Grasp(_) => FusedKind::Grasp,
            TruthMessage::Chain(_) => FusedKind::Chain,
        }
    }
}

/// Bad input a source skipped.
#[derive(Debug, Clone, PartialEq)]
pub struct Fault {
    /// The stream it came from (interface, port or file name).
    pub stream: String,
    /// Which sample stream(s) of that input it concerns, for health.
    pub origin: FaultOrigin,
    pub kind: FaultKind,
    /// Line number in a log file or serial stream (1-based), where known.
    pub line: Option<u64>,
    /// What was wrong, for the log.
    pub detail: String,
}

impl Fault {
    /// The names health counts this fault under: `<device>/<sensor>` of
    /// each sample stream it concerns, else `<stream>/<board>` for a board
    /// that maps to no sample stream, else the input's `stream`.
    pub fn origin_names(&self) -> Vec<String> {
        match &self.origin {
            FaultOrigin::Stream => vec![self.stream.clone()],
            FaultOrigin::Board(board) => vec![format!("{}/{board}", self.stream)],
            FaultOrigin::Sensors(sensors) => sensors
                .iter()
                .map(|(device, sensor)| format!("{device}/{sensor}"))
                .collect(),
        }
    }
}

/// What a [`Fault`] concerns beyond its input (see [`Fault::origin_names`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FaultOrigin {
    /// The input as a whole: a line that fits no row, a lost port, a frame
    /// of no board.
    Stream,
    /// A board on the input that maps to no sample stream, e.g. `node3`
    /// (CAN node 3, not in the mapping).
    Board(String),
    /// The `(device, sensor)` streams the bad input was for, e.g. the
    /// finger whose segment column saturated (every finger sharing a bad
    /// pressure column).
    Sensors(Vec<(DeviceName, SensorName)>),
}

/// Kinds of bad input, each counted separately in health.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum FaultKind {
    /// A line that is not in the expected format.
    MalformedLine,
    /// A CAN frame whose id maps to no configured node.
    UnknownFrameId,
    /// A CAN frame of the wrong length or type.
    BadFrame,
    /// A field that does not parse or is outside its range.
    InvalidValue,
    /// A row with the wrong number of columns.
    ColumnCount,
    /// A new header row in the middle of a stream.
    HeaderChange,
    /// A row before any header was seen.
    MissingHeader,
    /// The device went away (the source keeps trying).
    Disconnected,
    /// The device came back.
    Reconnected,
    /// A gap in the board's sequence counter (frames lost on the way).
    SequenceGap,
    /// A serial row whose board clock (`t_ms`) was rejected: the row was
    /// kept and stamped with its receive time.
    ClockOutlier,
    /// A serial board's clock restarted on a new timeline (reset without a
    /// new header): the clock offset estimate was re-based.
    ClockRebase,
}

impl FaultKind {
    /// Every kind, in a stable order.
    pub const ALL: [FaultKind; 12] = [
        FaultKind::MalformedLine,
        FaultKind::UnknownFrameId,
        FaultKind::BadFrame,
        FaultKind::InvalidValue,
        FaultKind::ColumnCount,
        FaultKind::HeaderChange,
        FaultKind::MissingHeader,
        FaultKind::Disconnected,
        FaultKind::Reconnected,
        FaultKind::SequenceGap,
        FaultKind::ClockOutlier,
        FaultKind::ClockRebase,
    ];

    /// Stable snake_case name, used in logs and health stream names.
    pub fn as_str(self) -> &'static str {
        match self {
            FaultKind::MalformedLine => "malformed_line",
            FaultKind::UnknownFrameId => "unknown_frame_id",
            FaultKind::BadFrame => "bad_frame",
            FaultKind::InvalidValue => "invalid_value",
            FaultKind::ColumnCount => "column_count",
            FaultKind::HeaderChange => "header_change",
            FaultKind::MissingHeader => "missing_header",
            FaultKind::Disconnected => "disconnected",
            FaultKind::Reconnected => "reconnected",
            FaultKind::SequenceGap => "sequence_gap",
            FaultKind::ClockOutlier => "clock_outlier",
            FaultKind::ClockRebase => "clock_rebase",
        }
    }
}

/// Events of a CAN bus.
#[derive(Debug, Clone, PartialEq)]
pub enum BusEvent {
    /// The controller changed state (error-active, error-passive, bus-off).
    State { interface: String, state: BusState },
    /// An error frame of the given kind was received.
    ErrorFrame {
        interface: String,
        kind: CanErrorKind,
    },
}

/// Error-frame classes counted in health.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CanErrorKind {
    BusOff,
    ErrorPassive,
    LostArbitration,
    ControllerOverflow,
    Other,
}

/// What a source is, for logs and the liveliness token.
#[derive(Debug, Clone, PartialEq)]
pub struct SourceInfo {
    /// Human-readable, e.g. `candump replay of run1.log` or `serial /dev/ttyACM0`.
    pub name: String,
    /// The (device, sensor) pairs it produces actuator samples for.
    pub actuator_streams: Vec<(DeviceName, SensorName)>,
    /// The (device, sensor) pairs it produces finger (resistance) samples for.
    pub finger_streams: Vec<(DeviceName, SensorName)>,
}

impl SourceInfo {
    /// Every (device, sensor) pair it produces samples for.
    pub fn streams(&self) -> impl Iterator<Item = &(DeviceName, SensorName)> {
        self.actuator_streams.iter().chain(&self.finger_streams)
    }
}

/// Why a source stopped. Bad input is never a `SourceError` (it is a
/// [`Fault`] event); this is for sources that cannot run at all.
#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    /// The platform lacks what the source needs (e.g. no SocketCAN).
    #[error("{0}")]
    Unsupported(String),
    /// Opening or reading the device or file failed for good.
    #[error("{what}: {source}")]
    Io {
        what: String,
        #[source]
        source: std::io::Error,
    },
    /// The source's configuration is unusable.
    #[error("invalid source configuration: {0}")]
    Config(String),
}

/// One input of an edge agent.
///
/// A source is polled for events; it waits (asynchronously) until it has at
/// least one, appends them to `out` and returns `Ok(true)`, or returns
/// `Ok(false)` once it has ended for good (a replay at the end of its file).
/// Bad input is reported as [`SourceEvent::Fault`] and the source goes on.
pub trait Source: Send {
    /// What this source is.
    fn info(&self) -> SourceInfo;

    /// Waits for the next events and appends them to `out`.
    fn next_events(
        &mut self,
        out: &mut Vec<SourceEvent>,
    ) -> impl Future<Output = Result<bool, SourceError>> + Send;
}
