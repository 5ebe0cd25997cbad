//! Shared builders for the engine tests.
#![allow(dead_code)]

use softmesh_fusion::engine_config::{parse_engine_config, ResolvedEngineConfig};
use softmesh_fusion::model::finger::{pressure_arc, resistance_ratio_from_stretch};
use softmesh_fusion::model::ModelCalibration;
use softmesh_fusion::{FusedMessage, FusedOutput, FusionEngine, Ingest};
use softmesh_schema::{
    ActuatorSample, FusedKind, JointPose, ResistanceSample, SampleStatus, SourceId, Stamp,
};

pub const MS: u64 = 1_000_000;
/// A wall-clock start so timestamps look real.
pub const T0: u64 = 1_700_000_000_000_000_000;

pub const ONE_JOINT: &str = "[[joints]]\ndevice = \"j1\"\n";
pub const TWO_JOINT_CHAIN: &str = "[[joints]]\ndevice = \"j1\"\n[[joints]]\ndevice = \"j2\"\n\
    [[chains]]\ndevice = \"arm\"\njoints = [\"j1\", \"j2\"]\n";
/// `ONE_JOINT` estimated sample by sample (no Kalman filtering of chords
/// and pressures, no lag compensation), for tests that check the models'
/// exact answer to each set of readings.
pub const ONE_JOINT_SAMPLE_BY_SAMPLE: &str =
    "joint_estimator = \"derivative\"\npressure_lag_s = 0\n[[joints]]\ndevice = \"j1\"\n";
pub const GRIPPER: &str = "[[grippers]]\ndevice = \"gripper\"\n";

pub fn config(text: &str) -> ResolvedEngineConfig {
    parse_engine_config(text, &ModelCalibration::default()).expect("test config resolves")
}

pub fn engine(text: &str) -> FusionEngine {
    FusionEngine::new(config(text), ModelCalibration::default()).expect("engine builds")
}

pub fn actuator(
    source: &str,
    t_ns: u64,
    sequence: u64,
    pressure_pa: f32,
    range_m: f32,
) -> ActuatorSample {
    ActuatorSample {
        stamp: Stamp::new(SourceId::new(source).unwrap(), t_ns, sequence),
        pressure_pa,
        range_m,
        status: SampleStatus::VALID,
    }
}

/// Feeds one sample per actuator of `device` (sensors a1..a4, sources
/// `<device>.aN`) at `t_ns` with sequence `sequence`; returns the verdicts.
pub fn feed_set(
    engine: &mut FusionEngine,
    device: &str,
    t_ns: u64,
    sequence: u64,
    chords: [f32; 4],
    pressures: [f32; 4],
) -> Vec<Ingest> {
    (0..4)
        .map(|i| {
            let sensor = format!("a{}", i + 1);
            let sample = actuator(
                &format!("{device}.{sensor}"),
                t_ns,
                sequence,
                pressures[i],
                chords[i],
            );
            engine.ingest_actuator(device, &sensor, &sample)
        })
        .collect()
}

pub fn poll(engine: &mut FusionEngine, now_ns: u64) -> Vec<FusedOutput> {
    let mut out = Vec::new();
    engine.poll(now_ns, &mut out);
    out
}

pub fn poses(outputs: &[FusedOutput], device: &str) -> Vec<JointPose> {
    outputs
        .iter()
        .filter(|o| o.device == device)
        .filter_map(|o| match &o.message {
            FusedMessage::Pose(p) => Some(p.clone()),
            _ => None,
        })
        .collect()
}

pub fn of_kind<'a>(
    outputs: &'a [FusedOutput],
    device: &str,
    kind: FusedKind,
) -> Vec<&'a FusedMessage> {
    outputs
        .iter()
        .filter(|o| o.device == device && o.message.kind() == kind)
        .map(|o| &o.message)
        .collect()
}

/// Segment resistances of a finger at `pressure_pa` whose segments bend
/// `share` of the free-bending angle (1: free, no contact; < 1: held back).
pub fn finger_resistances(pressure_pa: f64, share: f64) -> Vec<f32> {
    let cal = ModelCalibration::default().finger;
    let free = pressure_arc(pressure_pa, &cal).unwrap();
    let l0 = cal.segment_rest_length_m();
    cal.segments
        .iter()
        .map(|seg| {
            // The sensor's length: the bottom layer, stretched with pressure,
            // plus the bend times H0.
            let bottom = 1.0 + cal.axial_strain_per_pa * pressure_pa;
            let stretch = bottom + share * free.bend_rad * cal.constraint_thickness_m / l0;
            (resistance_ratio_from_stretch(stretch, seg.gamma) * seg.r0_ohm + seg.lead_ohm) as f32
        })
        .collect()
}

pub fn finger(
    source: &str,
    t_ns: u64,
    sequence: u64,
    pressure_pa: f32,
    resistances: Vec<f32>,
) -> ResistanceSample {
    ResistanceSample {
        stamp: Stamp::new(SourceId::new(source).unwrap(), t_ns, sequence),
        resistances_ohm: resistances,
        pressure_pa,
        status: SampleStatus::VALID,
    }
}
