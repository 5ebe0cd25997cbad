//! One-way MANOVA (paper 000, eqs 32–35 as corrected in MODELS.md).
//!
//! With g groups of n_j p-dimensional samples, W is the within-group and B
//! the between-group sum-of-squares-and-cross-products (SSCP) matrix. The
//! test statistics are functions of the eigenvalues λ_i of W⁻¹B, found as
//! the eigenvalues of the symmetric L⁻¹BL⁻ᵀ with W = LLᵀ (Cholesky). The F
//! approximations are the ones SAS documents (and statsmodels uses), with
//! p features, q = g − 1 hypothesis and v = n − g error degrees of freedom.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::distributions::f_survival;

/// A feature whose within-group residual variance, after regressing it on
/// the features before it, is below this fraction of its own within-group
/// variance counts as collinear (W singular).
const COLLINEAR_FRACTION: f64 = 1e-10;

/// Why the MANOVA could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ManovaError {
    #[error("MANOVA needs at least 2 groups, got {groups}")]
    TooFewGroups { groups: usize },
    #[error("group {group:?} has no samples")]
    EmptyGroup { group: String },
    #[error("sample {index} of group {group:?} has {got} features, expected {expected}")]
    FeatureMismatch {
        group: String,
        index: usize,
        expected: usize,
        got: usize,
    },
    #[error(
        "the within-group SSCP matrix W is singular: {samples} samples in {groups} groups \
         leave {} error degrees of freedom for {features} features (need at least {features})",
        samples.saturating_sub(*groups)
    )]
    TooFewSamples {
        samples: usize,
        groups: usize,
        features: usize,
    },
    #[error(
        "the within-group SSCP matrix W is singular: feature {feature} is constant within \
         every group or a linear combination of the features before it"
    )]
    SingularWithin { feature: usize },
    #[error("F distribution: {0}")]
    Distribution(#[from] super::distributions::DistributionError),
}

/// The samples of one group.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    pub label: String,
    pub samples: Vec<Vec<f64>>,
}

/// Which of the four statistics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Statistic {
    WilksLambda,
    PillaiTrace,
    HotellingLawleyTrace,
    RoyGreatestRoot,
}

impl Statistic {
    /// Name as printed in tables.
    pub fn title(self) -> &'static str {
        match self {
            Statistic::WilksLambda => "Wilks' lambda",
            Statistic::PillaiTrace => "Pillai's trace",
            Statistic::HotellingLawleyTrace => "Hotelling-Lawley trace",
            Statistic::RoyGreatestRoot => "Roy's greatest root",
        }
    }
}

/// One row of the MANOVA table. F and p are `None` when the approximation
/// has no positive degrees of freedom.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MultivariateTest {
    pub statistic: Statistic,
    pub value: f64,
    pub num_df: f64,
    pub den_df: f64,
    pub f_value: Option<f64>,
    pub p_value: Option<f64>,
}

/// Sizes that set the degrees of freedom.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Dimensions {
    /// p: features (`feature_count` in JSON: the report's `features` are
    /// their names).
    #[serde(rename = "feature_count")]
    pub features: usize,
    /// q = g − 1.
    pub hypothesis_df: usize,
    /// v = n − g.
    pub error_df: usize,
}

/// A computed one-way MANOVA.
#[derive(Debug, Clone, PartialEq)]
pub struct Manova {
    /// (label, count, mean vector) per group, in input order.
    pub group_means: Vec<(String, usize, Vec<f64>)>,
    pub within: DMatrix<f64>,
    pub between: DMatrix<f64>,
    /// Eigenvalues of W⁻¹B, largest first, min(p, q) of them.
    pub eigenvalues: Vec<f64>,
    pub dimensions: Dimensions,
    /// Wilks, Pillai, Hotelling–Lawley, Roy, in that order.
    pub tests: [MultivariateTest; 4],
}

/// Runs the one-way MANOVA of the groups.
pub fn one_way_manova(groups: &[Group]) -> Result<Manova, ManovaError> {
    let features = check_groups(groups)?;
    let samples: usize = groups.iter().map(|g| g.samples.len()).sum();
    if samples < groups.len() + features {
        return Err(ManovaError::TooFewSamples {
            samples,
            groups: groups.len(),
            features,
        });
    }
    let means: Vec<DVector<f64>> = groups.iter().map(|g| group_mean(&g.samples)).collect();
    let within = within_sscp(groups, &means);
    let between = between_sscp(groups, &means);
    let dimensions = Dimensions {
        features,
        hypothesis_df: groups.len() - 1,
        error_df: samples - groups.len(),
    };
    let mut eigenvalues = eigenvalues_of_within_inverse_between(&within, &between)?;
    eigenvalues.truncate(features.min(dimensions.hypothesis_df));
    let tests = multivariate_tests(&eigenvalues, dimensions)?;
    let group_means = groups
        .iter()
        .zip(&means)
        .map(|(g, m)| {
            (
                g.label.clone(),
                g.samples.len(),
                m.iter().copied().collect(),
            )
        })
        .collect();
    Ok(Manova {
        group_means,
        within,
        between,
        eigenvalues,
        dimensions,
        tests,
    })
}

/// Number of features, after checking every group is non-empty and every
/// sample has the same length.
fn check_groups(groups: &[Group]) -> Result<usize, ManovaError> {
    if groups.len() < 2 {
        return Err(ManovaError::TooFewGroups {
            groups: groups.len(),
        });
    }
    let expected = groups[0].samples.first().map_or(0, Vec::len);
    for group in groups {
        if group.samples.is_empty() {
            return Err(ManovaError::EmptyGroup {
                group: group.label.clone(),
            });
        }
        if let Some((index, s)) = group
            .samples
            .iter()
            .enumerate()
            .find(|(_, s)| s.len() != expected)
        {
            return Err(ManovaError::FeatureMismatch {
                group: group.label.clone(),
                index,
                expected,
                got: s.len(),
            });
        }
    }
    Ok(expected)
}

fn group_mean(samples: &[Vec<f64>]) -> DVector<f64> {
    let sum = samples
        .iter()
        .fold(DVector::zeros(samples[0].len()), |acc, s| {
            acc + DVector::from_column_slice(s)
        });
    sum / samples.len() as f64
}

/// W = Σ_j Σ_i (x_ij − m_j)(x_ij − m_j)ᵀ.
fn within_sscp(groups: &[Group], means: &[DVector<f64>]) -> DMatrix<f64> {
    let p = means[0].len();
    let mut w = DMatrix::zeros(p, p);
    for (group, mean) in groups.iter().zip(means) {
        for sample in &group.samples {
            let d = DVector::from_column_slice(sample) - mean;
            w += &d * d.transpose();
        }
    }
    w
}

/// B = Σ_j n_j (m_j − m)(m_j − m)ᵀ with m the grand mean.
fn between_sscp(groups: &[Group], means: &[DVector<f64>]) -> DMatrix<f64> {
    let p = means[0].len();
    let n: usize = groups.iter().map(|g| g.samples.len()).sum();
    let grand = groups
        .iter()
        .zip(means)
        .fold(DVector::zeros(p), |acc, (g, m)| {
            acc + m * g.samples.len() as f64
        })
        / n as f64;
    let mut b = DMatrix::zeros(p, p);
    for (group, mean) in groups.iter().zip(means) {
        let d = mean - &grand;
        b += (&d * d.transpose()) * group.samples.len() as f64;
    }
    b
}

/// Eigenvalues of W⁻¹B, largest first, as those of the symmetric
/// L⁻¹BL⁻ᵀ with W = LLᵀ; round-off negatives are set to 0.
pub fn eigenvalues_of_within_inverse_between(
    within: &DMatrix<f64>,
    between: &DMatrix<f64>,
) -> Result<Vec<f64>, ManovaError> {
    let lower = within_cholesky_factor(within)?;
    let l_inv_b = lower
        .solve_lower_triangular(between)
        .ok_or(ManovaError::SingularWithin { feature: 0 })?;
    // L⁻¹BL⁻ᵀ = L⁻¹(L⁻¹B)ᵀ because B is symmetric.
    let symmetric = lower
        .solve_lower_triangular(&l_inv_b.transpose())
        .ok_or(ManovaError::SingularWithin { feature: 0 })?;
    let symmetric = (&symmetric + symmetric.transpose()) * 0.5;
    let mut eigenvalues: Vec<f64> = symmetric
        .symmetric_eigenvalues()
        .iter()
        .map(|&l| l.max(0.0))
        .collect();
    eigenvalues.sort_by(|a, b| b.total_cmp(a));
    Ok(eigenvalues)
}

/// L with W = LLᵀ, refusing a singular or numerically collinear W. L_ii²/W_ii
/// is the fraction of feature i's within-group variance not explained by
/// features 0..i, so a tiny value flags that feature.
fn within_cholesky_factor(within: &DMatrix<f64>) -> Result<DMatrix<f64>, ManovaError> {
    if let Some(feature) =
        (0..within.nrows()).find(|&i| !within[(i, i)].is_finite() || within[(i, i)] <= 0.0)
    {
        return Err(ManovaError::SingularWithin { feature });
    }
    let chol = within
        .clone()
        .cholesky()
        .ok_or_else(|| ManovaError::SingularWithin {
            feature: first_collinear_feature(within),
        })?;
    let lower = chol.l();
    if let Some(feature) =
        (0..within.nrows()).find(|&i| lower[(i, i)].powi(2) < COLLINEAR_FRACTION * within[(i, i)])
    {
        return Err(ManovaError::SingularWithin { feature });
    }
    Ok(lower)
}

/// First i whose leading (i + 1)×(i + 1) block of W is not positive definite.
fn first_collinear_feature(within: &DMatrix<f64>) -> usize {
    (1..=within.nrows())
        .find(|&k| {
            within
                .view((0, 0), (k, k))
                .into_owned()
                .cholesky()
                .is_none()
        })
        .map_or(0, |k| k - 1)
}

/// The four statistics and their F approximations from the eigenvalues.
pub fn multivariate_tests(
    eigenvalues: &[f64],
    dims: Dimensions,
) -> Result<[MultivariateTest; 4], ManovaError> {
    Ok([
        wilks_test(eigenvalues, dims)?,
        pillai_test(eigenvalues, dims)?,
        hotelling_lawley_test(eigenvalues, dims)?,
        roy_test(eigenvalues, dims)?,
    ])
}

/// (p, q, v, s = min(p, q), m = (|p − q| − 1)/2, n = (v − p − 1)/2).
fn sas_parameters(dims: Dimensions) -> (f64, f64, f64, f64, f64, f64) {
    let p = dims.features as f64;
    let q = dims.hypothesis_df as f64;
    let v = dims.error_df as f64;
    let s = p.min(q);
    let m = ((p - q).abs() - 1.0) / 2.0;
    let n = (v - p - 1.0) / 2.0;
    (p, q, v, s, m, n)
}

/// Builds the table row, leaving F and p out when the df are not positive.
fn test_row(
    statistic: Statistic,
    value: f64,
    num_df: f64,
    den_df: f64,
    f_value: f64,
) -> Result<MultivariateTest, ManovaError> {
    let usable = num_df > 0.0
        && den_df > 0.0
        && num_df.is_finite()
        && den_df.is_finite()
        && f_value.is_finite();
    let (f_value, p_value) = if usable {
        (Some(f_value), Some(f_survival(f_value, num_df, den_df)?))
    } else {
        (None, None)
    };
    Ok(MultivariateTest {
        statistic,
        value,
        num_df,
        den_df,
        f_value,
        p_value,
    })
}

/// Wilks' Λ = Π 1/(1 + λ_i) with Rao's F: t = √((p²q² − 4)/(p² + q² − 5))
/// (1 when that denominator is not positive), df = (pq, rt − 2u) with
/// r = v − (p − q + 1)/2, u = (pq − 2)/4, F = (1 − Λ^{1/t})/Λ^{1/t} · df₂/df₁.
fn wilks_test(eigenvalues: &[f64], dims: Dimensions) -> Result<MultivariateTest, ManovaError> {
    let (p, q, v, ..) = sas_parameters(dims);
    let lambda: f64 = eigenvalues.iter().map(|l| 1.0 / (1.0 + l)).product();
    let r = v - (p - q + 1.0) / 2.0;
    let u = (p * q - 2.0) / 4.0;
    let t = if p * p + q * q - 5.0 > 0.0 {
        ((p * p * q * q - 4.0) / (p * p + q * q - 5.0)).sqrt()
    } else {
        1.0
    };
    let num_df = p * q;
    let den_df = r * t - 2.0 * u;
    let root = lambda.powf(1.0 / t);
    let f = (1.0 - root) / root * den_df / num_df;
    test_row(Statistic::WilksLambda, lambda, num_df, den_df, f)
}

/// Pillai's V = Σ λ/(1 + λ), F = df₂/df₁ · V/(s − V) with
/// df = (s(2m + s + 1), s(2n + s + 1)).
fn pillai_test(eigenvalues: &[f64], dims: Dimensions) -> Result<MultivariateTest, ManovaError> {
    let (.., s, m, n) = sas_parameters(dims);
    let trace: f64 = eigenvalues.iter().map(|l| l / (1.0 + l)).sum();
    let num_df = s * (2.0 * m + s + 1.0);
    let den_df = s * (2.0 * n + s + 1.0);
    let f = den_df / num_df * trace / (s - trace);
    test_row(Statistic::PillaiTrace, trace, num_df, den_df, f)
}

/// Hotelling–Lawley U = Σ λ. For n > 0 McKeon's approximation:
/// b = (p + 2n)(q + 2n)/(2(2n + 1)(n − 1)), df = (pq, 4 + (pq + 2)/(b − 1)),
/// c = (df₂ − 2)/(2n), F = df₂/df₁ · U/c; otherwise Pillai–Samson's:
/// df = (s(2m + s + 1), 2(sn + 1)), F = 2(sn + 1)U/(s²(2m + s + 1)).
fn hotelling_lawley_test(
    eigenvalues: &[f64],
    dims: Dimensions,
) -> Result<MultivariateTest, ManovaError> {
    let (p, q, _, s, m, n) = sas_parameters(dims);
    let trace: f64 = eigenvalues.iter().sum();
    let (num_df, den_df, f) = if n > 0.0 {
        let b = (p + 2.0 * n) * (q + 2.0 * n) / (2.0 * (2.0 * n + 1.0) * (n - 1.0));
        let num_df = p * q;
        let den_df = 4.0 + (p * q + 2.0) / (b - 1.0);
        let c = (den_df - 2.0) / (2.0 * n);
        (num_df, den_df, den_df / num_df * trace / c)
    } else {
        let num_df = s * (2.0 * m + s + 1.0);
        let den_df = 2.0 * (s * n + 1.0);
        (
            num_df,
            den_df,
            den_df * trace / (s * s * (2.0 * m + s + 1.0)),
        )
    };
    test_row(Statistic::HotellingLawleyTrace, trace, num_df, den_df, f)
}

/// Roy's Θ = max λ with the upper-bound F: r = max(p, q),
/// df = (r, v − r + q), F = df₂/df₁ · Θ.
fn roy_test(eigenvalues: &[f64], dims: Dimensions) -> Result<MultivariateTest, ManovaError> {
    let (p, q, v, ..) = sas_parameters(dims);
    let largest = eigenvalues.iter().copied().fold(0.0, f64::max);
    let r = p.max(q);
    let num_df = r;
    let den_df = v - r + q;
    test_row(
        Statistic::RoyGreatestRoot,
        largest,
        num_df,
        den_df,
        den_df / num_df * largest,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's design: 45 samples, 3 shapes, 6 resistance features.
    const PAPER: Dimensions = Dimensions {
        features: 6,
        hypothesis_df: 2,
        error_df: 42,
    };

    fn close(got: f64, want: f64, tol: f64) {
        assert!((got - want).abs() <= tol, "got {got}, want {want} ± {tol}");
    }

    /// An SPD W = LLᵀ and B = L diag(λ) Lᵀ: W⁻¹B = L⁻ᵀ diag(λ) Lᵀ has
    /// exactly the eigenvalues λ.
    fn matrices_with_eigenvalues(eigenvalues: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
        let p = eigenvalues.len();
        let lower = DMatrix::from_fn(p, p, |i, j| match i.cmp(&j) {
            std::cmp::Ordering::Equal => 1.5 + i as f64,
            std::cmp::Ordering::Greater => 0.3 * (i + 2 * j) as f64 - 0.7,
            std::cmp::Ordering::Less => 0.0,
        });
        let within = &lower * lower.transpose();
        let between = &lower
            * DMatrix::from_diagonal(&DVector::from_column_slice(eigenvalues))
            * lower.transpose();
        (within, between)
    }

    #[test]
    fn paper_eigenvalues_give_the_papers_table_2() {
        let (w, b) = matrices_with_eigenvalues(&[0.0, 0.3072, 0.0, 0.7474, 0.0, 0.0]);
        let mut eigenvalues = eigenvalues_of_within_inverse_between(&w, &b).unwrap();
        close(eigenvalues[0], 0.7474, 1e-10);
        close(eigenvalues[1], 0.3072, 1e-10);
        eigenvalues.truncate(2);
        let [wilks, pillai, hl, roy] = multivariate_tests(&eigenvalues, PAPER).unwrap();
        close(wilks.value, 0.4378, 5e-5);
        close(pillai.value, 0.6627, 5e-5);
        close(hl.value, 1.0546, 5e-5);
        close(roy.value, 0.7474, 5e-5);
        // det W / det(W + B) is the same Λ.
        close(
            wilks.value,
            w.determinant() / (&w + &b).determinant(),
            1e-12,
        );
        // The paper's F values (its eigenvalues are rounded to 4 digits).
        close(wilks.f_value.unwrap(), 3.1534, 2e-3);
        close(pillai.f_value.unwrap(), 3.1387, 2e-3);
        close(hl.f_value.unwrap(), 3.1930, 2e-3);
        close(roy.f_value.unwrap(), 4.7338, 2e-3);
        assert_eq!((wilks.num_df, wilks.den_df), (12.0, 74.0));
        assert_eq!((pillai.num_df, pillai.den_df), (12.0, 76.0));
        assert_eq!((roy.num_df, roy.den_df), (6.0, 38.0));
        close(hl.den_df, 54.553_191_489_361_7, 1e-9);
        for test in [&wilks, &pillai, &hl, &roy] {
            let p = test.p_value.unwrap();
            assert!(p > 0.0009 && p < 0.0018, "{:?}: p = {p}", test.statistic);
        }
    }

    fn groups_from(rows: &[(&str, &[f64])]) -> Vec<Group> {
        let mut groups: Vec<Group> = Vec::new();
        for (label, x) in rows {
            match groups.iter_mut().find(|g| g.label == *label) {
                Some(g) => g.samples.push(x.to_vec()),
                None => groups.push(Group {
                    label: (*label).to_owned(),
                    samples: vec![x.to_vec()],
                }),
            }
        }
        groups
    }

    #[test]
    fn sscp_matrices_by_hand() {
        let groups = groups_from(&[
            ("a", &[1.0, 2.0]),
            ("a", &[3.0, 2.0]),
            ("a", &[2.0, 5.0]),
            ("b", &[6.0, 1.0]),
            ("b", &[8.0, 3.0]),
            ("b", &[7.0, 2.0]),
        ]);
        let m = one_way_manova(&groups).unwrap();
        assert_eq!(m.group_means[0], ("a".to_owned(), 3, vec![2.0, 3.0]));
        assert_eq!(m.group_means[1].2, vec![7.0, 2.0]);
        // a: deviations (−1,−1), (1,−1), (0,2); b: (−1,−1), (1,1), (0,0).
        assert_eq!(
            m.within,
            DMatrix::from_row_slice(2, 2, &[4.0, 2.0, 2.0, 8.0])
        );
        // Grand mean (4.5, 2.5); each group mean is ±(2.5, −0.5) from it.
        assert_eq!(
            m.between,
            DMatrix::from_row_slice(2, 2, &[37.5, -7.5, -7.5, 1.5])
        );
        assert_eq!(m.eigenvalues.len(), 1);
        let wilks = &m.tests[0];
        close(
            wilks.value,
            m.within.determinant() / (&m.within + &m.between).determinant(),
            1e-12,
        );
        // Two groups: all four F's are the same exact F(p, v − p + 1).
        for test in &m.tests[1..] {
            close(test.f_value.unwrap(), wilks.f_value.unwrap(), 1e-9);
            close(test.p_value.unwrap(), wilks.p_value.unwrap(), 1e-12);
        }
    }

    #[test]
    fn singular_within_is_refused_clearly() {
        // Feature 1 = 2 · feature 0 exactly.
        let groups = groups_from(&[
            ("a", &[1.0, 2.0]),
            ("a", &[2.0, 4.0]),
            ("b", &[3.0, 6.0]),
            ("b", &[5.0, 10.0]),
        ]);
        let err = one_way_manova(&groups).unwrap_err();
        assert_eq!(err, ManovaError::SingularWithin { feature: 1 });
        assert!(err.to_string().contains("singular"));
        let constant = groups_from(&[
            ("a", &[1.0, 7.0]),
            ("a", &[2.0, 7.0]),
            ("b", &[3.0, 9.0]),
            ("b", &[5.0, 9.0]),
        ]);
        assert_eq!(
            one_way_manova(&constant).unwrap_err(),
            ManovaError::SingularWithin { feature: 1 }
        );
        let few = groups_from(&[("a", &[1.0, 2.0]), ("b", &[3.0, 1.0]), ("b", &[5.0, 2.0])]);
        assert!(matches!(
            one_way_manova(&few).unwrap_err(),
            ManovaError::TooFewSamples { .. }
        ));
        let one = groups_from(&[("a", &[1.0]), ("a", &[2.0])]);
        assert_eq!(
            one_way_manova(&one).unwrap_err(),
            ManovaError::TooFewGroups { groups: 1 }
        );
    }
}
