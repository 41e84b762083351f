//! Gaussian observation densities with precomputed Cholesky factors (paper §II-A).

use serde::{Deserialize, Serialize};

use crate::{HmmError, Result};

const LN_2PI: f64 = 1.837_877_066_409_345_3;

/// Full or diagonal covariance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CovarianceType {
    /// One full D×D covariance per state (the paper's Σ_i).
    #[default]
    Full,
    /// Only the variances; off-diagonal entries are held at zero.
    Diagonal,
}

/// One state's Gaussian N(μ, Σ), with the inverse Cholesky factor cached so that a density
/// evaluation is one triangular matrix-vector product.
#[derive(Debug, Clone, PartialEq)]
pub struct Gaussian {
    kind: CovarianceType,
    mean: Vec<f64>,
    /// Row-major D×D, symmetric.
    cov: Vec<f64>,
    /// L⁻¹ where Σ = L Lᵀ, lower triangle packed row by row (row i holds i+1 entries);
    /// for a diagonal covariance only the D reciprocal standard deviations.
    inv_chol: Vec<f64>,
    /// −½ (D ln 2π + ln det Σ).
    log_norm: f64,
    /// L⁻¹ μ, so that L⁻¹ (x − μ) = L⁻¹ x − L⁻¹ μ in the batch emission pass.
    whitened_mean: Vec<f64>,
}

impl Gaussian {
    /// Builds a density from a mean and a row-major covariance. The covariance must be
    /// symmetric (to a relative 1e-9) and positive definite; for
    /// [`CovarianceType::Diagonal`] the off-diagonal entries are ignored and stored as zero.
    pub fn new(mean: Vec<f64>, cov: Vec<f64>, kind: CovarianceType, state: usize) -> Result<Self> {
        let d = mean.len();
        if d == 0 {
            return Err(HmmError::InvalidModel {
                reason: format!("state {state}: empty mean"),
            });
        }
        if cov.len() != d * d {
            return Err(HmmError::InvalidModel {
                reason: format!(
                    "state {state}: covariance has {} entries, expected {}",
                    cov.len(),
                    d * d
                ),
            });
        }
        if let Some(v) = mean.iter().chain(cov.iter()).find(|v| !v.is_finite()) {
            return Err(HmmError::InvalidModel {
                reason: format!("state {state}: non-finite parameter {v}"),
            });
        }
        let mut cov = cov;
        match kind {
            CovarianceType::Full => {
                for i in 0..d {
                    for j in 0..i {
                        let (a, b) = (cov[i * d + j], cov[j * d + i]);
                        let scale = (cov[i * d + i] * cov[j * d + j]).abs().sqrt();
                        if (a - b).abs() > 1e-9 * scale.max(f64::MIN_POSITIVE) {
                            return Err(HmmError::InvalidModel {
                                reason: format!(
                                    "state {state}: covariance not symmetric at ({i},{j})"
                                ),
                            });
                        }
                        let m = 0.5 * (a + b);
                        cov[i * d + j] = m;
                        cov[j * d + i] = m;
                    }
                }
            }
            CovarianceType::Diagonal => {
                for i in 0..d {
                    for j in 0..d {
                        if i != j {
                            cov[i * d + j] = 0.0;
                        }
                    }
                }
            }
        }
        let (inv_chol, log_det) =
            factor(&cov, d, kind).map_err(|(pivot, value)| HmmError::NotPositiveDefinite {
                state,
                pivot,
                value,
            })?;
        let whitened_mean = match kind {
            CovarianceType::Diagonal => mean.iter().zip(&inv_chol).map(|(m, p)| m * p).collect(),
            CovarianceType::Full => {
                let mut row = 0;
                (0..d)
                    .map(|i| {
                        let z: f64 = inv_chol[row..row + i + 1]
                            .iter()
                            .zip(&mean)
                            .map(|(p, m)| p * m)
                            .sum();
                        row += i + 1;
                        z
                    })
                    .collect()
            }
        };
        Ok(Gaussian {
            kind,
            mean,
            cov,
            inv_chol,
            log_norm: -0.5 * (d as f64 * LN_2PI + log_det),
            whitened_mean,
        })
    }

    /// Like [`Gaussian::new`], but a covariance that is not positive definite is repaired by
    /// adding a growing multiple of the identity (starting at 1e-10 of its mean variance).
    /// Returns the density and the jitter that was added (0 when none was needed).
    pub(crate) fn new_repaired(
        mean: Vec<f64>,
        mut cov: Vec<f64>,
        kind: CovarianceType,
        state: usize,
    ) -> Result<(Self, f64)> {
        let d = mean.len();
        // Start from 1e-10 of the mean variance; if the variance collapsed to zero (a state fed
        // a single frame), from 1e-12 of the mean's square, and never below 1e-150, so the
        // Mahalanobis term of any sane frame stays far from overflow.
        let var = (0..d).map(|i| cov[i * d + i].abs()).sum::<f64>() / d as f64;
        let mag = mean.iter().map(|m| m * m).sum::<f64>() / d as f64;
        let mut jitter = (1e-10 * var).max(1e-12 * mag).max(1e-150);
        let mut added = 0.0;
        for _ in 0..40 {
            match Gaussian::new(mean.clone(), cov.clone(), kind, state) {
                Ok(g) => return Ok((g, added)),
                Err(HmmError::NotPositiveDefinite { .. }) => {
                    for i in 0..d {
                        cov[i * d + i] += jitter;
                    }
                    added += jitter;
                    jitter *= 10.0;
                }
                Err(e) => return Err(e),
            }
        }
        Gaussian::new(mean, cov, kind, state).map(|g| (g, added))
    }

    /// Dimension D.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// The mean μ.
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    /// The covariance Σ, row-major D×D.
    pub fn covariance(&self) -> &[f64] {
        &self.cov
    }

    /// Full or diagonal.
    pub fn kind(&self) -> CovarianceType {
        self.kind
    }

    /// L⁻¹ packed row by row (or the D reciprocal standard deviations when diagonal).
    pub(crate) fn inv_chol_packed(&self) -> &[f64] {
        &self.inv_chol
    }

    /// L⁻¹ μ.
    pub(crate) fn whitened_mean(&self) -> &[f64] {
        &self.whitened_mean
    }

    /// −½ (D ln 2π + ln det Σ).
    pub(crate) fn log_norm(&self) -> f64 {
        self.log_norm
    }

    /// ln N(x; μ, Σ), the normalised density. `scratch` must hold at least D values; it
    /// exists so that the hot loop never allocates.
    #[inline]
    pub fn log_density(&self, x: &[f64], scratch: &mut [f64]) -> f64 {
        let d = self.mean.len();
        let diff = &mut scratch[..d];
        for ((o, xi), mi) in diff.iter_mut().zip(x).zip(&self.mean) {
            *o = xi - mi;
        }
        let mut maha = 0.0;
        match self.kind {
            CovarianceType::Full => {
                // Fully unrolled for the dimensions that occur (9 robot DOF, 2-3 in tests).
                macro_rules! fixed {
                    ($($n:literal)*) => {
                        match d {
                            $($n => return self.log_norm - 0.5 * maha_fixed::<$n>(&self.inv_chol, diff),)*
                            _ => {}
                        }
                    };
                }
                fixed!(1 2 3 4 5 6 7 8 9 10 11 12);
                let mut row = 0;
                for i in 0..d {
                    let li = &self.inv_chol[row..row + i + 1];
                    let z: f64 = li.iter().zip(&diff[..=i]).map(|(a, b)| a * b).sum();
                    maha += z * z;
                    row += i + 1;
                }
            }
            CovarianceType::Diagonal => {
                for (p, di) in self.inv_chol.iter().zip(diff.iter()) {
                    let z = p * di;
                    maha += z * z;
                }
            }
        }
        self.log_norm - 0.5 * maha
    }
}

/// ‖L⁻¹ d‖² with the packed factor, for a dimension known at compile time.
#[inline(always)]
fn maha_fixed<const D: usize>(inv_chol: &[f64], diff: &[f64]) -> f64 {
    let (Some(p), Some(x)) = (inv_chol.get(..D * (D + 1) / 2), diff.get(..D)) else {
        return f64::NAN; // unreachable: sizes are fixed at construction
    };
    let mut maha = 0.0;
    let mut row = 0;
    for i in 0..D {
        let mut z = 0.0;
        for j in 0..=i {
            z += p[row + j] * x[j];
        }
        maha += z * z;
        row += i + 1;
    }
    maha
}

/// Whether a symmetric row-major matrix is numerically positive definite (Cholesky only,
/// no inverse, no validation: the floor's fast path).
pub(crate) fn is_positive_definite(a: &[f64], d: usize) -> bool {
    let mut l = vec![0.0; d * d];
    for i in 0..d {
        for j in 0..=i {
            let mut s = a[i * d + j];
            for k in 0..j {
                s -= l[i * d + k] * l[j * d + k];
            }
            if i == j {
                if !(s > 1e-14 * a[i * d + i].abs()) || !s.is_finite() {
                    return false;
                }
                l[i * d + i] = s.sqrt();
            } else {
                l[i * d + j] = s / l[j * d + j];
            }
        }
    }
    true
}

/// Cholesky-factors Σ and inverts the factor. Returns (L⁻¹ packed, ln det Σ) or the failing
/// pivot.
fn factor(
    cov: &[f64],
    d: usize,
    kind: CovarianceType,
) -> std::result::Result<(Vec<f64>, f64), (usize, f64)> {
    if kind == CovarianceType::Diagonal {
        let mut inv = Vec::with_capacity(d);
        let mut log_det = 0.0;
        for i in 0..d {
            let v = cov[i * d + i];
            if !(v > 0.0) || !v.is_finite() {
                return Err((i, v));
            }
            inv.push(1.0 / v.sqrt());
            log_det += v.ln();
        }
        return Ok((inv, log_det));
    }
    // Σ = L Lᵀ, L lower triangular, row-major d×d.
    let mut l = vec![0.0; d * d];
    for i in 0..d {
        for j in 0..=i {
            let mut s = cov[i * d + j];
            for k in 0..j {
                s -= l[i * d + k] * l[j * d + k];
            }
            if i == j {
                // A pivot this small relative to the diagonal means Σ is numerically singular:
                // the density would be meaningless even if positive.
                if !(s > 1e-14 * cov[i * d + i].abs()) || !s.is_finite() || s <= 0.0 {
                    return Err((i, s));
                }
                l[i * d + i] = s.sqrt();
            } else {
                l[i * d + j] = s / l[j * d + j];
            }
        }
    }
    let log_det = 2.0 * (0..d).map(|i| l[i * d + i].ln()).sum::<f64>();
    // Invert L by forward substitution, column by column: L X = I.
    let mut inv = vec![0.0; d * d];
    for c in 0..d {
        for i in c..d {
            let mut s = if i == c { 1.0 } else { 0.0 };
            for k in c..i {
                s -= l[i * d + k] * inv[k * d + c];
            }
            inv[i * d + c] = s / l[i * d + i];
        }
    }
    let mut packed = Vec::with_capacity(d * (d + 1) / 2);
    for i in 0..d {
        packed.extend_from_slice(&inv[i * d..i * d + i + 1]);
    }
    Ok((packed, log_det))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn matches_closed_form_for_a_2d_full_covariance() {
        // Σ = [[2, 0.6], [0.6, 1]]: det = 1.64, Σ⁻¹ = [[1, -0.6], [-0.6, 2]] / 1.64.
        let g = Gaussian::new(
            vec![1.0, -1.0],
            vec![2.0, 0.6, 0.6, 1.0],
            CovarianceType::Full,
            0,
        )
        .unwrap();
        let x = [1.5, 0.0];
        let (dx, dy) = (0.5, 1.0);
        let maha = (dx * dx - 2.0 * 0.6 * dx * dy + 2.0 * dy * dy) / 1.64;
        let expected = -0.5 * (2.0 * LN_2PI + 1.64f64.ln() + maha);
        let mut s = [0.0; 2];
        assert_relative_eq!(g.log_density(&x, &mut s), expected, max_relative = 1e-14);
    }

    #[test]
    fn diagonal_ignores_off_diagonals() {
        let g = Gaussian::new(
            vec![0.0, 0.0],
            vec![4.0, 1.0, 1.0, 1.0],
            CovarianceType::Diagonal,
            0,
        )
        .unwrap();
        let mut s = [0.0; 2];
        let expected = -0.5 * (2.0 * LN_2PI + 4f64.ln() + 1.0 / 4.0 + 1.0);
        assert_relative_eq!(
            g.log_density(&[1.0, 1.0], &mut s),
            expected,
            max_relative = 1e-14
        );
    }

    #[test]
    fn rejects_non_spd_and_repairs_when_asked() {
        let cov = vec![1.0, 1.0, 1.0, 1.0]; // singular
        assert!(matches!(
            Gaussian::new(vec![0.0, 0.0], cov.clone(), CovarianceType::Full, 3),
            Err(HmmError::NotPositiveDefinite {
                state: 3,
                pivot: 1,
                ..
            })
        ));
        let (g, jitter) =
            Gaussian::new_repaired(vec![0.0, 0.0], cov, CovarianceType::Full, 3).unwrap();
        assert!(jitter > 0.0);
        let mut s = [0.0; 2];
        assert!(g.log_density(&[0.1, -0.1], &mut s).is_finite());
    }

    #[test]
    fn rejects_asymmetric_and_non_finite() {
        assert!(
            Gaussian::new(
                vec![0.0, 0.0],
                vec![1.0, 0.5, 0.0, 1.0],
                CovarianceType::Full,
                0
            )
            .is_err()
        );
        assert!(
            Gaussian::new(
                vec![f64::NAN, 0.0],
                vec![1.0, 0.0, 0.0, 1.0],
                CovarianceType::Full,
                0
            )
            .is_err()
        );
    }
}
