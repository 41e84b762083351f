//! Hyper-parameters of one HMM, validated once.

use serde::{Deserialize, Serialize};

use crate::{CovarianceType, HmmError, Result};

/// Which transitions a left-to-right model allows (paper §II-A).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Topology {
    /// i→i and i→i+1; the last state is absorbing.
    #[default]
    LeftToRight,
    /// As [`Topology::LeftToRight`], plus a skip i→i+2.
    LeftToRightSkip,
}

/// How every state covariance is kept symmetric positive definite.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", content = "value")]
pub enum CovarianceFloor {
    /// Plain maximum likelihood. A covariance that comes out singular is repaired with the
    /// smallest jitter that makes it factor, and the repair is counted in the fit report.
    None,
    /// Every Σ satisfies Σ ⪰ λ·I: the M-step clips the eigenvalues of the sample
    /// covariance at λ. Clipping is the exact maximiser of the expected log-likelihood over
    /// that (fixed) set of covariances, so EM stays monotone: the log-likelihood never
    /// decreases beyond rounding. The default, with λ = 1e-3 rad² (3.2 cm at 1 m, 1.8°).
    MinEigenvalue(f64),
    /// λ·I is added to every covariance after each M-step (hmmlearn's `min_covar` habit,
    /// and what `hmmlearn_baseline.py cluster` does). The M-step is then no longer an exact
    /// maximiser, so the log-likelihood can dip a little; dips are counted in the report.
    Ridge(f64),
}

impl Default for CovarianceFloor {
    fn default() -> Self {
        CovarianceFloor::MinEigenvalue(1e-3)
    }
}

/// Hyper-parameters of a left-to-right Gaussian HMM. Build with [`HmmConfig::builder`].
///
/// | name | default | meaning | range |
/// |---|---|---|---|
/// | `n_states` | 10 | number of hidden states N (the paper's value) | ≥ 1 |
/// | `covariance` | `Full` | full or diagonal Σ per state | — |
/// | `topology` | `LeftToRight` | allowed transitions; forbidden ones stay exactly 0 | — |
/// | `floor` | `MinEigenvalue(1e-3)` | keeps every Σ symmetric positive definite | λ ≥ 0, finite |
/// | `init_ridge` | 1e-3 | added to the diagonal of the segment-init covariances (hmmlearn's `min_covar`) | ≥ 0, finite |
/// | `max_iterations` | 20 | Baum-Welch iterations at most | ≥ 0 |
/// | `tolerance` | `None` | stop when the per-frame log-likelihood gains less than this; `None` runs all iterations | > 0 |
/// | `min_sequence_len` | 2 | shorter training sequences are rejected | ≥ 1 |
/// | `min_state_weight` | 1e-3 | a state whose expected frame count is below this keeps its previous parameters | > 0 |
/// | `threads` | 1 | worker threads for the E-step; the result is bit-identical for every value | ≥ 1 |
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HmmConfig {
    pub(crate) n_states: usize,
    pub(crate) covariance: CovarianceType,
    pub(crate) topology: Topology,
    pub(crate) floor: CovarianceFloor,
    pub(crate) init_ridge: f64,
    pub(crate) max_iterations: usize,
    pub(crate) tolerance: Option<f64>,
    pub(crate) min_sequence_len: usize,
    pub(crate) min_state_weight: f64,
    #[serde(default = "one")]
    pub(crate) threads: usize,
}

fn one() -> usize {
    1
}

impl Default for HmmConfig {
    fn default() -> Self {
        HmmConfig {
            n_states: 10,
            covariance: CovarianceType::Full,
            topology: Topology::LeftToRight,
            floor: CovarianceFloor::default(),
            init_ridge: 1e-3,
            max_iterations: 20,
            tolerance: None,
            min_sequence_len: 2,
            min_state_weight: 1e-3,
            threads: 1,
        }
    }
}

impl HmmConfig {
    /// Starts a builder from the defaults in the table above.
    pub fn builder() -> HmmConfigBuilder {
        HmmConfigBuilder(HmmConfig::default())
    }

    /// The settings of `hmmlearn_baseline.py cluster` (ridge floor 1e-3 after every M-step,
    /// exactly 20 iterations), for side-by-side comparison with the Python reference.
    pub fn hmmlearn_cluster() -> Self {
        HmmConfig {
            floor: CovarianceFloor::Ridge(1e-3),
            ..HmmConfig::default()
        }
    }

    /// Plain maximum-likelihood Baum-Welch (no floor), as in the hmmlearn reference vectors.
    pub fn maximum_likelihood() -> Self {
        HmmConfig {
            floor: CovarianceFloor::None,
            ..HmmConfig::default()
        }
    }

    /// Number of states N.
    pub fn n_states(&self) -> usize {
        self.n_states
    }
    /// Full or diagonal covariance.
    pub fn covariance(&self) -> CovarianceType {
        self.covariance
    }
    /// Transition structure.
    pub fn topology(&self) -> Topology {
        self.topology
    }
    /// Covariance floor.
    pub fn floor(&self) -> CovarianceFloor {
        self.floor
    }
    /// Ridge added at initialisation.
    pub fn init_ridge(&self) -> f64 {
        self.init_ridge
    }
    /// Maximum Baum-Welch iterations.
    pub fn max_iterations(&self) -> usize {
        self.max_iterations
    }
    /// Per-frame convergence tolerance.
    pub fn tolerance(&self) -> Option<f64> {
        self.tolerance
    }
    /// Minimum training-sequence length.
    pub fn min_sequence_len(&self) -> usize {
        self.min_sequence_len
    }
    /// Expected frame count under which a state keeps its parameters.
    pub fn min_state_weight(&self) -> f64 {
        self.min_state_weight
    }
    /// E-step worker threads.
    pub fn threads(&self) -> usize {
        self.threads
    }

    pub(crate) fn validate(&self) -> Result<()> {
        let bad = |name, reason: &str| {
            Err(HmmError::InvalidParameter {
                name,
                reason: reason.to_string(),
            })
        };
        if self.n_states == 0 {
            return bad("n_states", "must be at least 1");
        }
        match self.floor {
            CovarianceFloor::MinEigenvalue(l) | CovarianceFloor::Ridge(l)
                if !(l.is_finite() && l >= 0.0) =>
            {
                return bad("floor", "λ must be finite and ≥ 0");
            }
            _ => {}
        }
        if !(self.init_ridge.is_finite() && self.init_ridge >= 0.0) {
            return bad("init_ridge", "must be finite and ≥ 0");
        }
        if let Some(t) = self.tolerance
            && !(t.is_finite() && t > 0.0)
        {
            return bad("tolerance", "must be finite and > 0");
        }
        if self.min_sequence_len == 0 {
            return bad("min_sequence_len", "must be at least 1");
        }
        if !(self.min_state_weight.is_finite() && self.min_state_weight > 0.0) {
            return bad("min_state_weight", "must be finite and > 0");
        }
        if self.threads == 0 {
            return bad("threads", "must be at least 1");
        }
        Ok(())
    }
}

/// Consuming builder for [`HmmConfig`]; [`HmmConfigBuilder::build`] validates.
#[derive(Debug, Clone, Copy)]
#[must_use]
pub struct HmmConfigBuilder(HmmConfig);

impl HmmConfigBuilder {
    /// Number of states N.
    pub fn n_states(mut self, n: usize) -> Self {
        self.0.n_states = n;
        self
    }
    /// Full or diagonal covariance.
    pub fn covariance(mut self, c: CovarianceType) -> Self {
        self.0.covariance = c;
        self
    }
    /// Transition structure.
    pub fn topology(mut self, t: Topology) -> Self {
        self.0.topology = t;
        self
    }
    /// Covariance floor.
    pub fn floor(mut self, f: CovarianceFloor) -> Self {
        self.0.floor = f;
        self
    }
    /// Ridge added at initialisation.
    pub fn init_ridge(mut self, r: f64) -> Self {
        self.0.init_ridge = r;
        self
    }
    /// Maximum Baum-Welch iterations.
    pub fn max_iterations(mut self, n: usize) -> Self {
        self.0.max_iterations = n;
        self
    }
    /// Per-frame convergence tolerance (`None`: run all iterations).
    pub fn tolerance(mut self, t: Option<f64>) -> Self {
        self.0.tolerance = t;
        self
    }
    /// Minimum training-sequence length.
    pub fn min_sequence_len(mut self, n: usize) -> Self {
        self.0.min_sequence_len = n;
        self
    }
    /// Expected frame count under which a state keeps its parameters.
    pub fn min_state_weight(mut self, w: f64) -> Self {
        self.0.min_state_weight = w;
        self
    }
    /// E-step worker threads (results do not depend on it).
    pub fn threads(mut self, n: usize) -> Self {
        self.0.threads = n;
        self
    }
    /// Validates and returns the configuration.
    pub fn build(self) -> Result<HmmConfig> {
        self.0.validate()?;
        Ok(self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builder_rejects_out_of_range_values() {
        assert!(HmmConfig::builder().n_states(0).build().is_err());
        assert!(
            HmmConfig::builder()
                .floor(CovarianceFloor::MinEigenvalue(f64::NAN))
                .build()
                .is_err()
        );
        assert!(HmmConfig::builder().tolerance(Some(-1.0)).build().is_err());
        assert!(HmmConfig::builder().min_state_weight(0.0).build().is_err());
        assert_eq!(HmmConfig::builder().build().unwrap(), HmmConfig::default());
    }
}
