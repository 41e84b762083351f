//! Hyper-parameters of action selection, validated once (STYLE.md §6).

use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// What the forward term is for an action with no sample in either P_h or P_r for the
/// current state cell (n_h = n_r = 0). Chosen explicitly: never a division by zero, never a
/// silent −∞.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum UnseenPolicy {
    /// Leave the action out of this decision (listed in [`Decision::skipped`](crate::Decision::skipped)).
    Skip,
    /// Use the smoothed estimate with no data, i.e. the base rate p₀ (needs α > 0).
    Smoothed,
    /// Use this fixed log-probability (finite, ≤ 0).
    LogProb(f64),
}

/// Validated selector settings. Build with [`SelectorConfig::builder`]:
///
/// | name | default | meaning | range |
/// |---|---|---|---|
/// | `forward_pseudo_count` | 1.0 | α of the Beta smoothing P(next ∈ goal) = (m + α·p₀)/(W + α), so an action that never reached the goal keeps a finite log-probability | finite, ≥ 0 |
/// | `forward_base_rate` | 0.5 | p₀, the success probability assumed before any sample | (0, 1] |
/// | `prior_pseudo_count` | 1.0 | β of the Dirichlet smoothing P(a\|s,g) = (n_a + β)/(N + β·\|A\|) | finite, ≥ 0 |
/// | `prior_backoff` | true | when (s, g) was never demonstrated, fall back to the counts of g from any state before the uniform 1/\|A\| | bool |
/// | `unseen` | [`UnseenPolicy::Smoothed`] | forward term of an action with n_h = n_r = 0 | see [`UnseenPolicy`] |
/// | `log_floor` | −30 | lowest value any log term takes (instead of −∞ when a smoothing count is 0) | finite, < 0 |
/// | `max_plan_steps` | 8 | depth of the state-sequence search for a subgoal; 0 collapses s_{t+1} onto s_G (§IV-B one-step tasks) | 0..=64 |
/// | `max_plan_nodes` | 4096 | states the subgoal search may expand | ≥ 1 |
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SelectorConfigBuilder", into = "SelectorConfigBuilder")]
pub struct SelectorConfig {
    pub(crate) forward_pseudo_count: f64,
    pub(crate) forward_base_rate: f64,
    pub(crate) prior_pseudo_count: f64,
    pub(crate) prior_backoff: bool,
    pub(crate) unseen: UnseenPolicy,
    pub(crate) log_floor: f64,
    pub(crate) max_plan_steps: u32,
    pub(crate) max_plan_nodes: u32,
}

impl SelectorConfig {
    /// A builder holding the defaults of the table above.
    pub fn builder() -> SelectorConfigBuilder {
        SelectorConfigBuilder::default()
    }

    /// α of the forward Beta smoothing.
    #[must_use]
    pub fn forward_pseudo_count(&self) -> f64 {
        self.forward_pseudo_count
    }

    /// p₀, the base success rate.
    #[must_use]
    pub fn forward_base_rate(&self) -> f64 {
        self.forward_base_rate
    }

    /// β of the prior Dirichlet smoothing.
    #[must_use]
    pub fn prior_pseudo_count(&self) -> f64 {
        self.prior_pseudo_count
    }

    /// Whether the prior backs off to "goal from any state".
    #[must_use]
    pub fn prior_backoff(&self) -> bool {
        self.prior_backoff
    }

    /// The rule for actions with no forward data.
    #[must_use]
    pub fn unseen(&self) -> UnseenPolicy {
        self.unseen
    }

    /// The lowest value of any log term.
    #[must_use]
    pub fn log_floor(&self) -> f64 {
        self.log_floor
    }

    /// Depth of the subgoal search (0 = one-step).
    #[must_use]
    pub fn max_plan_steps(&self) -> u32 {
        self.max_plan_steps
    }

    /// States the subgoal search may expand.
    #[must_use]
    pub fn max_plan_nodes(&self) -> u32 {
        self.max_plan_nodes
    }
}

impl Default for SelectorConfig {
    fn default() -> Self {
        let b = SelectorConfigBuilder::default();
        Self {
            forward_pseudo_count: b.forward_pseudo_count,
            forward_base_rate: b.forward_base_rate,
            prior_pseudo_count: b.prior_pseudo_count,
            prior_backoff: b.prior_backoff,
            unseen: b.unseen,
            log_floor: b.log_floor,
            max_plan_steps: b.max_plan_steps,
            max_plan_nodes: b.max_plan_nodes,
        }
    }
}

/// Consuming builder for [`SelectorConfig`]; every setting is checked in [`build`](Self::build).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[must_use]
pub struct SelectorConfigBuilder {
    forward_pseudo_count: f64,
    forward_base_rate: f64,
    prior_pseudo_count: f64,
    prior_backoff: bool,
    unseen: UnseenPolicy,
    log_floor: f64,
    max_plan_steps: u32,
    max_plan_nodes: u32,
}

impl Default for SelectorConfigBuilder {
    fn default() -> Self {
        Self {
            forward_pseudo_count: 1.0,
            forward_base_rate: 0.5,
            prior_pseudo_count: 1.0,
            prior_backoff: true,
            unseen: UnseenPolicy::Smoothed,
            log_floor: -30.0,
            max_plan_steps: 8,
            max_plan_nodes: 4096,
        }
    }
}

impl SelectorConfigBuilder {
    /// α of the forward Beta smoothing.
    pub fn forward_pseudo_count(mut self, alpha: f64) -> Self {
        self.forward_pseudo_count = alpha;
        self
    }

    /// p₀, the base success rate.
    pub fn forward_base_rate(mut self, p0: f64) -> Self {
        self.forward_base_rate = p0;
        self
    }

    /// β of the prior Dirichlet smoothing.
    pub fn prior_pseudo_count(mut self, beta: f64) -> Self {
        self.prior_pseudo_count = beta;
        self
    }

    /// Whether the prior backs off to "goal from any state".
    pub fn prior_backoff(mut self, on: bool) -> Self {
        self.prior_backoff = on;
        self
    }

    /// The rule for actions with no forward data.
    pub fn unseen(mut self, policy: UnseenPolicy) -> Self {
        self.unseen = policy;
        self
    }

    /// The lowest value of any log term.
    pub fn log_floor(mut self, floor: f64) -> Self {
        self.log_floor = floor;
        self
    }

    /// Depth of the subgoal search (0 = one-step).
    pub fn max_plan_steps(mut self, steps: u32) -> Self {
        self.max_plan_steps = steps;
        self
    }

    /// States the subgoal search may expand.
    pub fn max_plan_nodes(mut self, nodes: u32) -> Self {
        self.max_plan_nodes = nodes;
        self
    }

    /// Check every setting against its range.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] naming the setting.
    pub fn build(self) -> Result<SelectorConfig> {
        let bad = |field, reason: String| Err(Error::InvalidConfig { field, reason });
        let a = self.forward_pseudo_count;
        if !(a.is_finite() && a >= 0.0) {
            return bad(
                "forward_pseudo_count",
                format!("{a} must be finite and ≥ 0"),
            );
        }
        let p0 = self.forward_base_rate;
        if !(p0 > 0.0 && p0 <= 1.0) {
            return bad("forward_base_rate", format!("{p0} must be in (0, 1]"));
        }
        let b = self.prior_pseudo_count;
        if !(b.is_finite() && b >= 0.0) {
            return bad("prior_pseudo_count", format!("{b} must be finite and ≥ 0"));
        }
        let f = self.log_floor;
        if !(f.is_finite() && f < 0.0) {
            return bad("log_floor", format!("{f} must be finite and < 0"));
        }
        match self.unseen {
            UnseenPolicy::Smoothed if a == 0.0 => {
                return bad(
                    "unseen",
                    "UnseenPolicy::Smoothed needs forward_pseudo_count > 0".into(),
                );
            }
            UnseenPolicy::LogProb(v) if !(v.is_finite() && v <= 0.0) => {
                return bad("unseen", format!("LogProb({v}) must be finite and ≤ 0"));
            }
            _ => {}
        }
        if self.max_plan_steps > 64 {
            return bad(
                "max_plan_steps",
                format!("{} must be ≤ 64", self.max_plan_steps),
            );
        }
        if self.max_plan_nodes == 0 {
            return bad("max_plan_nodes", "must be ≥ 1".into());
        }
        Ok(SelectorConfig {
            forward_pseudo_count: a,
            forward_base_rate: p0,
            prior_pseudo_count: b,
            prior_backoff: self.prior_backoff,
            unseen: self.unseen,
            log_floor: f,
            max_plan_steps: self.max_plan_steps,
            max_plan_nodes: self.max_plan_nodes,
        })
    }
}

impl From<SelectorConfig> for SelectorConfigBuilder {
    fn from(c: SelectorConfig) -> Self {
        Self {
            forward_pseudo_count: c.forward_pseudo_count,
            forward_base_rate: c.forward_base_rate,
            prior_pseudo_count: c.prior_pseudo_count,
            prior_backoff: c.prior_backoff,
            unseen: c.unseen,
            log_floor: c.log_floor,
            max_plan_steps: c.max_plan_steps,
            max_plan_nodes: c.max_plan_nodes,
        }
    }
}

impl TryFrom<SelectorConfigBuilder> for SelectorConfig {
    type Error = Error;

    fn try_from(b: SelectorConfigBuilder) -> Result<Self> {
        b.build()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_build() {
        assert_eq!(
            SelectorConfig::builder().build().unwrap(),
            SelectorConfig::default()
        );
    }

    #[test]
    fn every_range_is_checked() {
        let b = SelectorConfig::builder;
        let field = |r: Result<SelectorConfig>| match r {
            Err(Error::InvalidConfig { field, .. }) => field,
            other => panic!("expected InvalidConfig, got {other:?}"),
        };
        assert_eq!(
            field(b().forward_pseudo_count(-1.0).build()),
            "forward_pseudo_count"
        );
        assert_eq!(
            field(b().forward_pseudo_count(f64::NAN).build()),
            "forward_pseudo_count"
        );
        assert_eq!(
            field(b().forward_base_rate(0.0).build()),
            "forward_base_rate"
        );
        assert_eq!(
            field(b().forward_base_rate(1.5).build()),
            "forward_base_rate"
        );
        assert_eq!(
            field(b().prior_pseudo_count(f64::INFINITY).build()),
            "prior_pseudo_count"
        );
        assert_eq!(field(b().log_floor(0.0).build()), "log_floor");
        assert_eq!(field(b().log_floor(f64::NEG_INFINITY).build()), "log_floor");
        assert_eq!(field(b().forward_pseudo_count(0.0).build()), "unseen");
        assert_eq!(
            field(b().unseen(UnseenPolicy::LogProb(0.5)).build()),
            "unseen"
        );
        assert_eq!(field(b().max_plan_steps(65).build()), "max_plan_steps");
        assert_eq!(field(b().max_plan_nodes(0).build()), "max_plan_nodes");
        assert!(
            b().forward_pseudo_count(0.0)
                .unseen(UnseenPolicy::Skip)
                .build()
                .is_ok()
        );
    }

    #[test]
    fn serde_revalidates() {
        let c = SelectorConfig::default();
        let json = serde_json::to_string(&c).unwrap();
        assert_eq!(serde_json::from_str::<SelectorConfig>(&json).unwrap(), c);
        let bad = json.replace("\"log_floor\":-30.0", "\"log_floor\":1.0");
        assert_ne!(bad, json);
        assert!(serde_json::from_str::<SelectorConfig>(&bad).is_err());
    }
}
