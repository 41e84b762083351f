//! The left-to-right Gaussian HMM itself: parameters, validation, segment initialisation.

use serde::{Deserialize, Serialize};

use crate::{
    CovarianceFloor, CovarianceType, Gaussian, HmmConfig, HmmError, Result, Sequence, Topology,
};

/// A left-to-right HMM with one Gaussian per state (paper §II-A).
///
/// It always starts in state 0. Only the transitions its [`Topology`] allows are ever
/// non-zero; training keeps the others exactly zero. The cached Cholesky factors make a
/// density evaluation a triangular product, so scoring never factorises.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "HmmData", into = "HmmData")]
pub struct Hmm {
    pub(crate) config: HmmConfig,
    pub(crate) dim: usize,
    /// Row-major N×N transition probabilities.
    pub(crate) trans: Vec<f64>,
    /// ln of `trans` (−∞ where forbidden).
    pub(crate) log_trans: Vec<f64>,
    pub(crate) states: Vec<Gaussian>,
    /// Mean number of frames per training sequence spent in each state (Σ_t γ_t(i) / #seqs),
    /// from the last training run; used to time the absorbing last state on replay.
    pub(crate) occupancy: Vec<f64>,
}

/// Serialised form: only what cannot be derived. Loading re-validates and re-factorises.
#[derive(Serialize, Deserialize)]
struct HmmData {
    config: HmmConfig,
    dim: usize,
    transmat: Vec<Vec<f64>>,
    means: Vec<Vec<f64>>,
    covars: Vec<Vec<f64>>,
    occupancy: Vec<f64>,
}

impl TryFrom<HmmData> for Hmm {
    type Error = HmmError;
    fn try_from(d: HmmData) -> Result<Self> {
        if d.covars.iter().any(|c| c.len() != d.dim * d.dim) {
            return Err(HmmError::InvalidModel {
                reason: "covariance of the wrong size".into(),
            });
        }
        let mut hmm = Hmm::from_parameters(d.config, &d.transmat, &d.means, &d.covars)?;
        if d.occupancy.len() != hmm.n_states()
            || d.occupancy.iter().any(|o| !(o.is_finite() && *o >= 0.0))
        {
            return Err(HmmError::InvalidModel {
                reason: "occupancy must hold one finite non-negative value per state".into(),
            });
        }
        hmm.occupancy = d.occupancy;
        Ok(hmm)
    }
}

impl From<Hmm> for HmmData {
    fn from(h: Hmm) -> Self {
        let n = h.n_states();
        HmmData {
            config: h.config,
            dim: h.dim,
            transmat: (0..n)
                .map(|i| h.trans[i * n..(i + 1) * n].to_vec())
                .collect(),
            means: h.states.iter().map(|g| g.mean().to_vec()).collect(),
            covars: h.states.iter().map(|g| g.covariance().to_vec()).collect(),
            occupancy: h.occupancy,
        }
    }
}

/// Whether `topology` allows i→j in an N-state model.
pub(crate) fn allowed(topology: Topology, n: usize, i: usize, j: usize) -> bool {
    if i == n - 1 {
        return j == i; // absorbing last state
    }
    match topology {
        Topology::LeftToRight => j == i || j == i + 1,
        Topology::LeftToRightSkip => j == i || j == i + 1 || (j == i + 2 && j < n),
    }
}

/// The initial transition matrix: uniform over the allowed moves of each row.
fn initial_transmat(topology: Topology, n: usize) -> Vec<f64> {
    let mut t = vec![0.0; n * n];
    for i in 0..n {
        let k = (0..n).filter(|&j| allowed(topology, n, i, j)).count() as f64;
        for j in 0..n {
            if allowed(topology, n, i, j) {
                t[i * n + j] = 1.0 / k;
            }
        }
    }
    t
}

impl Hmm {
    /// Builds a model from explicit parameters: `transmat` N×N (rows sum to 1, zero wherever
    /// the topology forbids a move), `means` N×D, `covars` N×(D·D) row-major.
    pub fn from_parameters(
        config: HmmConfig,
        transmat: &[Vec<f64>],
        means: &[Vec<f64>],
        covars: &[Vec<f64>],
    ) -> Result<Self> {
        config.validate()?;
        let n = config.n_states;
        if transmat.len() != n || means.len() != n || covars.len() != n {
            return Err(HmmError::InvalidModel {
                reason: format!(
                    "expected {n} states, got transmat {}, means {}, covars {}",
                    transmat.len(),
                    means.len(),
                    covars.len()
                ),
            });
        }
        let dim = means[0].len();
        let mut trans = Vec::with_capacity(n * n);
        for (i, row) in transmat.iter().enumerate() {
            if row.len() != n {
                return Err(HmmError::InvalidModel {
                    reason: format!("transmat row {i} has {} entries", row.len()),
                });
            }
            let mut sum = 0.0;
            for (j, &p) in row.iter().enumerate() {
                if !(p.is_finite() && (0.0..=1.0).contains(&p)) {
                    return Err(HmmError::InvalidModel {
                        reason: format!("transmat[{i}][{j}] = {p} is not a probability"),
                    });
                }
                if p != 0.0 && !allowed(config.topology, n, i, j) {
                    return Err(HmmError::InvalidModel {
                        reason: format!("transmat[{i}][{j}] = {p} is forbidden by the topology"),
                    });
                }
                sum += p;
            }
            if (sum - 1.0).abs() > 1e-9 {
                return Err(HmmError::InvalidModel {
                    reason: format!("transmat row {i} sums to {sum}"),
                });
            }
            trans.extend_from_slice(row);
        }
        let mut states = Vec::with_capacity(n);
        for (k, (m, c)) in means.iter().zip(covars).enumerate() {
            if m.len() != dim {
                return Err(HmmError::DimensionMismatch {
                    expected: dim,
                    got: m.len(),
                });
            }
            states.push(Gaussian::new(m.clone(), c.clone(), config.covariance, k)?);
        }
        let mut hmm = Hmm {
            config,
            dim,
            log_trans: Vec::new(),
            trans,
            states,
            occupancy: vec![0.0; n],
        };
        hmm.refresh_log_trans();
        Ok(hmm)
    }

    pub(crate) fn refresh_log_trans(&mut self) {
        self.log_trans = self
            .trans
            .iter()
            .map(|&p| if p > 0.0 { p.ln() } else { f64::NEG_INFINITY })
            .collect();
    }

    /// Deterministic initialisation by equal time bins (the "segment" rule): frame t of a
    /// length-T sequence goes to state ⌊t·N/T⌋; each state's mean and covariance are those of
    /// its pooled frames, plus `init_ridge`·I. A state that gets no frame (sequences shorter
    /// than N) takes the mean interpolated between its nearest non-empty neighbours and the
    /// covariance of all frames.
    pub fn init_segment(config: HmmConfig, sequences: &[&Sequence]) -> Result<Self> {
        config.validate()?;
        let dim = check_sequences(&config, sequences)?;
        let n = config.n_states;
        let d = dim;
        let mut counts = vec![0usize; n];
        let mut sums = vec![0.0; n * d];
        for s in sequences {
            let t_len = s.len();
            for (t, x) in s.frames().enumerate() {
                let k = t * n / t_len;
                counts[k] += 1;
                for (a, b) in sums[k * d..(k + 1) * d].iter_mut().zip(x) {
                    *a += b;
                }
            }
        }
        let mut means: Vec<Option<Vec<f64>>> = (0..n)
            .map(|k| {
                (counts[k] > 0).then(|| {
                    sums[k * d..(k + 1) * d]
                        .iter()
                        .map(|v| v / counts[k] as f64)
                        .collect()
                })
            })
            .collect();
        // Centered second pass for the covariances (closer to the reference's rounding).
        let mut covs = vec![0.0; n * d * d];
        for s in sequences {
            let t_len = s.len();
            for (t, x) in s.frames().enumerate() {
                let k = t * n / t_len;
                let Some(m) = &means[k] else { continue };
                let c = &mut covs[k * d * d..(k + 1) * d * d];
                for i in 0..d {
                    let di = x[i] - m[i];
                    for j in 0..=i {
                        c[i * d + j] += di * (x[j] - m[j]);
                    }
                }
            }
        }
        // Only needed for a state without frames (sequences shorter than N); its D² work per
        // frame is a few percent of a whole fit.
        let global = counts.contains(&0).then(|| global_covariance(sequences, d));
        let fill = interpolate_missing(&mut means);
        let mut cov_out = Vec::with_capacity(n);
        for k in 0..n {
            let mut c = if counts[k] > 0 {
                let c = &covs[k * d * d..(k + 1) * d * d];
                let mut full = vec![0.0; d * d];
                for i in 0..d {
                    for j in 0..=i {
                        let v = c[i * d + j] / counts[k] as f64;
                        full[i * d + j] = v;
                        full[j * d + i] = v;
                    }
                }
                full
            } else {
                global.clone().unwrap_or_default()
            };
            for i in 0..d {
                c[i * d + i] += config.init_ridge;
            }
            cov_out.push(c);
        }
        let trans = initial_transmat(config.topology, n);
        let mut states = Vec::with_capacity(n);
        for (k, (m, c)) in fill.into_iter().zip(cov_out).enumerate() {
            let c = project_floor(c, d, config.floor, config.covariance);
            let (g, _) = Gaussian::new_repaired(m, c, config.covariance, k)?;
            states.push(g);
        }
        let mut occupancy = counts
            .iter()
            .map(|&c| c as f64 / sequences.len() as f64)
            .collect::<Vec<_>>();
        occupancy.truncate(n);
        let mut hmm = Hmm {
            config,
            dim,
            log_trans: Vec::new(),
            trans,
            states,
            occupancy,
        };
        hmm.refresh_log_trans();
        Ok(hmm)
    }

    /// Number of states N.
    pub fn n_states(&self) -> usize {
        self.config.n_states
    }

    /// Observation dimension D.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The configuration it was built and is retrained with.
    pub fn config(&self) -> &HmmConfig {
        &self.config
    }

    /// Transition probability i→j.
    pub fn transition(&self, i: usize, j: usize) -> f64 {
        self.trans[i * self.n_states() + j]
    }

    /// Row-major N×N transition matrix.
    pub fn transmat(&self) -> &[f64] {
        &self.trans
    }

    /// The state densities, left to right.
    pub fn states(&self) -> &[Gaussian] {
        &self.states
    }

    /// Mean frames per training sequence in each state (from the last training run).
    pub fn occupancy(&self) -> &[f64] {
        &self.occupancy
    }

    /// Whether every forbidden transition is exactly zero (always true; exposed for tests
    /// and for checking loaded models).
    pub fn is_left_to_right(&self) -> bool {
        let n = self.n_states();
        (0..n).all(|i| {
            (0..n).all(|j| allowed(self.config.topology, n, i, j) || self.trans[i * n + j] == 0.0)
        })
    }
}

/// Validates training sequences against the config; returns their common dimension.
pub(crate) fn check_sequences(config: &HmmConfig, sequences: &[&Sequence]) -> Result<usize> {
    let first = sequences.first().ok_or(HmmError::NoSequences)?;
    let dim = first.dim();
    for (i, s) in sequences.iter().enumerate() {
        if s.dim() != dim {
            return Err(HmmError::DimensionMismatch {
                expected: dim,
                got: s.dim(),
            });
        }
        if s.len() < config.min_sequence_len {
            return Err(HmmError::SequenceTooShort {
                sequence: i,
                len: s.len(),
                min: config.min_sequence_len,
            });
        }
    }
    Ok(dim)
}

fn global_covariance(sequences: &[&Sequence], d: usize) -> Vec<f64> {
    let n: usize = sequences.iter().map(|s| s.len()).sum();
    let mut mean = vec![0.0; d];
    for x in sequences.iter().flat_map(|s| s.frames()) {
        for (m, v) in mean.iter_mut().zip(x) {
            *m += v / n as f64;
        }
    }
    let mut c = vec![0.0; d * d];
    for x in sequences.iter().flat_map(|s| s.frames()) {
        for i in 0..d {
            for j in 0..d {
                c[i * d + j] += (x[i] - mean[i]) * (x[j] - mean[j]) / n as f64;
            }
        }
    }
    c
}

/// Fills states without frames by linear interpolation between the nearest filled ones
/// (or copies the nearest one at either end). At least one state is always filled.
fn interpolate_missing(means: &mut [Option<Vec<f64>>]) -> Vec<Vec<f64>> {
    let n = means.len();
    let filled: Vec<usize> = (0..n).filter(|&k| means[k].is_some()).collect();
    let get = |k: usize, m: &[Option<Vec<f64>>]| m[k].clone().unwrap_or_default();
    (0..n)
        .map(|k| {
            if let Some(m) = &means[k] {
                return m.clone();
            }
            let before = filled.iter().rev().find(|&&f| f < k).copied();
            let after = filled.iter().find(|&&f| f > k).copied();
            match (before, after) {
                (Some(a), Some(b)) => {
                    let w = (k - a) as f64 / (b - a) as f64;
                    get(a, means)
                        .iter()
                        .zip(get(b, means))
                        .map(|(x, y)| x + w * (y - x))
                        .collect()
                }
                (Some(a), None) => get(a, means),
                (None, Some(b)) => get(b, means),
                (None, None) => Vec::new(),
            }
        })
        .collect()
}

/// Applies the covariance floor that holds *before* factorisation: eigenvalue clipping for
/// [`CovarianceFloor::MinEigenvalue`], the ridge for [`CovarianceFloor::Ridge`] is added by
/// the M-step itself (not here, so that init matches hmmlearn's), and nothing for `None`.
pub(crate) fn project_floor(
    mut cov: Vec<f64>,
    d: usize,
    floor: CovarianceFloor,
    kind: CovarianceType,
) -> Vec<f64> {
    let CovarianceFloor::MinEigenvalue(lambda) = floor else {
        return cov;
    };
    if lambda == 0.0 {
        return cov;
    }
    if kind == CovarianceType::Diagonal {
        for i in 0..d {
            cov[i * d + i] = cov[i * d + i].max(lambda);
        }
        return cov;
    }
    // Fast path: Σ − λI positive definite means every eigenvalue already exceeds λ.
    let mut shifted = cov.clone();
    for i in 0..d {
        shifted[i * d + i] -= lambda;
    }
    if crate::gaussian::is_positive_definite(&shifted, d) {
        return cov;
    }
    clip_eigenvalues(&cov, d, lambda)
}

/// V·diag(max(sᵢ, λ))·Vᵀ for the symmetric eigendecomposition V·diag(s)·Vᵀ of `cov`.
fn clip_eigenvalues(cov: &[f64], d: usize, lambda: f64) -> Vec<f64> {
    let (eig, v) = symmetric_eigen(cov, d);
    let eig: Vec<f64> = eig.iter().map(|s| s.max(lambda)).collect();
    let mut out = vec![0.0; d * d];
    for i in 0..d {
        for j in 0..=i {
            let s: f64 = (0..d).map(|k| v[i * d + k] * eig[k] * v[j * d + k]).sum();
            out[i * d + j] = s;
            out[j * d + i] = s;
        }
    }
    out
}

/// Eigenvalues s and eigenvectors (the columns of V, row-major) of a symmetric matrix:
/// Householder reduction to tridiagonal form, then implicit symmetric QR steps with the
/// Wilkinson shift (Golub & Van Loan, Algorithms 8.3.1 and 8.3.2). For the 9×9 covariances
/// of training this costs about a quarter of cyclic Jacobi to the same accuracy
/// (‖V diag(s) Vᵀ − Σ‖ ≈ 1e-16‖Σ‖); the clipping runs in nearly every M-step.
fn symmetric_eigen(a: &[f64], d: usize) -> (Vec<f64>, Vec<f64>) {
    let mut t = a.to_vec();
    let mut q = vec![0.0; d * d];
    for i in 0..d {
        q[i * d + i] = 1.0;
    }
    // Householder: T = Qᵀ A Q tridiagonal, one reflection I − β v vᵀ per column.
    let mut v = vec![0.0; d];
    let mut p = vec![0.0; d];
    for k in 0..d.saturating_sub(2) {
        let m = d - k - 1; // length of the part of column k below the diagonal
        let norm = (k + 1..d).map(|i| t[i * d + k].powi(2)).sum::<f64>().sqrt();
        if norm == 0.0 {
            continue;
        }
        let x0 = t[(k + 1) * d + k];
        let alpha = if x0 > 0.0 { -norm } else { norm };
        for (j, vj) in v[..m].iter_mut().enumerate() {
            *vj = t[(k + 1 + j) * d + k];
        }
        v[0] -= alpha;
        let vv: f64 = v[..m].iter().map(|x| x * x).sum();
        if vv == 0.0 {
            continue;
        }
        let beta = 2.0 / vv;
        // Trailing block B ← H B H = B − v wᵀ − w vᵀ with p = β B v, w = p − (β pᵀv / 2) v.
        for r in 0..m {
            let row = &t[(k + 1 + r) * d + k + 1..(k + 1 + r) * d + d];
            p[r] = beta * row.iter().zip(&v[..m]).map(|(b, x)| b * x).sum::<f64>();
        }
        let half = 0.5 * beta * p[..m].iter().zip(&v[..m]).map(|(a, b)| a * b).sum::<f64>();
        for r in 0..m {
            p[r] -= half * v[r];
        }
        for r in 0..m {
            for c in 0..m {
                t[(k + 1 + r) * d + k + 1 + c] -= v[r] * p[c] + p[r] * v[c];
            }
        }
        for i in k + 1..d {
            t[i * d + k] = 0.0;
            t[k * d + i] = 0.0;
        }
        t[(k + 1) * d + k] = alpha;
        t[k * d + k + 1] = alpha;
        // Q ← Q H on columns k+1..d.
        for r in 0..d {
            let row = &mut q[r * d + k + 1..r * d + d];
            let s = beta * row.iter().zip(&v[..m]).map(|(a, b)| a * b).sum::<f64>();
            for (x, vj) in row.iter_mut().zip(&v[..m]) {
                *x -= s * vj;
            }
        }
    }
    // Implicit QR on the tridiagonal T (kept dense; only the band and the bulge are touched).
    let eps = f64::EPSILON;
    let mut hi = d.saturating_sub(1);
    let mut steps = 0;
    while hi > 0 && steps < 64 * d {
        // Deflate negligible sub-diagonal entries; work on the bottom unreduced block lo..=hi.
        for i in 0..hi {
            let e = t[(i + 1) * d + i];
            if e.abs() <= eps * (t[i * d + i].abs() + t[(i + 1) * d + i + 1].abs()) {
                t[(i + 1) * d + i] = 0.0;
                t[i * d + i + 1] = 0.0;
            }
        }
        while hi > 0 && t[hi * d + hi - 1] == 0.0 {
            hi -= 1;
        }
        if hi == 0 {
            break;
        }
        let mut lo = hi - 1;
        while lo > 0 && t[lo * d + lo - 1] != 0.0 {
            lo -= 1;
        }
        // Wilkinson shift from the trailing 2×2 block.
        let e = t[hi * d + hi - 1];
        let delta = 0.5 * (t[(hi - 1) * d + hi - 1] - t[hi * d + hi]);
        let sign = if delta >= 0.0 { 1.0 } else { -1.0 };
        // sqrt(x² + z²) rather than hypot (a libm call, 2% of training): the entries are
        // covariances, nowhere near the range where the squares could overflow.
        let mu = t[hi * d + hi] - e * e / (delta + sign * (delta * delta + e * e).sqrt());
        let mut x = t[lo * d + lo] - mu;
        let mut z = t[(lo + 1) * d + lo];
        for k in lo..hi {
            let r = (x * x + z * z).sqrt();
            let (c, s) = if r == 0.0 {
                (1.0, 0.0)
            } else {
                (x / r, -z / r)
            };
            // T ← Gᵀ T G for the rotation G = [[c, s], [−s, c]] in the (k, k+1) plane.
            let b0 = k.saturating_sub(1).max(lo);
            let b1 = (k + 2).min(hi);
            for j in b0..=b1 {
                let (u, w) = (t[k * d + j], t[(k + 1) * d + j]);
                t[k * d + j] = c * u - s * w;
                t[(k + 1) * d + j] = s * u + c * w;
            }
            for i in b0..=b1 {
                let (u, w) = (t[i * d + k], t[i * d + k + 1]);
                t[i * d + k] = c * u - s * w;
                t[i * d + k + 1] = s * u + c * w;
            }
            if k > lo {
                // The rotation was chosen to annihilate the bulge.
                t[(k + 1) * d + k - 1] = 0.0;
                t[(k - 1) * d + k + 1] = 0.0;
            }
            for i in 0..d {
                let (u, w) = (q[i * d + k], q[i * d + k + 1]);
                q[i * d + k] = c * u - s * w;
                q[i * d + k + 1] = s * u + c * w;
            }
            if k + 1 < hi {
                x = t[(k + 1) * d + k];
                z = t[(k + 2) * d + k];
            }
        }
        steps += 1;
    }
    ((0..d).map(|i| t[i * d + i]).collect(), q)
}

/// The cyclic Jacobi clipping this module used before [`symmetric_eigen`]: the reference
/// it is tested against.
#[cfg(test)]
fn clip_eigenvalues_jacobi(cov: &[f64], d: usize, lambda: f64) -> Vec<f64> {
    let mut a = cov.to_vec();
    let mut v = vec![0.0; d * d];
    for i in 0..d {
        v[i * d + i] = 1.0;
    }
    for _sweep in 0..100 {
        let off: f64 = (0..d)
            .flat_map(|i| (0..d).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i * d + j] * a[i * d + j])
            .sum();
        let diag: f64 = (0..d).map(|i| a[i * d + i] * a[i * d + i]).sum();
        if off <= 1e-30 * diag.max(f64::MIN_POSITIVE) {
            break;
        }
        for p in 0..d {
            for q in p + 1..d {
                let apq = a[p * d + q];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[q * d + q] - a[p * d + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..d {
                    let akp = a[k * d + p];
                    let akq = a[k * d + q];
                    a[k * d + p] = c * akp - s * akq;
                    a[k * d + q] = s * akp + c * akq;
                }
                for k in 0..d {
                    let apk = a[p * d + k];
                    let aqk = a[q * d + k];
                    a[p * d + k] = c * apk - s * aqk;
                    a[q * d + k] = s * apk + c * aqk;
                }
                for k in 0..d {
                    let vkp = v[k * d + p];
                    let vkq = v[k * d + q];
                    v[k * d + p] = c * vkp - s * vkq;
                    v[k * d + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    let eig: Vec<f64> = (0..d).map(|i| a[i * d + i].max(lambda)).collect();
    let mut out = vec![0.0; d * d];
    for i in 0..d {
        for j in 0..=i {
            let s: f64 = (0..d).map(|k| v[i * d + k] * eig[k] * v[j * d + k]).sum();
            out[i * d + j] = s;
            out[j * d + i] = s;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn eigenvalue_clipping_lifts_only_small_eigenvalues() {
        // Eigenvalues of [[2,1],[1,2]] are 3 and 1 (vectors (1,1)/√2 and (1,−1)/√2).
        let out = clip_eigenvalues(&[2.0, 1.0, 1.0, 2.0], 2, 2.0);
        // Clipped: 3 and 2 → 2.5·I + 0.5·[[0,1],[1,0]].
        assert_relative_eq!(out[0], 2.5, epsilon = 1e-12);
        assert_relative_eq!(out[1], 0.5, epsilon = 1e-12);
        assert_relative_eq!(out[3], 2.5, epsilon = 1e-12);
        // Nothing below λ: unchanged.
        let same = project_floor(
            vec![2.0, 1.0, 1.0, 2.0],
            2,
            CovarianceFloor::MinEigenvalue(0.5),
            CovarianceType::Full,
        );
        assert_eq!(same, vec![2.0, 1.0, 1.0, 2.0]);
        // A zero matrix becomes λI.
        let z = project_floor(
            vec![0.0; 4],
            2,
            CovarianceFloor::MinEigenvalue(0.1),
            CovarianceType::Full,
        );
        assert_relative_eq!(z[0], 0.1, epsilon = 1e-15);
        assert_relative_eq!(z[1], 0.0, epsilon = 1e-15);
    }

    /// The QR eigen-solver against the Jacobi one it replaced, on covariances like those of
    /// training (some eigenvalues far below the floor, some near it, some well above).
    #[test]
    fn eigen_clipping_matches_jacobi() {
        for d in [1usize, 2, 3, 5, 9, 13] {
            for seed in 0..20u32 {
                let mut x = seed as f64 + 0.5;
                let mut next = || {
                    x = (x * 12.9898 + 78.233).sin() * 43758.5453;
                    x - x.floor() - 0.5
                };
                // Σ = A Aᵀ with A of rank < d for some seeds, plus a spread of scales.
                let rank = if seed % 3 == 0 {
                    d.saturating_sub(2).max(1)
                } else {
                    d
                };
                let a: Vec<f64> = (0..d * rank).map(|_| next()).collect();
                let mut cov = vec![0.0; d * d];
                for i in 0..d {
                    for j in 0..d {
                        let scale = 10f64.powi((i as i32 + j as i32) % 4 - 3);
                        cov[i * d + j] = scale
                            * (0..rank)
                                .map(|k| a[i * rank + k] * a[j * rank + k])
                                .sum::<f64>();
                    }
                }
                for i in 0..d {
                    for j in 0..i {
                        let m = 0.5 * (cov[i * d + j] + cov[j * d + i]);
                        cov[i * d + j] = m;
                        cov[j * d + i] = m;
                    }
                }
                let (s, v) = symmetric_eigen(&cov, d);
                let norm = cov.iter().map(|c| c.abs()).fold(0.0, f64::max);
                for i in 0..d {
                    for j in 0..d {
                        let back: f64 = (0..d).map(|k| v[i * d + k] * s[k] * v[j * d + k]).sum();
                        assert!(
                            (back - cov[i * d + j]).abs() <= 1e-14 * norm,
                            "d {d} seed {seed}"
                        );
                        let dot: f64 = (0..d).map(|k| v[k * d + i] * v[k * d + j]).sum();
                        let want = if i == j { 1.0 } else { 0.0 };
                        assert!(
                            (dot - want).abs() <= 1e-13,
                            "V not orthogonal: d {d} seed {seed}"
                        );
                    }
                }
                for lambda in [1e-3, 1e-2] {
                    let new = clip_eigenvalues(&cov, d, lambda);
                    let old = clip_eigenvalues_jacobi(&cov, d, lambda);
                    for (a, b) in new.iter().zip(&old) {
                        assert!(
                            (a - b).abs() <= 1e-13 * norm.max(lambda),
                            "d {d} seed {seed}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn segment_init_bins_match_the_integer_rule() {
        // T = 4, N = 2: frames 0,1 → state 0; 2,3 → state 1.
        let s = Sequence::from_frames(&[[0.0], [2.0], [10.0], [12.0]]).unwrap();
        let cfg = HmmConfig::builder()
            .n_states(2)
            .init_ridge(0.0)
            .floor(CovarianceFloor::None)
            .build()
            .unwrap();
        let h = Hmm::init_segment(cfg, &[&s]).unwrap();
        assert_eq!(h.states()[0].mean(), &[1.0]);
        assert_eq!(h.states()[1].mean(), &[11.0]);
        assert_relative_eq!(h.states()[0].covariance()[0], 1.0);
        assert_eq!(h.transmat(), &[0.5, 0.5, 0.0, 1.0]);
    }

    #[test]
    fn sequences_shorter_than_n_leave_no_state_undefined() {
        let s = Sequence::from_frames(&[[0.0, 1.0], [1.0, 0.0], [2.0, 2.0]]).unwrap();
        let h = Hmm::init_segment(HmmConfig::default(), &[&s]).unwrap();
        assert_eq!(h.n_states(), 10);
        for g in h.states() {
            assert!(g.mean().iter().all(|v| v.is_finite()));
        }
    }

    #[test]
    fn from_parameters_rejects_forbidden_transitions() {
        let cfg = HmmConfig::builder().n_states(2).build().unwrap();
        let means = vec![vec![0.0], vec![1.0]];
        let covs = vec![vec![1.0], vec![1.0]];
        let bad = vec![vec![0.5, 0.5], vec![0.5, 0.5]];
        assert!(Hmm::from_parameters(cfg, &bad, &means, &covs).is_err());
        let good = vec![vec![0.5, 0.5], vec![0.0, 1.0]];
        let h = Hmm::from_parameters(cfg, &good, &means, &covs).unwrap();
        let json = serde_json::to_string(&h).unwrap();
        let back: Hmm = serde_json::from_str(&json).unwrap();
        assert_eq!(back, h);
    }
}
