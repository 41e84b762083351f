//! Choosing between an adapted plan and the demonstrated one, and measuring the hands at
//! the contact states (issue 14) — the part of adaptation that needs the robot model (the
//! collision guard, the simulated bodies), shared by the learner node and the experiments.
//!
//! The rule: the adapted plan is played when it reaches every target within
//! [`imitation::MAX_ERROR_M`] and every pose the player will command — each adapted state and
//! the interpolated path between them, clamped as playback clamps — passes the collision
//! guard; otherwise the demonstrated plan is, and the fallback is counted with its reason.
//! So an adapted plan never sends a colliding command.

use anyhow::{Context, Result};
use imitation::hmm::ReplayPlan;
use imitation::kinematics::nalgebra::{Isometry3, Point3};
use imitation::{ActionOffsets, Adapted, Body};
use serde::{Deserialize, Serialize};
use sim::{ActionPlayer, CollisionGuard, LinkId, PlaybackConfig};
use vocabulary::Joints;

/// Which plan an attempt played.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Played {
    /// The plan adapted to the box.
    Adapted,
    /// The demonstrated plan: the box was where the demonstrations had it (the adapted plan
    /// is the same), or the action has no hand offsets.
    Unchanged,
    /// The demonstrated plan, because the adapted one missed a target by more than 5 mm.
    FallbackUnreachable,
    /// The demonstrated plan, because an adapted pose or the path between two would collide.
    FallbackCollision,
}

impl Played {
    /// Whether the adapted plan was refused.
    #[must_use]
    pub fn is_fallback(self) -> bool {
        matches!(
            self,
            Played::FallbackUnreachable | Played::FallbackCollision
        )
    }
}

/// One attempt's adaptation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AttemptAdaptation {
    /// Which plan was played.
    pub played: Played,
    /// The largest hand-target move the box's place asked for, mm.
    pub shift_mm: f64,
    /// The largest IK miss of the adapted plan, mm.
    pub ik_error_mm: f64,
    /// IK iterations over the plan's states.
    pub ik_iterations: usize,
    /// The state of the largest IK miss, and the larger of its two hands' weights (1: a
    /// contact state; below 1: approach or retreat; `None` without an adapted plan).
    #[serde(default)]
    pub ik_worst_state: Option<(usize, f64)>,
    /// Hands at the contact states (weight 1): the largest, over states and hands, of the
    /// closest the measured hand came to its box-relative target (today's box applied to the
    /// learned offset) while the plan was in and leaving that state, mm (`None`: the action
    /// has no contact state, or the adapted plan was not played).
    pub contact_error_mm: Option<f64>,
}

/// Adaptation over a run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct AdaptationTotals {
    /// Attempts that played the adapted plan.
    pub adapted: u32,
    /// Attempts whose plan needed no change or had no offsets.
    pub unchanged: u32,
    /// Adapted plans refused for a missed target.
    pub fallback_unreachable: u32,
    /// Adapted plans refused for a predicted collision.
    pub fallback_collision: u32,
}

impl AdaptationTotals {
    /// Counts one attempt.
    pub fn count(&mut self, played: Played) {
        match played {
            Played::Adapted => self.adapted += 1,
            Played::Unchanged => self.unchanged += 1,
            Played::FallbackUnreachable => self.fallback_unreachable += 1,
            Played::FallbackCollision => self.fallback_collision += 1,
        }
    }
}

/// A contact state watched during playback: the frames it spans (from reaching its waypoint
/// to reaching the next, or the end of the settle time) and each hand's target (O_r).
#[derive(Debug, Clone)]
struct ContactWatch {
    from: usize,
    to: usize,
    targets: [Option<Point3<f64>>; 2],
    closest: [f64; 2],
}

/// The contact states of a plan being played, measured against box-relative targets.
#[derive(Debug, Clone, Default)]
pub struct ContactMeter {
    contacts: Vec<ContactWatch>,
}

/// The adaptation of an attempt in flight: its report, and the contact states to measure.
#[derive(Debug, Clone)]
pub struct Adapting {
    report: AttemptAdaptation,
    meter: ContactMeter,
}

/// What [`choose`] decided.
#[derive(Debug)]
pub struct Choice {
    /// The player of the chosen plan, or why the plan cannot be played at all (the robot
    /// then does not move).
    pub player: std::result::Result<ActionPlayer, sim::Error>,
    /// The adaptation's record (`None` when adaptation is off).
    pub adapting: Option<Adapting>,
}

/// A player for `plan` from `start`, with the default playback settings.
///
/// # Errors
/// A waypoint that is not nine values (the outer error); the player's own refusal (inner).
pub fn player_for(
    plan: &ReplayPlan,
    start: &Joints,
    frame_dt: f64,
) -> Result<std::result::Result<ActionPlayer, sim::Error>> {
    let mut waypoints = Vec::with_capacity(plan.waypoints.len());
    for (k, w) in plan.waypoints.iter().enumerate() {
        let q: Joints = w
            .as_slice()
            .try_into()
            .with_context(|| format!("waypoint {k} has {} values, not 9", w.len()))?;
        waypoints.push(q);
    }
    Ok(ActionPlayer::new(
        start,
        &waypoints,
        &plan.durations_s,
        frame_dt,
        &PlaybackConfig::default(),
    ))
}

/// Whether every pose `player` will command before its settle time passes the guard.
fn path_is_free(player: &ActionPlayer, guard: &CollisionGuard) -> Result<bool> {
    let limits = guard.model().limits();
    for f in 0..player.motion_frames() {
        let (q, _) = limits.clamp(&player.target_at(f))?;
        if !guard.is_free(&q) {
            return Ok(false);
        }
    }
    Ok(true)
}

/// Chooses the plan to play from `start` (see the module docs). With `adapt` off the
/// demonstrated plan is played and no record is kept; on, `adapted` is the learner's offer
/// (`None`: no offsets) and `offsets` the action's offsets (for the contact states).
///
/// # Errors
/// A waypoint that is not nine values; guard errors (none for finite poses).
pub fn choose(
    adapt: bool,
    blind: &ReplayPlan,
    adapted: Option<&Adapted>,
    offsets: Option<&ActionOffsets>,
    start: &Joints,
    frame_dt: f64,
    guard: &CollisionGuard,
) -> Result<Choice> {
    if !adapt {
        return Ok(Choice {
            player: player_for(blind, start, frame_dt)?,
            adapting: None,
        });
    }
    let mut report = AttemptAdaptation {
        played: Played::Unchanged,
        shift_mm: adapted.map_or(0.0, |a| a.shift_m * 1e3),
        ik_error_mm: adapted.map_or(0.0, |a| a.error_m * 1e3),
        ik_iterations: adapted.map_or(0, Adapted::iterations),
        ik_worst_state: adapted.and_then(|a| {
            let k = (0..a.states.len())
                .max_by(|&i, &j| a.states[i].error_m.total_cmp(&a.states[j].error_m))?;
            let w = offsets
                .and_then(|o| o.states.get(k))
                .map_or(0.0, |s| s.hands[0].weight.max(s.hands[1].weight));
            Some((k, w))
        }),
        contact_error_mm: None,
    };
    let mut meter = ContactMeter::default();
    let mut chosen = None;
    if let Some(a) = adapted {
        if !a.reachable() {
            report.played = Played::FallbackUnreachable;
        } else if a.plan != *blind
            && let Ok(p) = player_for(&a.plan, start, frame_dt)?
        {
            if path_is_free(&p, guard)? {
                report.played = Played::Adapted;
                if let Some(o) = offsets {
                    meter = ContactMeter::new(&p, a, o);
                }
                chosen = Some(p);
            } else {
                report.played = Played::FallbackCollision;
            }
        }
    }
    let player = match chosen {
        Some(p) => Ok(p),
        None => player_for(blind, start, frame_dt)?,
    };
    Ok(Choice {
        player,
        adapting: Some(Adapting { report, meter }),
    })
}

impl ContactMeter {
    /// Watches the contact states (a hand of weight 1) of `player`'s plan, each over the
    /// frames from reaching its waypoint to reaching the next (or the end of the settle
    /// time), against the targets of `a` — the plan adapted to today's box, whether or not
    /// `player` plays it (a blind replay is measured against where the box needed the hands).
    #[must_use]
    pub fn new(player: &ActionPlayer, a: &Adapted, offsets: &ActionOffsets) -> Self {
        let n = a.states.len().min(offsets.states.len());
        let contacts = (0..n)
            .filter_map(|k| {
                let targets: [_; 2] = std::array::from_fn(|h| {
                    (offsets.states[k].hands[h].weight >= 1.0)
                        .then(|| a.states[k].targets[h].into())
                });
                targets.iter().any(Option::is_some).then(|| ContactWatch {
                    from: player.waypoint_frame(k),
                    to: if k + 1 < n {
                        player.waypoint_frame(k + 1)
                    } else {
                        player.total_frames().saturating_sub(1)
                    },
                    targets,
                    closest: [f64::INFINITY; 2],
                })
            })
            .collect();
        Self { contacts }
    }

    /// Measures the hands (O_r) at playback frame `frame`.
    pub fn measure(&mut self, frame: usize, hands: &[Option<Point3<f64>>; 2]) {
        for c in &mut self.contacts {
            if frame < c.from || frame > c.to {
                continue;
            }
            for ((target, hand), closest) in c.targets.iter().zip(hands).zip(&mut c.closest) {
                if let (Some(target), Some(hand)) = (target, hand) {
                    *closest = closest.min((hand - target).norm());
                }
            }
        }
    }

    /// The largest, over contact states and hands, of the closest the hand came to its
    /// target, mm (`None`: no contact state, or nothing measured).
    #[must_use]
    pub fn worst_mm(&self) -> Option<f64> {
        self.contacts
            .iter()
            .flat_map(|c| {
                c.targets
                    .iter()
                    .zip(c.closest)
                    .filter(|(t, d)| t.is_some() && d.is_finite())
                    .map(|(_, d)| d)
            })
            .fold(None, |m: Option<f64>, d| Some(m.map_or(d, |m| m.max(d))))
            .map(|d| d * 1e3)
    }
}

/// Both hand points (O_r) from the simulated bodies' poses (O_v): the forearms carry the
/// hands ([`crate::body`]).
pub fn hands_from_poses(
    body: &Body,
    base_inverse: &Isometry3<f64>,
    poses: impl IntoIterator<Item = (LinkId, Isometry3<f64>)>,
) -> [Option<Point3<f64>>; 2] {
    let mut out = [None; 2];
    for (link, pose) in poses {
        let h = match link {
            LinkId::LForearm => 0,
            LinkId::RForearm => 1,
            _ => continue,
        };
        out[h] = Some(base_inverse * pose * body.points()[h]);
    }
    out
}

impl Adapting {
    /// The record so far.
    #[must_use]
    pub fn report(&self) -> &AttemptAdaptation {
        &self.report
    }

    /// Measures the hands (O_r) at playback frame `frame` against the contact states' targets.
    pub fn measure(&mut self, frame: usize, hands: &[Option<Point3<f64>>; 2]) {
        self.meter.measure(frame, hands);
    }

    /// The attempt's record, with the contact error measured.
    #[must_use]
    pub fn finish(self) -> AttemptAdaptation {
        let mut r = self.report;
        r.contact_error_mm = self.meter.worst_mm();
        r
    }
}
