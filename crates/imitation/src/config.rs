//! Every setting that shapes the databases, validated once (STYLE.md §6) and saved with them,
//! so a model file says how it was produced.

use bayes_selector::SelectorConfig;
use bayes_selector::sparse_histogram::{Discretizer, DiscretizerBuilder};
use hmm::{GestureDatabase, GestureDbConfig};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::segmenter::SegmenterConfig;
use vocabulary::OBSERVATION_LEN;
use vocabulary::Selection;

/// When the robot makes its next attempt after one finished.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Rearm {
    /// After the world is reset (the human replaces the box, §IV-B footnote 4), or when the
    /// attempt reached a subgoal of a multi-step plan (the plan continues from there).
    #[default]
    OnReset,
    /// At the next robot observation, whatever the outcome.
    Immediately,
}

/// Half-widths of the goal region around the captured state, per object dimension
/// [X, Y, Z, θx, θy, θz, σx, σy, σz]; `None` = any value (DESIGN.md "States are regions").
///
/// The default is the paper's lift goal (§IV-B): Z within ±5 cm of the captured height,
/// X and Y within a looser ±10 cm, any orientation and scale.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GoalTolerance(pub [Option<f64>; OBSERVATION_LEN]);

impl Default for GoalTolerance {
    fn default() -> Self {
        let mut t = [None; OBSERVATION_LEN];
        t[0] = Some(0.10);
        t[1] = Some(0.10);
        t[2] = Some(0.05);
        Self(t)
    }
}

impl GoalTolerance {
    /// Every dimension free (add constraints with [`GoalTolerance::with`]).
    #[must_use]
    pub fn any() -> Self {
        Self([None; OBSERVATION_LEN])
    }

    /// The same with dimension `dim` (0..9, in [`OBSERVATION_LEN`] order; others are ignored)
    /// constrained to ± `half_width`. Ranges are checked by [`ConfigBuilder::build`].
    #[must_use]
    pub fn with(mut self, dim: usize, half_width: f64) -> Self {
        if let Some(slot) = self.0.get_mut(dim) {
            *slot = Some(half_width);
        }
        self
    }

    /// The bounds `[c − t, c + t]` around `centre`.
    pub(crate) fn bounds(&self, centre: &[f64; OBSERVATION_LEN]) -> Vec<Option<(f64, f64)>> {
        self.0
            .iter()
            .zip(centre)
            .map(|(t, c)| t.map(|t| (c - t, c + t)))
            .collect()
    }

    fn validate(&self) -> Result<()> {
        for (d, t) in self.0.iter().enumerate() {
            if let Some(t) = t
                && !(t.is_finite() && *t >= 0.0)
            {
                return Err(Error::InvalidConfig {
                    field: "goal_tolerance",
                    reason: format!("dimension {d}: half-width {t} must be finite and ≥ 0"),
                });
            }
        }
        Ok(())
    }
}

/// The settings of a [`Model`](crate::Model) and its [`Learner`](crate::Learner). Build
/// with [`Config::builder`]:
///
/// | name | default | meaning | range |
/// |---|---|---|---|
/// | `gesture_db` | [`GestureDbConfig::default`] (10-state left-to-right HMMs, ε = 0) | the Action database (§II-A) | validated by `hmm` |
/// | `condition_grid` | 9-D object state, 5 cm / 30° / 0.5 bins | s_t cells of P_h, P_r, the prior and the state sequence | 9 dims |
/// | `outcome_grid` | 9-D object state, 1 cm / 10° / 0.1 bins (Fig. 3's 1 cm²) | s_{t+1} cells and goal regions | 9 dims |
/// | `selector` | [`SelectorConfig::default`] | smoothing, unseen actions, subgoal search (`max_plan_steps = 0`: one-step task) | validated by `bayes-selector` |
/// | `goal_tolerance` | Z ± 5 cm, X/Y ± 10 cm, rest any | the goal region around the captured state | finite, ≥ 0 |
/// | `selection` | `Map` | MAP or posterior sampling | — |
/// | `seed` | 0 | seed of the sampling generator (saved with the model) | any |
/// | `replay_rate_hz` | 120 | frame rate of the replay plans (§II-B) | finite, > 0 |
/// | `segmenter` | [`SegmenterConfig::default`] | manual/automatic segmentation (§II-A) | `dim` = 9 |
/// | `settle_ns` | 0 | after playback ends, wait this long before reading the end state | any |
/// | `playback_timeout_ns` | 2 s | an attempt with no playback-finished event ends this long after the plan's duration | > 0 |
/// | `rearm` | `OnReset` | when the next attempt starts | — |
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ConfigBuilder", into = "ConfigBuilder")]
pub struct Config {
    pub(crate) gesture_db: GestureDbConfig,
    pub(crate) condition_grid: Discretizer,
    pub(crate) outcome_grid: Discretizer,
    pub(crate) selector: SelectorConfig,
    pub(crate) goal_tolerance: GoalTolerance,
    pub(crate) selection: Selection,
    pub(crate) seed: u64,
    pub(crate) replay_rate_hz: f64,
    pub(crate) segmenter: SegmenterConfig,
    pub(crate) settle_ns: u64,
    pub(crate) playback_timeout_ns: u64,
    pub(crate) rearm: Rearm,
}

impl Default for Config {
    fn default() -> Self {
        // The defaults are valid by construction (the builder's unit test checks it); build
        // the value directly so `Default` cannot fail.
        let b = ConfigBuilder::default();
        Self {
            gesture_db: b.gesture_db,
            condition_grid: b.condition_grid,
            outcome_grid: b.outcome_grid,
            selector: b.selector,
            goal_tolerance: b.goal_tolerance,
            selection: b.selection,
            seed: b.seed,
            replay_rate_hz: b.replay_rate_hz,
            segmenter: b.segmenter,
            settle_ns: b.settle_ns,
            playback_timeout_ns: b.playback_timeout_ns,
            rearm: b.rearm,
        }
    }
}

impl Config {
    /// A builder holding the defaults of the table above.
    pub fn builder() -> ConfigBuilder {
        ConfigBuilder::default()
    }
    /// The Action database settings (HMMs, ε).
    #[must_use]
    pub fn gesture_db(&self) -> &GestureDbConfig {
        &self.gesture_db
    }
    /// The grid of s_t.
    #[must_use]
    pub fn condition_grid(&self) -> &Discretizer {
        &self.condition_grid
    }
    /// The grid of s_{t+1} and of goals.
    #[must_use]
    pub fn outcome_grid(&self) -> &Discretizer {
        &self.outcome_grid
    }
    /// The selector settings.
    #[must_use]
    pub fn selector(&self) -> &SelectorConfig {
        &self.selector
    }
    /// The goal region around a captured state.
    #[must_use]
    pub fn goal_tolerance(&self) -> &GoalTolerance {
        &self.goal_tolerance
    }
    /// MAP or sampling.
    #[must_use]
    pub fn selection(&self) -> Selection {
        self.selection
    }
    /// Seed of the sampling generator.
    #[must_use]
    pub fn seed(&self) -> u64 {
        self.seed
    }
    /// Frame rate of replay plans.
    #[must_use]
    pub fn replay_rate_hz(&self) -> f64 {
        self.replay_rate_hz
    }
    /// The segmenter settings.
    #[must_use]
    pub fn segmenter(&self) -> &SegmenterConfig {
        &self.segmenter
    }
    /// Wait after playback before reading the end state.
    #[must_use]
    pub fn settle_ns(&self) -> u64 {
        self.settle_ns
    }
    /// Time after the plan's duration at which an unfinished attempt ends anyway.
    #[must_use]
    pub fn playback_timeout_ns(&self) -> u64 {
        self.playback_timeout_ns
    }
    /// When the next attempt starts.
    #[must_use]
    pub fn rearm(&self) -> Rearm {
        self.rearm
    }
}

/// Consuming builder for [`Config`]; [`build`](Self::build) checks every setting.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[must_use]
pub struct ConfigBuilder {
    gesture_db: GestureDbConfig,
    condition_grid: Discretizer,
    outcome_grid: Discretizer,
    selector: SelectorConfig,
    goal_tolerance: GoalTolerance,
    selection: Selection,
    seed: u64,
    replay_rate_hz: f64,
    segmenter: SegmenterConfig,
    settle_ns: u64,
    playback_timeout_ns: u64,
    rearm: Rearm,
}

/// The default grids (DESIGN.md: 1 cm outcome cells; coarser conditions, as in Fig. 3).
fn default_grid(position: f64, angle_bins: u32, scale: f64) -> Discretizer {
    DiscretizerBuilder::object_state(position, angle_bins, scale)
        .build()
        // Constants, not outside data: the unit test `defaults_build_and_equal_default` runs it.
        .expect("the default object-state grids are valid") // ok: constants
}

impl Default for ConfigBuilder {
    fn default() -> Self {
        Self {
            gesture_db: GestureDbConfig::default(),
            condition_grid: default_grid(0.05, 12, 0.5),
            outcome_grid: default_grid(0.01, 36, 0.1),
            selector: SelectorConfig::default(),
            goal_tolerance: GoalTolerance::default(),
            selection: Selection::Map,
            seed: 0,
            replay_rate_hz: 120.0,
            segmenter: SegmenterConfig::default(),
            settle_ns: 0,
            playback_timeout_ns: 2_000_000_000,
            rearm: Rearm::OnReset,
        }
    }
}

impl ConfigBuilder {
    /// The Action database settings.
    pub fn gesture_db(mut self, c: GestureDbConfig) -> Self {
        self.gesture_db = c;
        self
    }
    /// The grid of s_t.
    pub fn condition_grid(mut self, g: Discretizer) -> Self {
        self.condition_grid = g;
        self
    }
    /// The grid of s_{t+1} and of goals.
    pub fn outcome_grid(mut self, g: Discretizer) -> Self {
        self.outcome_grid = g;
        self
    }
    /// The selector settings.
    pub fn selector(mut self, c: SelectorConfig) -> Self {
        self.selector = c;
        self
    }
    /// The goal region around a captured state.
    pub fn goal_tolerance(mut self, t: GoalTolerance) -> Self {
        self.goal_tolerance = t;
        self
    }
    /// MAP or sampling.
    pub fn selection(mut self, s: Selection) -> Self {
        self.selection = s;
        self
    }
    /// Seed of the sampling generator.
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
    /// Frame rate of replay plans.
    pub fn replay_rate_hz(mut self, hz: f64) -> Self {
        self.replay_rate_hz = hz;
        self
    }
    /// The segmenter settings.
    pub fn segmenter(mut self, c: SegmenterConfig) -> Self {
        self.segmenter = c;
        self
    }
    /// Wait after playback before reading the end state.
    pub fn settle_ns(mut self, ns: u64) -> Self {
        self.settle_ns = ns;
        self
    }
    /// Time after the plan's duration at which an unfinished attempt ends anyway.
    pub fn playback_timeout_ns(mut self, ns: u64) -> Self {
        self.playback_timeout_ns = ns;
        self
    }
    /// When the next attempt starts.
    pub fn rearm(mut self, r: Rearm) -> Self {
        self.rearm = r;
        self
    }

    /// Check every setting against the table of [`Config`].
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] naming the setting, or the `hmm` error for a bad gesture
    /// database setting.
    pub fn build(self) -> Result<Config> {
        let bad = |field, reason: String| Err(Error::InvalidConfig { field, reason });
        // Runs every check of the gesture database's configuration.
        GestureDatabase::new(self.gesture_db)?;
        for (field, g) in [
            ("condition_grid", &self.condition_grid),
            ("outcome_grid", &self.outcome_grid),
        ] {
            if g.dims() != OBSERVATION_LEN {
                return bad(
                    field,
                    format!(
                        "has {} dimensions; the object observation has {OBSERVATION_LEN} (§II-C)",
                        g.dims()
                    ),
                );
            }
        }
        self.goal_tolerance.validate()?;
        if !(self.replay_rate_hz.is_finite() && self.replay_rate_hz > 0.0) {
            return bad(
                "replay_rate_hz",
                format!("{} must be finite and > 0", self.replay_rate_hz),
            );
        }
        if self.segmenter.dim() != vocabulary::NUM_DOF {
            return bad(
                "segmenter",
                format!(
                    "dim {} must be the robot's {} DOF",
                    self.segmenter.dim(),
                    vocabulary::NUM_DOF
                ),
            );
        }
        if self.playback_timeout_ns == 0 {
            return bad("playback_timeout_ns", "must be > 0".into());
        }
        Ok(Config {
            gesture_db: self.gesture_db,
            condition_grid: self.condition_grid,
            outcome_grid: self.outcome_grid,
            selector: self.selector,
            goal_tolerance: self.goal_tolerance,
            selection: self.selection,
            seed: self.seed,
            replay_rate_hz: self.replay_rate_hz,
            segmenter: self.segmenter,
            settle_ns: self.settle_ns,
            playback_timeout_ns: self.playback_timeout_ns,
            rearm: self.rearm,
        })
    }
}

impl From<Config> for ConfigBuilder {
    fn from(c: Config) -> Self {
        Self {
            gesture_db: c.gesture_db,
            condition_grid: c.condition_grid,
            outcome_grid: c.outcome_grid,
            selector: c.selector,
            goal_tolerance: c.goal_tolerance,
            selection: c.selection,
            seed: c.seed,
            replay_rate_hz: c.replay_rate_hz,
            segmenter: c.segmenter,
            settle_ns: c.settle_ns,
            playback_timeout_ns: c.playback_timeout_ns,
            rearm: c.rearm,
        }
    }
}

impl TryFrom<ConfigBuilder> for Config {
    type Error = Error;
    fn try_from(b: ConfigBuilder) -> Result<Self> {
        b.build()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_build_and_equal_default() {
        assert_eq!(Config::builder().build().unwrap(), Config::default());
        assert_eq!(Config::default().condition_grid().dims(), OBSERVATION_LEN);
    }

    #[test]
    fn every_range_is_checked() {
        let field = |r: Result<Config>| match r {
            Err(Error::InvalidConfig { field, .. }) => field,
            other => panic!("expected InvalidConfig, got {other:?}"),
        };
        let z = Discretizer::builder()
            .linear("Z", 0.0, 0.01)
            .build()
            .unwrap();
        assert_eq!(
            field(Config::builder().condition_grid(z.clone()).build()),
            "condition_grid"
        );
        assert_eq!(
            field(Config::builder().outcome_grid(z).build()),
            "outcome_grid"
        );
        assert_eq!(
            field(
                Config::builder()
                    .goal_tolerance(GoalTolerance::any().with(2, f64::NAN))
                    .build()
            ),
            "goal_tolerance"
        );
        assert_eq!(
            field(
                Config::builder()
                    .goal_tolerance(GoalTolerance::any().with(0, -1.0))
                    .build()
            ),
            "goal_tolerance"
        );
        assert_eq!(
            field(Config::builder().replay_rate_hz(0.0).build()),
            "replay_rate_hz"
        );
        assert_eq!(
            field(Config::builder().replay_rate_hz(f64::INFINITY).build()),
            "replay_rate_hz"
        );
        assert_eq!(
            field(Config::builder().playback_timeout_ns(0).build()),
            "playback_timeout_ns"
        );
        let seg = SegmenterConfig::builder().dim(3).build().unwrap();
        assert_eq!(field(Config::builder().segmenter(seg).build()), "segmenter");
        let eps = GestureDbConfig::builder().epsilon(f64::NAN).build();
        // The hmm builder already refuses it; a deserialised one is caught by `build`.
        assert!(eps.is_err());
    }

    #[test]
    fn serde_revalidates() {
        let c = Config::default();
        let json = serde_json::to_string(&c).unwrap();
        let back: Config = serde_json::from_str(&json).unwrap();
        assert_eq!(back, c);
        let bad = json.replace("\"replay_rate_hz\":120.0", "\"replay_rate_hz\":-1.0");
        assert_ne!(bad, json);
        assert!(serde_json::from_str::<Config>(&bad).is_err());
    }
}
