//! The F distribution, through the regularised incomplete beta function
//! I_x(a, b) of `statrs` (a kept crate, instead of a hand-written continued
//! fraction and ln Γ). The survival function is I at the complementary
//! point, not 1 − cdf, so small p-values keep their relative precision;
//! `tests/reference/manova_statsmodels.py` checks the p-values against
//! statsmodels.

use statrs::function::beta::checked_beta_reg;

/// Why a distribution function has no value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DistributionError {
    #[error("degrees of freedom must be finite and positive, got ({num}, {den})")]
    DegreesOfFreedom { num: f64, den: f64 },
    #[error("beta parameters must be finite and positive, got ({a}, {b})")]
    BetaParameters { a: f64, b: f64 },
}

/// Regularised incomplete beta I_x(a, b) for a, b > 0; x is clamped to [0, 1].
pub fn regularized_incomplete_beta(x: f64, a: f64, b: f64) -> Result<f64, DistributionError> {
    if !(a.is_finite() && b.is_finite() && a > 0.0 && b > 0.0) {
        return Err(DistributionError::BetaParameters { a, b });
    }
    if x <= 0.0 {
        return Ok(0.0);
    }
    if x >= 1.0 {
        return Ok(1.0);
    }
    checked_beta_reg(a, b, x).map_err(|_| DistributionError::BetaParameters { a, b })
}

fn check_degrees_of_freedom(num: f64, den: f64) -> Result<(), DistributionError> {
    if num.is_finite() && den.is_finite() && num > 0.0 && den > 0.0 {
        Ok(())
    } else {
        Err(DistributionError::DegreesOfFreedom { num, den })
    }
}

/// P(F ≤ f) for F ~ F(num, den).
pub fn f_cdf(f: f64, num: f64, den: f64) -> Result<f64, DistributionError> {
    check_degrees_of_freedom(num, den)?;
    if f <= 0.0 {
        return Ok(0.0);
    }
    regularized_incomplete_beta(num * f / (num * f + den), num / 2.0, den / 2.0)
}

/// P(F > f) for F ~ F(num, den), computed directly (no 1 − cdf) so small
/// p-values keep their relative precision.
pub fn f_survival(f: f64, num: f64, den: f64) -> Result<f64, DistributionError> {
    check_degrees_of_freedom(num, den)?;
    if f <= 0.0 {
        return Ok(1.0);
    }
    regularized_incomplete_beta(den / (den + num * f), den / 2.0, num / 2.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(got: f64, want: f64, tol: f64) {
        assert!(
            (got - want).abs() <= tol * want.abs().max(1e-300),
            "got {got}, want {want}"
        );
    }

    #[test]
    fn incomplete_beta_closed_forms() {
        for &x in &[0.0, 0.01, 0.3, 0.5, 0.77, 0.999, 1.0] {
            close(
                regularized_incomplete_beta(x, 1.0, 1.0).unwrap() + 1.0,
                x + 1.0,
                1e-14,
            );
            close(
                regularized_incomplete_beta(x, 3.5, 1.0).unwrap() + 1.0,
                x.powf(3.5) + 1.0,
                1e-13,
            );
            let want = 1.0 - (1.0 - x).powf(2.5);
            close(
                regularized_incomplete_beta(x, 1.0, 2.5).unwrap() + 1.0,
                want + 1.0,
                1e-13,
            );
        }
        for &a in &[0.5, 2.0, 17.0, 300.0, 20_000.0] {
            // ln B(a, a) cancels ~a in magnitude: precision drops as a grows.
            close(regularized_incomplete_beta(0.5, a, a).unwrap(), 0.5, 1e-9);
        }
        assert!(regularized_incomplete_beta(0.5, 0.0, 1.0).is_err());
    }

    #[test]
    fn f_distribution_known_values() {
        // The 95 % point of F(2, 10) is 4.10 (tables).
        close(f_cdf(4.10, 2.0, 10.0).unwrap(), 0.95, 1e-3);
        close(
            f_cdf(4.10, 2.0, 10.0).unwrap(),
            0.949_922_451_518_916_1,
            1e-12,
        );
        // F(2, d): P(F > f) = (1 + 2f/d)^(−d/2) exactly.
        for &(f, d) in &[(4.10_f64, 10.0_f64), (0.3, 3.0), (25.0, 74.0), (1.7, 7.5)] {
            let want = (1.0 + 2.0 * f / d).powf(-d / 2.0);
            close(f_survival(f, 2.0, d).unwrap(), want, 1e-12);
            close(f_cdf(f, 2.0, d).unwrap(), 1.0 - want, 1e-12);
        }
        // Values from scipy.stats.f.sf (SciPy 1.17).
        close(
            f_survival(3.1534, 12.0, 74.0).unwrap(),
            1.147_071_714_400_476_4e-3,
            1e-8,
        );
        close(
            f_survival(4.7338, 6.0, 38.0).unwrap(),
            1.088_180_455_380_823_1e-3,
            1e-8,
        );
        close(
            f_survival(40.0, 12.0, 74.0).unwrap(),
            1.901_032_017_029_104_7e-27,
            1e-8,
        );
        close(f_survival(0.0, 3.0, 4.0).unwrap(), 1.0, 0.0);
        assert!(f_survival(1.0, 0.0, 4.0).is_err());
    }
}
