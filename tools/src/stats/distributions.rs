//! The F distribution, through the regularised incomplete beta function
//! I_x(a, b), evaluated by its continued fraction with the modified Lentz
//! method, and ln Γ by the Lanczos approximation.

/// Relative precision the continued fraction stops at.
const CF_EPSILON: f64 = 1e-15;
/// Smallest magnitude the Lentz recurrences may divide by.
const CF_TINY: f64 = 1e-300;
/// Terms tried before giving up (convergence takes O(√max(a, b)) terms).
const CF_MAX_TERMS: usize = 100_000;

/// Lanczos approximation, g = 7, nine coefficients (≈ 15 significant digits).
const LANCZOS_G: f64 = 7.0;
const LANCZOS_COEFFICIENTS: [f64; 9] = [
    0.999_999_999_999_809_9,
    676.520_368_121_885_1,
    -1_259.139_216_722_402_8,
    771.323_428_777_653_1,
    -176.615_029_162_140_6,
    12.507_343_278_686_905,
    -0.138_571_095_265_720_12,
    9.984_369_578_019_572e-6,
    1.505_632_735_149_311_6e-7,
];

/// Why a distribution function has no value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DistributionError {
    #[error("degrees of freedom must be finite and positive, got ({num}, {den})")]
    DegreesOfFreedom { num: f64, den: f64 },
    #[error("beta parameters must be finite and positive, got ({a}, {b})")]
    BetaParameters { a: f64, b: f64 },
    #[error(
        "the incomplete beta continued fraction did not converge for a = {a}, b = {b}, x = {x}"
    )]
    NoConvergence { a: f64, b: f64, x: f64 },
}

/// ln Γ(x) for x > 0.
pub fn ln_gamma(x: f64) -> f64 {
    if x < 0.5 {
        // Reflection: Γ(x) Γ(1 − x) = π / sin(πx).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let z = x - 1.0;
    let series = LANCZOS_COEFFICIENTS[1..]
        .iter()
        .enumerate()
        .fold(LANCZOS_COEFFICIENTS[0], |sum, (i, c)| {
            sum + c / (z + (i + 1) as f64)
        });
    let t = z + LANCZOS_G + 0.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (z + 0.5) * t.ln() - t + series.ln()
}

/// ln B(a, b).
fn ln_beta(a: f64, b: f64) -> f64 {
    ln_gamma(a) + ln_gamma(b) - ln_gamma(a + b)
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
    // The continued fraction converges fast below the mean-ish point
    // (a + 1)/(a + b + 2); above it use I_x(a, b) = 1 − I_{1−x}(b, a).
    if x < (a + 1.0) / (a + b + 2.0) {
        beta_series_front(x, a, b)
    } else {
        Ok(1.0 - beta_series_front(1.0 - x, b, a)?)
    }
}

/// x^a (1 − x)^b / (a B(a, b)) times the continued fraction.
fn beta_series_front(x: f64, a: f64, b: f64) -> Result<f64, DistributionError> {
    let ln_front = a * x.ln() + b * (1.0 - x).ln() - ln_beta(a, b);
    Ok(ln_front.exp() * incomplete_beta_fraction(x, a, b)? / a)
}

/// The continued fraction 1/(1 + d₁/(1 + d₂/(1 + …))) of I_x(a, b), with
/// d₂ₘ₊₁ = −(a + m)(a + b + m)x / ((a + 2m)(a + 2m + 1)) and
/// d₂ₘ = m(b − m)x / ((a + 2m − 1)(a + 2m)), by the modified Lentz method.
fn incomplete_beta_fraction(x: f64, a: f64, b: f64) -> Result<f64, DistributionError> {
    let guard = |v: f64| if v.abs() < CF_TINY { CF_TINY } else { v };
    // First partial fraction 1/(1 + …): numerator 1.
    let mut c = 1.0;
    let mut d = 1.0 / guard(1.0 - (a + b) * x / (a + 1.0));
    let mut value = d;
    for m in 1..=CF_MAX_TERMS {
        let m_f = m as f64;
        let even = m_f * (b - m_f) * x / ((a + 2.0 * m_f - 1.0) * (a + 2.0 * m_f));
        d = 1.0 / guard(1.0 + even * d);
        c = guard(1.0 + even / c);
        value *= d * c;
        let odd = -(a + m_f) * (a + b + m_f) * x / ((a + 2.0 * m_f) * (a + 2.0 * m_f + 1.0));
        d = 1.0 / guard(1.0 + odd * d);
        c = guard(1.0 + odd / c);
        let delta = d * c;
        value *= delta;
        if (delta - 1.0).abs() < CF_EPSILON {
            return Ok(value);
        }
    }
    Err(DistributionError::NoConvergence { a, b, x })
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
    fn ln_gamma_matches_factorials_and_half_integers() {
        assert!(ln_gamma(1.0).abs() < 1e-14 && ln_gamma(2.0).abs() < 1e-14);
        close(ln_gamma(10.0), 362_880.0_f64.ln(), 1e-14);
        close(ln_gamma(0.5), std::f64::consts::PI.sqrt().ln(), 1e-13);
        close(ln_gamma(0.1), 9.513_507_698_668_732_f64.ln(), 1e-13);
        close(ln_gamma(100.0), 359.134_205_369_575_4, 1e-14);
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
