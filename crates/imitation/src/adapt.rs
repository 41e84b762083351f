//! Adapting a replay plan to where the box is now (the paper's first extension, §V): once,
//! when an action is chosen — never inside the frame loop.
//!
//! For every HMM state `k` with mean pose `μ_k`, each hand's target is where the mean puts
//! it, moved by the hand's weight `w` ([`crate::offsets`]) times the displacement of its
//! learned box-frame offset `o` between the demonstrations' box `T_ref` and today's `T_now`:
//!
//! ```text
//! target = FK(μ_k) + w · (T_now · o − T_ref · o)
//! ```
//!
//! So a box-relative hand (w = 1) keeps exactly the relation to the box that the replayed
//! mean had to the demonstrations' box (which is what succeeded), a body-relative hand
//! (w = 0) keeps its place, and with the box where the demonstrations had it every target
//! is `FK(μ_k)` and the plan is returned unchanged, bit for bit (moves below a nanometre
//! count as none).
//!
//! Each state is solved by damped-least-squares IK ([`kinematics::solve`]) with both hands'
//! targets, the joint limits, a warm start from the previous adapted state (`μ_k` plus the
//! previous state's correction) and, in the targets' null space, two pulls: toward `μ_k`
//! (the waist dearer than the arms, [`crate::Body`]) and toward each hand's orientation at
//! `μ_k`, turned by `w` times the box's change of yaw — a palm that keeps facing the box
//! pushes and squeezes it as demonstrated (measured on the offsets grid: the sideways
//! pushes' adapted success went from 94–96 % to 98 % with it). A 4-DOF arm can rarely hold
//! both position and orientation; the position always wins. A state whose targets are not reached
//! within [`MAX_ERROR_M`] makes the adaptation unreachable: the caller replays the action
//! unadapted. The collision guard of the adapted poses and of the path between them is the
//! caller's (it lives with the robot model), as is the choice to fall back.

use hmm::ReplayPlan;
use kinematics::nalgebra::{Point3, UnitQuaternion};
use kinematics::{Target, solve};
use serde::{Deserialize, Serialize};
use vocabulary::{Joints, NUM_DOF};

use crate::error::{Error, Result};
use crate::offsets::{ActionOffsets, Body, BoxPose};

/// A target the IK misses by more than this makes the plan unreachable, metres.
pub const MAX_ERROR_M: f64 = 0.005;

/// Target moves below this are rounding (e.g. a reference pose that is a mean of equal
/// poses), and the state keeps its mean exactly, metres.
const NO_SHIFT_M: f64 = 1e-9;

/// How one state was adapted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StateFit {
    /// Both hands' targets, `[left, right]`, O_r, metres.
    pub targets: [[f64; 3]; 2],
    /// The larger of the two targets' moves from where the mean puts the hand, metres.
    pub shift_m: f64,
    /// The larger remaining distance of a hand from its target, metres.
    pub error_m: f64,
    /// IK iterations (0: the targets did not move and the mean was kept).
    pub iterations: usize,
}

/// An adapted plan and how it was made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Adapted {
    /// The adapted waypoints, with the original durations.
    pub plan: ReplayPlan,
    /// One fit per state.
    pub states: Vec<StateFit>,
    /// The box pose adapted to.
    pub now: BoxPose,
    /// The largest [`StateFit::error_m`].
    pub error_m: f64,
    /// The largest [`StateFit::shift_m`].
    pub shift_m: f64,
}

impl Adapted {
    /// Whether every state's targets were reached within [`MAX_ERROR_M`].
    #[must_use]
    pub fn reachable(&self) -> bool {
        self.error_m <= MAX_ERROR_M
    }
    /// Total IK iterations over the states.
    #[must_use]
    pub fn iterations(&self) -> usize {
        self.states.iter().map(|s| s.iterations).sum()
    }
}

/// Adapts `plan` (the action's replay plan, one waypoint per state of `offsets`) to the box
/// at `now`. See the module docs.
///
/// # Errors
/// [`Error::Inconsistent`] when the plan and the offsets disagree on the number of states or
/// a waypoint is not nine values; IK errors (non-finite values) as [`Error::Kinematics`].
pub fn adapt(
    body: &Body,
    offsets: &ActionOffsets,
    plan: &ReplayPlan,
    now: &BoxPose,
) -> Result<Adapted> {
    if plan.waypoints.len() != offsets.states.len() {
        return Err(Error::Inconsistent {
            what: format!(
                "action {}: the plan has {} states, the offsets {}",
                offsets.action,
                plan.waypoints.len(),
                offsets.states.len()
            ),
        });
    }
    let (t_now, t_ref) = (now.isometry(), offsets.reference.isometry());
    let mut out = Vec::with_capacity(plan.waypoints.len());
    let mut fits = Vec::with_capacity(plan.waypoints.len());
    // The previous state's correction q − μ, carried to the next state's warm start.
    let mut carry = [0.0; NUM_DOF];
    for (k, (w, state)) in plan.waypoints.iter().zip(&offsets.states).enumerate() {
        let mean: Joints = w.as_slice().try_into().map_err(|_| Error::Inconsistent {
            what: format!(
                "action {}: waypoint {k} has {} values, not {NUM_DOF}",
                offsets.action,
                w.len()
            ),
        })?;
        let at_mean = body.hands(&mean);
        let mut goals = [Point3::origin(); 2];
        let mut turns = [UnitQuaternion::identity(); 2];
        let mut shift_m = 0.0f64;
        for h in 0..2 {
            let stats = &state.hands[h];
            let o = Point3::from(stats.box_mean);
            let d = (t_now * o - t_ref * o) * stats.weight;
            goals[h] = at_mean[h] + d;
            // The hand keeps the mean's orientation, turned with the box as far as it
            // follows it.
            let yaw = (now.yaw - offsets.reference.yaw) * stats.weight;
            turns[h] = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw)
                * body.chains()[h].frame(&mean).rotation;
            shift_m = shift_m.max(d.norm());
        }
        let (q, fit) = if shift_m < NO_SHIFT_M {
            (mean, (0.0, 0))
        } else {
            let start: Joints = std::array::from_fn(|i| mean[i] + carry[i]);
            let targets = [0, 1].map(|h| {
                (
                    &body.chains()[h],
                    Target {
                        point: body.points()[h],
                        goal: goals[h],
                        orientation: Some(turns[h]),
                    },
                )
            });
            let s = solve(&targets, body.limits(), &start, &mean, body.ik())?;
            (s.q, (s.error_m, s.iterations))
        };
        carry = std::array::from_fn(|i| q[i] - mean[i]);
        out.push(q.to_vec());
        fits.push(StateFit {
            targets: goals.map(|g| [g.x, g.y, g.z]),
            shift_m,
            error_m: fit.0,
            iterations: fit.1,
        });
    }
    let error_m = fits.iter().map(|f| f.error_m).fold(0.0, f64::max);
    let shift_m = fits.iter().map(|f| f.shift_m).fold(0.0, f64::max);
    Ok(Adapted {
        plan: ReplayPlan {
            waypoints: out,
            durations_s: plan.durations_s.clone(),
        },
        states: fits,
        now: *now,
        error_m,
        shift_m,
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::offsets::{HandStats, StateOffsets};
    use kinematics::nalgebra::{Isometry3, Vector3};
    use kinematics::{Chain, Element};
    use vocabulary::{ActionId, Dof, JointLimits};

    /// Two planar three-link arms in the table plane (z up) on either side of the base:
    /// waist yaw shared, then shoulder and elbow about z. Box half extents as the lab's.
    pub(crate) fn planar_body() -> Body {
        let z = Vector3::z_axis();
        let arm = |side: f64, shoulder: Dof, elbow: Dof| {
            Chain::new(vec![
                Element::Revolute {
                    dof: Dof::WaistPitch,
                    axis: z,
                    sign: 1.0,
                },
                Element::Fixed(Isometry3::translation(0.0, side * 0.08, 0.0)),
                Element::Revolute {
                    dof: shoulder,
                    axis: z,
                    sign: 1.0,
                },
                Element::Fixed(Isometry3::translation(0.12, 0.0, 0.0)),
                Element::Revolute {
                    dof: elbow,
                    axis: z,
                    sign: 1.0,
                },
                Element::Fixed(Isometry3::translation(0.12, 0.0, 0.0)),
            ])
            .unwrap()
        };
        Body::new(
            [
                arm(1.0, Dof::LeftShoulderPitch, Dof::LeftElbow),
                arm(-1.0, Dof::RightShoulderPitch, Dof::RightElbow),
            ],
            [Point3::origin(); 2],
            JointLimits::new([-2.5; NUM_DOF], [2.5; NUM_DOF]).unwrap(),
            Vector3::new(0.2, 0.0, 0.0),
            Vector3::new(0.08, 0.065, 0.055),
        )
        .unwrap()
    }

    /// Hands hugging the box's sides: both at the box-frame offsets (0, ±0.07, 0) for the
    /// pose below.
    fn hug() -> Joints {
        let mut q = [0.0; NUM_DOF];
        q[Dof::LeftShoulderPitch.index()] = -0.6;
        q[Dof::LeftElbow.index()] = 0.9;
        q[Dof::RightShoulderPitch.index()] = 0.6;
        q[Dof::RightElbow.index()] = -0.9;
        q
    }

    fn offsets_at(body: &Body, q: &Joints, reference: BoxPose, weight: f64) -> ActionOffsets {
        let hands = body.hands(q);
        let t = reference.isometry();
        let stats = |h: usize| {
            let b = t.inverse_transform_point(&hands[h]);
            HandStats {
                box_mean: [b.x, b.y, b.z],
                box_spread_m: 0.0,
                body_mean: [hands[h].x, hands[h].y, hands[h].z],
                body_spread_m: 0.0,
                distance_m: 0.0,
                relevance: weight,
                weight,
            }
        };
        ActionOffsets {
            action: ActionId(0),
            demonstrations: 1,
            reference,
            states: vec![
                StateOffsets {
                    frames: 1,
                    hands: [stats(0), stats(1)],
                };
                2
            ],
        }
    }

    fn plan_of(q: &Joints) -> ReplayPlan {
        ReplayPlan {
            waypoints: vec![q.to_vec(), q.to_vec()],
            durations_s: vec![0.5, 0.5],
        }
    }

    const AT: BoxPose = BoxPose {
        x: 0.2,
        y: 0.0,
        z: 0.0,
        yaw: 0.0,
    };

    #[test]
    fn with_the_box_where_it_was_demonstrated_the_plan_is_unchanged_bit_for_bit() {
        let body = planar_body();
        let q = hug();
        let off = offsets_at(&body, &q, AT, 1.0);
        let plan = plan_of(&q);
        let a = adapt(&body, &off, &plan, &AT).unwrap();
        assert_eq!(a.plan, plan);
        assert_eq!((a.error_m, a.shift_m, a.iterations()), (0.0, 0.0, 0));
    }

    /// The box 3 cm to the left and turned 10°: box-relative hands land on the moved and
    /// turned offsets; body-relative hands stay; an out-of-reach box is reported unreachable.
    #[test]
    fn box_relative_hands_follow_the_box_and_body_relative_ones_stay() {
        let body = planar_body();
        let q = hug();
        let moved = BoxPose {
            y: 0.03,
            yaw: 10f64.to_radians(),
            ..AT
        };
        let off = offsets_at(&body, &q, AT, 1.0);
        let a = adapt(&body, &off, &plan_of(&q), &moved).unwrap();
        assert!(a.reachable(), "{a:?}");
        for (k, w) in a.plan.waypoints.iter().enumerate() {
            let got: Joints = w.as_slice().try_into().unwrap();
            let hands = body.hands(&got);
            for (h, (hand, stats)) in hands.iter().zip(&off.states[k].hands).enumerate() {
                let want = moved.isometry() * Point3::from(stats.box_mean);
                assert!((hand - want).norm() < 1e-4, "state {k} hand {h}");
            }
        }
        assert!(a.shift_m > 0.03);

        let still = offsets_at(&body, &q, AT, 0.0);
        let a = adapt(&body, &still, &plan_of(&q), &moved).unwrap();
        assert_eq!(a.plan, plan_of(&q), "weight 0: body-relative");

        let away = BoxPose { x: 0.6, ..AT };
        let a = adapt(&body, &off, &plan_of(&q), &away).unwrap();
        assert!(!a.reachable() && a.error_m > MAX_ERROR_M, "{}", a.error_m);
    }

    #[test]
    fn a_plan_that_does_not_match_the_offsets_is_refused() {
        let body = planar_body();
        let q = hug();
        let off = offsets_at(&body, &q, AT, 1.0);
        let mut plan = plan_of(&q);
        plan.waypoints.pop();
        plan.durations_s.pop();
        let e = adapt(&body, &off, &plan, &AT).unwrap_err().to_string();
        assert!(e.contains("1 states") && e.contains("offsets 2"), "{e}");
    }
}
