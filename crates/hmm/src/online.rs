//! Frame-by-frame recognition: the paper's per-frame P(a_t | O_1..O_t) (Fig. 1, "Action"
//! database).

use crate::gesture_db::ActionId;
use crate::sequence::validate_frame;
use crate::{Gaussian, Hmm, HmmError, Result};

/// One model's filter state.
#[derive(Debug, Clone)]
struct Slot {
    id: ActionId,
    n: usize,
    log_trans: Vec<f64>,
    states: Vec<Gaussian>,
    /// Transition probabilities exp(log_trans), row-major.
    trans: Vec<f64>,
    /// ln α_t(j) − log_scale, shifted so that its maximum is 0 (−∞ for unreachable states).
    la: Vec<f64>,
    /// exp(la[j]) (0 where it underflows), from the last normalisation.
    ea: Vec<f64>,
    log_scale: f64,
    log_likelihood: f64,
}

/// ln(e^a + e^b) for a ≥ b, skipping the transcendental calls when e^(b−a) is below 1e-16
/// of the result (the exact value then rounds to a + e^(b−a), itself below one part in 1e16).
#[inline]
fn log_add_sorted(hi: f64, lo: f64) -> f64 {
    let d = lo - hi;
    if d < -37.0 { hi } else { hi + d.exp().ln_1p() }
}

/// Below this, the linear-space prediction Σ_i exp(la_i) a_ij may have lost terms to
/// underflow (each lost term is < 1e-307, so above it they change the sum by < 1e-17 of
/// itself); the state is then predicted in log space.
const LINEAR_MIN: f64 = 1e-290;

/// ln Σ_{i=lo..=j} exp(la[i] + ln a_ij), in log space (exact however small the terms).
#[cold]
fn log_space_predict(s: &Slot, lo: usize, j: usize) -> f64 {
    let n = s.n;
    let mut hi = f64::NEG_INFINITY;
    let mut terms = [f64::NEG_INFINITY; 3];
    for (slot, i) in (lo..=j).enumerate() {
        let v = s.la[i] + s.log_trans[i * n + j];
        terms[slot] = v;
        hi = hi.max(v);
    }
    if hi == f64::NEG_INFINITY {
        return hi;
    }
    let mut acc = hi;
    let mut used_hi = false;
    for &v in &terms {
        if v == hi && !used_hi {
            used_hi = true;
        } else if v != f64::NEG_INFINITY {
            acc = log_add_sorted(acc, v);
        }
    }
    acc
}

/// An incremental forward filter over every model of a database, fed one frame at a time.
///
/// Each frame costs one Gaussian evaluation, one logarithm and one exponential per
/// *reachable* state per model and no allocation: all buffers are sized when the recogniser
/// is built. The transition step runs in linear space on the cached exp(ln α) and falls back
/// to log space for a state whose predicted mass is too small for that to be exact. The forward variables
/// are kept in log space, shifted so that their maximum is zero, so the filter is exact
/// however badly a model explains the motion: a probability-space filter would lose a state
/// whose mass fell below 1e-308 of the others even when a later frame makes it dominant.
#[derive(Debug, Clone)]
pub struct OnlineRecognizer {
    dim: usize,
    slots: Vec<Slot>,
    ids: Vec<ActionId>,
    log_prior: Vec<f64>,
    log_likelihoods: Vec<f64>,
    posterior: Vec<f64>,
    scratch: Vec<f64>,
    frames: usize,
}

impl OnlineRecognizer {
    /// Builds a recogniser over `models` with a uniform prior over actions.
    pub fn new<'a>(models: impl IntoIterator<Item = (ActionId, &'a Hmm)>) -> Result<Self> {
        let mut slots = Vec::new();
        let mut dim = None;
        for (id, h) in models {
            match dim {
                None => dim = Some(h.dim()),
                Some(d) if d != h.dim() => {
                    return Err(HmmError::DimensionMismatch {
                        expected: d,
                        got: h.dim(),
                    });
                }
                _ => {}
            }
            let n = h.n_states();
            slots.push(Slot {
                id,
                n,
                trans: h.log_trans.iter().map(|v| v.exp()).collect(),
                log_trans: h.log_trans.clone(),
                states: h.states().to_vec(),
                la: vec![f64::NEG_INFINITY; n],
                ea: vec![0.0; n],
                log_scale: 0.0,
                log_likelihood: 0.0,
            });
        }
        let m = slots.len();
        let dim = dim.unwrap_or(0);
        let mut r = OnlineRecognizer {
            dim,
            ids: slots.iter().map(|s| s.id).collect(),
            slots,
            log_prior: vec![-(m.max(1) as f64).ln(); m],
            log_likelihoods: vec![0.0; m],
            posterior: vec![0.0; m],
            scratch: vec![0.0; dim],
            frames: 0,
        };
        r.reset();
        Ok(r)
    }

    /// Replaces the uniform prior by normalised weights (e.g. each action's number of
    /// training sequences). Weights must be finite, ≥ 0, with a positive sum.
    pub fn with_prior(mut self, weights: &[f64]) -> Result<Self> {
        if weights.len() != self.slots.len() {
            return Err(HmmError::DimensionMismatch {
                expected: self.slots.len(),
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
        for s in &mut self.slots {
            s.la.iter_mut().for_each(|v| *v = f64::NEG_INFINITY);
            s.ea.iter_mut().for_each(|v| *v = 0.0);
            s.log_scale = 0.0;
            s.log_likelihood = 0.0;
        }
        self.frames = 0;
        self.log_likelihoods.iter_mut().for_each(|v| *v = 0.0);
        let m = self.slots.len();
        for (p, lp) in self.posterior.iter_mut().zip(&self.log_prior) {
            *p = if m > 0 { lp.exp() } else { 0.0 };
        }
    }

    /// Feeds one frame. A frame with NaN/Inf or of the wrong length is rejected and leaves
    /// the filter unchanged.
    pub fn push(&mut self, frame: &[f64]) -> Result<()> {
        if self.slots.is_empty() {
            return Ok(());
        }
        validate_frame(frame, self.dim)?;
        let first = self.frames == 0;
        for (k, s) in self.slots.iter_mut().enumerate() {
            let n = s.n;
            if first {
                s.la[0] = s.states[0].log_density(frame, &mut self.scratch);
            } else {
                // Descending j: la[j] reads la[j−2..=j] before they are overwritten.
                for j in (0..n).rev() {
                    let lo = j.saturating_sub(2);
                    // Linear space first: Σ_i exp(la[i]) a_ij from the cached exponentials
                    // (max la is 0, so the sum is exact to rounding unless it is tiny).
                    let mut lin = 0.0;
                    for i in lo..=j {
                        lin += s.ea[i] * s.trans[i * n + j];
                    }
                    let pred = if lin > LINEAR_MIN {
                        lin.ln()
                    } else {
                        log_space_predict(s, lo, j)
                    };
                    s.la[j] = if pred == f64::NEG_INFINITY {
                        pred
                    } else {
                        pred + s.states[j].log_density(frame, &mut self.scratch)
                    };
                }
            }
            let m = s.la.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if m.is_finite() {
                let mut sum = 0.0f64;
                for (v, e) in s.la.iter_mut().zip(s.ea.iter_mut()) {
                    *v -= m;
                    *e = v.exp();
                    sum += *e;
                }
                s.log_scale += m;
                s.log_likelihood = s.log_scale + sum.ln();
            } else {
                s.ea.iter_mut().for_each(|e| *e = 0.0);
                s.log_likelihood = f64::NEG_INFINITY;
            }
            self.log_likelihoods[k] = s.log_likelihood;
        }
        self.frames += 1;
        // P(a | O_1..t) ∝ P(O_1..t | a) P(a), normalised in log space.
        let mut z = f64::NEG_INFINITY;
        for (ll, lp) in self.log_likelihoods.iter().zip(&self.log_prior) {
            let v = ll + lp;
            if v > z {
                z = v;
            }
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
            *p = (ll + lp - z).exp();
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
        self.slots.len()
    }

    /// Whether there are no models.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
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
        let mut rec = OnlineRecognizer::new([(7, &a), (9, &b)]).unwrap();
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
        assert_eq!(rec.best().map(|b| b.0), Some(7));
        assert_eq!(rec.ids(), &[7, 9]);
    }

    #[test]
    fn a_motion_no_model_explains_stays_finite() {
        let cfg = HmmConfig::builder().n_states(5).build().unwrap();
        let (a, _) = Hmm::fit(cfg, &[&wave(0.0, 60)]).unwrap();
        let mut rec = OnlineRecognizer::new([(0, &a)]).unwrap();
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
        let mut rec = OnlineRecognizer::new([(0, &a)]).unwrap();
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
        let rec = OnlineRecognizer::new([(0, &a), (1, &a)]).unwrap();
        let mut rec = rec.with_prior(&[3.0, 1.0]).unwrap();
        rec.push(&[0.0, 1.0]).unwrap();
        assert!((rec.posterior()[0] - 0.75).abs() < 1e-12);
        assert!(
            OnlineRecognizer::new([(0, &a)])
                .unwrap()
                .with_prior(&[0.0])
                .is_err()
        );
    }
}
