//! Finger fits: segment R0 per finger (tare) and the Mooney–Rivlin C10
//! (C01 = 0) that makes the pressure branch agree with the resistance
//! branch during free bending.

use softmesh_fusion::model::finger::{pressure_arc, resistance_arc};
use softmesh_fusion::model::{FingerCalibration, ModelCalibration};

use super::data::{CalibrationData, FingerId, FingerReading, TimeSeries};
use super::quality::{golden_section_min, mean, r_squared, rms, FitQuality, Skipped};

/// Tare: readings below this finger pressure (in magnitude) [Pa].
pub const TARE_BELOW_PA: f64 = 500.0;
/// The C10 search bracket [Pa].
pub const C10_BRACKET_PA: (f64, f64) = (20e3, 1e6);
/// Width of the final bracket, in ln C10.
const C10_TOLERANCE_LN: f64 = 1e-9;
/// Re-selections of the small-Δκ samples before giving up on a fixed point.
const SMALL_DELTA_ROUNDS: usize = 5;

/// R0 per segment of one finger.
#[derive(Debug, Clone, PartialEq)]
pub struct TareFit {
    pub finger: FingerId,
    /// Base to tip [Ω].
    pub r0_ohm: Vec<f64>,
    pub quality: FitQuality,
}

/// How the free-bending samples of the C10 fit were chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FreeBending {
    /// The recorded truth finger shapes say no segment touches.
    TruthShape,
    /// The recorded truth grasp says no finger touches.
    TruthGrasp,
    /// No truth recorded: |Δκ| below the contact threshold on every segment.
    SmallDelta,
}

impl FreeBending {
    pub fn describe(self) -> &'static str {
        match self {
            Self::TruthShape => "free bending where the truth shape has no contact",
            Self::TruthGrasp => "free bending where the truth grasp has no contact",
            Self::SmallDelta => "free bending where |Δκ| is below the contact threshold",
        }
    }
}

/// The fitted C10.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct C10Fit {
    pub c10_pa: f64,
    pub selection: FreeBending,
    pub quality: FitQuality,
}

/// R0 of each segment: the mean resistance, less the lead resistance,
/// of the readings with |pressure| below [`TARE_BELOW_PA`].
pub fn tare(
    finger: &FingerId,
    stream: &TimeSeries<FingerReading>,
    cal: &FingerCalibration,
) -> Result<TareFit, Skipped> {
    let segments = cal.segment_count();
    let readings: Vec<&FingerReading> = stream
        .points()
        .iter()
        .map(|(_, r)| r)
        .filter(|r| r.pressure_pa.abs() < TARE_BELOW_PA && r.resistances_ohm.len() == segments)
        .collect();
    if readings.is_empty() {
        return Err(Skipped(format!(
            "R0 of {}: no {segments}-segment readings below {:.1} kPa",
            finger.sensor,
            TARE_BELOW_PA / 1e3
        )));
    }
    let mut r0_ohm = Vec::with_capacity(segments);
    let mut residuals = Vec::new();
    for (i, segment) in cal.segments.iter().enumerate() {
        let values: Vec<f64> = readings
            .iter()
            .map(|r| r.resistances_ohm[i] - segment.lead_ohm)
            .collect();
        let r0 = mean(&values).expect("readings is not empty");
        if r0.is_nan() || r0 <= 0.0 {
            return Err(Skipped(format!(
                "R0 of {} segment {}: the tared resistance {r0} Ω is not positive",
                finger.sensor,
                i + 1
            )));
        }
        residuals.extend(values.iter().map(|v| v - r0));
        r0_ohm.push(r0);
    }
    Ok(TareFit {
        finger: finger.clone(),
        r0_ohm,
        quality: FitQuality {
            residual_rms: rms(&residuals),
            unit: "Ω",
            r_squared: None,
            samples: readings.len(),
        },
    })
}

/// The calibration of one finger's segments: the base's (its
/// `[[finger.sensor]]` entry if any) with the tared R0 where fitted.
pub fn finger_calibration(
    base: &ModelCalibration,
    finger: &FingerId,
    tare: Option<&TareFit>,
) -> FingerCalibration {
    let mut cal = base.finger_for(&finger.sensor).into_owned();
    if let Some(tare) = tare {
        for (segment, &r0) in cal.segments.iter_mut().zip(&tare.r0_ohm) {
            segment.r0_ohm = r0;
        }
    }
    cal
}

/// One bending reading: its pressure, κ_r per segment and, where a truth is
/// recorded near it, whether anything touched the finger.
#[derive(Debug, Clone, PartialEq)]
struct Candidate {
    pressure_pa: f64,
    resistance_curvature: Vec<f64>,
    truth_contact: Option<bool>,
}

fn candidates(
    data: &CalibrationData,
    finger: &FingerId,
    cal: &FingerCalibration,
) -> Vec<Candidate> {
    let shapes = data.truth_shapes.get(&finger.shape_device());
    let grasps = data.truth_grasps.get(&finger.device);
    let Some(stream) = data.fingers.get(finger) else {
        return Vec::new();
    };
    stream
        .points()
        .iter()
        .filter(|(_, r)| {
            r.pressure_pa > TARE_BELOW_PA && r.resistances_ohm.len() == cal.segment_count()
        })
        .filter_map(|(t, r)| {
            let kappa: Result<Vec<f64>, _> = r
                .resistances_ohm
                .iter()
                .zip(&cal.segments)
                .enumerate()
                .map(|(i, (&ohm, seg))| {
                    resistance_arc((ohm - seg.lead_ohm) / seg.r0_ohm, i, r.pressure_pa, cal)
                        .map(|a| a.curvature_per_m)
                })
                .collect();
            let truth_contact = match (shapes, grasps) {
                (Some(s), _) => s.near(*t).map(|c| c.iter().any(|&x| x)),
                (None, Some(g)) => g.near(*t).copied(),
                (None, None) => None,
            };
            Some(Candidate {
                pressure_pa: r.pressure_pa,
                resistance_curvature: kappa.ok()?,
                truth_contact,
            })
        })
        .collect()
}

/// κ_p at `pressure_pa` for the finger geometry `geometry` with C10 = `c10_pa`.
fn pressure_curvature(pressure_pa: f64, c10_pa: f64, geometry: &FingerCalibration) -> Option<f64> {
    let cal = FingerCalibration {
        c10_pa,
        c01_pa: 0.0,
        ..geometry.clone()
    };
    pressure_arc(pressure_pa, &cal)
        .ok()
        .map(|a| a.curvature_per_m)
}

/// Σ (κ_p − κ_r)² over every segment of `samples`; infinite where the
/// pressure is out of the model's range for `c10_pa`.
fn squared_error(samples: &[&Candidate], c10_pa: f64, geometry: &FingerCalibration) -> f64 {
    samples
        .iter()
        .map(
            |c| match pressure_curvature(c.pressure_pa, c10_pa, geometry) {
                Some(kp) => c
                    .resistance_curvature
                    .iter()
                    .map(|kr| (kp - kr).powi(2))
                    .sum(),
                None => f64::INFINITY,
            },
        )
        .sum()
}

/// The C10 minimising [`squared_error`], by golden section over ln C10.
fn minimise_c10(samples: &[&Candidate], geometry: &FingerCalibration) -> Result<f64, Skipped> {
    let max_pa = samples.iter().map(|c| c.pressure_pa).fold(0.0, f64::max);
    // κ_p needs p < 2·C10.
    let lo = C10_BRACKET_PA.0.max(0.5 * max_pa * (1.0 + 1e-6));
    let hi = C10_BRACKET_PA.1;
    if lo >= hi {
        return Err(Skipped(format!(
            "C10: pressures up to {max_pa} Pa need C10 above the search bracket"
        )));
    }
    let ln_c10 = golden_section_min(
        |x| squared_error(samples, x.exp(), geometry),
        lo.ln(),
        hi.ln(),
        C10_TOLERANCE_LN,
    );
    Ok(ln_c10.exp())
}

/// Residuals κ_p − κ_r and the observed κ_r of `samples` at `c10_pa`.
fn quality_at(samples: &[&Candidate], c10_pa: f64, geometry: &FingerCalibration) -> FitQuality {
    let (mut residuals, mut observed) = (Vec::new(), Vec::new());
    for c in samples {
        let kp = pressure_curvature(c.pressure_pa, c10_pa, geometry).unwrap_or(f64::NAN);
        for &kr in &c.resistance_curvature {
            residuals.push(kp - kr);
            observed.push(kr);
        }
    }
    FitQuality {
        residual_rms: rms(&residuals),
        unit: "1/m",
        r_squared: r_squared(&residuals, &observed),
        samples: samples.len(),
    }
}

/// Largest |Δκ| of a free-bending candidate, as a share of κ_p at the
/// maximum working pressure.
const FREE_BEND_TOLERANCE: f64 = 0.05;

/// The candidates whose |Δκ| stays below [`FREE_BEND_TOLERANCE`] · κ_max at `c10_pa`.
fn small_delta<'a>(
    all: &'a [Candidate],
    c10_pa: f64,
    geometry: &FingerCalibration,
) -> Vec<&'a Candidate> {
    let cal = FingerCalibration {
        c10_pa,
        ..geometry.clone()
    };
    let Ok(kappa_max) = pressure_arc(cal.max_pressure_pa, &cal) else {
        return Vec::new();
    };
    let tau = FREE_BEND_TOLERANCE * kappa_max.curvature_per_m;
    all.iter()
        .filter(
            |c| match pressure_curvature(c.pressure_pa, c10_pa, geometry) {
                Some(kp) => c
                    .resistance_curvature
                    .iter()
                    .all(|kr| (kp - kr).abs() <= tau),
                None => false,
            },
        )
        .collect()
}

/// Fits C10 over every finger's free-bending readings, with R0 tared where
/// `tares` has it (else the base's).
pub fn fit_c10(
    data: &CalibrationData,
    tares: &[TareFit],
    base: &ModelCalibration,
) -> Result<C10Fit, Skipped> {
    let mut all = Vec::new();
    for finger in data.fingers.keys() {
        let tare = tares.iter().find(|t| &t.finger == finger);
        all.extend(candidates(
            data,
            finger,
            &finger_calibration(base, finger, tare),
        ));
    }
    let geometry = &base.finger;
    let truth_known = all.iter().any(|c| c.truth_contact.is_some());
    let (selection, samples) = if truth_known {
        let by_shape = data
            .fingers
            .keys()
            .any(|f| data.truth_shapes.contains_key(&f.shape_device()));
        let selection = if by_shape {
            FreeBending::TruthShape
        } else {
            FreeBending::TruthGrasp
        };
        (
            selection,
            all.iter()
                .filter(|c| c.truth_contact == Some(false))
                .collect(),
        )
    } else {
        (
            FreeBending::SmallDelta,
            small_delta_fixed_point(&all, geometry)?,
        )
    };
    if samples.is_empty() {
        return Err(Skipped(format!(
            "C10: no free-bending finger readings above {:.1} kPa",
            TARE_BELOW_PA / 1e3
        )));
    }
    let c10_pa = minimise_c10(&samples, geometry)?;
    Ok(C10Fit {
        c10_pa,
        selection,
        quality: quality_at(&samples, c10_pa, geometry),
    })
}

/// Selects the small-Δκ samples at the base C10, fits, and selects again at
/// the fit until the selection stops changing.
fn small_delta_fixed_point<'a>(
    all: &'a [Candidate],
    geometry: &FingerCalibration,
) -> Result<Vec<&'a Candidate>, Skipped> {
    let mut selected = small_delta(all, geometry.c10_pa, geometry);
    for _ in 0..SMALL_DELTA_ROUNDS {
        if selected.is_empty() {
            break;
        }
        let c10 = minimise_c10(&selected, geometry)?;
        let again = small_delta(all, c10, geometry);
        if again == selected {
            break;
        }
        selected = again;
    }
    Ok(selected)
}
