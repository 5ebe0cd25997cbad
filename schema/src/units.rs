//! Unit conversions for the boundaries where non-SI values come in
//! (configuration keys ending in `_mm`/`_kpa`, degree-calibrated fits,
//! milliohm meters). Everything inside softmesh is SI.

/// Pascals per kilopascal.
const PA_PER_KPA: f64 = 1_000.0;
/// Millimetres per metre.
const MM_PER_M: f64 = 1_000.0;
/// Milliohms per ohm.
const MILLIOHM_PER_OHM: f64 = 1_000.0;

/// Kilopascals to pascals: `kpa_to_pa(20.0) == 20_000.0`.
pub fn kpa_to_pa(kpa: f64) -> f64 {
    kpa * PA_PER_KPA
}

/// Pascals to kilopascals: `pa_to_kpa(20_000.0) == 20.0`.
pub fn pa_to_kpa(pa: f64) -> f64 {
    pa / PA_PER_KPA
}

/// Millimetres to metres: `mm_to_m(50.0) == 0.05`.
pub fn mm_to_m(mm: f64) -> f64 {
    mm / MM_PER_M
}

/// Metres to millimetres: `m_to_mm(0.05) == 50.0`.
pub fn m_to_mm(m: f64) -> f64 {
    m * MM_PER_M
}

/// Degrees to radians: `deg_to_rad(180.0) == π`.
pub fn deg_to_rad(deg: f64) -> f64 {
    deg.to_radians()
}

/// Radians to degrees: `rad_to_deg(π) == 180.0`.
pub fn rad_to_deg(rad: f64) -> f64 {
    rad.to_degrees()
}

/// Milliohms to ohms: `milliohm_to_ohm(1500.0) == 1.5`.
pub fn milliohm_to_ohm(milliohm: f64) -> f64 {
    milliohm / MILLIOHM_PER_OHM
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.abs().max(1.0)
    }

    #[test]
    fn pressure_conversions_scale_by_1000_and_invert() {
        assert_eq!(kpa_to_pa(20.0), 20_000.0);
        assert_eq!(pa_to_kpa(30_000.0), 30.0);
        assert!(close(pa_to_kpa(kpa_to_pa(12.345)), 12.345));
    }

    #[test]
    fn length_conversions_scale_by_1000_and_invert() {
        assert_eq!(mm_to_m(50.0), 0.05);
        assert!(close(m_to_mm(0.041), 41.0));
        assert!(close(m_to_mm(mm_to_m(9.35)), 9.35));
    }

    #[test]
    fn angle_conversions_match_pi() {
        assert!(close(deg_to_rad(180.0), PI));
        assert!(close(rad_to_deg(PI / 2.0), 90.0));
        assert!(close(rad_to_deg(deg_to_rad(9.8815)), 9.8815));
    }

    #[test]
    fn milliohm_to_ohm_divides_by_1000() {
        assert_eq!(milliohm_to_ohm(1500.0), 1.5);
    }
}
