//! Self-collision guard (paper §II-B, Fig. 6): forward kinematics of a candidate pose, the
//! links' boxes posed, every pair of links that can collide tested with parry.
//!
//! # Which pairs are tested
//!
//! All pairs of boxes on different rigid bodies of the articulation (a body is a movable
//! link plus what is welded to it: the pelvis with the legs, a forearm with its hand),
//! except
//! * bodies joined directly by a joint (their boxes meet at the joint by construction), and
//! * pairs that already overlap (within the margin) in the zero pose: structural contacts
//!   such as the shoulder pitch link against the upper arm, which sit at the same shoulder
//!   point whatever the angles.
//!
//! What remains are the pairs that can touch only by a bad pose: forearms and hands
//! against the torso, head, pelvis and legs, the two arms against each other, upper arms
//! against the torso. [`CollisionGuard::pairs`] lists them.
//!
//! Boxes are inflated by a safety margin ([`GuardBuilder::margin`]). A check is allocation
//! free ([`CollisionGuard::check_into`] with a buffer of capacity ≥ the number of link
//! pairs) and takes a few microseconds (see `benches/sim.rs`).

use nalgebra::{Isometry3, Vector3};
use parry3d::math::{Pose, Vector};
use parry3d::query::details::intersection_test_cuboid_cuboid;
use parry3d::shape::Cuboid;

use crate::error::{Error, Result};
use crate::model::{LinkId, N_LINKS, RobotModel};
use vocabulary::{Joints, ensure_finite};

/// Default safety margin added to every box, metres.
pub const DEFAULT_MARGIN: f64 = 0.004;

#[derive(Debug, Clone)]
struct GuardBox {
    link: LinkId,
    /// Box centre in the link frame.
    origin: Isometry3<f64>,
    half: Vector3<f64>,
    cuboid: Cuboid,
    /// Bounding-sphere radius (inflated half diagonal).
    radius: f64,
}

/// Builder for [`CollisionGuard`].
///
/// | name | default | meaning | range |
/// |---|---|---|---|
/// | `margin` | [`DEFAULT_MARGIN`] = 0.004 m | added to every box half extent | `0 ≤ margin ≤ 0.05` |
#[must_use]
#[derive(Debug, Clone)]
pub struct GuardBuilder {
    model: RobotModel,
    margin: f64,
}

impl GuardBuilder {
    /// Safety margin, metres.
    pub fn margin(mut self, margin: f64) -> Self {
        self.margin = margin;
        self
    }

    /// Validate and build.
    ///
    /// # Errors
    /// [`Error::Config`] if the margin is outside its range.
    pub fn build(self) -> Result<CollisionGuard> {
        if !(self.margin.is_finite() && (0.0..=0.05).contains(&self.margin)) {
            return Err(Error::Config {
                field: "margin",
                reason: format!("must be in [0, 0.05] m, got {}", self.margin),
            });
        }
        Ok(CollisionGuard::build(self.model, self.margin))
    }
}

/// The self-collision guard for one robot model.
#[derive(Debug, Clone)]
pub struct CollisionGuard {
    model: RobotModel,
    boxes: Vec<GuardBox>,
    /// Box index pairs to test.
    pairs: Vec<(u16, u16)>,
    link_pairs: Vec<(LinkId, LinkId)>,
    margin: f64,
}

impl CollisionGuard {
    /// A guard with the default margin.
    #[must_use]
    pub fn new(model: &RobotModel) -> Self {
        Self::build(model.clone(), DEFAULT_MARGIN)
    }

    /// A builder, to choose the margin.
    pub fn builder(model: &RobotModel) -> GuardBuilder {
        GuardBuilder {
            model: model.clone(),
            margin: DEFAULT_MARGIN,
        }
    }

    fn build(model: RobotModel, margin: f64) -> Self {
        let bodies = model.sim_bodies();
        let mut body_of = [0usize; N_LINKS];
        let mut boxes = Vec::new();
        for (bi, b) in bodies.iter().enumerate() {
            for (link, _) in &b.boxes {
                body_of[link.index()] = bi;
            }
        }
        for id in LinkId::ALL {
            for bx in &model.link(id).boxes {
                let half = bx.half_extents.add_scalar(margin);
                boxes.push(GuardBox {
                    link: id,
                    origin: bx.origin,
                    half,
                    cuboid: Cuboid::new(Vector::new(half.x as f32, half.y as f32, half.z as f32)),
                    radius: half.norm(),
                });
            }
        }
        let adjacent = |a: usize, b: usize| {
            a == b || bodies[a].parent == Some(b) || bodies[b].parent == Some(a)
        };
        let mut guard = CollisionGuard {
            model,
            boxes,
            pairs: Vec::new(),
            link_pairs: Vec::new(),
            margin,
        };
        let zero = guard.posed(&[0.0; vocabulary::NUM_DOF]);
        let n = guard.boxes.len();
        for i in 0..n {
            for j in (i + 1)..n {
                let (a, b) = (&guard.boxes[i], &guard.boxes[j]);
                if adjacent(body_of[a.link.index()], body_of[b.link.index()]) {
                    continue;
                }
                if overlap(&zero[i], &a.cuboid, &zero[j], &b.cuboid) {
                    continue;
                }
                guard.pairs.push((i as u16, j as u16));
                let lp = ordered(a.link, b.link);
                if !guard.link_pairs.contains(&lp) {
                    guard.link_pairs.push(lp);
                }
            }
        }
        guard
    }

    /// The safety margin, metres.
    #[must_use]
    pub fn margin(&self) -> f64 {
        self.margin
    }

    /// The model the guard checks.
    #[must_use]
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The link pairs that are tested (each pair once, lower [`LinkId`] first).
    #[must_use]
    pub fn pairs(&self) -> &[(LinkId, LinkId)] {
        &self.link_pairs
    }

    /// Every box posed in the base frame for pose `q` (not inflated): link, pose, half
    /// extents. For visualisation and cross-checks against the physics.
    #[must_use]
    pub fn posed_boxes(&self, q: &Joints) -> Vec<(LinkId, Isometry3<f64>, Vector3<f64>)> {
        let fk = self.model.forward_kinematics(q);
        self.boxes
            .iter()
            .map(|b| {
                (
                    b.link,
                    fk[b.link.index()] * b.origin,
                    b.half.add_scalar(-self.margin),
                )
            })
            .collect()
    }

    fn posed(&self, q: &Joints) -> Vec<Posed> {
        let fk = self.model.forward_kinematics(q);
        self.boxes
            .iter()
            .map(|b| Posed::new(&(fk[b.link.index()] * b.origin), b.radius))
            .collect()
    }

    /// Colliding link pairs of pose `q`, written into `out` (cleared first; each pair once,
    /// lower [`LinkId`] first). Allocation free once `out` has capacity
    /// `self.pairs().len()`.
    ///
    /// # Errors
    /// [`Error::NonFiniteTarget`] if an angle is NaN or infinite.
    pub fn check_into(&self, q: &Joints, out: &mut Vec<(LinkId, LinkId)>) -> Result<()> {
        out.clear();
        self.scan(q, |lp| {
            if !out.contains(&lp) {
                out.push(lp);
            }
            true
        })
    }

    /// Colliding link pairs of pose `q` (allocates; see [`CollisionGuard::check_into`]).
    ///
    /// # Errors
    /// [`Error::NonFiniteTarget`] if an angle is NaN or infinite.
    pub fn check(&self, q: &Joints) -> Result<Vec<(LinkId, LinkId)>> {
        let mut out = Vec::new();
        self.check_into(q, &mut out)?;
        Ok(out)
    }

    /// The first colliding pair found, if any (stops at the first hit).
    ///
    /// # Errors
    /// [`Error::NonFiniteTarget`] if an angle is NaN or infinite.
    pub fn first_collision(&self, q: &Joints) -> Result<Option<(LinkId, LinkId)>> {
        let mut hit = None;
        self.scan(q, |lp| {
            hit = Some(lp);
            false
        })?;
        Ok(hit)
    }

    /// Whether `q` is finite and free of self-collision. A non-finite pose is never free.
    #[must_use]
    pub fn is_free(&self, q: &Joints) -> bool {
        matches!(self.first_collision(q), Ok(None))
    }

    /// Colliding link pairs of `q` by brute force: every tested box pair through parry's
    /// generic intersection query, without the bounding-sphere cut or the early exit. Slow;
    /// for cross-checks of the fast path (tests and benchmarks).
    ///
    /// # Errors
    /// [`Error::NonFiniteTarget`] if an angle is NaN or infinite.
    pub fn check_brute_force(&self, q: &Joints) -> Result<Vec<(LinkId, LinkId)>> {
        ensure_finite(q)?;
        let boxes = self.posed_boxes(q);
        let mut out = Vec::new();
        for &(i, j) in &self.pairs {
            let (a, b) = (&boxes[usize::from(i)], &boxes[usize::from(j)]);
            let cuboid = |h: &Vector3<f64>| {
                let h = h.add_scalar(self.margin);
                Cuboid::new(Vector::new(h.x as f32, h.y as f32, h.z as f32))
            };
            let hit = parry3d::query::intersection_test(
                &crate::convert::pose_to_parry(&a.1),
                &cuboid(&a.2),
                &crate::convert::pose_to_parry(&b.1),
                &cuboid(&b.2),
            )
            // An unsupported shape pair would be a colliding one, never a free one.
            .map_or(true, |r| r.intersecting);
            let lp = ordered(a.0, b.0);
            if hit && !out.contains(&lp) {
                out.push(lp);
            }
        }
        Ok(out)
    }

    /// Test every pair; `on_hit` returns whether to continue.
    fn scan(&self, q: &Joints, mut on_hit: impl FnMut((LinkId, LinkId)) -> bool) -> Result<()> {
        ensure_finite(q)?;
        let fk = self.model.forward_kinematics(q);
        // Posed boxes on the stack: the model has at most a few boxes per link.
        const MAX_BOXES: usize = 2 * N_LINKS;
        let mut posed = [Posed::IDENTITY; MAX_BOXES];
        for (p, b) in posed.iter_mut().zip(&self.boxes) {
            *p = Posed::new(&(fk[b.link.index()] * b.origin), b.radius);
        }
        // A model with more boxes than MAX_BOXES is checked with a heap copy instead.
        let heap;
        let posed: &[Posed] = if self.boxes.len() <= MAX_BOXES {
            &posed[..self.boxes.len()]
        } else {
            heap = self.posed(q);
            &heap
        };
        for &(i, j) in &self.pairs {
            let (i, j) = (usize::from(i), usize::from(j));
            if overlap(
                &posed[i],
                &self.boxes[i].cuboid,
                &posed[j],
                &self.boxes[j].cuboid,
            ) && !on_hit(ordered(self.boxes[i].link, self.boxes[j].link))
            {
                break;
            }
        }
        Ok(())
    }
}

fn ordered(a: LinkId, b: LinkId) -> (LinkId, LinkId) {
    if a <= b { (a, b) } else { (b, a) }
}

/// A box pose in parry's f32 types plus its bounding sphere.
#[derive(Debug, Clone, Copy)]
struct Posed {
    pose: Pose,
    center: [f64; 3],
    radius: f64,
}

impl Posed {
    const IDENTITY: Posed = Posed {
        pose: Pose::IDENTITY,
        center: [0.0; 3],
        radius: 0.0,
    };

    fn new(iso: &Isometry3<f64>, radius: f64) -> Self {
        let t = iso.translation.vector;
        Posed {
            pose: crate::convert::pose_to_parry(iso),
            center: [t.x, t.y, t.z],
            radius,
        }
    }
}

fn overlap(a: &Posed, ca: &Cuboid, b: &Posed, cb: &Cuboid) -> bool {
    let d2: f64 = (0..3).map(|k| (a.center[k] - b.center[k]).powi(2)).sum();
    let r = a.radius + b.radius;
    if d2 > r * r {
        return false;
    }
    let pos12 = a.pose.inv_mul(&b.pose);
    intersection_test_cuboid_cuboid(&pos12, ca, cb)
}

#[cfg(test)]
pub(crate) mod tests {
    // 1.5708 below is the DESIGN table's rounded value (limits, hanging arms), not π/2.
    #![allow(clippy::approx_constant)]
    use super::*;
    use crate::model::LinkId::*;

    /// The shipped robot's guard (for this crate's tests).
    pub(crate) fn guard() -> CollisionGuard {
        let m = RobotModel::from_urdf_file(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../assets/hoap2.urdf"
        ))
        .unwrap();
        CollisionGuard::new(&m)
    }

    /// The lab's rest pose: arms hanging, elbows slightly bent.
    pub(crate) const REST: Joints = [
        0.0, 1.5708, 0.1745, 0.0, -0.4363, 1.5708, -0.1745, 0.0, -0.4363,
    ];

    #[test]
    fn pairs_cover_the_dangerous_contacts_and_skip_joined_links() {
        let g = guard();
        let p = g.pairs();
        println!(
            "{} link pairs ({} box pairs) tested",
            p.len(),
            g.pairs.len()
        );
        for must in [
            (Torso, LForearm),
            (Torso, RHand),
            (LForearm, RForearm),
            (LHand, RHand),
            (Pelvis, LHand),
            (LThigh, RHand),
            (Torso, LUpperArm),
        ] {
            assert!(p.contains(&must), "{must:?} must be tested");
        }
        for skip in [
            (Torso, Pelvis),
            (LUpperArm, LForearm),
            (LForearm, LHand),
            (Pelvis, LThigh),
        ] {
            assert!(
                !p.contains(&skip),
                "{skip:?} is joined and must not be tested"
            );
        }
    }

    #[test]
    fn free_poses_pass() {
        let g = guard();
        for q in [
            [0.0; 9],
            REST,
            // Arms raised forward, slightly apart; waist bent.
            [0.5, 0.3, 0.2, 0.0, -0.3, 0.3, -0.2, 0.0, -0.3],
            // Two-handed hug: twist + elbow bring the hands inward but 4 cm apart.
            [0.0, 0.6, 0.3, 1.5708, -0.9, 0.6, -0.3, -1.5708, -0.9],
            // Arms straight up.
            [0.0, -1.5, 0.0, 0.0, 0.0, -1.5, 0.0, 0.0, 0.0],
        ] {
            assert_eq!(g.check(&q).unwrap(), vec![], "{q:?}");
            assert!(g.is_free(&q));
        }
    }

    #[test]
    fn forearms_through_the_torso_are_flagged() {
        let g = guard();
        // Upper arms hanging, twisted so the elbows fold the forearms inward through the
        // belly.
        let q = [0.0, 1.5708, 0.0, 1.5708, -1.9, 1.5708, 0.0, -1.5708, -1.9];
        let hits = g.check(&q).unwrap();
        assert!(
            hits.contains(&(Torso, LForearm)) || hits.contains(&(Torso, LHand)),
            "{hits:?}"
        );
        assert!(
            hits.contains(&(Torso, RForearm)) || hits.contains(&(Torso, RHand)),
            "{hits:?}"
        );
        assert!(!g.is_free(&q));
    }

    #[test]
    fn hands_through_each_other_are_flagged() {
        let g = guard();
        // Both forearms folded inward in front of the chest until the hands cross.
        let q = [0.0, 0.0, 0.0, 1.5708, -1.45, 0.0, 0.0, -1.5708, -1.45];
        let hits = g.check(&q).unwrap();
        assert!(
            hits.contains(&(LHand, RHand)) || hits.contains(&(LForearm, RForearm)),
            "{hits:?}"
        );
        assert!(g.first_collision(&q).unwrap().is_some());
    }

    #[test]
    fn non_finite_pose_is_an_error_and_never_free() {
        let g = guard();
        let mut q = REST;
        q[3] = f64::NAN;
        assert!(matches!(
            g.check(&q),
            Err(Error::NonFiniteTarget { dof: 3, .. })
        ));
        assert!(!g.is_free(&q));
    }

    #[test]
    fn check_into_reuses_the_buffer() {
        let g = guard();
        let mut buf = Vec::with_capacity(g.pairs().len());
        let q = [0.0, 0.0, 0.0, 1.5708, -1.45, 0.0, 0.0, -1.5708, -1.45];
        g.check_into(&q, &mut buf).unwrap();
        assert!(!buf.is_empty());
        let cap = buf.capacity();
        g.check_into(&REST, &mut buf).unwrap();
        assert!(buf.is_empty());
        assert_eq!(buf.capacity(), cap);
    }

    #[test]
    fn margin_is_validated() {
        let m = guard().model().clone();
        assert!(CollisionGuard::builder(&m).margin(-0.1).build().is_err());
        assert!(
            CollisionGuard::builder(&m)
                .margin(f64::NAN)
                .build()
                .is_err()
        );
        let g = CollisionGuard::builder(&m).margin(0.0).build().unwrap();
        assert_eq!(g.margin(), 0.0);
    }

    mod props {
        use super::*;
        use proptest::prelude::*;

        fn pose() -> impl Strategy<Value = Joints> {
            let m = guard().model().clone();
            let lim = *m.limits();
            proptest::array::uniform9(0.0f64..1.0).prop_map(move |u| {
                let mut q = [0.0; 9];
                for i in 0..9 {
                    q[i] = lim.lower()[i] + u[i] * (lim.upper()[i] - lim.lower()[i]);
                }
                q
            })
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(256))]
            /// The guard is symmetric in its output and agrees with a brute-force test of
            /// the same pairs; a bigger margin never frees a colliding pose.
            #[test]
            fn check_agrees_with_brute_force_and_margin_is_monotone(q in pose()) {
                let g = guard();
                let hits = g.check(&q).unwrap();
                let brute = g.check_brute_force(&q).unwrap();
                prop_assert_eq!(&hits, &brute);
                let big = CollisionGuard::builder(g.model()).margin(0.02).build().unwrap();
                if !hits.is_empty() {
                    prop_assert!(!big.is_free(&q));
                }
            }
        }
    }
}
