//! Commands a real robot can execute: every pose sent passes the joint, speed and
//! acceleration limits ([`vocabulary::RateLimiter`]) and then the collision guard; a pose the
//! guard refuses is replaced by the nearest free pose the robot reaches from where it is, not
//! by a freeze.
//!
//! # The nearest safe pose
//!
//! The limiter proposes `c`, within one frame's reach of the last pose sent `p₀` (which is
//! free: everything sent was). If the guard refuses `c`, [`CollisionGuard::nearest_free`]
//! searches the box between `p₀` and `c` (every pose in it is within the speed limit too):
//!
//! 1. **Along the segment** `p₀ → c`, bisection for the farthest free point (5 halvings: a
//!    32nd of one frame's step).
//! 2. **Sliding**, one DOF group at a time (waist, left arm, right arm): the whole group moved
//!    on to `c` if that is free, otherwise each of its DOF alone, as far as free (the full
//!    step, else 2 halvings). A forearm that touches the torso stops only the DOF that push it
//!    in: the other arm, the waist and the DOF that move the forearm along the torso go on.
//!
//! Only free poses are ever accepted, so the result is free whatever the search finds. The
//! search is bounded (at most 38 guard checks with the one that names the colliding pairs, a few µs each; `benches/sim.rs` measures it).
//! It is not a global nearest pose: a target on the far side of an obstacle is approached
//! only as far as the straight and the sliding moves get.
//!
//! A stop the guard forces may brake harder than the acceleration limit (the limiter cannot
//! see the obstacle coming): [`Followed::accel_exceeded`] reports it, every such frame.

use vocabulary::{Dof, DofMask, Joints, MotionLimits, NUM_DOF, RateLimiter};

use crate::collision_guard::CollisionGuard;
use crate::error::{Error, Result};
use crate::model::LinkId;

/// Link pairs reported per frame at most ([`Followed::pairs`]).
pub const MAX_REPORTED_PAIRS: usize = 8;

/// Halvings of the straight segment.
const SEGMENT_HALVINGS: u32 = 5;
/// Halvings of one DOF's remaining step when its full step collides.
const DOF_HALVINGS: u32 = 2;

/// The DOF groups that slide on their own: the waist, the left arm, the right arm.
const GROUPS: [&[Dof]; 3] = [&[Dof::WaistPitch], &Dof::LEFT_ARM, &Dof::RIGHT_ARM];

/// What [`SafeFollower::follow`] sent for one target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Followed {
    /// The target clamped into the joint limits.
    pub target: Joints,
    /// The pose sent.
    pub sent: Joints,
    /// DOF the joint limits clamped.
    pub clamped: DofMask,
    /// DOF the speed or acceleration limit kept short of the target.
    pub rate_limited: DofMask,
    /// Whether the guard refused the limiter's proposal (the pose sent is a nearer free one).
    pub collision_limited: bool,
    /// Whether the pose sent is the previous one: no free step toward the target was found.
    pub held: bool,
    /// DOF whose velocity changed by more than the acceleration limit (a forced stop).
    pub accel_exceeded: DofMask,
    pairs: [(LinkId, LinkId); MAX_REPORTED_PAIRS],
    pair_count: usize,
    /// Guard checks this frame took.
    pub checks: u32,
}

impl Followed {
    /// The link pairs that collided in the limiter's proposal (at most
    /// [`MAX_REPORTED_PAIRS`]; empty unless collision-limited).
    #[must_use]
    pub fn pairs(&self) -> &[(LinkId, LinkId)] {
        &self.pairs[..self.pair_count]
    }

    /// Euclidean distance between the target and the pose sent, radians.
    #[must_use]
    pub fn distance(&self) -> f64 {
        distance(&self.target, &self.sent)
    }
}

/// Euclidean distance of two joint vectors, radians.
#[must_use]
pub fn distance(a: &Joints, b: &Joints) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

impl CollisionGuard {
    /// The free pose nearest to `to` that the search of the module documentation finds
    /// between the free pose `from` and `to`, and the guard checks it took. `to` itself when
    /// it is free; `from` when no step is free (or `from` itself collides).
    ///
    /// # Errors
    /// [`Error::NonFiniteTarget`] if `from` or `to` has a NaN or infinite angle.
    pub fn nearest_free(&self, from: &Joints, to: &Joints) -> Result<(Joints, u32)> {
        vocabulary::ensure_finite(from)?;
        vocabulary::ensure_finite(to)?;
        let mut checks = 1;
        if self.is_free(to) {
            return Ok((*to, checks));
        }
        checks += 1;
        if !self.is_free(from) {
            return Ok((*from, checks));
        }
        let mut free = |q: &Joints| {
            checks += 1;
            self.is_free(q)
        };
        let lerp = |t: f64| -> Joints { std::array::from_fn(|i| from[i] + t * (to[i] - from[i])) };
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..SEGMENT_HALVINGS {
            let mid = 0.5 * (lo + hi);
            if free(&lerp(mid)) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let mut best = if lo > 0.0 { lerp(lo) } else { *from };
        for group in GROUPS {
            let mut cand = best;
            for d in group {
                cand[d.index()] = to[d.index()];
            }
            if cand == best {
                continue;
            }
            if free(&cand) {
                best = cand;
                continue;
            }
            for d in group {
                let i = d.index();
                let start = best[i];
                if start == to[i] {
                    continue;
                }
                let mut c = best;
                c[i] = to[i];
                if free(&c) {
                    best = c;
                    continue;
                }
                let (mut lo, mut hi) = (0.0, 1.0);
                for _ in 0..DOF_HALVINGS {
                    let mid = 0.5 * (lo + hi);
                    c[i] = start + mid * (to[i] - start);
                    if free(&c) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                best[i] = start + lo * (to[i] - start);
            }
        }
        Ok((best, checks))
    }
}

/// Keeps a robot's command stream within its motion limits and free of self-collision (see
/// the module documentation). One per robot; allocation free per frame.
#[derive(Debug, Clone)]
pub struct SafeFollower {
    limiter: RateLimiter,
    buf: Vec<(LinkId, LinkId)>,
}

impl SafeFollower {
    /// A follower for frames of `dt` seconds, the robot at rest at `start`.
    ///
    /// # Errors
    /// [`Error::Config`] if `dt` is not positive or `start` is not finite.
    pub fn new(
        limits: MotionLimits,
        dt: f64,
        start: &Joints,
        guard: &CollisionGuard,
    ) -> Result<Self> {
        let limiter = RateLimiter::new(limits, dt, start).map_err(|e| Error::Config {
            field: "follower",
            reason: e.to_string(),
        })?;
        Ok(Self {
            limiter,
            buf: Vec::with_capacity(guard.pairs().len()),
        })
    }

    /// The limits.
    #[must_use]
    pub fn limits(&self) -> &MotionLimits {
        self.limiter.limits()
    }

    /// The last pose sent.
    #[must_use]
    pub fn last(&self) -> &Joints {
        self.limiter.last()
    }

    /// The pose to send this frame on the way to `target`, committed as sent.
    ///
    /// # Errors
    /// [`Error::NonFiniteTarget`] if `target` has a NaN or infinite angle; nothing is
    /// committed.
    pub fn follow(&mut self, guard: &CollisionGuard, target: &Joints) -> Result<Followed> {
        let p = self.limiter.propose(target)?;
        self.send(guard, p)
    }

    /// As [`SafeFollower::follow`] with the joint and speed limits only
    /// ([`RateLimiter::propose_speed`]): for a playback, whose interpolated frames are smooth
    /// between the HMM's states and already checked by its player.
    ///
    /// # Errors
    /// As [`SafeFollower::follow`].
    pub fn follow_speed(&mut self, guard: &CollisionGuard, target: &Joints) -> Result<Followed> {
        let p = self.limiter.propose_speed(target)?;
        self.send(guard, p)
    }

    fn send(&mut self, guard: &CollisionGuard, p: vocabulary::Proposal) -> Result<Followed> {
        let from = *self.limiter.last();
        let (sent, checks) = guard.nearest_free(&from, &p.pose)?;
        let collision_limited = sent != p.pose;
        let mut pairs = [(LinkId::Torso, LinkId::Torso); MAX_REPORTED_PAIRS];
        let mut pair_count = 0;
        let mut checks = checks;
        if collision_limited {
            checks += 1;
            guard.check_into(&p.pose, &mut self.buf)?;
            for (slot, &lp) in pairs.iter_mut().zip(&self.buf) {
                *slot = lp;
                pair_count += 1;
            }
        }
        let accel_exceeded = self.limiter.commit(&sent);
        Ok(Followed {
            target: p.target,
            sent,
            clamped: p.clamped,
            rate_limited: p.rate_limited,
            collision_limited,
            held: collision_limited && sent == from,
            accel_exceeded,
            pairs,
            pair_count,
            checks,
        })
    }

    /// The robot keeps its pose this frame (its velocity is then zero).
    pub fn hold(&mut self) -> DofMask {
        let last = *self.limiter.last();
        self.limiter.commit(&last)
    }

    /// Records a pose sent by someone else (checked by them), e.g. a playback frame.
    pub fn sent(&mut self, pose: &Joints) -> DofMask {
        self.limiter.commit(pose)
    }

    /// Starts again at rest at `pose` (after a reset put the robot there).
    pub fn reset(&mut self, pose: &Joints) {
        self.limiter.reset(pose);
    }
}

/// Largest per-frame step of each DOF over a stream of poses (radians).
#[must_use]
pub fn largest_steps<'a>(poses: impl IntoIterator<Item = &'a Joints>) -> Joints {
    let mut out = [0.0; NUM_DOF];
    let mut prev: Option<&Joints> = None;
    for q in poses {
        if let Some(p) = prev {
            for i in 0..NUM_DOF {
                out[i] = f64::max(out[i], (q[i] - p[i]).abs());
            }
        }
        prev = Some(q);
    }
    out
}

#[cfg(test)]
mod tests {
    // 1.5708 below is the DESIGN table's rounded value (hanging arms), not π/2.
    #![allow(clippy::approx_constant)]
    use super::*;
    use crate::collision_guard::tests::{REST, guard};
    use rand::{Rng, SeedableRng};

    const DT: f64 = 1.0 / 120.0;

    fn random_pose(g: &CollisionGuard, rng: &mut impl Rng) -> Joints {
        let l = g.model().limits();
        std::array::from_fn(|i| rng.random_range(l.lower()[i]..=l.upper()[i]))
    }

    /// A forearm folding into the torso stops at the torso; the other arm goes on.
    #[test]
    fn a_colliding_arm_stops_at_the_obstacle_and_the_other_goes_on() {
        let g = guard();
        // The left forearm folded inward through the belly (see the guard's tests), the
        // right arm raised forward.
        let to = [0.0, 1.5708, 0.0, 1.5708, -1.9, 0.3, -0.2, 0.0, -0.3];
        let from = REST;
        assert!(g.is_free(&from) && !g.is_free(&to));
        let (q, checks) = g.nearest_free(&from, &to).unwrap();
        assert!(g.check_brute_force(&q).unwrap().is_empty());
        assert!(checks <= 38, "{checks}");
        // The right arm, which collides with nothing, reached its target.
        for d in Dof::RIGHT_ARM {
            assert_eq!(q[d.index()], to[d.index()], "{d:?}");
        }
        // The left elbow went part of the way, not back and not through.
        let e = Dof::LeftElbow.index();
        assert!(q[e] < from[e] && q[e] > to[e], "{q:?}");
        // A free target is returned as is, in one check.
        assert_eq!(g.nearest_free(&from, &REST).unwrap(), (REST, 1));
    }

    /// The guard never lets a colliding pose through: 10 000 random limited steps from random
    /// free poses toward random targets, every pose sent checked by brute force.
    #[test]
    fn every_pose_sent_is_free_by_brute_force() {
        let g = guard();
        let limits = g.model().motion_limits(50.0).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(15);
        let (mut limited, mut held, mut n) = (0, 0, 0);
        while n < 10_000 {
            let start = random_pose(&g, &mut rng);
            if !g.is_free(&start) {
                continue;
            }
            let mut f = SafeFollower::new(limits, DT, &start, &g).unwrap();
            // Toward a colliding target for 60 frames (0.5 s: the robot runs into it and slides
            // along), then toward a random one for 20: moving, not only from rest.
            for k in 0..2 {
                let target = loop {
                    let q = random_pose(&g, &mut rng);
                    if k == 1 || !g.is_free(&q) {
                        break q;
                    }
                };
                for _ in 0..[60, 20][k] {
                    let before = *f.last();
                    let out = f.follow(&g, &target).unwrap();
                    assert!(
                        g.check_brute_force(&out.sent).unwrap().is_empty(),
                        "sent a colliding pose {:?}",
                        out.sent
                    );
                    for (i, b) in before.iter().enumerate() {
                        let step = (out.sent[i] - b).abs();
                        assert!(step <= 5.0 * DT * (1.0 + 1e-9), "DOF {i} step {step}");
                    }
                    assert!(out.checks <= 38);
                    limited += usize::from(out.collision_limited);
                    held += usize::from(out.held);
                    n += 1;
                }
            }
        }
        println!("{n} frames: {limited} collision-limited, {held} held");
        assert!(
            limited > 2_000,
            "the test must exercise the collision path: {limited}"
        );
    }

    #[test]
    fn largest_steps_are_per_dof() {
        let mut b = [0.0; NUM_DOF];
        b[2] = 0.5;
        let mut c = b;
        c[2] = 0.25;
        c[7] = -0.125;
        assert_eq!(largest_steps(&[[0.0; NUM_DOF], b, c])[2], 0.5);
        assert_eq!(largest_steps(&[[0.0; NUM_DOF], b, c])[7], 0.125);
        assert_eq!(largest_steps(&[b]), [0.0; NUM_DOF]);
    }
}
