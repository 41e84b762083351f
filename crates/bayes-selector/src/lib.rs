//! Bayesian action selection for imitation (paper §III, Eq. 1–3).
//!
//! Given the world state s_t and a goal s_G, the robot picks
//! argmax_a P(s_{t+1} | a_t, s_t) · P(a_t | s_t, s_G) (Eq. 3): a forward model says how likely
//! each action is to bring the object into the target region, a prior says how much the
//! teacher preferred it. This crate holds the three learned databases of Fig. 1 that the
//! selection needs (the fourth, the gesture database, is the `hmm` crate; actions are its
//! HMM ids):
//!
//! - [`ForwardModel`]: P_h from watching the human and P_r from the robot's attempts, each a
//!   [`ConditionalTable`](sparse_histogram::ConditionalTable) with sample counts; per (a, s)
//!   P_h is used while n_h ≥ n_r, else P_r (§III-B).
//! - [`PriorModel`]: P(a | s, s_G) from the teacher's choices, with Dirichlet smoothing and
//!   back-off.
//! - [`StateSequenceModel`]: P(s_{t+1} | s_t), proposing the next subgoal towards s_G; a
//!   one-step task collapses s_{t+1} = s_G (§IV-B).
//!
//! [`BayesSelector`] ties them together. Every [`Decision`] carries the per-action breakdown
//! (log prior, log forward, which forward model, n_h, n_r, posterior) of the paper's Fig. 4b.
//! Goals are regions ([`Goal`]): P(s_{t+1} ∈ goal) sums the forward histogram over the goal's
//! cells, optionally after a tolerance kernel. Actions without data follow an explicit
//! [`UnseenPolicy`]; every log term is finite.
//!
//! ```
//! use bayes_selector::{BayesSelector, ForwardSource, Goal, GoalKey, SelectorConfig};
//! use bayes_selector::sparse_histogram::Discretizer;
//! use vocabulary::ActionId;
//!
//! # fn main() -> bayes_selector::Result<()> {
//! // Box height only, 5 cm bins; the goal is "held at chest height", 25–35 cm.
//! let grid = Discretizer::builder().linear("Z", 0.0, 0.05).build()?;
//! let mut sel = BayesSelector::new(SelectorConfig::default(), grid.clone(), grid.clone())?;
//! let goal = Goal::new(GoalKey::Id(0), grid.region_within(&[Some((0.25, 0.349))])?);
//! let (table, lifted) = ([0.0], [0.30]);
//!
//! // Watching: the teacher lifts with one hand (action 1) twice, two hands (action 2) once.
//! let (one_hand, two_hands) = (ActionId(1), ActionId(2));
//! for a in [one_hand, one_hand, two_hands] {
//!     sel.observe_demonstration(a, &table, &lifted, GoalKey::Id(0))?;
//! }
//! assert_eq!(sel.select(&table, &goal)?.action, one_hand);
//!
//! // Imitating: the one-hand lift keeps failing; once n_r(1) > n_h(1), P_r takes over.
//! for _ in 0..3 {
//!     sel.observe_robot(one_hand, &table, &table)?;
//! }
//! let d = sel.select(&table, &goal)?;
//! assert_eq!(d.score(one_hand).map(|s| s.forward_source), Some(Some(ForwardSource::Robot)));
//! assert_eq!(d.action, two_hands);
//! # Ok(())
//! # }
//! ```
#![warn(missing_docs)]

mod config;
mod error;
mod forward_model;
mod goal;
mod prior;
mod selector;
mod state_sequence;

pub use sparse_histogram;

pub use config::{SelectorConfig, SelectorConfigBuilder, UnseenPolicy};
pub use error::{Error, Result};
pub use forward_model::{ForwardModel, ForwardSource};
pub use goal::{Goal, GoalKey};
pub use prior::{ActionCounts, PriorModel, PriorSource};
pub use selector::{ActionScore, BayesSelector, Decision, Mode};
pub use state_sequence::{Collapse, StateSequenceModel, Target};

pub(crate) use vocabulary::ActionId;
