//! Baum-Welch training (paper §II-A, ref. [12]).

use serde::{Deserialize, Serialize};

use crate::inference::Workspace;
use crate::model::{allowed, check_sequences, project_floor};
use crate::stats::Stats;
use crate::{
    CovarianceFloor, CovarianceType, Gaussian, Hmm, HmmConfig, HmmError, Result, Sequence,
};

/// What one training run did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// Baum-Welch iterations run.
    pub iterations: usize,
    /// Total ln P(data) computed in the E-step of each iteration, i.e. under the parameters
    /// *before* that iteration's update (hmmlearn's `monitor_.history`).
    pub log_likelihood: Vec<f64>,
    /// Total ln P(data) under the returned parameters.
    pub final_log_likelihood: f64,
    /// Whether the tolerance stopped training before `max_iterations`.
    pub converged: bool,
    /// How many times the log-likelihood fell by more than rounding noise between
    /// consecutive iterations (0 for `MinEigenvalue` and `None` floors; can be > 0 for
    /// `Ridge`).
    pub decreases: usize,
    /// State updates skipped because the state got (almost) no posterior mass.
    pub empty_state_updates: usize,
    /// Covariances that needed jitter to factorise.
    pub repaired_states: usize,
    /// Sequence E-steps that fell back from the scaled recursion to log space.
    pub log_space_fallbacks: usize,
    /// Frames in the training data.
    pub frames: usize,
}

/// One E-step work unit: sequences with their dimension-major copies.
type Chunk<'a, 's> = &'a [(&'s Sequence, &'a [f64])];

/// Sequences per E-step work unit.
const E_STEP_CHUNK: usize = 4;

impl Hmm {
    /// Segment initialisation followed by Baum-Welch: the whole training recipe.
    pub fn fit(config: HmmConfig, sequences: &[&Sequence]) -> Result<(Hmm, FitReport)> {
        let mut hmm = Hmm::init_segment(config, sequences)?;
        let report = hmm.train(sequences, config.max_iterations)?;
        Ok((hmm, report))
    }

    /// Runs up to `max_iterations` Baum-Welch iterations from the current parameters (a warm
    /// start when called on a trained model).
    pub fn train(&mut self, sequences: &[&Sequence], max_iterations: usize) -> Result<FitReport> {
        let dim = check_sequences(&self.config, sequences)?;
        if dim != self.dim {
            return Err(HmmError::DimensionMismatch {
                expected: self.dim,
                got: dim,
            });
        }
        let frames: usize = sequences.iter().map(|s| s.len()).sum();
        let blank = {
            let mut st = Stats::new(self.n_states(), self.dim);
            st.diag_only = self.config.covariance == CovarianceType::Diagonal;
            st
        };
        // Sequences are processed in fixed chunks whose statistics are merged in chunk order,
        // so the rounding, and hence every parameter, is the same for any thread count.
        // Each sequence is transposed once for all iterations (the M-step sums' layout).
        let transposed: Vec<Vec<f64>> = sequences
            .iter()
            .map(|s| {
                let mut c = Vec::new();
                crate::inference::transpose(s, &mut c);
                c
            })
            .collect();
        let items: Vec<(&Sequence, &[f64])> = sequences
            .iter()
            .zip(&transposed)
            .map(|(s, c)| (*s, c.as_slice()))
            .collect();
        let chunks: Vec<Chunk<'_, '_>> = items.chunks(E_STEP_CHUNK).collect();
        let threads = self.config.threads.min(chunks.len()).max(1);
        let mut chunk_stats = vec![blank.clone(); chunks.len()];
        let mut workspaces = vec![Workspace::new(); threads];
        let mut stats = blank.clone();
        let mut report = FitReport {
            iterations: 0,
            log_likelihood: Vec::with_capacity(max_iterations),
            final_log_likelihood: f64::NAN,
            converged: false,
            decreases: 0,
            empty_state_updates: 0,
            repaired_states: 0,
            log_space_fallbacks: 0,
            frames,
        };
        for _ in 0..max_iterations {
            self.e_step_chunks(&chunks, &mut chunk_stats, &mut workspaces);
            stats.clear();
            for st in &chunk_stats {
                stats.merge(st);
            }
            report.log_space_fallbacks += stats.fallbacks;
            let ll = stats.log_likelihood;
            if !ll.is_finite() {
                // Only reachable if a sequence is impossible under the model, which finite,
                // validated input cannot produce; stop rather than write NaN parameters.
                return Err(HmmError::Impossible);
            }
            self.m_step(&stats, &mut report)?;
            if let Some(&prev) = report.log_likelihood.last()
                && ll < prev - 1e-9 * prev.abs().max(1.0)
            {
                report.decreases += 1;
            }
            report.log_likelihood.push(ll);
            report.iterations += 1;
            if let (Some(tol), [.., a, b]) =
                (self.config.tolerance, report.log_likelihood.as_slice())
                && (b - a) / (frames as f64) < tol
            {
                report.converged = true;
                break;
            }
        }
        let mut occ = vec![0.0; self.n_states()];
        for st in &mut chunk_stats {
            st.moments = false;
        }
        self.e_step_chunks(&chunks, &mut chunk_stats, &mut workspaces);
        stats.clear();
        for st in &chunk_stats {
            stats.merge(st);
        }
        let total = stats.log_likelihood;
        for (o, p) in occ.iter_mut().zip(&stats.post) {
            *o = p / sequences.len() as f64;
        }
        self.occupancy = occ;
        if let Some(&last) = report.log_likelihood.last()
            && total < last - 1e-9 * last.abs().max(1.0)
        {
            report.decreases += 1;
        }
        report.final_log_likelihood = total;
        Ok(report)
    }

    /// E-step over every chunk, on up to `workspaces.len()` threads.
    fn e_step_chunks(
        &self,
        chunks: &[Chunk<'_, '_>],
        chunk_stats: &mut [Stats],
        workspaces: &mut [Workspace],
    ) {
        for st in chunk_stats.iter_mut() {
            st.clear();
        }
        let run = |chunk: Chunk<'_, '_>, st: &mut Stats, ws: &mut Workspace| {
            for (s, cols) in chunk {
                self.e_step(s, Some(cols), ws, st, None);
            }
        };
        if workspaces.len() <= 1 {
            let ws = &mut workspaces[0];
            for (c, st) in chunks.iter().zip(chunk_stats.iter_mut()) {
                run(c, st, ws);
            }
            return;
        }
        let t = workspaces.len();
        std::thread::scope(|scope| {
            let mut per_thread: Vec<Vec<(Chunk<'_, '_>, &mut Stats)>> =
                (0..t).map(|_| Vec::new()).collect();
            for (k, (c, st)) in chunks.iter().zip(chunk_stats.iter_mut()).enumerate() {
                per_thread[k % t].push((c, st));
            }
            for (jobs, ws) in per_thread.into_iter().zip(workspaces.iter_mut()) {
                scope.spawn(move || {
                    for (c, st) in jobs {
                        run(c, st, ws);
                    }
                });
            }
        });
    }

    /// The M-step: plain maximum likelihood (as hmmlearn with zero priors), forbidden
    /// transitions kept at exactly zero, then the covariance floor.
    fn m_step(&mut self, st: &Stats, report: &mut FitReport) -> Result<()> {
        let n = self.n_states();
        let d = self.dim;
        let topo = self.config.topology;
        let min_w = self.config.min_state_weight;
        for i in 0..n {
            let row = &st.trans[i * n..(i + 1) * n];
            let total: f64 = (0..n)
                .filter(|&j| allowed(topo, n, i, j))
                .map(|j| row[j])
                .sum();
            if total < min_w || !total.is_finite() {
                continue; // keep the previous row
            }
            for j in 0..n {
                self.trans[i * n + j] = if allowed(topo, n, i, j) {
                    row[j] / total
                } else {
                    0.0
                };
            }
        }
        self.refresh_log_trans();
        for k in 0..n {
            let w = st.post[k];
            if w < min_w || !w.is_finite() {
                report.empty_state_updates += 1;
                continue; // keep the previous mean and covariance
            }
            let obs = &st.obs[k * d..(k + 1) * d];
            let mean: Vec<f64> = obs.iter().map(|v| v / w).collect();
            let s2 = &st.obs2[k * d * d..(k + 1) * d * d];
            let mut cov = vec![0.0; d * d];
            for r in 0..d {
                for c in 0..=r {
                    if st.diag_only && r != c {
                        continue;
                    }
                    // hmmlearn's order: S2 − obs μᵀ − μ obsᵀ + γ μ μᵀ, then / γ.
                    let num =
                        s2[r * d + c] - obs[r] * mean[c] - obs[c] * mean[r] + mean[r] * mean[c] * w;
                    let v = num / w;
                    cov[r * d + c] = v;
                    cov[c * d + r] = v;
                }
            }
            match self.config.floor {
                CovarianceFloor::Ridge(l) => {
                    for r in 0..d {
                        cov[r * d + r] += l;
                    }
                }
                CovarianceFloor::MinEigenvalue(_) => {
                    cov = project_floor(cov, d, self.config.floor, self.config.covariance);
                }
                CovarianceFloor::None => {}
            }
            let (g, jitter) = Gaussian::new_repaired(mean, cov, self.config.covariance, k)?;
            if jitter > 0.0 {
                report.repaired_states += 1;
            }
            self.states[k] = g;
        }
        Ok(())
    }
}
