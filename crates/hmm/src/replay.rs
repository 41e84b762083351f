//! What playback needs from a trained model (paper §II-B).

use serde::{Deserialize, Serialize};

use crate::{Hmm, HmmError, Result};

/// Waypoints and timing for replaying an action: the state means in left-to-right order, and
/// how long to spend in each state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayPlan {
    /// State means μ_0 … μ_{N−1}, each of dimension D.
    pub waypoints: Vec<Vec<f64>>,
    /// Expected time in each state, in seconds.
    pub durations_s: Vec<f64>,
}

impl ReplayPlan {
    /// Total expected duration in seconds.
    pub fn total_s(&self) -> f64 {
        self.durations_s.iter().sum()
    }
}

impl Hmm {
    /// The replay plan at `frame_rate_hz`. A state's expected stay is 1 / (1 − a_ii) frames
    /// (the mean of the geometric dwell time its self-transition implies). The absorbing last
    /// state has no exit, so its stay is the mean number of frames the training sequences
    /// spent in it (Σ_t γ_t(N−1) / #sequences). Every stay is at least one frame.
    pub fn replay_plan(&self, frame_rate_hz: f64) -> Result<ReplayPlan> {
        if !(frame_rate_hz.is_finite() && frame_rate_hz > 0.0) {
            return Err(HmmError::InvalidParameter {
                name: "frame_rate_hz",
                reason: format!("{frame_rate_hz} is not a positive frame rate"),
            });
        }
        let n = self.n_states();
        let durations_s = (0..n)
            .map(|i| {
                let stay = self.transition(i, i);
                let frames = if i + 1 < n && stay < 1.0 {
                    1.0 / (1.0 - stay)
                } else {
                    self.occupancy()[i]
                };
                frames.max(1.0) / frame_rate_hz
            })
            .collect();
        Ok(ReplayPlan {
            waypoints: self.states().iter().map(|g| g.mean().to_vec()).collect(),
            durations_s,
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::{Hmm, HmmConfig};

    #[test]
    fn dwell_times_follow_the_self_transitions() {
        let cfg = HmmConfig::builder().n_states(3).build().unwrap();
        let trans = vec![
            vec![0.75, 0.25, 0.0],
            vec![0.0, 0.5, 0.5],
            vec![0.0, 0.0, 1.0],
        ];
        let means = vec![vec![0.0], vec![1.0], vec![2.0]];
        let covs = vec![vec![1.0]; 3];
        let mut h = Hmm::from_parameters(cfg, &trans, &means, &covs).unwrap();
        h.occupancy = vec![4.0, 2.0, 6.0];
        let plan = h.replay_plan(120.0).unwrap();
        assert_eq!(plan.waypoints, means);
        assert!((plan.durations_s[0] - 4.0 / 120.0).abs() < 1e-15);
        assert!((plan.durations_s[1] - 2.0 / 120.0).abs() < 1e-15);
        assert!((plan.durations_s[2] - 6.0 / 120.0).abs() < 1e-15);
        assert!(h.replay_plan(0.0).is_err());
        assert!(h.replay_plan(f64::NAN).is_err());
    }
}
