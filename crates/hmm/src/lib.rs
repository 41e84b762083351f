//! Left-to-right Gaussian hidden Markov models for encoding and recognising actions
//! (Grimes, Rashid & Rao, "Towards a Real-Time Bayesian Imitation System for a Humanoid
//! Robot", §II-A).
//!
//! * [`Hmm`]: N states (10 by default), one full- or diagonal-covariance Gaussian per state,
//!   start in state 0, transitions i→i, i→i+1 (optionally i→i+2); forbidden transitions stay
//!   exactly zero through training.
//! * Training: [`Hmm::fit`] = segment initialisation + Baum-Welch over many sequences of
//!   different lengths, with a [`CovarianceFloor`] that keeps every Σ symmetric positive
//!   definite, and a [`FitReport`] of the per-iteration log-likelihood.
//! * Scoring: [`Hmm::log_likelihood`] (forward, log space), [`Hmm::viterbi`], per-frame
//!   variants.
//! * [`OnlineRecognizer`]: an incremental forward filter over all models of a database,
//!   allocation-free per frame, giving P(a | O_1..O_t).
//! * [`GestureDatabase`]: the paper's online clustering with the novelty threshold ε.
//! * [`ReplayPlan`]: the state means and dwell times that playback interpolates (§II-B).
//!
//! The numerics agree with hmmlearn 0.3.3 to ~1e-12 on the reference vectors shipped in
//! `tests/data/hmm/`.
//!
//! ```
//! use hmm::{GestureDatabase, GestureDbConfig, HmmConfig, Sequence};
//!
//! // Two kinds of 1-D "gestures": a rising and a falling ramp.
//! let ramp = |a: f64, b: f64, wiggle: f64| {
//!     let frames: Vec<[f64; 1]> = (0..40)
//!         .map(|t| [a + (b - a) * t as f64 / 39.0 + wiggle * (t as f64 * 1.7).sin()])
//!         .collect();
//!     Sequence::from_frames(&frames)
//! };
//! let cfg = GestureDbConfig::builder()
//!     .hmm(HmmConfig::builder().n_states(4).build()?)
//!     .build()?;
//! let mut db = GestureDatabase::new(cfg)?;
//! let a = db.observe(ramp(0.0, 1.0, 0.01)?)?;
//! let b = db.observe(ramp(1.0, 0.0, 0.01)?)?;
//! let c = db.observe(ramp(0.0, 1.0, 0.02)?)?;
//! assert!(a.created && b.created && !c.created);
//! assert_eq!(c.action, a.action);
//!
//! // Frame-by-frame recognition of a new rising ramp.
//! let mut rec = db.recognizer()?;
//! for frame in ramp(0.0, 1.0, 0.015)?.frames() {
//!     rec.push(frame)?;
//! }
//! assert_eq!(rec.best().map(|(id, _)| id), Some(a.action));
//! # Ok::<(), hmm::HmmError>(())
//! ```
#![warn(missing_docs)]
// Index loops mirror the subscripts of the equations (α_t(j) = Σ_i α_{t−1}(i) a_ij …) and
// often index several arrays with the same i, j; iterator chains would hide the math.
#![allow(clippy::needless_range_loop)]
// `!(x > 0.0)` is deliberate throughout: unlike `x <= 0.0` it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod config;
pub mod dataset;
mod emission;
mod error;
mod gaussian;
mod gesture_db;
mod inference;
mod model;
mod online;
mod replay;
mod scaled;
mod sequence;
mod simd;
mod stats;
mod train;

pub use config::{CovarianceFloor, HmmConfig, HmmConfigBuilder, Topology};
pub use error::{HmmError, Result};
pub use gaussian::{CovarianceType, Gaussian};
pub use gesture_db::{
    Action, Assignment, GestureDatabase, GestureDbConfig, GestureDbConfigBuilder, Retrain,
    ScoreCriterion,
};
pub use inference::{ViterbiPath, Workspace};
pub use model::Hmm;
pub use online::OnlineRecognizer;
pub use replay::ReplayPlan;
pub use sequence::{MAX_ABS_VALUE, Sequence};
pub use train::FitReport;
