//! Scoring: forward log-likelihood, Viterbi, and the forward-backward E-step.
//!
//! Scoring always runs in log space: a scaled forward pass underflows exactly on the novel
//! motions the gesture database must recognise as novel (hmmlearn's "scaling" does, on 150
//! of 180 cross-action pairs of the reference data). Training runs the cheaper scaled
//! recursion on emissions shifted by their per-frame maximum, and falls back to log space
//! for any sequence where a normaliser underflows.

use crate::{Hmm, HmmError, Result, Sequence};

/// Result of a Viterbi decode.
#[derive(Debug, Clone, PartialEq)]
pub struct ViterbiPath {
    /// max over paths of ln P(O, path).
    pub log_prob: f64,
    /// The most likely state for every frame.
    pub states: Vec<usize>,
}

impl ViterbiPath {
    /// The path run-length encoded as (state, run length), as in the reference vectors.
    pub fn run_lengths(&self) -> Vec<(usize, usize)> {
        let mut out: Vec<(usize, usize)> = Vec::new();
        for &s in &self.states {
            match out.last_mut() {
                Some((last, run)) if *last == s => *run += 1,
                _ => out.push((s, 1)),
            }
        }
        out
    }
}

/// Reusable buffers so that repeated scoring and training do not allocate.
#[derive(Debug, Default, Clone)]
pub struct Workspace {
    pub(crate) log_b: Vec<f64>,
    /// ln α and ln β of the log-space passes (scoring, Viterbi, the E-step fallback).
    pub(crate) alpha: Vec<f64>,
    pub(crate) beta: Vec<f64>,
    pub(crate) back: Vec<u32>,
    pub(crate) scratch: Vec<f64>,
    /// Buffers of the scaled E-step, and its ξ sums on the three diagonals.
    pub(crate) fb: crate::scaled::Buffers,
    pub(crate) xi: Vec<f64>,
    /// One block of emissions per state (see [`crate::emission`]).
    pub(crate) tile: Vec<crate::emission::Block>,
    /// The sequence transposed to dimension-major (D×T), for the M-step sums.
    pub(crate) cols: Vec<f64>,
    /// γ, state-major (N×T).
    pub(crate) gamma: Vec<f64>,
}

impl Workspace {
    /// An empty workspace; buffers grow to the largest sequence seen.
    pub fn new() -> Self {
        Self::default()
    }

    fn prepare(&mut self, t: usize, n: usize, d: usize) {
        let tn = t * n;
        for v in [&mut self.log_b, &mut self.alpha] {
            if v.len() < tn {
                v.resize(tn, 0.0);
            }
        }
        if self.scratch.len() < d {
            self.scratch.resize(d, 0.0);
        }
    }
}

#[inline]
fn log_add(a: f64, b: f64) -> f64 {
    if a == f64::NEG_INFINITY {
        return b;
    }
    if b == f64::NEG_INFINITY {
        return a;
    }
    let (hi, lo) = if a > b { (a, b) } else { (b, a) };
    hi + (lo - hi).exp().ln_1p()
}

fn log_sum(xs: &[f64]) -> f64 {
    let m = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + xs.iter().map(|x| (x - m).exp()).sum::<f64>().ln()
}

impl Hmm {
    fn check_dim(&self, seq: &Sequence) -> Result<()> {
        if seq.dim() != self.dim {
            return Err(HmmError::DimensionMismatch {
                expected: self.dim,
                got: seq.dim(),
            });
        }
        Ok(())
    }

    /// Fills `ws.log_b[t·N + j]` = ln b_j(x_t) (see [`crate::emission`] for the layout).
    pub(crate) fn emissions(&self, seq: &Sequence, ws: &mut Workspace) {
        let n = self.n_states();
        let t_len = seq.len();
        ws.prepare(t_len, n, self.dim);
        let out = crate::emission::Out {
            log_b: Some(&mut ws.log_b[..t_len * n]),
            scaled: None,
            tile: &mut ws.tile,
        };
        crate::emission::emissions(&self.states, seq.as_flat(), self.dim, out);
    }

    /// The shifted emissions and their shifts of the scaled E-step, in `ws.fb` (not
    /// `ws.log_b`: see [`Hmm::e_step`]).
    fn emissions_scaled(&self, seq: &Sequence, ws: &mut Workspace) {
        let n = self.n_states();
        let t_len = seq.len();
        ws.prepare(t_len, n, self.dim);
        let (b, shift) = ws.fb.emission_buffers(t_len, n);
        let out = crate::emission::Out {
            log_b: None,
            scaled: Some((b, shift)),
            tile: &mut ws.tile,
        };
        crate::emission::emissions(&self.states, seq.as_flat(), self.dim, out);
    }

    /// ln P(O | model), summed over all state paths (hmmlearn's `score`).
    pub fn log_likelihood(&self, seq: &Sequence) -> Result<f64> {
        self.log_likelihood_with(seq, &mut Workspace::new())
    }

    /// [`Hmm::log_likelihood`] with caller-owned buffers.
    pub fn log_likelihood_with(&self, seq: &Sequence, ws: &mut Workspace) -> Result<f64> {
        self.check_dim(seq)?;
        self.emissions(seq, ws);
        Ok(self.forward_log(seq.len(), ws))
    }

    /// Per-frame forward log-likelihood ln P(O | model) / T, the quantity compared with ε.
    pub fn log_likelihood_per_frame(&self, seq: &Sequence) -> Result<f64> {
        Ok(self.log_likelihood(seq)? / seq.len() as f64)
    }

    /// Log-space forward pass over `ws.log_b`; leaves ln α in `ws.alpha`.
    pub(crate) fn forward_log(&self, t_len: usize, ws: &mut Workspace) -> f64 {
        let n = self.n_states();
        let Workspace { log_b, alpha, .. } = ws;
        alpha[0] = log_b[0];
        for a in &mut alpha[1..n] {
            *a = f64::NEG_INFINITY;
        }
        for t in 1..t_len {
            let (prev, cur) = alpha[(t - 1) * n..(t + 1) * n].split_at_mut(n);
            for j in 0..n {
                let mut acc = f64::NEG_INFINITY;
                for i in j.saturating_sub(2)..=j {
                    let lt = self.log_trans[i * n + j];
                    if lt != f64::NEG_INFINITY {
                        acc = log_add(acc, prev[i] + lt);
                    }
                }
                cur[j] = acc + log_b[t * n + j];
            }
        }
        log_sum(&alpha[(t_len - 1) * n..t_len * n])
    }

    /// Log-space backward pass; fills ln β in `ws.beta`.
    fn backward_log(&self, t_len: usize, ws: &mut Workspace) {
        let n = self.n_states();
        if ws.beta.len() < t_len * n {
            ws.beta.resize(t_len * n, 0.0);
        }
        let Workspace { log_b, beta, .. } = ws;
        for b in &mut beta[(t_len - 1) * n..t_len * n] {
            *b = 0.0;
        }
        for t in (0..t_len - 1).rev() {
            let (cur, next) = beta[t * n..(t + 2) * n].split_at_mut(n);
            for i in 0..n {
                let mut acc = f64::NEG_INFINITY;
                for j in i..(i + 3).min(n) {
                    let lt = self.log_trans[i * n + j];
                    if lt != f64::NEG_INFINITY {
                        acc = log_add(acc, lt + log_b[(t + 1) * n + j] + next[j]);
                    }
                }
                cur[i] = acc;
            }
        }
    }

    /// The most likely state path and its log-probability (the paper's scoring, §II-A).
    pub fn viterbi(&self, seq: &Sequence) -> Result<ViterbiPath> {
        self.viterbi_with(seq, &mut Workspace::new())
    }

    /// [`Hmm::viterbi`] with caller-owned buffers.
    pub fn viterbi_with(&self, seq: &Sequence, ws: &mut Workspace) -> Result<ViterbiPath> {
        let log_prob = self.viterbi_log_prob_with(seq, ws)?;
        let n = self.n_states();
        let t_len = seq.len();
        let last = &ws.alpha[(t_len - 1) * n..t_len * n];
        let mut best = 0;
        for (j, &v) in last.iter().enumerate() {
            if v > last[best] {
                best = j;
            }
        }
        let mut states = vec![0usize; t_len];
        states[t_len - 1] = best;
        for t in (1..t_len).rev() {
            best = ws.back[t * n + best] as usize;
            states[t - 1] = best;
        }
        Ok(ViterbiPath { log_prob, states })
    }

    /// Only the Viterbi log-probability (no path), allocation-free with a warm workspace.
    pub fn viterbi_log_prob_with(&self, seq: &Sequence, ws: &mut Workspace) -> Result<f64> {
        self.check_dim(seq)?;
        self.emissions(seq, ws);
        let n = self.n_states();
        let t_len = seq.len();
        if ws.back.len() < t_len * n {
            ws.back.resize(t_len * n, 0);
        }
        let Workspace {
            log_b, alpha, back, ..
        } = ws;
        alpha[0] = log_b[0];
        for a in &mut alpha[1..n] {
            *a = f64::NEG_INFINITY;
        }
        for t in 1..t_len {
            let (prev, cur) = alpha[(t - 1) * n..(t + 1) * n].split_at_mut(n);
            for j in 0..n {
                let mut best = f64::NEG_INFINITY;
                let mut arg = j;
                // Ascending i, strict >: ties go to the lowest predecessor, like hmmlearn.
                for i in j.saturating_sub(2)..=j {
                    let lt = self.log_trans[i * n + j];
                    if lt == f64::NEG_INFINITY {
                        continue;
                    }
                    let v = prev[i] + lt;
                    if v > best {
                        best = v;
                        arg = i;
                    }
                }
                cur[j] = best + log_b[t * n + j];
                back[t * n + j] = arg as u32;
            }
        }
        Ok(alpha[(t_len - 1) * n..t_len * n]
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max))
    }

    /// Per-frame Viterbi log-probability.
    pub fn viterbi_per_frame(&self, seq: &Sequence) -> Result<f64> {
        Ok(self.viterbi(seq)?.log_prob / seq.len() as f64)
    }

    /// Posterior state probabilities γ_t(i) (T×N, row-major) and ln P(O).
    pub fn posteriors(&self, seq: &Sequence) -> Result<(Vec<f64>, f64)> {
        self.check_dim(seq)?;
        let mut ws = Workspace::new();
        let mut stats = crate::stats::Stats::new(self.n_states(), self.dim);
        let mut gamma = Vec::new();
        let ll = self.e_step(seq, None, &mut ws, &mut stats, Some(&mut gamma));
        Ok((gamma, ll))
    }

    /// E-step for one sequence: accumulates expected counts into `stats` and returns ln P(O).
    /// Tries the scaled recursion first and falls back to log space if it underflows.
    /// `cols` is the sequence transposed to dimension-major (D×T, see [`transpose`]), which
    /// training computes once per fit rather than once per iteration; `None` transposes
    /// into the workspace.
    pub(crate) fn e_step(
        &self,
        seq: &Sequence,
        cols: Option<&[f64]>,
        ws: &mut Workspace,
        stats: &mut crate::stats::Stats,
        gamma_out: Option<&mut Vec<f64>>,
    ) -> f64 {
        self.emissions_scaled(seq, ws);
        let mut own = std::mem::take(&mut ws.cols);
        let cols = match cols {
            Some(c) => c,
            None => {
                transpose(seq, &mut own);
                &own[..]
            }
        };
        let ll = self.e_step_with_cols(seq, cols, ws, stats, gamma_out);
        ws.cols = own;
        ll
    }

    fn e_step_with_cols(
        &self,
        seq: &Sequence,
        cols: &[f64],
        ws: &mut Workspace,
        stats: &mut crate::stats::Stats,
        gamma_out: Option<&mut Vec<f64>>,
    ) -> f64 {
        match self.e_step_scaled(seq, cols, ws, stats) {
            Some(ll) => {
                if let Some(g) = gamma_out {
                    collect_gamma(ws, seq.len(), self.n_states(), g);
                }
                ll
            }
            None => {
                stats.fallbacks += 1;
                // The scaled pass left ln b unwritten; the same kernel recomputes it.
                self.emissions(seq, ws);
                let ll = self.e_step_log(seq, cols, ws, stats);
                if let Some(g) = gamma_out {
                    collect_gamma(ws, seq.len(), self.n_states(), g);
                }
                ll
            }
        }
    }

    /// Scaled forward-backward on emissions shifted by their per-frame maximum (see
    /// [`crate::scaled`]). Returns `None` (and leaves `stats` untouched) if any normaliser
    /// underflows or overflows.
    fn e_step_scaled(
        &self,
        seq: &Sequence,
        cols: &[f64],
        ws: &mut Workspace,
        stats: &mut crate::stats::Stats,
    ) -> Option<f64> {
        let n = self.n_states();
        let t_len = seq.len();
        let tn = t_len * n;
        if ws.gamma.len() < tn {
            ws.gamma.resize(tn, 0.0);
        }
        if ws.xi.len() < 3 * (n + 2) {
            ws.xi.resize(3 * (n + 2), 0.0);
        }
        let skip = self.config.topology == crate::Topology::LeftToRightSkip;
        let Workspace { fb, gamma, xi, .. } = ws;
        let counts = crate::scaled::Counts {
            gamma: &mut gamma[..tn],
            xi: &mut xi[..],
        };
        let ll = crate::scaled::forward_backward(t_len, &self.trans, n, skip, fb, counts)?;
        for (k, x) in xi.chunks_exact(n + 2).take(3).enumerate() {
            for i in 0..n - k.min(n) {
                stats.trans[i * n + i + k] += x[i];
            }
        }
        stats.accumulate(&gamma[..tn], &cols[..self.dim * t_len], t_len);
        stats.log_likelihood += ll;
        stats.sequences += 1;
        Some(ll)
    }

    /// Log-space forward-backward (the fallback).
    fn e_step_log(
        &self,
        seq: &Sequence,
        cols: &[f64],
        ws: &mut Workspace,
        stats: &mut crate::stats::Stats,
    ) -> f64 {
        let n = self.n_states();
        let t_len = seq.len();
        let ll = self.forward_log(t_len, ws);
        self.backward_log(t_len, ws);
        let tn = t_len * n;
        if ws.gamma.len() < tn {
            ws.gamma.resize(tn, 0.0);
        }
        let Workspace {
            log_b,
            alpha,
            beta,
            gamma,
            ..
        } = ws;
        let mut row = vec![0.0; n];
        for t in 0..t_len {
            // Renormalise γ per frame, as hmmlearn does.
            for i in 0..n {
                row[i] = alpha[t * n + i] + beta[t * n + i];
            }
            let z = log_sum(&row);
            for i in 0..n {
                gamma[i * t_len + t] = (row[i] - z).exp();
            }
            if t + 1 < t_len {
                for i in 0..n {
                    for j in i..(i + 3).min(n) {
                        let lt = self.log_trans[i * n + j];
                        if lt == f64::NEG_INFINITY {
                            continue;
                        }
                        let v =
                            alpha[t * n + i] + lt + log_b[(t + 1) * n + j] + beta[(t + 1) * n + j]
                                - ll;
                        stats.trans[i * n + j] += v.exp();
                    }
                }
            }
        }
        stats.accumulate(&gamma[..tn], &cols[..self.dim * t_len], t_len);
        stats.log_likelihood += ll;
        stats.sequences += 1;
        ll
    }
}

/// Writes `seq` transposed to dimension-major (D×T) into `out`, the layout of the M-step
/// sums.
pub(crate) fn transpose(seq: &Sequence, out: &mut Vec<f64>) {
    let d = seq.dim();
    let t_len = seq.len();
    out.clear();
    out.resize(d * t_len, 0.0);
    for (t, x) in seq.frames().enumerate() {
        for (j, v) in x.iter().enumerate() {
            out[j * t_len + t] = *v;
        }
    }
}

fn collect_gamma(ws: &Workspace, t_len: usize, n: usize, out: &mut Vec<f64>) {
    out.clear();
    out.resize(t_len * n, 0.0);
    for i in 0..n {
        for t in 0..t_len {
            out[t * n + i] = ws.gamma[i * t_len + t];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{CovarianceFloor, HmmConfig};
    use approx::assert_relative_eq;

    /// A sequence whose scaled forward normaliser underflows (c₁ ≈ 1e-300) must fall back to
    /// log space with freshly computed ln b, and agree with the log-space forward score.
    #[test]
    fn underflowing_scaled_e_step_falls_back_to_log_space() {
        let cfg = HmmConfig::builder()
            .n_states(2)
            .floor(CovarianceFloor::None)
            .build()
            .unwrap();
        let trans = vec![vec![1.0 - 1e-300, 1e-300], vec![0.0, 1.0]];
        let hmm = Hmm::from_parameters(
            cfg,
            &trans,
            &[vec![0.0], vec![100.0]],
            &[vec![1.0], vec![1.0]],
        )
        .unwrap();
        let seq = Sequence::from_frames(&[[0.0], [100.0], [100.0]]).unwrap();
        let mut ws = Workspace::new();
        let mut stats = crate::stats::Stats::new(2, 1);
        let mut gamma = Vec::new();
        let ll = hmm.e_step(&seq, None, &mut ws, &mut stats, Some(&mut gamma));
        assert_eq!(
            stats.fallbacks, 1,
            "the scaled pass should have underflowed"
        );
        assert_relative_eq!(ll, hmm.log_likelihood(&seq).unwrap(), max_relative = 1e-12);
        // The only likely path: state 0, then state 1 twice.
        for (g, want) in gamma.iter().zip([1.0, 0.0, 0.0, 1.0, 0.0, 1.0]) {
            assert_relative_eq!(*g, want, epsilon = 1e-12);
        }
    }
}
