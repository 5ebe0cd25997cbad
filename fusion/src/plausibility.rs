//! Plausibility: values a sensor can physically read. A finite reading
//! outside its range (a pressure of 3e38 Pa, a 10 MPa spike, a laser chord
//! of a metre, an open or shorted strain sensor) is refused at ingest with a
//! reason naming the value, counted as bad on its stream and marks the
//! stream faulted (its device goes degraded), never fused as valid.

use softmesh_schema::{ActuatorSample, ResistanceSample, SampleStatus};

use crate::model::finger::normalised_resistance;
use crate::model::FingerCalibration;

/// Default physical range of a pressure relative to ambient [kPa]: a full
/// vacuum to 1 MPa (pneumatic soft actuators run below a few hundred kPa).
pub const DEFAULT_PRESSURE_RANGE_KPA: [f64; 2] = [-101.325, 1_000.0];
/// Default physical range of a laser chord [mm]: the range sensor's reach.
pub const DEFAULT_CHORD_RANGE_MM: [f64; 2] = [0.0, 500.0];
/// Default range of a strain sensor segment's R/R0: below, shorted; above,
/// open (a liquid-metal sensor stretched to fivefold would have torn).
pub const DEFAULT_RESISTANCE_RATIO_RANGE: [f64; 2] = [0.5, 5.0];

/// The ranges in force, in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlausibleRanges {
    pub pressure_pa: [f64; 2],
    pub chord_m: [f64; 2],
    pub resistance_ratio: [f64; 2],
}

impl Default for PlausibleRanges {
    fn default() -> Self {
        Self {
            pressure_pa: DEFAULT_PRESSURE_RANGE_KPA.map(|v| v * 1e3),
            chord_m: DEFAULT_CHORD_RANGE_MM.map(|v| v * 1e-3),
            resistance_ratio: DEFAULT_RESISTANCE_RATIO_RANGE,
        }
    }
}

fn outside(value: f64, [lo, hi]: [f64; 2]) -> bool {
    !(lo..=hi).contains(&value)
}

impl PlausibleRanges {
    /// Why an actuator sample cannot be right, if it cannot.
    /// A pressure the board flagged is not checked (it is not used).
    pub fn actuator_fault(&self, sample: &ActuatorSample) -> Option<String> {
        let pressure = f64::from(sample.pressure_pa);
        let chord = f64::from(sample.range_m);
        if !pressure_flagged_alone(sample.status) && outside(pressure, self.pressure_pa) {
            let [lo, hi] = self.pressure_pa;
            return Some(format!(
                "pressure {pressure} Pa outside the physical range {lo}..{hi} Pa"
            ));
        }
        if outside(chord, self.chord_m) {
            let [lo, hi] = self.chord_m;
            return Some(format!(
                "chord {chord} m outside the physical range {lo}..{hi} m"
            ));
        }
        None
    }

    /// Why a finger sample cannot be right, if it cannot (its segment
    /// count already checked against `cal`).
    pub fn finger_fault(
        &self,
        sample: &ResistanceSample,
        cal: &FingerCalibration,
    ) -> Option<String> {
        let pressure = f64::from(sample.pressure_pa);
        if outside(pressure, self.pressure_pa) {
            let [lo, hi] = self.pressure_pa;
            return Some(format!(
                "pressure {pressure} Pa outside the physical range {lo}..{hi} Pa"
            ));
        }
        for (segment, &r) in sample.resistances_ohm.iter().enumerate() {
            let Ok(ratio) = normalised_resistance(f64::from(r), segment, cal) else {
                return Some(format!("segment {segment}: no calibration"));
            };
            if outside(ratio, self.resistance_ratio) {
                let [lo, hi] = self.resistance_ratio;
                let what = if ratio < lo { "shorted" } else { "open" };
                return Some(format!(
                    "segment {segment} R/R0 = {ratio:.3} outside {lo}..{hi}: sensor {what}"
                ));
            }
        }
        None
    }
}

/// Whether `status` flags the pressure and nothing else: the chord (and
/// so the pose) is still usable.
pub fn pressure_flagged_alone(status: SampleStatus) -> bool {
    status == SampleStatus::INVALID_PRESSURE
}
