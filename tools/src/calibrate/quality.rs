//! Fit quality and the small numerical tools the fits share.

use std::fmt;

/// How well one fit explains its samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitQuality {
    /// Root mean square of the residuals, in `unit`.
    pub residual_rms: f64,
    pub unit: &'static str,
    /// Coefficient of determination; `None` where it means nothing (a mean).
    pub r_squared: Option<f64>,
    /// Samples the fit used.
    pub samples: usize,
}

impl fmt::Display for FitQuality {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "residual RMS {:.4e} {}", self.residual_rms, self.unit)?;
        if let Some(r2) = self.r_squared {
            write!(f, ", R² {r2:.6}")?;
        }
        write!(f, ", {} samples", self.samples)
    }
}

/// Why a fit was not made.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Skipped(pub String);

impl fmt::Display for Skipped {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// Mean of `values` (`None` when empty).
pub fn mean(values: &[f64]) -> Option<f64> {
    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
}

/// Root mean square of `residuals` (0 when empty).
pub fn rms(residuals: &[f64]) -> f64 {
    if residuals.is_empty() {
        return 0.0;
    }
    (residuals.iter().map(|r| r * r).sum::<f64>() / residuals.len() as f64).sqrt()
}

/// 1 − SS_res / SS_tot of `observed`; `None` when the observations do not vary.
pub fn r_squared(residuals: &[f64], observed: &[f64]) -> Option<f64> {
    let m = mean(observed)?;
    let total: f64 = observed.iter().map(|o| (o - m).powi(2)).sum();
    let residual: f64 = residuals.iter().map(|r| r * r).sum();
    (total > 0.0).then(|| 1.0 - residual / total)
}

/// Most golden-section steps (0.618^200 ≈ 1e-42 of the bracket).
const MAX_GOLDEN_STEPS: usize = 200;

/// Minimiser of a unimodal `f` on `[lo, hi]` by golden-section search,
/// to a bracket narrower than `tolerance`.
pub fn golden_section_min(f: impl Fn(f64) -> f64, lo: f64, hi: f64, tolerance: f64) -> f64 {
    let ratio = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (lo, hi);
    let mut c = b - ratio * (b - a);
    let mut d = a + ratio * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    // Each step keeps 0.618 of the bracket; the cap only guards a tolerance
    // below the floating-point resolution of the bracket.
    for _ in 0..MAX_GOLDEN_STEPS {
        if (b - a).abs() <= tolerance {
            break;
        }
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - ratio * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + ratio * (b - a);
            fd = f(d);
        }
    }
    0.5 * (a + b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn golden_section_finds_the_minimum_of_a_parabola() {
        let x = golden_section_min(|x| (x - 2.5).powi(2) + 1.0, -10.0, 10.0, 1e-10);
        // A flat minimum is only resolved to about √ε of the objective.
        assert!((x - 2.5).abs() < 1e-6, "{x}");
        let y = golden_section_min(|x| (x - 0.3).abs(), 0.0, 1.0, 0.0);
        assert!((y - 0.3).abs() < 1e-12, "{y}");
    }

    #[test]
    fn quality_measures() {
        assert_eq!(mean(&[]), None);
        assert_eq!(mean(&[1.0, 3.0]), Some(2.0));
        assert!((rms(&[3.0, -4.0]) - 12.5f64.sqrt()).abs() < 1e-12);
        assert_eq!(r_squared(&[0.0, 0.0], &[1.0, 3.0]), Some(1.0));
        assert_eq!(r_squared(&[1.0], &[2.0]), None);
        let q = FitQuality {
            residual_rms: 0.5,
            unit: "Ω",
            r_squared: Some(0.99),
            samples: 7,
        };
        assert_eq!(
            q.to_string(),
            "residual RMS 5.0000e-1 Ω, R² 0.990000, 7 samples"
        );
    }
}
