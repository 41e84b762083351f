//! The gesture database: online hard clustering of demonstrations into actions (§II-A).

use serde::{Deserialize, Serialize};

use crate::inference::Workspace;
use crate::{FitReport, Hmm, HmmConfig, HmmError, OnlineRecognizer, ReplayPlan, Result, Sequence};

use vocabulary::ActionId;

/// How a sequence is scored against each model before comparing with ε.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ScoreCriterion {
    /// ln P(O | model) / T, summed over all paths.
    #[default]
    Forward,
    /// max over paths of ln P(O, path) / T — the paper's choice (§II-A).
    Viterbi,
}

/// How the winning model is retrained on its sequences.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Retrain {
    /// Segment initialisation on all its sequences, then the full Baum-Welch budget.
    /// Deterministic in the set of sequences; what the hmmlearn reference does.
    #[default]
    FromScratch,
    /// Continue Baum-Welch from the current parameters for this many iterations.
    WarmStart {
        /// Iterations per retrain.
        iterations: usize,
    },
}

/// Configuration of a [`GestureDatabase`]. Build with [`GestureDbConfig::builder`].
///
/// | name | default | meaning | range |
/// |---|---|---|---|
/// | `hmm` | [`HmmConfig::default`] | every new model's hyper-parameters | — |
/// | `epsilon` | 0.0 | a sequence whose best per-frame score is below ε starts a new action | finite |
/// | `criterion` | `Forward` | per-frame forward or Viterbi score | — |
/// | `retrain` | `FromScratch` | how the winner is retrained | — |
/// | `max_sequences_per_action` | `None` | keep only the most recent K sequences per action for retraining | ≥ 1 |
///
/// **Why ε = 0.** It is the paper's value, and on the 90 push/wave/sweep sequences of the
/// reference data a sequence scores +15 to +19 nats per frame under its own action's model
/// and −250 to −740 under the others', so 0 sits deep in the gap: with hmmlearn's settings
/// every ε in (−218.2, 14.59] recovers the three actions exactly. Per-frame scores are
/// compared (never raw sums), because raw log-likelihoods grow with the sequence length.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GestureDbConfig {
    hmm: HmmConfig,
    epsilon: f64,
    criterion: ScoreCriterion,
    retrain: Retrain,
    max_sequences_per_action: Option<usize>,
}

impl Default for GestureDbConfig {
    fn default() -> Self {
        GestureDbConfig {
            hmm: HmmConfig::default(),
            epsilon: 0.0,
            criterion: ScoreCriterion::Forward,
            retrain: Retrain::FromScratch,
            max_sequences_per_action: None,
        }
    }
}

impl GestureDbConfig {
    /// Starts a builder from the defaults.
    pub fn builder() -> GestureDbConfigBuilder {
        GestureDbConfigBuilder(GestureDbConfig::default())
    }
    /// The HMM hyper-parameters.
    pub fn hmm(&self) -> &HmmConfig {
        &self.hmm
    }
    /// The novelty threshold ε (nats per frame).
    pub fn epsilon(&self) -> f64 {
        self.epsilon
    }
    /// The scoring criterion.
    pub fn criterion(&self) -> ScoreCriterion {
        self.criterion
    }
    /// The retraining rule.
    pub fn retrain(&self) -> Retrain {
        self.retrain
    }
    /// The per-action sequence cap.
    pub fn max_sequences_per_action(&self) -> Option<usize> {
        self.max_sequences_per_action
    }

    fn validate(&self) -> Result<()> {
        self.hmm.validate()?;
        if !self.epsilon.is_finite() {
            return Err(HmmError::InvalidParameter {
                name: "epsilon",
                reason: "must be finite".into(),
            });
        }
        if self.max_sequences_per_action == Some(0) {
            return Err(HmmError::InvalidParameter {
                name: "max_sequences_per_action",
                reason: "must be at least 1".into(),
            });
        }
        if let Retrain::WarmStart { iterations: 0 } = self.retrain {
            return Err(HmmError::InvalidParameter {
                name: "retrain",
                reason: "a warm start needs at least one iteration".into(),
            });
        }
        Ok(())
    }
}

/// Consuming builder for [`GestureDbConfig`].
#[derive(Debug, Clone, Copy)]
#[must_use]
pub struct GestureDbConfigBuilder(GestureDbConfig);

impl GestureDbConfigBuilder {
    /// HMM hyper-parameters of every new model.
    pub fn hmm(mut self, h: HmmConfig) -> Self {
        self.0.hmm = h;
        self
    }
    /// Novelty threshold ε, nats per frame.
    pub fn epsilon(mut self, e: f64) -> Self {
        self.0.epsilon = e;
        self
    }
    /// Scoring criterion.
    pub fn criterion(mut self, c: ScoreCriterion) -> Self {
        self.0.criterion = c;
        self
    }
    /// Retraining rule.
    pub fn retrain(mut self, r: Retrain) -> Self {
        self.0.retrain = r;
        self
    }
    /// Per-action sequence cap.
    pub fn max_sequences_per_action(mut self, k: Option<usize>) -> Self {
        self.0.max_sequences_per_action = k;
        self
    }
    /// Validates and returns the configuration.
    pub fn build(self) -> Result<GestureDbConfig> {
        self.0.validate()?;
        Ok(self.0)
    }
}

/// One learned action: its HMM and the sequences assigned to it (what retraining needs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Action {
    /// Its id.
    pub id: ActionId,
    /// Its model.
    pub hmm: Hmm,
    /// Sequences assigned to it, in assignment order (capped by `max_sequences_per_action`).
    pub sequences: Vec<Sequence>,
    /// All sequences ever assigned, including any dropped by the cap.
    pub assigned: usize,
}

/// What [`GestureDatabase::observe`] decided.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Assignment {
    /// The action the sequence now belongs to.
    pub action: ActionId,
    /// Whether that action was created for it.
    pub created: bool,
    /// Per-frame score under every model that existed before the decision.
    pub scores: Vec<(ActionId, f64)>,
    /// The best of `scores`, if any.
    pub best: Option<(ActionId, f64)>,
    /// The training run of the new or retrained model.
    pub fit: FitReport,
}

/// The gesture database of §II-A: classify a sequence against every model; below ε start a
/// new action trained on it, otherwise assign it to the best model and retrain that model on
/// all of its sequences.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GestureDbData")]
pub struct GestureDatabase {
    config: GestureDbConfig,
    actions: Vec<Action>,
    next_id: ActionId,
}

/// Serialised form, validated on load ([`GestureDatabase`] itself serialises directly).
#[derive(Deserialize)]
struct GestureDbData {
    config: GestureDbConfig,
    actions: Vec<Action>,
    next_id: ActionId,
}

impl TryFrom<GestureDbData> for GestureDatabase {
    type Error = HmmError;
    /// A database read from disk is checked as if it had been built here: valid settings,
    /// unique ids below `next_id`, one observation dimension, and sequences that match it.
    fn try_from(d: GestureDbData) -> Result<Self> {
        d.config.validate()?;
        let invalid = |reason: String| Err(HmmError::InvalidModel { reason });
        let mut seen = std::collections::BTreeSet::new();
        let dim = d.actions.first().map(|a| a.hmm.dim());
        for a in &d.actions {
            if !seen.insert(a.id) {
                return invalid(format!("action id {} appears twice", a.id));
            }
            if a.id >= d.next_id {
                return invalid(format!(
                    "action id {} is not below next_id {}",
                    a.id, d.next_id
                ));
            }
            if Some(a.hmm.dim()) != dim || a.sequences.iter().any(|s| Some(s.dim()) != dim) {
                return invalid(format!(
                    "action {} has a different observation dimension",
                    a.id
                ));
            }
            if a.sequences.is_empty() || a.assigned < a.sequences.len() {
                return invalid(format!("action {} has inconsistent sequence counts", a.id));
            }
        }
        Ok(GestureDatabase {
            config: d.config,
            actions: d.actions,
            next_id: d.next_id,
        })
    }
}

impl GestureDatabase {
    /// An empty database.
    pub fn new(config: GestureDbConfig) -> Result<Self> {
        config.validate()?;
        Ok(GestureDatabase {
            config,
            actions: Vec::new(),
            next_id: ActionId(0),
        })
    }

    /// Its configuration.
    pub fn config(&self) -> &GestureDbConfig {
        &self.config
    }

    /// The actions, in creation order.
    pub fn actions(&self) -> &[Action] {
        &self.actions
    }

    /// One action by id.
    pub fn action(&self, id: ActionId) -> Result<&Action> {
        self.actions
            .iter()
            .find(|a| a.id == id)
            .ok_or(HmmError::UnknownAction(id))
    }

    /// Number of actions.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// Whether no action has been learned yet.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// Observation dimension, once the first sequence fixed it.
    pub fn dim(&self) -> Option<usize> {
        self.actions.first().map(|a| a.hmm.dim())
    }

    /// Per-frame score of `seq` under every model, by the configured criterion.
    pub fn score(&self, seq: &Sequence) -> Result<Vec<(ActionId, f64)>> {
        let mut ws = Workspace::new();
        self.actions
            .iter()
            .map(|a| {
                let total = match self.config.criterion {
                    ScoreCriterion::Forward => a.hmm.log_likelihood_with(seq, &mut ws)?,
                    ScoreCriterion::Viterbi => a.hmm.viterbi_log_prob_with(seq, &mut ws)?,
                };
                Ok((a.id, total / seq.len() as f64))
            })
            .collect()
    }

    /// The best model for `seq` and its per-frame score, or `None` when the database is
    /// empty or every score is below ε (a novel action). Does not change the database.
    pub fn classify(&self, seq: &Sequence) -> Result<Option<(ActionId, f64)>> {
        let best = best_of(&self.score(seq)?);
        Ok(best.filter(|&(_, s)| s >= self.config.epsilon))
    }

    /// Adds a demonstration: creates a new action or assigns and retrains (§II-A).
    pub fn observe(&mut self, seq: Sequence) -> Result<Assignment> {
        if let Some(d) = self.dim()
            && seq.dim() != d
        {
            return Err(HmmError::DimensionMismatch {
                expected: d,
                got: seq.dim(),
            });
        }
        if seq.len() < self.config.hmm.min_sequence_len() {
            return Err(HmmError::SequenceTooShort {
                sequence: 0,
                len: seq.len(),
                min: self.config.hmm.min_sequence_len(),
            });
        }
        let scores = self.score(&seq)?;
        let best = best_of(&scores);
        match best.filter(|&(_, s)| s >= self.config.epsilon) {
            None => {
                let (hmm, fit) = Hmm::fit(self.config.hmm, &[&seq])?;
                let id = self.next_id;
                self.next_id.0 += 1;
                self.actions.push(Action {
                    id,
                    hmm,
                    sequences: vec![seq],
                    assigned: 1,
                });
                Ok(Assignment {
                    action: id,
                    created: true,
                    scores,
                    best,
                    fit,
                })
            }
            Some((id, _)) => {
                let cap = self.config.max_sequences_per_action;
                let (hmm_cfg, retrain) = (self.config.hmm, self.config.retrain);
                let action = self
                    .actions
                    .iter_mut()
                    .find(|a| a.id == id)
                    .ok_or(HmmError::UnknownAction(id))?;
                let mut seqs = action.sequences.clone();
                seqs.push(seq);
                if let Some(k) = cap
                    && seqs.len() > k
                {
                    seqs.drain(..seqs.len() - k);
                }
                let refs: Vec<&Sequence> = seqs.iter().collect();
                // Train on a copy so that a failure leaves the action as it was.
                let (hmm, fit) = match retrain {
                    Retrain::FromScratch => Hmm::fit(hmm_cfg, &refs)?,
                    Retrain::WarmStart { iterations } => {
                        let mut h = action.hmm.clone();
                        let fit = h.train(&refs, iterations)?;
                        (h, fit)
                    }
                };
                action.hmm = hmm;
                action.sequences = seqs;
                action.assigned += 1;
                Ok(Assignment {
                    action: id,
                    created: false,
                    scores,
                    best,
                    fit,
                })
            }
        }
    }

    /// A frame-by-frame recogniser over the current models (uniform prior).
    pub fn recognizer(&self) -> Result<OnlineRecognizer> {
        OnlineRecognizer::new(self.actions.iter().map(|a| (a.id, &a.hmm)))
    }

    /// The replay plan of one action at `frame_rate_hz`.
    pub fn replay_plan(&self, id: ActionId, frame_rate_hz: f64) -> Result<ReplayPlan> {
        self.action(id)?.hmm.replay_plan(frame_rate_hz)
    }
}

fn best_of(scores: &[(ActionId, f64)]) -> Option<(ActionId, f64)> {
    let mut best: Option<(ActionId, f64)> = None;
    for &(id, s) in scores {
        if best.is_none_or(|(_, b)| s > b) {
            best = Some((id, s));
        }
    }
    best
}
