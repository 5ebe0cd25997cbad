//! Offline harness for the joint estimator: records one simulated run's raw
//! actuator samples and truth in-process (no transports, as fast as the
//! simulator runs), then replays them through estimator variants and prints
//! each variant's F_z, torque and position errors and 1σ coverage.
//!
//! `cargo test -p softmesh-tools --lib estimator_harness -- --ignored --nocapture`
//! (`HARNESS_SEEDS=1,2,3`, `HARNESS_PRESETS=demo,paper`).

use std::collections::BTreeMap;

use softmesh_codec::source::{SourceEvent, TruthMessage};
use softmesh_edge::config::RawSim;
use softmesh_fusion::engine_config::DEFAULT_PRESSURE_LAG_S;
use softmesh_fusion::joint_estimator::{ChordFilter, Estimate, PressureFilter};
use softmesh_fusion::joint_estimator_modes::{
    JointEstimate, ModalChordFilter, ModalPressureFilter, ModeScales, QuietMean,
};
use softmesh_fusion::joint_uncertainty::{propagate, propagate_covariance, ActuatorSpread};
use softmesh_fusion::model::joint::{
    configuration_from_chords, joint_wrench_of_actuators, plate_position,
};
use softmesh_fusion::model::{ActuatorCalibration, ActuatorUnit, ModelCalibration};
use softmesh_sim::{SimOptions, SimRobot};

use super::joint_calibration::{calibrate_joints, with_joint_stiffness};

/// One joint's recording.
#[derive(Default)]
pub(super) struct JointRecording {
    /// (time, actuator, pressure reading, chord reading).
    pub samples: Vec<(u64, usize, f64, f64)>,
    /// (time, [F_z, T_x, T_y]).
    pub wrench: Vec<(u64, [f64; 3])>,
    /// (time, position).
    pub position: Vec<(u64, [f64; 3])>,
}

pub(super) fn record(preset: &str, seed: u64, duration_s: f64) -> BTreeMap<String, JointRecording> {
    let sim = RawSim {
        preset: Some(preset.into()),
        seed: Some(seed),
        run_seed: Some(seed + 3),
        duration_s: Some(duration_s),
        ..RawSim::default()
    };
    let mut scenario = sim.scenario(std::path::Path::new(".")).unwrap();
    scenario.gripper = None;
    let mut robot = SimRobot::new(scenario, SimOptions { start_ns: 0 }).unwrap();
    let mut joints: BTreeMap<String, JointRecording> = BTreeMap::new();
    let mut events = Vec::new();
    while robot.step(&mut events).unwrap() {
        for event in events.drain(..) {
            match event {
                SourceEvent::Actuator {
                    device,
                    sensor,
                    sample,
                } => {
                    let sensor: &str = sensor.as_ref();
                    let Some(i) = sensor
                        .strip_prefix('a')
                        .and_then(|s| s.parse::<usize>().ok())
                    else {
                        continue;
                    };
                    joints.entry(device.to_string()).or_default().samples.push((
                        sample.stamp.timestamp_ns,
                        i - 1,
                        sample.pressure_pa as f64,
                        sample.range_m as f64,
                    ));
                }
                SourceEvent::Truth(truth) => {
                    let rec = joints.entry(truth.device.to_string()).or_default();
                    match truth.message {
                        TruthMessage::Wrench(w) => rec.wrench.push((
                            w.stamp.timestamp_ns,
                            [w.force_z_n, w.torque_x_nm, w.torque_y_nm],
                        )),
                        TruthMessage::Pose(p) => {
                            rec.position.push((p.stamp.timestamp_ns, p.position_m))
                        }
                        _ => {}
                    }
                }
                _ => {}
            }
        }
    }
    for rec in joints.values_mut() {
        rec.samples.sort_by_key(|s| s.0);
    }
    joints.retain(|_, r| !r.samples.is_empty());
    joints
}

/// An estimate of one set.
pub(super) struct SetEstimate {
    pub t: u64,
    pub wrench: [f64; 3],
    pub wrench_std: [f64; 3],
    pub position: [f64; 3],
    pub position_std: [f64; 3],
}

/// Per-actuator estimates held at their latest value, evaluated at each
/// sample of actuator 0 once every actuator has one.
pub(super) fn baseline(
    rec: &JointRecording,
    units: &[ActuatorUnit],
    cal: &ModelCalibration,
) -> Vec<SetEstimate> {
    let n = units.len();
    let mut chords: Vec<ChordFilter> = units.iter().map(|u| ChordFilter::new(&u.noise)).collect();
    let mut pressures: Vec<PressureFilter> = units
        .iter()
        .map(|u| PressureFilter::new(DEFAULT_PRESSURE_LAG_S, &u.noise))
        .collect();
    let mut latest: Vec<Option<(Estimate, Estimate)>> = vec![None; n];
    let mut out = Vec::new();
    for &(t, i, p, c) in &rec.samples {
        let ce = chords[i].update(t, c + units[i].range_offset_m);
        let pe = pressures[i].update(t, p);
        latest[i] = Some((ce, pe));
        if i == 0 && latest.iter().all(Option::is_some) {
            let c: Vec<Estimate> = latest.iter().map(|l| l.unwrap().0).collect();
            let p: Vec<Estimate> = latest.iter().map(|l| l.unwrap().1).collect();
            if let Some(e) = evaluate(t, &c, &p, units, cal) {
                out.push(e);
            }
        }
    }
    out
}

pub(super) fn evaluate(
    t: u64,
    chords: &[Estimate],
    pressures: &[Estimate],
    units: &[ActuatorUnit],
    cal: &ModelCalibration,
) -> Option<SetEstimate> {
    let c: Vec<f64> = chords.iter().map(|e| e.value).collect();
    let p: Vec<f64> = pressures.iter().map(|e| e.value).collect();
    let actuators: Vec<ActuatorCalibration> = units.iter().map(|u| u.actuator).collect();
    let (config, arcs) = configuration_from_chords(&c, &cal.joint).ok()?;
    let w = joint_wrench_of_actuators(&config, &arcs, &p, &cal.joint, &actuators).ok()?;
    let spread: Vec<ActuatorSpread> = (0..c.len())
        .map(|i| ActuatorSpread {
            chord_std_m: chords[i].std,
            pressure_std_pa: pressures[i].std,
            stiffness_std_fraction: units[i].stiffness_std_fraction,
        })
        .collect();
    let std = propagate(&c, Some(&p), &spread, &cal.joint, &actuators);
    Some(SetEstimate {
        t,
        wrench: [w.force_z_n, w.torque_x_nm, w.torque_y_nm],
        wrench_std: [std.force_z_n, std.torque_x_nm, std.torque_y_nm],
        position: plate_position(&config).into(),
        position_std: std.position_m,
    })
}

fn env_f64(name: &str, default: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn scales(prefix: &str) -> ModeScales {
    ModeScales {
        mean: env_f64(&format!("{prefix}M"), 1.0),
        bend: env_f64(&format!("{prefix}B"), 1.0),
        rest: env_f64(&format!("{prefix}R"), 1.0),
    }
}

/// Modal filters over each set of the latest raw readings.
fn modal_with(
    rec: &JointRecording,
    units: &[ActuatorUnit],
    cal: &ModelCalibration,
    chord_scales: ModeScales,
    pressure_scales: ModeScales,
    quiet: Option<QuietMean>,
) -> Vec<SetEstimate> {
    let noise: Vec<_> = units.iter().map(|u| u.noise).collect();
    let chords = ModalChordFilter::new(&noise, &chord_scales, quiet);
    let pressures = ModalPressureFilter::new(DEFAULT_PRESSURE_LAG_S, &noise, &pressure_scales);
    modal_filters(rec, units, cal, chords, pressures)
}

fn modal_filters(
    rec: &JointRecording,
    units: &[ActuatorUnit],
    cal: &ModelCalibration,
    mut chords: ModalChordFilter,
    mut pressures: ModalPressureFilter,
) -> Vec<SetEstimate> {
    let n = units.len();
    let mut latest: Vec<Option<(f64, f64)>> = vec![None; n];
    let actuators: Vec<ActuatorCalibration> = units.iter().map(|u| u.actuator).collect();
    let fractions: Vec<f64> = units.iter().map(|u| u.stiffness_std_fraction).collect();
    let mut out = Vec::new();
    for &(t, i, p, c) in &rec.samples {
        latest[i] = Some((c + units[i].range_offset_m, p));
        if i != 0 || latest.iter().any(Option::is_none) {
            continue;
        }
        let c: Vec<f64> = latest.iter().map(|l| l.unwrap().0).collect();
        let p: Vec<f64> = latest.iter().map(|l| l.unwrap().1).collect();
        let (Some(ce), Some(pe)): (Option<JointEstimate>, Option<JointEstimate>) =
            (chords.update(t, &c), pressures.update(t, &p))
        else {
            continue;
        };
        let Ok((config, arcs)) = configuration_from_chords(&ce.values, &cal.joint) else {
            continue;
        };
        let Ok(w) = joint_wrench_of_actuators(&config, &arcs, &pe.values, &cal.joint, &actuators)
        else {
            continue;
        };
        let std = propagate_covariance(
            &ce.values,
            &ce.covariance,
            Some((&pe.values[..], &pe.covariance[..])),
            &fractions,
            &cal.joint,
            &actuators,
        );
        out.push(SetEstimate {
            t,
            wrench: [w.force_z_n, w.torque_x_nm, w.torque_y_nm],
            wrench_std: [std.force_z_n, std.torque_x_nm, std.torque_y_nm],
            position: plate_position(&config).into(),
            position_std: std.position_m,
        });
    }
    out
}

fn modal_uniform(r: &JointRecording, u: &[ActuatorUnit], c: &ModelCalibration) -> Vec<SetEstimate> {
    modal_with(r, u, c, ModeScales::UNIFORM, ModeScales::UNIFORM, None)
}

fn modal_env(r: &JointRecording, u: &[ActuatorUnit], c: &ModelCalibration) -> Vec<SetEstimate> {
    modal_with(r, u, c, scales("HARNESS_C"), scales("HARNESS_P"), None)
}

/// What the engine runs: the joint filters of the calibration's defaults.
fn joint_defaults(
    rec: &JointRecording,
    units: &[ActuatorUnit],
    cal: &ModelCalibration,
) -> Vec<SetEstimate> {
    let noise: Vec<_> = units.iter().map(|u| u.noise).collect();
    let chords = ModalChordFilter::for_joint(&noise);
    let pressures = ModalPressureFilter::for_joint(DEFAULT_PRESSURE_LAG_S, &noise);
    modal_filters(rec, units, cal, chords, pressures)
}

/// Chord per pressure of actuator `a` at extension `dl` and bend `beta`
/// under an unchanged load [m/Pa]: f(β)·A / (d(k·Δl)/dΔl).
fn compliance(a: &ActuatorCalibration, dl_m: f64, beta: f64) -> f64 {
    use softmesh_fusion::model::joint::{attenuation, effective_area};
    let dl = dl_m * 1e3;
    let [c0, c1, c2] = a.stiffness_n_per_mm;
    let k = (c0 + 2.0 * c1 * dl + 3.0 * c2 * dl * dl) * 1e3;
    attenuation(beta, a) * effective_area(a) / k.max(1.0)
}

/// The joint defaults with the mean pressure's change as the mean
/// chord's control input.
fn joint_input(
    rec: &JointRecording,
    units: &[ActuatorUnit],
    cal: &ModelCalibration,
) -> Vec<SetEstimate> {
    let noise: Vec<_> = units.iter().map(|u| u.noise).collect();
    let mut n0 = noise.clone();
    let qs = env_f64("HARNESS_QS", 1.0);
    for e in &mut n0 {
        e.mean_chord_quiet_psd *= qs;
    }
    let mut chords = ModalChordFilter::for_joint(&n0);
    let mut pressures = ModalPressureFilter::for_joint(DEFAULT_PRESSURE_LAG_S, &noise);
    let n = units.len();
    let mut latest: Vec<Option<(f64, f64)>> = vec![None; n];
    let actuators: Vec<ActuatorCalibration> = units.iter().map(|u| u.actuator).collect();
    let fractions: Vec<f64> = units.iter().map(|u| u.stiffness_std_fraction).collect();
    let mut out = Vec::new();
    let mut last: Option<(f64, f64, f64)> = None; // mean pressure, mean extension, bend
    for &(t, i, p, c) in &rec.samples {
        latest[i] = Some((c + units[i].range_offset_m, p));
        if i != 0 || latest.iter().any(Option::is_none) {
            continue;
        }
        let c: Vec<f64> = latest.iter().map(|l| l.unwrap().0).collect();
        let p: Vec<f64> = latest.iter().map(|l| l.unwrap().1).collect();
        let Some(pe) = pressures.update(t, &p) else {
            continue;
        };
        let mean_p = pe.values.iter().sum::<f64>() / n as f64;
        let motion = last.map_or(0.0, |(lp, dl, beta)| {
            let g = actuators
                .iter()
                .map(|a| compliance(a, dl, beta))
                .sum::<f64>()
                / n as f64;
            g * (mean_p - lp)
        });
        let Some(ce) = chords.update_with_input(t, &c, motion) else {
            continue;
        };
        let Ok((config, arcs)) = configuration_from_chords(&ce.values, &cal.joint) else {
            continue;
        };
        let dl = arcs.iter().sum::<f64>() / n as f64 - actuators[0].rest_length_m;
        last = Some((mean_p, dl, config.bend_rad));
        let Ok(w) = joint_wrench_of_actuators(&config, &arcs, &pe.values, &cal.joint, &actuators)
        else {
            continue;
        };
        let std = propagate_covariance(
            &ce.values,
            &ce.covariance,
            Some((&pe.values[..], &pe.covariance[..])),
            &fractions,
            &cal.joint,
            &actuators,
        );
        out.push(SetEstimate {
            t,
            wrench: [w.force_z_n, w.torque_x_nm, w.torque_y_nm],
            wrench_std: [std.force_z_n, std.torque_x_nm, std.torque_y_nm],
            position: plate_position(&config).into(),
            position_std: std.position_m,
        });
    }
    out
}

fn switching_env(r: &JointRecording, u: &[ActuatorUnit], c: &ModelCalibration) -> Vec<SetEstimate> {
    let quiet = QuietMean {
        psd_scale: env_f64("HARNESS_QS", 0.01),
        switch_rate_hz: env_f64("HARNESS_QR", 1.0),
    };
    modal_with(
        r,
        u,
        c,
        scales("HARNESS_C"),
        scales("HARNESS_P"),
        Some(quiet),
    )
}

fn nearest<T: Copy>(series: &[(u64, T)], t: u64) -> Option<T> {
    let i = series.partition_point(|s| s.0 < t);
    let mut best: Option<(u64, T)> = None;
    for j in [i.wrapping_sub(1), i] {
        if let Some(&(ts, v)) = series.get(j) {
            let d = ts.abs_diff(t);
            if d <= 20_000_000 && best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, v));
            }
        }
    }
    best.map(|b| b.1)
}

/// Sums of one variant over joints and runs.
#[derive(Default, Clone)]
pub(super) struct Score {
    n: f64,
    fz2: f64,
    fz_lo: f64,
    fz_hi: f64,
    t2: f64,
    t_lo: f64,
    t_hi: f64,
    pos2: f64,
    fz_cov: f64,
    pos_cov: f64,
    t_cov: f64,
}

impl Score {
    pub fn add(&mut self, rec: &JointRecording, estimates: &[SetEstimate]) {
        for e in estimates {
            if e.t < 2_000_000_000 {
                continue;
            }
            let (Some(w), Some(p)) = (nearest(&rec.wrench, e.t), nearest(&rec.position, e.t))
            else {
                continue;
            };
            if self.n == 0.0 {
                self.fz_lo = w[0];
                self.fz_hi = w[0];
                self.t_lo = w[1];
                self.t_hi = w[1];
            }
            self.n += 1.0;
            let dfz = e.wrench[0] - w[0];
            self.fz2 += dfz * dfz;
            self.fz_lo = self.fz_lo.min(w[0]);
            self.fz_hi = self.fz_hi.max(w[0]);
            self.t_lo = self.t_lo.min(w[1]).min(w[2]);
            self.t_hi = self.t_hi.max(w[1]).max(w[2]);
            for ((est, truth), std) in e.wrench.iter().zip(&w).zip(&e.wrench_std).skip(1) {
                let d = est - truth;
                self.t2 += d * d / 2.0;
                self.t_cov += f64::from(d.abs() <= *std) / 2.0;
            }
            self.fz_cov += f64::from(dfz.abs() <= e.wrench_std[0]);
            let mut d2 = 0.0;
            for ((est, truth), std) in e.position.iter().zip(&p).zip(&e.position_std) {
                let d = est - truth;
                d2 += d * d;
                self.pos_cov += f64::from(d.abs() <= *std) / 3.0;
            }
            self.pos2 += d2;
        }
    }

    pub fn line(&self) -> String {
        let n = self.n.max(1.0);
        let fz = (self.fz2 / n).sqrt();
        let t = (self.t2 / n).sqrt();
        format!(
            "F_z {:.3} N ({:.2} %), cov {:.1} %; torque {:.1} N·mm ({:.2} %), cov {:.1} %; \
             position {:.3} % of 50 mm, cov {:.1} %",
            fz,
            100.0 * fz / (self.fz_hi - self.fz_lo).max(1e-9),
            100.0 * self.fz_cov / n,
            t * 1e3,
            100.0 * t / (self.t_hi - self.t_lo).max(1e-9),
            100.0 * self.t_cov / n,
            100.0 * (self.pos2 / n).sqrt() / 0.05,
            100.0 * self.pos_cov / n,
        )
    }
}

type Variant = (
    &'static str,
    fn(&JointRecording, &[ActuatorUnit], &ModelCalibration) -> Vec<SetEstimate>,
);

fn env_list(name: &str, default: &str) -> Vec<String> {
    std::env::var(name)
        .unwrap_or_else(|_| default.into())
        .split(',')
        .map(str::to_owned)
        .collect()
}

#[test]
#[ignore = "offline measurement: prints figures, ~1 min per run"]
fn estimator_variants_offline() {
    let variants: Vec<Variant> = vec![
        ("baseline", baseline),
        ("modal uniform", modal_uniform),
        ("modal env", modal_env),
        ("switching env", switching_env),
        ("joint defaults", joint_defaults),
        ("joint input", joint_input),
    ];
    for preset in env_list("HARNESS_PRESETS", "demo,paper") {
        let mut totals = vec![Score::default(); variants.len()];
        for seed in env_list("HARNESS_SEEDS", "1,2,3") {
            let seed: u64 = seed.parse().unwrap();
            let base = ModelCalibration::default();
            let fits = calibrate_joints(&preset, seed, seed + 4, 20.0, &base).unwrap();
            let cal = with_joint_stiffness(base, &fits);
            let joints = record(&preset, seed, 30.0);
            for (k, (name, run)) in variants.iter().enumerate() {
                let mut score = Score::default();
                for (device, rec) in &joints {
                    let units = cal.actuators_for(device).into_owned();
                    let estimates = run(rec, &units, &cal);
                    score.add(rec, &estimates);
                    totals[k].add(rec, &estimates);
                }
                println!("{preset} seed {seed} {name}: {}", score.line());
            }
        }
        for (k, (name, _)) in variants.iter().enumerate() {
            println!("{preset} ALL {name}: {}", totals[k].line());
        }
    }
}
