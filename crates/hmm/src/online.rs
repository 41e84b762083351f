//! Frame-by-frame recognition: the paper's per-frame P(a_t | O_1..O_t) (Fig. 1, "Action"
//! database).
//!
//! Every state of every model is laid out flat, states in vector lanes, so that one frame
//! costs two vector passes over all S states at once: the emissions (one packed triangular
//! product per state, [`crate::emission::frame_emissions`]) and the log-space forward step
//! (two exponentials and one logarithm per state, then one exponential for the
//! likelihood). Models follow each other in the flat order; a state's predecessors j−2, j−1
//! and j are read at fixed offsets, with −∞ transition weights where they belong to another
//! model, so the pass never needs to know where a model ends.

use crate::emission::{StateLanes, frame_emissions};
use crate::sequence::validate_frame;
use crate::simd::{exp_flushed, ln_normal};
use crate::{Hmm, HmmError, Result};
use vocabulary::ActionId;

/// Entries in front of the flat state array, so that state 0 can read "states −1 and −2"
/// (ln α = −∞, transition weight −∞).
const PAD: usize = 2;

/// The filter's numbers, flat over all states (index s + PAD in `la`, s elsewhere).
#[derive(Debug, Clone)]
struct Filter {
    /// ln a_{j−2,j}, ln a_{j−1,j}, ln a_{j,j} of every state j (−∞ where not a predecessor).
    log_trans: [Vec<f64>; 3],
    /// ln α_t(j) − log_scale of its model, shifted so that each model's maximum is 0
    /// (−∞ for unreachable states).
    la: Vec<f64>,
    /// The next frame's la, before the shift.
    next: Vec<f64>,
    /// ln b_j(x_t).
    log_b: Vec<f64>,
    /// Each state's model's maximum of `next` (the shift into `la`).
    shift: Vec<f64>,
    /// exp(la), for the likelihood.
    exp: Vec<f64>,
}

/// An incremental forward filter over every model of a database, fed one frame at a time.
///
/// Each frame costs one Gaussian evaluation, three exponentials and one logarithm per state,
/// all in vector lanes, and no allocation: every buffer is sized when the recogniser is
/// built. The forward variables are kept in log space, shifted so that each model's maximum
/// is zero, and each state's prediction is a log-sum-exp over its (at most three)
/// predecessors, so the filter is exact however badly a model explains the motion: a
/// probability-space filter would lose a state whose mass fell below 1e-308 of the others
/// even when a later frame makes it dominant. With 9-D full covariances that is not rare:
/// on ordinary motion more than half of the states' linear-space predictions underflow.
///
/// The emissions are bit-identical to those of [`Hmm::log_likelihood`]; the logarithms and
/// exponentials are the crate's own vectorisable ones (within 1 and 2 ulp), so the
/// likelihoods agree with the batch forward pass to far better than 1e-11 of their
/// magnitude (the tested bound).
#[derive(Debug, Clone)]
pub struct OnlineRecognizer {
    dim: usize,
    ids: Vec<ActionId>,
    /// First flat state of each model, then S.
    starts: Vec<usize>,
    emission: StateLanes,
    filter: Filter,
    log_scale: Vec<f64>,
    log_prior: Vec<f64>,
    log_likelihoods: Vec<f64>,
    posterior: Vec<f64>,
    frames: usize,
}

impl OnlineRecognizer {
    /// Builds a recogniser over `models` with a uniform prior over actions. Every model must
    /// be left-to-right with jumps of at most two states (both [`crate::Topology`] variants).
    pub fn new<'a>(models: impl IntoIterator<Item = (ActionId, &'a Hmm)>) -> Result<Self> {
        let models: Vec<(ActionId, &Hmm)> = models.into_iter().collect();
        let dim = models.first().map_or(0, |(_, h)| h.dim());
        let mut starts = vec![0];
        for (_, h) in &models {
            if h.dim() != dim {
                return Err(HmmError::DimensionMismatch {
                    expected: dim,
                    got: h.dim(),
                });
            }
            starts.push(starts.last().copied().unwrap_or(0) + h.n_states());
        }
        let emission = StateLanes::new(dim, models.iter().flat_map(|(_, h)| h.states()));
        let lanes = emission.lanes();
        let mut log_trans = [
            vec![f64::NEG_INFINITY; lanes],
            vec![f64::NEG_INFINITY; lanes],
            vec![f64::NEG_INFINITY; lanes],
        ];
        for (k, (id, h)) in models.iter().enumerate() {
            let n = h.n_states();
            for i in 0..n {
                for j in 0..n {
                    let lt = h.log_trans[i * n + j];
                    if lt == f64::NEG_INFINITY {
                        continue;
                    }
                    if j < i || j > i + 2 {
                        return Err(HmmError::InvalidModel {
                            reason: format!(
                                "action {id}: transition {i}→{j} is not left-to-right with \
                                 jumps of at most two states"
                            ),
                        });
                    }
                    log_trans[2 - (j - i)][starts[k] + j] = lt;
                }
            }
        }
        let m = models.len();
        let mut r = OnlineRecognizer {
            dim,
            ids: models.iter().map(|(id, _)| *id).collect(),
            starts,
            emission,
            filter: Filter {
                log_trans,
                la: vec![f64::NEG_INFINITY; PAD + lanes],
                next: vec![f64::NEG_INFINITY; lanes],
                log_b: vec![0.0; lanes],
                shift: vec![0.0; lanes],
                exp: vec![0.0; lanes],
            },
            log_scale: vec![0.0; m],
            log_prior: vec![-(m.max(1) as f64).ln(); m],
            log_likelihoods: vec![0.0; m],
            posterior: vec![0.0; m],
            frames: 0,
        };
        r.reset();
        Ok(r)
    }

    /// Replaces the uniform prior by normalised weights (e.g. each action's number of
    /// training sequences). Weights must be finite, ≥ 0, with a positive sum.
    pub fn with_prior(mut self, weights: &[f64]) -> Result<Self> {
        if weights.len() != self.ids.len() {
            return Err(HmmError::DimensionMismatch {
                expected: self.ids.len(),
                got: weights.len(),
            });
        }
        let total: f64 = weights.iter().sum();
        if weights.iter().any(|w| !(w.is_finite() && *w >= 0.0)) || !(total > 0.0) {
            return Err(HmmError::InvalidParameter {
                name: "prior",
                reason: "weights must be finite, non-negative, and not all zero".into(),
            });
        }
        self.log_prior = weights.iter().map(|w| (w / total).ln()).collect();
        self.reset();
        Ok(self)
    }

    /// Starts a new observation sequence (e.g. at a segment start).
    pub fn reset(&mut self) {
        let f = &mut self.filter;
        f.la.iter_mut().for_each(|v| *v = f64::NEG_INFINITY);
        self.log_scale.iter_mut().for_each(|v| *v = 0.0);
        self.frames = 0;
        self.log_likelihoods.iter_mut().for_each(|v| *v = 0.0);
        let m = self.ids.len();
        for (p, lp) in self.posterior.iter_mut().zip(&self.log_prior) {
            *p = if m > 0 { lp.exp() } else { 0.0 };
        }
    }

    /// Feeds one frame. A frame with NaN/Inf or of the wrong length is rejected and leaves
    /// the filter unchanged.
    pub fn push(&mut self, frame: &[f64]) -> Result<()> {
        if self.ids.is_empty() {
            return Ok(());
        }
        validate_frame(frame, self.dim)?;
        let f = &mut self.filter;
        frame_emissions(&self.emission, frame, &mut f.log_b);
        if self.frames == 0 {
            f.next.iter_mut().for_each(|v| *v = f64::NEG_INFINITY);
            for &s in &self.starts[..self.ids.len()] {
                f.next[s] = f.log_b[s];
            }
        } else {
            predict(f);
        }
        normalise(
            f,
            &self.starts,
            &mut self.log_scale,
            &mut self.log_likelihoods,
        );
        self.frames += 1;
        // P(a | O_1..t) ∝ P(O_1..t | a) P(a), normalised in log space.
        let mut z = f64::NEG_INFINITY;
        for (ll, lp) in self.log_likelihoods.iter().zip(&self.log_prior) {
            z = z.max(ll + lp);
        }
        if z == f64::NEG_INFINITY {
            self.posterior.iter_mut().for_each(|p| *p = 0.0);
            return Ok(());
        }
        let mut sum = 0.0;
        for ((p, ll), lp) in self
            .posterior
            .iter_mut()
            .zip(&self.log_likelihoods)
            .zip(&self.log_prior)
        {
            *p = exp_flushed(ll + lp - z);
            sum += *p;
        }
        let inv = 1.0 / sum;
        self.posterior.iter_mut().for_each(|p| *p *= inv);
        Ok(())
    }
    /// The action ids, in the order of every per-model slice.
    pub fn ids(&self) -> &[ActionId] {
        &self.ids
    }

    /// ln P(O_1..O_t | model) for every model.
    pub fn log_likelihoods(&self) -> &[f64] {
        &self.log_likelihoods
    }

    /// P(a | O_1..O_t) for every model (sums to 1 once a frame was pushed).
    pub fn posterior(&self) -> &[f64] {
        &self.posterior
    }

    /// The most probable action and its posterior.
    pub fn best(&self) -> Option<(ActionId, f64)> {
        let mut best: Option<(ActionId, f64)> = None;
        for (&id, &p) in self.ids.iter().zip(&self.posterior) {
            if best.is_none_or(|(_, bp)| p > bp) {
                best = Some((id, p));
            }
        }
        best
    }

    /// Frames pushed since the last reset.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Number of models.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether there are no models.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }
}

crate::simd::multiversion!(
    /// next_j = ln Σ_i exp(la_i + ln a_ij) + ln b_j for every state j, over its predecessors
    /// i = j−2, j−1, j, as a log-sum-exp from the largest term (exact however small the
    /// terms; the sum of the shifted exponentials lies in [1, 3]). Terms below e^−708 of
    /// the largest are dropped: each changes the sum by less than 1e-308 of itself.
    fn predict(f: &mut Filter) => predict_portable
);

#[inline(always)]
fn predict_portable(f: &mut Filter) {
    let n = f.next.len();
    let [w2, w1, w0] = &f.log_trans;
    let (l2, l1, l0) = (&f.la[..n], &f.la[1..n + 1], &f.la[2..n + 2]);
    let (w2, w1, w0, lb) = (&w2[..n], &w1[..n], &w0[..n], &f.log_b[..n]);
    let next = &mut f.next[..n];
    for s in 0..n {
        // Predecessors in ascending order, as the batch forward pass takes them.
        let (a, b, c) = (l2[s] + w2[s], l1[s] + w1[s], l0[s] + w0[s]);
        // The largest term contributes exactly e^0 = 1: only the other two need an
        // exponential (min/max give them exactly, −∞ included).
        let (lo_ab, hi_ab) = (a.min(b), a.max(b));
        let hi = hi_ab.max(c);
        let mid = lo_ab.max(hi_ab.min(c));
        let lo = lo_ab.min(c);
        let reachable = hi > f64::NEG_INFINITY;
        let h = if reachable { hi } else { 0.0 };
        let sum = (1.0 + exp_flushed(mid - h)) + exp_flushed(lo - h);
        let v = (h + ln_normal(sum)) + lb[s];
        next[s] = if reachable { v } else { f64::NEG_INFINITY };
    }
}

crate::simd::multiversion!(
    /// Per model: shifts `next` so that its maximum is 0 into `la`, adds the shift to the
    /// model's log-scale and writes ln P(O_1..t | model).
    fn normalise(f: &mut Filter, starts: &[usize], log_scale: &mut [f64], ll: &mut [f64])
        => normalise_portable
);

#[inline(always)]
fn normalise_portable(f: &mut Filter, starts: &[usize], log_scale: &mut [f64], ll: &mut [f64]) {
    // Each model's maximum, copied to its states (unreachable models shift by 0: their
    // states stay −∞).
    for w in starts.windows(2) {
        let next = &f.next[w[0]..w[1]];
        let mut m = f64::NEG_INFINITY;
        for &v in next {
            if v > m {
                m = v;
            }
        }
        let m = if m.is_finite() { m } else { 0.0 };
        f.shift[w[0]..w[1]].iter_mut().for_each(|v| *v = m);
    }
    // The shift and the exponentials over all states at once, in vector lanes.
    let n = f.next.len();
    let (next, shift) = (&f.next[..n], &f.shift[..n]);
    let (la, e) = (&mut f.la[PAD..PAD + n], &mut f.exp[..n]);
    for s in 0..n {
        let l = next[s] - shift[s];
        la[s] = l;
        e[s] = exp_flushed(l);
    }
    for ((w, scale), ll) in starts.windows(2).zip(log_scale).zip(ll) {
        let sum: f64 = f.exp[w[0]..w[1]].iter().sum();
        if sum > 0.0 {
            *scale += f.shift[w[0]];
            *ll = *scale + sum.ln();
        } else {
            *ll = f64::NEG_INFINITY;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{HmmConfig, Sequence};

    fn wave(phase: f64, len: usize) -> Sequence {
        let frames: Vec<[f64; 2]> = (0..len)
            .map(|t| {
                let x = t as f64 / len as f64;
                [(x * 3.0 + phase).sin(), (x * 2.0 - phase).cos()]
            })
            .collect();
        Sequence::from_frames(&frames).unwrap()
    }

    #[test]
    fn every_prefix_matches_the_batch_forward_pass() {
        let cfg = HmmConfig::builder().n_states(5).build().unwrap();
        let (a, _) = Hmm::fit(cfg, &[&wave(0.0, 60), &wave(0.05, 70)]).unwrap();
        let (b, _) = Hmm::fit(cfg, &[&wave(1.5, 60)]).unwrap();
        let mut rec = OnlineRecognizer::new([(ActionId(7), &a), (ActionId(9), &b)]).unwrap();
        let probe = wave(0.02, 50);
        for t in 0..probe.len() {
            rec.push(probe.frame(t)).unwrap();
            let prefix = Sequence::from_flat(2, probe.as_flat()[..(t + 1) * 2].to_vec()).unwrap();
            for (k, h) in [&a, &b].iter().enumerate() {
                let batch = h.log_likelihood(&prefix).unwrap();
                let online = rec.log_likelihoods()[k];
                assert!(
                    (online - batch).abs() <= 1e-9 * batch.abs().max(1.0),
                    "t {t} model {k}: {online} vs {batch}"
                );
            }
            let s: f64 = rec.posterior().iter().sum();
            assert!((s - 1.0).abs() < 1e-12);
        }
        assert_eq!(rec.best().map(|b| b.0), Some(ActionId(7)));
        assert_eq!(rec.ids(), &[ActionId(7), ActionId(9)]);
    }

    #[test]
    fn a_motion_no_model_explains_stays_finite() {
        let cfg = HmmConfig::builder().n_states(5).build().unwrap();
        let (a, _) = Hmm::fit(cfg, &[&wave(0.0, 60)]).unwrap();
        let mut rec = OnlineRecognizer::new([(ActionId(0), &a)]).unwrap();
        for t in 0..200 {
            let far = [50.0 + t as f64, -80.0];
            rec.push(&far).unwrap();
            assert!(rec.log_likelihoods()[0].is_finite());
        }
        let batch = a
            .log_likelihood(
                &Sequence::from_frames(
                    &(0..200)
                        .map(|t| [50.0 + t as f64, -80.0])
                        .collect::<Vec<_>>(),
                )
                .unwrap(),
            )
            .unwrap();
        assert!((rec.log_likelihoods()[0] - batch).abs() <= 1e-9 * batch.abs());
    }

    #[test]
    fn bad_frames_are_rejected_without_changing_state() {
        let cfg = HmmConfig::builder().n_states(3).build().unwrap();
        let (a, _) = Hmm::fit(cfg, &[&wave(0.0, 30)]).unwrap();
        let mut rec = OnlineRecognizer::new([(ActionId(0), &a)]).unwrap();
        rec.push(&[0.0, 1.0]).unwrap();
        let before = rec.log_likelihoods().to_vec();
        assert!(matches!(
            rec.push(&[f64::NAN, 0.0]),
            Err(HmmError::NonFiniteValue { .. })
        ));
        assert!(matches!(
            rec.push(&[0.0]),
            Err(HmmError::DimensionMismatch { .. })
        ));
        assert_eq!(rec.log_likelihoods(), &before[..]);
        assert_eq!(rec.frames(), 1);
        rec.reset();
        assert_eq!(rec.frames(), 0);
    }

    #[test]
    fn prior_weights_shift_the_posterior() {
        let cfg = HmmConfig::builder().n_states(3).build().unwrap();
        let (a, _) = Hmm::fit(cfg, &[&wave(0.0, 30)]).unwrap();
        let rec = OnlineRecognizer::new([(ActionId(0), &a), (ActionId(1), &a)]).unwrap();
        let mut rec = rec.with_prior(&[3.0, 1.0]).unwrap();
        rec.push(&[0.0, 1.0]).unwrap();
        assert!((rec.posterior()[0] - 0.75).abs() < 1e-12);
        assert!(
            OnlineRecognizer::new([(ActionId(0), &a)])
                .unwrap()
                .with_prior(&[0.0])
                .is_err()
        );
    }

    /// A 9-D motion: the recogniser's real shape.
    fn reach(phase: f64, len: usize, far: bool) -> Sequence {
        let frames: Vec<[f64; 9]> = (0..len)
            .map(|t| {
                let x = t as f64 / len as f64;
                let mut f = [0.0; 9];
                for (i, v) in f.iter_mut().enumerate() {
                    *v = (x * (1.0 + i as f64 * 0.4) + phase + i as f64).sin()
                        + 0.05 * ((t * 7 + i * 3) as f64).sin();
                    // Every 13th frame of a "far" probe lands far from every model, so that
                    // states' linear-space mass underflows and must be recovered exactly.
                    if far && t % 13 == 6 {
                        *v += 25.0 * (i as f64 - 4.0);
                    }
                }
                f
            })
            .collect();
        Sequence::from_frames(&frames).unwrap()
    }

    /// Models of different sizes, both topologies and both covariance kinds, one after
    /// another in the flat layout across lane blocks: every prefix against the batch
    /// forward pass, on a probe that follows a model and on one that keeps leaving them all.
    #[test]
    fn mixed_models_match_the_batch_forward_pass_on_every_prefix() {
        use crate::{CovarianceType, Topology};
        let mut models = Vec::new();
        for (k, (n, topology, cov)) in [
            (10, Topology::LeftToRight, CovarianceType::Full),
            (3, Topology::LeftToRightSkip, CovarianceType::Full),
            (7, Topology::LeftToRightSkip, CovarianceType::Diagonal),
            (1, Topology::LeftToRight, CovarianceType::Full),
            (12, Topology::LeftToRightSkip, CovarianceType::Full),
        ]
        .into_iter()
        .enumerate()
        {
            let cfg = HmmConfig::builder()
                .n_states(n)
                .topology(topology)
                .covariance(cov)
                .build()
                .unwrap();
            let train = [reach(k as f64, 80, false), reach(k as f64 + 0.1, 90, false)];
            let (h, _) = Hmm::fit(cfg, &[&train[0], &train[1]]).unwrap();
            models.push(h);
        }
        let mut rec = OnlineRecognizer::new(
            models
                .iter()
                .enumerate()
                .map(|(k, h)| (ActionId(k as u32 + 1), h)),
        )
        .unwrap();
        assert_eq!(rec.len(), 5);
        for far in [false, true] {
            rec.reset();
            let probe = reach(2.05, 70, far);
            for t in 0..probe.len() {
                rec.push(probe.frame(t)).unwrap();
                let prefix =
                    Sequence::from_flat(9, probe.as_flat()[..(t + 1) * 9].to_vec()).unwrap();
                for (k, h) in models.iter().enumerate() {
                    let batch = h.log_likelihood(&prefix).unwrap();
                    let online = rec.log_likelihoods()[k];
                    assert!(
                        (online - batch).abs() <= 1e-11 * batch.abs().max(1.0),
                        "far {far} t {t} model {k}: {online} vs {batch}"
                    );
                }
                let s: f64 = rec.posterior().iter().sum();
                assert!((s - 1.0).abs() < 1e-12);
            }
            if !far {
                assert_eq!(
                    rec.best().map(|b| b.0),
                    Some(ActionId(3)),
                    "{:?}",
                    rec.posterior()
                );
            }
        }
    }

    /// Every instruction-set copy of the kernels (portable, AVX, AVX2 + FMA, AVX-512F, as far
    /// as this CPU has them) gives the same bits: Baum-Welch fits (emission pass, E-step
    /// accumulation) and the online recogniser's log-likelihoods and posterior, frame by
    /// frame, on a probe that follows a model and on one that keeps leaving them all.
    #[test]
    fn every_instruction_set_copy_gives_the_same_bits() {
        use crate::simd::{Isa, forced};
        use crate::{CovarianceType, Topology};
        let run = || {
            let mut models = Vec::new();
            for (k, (n, cov)) in [(10, CovarianceType::Full), (7, CovarianceType::Diagonal)]
                .into_iter()
                .enumerate()
            {
                let cfg = HmmConfig::builder()
                    .n_states(n)
                    .topology(Topology::LeftToRightSkip)
                    .covariance(cov)
                    .build()
                    .unwrap();
                let train = [reach(k as f64, 80, false), reach(k as f64 + 0.1, 90, false)];
                models.push(Hmm::fit(cfg, &[&train[0], &train[1]]).unwrap().0);
            }
            let mut bits: Vec<u64> = Vec::new();
            for h in &models {
                for g in h.states() {
                    bits.extend(g.mean().iter().chain(g.covariance()).map(|v| v.to_bits()));
                }
                bits.extend(h.transmat().iter().map(|v| v.to_bits()));
            }
            let mut rec = OnlineRecognizer::new(
                models
                    .iter()
                    .enumerate()
                    .map(|(k, h)| (ActionId(k as u32), h)),
            )
            .unwrap();
            for far in [false, true] {
                rec.reset();
                let probe = reach(1.05, 60, far);
                for t in 0..probe.len() {
                    rec.push(probe.frame(t)).unwrap();
                    bits.extend(rec.log_likelihoods().iter().map(|v| v.to_bits()));
                    bits.extend(rec.posterior().iter().map(|v| v.to_bits()));
                }
            }
            bits
        };
        let portable = forced(Isa::Portable, run);
        let available = Isa::available();
        for isa in &available[1..] {
            assert!(
                forced(*isa, run) == portable,
                "{isa:?} differs from the portable copy"
            );
        }
        eprintln!("compared {available:?}");
    }

    #[test]
    fn no_models_and_mismatched_dimensions() {
        let mut empty = OnlineRecognizer::new(std::iter::empty()).unwrap();
        assert!(empty.is_empty());
        empty.push(&[1.0, 2.0]).unwrap();
        assert_eq!(empty.best(), None);
        let cfg = HmmConfig::builder().n_states(3).build().unwrap();
        let (a, _) = Hmm::fit(cfg, &[&wave(0.0, 30)]).unwrap();
        let (b, _) = Hmm::fit(cfg, &[&reach(0.0, 30, false)]).unwrap();
        assert!(matches!(
            OnlineRecognizer::new([(ActionId(0), &a), (ActionId(1), &b)]),
            Err(HmmError::DimensionMismatch {
                expected: 2,
                got: 9
            })
        ));
    }
}
