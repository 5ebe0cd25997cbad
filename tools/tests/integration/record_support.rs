//! Shared fixtures of the `record_*` tests: one valid message of every kind,
//! small helpers to write recordings in memory, and [`Watched`], a running
//! `softmesh` whose stderr a test can wait on (also used by `demo_smoke`).

#![allow(dead_code)]

use std::io::{BufRead, BufReader, Cursor, Read};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use softmesh_schema::{
    keys, ActuatorCycle, ActuatorSample, AnyMessage, BusCycle, BusHealth, BusState, ChainPose,
    ContactState, CycleEntry, DeviceCycle, FingerShape, FusedKind, GraspState, Health, InputRef,
    JointFrame, JointPose, JointWrench, MessageKind, Quality, ResistanceSample, SampleStatus,
    SegmentState, ShapeClass, ShapeEstimate, SourceId, Stamp, StreamHealth,
};
use softmesh_tools::record::Recorder;

pub const SITE: &str = "lab";
/// Receive time of the first fixture message, ns since the Unix epoch.
pub const T0_NS: u64 = 1_700_000_000_000_000_000;

pub fn stamp(source: &str, timestamp_ns: u64, sequence: u64) -> Stamp {
    Stamp::new(SourceId::new(source).unwrap(), timestamp_ns, sequence)
}

fn input(source: &str) -> InputRef {
    InputRef::from(&stamp(source, T0_NS - 1_000, 7))
}

/// Actuators a1 and a2 of joint `device` in one cycle.
fn joint_cycle(device: &str, t_ns: u64, seq: u64) -> ActuatorCycle {
    ActuatorCycle {
        samples: ["a1", "a2"]
            .iter()
            .enumerate()
            .map(|(i, sensor)| CycleEntry {
                sensor: (*sensor).to_owned(),
                sample: ActuatorSample {
                    stamp: stamp(&format!("{device}.{sensor}"), t_ns, seq),
                    pressure_pa: 10_000.0 * (i + 1) as f32,
                    range_m: 0.05,
                    status: SampleStatus::VALID,
                },
            })
            .collect(),
    }
}

/// One message of `kind`, stamped at `t_ns` with sequence `seq`.
pub fn message(kind: MessageKind, t_ns: u64, seq: u64) -> AnyMessage {
    match kind {
        MessageKind::ActuatorSample => ActuatorSample {
            stamp: stamp("j1.a1", t_ns, seq),
            pressure_pa: 20_000.0 + seq as f32,
            range_m: 0.0485,
            status: SampleStatus::INVALID_RANGE,
        }
        .into(),
        MessageKind::ActuatorCycle => joint_cycle("j1", t_ns, seq).into(),
        MessageKind::BusCycle => BusCycle {
            devices: ["j1", "j2"]
                .iter()
                .map(|device| DeviceCycle {
                    device: (*device).to_owned(),
                    cycle: joint_cycle(device, t_ns, seq),
                })
                .collect(),
        }
        .into(),
        MessageKind::ResistanceSample => ResistanceSample {
            stamp: stamp("finger-left", t_ns, seq),
            resistances_ohm: vec![120.5, 121.0, 119.75],
            pressure_pa: 15_000.0,
            status: SampleStatus::VALID,
        }
        .into(),
        MessageKind::JointPose => JointPose {
            calibration: softmesh_schema::CalibrationId::NONE,
            stamp: stamp("j1", t_ns, seq),
            inputs: vec![input("j1.a1"), input("j1.a2")],
            quality: Quality::Ok,
            length_m: 0.05,
            curvature_per_m: 3.4493,
            bend_rad: 0.17246,
            direction_rad: std::f64::consts::PI,
            position_m: [-0.004301, 0.0, 0.0497525],
            position_std_m: [0.0; 3],
            rotation: JointFrame::IDENTITY.rotation,
            arc_lengths_m: vec![0.055, 0.05, 0.045, 0.05],
        }
        .into(),
        MessageKind::JointWrench => JointWrench {
            calibration: softmesh_schema::CalibrationId::NONE,
            stamp: stamp("j1", t_ns, seq),
            inputs: vec![input("j1.a1")],
            quality: Quality::Degraded,
            force_z_n: -3.5,
            torque_x_nm: 0.01,
            torque_y_nm: -0.02,
            force_z_std_n: 0.0,
            torque_x_std_nm: 0.0,
            torque_y_std_nm: 0.0,
        }
        .into(),
        MessageKind::FingerShape => FingerShape {
            calibration: softmesh_schema::CalibrationId::NONE,
            stamp: stamp("finger-left", t_ns, seq),
            inputs: vec![input("finger-left")],
            quality: Quality::Ok,
            segments: vec![
                SegmentState {
                    pressure_curvature_per_m: 10.0,
                    resistance_curvature_per_m: 9.5,
                    delta_curvature_per_m: 0.5,
                    held_back: false,
                };
                3
            ],
            centreline_m: vec![[0.0, 0.0], [0.001, 0.02], [0.004, 0.04]],
            tip_m: [0.004, 0.04],
        }
        .into(),
        MessageKind::ContactState => ContactState {
            calibration: softmesh_schema::CalibrationId::NONE,
            stamp: stamp("finger-left", t_ns, seq),
            inputs: vec![],
            quality: Quality::Invalid,
            segments_held_back: vec![false, true, true],
            delta_curvature_per_m: vec![0.1, 4.0, 5.5],
            contact_segment: Some(2),
            contact_position_m: Some(0.09),
        }
        .into(),
        MessageKind::GraspState => GraspState {
            calibration: softmesh_schema::CalibrationId::NONE,
            stamp: stamp("gripper", t_ns, seq),
            inputs: vec![input("finger-left"), input("finger-right")],
            quality: Quality::Ok,
            contact: true,
            fingers_in_contact: vec![true, true],
            size_m: if seq.is_multiple_of(2) {
                Some(0.042)
            } else {
                None
            },
            shape: seq.is_multiple_of(2).then_some(ShapeEstimate {
                class: ShapeClass::Square,
                confidence: 0.8,
            }),
        }
        .into(),
        MessageKind::ChainPose => ChainPose {
            calibration: softmesh_schema::CalibrationId::NONE,
            stamp: stamp("arm", t_ns, seq),
            inputs: vec![input("j1"), input("j2")],
            quality: Quality::Ok,
            joints: vec![JointFrame::IDENTITY, JointFrame::IDENTITY],
            tip: JointFrame {
                position_m: [0.0, 0.01, 0.1],
                rotation: JointFrame::IDENTITY.rotation,
            },
        }
        .into(),
        MessageKind::Health => Health {
            stamp: stamp("edge-1", t_ns, seq),
            node: "edge-1".into(),
            uptime_s: 12.5,
            streams: vec![StreamHealth {
                name: "j1.a1".into(),
                rate_hz: 100.0,
                good: 1250,
                bad: 2,
            }],
            buses: vec![BusHealth {
                interface: "can0".into(),
                state: BusState::ErrorActive,
                error_frames: 1,
                bus_off: 0,
                error_passive: 0,
                arbitration_lost: 3,
                controller_overflow: 0,
            }],
        }
        .into(),
        MessageKind::DeviceDescription => softmesh_schema::DeviceDescription {
            stamp: stamp("edge-1", t_ns, seq),
            device: "j1".into(),
            kind: softmesh_schema::DescribedKind::Joint,
            sensors: ["a1", "a2", "a3", "a4"].map(String::from).to_vec(),
            joint: Some(softmesh_schema::JointGeometry {
                pitch_diameter_m: 0.058,
                plate_offset_m: 0.01,
                parent: None,
                chain: Some("arm".into()),
            }),
            gripper: None,
        }
        .into(),
    }
}

/// The key a message of `kind` is published on.
pub fn topic(kind: MessageKind) -> String {
    let key = match kind {
        MessageKind::ActuatorSample => keys::raw(SITE, "j1", "a1"),
        MessageKind::ResistanceSample => keys::raw(SITE, "finger-left", "strain"),
        MessageKind::ActuatorCycle => keys::raw_cycle(SITE, "j1"),
        MessageKind::BusCycle => keys::bus_cycle(SITE, "edge-1"),
        MessageKind::JointPose => keys::fused(SITE, "j1", FusedKind::Pose),
        MessageKind::JointWrench => keys::fused(SITE, "j1", FusedKind::Wrench),
        MessageKind::FingerShape => keys::fused(SITE, "finger-left", FusedKind::Shape),
        MessageKind::ContactState => keys::fused(SITE, "finger-left", FusedKind::Contact),
        MessageKind::GraspState => keys::fused(SITE, "gripper", FusedKind::Grasp),
        MessageKind::ChainPose => keys::fused(SITE, "arm", FusedKind::Chain),
        MessageKind::Health => keys::health(SITE, "edge-1"),
        MessageKind::DeviceDescription => keys::device(SITE, "j1"),
    };
    key.unwrap().into_string()
}

/// `(topic, receive time, message)` for `rounds` rounds of every kind,
/// 1 ms apart.
pub fn every_kind(rounds: u64) -> Vec<(String, u64, AnyMessage)> {
    let mut out = Vec::new();
    for round in 0..rounds {
        for (i, kind) in MessageKind::ALL.into_iter().enumerate() {
            let n = round * MessageKind::ALL.len() as u64 + i as u64;
            let received = T0_NS + n * 1_000_000;
            out.push((topic(kind), received, message(kind, received - 500, round)));
        }
    }
    out
}

/// Records `messages` into an in-memory MCAP file and finishes it.
pub fn record_in_memory(messages: &[(String, u64, AnyMessage)]) -> Vec<u8> {
    let mut recorder = Recorder::new(Cursor::new(Vec::new())).unwrap();
    for (topic, received, message) in messages {
        recorder.record(topic, *received, message).unwrap();
    }
    recorder.finish().unwrap().0.into_inner()
}

/// A running `softmesh` command: its stderr is read line by line as it is
/// written (and kept, for failure messages), its stdout collected; killed if
/// dropped while still running, so a failing test leaves no process behind.
pub struct Watched {
    child: Child,
    lines: Receiver<String>,
    stderr: String,
    stdout: Option<JoinHandle<Vec<u8>>>,
}

/// How a [`Watched`] command ended.
pub struct Exited {
    pub status: ExitStatus,
    pub stdout: Vec<u8>,
    pub stderr: String,
}

/// Why no further stderr line came.
enum NoLine {
    Deadline,
    Closed,
}

impl Watched {
    /// Starts `softmesh` with `args`.
    pub fn spawn(args: &[&str]) -> Self {
        let mut child = Command::new(env!("CARGO_BIN_EXE_softmesh"))
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("softmesh starts");
        let stderr = child.stderr.take().unwrap();
        let (sender, lines) = mpsc::channel();
        std::thread::spawn(move || {
            let mut reader = BufReader::new(stderr);
            let mut line = Vec::new();
            while matches!(reader.read_until(b'\n', &mut line), Ok(n) if n > 0) {
                let text = String::from_utf8_lossy(&line);
                if sender.send(text.trim_end().to_owned()).is_err() {
                    return;
                }
                line.clear();
            }
        });
        let mut stdout = child.stdout.take().unwrap();
        let stdout = std::thread::spawn(move || {
            let mut bytes = Vec::new();
            let _ = stdout.read_to_end(&mut bytes);
            bytes
        });
        Self {
            child,
            lines,
            stderr: String::new(),
            stdout: Some(stdout),
        }
    }

    fn next_line(&mut self, deadline: Instant) -> Result<String, NoLine> {
        let left = deadline.saturating_duration_since(Instant::now());
        match self.lines.recv_timeout(left) {
            Ok(line) => {
                self.stderr.push_str(&line);
                self.stderr.push('\n');
                Ok(line)
            }
            Err(RecvTimeoutError::Timeout) => Err(NoLine::Deadline),
            Err(RecvTimeoutError::Disconnected) => Err(NoLine::Closed),
        }
    }

    /// Waits until a stderr line satisfies `wanted`: `false` if `timeout`
    /// passes or the command exits first.
    pub fn wait_for_line(
        &mut self,
        timeout: Duration,
        mut wanted: impl FnMut(&str) -> bool,
    ) -> bool {
        let deadline = Instant::now() + timeout;
        while let Ok(line) = self.next_line(deadline) {
            if wanted(&line) {
                return true;
            }
        }
        false
    }

    /// Stderr so far.
    pub fn stderr(&self) -> &str {
        &self.stderr
    }

    /// Ctrl-C (SIGINT), unless the command has exited already.
    pub fn interrupt(&mut self) {
        if let Ok(Some(_)) = self.child.try_wait() {
            return;
        }
        let pid = self.child.id().to_string();
        let status = Command::new("kill")
            .args(["-INT", &pid])
            .status()
            .expect("kill runs");
        assert!(status.success(), "kill -INT {pid} failed");
    }

    /// Waits for the command to exit, at most `timeout` (then it is killed
    /// and this panics).
    pub fn wait(mut self, timeout: Duration) -> Exited {
        let deadline = Instant::now() + timeout;
        loop {
            match self.next_line(deadline) {
                Ok(_) => {}
                Err(NoLine::Closed) => break,
                Err(NoLine::Deadline) => panic!(
                    "softmesh did not exit within {timeout:?}; stderr so far:\n{}",
                    self.stderr
                ),
            }
        }
        let status = self.child.wait().expect("softmesh is waited for");
        let stdout = self.stdout.take().unwrap().join().unwrap();
        Exited {
            status,
            stdout,
            stderr: std::mem::take(&mut self.stderr),
        }
    }
}

impl Drop for Watched {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// A loopback endpoint nothing listens on right now.
pub fn free_endpoint() -> String {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    format!("tcp/127.0.0.1:{port}")
}
