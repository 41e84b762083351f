//! How fast the 9 DOF may move: velocity and acceleration limits beside the joint limits, and
//! the limiter that keeps every command within them.
//!
//! The limits come from one place: the robot's URDF (`<limit lower upper velocity>`, read by
//! the simulator's model) and the scene's acceleration limit. Nothing here has numbers of its
//! own.
//!
//! [`RateLimiter`] moves a commanded pose toward a target one frame at a time, each DOF on its
//! own: at most `velocity · dt` per frame, its velocity changing by at most
//! `acceleration · dt` per frame, and braking early enough to stop at the target instead of
//! overshooting it (the exact discrete-time braking distance). A target that stands still is reached
//! in about the time-optimal rest-to-rest time ([`MotionLimits::ramp_time`]). Whoever sends the
//! command (after the collision guard, which may send a pose short of the proposal) commits
//! what was really sent, so that the next frame's velocity is the real one.

use crate::dof::{Dof, DofMask, Joints, NUM_DOF, ensure_finite};
use crate::error::{Error, NonFinite, Result};
use crate::limits::JointLimits;

/// Joint, velocity and acceleration limits of the 9 DOF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionLimits {
    position: JointLimits,
    velocity: Joints,
    acceleration: Joints,
}

impl MotionLimits {
    /// Limits from the joint limits, the largest speeds (rad/s) and the largest
    /// accelerations (rad/s²).
    ///
    /// # Errors
    /// [`Error::Invalid`] naming the first DOF whose speed or acceleration is not a positive
    /// finite number.
    pub fn new(position: JointLimits, velocity: Joints, acceleration: Joints) -> Result<Self> {
        for d in Dof::ALL {
            for (what, v) in [
                ("velocity", velocity[d.index()]),
                ("acceleration", acceleration[d.index()]),
            ] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(Error::Invalid {
                        what: "motion limits",
                        reason: format!(
                            "{what} of DOF {} ({}) must be a positive number, got {v}",
                            d.index(),
                            d.name()
                        ),
                    });
                }
            }
        }
        Ok(Self {
            position,
            velocity,
            acceleration,
        })
    }

    /// The joint limits.
    #[must_use]
    pub fn position(&self) -> &JointLimits {
        &self.position
    }

    /// Largest speed of each DOF, rad/s.
    #[must_use]
    pub fn velocity(&self) -> &Joints {
        &self.velocity
    }

    /// Largest acceleration of each DOF, rad/s².
    #[must_use]
    pub fn acceleration(&self) -> &Joints {
        &self.acceleration
    }

    /// Largest step of each DOF in one frame of `dt` seconds: `velocity · dt`.
    #[must_use]
    pub fn max_step(&self, dt: f64) -> Joints {
        self.velocity.map(|v| v * dt)
    }

    /// Time of the fastest rest-to-rest move from `from` to `to` (seconds): the slowest DOF's
    /// trapezoidal profile (accelerate, cruise at the speed limit, brake) or, for a short move,
    /// its triangular one.
    #[must_use]
    pub fn ramp_time(&self, from: &Joints, to: &Joints) -> f64 {
        (0..NUM_DOF)
            .map(|i| {
                let d = (to[i] - from[i]).abs();
                let (v, a) = (self.velocity[i], self.acceleration[i]);
                if d >= v * v / a {
                    d / v + v / a
                } else {
                    2.0 * (d / a).sqrt()
                }
            })
            .fold(0.0, f64::max)
    }
}

/// What [`RateLimiter::propose`] suggests sending.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Proposal {
    /// The target clamped into the joint limits.
    pub target: Joints,
    /// The DOF the joint limits clamped.
    pub clamped: DofMask,
    /// The pose to send: each DOF as far toward `target` as its limits allow this frame.
    pub pose: Joints,
    /// The DOF that the velocity or acceleration limit kept short of `target`.
    pub rate_limited: DofMask,
}

/// Keeps a stream of commands within [`MotionLimits`] (see the module documentation).
/// Allocation free.
#[derive(Debug, Clone)]
pub struct RateLimiter {
    limits: MotionLimits,
    dt: f64,
    last: Joints,
    velocity: Joints,
}

impl RateLimiter {
    /// A limiter for frames of `dt` seconds, at rest at `start`.
    ///
    /// # Errors
    /// [`Error::Invalid`] if `dt` is not a positive number or `start` is not finite.
    pub fn new(limits: MotionLimits, dt: f64, start: &Joints) -> Result<Self> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::Invalid {
                what: "rate limiter",
                reason: format!("frame time must be a positive number of seconds, got {dt}"),
            });
        }
        ensure_finite(start).map_err(|e| Error::Invalid {
            what: "rate limiter",
            reason: format!("start pose: {e}"),
        })?;
        Ok(Self {
            limits,
            dt,
            last: *start,
            velocity: [0.0; NUM_DOF],
        })
    }

    /// The limits.
    #[must_use]
    pub fn limits(&self) -> &MotionLimits {
        &self.limits
    }

    /// The frame time, seconds.
    #[must_use]
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The last pose committed.
    #[must_use]
    pub fn last(&self) -> &Joints {
        &self.last
    }

    /// The velocity of the last committed step, rad/s.
    #[must_use]
    pub fn velocity(&self) -> &Joints {
        &self.velocity
    }

    /// The pose to send this frame on the way to `target` (nothing is committed).
    ///
    /// # Errors
    /// [`NonFinite`] if `target` has a NaN or infinite angle.
    pub fn propose(&self, target: &Joints) -> Result<Proposal, NonFinite> {
        let (target, clamped) = self.limits.position.clamp(target)?;
        let dt = self.dt;
        let mut pose = target;
        let mut rate_limited = DofMask::EMPTY;
        for (i, d) in Dof::ALL.into_iter().enumerate() {
            let e = target[i] - self.last[i];
            let (vmax, a) = (self.limits.velocity[i], self.limits.acceleration[i]);
            // The fastest speed from which braking by u = a·dt per frame still stops within
            // |e|: from v in [n·u, (n+1)·u) the frames cover dt·((n+1)·v − u·n(n+1)/2), so
            // with D = |e|/dt, n is the largest integer with u·n(n+1)/2 ≤ D and
            // v = D/(n+1) + u·n/2 (exact in discrete time: no overshoot).
            let (u, dd) = (a * dt, e.abs() / dt);
            let n = ((-1.0 + (1.0 + 8.0 * dd / u).sqrt()) / 2.0).floor();
            let brake = dd / (n + 1.0) + u * n / 2.0;
            // Toward where the target is now, braking to stop there. (Following the target's
            // own speed instead was measured on the CMU clips: it overshoots each reversal,
            // and the robot got no closer to a changing target on 45 % of the frames.)
            let wanted = (e / dt).clamp(-vmax.min(brake), vmax.min(brake));
            let v0 = self.velocity[i];
            let v = wanted.clamp(v0 - a * dt, v0 + a * dt).clamp(-vmax, vmax);
            let step = v * dt;
            // A step that lands on the target (to rounding) is the target itself.
            if (step - e).abs() > 1e-12 * (1.0 + e.abs()) {
                let p = self.limits.position.clamp_one(d, self.last[i] + step);
                if p != target[i] {
                    rate_limited.insert(d);
                }
                pose[i] = p;
            }
        }
        Ok(Proposal {
            target,
            clamped,
            pose,
            rate_limited,
        })
    }

    /// As [`RateLimiter::propose`] with the joint and speed limits only: for a stream that is
    /// already smooth between its own corners (an interpolated playback), where braking
    /// ahead of each corner would change the motion itself.
    ///
    /// # Errors
    /// [`NonFinite`] if `target` has a NaN or infinite angle.
    pub fn propose_speed(&self, target: &Joints) -> Result<Proposal, NonFinite> {
        let (target, clamped) = self.limits.position.clamp(target)?;
        let mut pose = target;
        let mut rate_limited = DofMask::EMPTY;
        for (i, d) in Dof::ALL.into_iter().enumerate() {
            let max = self.limits.velocity[i] * self.dt;
            let e = target[i] - self.last[i];
            if e.abs() > max {
                pose[i] = self.last[i] + max.copysign(e);
                rate_limited.insert(d);
            }
        }
        Ok(Proposal {
            target,
            clamped,
            pose,
            rate_limited,
        })
    }

    /// Records `sent` as the pose sent this frame (the proposal, or a pose short of it).
    /// Returns the DOF whose change of velocity exceeded the acceleration limit: only a pose
    /// short of the proposal does that (a stop the collision guard forced).
    pub fn commit(&mut self, sent: &Joints) -> DofMask {
        let mut over = DofMask::EMPTY;
        for (i, d) in Dof::ALL.into_iter().enumerate() {
            let v = (sent[i] - self.last[i]) / self.dt;
            // A relative tolerance: the limiter's own steps sit exactly on the bound.
            let dv = (v - self.velocity[i]).abs();
            if dv > self.limits.acceleration[i] * self.dt * (1.0 + 1e-9) + 1e-12 {
                over.insert(d);
            }
            self.velocity[i] = v;
        }
        self.last = *sent;
        over
    }

    /// Starts again at rest at `pose` (after a reset that put the robot there).
    pub fn reset(&mut self, pose: &Joints) {
        self.last = *pose;
        self.velocity = [0.0; NUM_DOF];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const DT: f64 = 1.0 / 120.0;

    fn limits() -> MotionLimits {
        MotionLimits::new(
            JointLimits::new([-2.0; NUM_DOF], [2.0; NUM_DOF]).unwrap(),
            [5.0; NUM_DOF],
            [50.0; NUM_DOF],
        )
        .unwrap()
    }

    #[test]
    fn limits_are_validated() {
        let p = JointLimits::new([-1.0; NUM_DOF], [1.0; NUM_DOF]).unwrap();
        let mut v = [5.0; NUM_DOF];
        v[4] = 0.0;
        let e = MotionLimits::new(p, v, [50.0; NUM_DOF]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "motion limits: velocity of DOF 4 (l_elbow) must be a positive number, got 0"
        );
        let mut a = [50.0; NUM_DOF];
        a[0] = f64::NAN;
        assert!(MotionLimits::new(p, [5.0; NUM_DOF], a).is_err());
        assert!(RateLimiter::new(limits(), 0.0, &[0.0; NUM_DOF]).is_err());
    }

    #[test]
    fn ramp_time_is_the_slowest_dof_trapezoid_or_triangle() {
        let l = limits();
        let mut to = [0.0; NUM_DOF];
        // 0.1 rad < v²/a = 0.5 rad: triangle, 2·sqrt(0.1/50).
        to[1] = 0.1;
        assert!((l.ramp_time(&[0.0; NUM_DOF], &to) - 2.0 * (0.1f64 / 50.0).sqrt()).abs() < 1e-12);
        // 1.5 rad: trapezoid, 1.5/5 + 5/50 = 0.4 s; the slowest DOF decides.
        to[6] = -1.5;
        assert!((l.ramp_time(&[0.0; NUM_DOF], &to) - 0.4).abs() < 1e-12);
    }

    #[test]
    fn a_still_target_is_reached_in_about_the_ramp_time_without_overshoot() {
        let l = limits();
        let mut r = RateLimiter::new(l, DT, &[0.0; NUM_DOF]).unwrap();
        let mut to = [0.0; NUM_DOF];
        to[1] = 1.5;
        to[2] = -0.3;
        to[8] = 0.01;
        let t = l.ramp_time(&[0.0; NUM_DOF], &to);
        let mut frames = 0;
        while *r.last() != to {
            let p = r.propose(&to).unwrap();
            for (i, &goal) in to.iter().enumerate() {
                assert!((p.pose[i] - r.last()[i]).abs() <= 5.0 * DT * (1.0 + 1e-12));
                // Never past the target.
                assert!((goal - p.pose[i]) * goal.signum() >= -1e-15, "{i}: {p:?}");
            }
            assert!(
                r.commit(&p.pose).is_empty(),
                "the limiter's own steps keep a"
            );
            frames += 1;
            assert!(frames < 1000);
        }
        // Within two frames of the continuous time-optimal profile, plus its braking steps.
        let ideal = (t / DT).ceil() as i32;
        assert!(
            (frames - ideal).abs() <= 3,
            "{frames} frames, ideal {ideal}"
        );
    }

    #[test]
    fn a_pose_within_reach_is_sent_as_is_and_a_short_stop_is_reported() {
        let l = limits();
        let mut r = RateLimiter::new(l, DT, &[0.0; NUM_DOF]).unwrap();
        let mut to = [0.0; NUM_DOF];
        to[3] = 50.0 * DT * DT; // one frame of full acceleration from rest
        let p = r.propose(&to).unwrap();
        assert_eq!(p.pose, to);
        assert!(p.rate_limited.is_empty() && p.clamped.is_empty());
        r.commit(&p.pose);
        // Moving at a·dt, then held still: a stop sharper than the limit allows.
        let over = r.commit(&to);
        assert!(over.is_empty(), "stopping from a·dt is exactly a·dt");
        let mut far = [0.0; NUM_DOF];
        far[3] = 1.0;
        for _ in 0..20 {
            let p = r.propose(&far).unwrap();
            assert!(p.rate_limited.contains(Dof::LeftUpperArmTwist));
            r.commit(&p.pose);
        }
        let held = *r.last();
        assert_eq!(
            r.commit(&held).iter().collect::<Vec<_>>(),
            vec![Dof::LeftUpperArmTwist]
        );
        // Out-of-limit targets are clamped and said so; NaN is refused.
        far[0] = 9.0;
        let p = r.propose(&far).unwrap();
        assert_eq!(p.target[0], 2.0);
        assert!(p.clamped.contains(Dof::WaistPitch));
        far[5] = f64::NAN;
        assert_eq!(r.propose(&far).unwrap_err().dof, Dof::RightShoulderPitch);
    }

    proptest! {
        /// Whatever the targets, every proposal is within the velocity, acceleration and
        /// joint limits of the last committed pose.
        #[test]
        fn proposals_respect_every_limit(
            targets in proptest::collection::vec(proptest::array::uniform9(-3.0f64..3.0), 1..60)
        ) {
            let l = limits();
            let mut r = RateLimiter::new(l, DT, &[0.0; NUM_DOF]).unwrap();
            for t in &targets {
                let p = r.propose(t).unwrap();
                for i in 0..NUM_DOF {
                    let v = (p.pose[i] - r.last()[i]) / DT;
                    prop_assert!(v.abs() <= 5.0 * (1.0 + 1e-9));
                    prop_assert!(p.pose[i].abs() <= 2.0);
                }
                // Only a joint limit may stop a DOF harder than its acceleration limit.
                for d in r.commit(&p.pose).iter() {
                    prop_assert!(p.pose[d.index()].abs() == 2.0, "{d:?}: {p:?}");
                }
            }
        }
    }
}
