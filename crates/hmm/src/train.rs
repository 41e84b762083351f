//! Baum-Welch training (paper §II-A, ref. [12]).

use serde::{Deserialize, Serialize};

use crate::inference::Workspace;
use crate::model::{allowed, check_sequences, project_floor};
use crate::{
    CovarianceFloor, CovarianceType, Gaussian, Hmm, HmmConfig, HmmError, Result, Sequence,
};

/// A state's M-step sums run over the window of frames between the first and the last
/// where its posterior reaches this value (all frames inside the window count). Outside the
/// window every frame weighs less than 1e-14, far below the 1e-9 relative agreement with
/// hmmlearn, and in a left-to-right model the window is a short stretch of the sequence.
const GAMMA_SKIP: f64 = 1e-14;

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

/// Expected sufficient statistics of one E-step, summed over sequences.
#[derive(Debug, Clone)]
pub(crate) struct Stats {
    diag_only: bool,
    post: Vec<f64>,
    obs: Vec<f64>,
    /// Σ γ x xᵀ, lower triangle of a row-major D×D block per state.
    obs2: Vec<f64>,
    pub(crate) trans: Vec<f64>,
    pub(crate) log_likelihood: f64,
    pub(crate) sequences: usize,
    pub(crate) fallbacks: usize,
}

impl Stats {
    pub(crate) fn new(n: usize, d: usize) -> Self {
        Stats {
            diag_only: false,
            post: vec![0.0; n],
            obs: vec![0.0; n * d],
            obs2: vec![0.0; n * d * d],
            trans: vec![0.0; n * n],
            log_likelihood: 0.0,
            sequences: 0,
            fallbacks: 0,
        }
    }

    fn merge(&mut self, o: &Stats) {
        for (a, b) in [
            (&mut self.post, &o.post),
            (&mut self.obs, &o.obs),
            (&mut self.obs2, &o.obs2),
            (&mut self.trans, &o.trans),
        ] {
            a.iter_mut().zip(b.iter()).for_each(|(x, y)| *x += y);
        }
        self.log_likelihood += o.log_likelihood;
        self.sequences += o.sequences;
        self.fallbacks += o.fallbacks;
    }

    fn clear(&mut self) {
        for v in [
            &mut self.post,
            &mut self.obs,
            &mut self.obs2,
            &mut self.trans,
        ] {
            v.iter_mut().for_each(|x| *x = 0.0);
        }
        self.log_likelihood = 0.0;
        self.sequences = 0;
        self.fallbacks = 0;
    }

    /// Adds one sequence's posteriors. `gamma` is state-major (N×T), `cols` the sequence
    /// dimension-major (D×T). Each state only sums over the window of frames where its
    /// posterior reaches [`GAMMA_SKIP`] — in a left-to-right model a short stretch of the
    /// sequence — and the sums run over contiguous frames, so they vectorise.
    pub(crate) fn accumulate(&mut self, gamma: &[f64], cols: &[f64], t_len: usize) {
        let d = self.obs.len() / self.post.len();
        for (i, g) in gamma.chunks_exact(t_len).enumerate() {
            let Some(lo) = g.iter().position(|&v| v >= GAMMA_SKIP) else {
                continue;
            };
            let hi = t_len - g.iter().rev().position(|&v| v >= GAMMA_SKIP).unwrap_or(0);
            let gw = &g[lo..hi];
            self.post[i] += gw.iter().sum::<f64>();
            let col = |j: usize| &cols[j * t_len + lo..j * t_len + hi];
            for j in 0..d {
                self.obs[i * d + j] += dot(gw, col(j));
            }
            let o2 = &mut self.obs2[i * d * d..(i + 1) * d * d];
            for r in 0..d {
                let xr = col(r);
                for c in 0..=r {
                    if self.diag_only && r != c {
                        continue;
                    }
                    let xc = col(c);
                    let mut acc = [0.0f64; 4];
                    let mut k = 0;
                    while k + 4 <= gw.len() {
                        for l in 0..4 {
                            acc[l] += gw[k + l] * xr[k + l] * xc[k + l];
                        }
                        k += 4;
                    }
                    let mut tail = 0.0;
                    for k in k..gw.len() {
                        tail += gw[k] * xr[k] * xc[k];
                    }
                    o2[r * d + c] += (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail;
                }
            }
        }
    }
}

/// Σ a_k b_k with four independent accumulators (vectorises; rounding differs from a
/// sequential sum only in the last bits).
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let mut k = 0;
    while k + 4 <= a.len() {
        for l in 0..4 {
            acc[l] += a[k + l] * b[k + l];
        }
        k += 4;
    }
    let mut tail = 0.0;
    for k in k..a.len() {
        tail += a[k] * b[k];
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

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
        let chunks: Vec<&[&Sequence]> = sequences.chunks(E_STEP_CHUNK).collect();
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
        chunks: &[&[&Sequence]],
        chunk_stats: &mut [Stats],
        workspaces: &mut [Workspace],
    ) {
        for st in chunk_stats.iter_mut() {
            st.clear();
        }
        let run = |chunk: &[&Sequence], st: &mut Stats, ws: &mut Workspace| {
            for s in chunk {
                self.e_step(s, ws, st, None);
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
            let mut per_thread: Vec<Vec<(&[&Sequence], &mut Stats)>> =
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
