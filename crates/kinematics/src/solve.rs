//! Damped-least-squares inverse kinematics for one or two hand points.

use nalgebra::{Point3, SMatrix, SVector, UnitQuaternion};
use vocabulary::{DofMask, JointLimits, Joints, NUM_DOF, ensure_finite};

use crate::chain::Chain;
use crate::error::{Error, Result};

/// Distance to the targets below which the damping fades, metres.
const FADE_M: f64 = 0.01;
/// The damping's floor, m² (keeps `J Jᵀ + λ² I` positive definite at singular poses).
const MIN_DAMPING2: f64 = 1e-10;

/// The pose has settled when no DOF moved more than this in an iteration, rad (0.006°).
const SETTLED_RAD: f64 = 1e-4;

/// One position goal: point `point` of the chain's end frame should be at `goal` (base
/// frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// The point, in the chain's end frame.
    pub point: Point3<f64>,
    /// Where it should be, base frame.
    pub goal: Point3<f64>,
    /// How the end frame should be turned, base frame, if it matters: a secondary goal,
    /// pursued in the null space of the positions (it never costs position accuracy), with
    /// [`IkConfig::orientation_gain`]. A 4-DOF arm can rarely hold both.
    pub orientation: Option<UnitQuaternion<f64>>,
}

impl Target {
    /// A position goal alone.
    #[must_use]
    pub fn at(point: Point3<f64>, goal: Point3<f64>) -> Self {
        Self {
            point,
            goal,
            orientation: None,
        }
    }
}

/// Settings of [`solve`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkConfig {
    /// Damping λ of the least-squares step, metres: the step is `Jᵀ (J Jᵀ + λ² I)⁻¹ e`, which
    /// stays bounded near singular poses at the price of slower convergence there. It fades
    /// as the targets come within 1 cm.
    pub damping: f64,
    /// Gain of the pull toward the reference posture, in the null space of the targets
    /// (0: none; 1: the whole remaining difference each iteration).
    pub posture_gain: f64,
    /// Gain of the pull toward the targets' orientations (rad of joint motion per rad of
    /// orientation error, along the angular Jacobian's transpose), in the same null space;
    /// against the posture pull, it decides how much posture the orientation is worth.
    pub orientation_gain: f64,
    /// The DOF the solver may move (the others keep their start value).
    pub free: DofMask,
    /// How readily each free DOF moves, in (0, 1]: the step is the least-norm one in the
    /// metric Σ (Δq_i / m_i)², so a DOF of mobility 0.3 is about 11× dearer to move than
    /// one of mobility 1 (e.g. a waist shared by both hands, kept for what the arms cannot
    /// reach), and the posture pull settles the pose where Σ ((q − reference)_i / m_i)² is
    /// least among the poses that reach the targets.
    pub mobility: [f64; NUM_DOF],
    /// Largest change of one DOF in one iteration, rad.
    pub max_step: f64,
    /// Stop once every target is within this distance, metres, and the pose has settled.
    pub tolerance_m: f64,
    /// Stop after this many iterations.
    pub max_iterations: usize,
}

impl Default for IkConfig {
    fn default() -> Self {
        Self {
            damping: 0.005,
            posture_gain: 0.5,
            orientation_gain: 1.0,
            free: DofMask::ALL,
            mobility: [1.0; NUM_DOF],
            max_step: 0.3,
            tolerance_m: 1e-4,
            max_iterations: 100,
        }
    }
}

/// What [`solve`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solution {
    /// The pose, within the joint limits.
    pub q: Joints,
    /// The largest remaining distance of a target point from its goal, metres.
    pub error_m: f64,
    /// Iterations run.
    pub iterations: usize,
    /// Whether every target is within the tolerance.
    pub converged: bool,
}

/// The pose nearest to `start` (warm start) that puts every target's point on its goal,
/// within `limits`, moving only `config.free`, and among such poses drifting toward
/// `reference` (the demonstrated posture) in the targets' null space.
///
/// Each iteration takes the damped-least-squares step on the stacked exact Jacobian, adds the
/// posture pull projected into its null space, caps the step at `max_step` and projects the
/// pose onto the joint limits. Deterministic, and allocation-free (fixed-size matrices).
///
/// # Errors
/// [`Error::NonFinite`] for a non-finite start, reference or goal; [`Error::TooManyTargets`]
/// for more than two targets; [`Error::Config`] for a damping, gain, step or tolerance out of
/// range.
pub fn solve(
    targets: &[(&Chain, Target)],
    limits: &JointLimits,
    start: &Joints,
    reference: &Joints,
    config: &IkConfig,
) -> Result<Solution> {
    check(targets, start, reference, config)?;
    let free: SVector<f64, NUM_DOF> = SVector::from_fn(|i, _| {
        if config.free.contains(vocabulary::Dof::ALL[i]) {
            config.mobility[i]
        } else {
            0.0
        }
    });
    let (mut q, _) = limits.clamp(start).map_err(|_| Error::NonFinite {
        what: "the start pose",
    })?;
    let lambda2 = config.damping * config.damping;
    let mut iterations = 0;
    while iterations < config.max_iterations {
        // The DOF that may move this iteration: free, and not pressed against a limit by
        // the step (an active set: a DOF the step would push through its limit is taken out
        // and the step recomputed, so the others make up for it).
        let mut active = free;
        let mut error_m = 0.0f64;
        let mut step = SVector::<f64, NUM_DOF>::zeros();
        for _ in 0..=NUM_DOF {
            let (s, err) = dls_step(targets, &q, reference, &active, lambda2, config);
            error_m = err;
            step = s;
            let mut changed = false;
            for i in 0..NUM_DOF {
                let at_lower = q[i] <= limits.lower()[i] && step[i] < 0.0;
                let at_upper = q[i] >= limits.upper()[i] && step[i] > 0.0;
                if active[i] > 0.0 && (at_lower || at_upper) {
                    active[i] = 0.0;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        let largest = step.amax();
        if largest > config.max_step {
            step *= config.max_step / largest;
        }
        let before = q;
        for i in 0..NUM_DOF {
            q[i] += step[i];
        }
        q = limits
            .clamp(&q)
            .map_err(|_| Error::NonFinite { what: "an IK step" })?
            .0;
        iterations += 1;
        let moved = (0..NUM_DOF).fold(0.0f64, |m, i| m.max((q[i] - before[i]).abs()));
        if error_m <= config.tolerance_m && moved < SETTLED_RAD {
            break;
        }
    }
    // The error of the returned pose.
    let error_m = targets
        .iter()
        .map(|(chain, t)| (t.goal - chain.point(&q, &t.point)).norm())
        .fold(0.0, f64::max);
    Ok(Solution {
        q,
        error_m,
        iterations,
        converged: error_m <= config.tolerance_m,
    })
}

/// One damped-least-squares step for the DOF in `active` (their mobility; 0 = may not
/// move), with the posture pull in the targets' null space, and the largest target error
/// before it. With M = diag(active) and the scaled Jacobian J M, the step is M y for the
/// damped least-norm y of the scaled problem (for a 0/1 mobility, the plain DLS step).
fn dls_step(
    targets: &[(&Chain, Target)],
    q: &Joints,
    reference: &Joints,
    active: &SVector<f64, NUM_DOF>,
    lambda2: f64,
    config: &IkConfig,
) -> (SVector<f64, NUM_DOF>, f64) {
    // Stacked residual and Jacobian (rows of a missing second target stay zero).
    let mut e = SVector::<f64, 6>::zeros();
    let mut jac = SMatrix::<f64, 6, NUM_DOF>::zeros();
    let mut error_m = 0.0f64;
    for (k, (chain, t)) in targets.iter().enumerate() {
        let (p, j) = chain.point_jacobian(q, &t.point);
        let r = t.goal - p;
        error_m = error_m.max(r.norm());
        for row in 0..3 {
            e[3 * k + row] = r[row];
            for c in 0..NUM_DOF {
                jac[(3 * k + row, c)] = j[(row, c)] * active[c];
            }
        }
    }
    // The damping fades as the targets near (full at 1 cm and beyond): far away it keeps
    // steps bounded; close in it would leave the posture pull leaking into the task (the
    // damped projector is not exact) and the error stuck above the tolerance.
    let fade = (error_m / FADE_M).min(1.0);
    let a = jac * jac.transpose()
        + SMatrix::<f64, 6, 6>::identity() * (lambda2 * fade * fade + MIN_DAMPING2);
    let Some(chol) = a.cholesky() else {
        return (SVector::zeros(), error_m);
    };
    let task = jac.transpose() * chol.solve(&e);
    let mut pull = SVector::<f64, NUM_DOF>::zeros();
    // The pull in the scaled coordinates y = M⁻¹ Δq: the gradient step of
    // Σ ((q − reference)_i / m_i)², so that the pose settles where that weighted distance
    // is least among those that reach the targets.
    for i in 0..NUM_DOF {
        if active[i] > 0.0 {
            pull[i] = config.posture_gain * (reference[i] - q[i]) / active[i];
        }
    }
    // The orientations' pull: the gradient of Σ |rotation error|² / 2 in the scaled
    // coordinates, (J_ω M)ᵀ ω.
    for (chain, t) in targets {
        if let Some(goal) = t.orientation {
            let (now, jw) = chain.rotation_jacobian(q);
            let w = (goal * now.inverse()).scaled_axis();
            for i in 0..NUM_DOF {
                let col = jw[(0, i)] * w[0] + jw[(1, i)] * w[1] + jw[(2, i)] * w[2];
                pull[i] += config.orientation_gain * col * active[i];
            }
        }
    }
    // Null-space projection of the pull: (I − Jᵀ (J Jᵀ + λ²I)⁻¹ J) pull.
    let null = pull - jac.transpose() * chol.solve(&(jac * pull));
    ((task + null).component_mul(active), error_m)
}

fn check(
    targets: &[(&Chain, Target)],
    start: &Joints,
    reference: &Joints,
    c: &IkConfig,
) -> Result<()> {
    if targets.len() > 2 {
        return Err(Error::TooManyTargets(targets.len()));
    }
    ensure_finite(start).map_err(|_| Error::NonFinite {
        what: "the start pose",
    })?;
    ensure_finite(reference).map_err(|_| Error::NonFinite {
        what: "the reference posture",
    })?;
    let finite = |p: &Point3<f64>| p.iter().all(|v| v.is_finite());
    let finite_turn =
        |r: &Option<UnitQuaternion<f64>>| r.is_none_or(|r| r.coords.iter().all(|v| v.is_finite()));
    if !targets
        .iter()
        .all(|(_, t)| finite(&t.point) && finite(&t.goal) && finite_turn(&t.orientation))
    {
        return Err(Error::NonFinite { what: "a target" });
    }
    let config = |ok: bool, field, reason| {
        if ok {
            Ok(())
        } else {
            Err(Error::Config { field, reason })
        }
    };
    config(
        c.damping.is_finite() && c.damping > 0.0,
        "damping",
        "must be positive",
    )?;
    config(
        (0.0..=1.0).contains(&c.posture_gain),
        "posture_gain",
        "must be in [0, 1]",
    )?;
    config(
        (0.0..=10.0).contains(&c.orientation_gain),
        "orientation_gain",
        "must be in [0, 10]",
    )?;
    config(
        c.mobility
            .iter()
            .all(|m| m.is_finite() && *m > 0.0 && *m <= 1.0),
        "mobility",
        "every DOF's must be in (0, 1]",
    )?;
    config(
        c.max_step.is_finite() && c.max_step > 0.0,
        "max_step",
        "must be positive",
    )?;
    config(
        c.tolerance_m.is_finite() && c.tolerance_m > 0.0,
        "tolerance_m",
        "must be positive",
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chain::Element;
    use nalgebra::{Isometry3, Unit, Vector3};
    use vocabulary::Dof;

    /// Two 4-DOF arms on a shared waist, roughly the HOAP-2's proportions (metres).
    fn arms() -> (Chain, Chain) {
        let arm = |side: f64, d: [Dof; 4]| {
            Chain::new(vec![
                Element::Revolute {
                    dof: Dof::WaistPitch,
                    axis: Vector3::y_axis(),
                    sign: 1.0,
                },
                Element::Fixed(Isometry3::translation(0.0, side * 0.09, 0.15)),
                Element::Revolute {
                    dof: d[0],
                    axis: Vector3::y_axis(),
                    sign: 1.0,
                },
                Element::Revolute {
                    dof: d[1],
                    axis: Unit::new_unchecked(Vector3::new(side, 0.0, 0.0)),
                    sign: 1.0,
                },
                Element::Revolute {
                    dof: d[2],
                    axis: Vector3::z_axis(),
                    sign: 1.0,
                },
                Element::Fixed(Isometry3::translation(0.0, 0.0, -0.1)),
                Element::Revolute {
                    dof: d[3],
                    axis: Vector3::y_axis(),
                    sign: 1.0,
                },
                Element::Fixed(Isometry3::translation(0.0, 0.0, -0.12)),
            ])
            .unwrap()
        };
        (arm(1.0, Dof::LEFT_ARM), arm(-1.0, Dof::RIGHT_ARM))
    }

    fn limits() -> JointLimits {
        JointLimits::new([-2.5; NUM_DOF], [2.5; NUM_DOF]).unwrap()
    }

    #[test]
    fn a_reachable_pair_of_targets_is_reached_and_the_pose_stays_in_its_limits() {
        let (l, r) = arms();
        let mut q_true = [0.0; NUM_DOF];
        q_true[0] = 0.2;
        q_true[1] = -0.8;
        q_true[4] = -0.9;
        q_true[5] = -0.7;
        q_true[8] = -1.0;
        let hand = Point3::origin();
        let targets = [
            (
                &l,
                Target {
                    point: hand,
                    goal: l.point(&q_true, &hand),
                    orientation: None,
                },
            ),
            (
                &r,
                Target {
                    point: hand,
                    goal: r.point(&q_true, &hand),
                    orientation: None,
                },
            ),
        ];
        let rest = [0.0; NUM_DOF];
        let s = solve(&targets, &limits(), &rest, &rest, &IkConfig::default()).unwrap();
        assert!(s.converged && s.error_m < 1e-4, "{s:?}");
        assert!(limits().contains(&s.q));
    }

    #[test]
    fn a_pose_that_is_already_on_target_is_left_where_the_reference_is() {
        let (l, _) = arms();
        let mut q = [0.0; NUM_DOF];
        q[1] = -0.5;
        q[4] = -0.6;
        let hand = Point3::origin();
        let t = [(
            &l,
            Target {
                point: hand,
                goal: l.point(&q, &hand),
                orientation: None,
            },
        )];
        let s = solve(&t, &limits(), &q, &q, &IkConfig::default()).unwrap();
        assert_eq!(s.iterations, 1);
        for (i, (a, b)) in s.q.iter().zip(&q).enumerate() {
            assert!((a - b).abs() < 1e-6, "dof {i}: {a} vs {b}");
        }
    }

    #[test]
    fn the_limits_hold_and_an_unreachable_target_reports_its_distance() {
        let (l, _) = arms();
        let hand = Point3::origin();
        // 1 m away: out of reach of a 0.22 m arm.
        let far = [(
            &l,
            Target {
                point: hand,
                goal: Point3::new(1.0, 0.1, 0.0),
                orientation: None,
            },
        )];
        let rest = [0.0; NUM_DOF];
        let tight = JointLimits::new([-0.5; NUM_DOF], [0.5; NUM_DOF]).unwrap();
        let s = solve(&far, &tight, &rest, &rest, &IkConfig::default()).unwrap();
        assert!(!s.converged && s.error_m > 0.5, "{s:?}");
        assert!(tight.contains(&s.q));
    }

    #[test]
    fn a_dof_held_at_its_limit_is_made_up_for_by_the_others() {
        // Planar three-link arm about z (0.1 m links), the first joint limited to ±0.1 rad.
        // The goal (0.05, 0.2) is 0.206 m from the second joint when the first is at 0: out of
        // the last two links' reach, so the first must go up to near its limit (and stop
        // there) while the second and third bend.
        let z = Vector3::z_axis();
        let link = Element::Fixed(Isometry3::translation(0.1, 0.0, 0.0));
        let c = Chain::new(vec![
            Element::Revolute {
                dof: Dof::LeftShoulderPitch,
                axis: z,
                sign: 1.0,
            },
            link,
            Element::Revolute {
                dof: Dof::LeftShoulderRoll,
                axis: z,
                sign: 1.0,
            },
            link,
            Element::Revolute {
                dof: Dof::LeftElbow,
                axis: z,
                sign: 1.0,
            },
            link,
        ])
        .unwrap();
        let mut lo = [-2.5; NUM_DOF];
        let mut hi = [2.5; NUM_DOF];
        lo[1] = -0.1;
        hi[1] = 0.1;
        let limits = JointLimits::new(lo, hi).unwrap();
        let goal = Point3::new(0.05, 0.2, 0.0);
        let rest = [0.0; NUM_DOF];
        let t = [(
            &c,
            Target {
                point: Point3::origin(),
                goal,
                orientation: None,
            },
        )];
        let s = solve(&t, &limits, &rest, &rest, &IkConfig::default()).unwrap();
        assert!(s.converged, "{s:?}");
        assert!(s.q[1] > 0.05 && s.q[1] <= 0.1, "{s:?}");
        // Without the active set the step keeps pushing the limited joint and the others
        // never get its share: the same goal from the limit itself converges too.
        let mut at_limit = rest;
        at_limit[1] = 0.1;
        let s = solve(&t, &limits, &at_limit, &rest, &IkConfig::default()).unwrap();
        assert!(s.converged, "{s:?}");
    }

    /// A planar three-link arm has exactly the DOF for a point and a heading: with an
    /// orientation goal (and no posture pull to trade it against) it reaches both, the point
    /// to the tolerance; without, the point alone, at another heading. A dear DOF (mobility 0.2) moves less than a cheap one for
    /// the same reach.
    #[test]
    fn orientations_and_mobilities_are_secondary_to_the_point() {
        let z = Vector3::z_axis();
        let link = |dof| {
            [
                Element::Revolute {
                    dof,
                    axis: z,
                    sign: 1.0,
                },
                Element::Fixed(Isometry3::translation(0.1, 0.0, 0.0)),
            ]
        };
        let chain = Chain::new(
            [Dof::WaistPitch, Dof::LeftShoulderPitch, Dof::LeftElbow]
                .into_iter()
                .flat_map(link)
                .collect(),
        )
        .unwrap();
        let heading = nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, 0.9);
        let goal = Point3::new(0.15, 0.1, 0.0);
        let q0 = [0.0; NUM_DOF];
        let lim = JointLimits::new([-3.0; NUM_DOF], [3.0; NUM_DOF]).unwrap();
        let turned = Target {
            orientation: Some(heading),
            ..Target::at(Point3::origin(), goal)
        };
        let c = IkConfig {
            max_iterations: 400,
            ..IkConfig::default()
        };
        // Against no posture pull, the heading is met; against one, it is traded off.
        let free = IkConfig {
            posture_gain: 0.0,
            ..c
        };
        let s = solve(&[(&chain, turned)], &lim, &q0, &q0, &free).unwrap();
        assert!(s.error_m < 1e-4, "{s:?}");
        let angle = chain.frame(&s.q).rotation.angle_to(&heading);
        assert!(angle < 1e-3, "heading off by {angle} rad");
        let plain = solve(
            &[(&chain, Target::at(Point3::origin(), goal))],
            &lim,
            &q0,
            &q0,
            &c,
        )
        .unwrap();
        assert!(plain.error_m < 1e-4);
        assert!(chain.frame(&plain.q).rotation.angle_to(&heading) > 0.05);

        let mut dear = c;
        dear.mobility[Dof::WaistPitch.index()] = 0.2;
        let d = solve(
            &[(&chain, Target::at(Point3::origin(), goal))],
            &lim,
            &q0,
            &q0,
            &dear,
        )
        .unwrap();
        assert!(d.error_m < 1e-4);
        assert!(
            d.q[0].abs() < plain.q[0].abs(),
            "{:?} vs {:?}",
            d.q,
            plain.q
        );
    }

    #[test]
    fn only_free_dofs_move() {
        let (l, _) = arms();
        let hand = Point3::origin();
        let mut q = [0.0; NUM_DOF];
        q[1] = -0.6;
        let goal = l.point(&q, &hand);
        let mut start = [0.0; NUM_DOF];
        start[0] = 0.1; // the waist is not free: it stays
        let config = IkConfig {
            free: Dof::LEFT_ARM.into_iter().collect(),
            ..IkConfig::default()
        };
        let s = solve(
            &[(&l, Target::at(hand, goal))],
            &limits(),
            &start,
            &start,
            &config,
        )
        .unwrap();
        assert_eq!(s.q[0], 0.1);
        assert_eq!(s.q[5..], start[5..]);
    }

    #[test]
    fn bad_inputs_are_refused() {
        let (l, _) = arms();
        let rest = [0.0; NUM_DOF];
        let t = Target {
            point: Point3::origin(),
            goal: Point3::new(f64::NAN, 0.0, 0.0),
            orientation: None,
        };
        let e = solve(&[(&l, t)], &limits(), &rest, &rest, &IkConfig::default()).unwrap_err();
        assert_eq!(e, Error::NonFinite { what: "a target" });
        let ok = Target {
            point: Point3::origin(),
            goal: Point3::origin(),
            orientation: None,
        };
        let three = [(&l, ok), (&l, ok), (&l, ok)];
        assert_eq!(
            solve(&three, &limits(), &rest, &rest, &IkConfig::default()).unwrap_err(),
            Error::TooManyTargets(3)
        );
        let c = IkConfig {
            damping: 0.0,
            ..IkConfig::default()
        };
        assert!(matches!(
            solve(&[(&l, ok)], &limits(), &rest, &rest, &c),
            Err(Error::Config {
                field: "damping",
                ..
            })
        ));
    }
}
