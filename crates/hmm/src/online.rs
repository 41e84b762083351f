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
    trans: Vec<f64>,
    states: Vec<Gaussian>,
    /// Forward variables scaled so that their maximum is 1: α_t(j) = p_j · e^{log_scale}.
    p: Vec<f64>,
    pred: Vec<f64>,
    lb: Vec<f64>,
    log_scale: f64,
    log_likelihood: f64,
}

/// An incremental forward filter over every model of a database, fed one frame at a time.
///
/// Each frame costs one Gaussian evaluation per *reachable* state per model and no
/// allocation: all buffers are sized when the recogniser is built. The forward variables are
/// kept scaled to a maximum of 1 with the scale in log space, and the emission shift is taken
/// over reachable states only, so a motion that no model explains cannot underflow the filter
/// (the failure of a plainly scaled forward pass).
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
                trans: h.transmat().to_vec(),
                states: h.states().to_vec(),
                p: vec![0.0; n],
                pred: vec![0.0; n],
                lb: vec![0.0; n],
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
            s.p.iter_mut().for_each(|v| *v = 0.0);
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
                s.pred.iter_mut().for_each(|v| *v = 0.0);
                s.pred[0] = 1.0;
            } else {
                for j in 0..n {
                    let mut acc = 0.0;
                    for i in j.saturating_sub(2)..=j {
                        acc += s.p[i] * s.trans[i * n + j];
                    }
                    s.pred[j] = acc;
                }
            }
            let mut m = f64::NEG_INFINITY;
            for j in 0..n {
                if s.pred[j] > 0.0 {
                    let l = s.states[j].log_density(frame, &mut self.scratch);
                    s.lb[j] = l;
                    if l > m {
                        m = l;
                    }
                }
            }
            let mut c = 0.0;
            let mut vmax = 0.0f64;
            for j in 0..n {
                let v = if s.pred[j] > 0.0 {
                    s.pred[j] * (s.lb[j] - m).exp()
                } else {
                    0.0
                };
                s.p[j] = v;
                c += v;
                vmax = vmax.max(v);
            }
            if c > 0.0 && c.is_finite() && m.is_finite() {
                s.log_likelihood = s.log_scale + m + c.ln();
                s.log_scale += m + vmax.ln();
                // Divide rather than multiply by 1/vmax: vmax may be subnormal.
                s.p.iter_mut().for_each(|v| *v /= vmax);
            } else {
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
