//! Where the hands are relative to the object (the paper's first extension, §V): for every
//! action and every HMM state, both hands' positions in the frame of the box as it stood
//! when the demonstration began, averaged over the frames Viterbi assigns to the state, with
//! their spread — and which states follow the box.
//!
//! # One box, two bodies: the frame the offsets live in
//!
//! The teacher's joint angles reach the learner already retargeted to the robot's nine DOF,
//! and the box reaches it as a learner state (positions relative to where the box starts on
//! each side's table, [`vocabulary::Calibration`]). The offsets are taken **on the robot's
//! body**: forward kinematics of the robot's own chains at the retargeted angles gives where
//! the robot's hands would be if it replayed the frame, and the box is placed where the
//! learner state puts it on the robot's table ([`Body::box_origin`] + the state's position,
//! the state's yaw). This is the frame in which the demonstration *applies to the robot*:
//! replaying the HMM means with the box at that place is exactly what succeeded for the
//! teacher, and an offset measured on the teacher's 3.5× larger body would put the robot's
//! hand where the teacher's hand was, not where the robot's hand needs to be.
//!
//! # Which states follow the box (the relevance rule)
//!
//! Per state and per hand, from the statistics above (constants below):
//! * **proximity** `p`: 1 when the hand's mean distance to the box's surface (the box as it
//!   is in each frame, so a held box that is being lifted stays "near") is at most
//!   [`CONTACT_M`], falling linearly to 0 at [`FAR_M`];
//! * **spread** `s`: 1 when the hand's spread in the box's frame is at most [`SPREAD_RATIO`]
//!   of its spread in the body's frame and the latter is at least [`MIN_BODY_SPREAD_M`] —
//!   the demonstrations varied the box and the hand went with it (the relevance idea of
//!   task-parameterised models, Calinon 2016), else 0;
//! * relevance `r = max(p, s)`; the states with `r = 1` are the hand's **contact** states;
//! * **approach and retreat blend**: before the hand's first contact state `c₀` the weight
//!   rises linearly with the state index, `k / c₀`, from body-relative at the first state to
//!   box-relative at contact; after the last contact state `c₁` it falls back linearly to the
//!   last state `N − 1`; the weight is `w = max(r, ramp)`. A hand that never reaches the box
//!   (the idle hand of a one-handed push) keeps `w = r`, which is 0 far from the box.
//!
//! The adaptation ([`crate::adapt`]) moves each hand's target by `w` times the displacement
//! of its box-frame offset between the demonstrations' box and today's.

use hmm::{Hmm, Sequence};
use kinematics::nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use kinematics::{Chain, IkConfig};
use serde::{Deserialize, Serialize};
use vocabulary::{ActionId, JointLimits, Joints, NUM_DOF};

use crate::error::{Error, Result};
use crate::model::State;

/// A hand whose mean distance to the box's surface is at most this is in contact, metres.
pub const CONTACT_M: f64 = 0.03;
/// Beyond this distance from the box's surface a hand is not near it, metres.
pub const FAR_M: f64 = 0.10;
/// A hand follows the box when its box-frame spread is at most this share of its body-frame
/// spread ...
pub const SPREAD_RATIO: f64 = 0.5;
/// ... and its body-frame spread is at least this, metres (else the demonstrations did not
/// move the box enough to tell).
pub const MIN_BODY_SPREAD_M: f64 = 0.01;

/// How readily the adaptation moves each DOF: the arms freely, the waist at [`WAIST_MOBILITY`].
/// The waist is shared by both hands and tilts the whole upper body: left free, the IK shifts
/// a two-handed grip 4 cm sideways with 0.28 rad of waist, which turns both palms away from
/// the box (measured: the lift then squeezes off-centre); without it at all, the hand that
/// must cross toward the midline misses by 17 mm. Dear but available, it does what the arms
/// cannot.
fn mobility() -> [f64; NUM_DOF] {
    let mut m = [1.0; NUM_DOF];
    m[vocabulary::Dof::WaistPitch.index()] = WAIST_MOBILITY;
    m
}

/// The waist's mobility in the adaptation's IK (see [`kinematics::IkConfig::mobility`]).
pub(crate) const WAIST_MOBILITY: f64 = 0.3;

/// The robot the offsets are learned on and the plans adapted for: its hands as chains from
/// the base frame O_r, the point of each hand that targets refer to, its joint limits, where
/// the learner's box state is zero in O_r, and the box's half extents.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    hands: [Chain; 2],
    points: [Point3<f64>; 2],
    limits: JointLimits,
    box_origin: Vector3<f64>,
    box_half: Vector3<f64>,
    ik: IkConfig,
}

impl Body {
    /// A body with hands `[left, right]`, hand points `points` (in each hand's end frame),
    /// joint limits, the O_r position of the learner's box state zero (where the box starts on
    /// the robot's table) and the box's half extents, metres.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for a non-finite point, origin or extent, or an extent ≤ 0.
    pub fn new(
        hands: [Chain; 2],
        points: [Point3<f64>; 2],
        limits: JointLimits,
        box_origin: Vector3<f64>,
        box_half: Vector3<f64>,
    ) -> Result<Self> {
        let bad = |field, reason: &str| Error::InvalidConfig {
            field,
            reason: reason.to_string(),
        };
        if !points.iter().all(|p| p.iter().all(|v| v.is_finite())) {
            return Err(bad("body.points", "a hand point is not finite"));
        }
        if !box_origin.iter().all(|v| v.is_finite()) {
            return Err(bad("body.box_origin", "not finite"));
        }
        if !box_half.iter().all(|v| v.is_finite() && *v > 0.0) {
            return Err(bad(
                "body.box_half",
                "every half extent must be finite and > 0",
            ));
        }
        Ok(Self {
            hands,
            points,
            limits,
            box_origin,
            box_half,
            ik: IkConfig {
                mobility: mobility(),
                ..IkConfig::default()
            },
        })
    }

    /// The hands' chains, `[left, right]`.
    #[must_use]
    pub fn chains(&self) -> &[Chain; 2] {
        &self.hands
    }
    /// The hand points, in each hand's end frame.
    #[must_use]
    pub fn points(&self) -> &[Point3<f64>; 2] {
        &self.points
    }
    /// The joint limits the adapted poses respect.
    #[must_use]
    pub fn limits(&self) -> &JointLimits {
        &self.limits
    }
    /// The IK settings of the adaptation.
    #[must_use]
    pub fn ik(&self) -> &IkConfig {
        &self.ik
    }
    /// Where both hand points are at pose `q`, O_r.
    #[must_use]
    pub fn hands(&self, q: &Joints) -> [Point3<f64>; 2] {
        [0, 1].map(|h| self.hands[h].point(q, &self.points[h]))
    }
    /// The box pose a learner state stands for on the robot's table.
    #[must_use]
    pub fn box_pose(&self, s: &State) -> BoxPose {
        BoxPose {
            x: s[0] + self.box_origin.x,
            y: s[1] + self.box_origin.y,
            z: s[2] + self.box_origin.z,
            yaw: s[5],
        }
    }
    /// Signed distance of `p` (O_r) from the surface of the box at `pose` (negative inside).
    #[must_use]
    pub fn box_distance(&self, pose: &BoxPose, p: &Point3<f64>) -> f64 {
        let local = pose.isometry().inverse_transform_point(p);
        let d = local.coords.abs() - self.box_half;
        let outside = d.map(|v| v.max(0.0)).norm();
        outside + d.max().min(0.0)
    }
}

/// A box pose on the table: position in O_r and yaw about its vertical, metres and radians.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BoxPose {
    /// Position, O_r, metres.
    pub x: f64,
    /// Position, O_r, metres.
    pub y: f64,
    /// Position, O_r, metres.
    pub z: f64,
    /// Yaw, rad.
    pub yaw: f64,
}

impl BoxPose {
    /// The pose as an isometry of O_r.
    #[must_use]
    pub fn isometry(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(self.x, self.y, self.z),
            UnitQuaternion::from_euler_angles(0.0, 0.0, self.yaw),
        )
    }
}

/// The box in one demonstration frame, as the learner state gave it: `[x, y, z, yaw]`
/// relative to its start on the table (body-independent; [`Body::box_pose`] places it).
pub type TrackPoint = [f64; 4];

/// One hand's statistics in one HMM state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HandStats {
    /// Mean position in the frame of the box as it stood when its demonstration began, m.
    pub box_mean: [f64; 3],
    /// RMS distance from that mean, m.
    pub box_spread_m: f64,
    /// Mean position in the body's frame O_r, m.
    pub body_mean: [f64; 3],
    /// RMS distance from that mean, m.
    pub body_spread_m: f64,
    /// Mean signed distance from the box's surface (the box as it was in each frame), m.
    pub distance_m: f64,
    /// Relevance `r` of the rule in the module docs, in [0, 1].
    pub relevance: f64,
    /// How far the hand follows the box, in [0, 1] (0: body-relative, 1: box-relative).
    pub weight: f64,
}

/// Both hands in one HMM state, from the frames Viterbi assigned to it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StateOffsets {
    /// Frames assigned to the state over all tracked demonstrations.
    pub frames: usize,
    /// `[left, right]`.
    pub hands: [HandStats; 2],
}

/// An action's learned hand offsets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActionOffsets {
    /// The action.
    pub action: ActionId,
    /// Demonstrations (with the box seen) the statistics come from.
    pub demonstrations: usize,
    /// The mean box pose at the demonstrations' starts: where the HMM's means fit the box.
    pub reference: BoxPose,
    /// One entry per HMM state, left to right.
    pub states: Vec<StateOffsets>,
}

/// Running sums of one hand in one state.
#[derive(Clone, Copy, Default)]
struct Sums {
    n: f64,
    boxed: Vector3<f64>,
    boxed2: f64,
    body: Vector3<f64>,
    body2: f64,
    distance: f64,
}

impl Sums {
    fn stats(&self) -> HandStats {
        let n = self.n.max(1.0);
        let bm = self.boxed / n;
        let pm = self.body / n;
        // E|x − μ|² = E|x|² − |μ|², clamped against rounding.
        let spread = |sq: f64, m: &Vector3<f64>| (sq / n - m.norm_squared()).max(0.0).sqrt();
        HandStats {
            box_mean: [bm.x, bm.y, bm.z],
            box_spread_m: spread(self.boxed2, &bm),
            body_mean: [pm.x, pm.y, pm.z],
            body_spread_m: spread(self.body2, &pm),
            distance_m: self.distance / n,
            relevance: 0.0,
            weight: 0.0,
        }
    }
}

/// Learns an action's offsets from its sequences and their box tracks (aligned; a sequence
/// without a track is skipped): every frame's state is its Viterbi state under `hmm`.
/// `None` when no sequence has a track.
///
/// # Errors
/// HMM errors (a sequence of the wrong dimension), or a track whose length differs from its
/// sequence's.
pub(crate) fn learn(
    body: &Body,
    action: ActionId,
    hmm: &Hmm,
    sequences: &[Sequence],
    tracks: &[Option<Vec<TrackPoint>>],
) -> Result<Option<ActionOffsets>> {
    let n_states = hmm.n_states();
    let mut sums = vec![[Sums::default(); 2]; n_states];
    let mut frames = vec![0usize; n_states];
    let (mut demos, mut ref_pos, mut ref_sin, mut ref_cos) = (0usize, Vector3::zeros(), 0.0, 0.0);
    for (i, (seq, track)) in sequences.iter().zip(tracks).enumerate() {
        let Some(track) = track else { continue };
        if track.len() != seq.len() {
            return Err(Error::Inconsistent {
                what: format!(
                    "action {action}: sequence {i} has {} frames, its box track {}",
                    seq.len(),
                    track.len()
                ),
            });
        }
        let place =
            |p: &TrackPoint| body.box_pose(&[p[0], p[1], p[2], 0.0, 0.0, p[3], 1.0, 1.0, 1.0]);
        let start = place(&track[0]);
        let start_iso = start.isometry();
        demos += 1;
        ref_pos += Vector3::new(start.x, start.y, start.z);
        ref_sin += start.yaw.sin();
        ref_cos += start.yaw.cos();
        let path = hmm.viterbi(seq)?;
        for (t, (frame, &k)) in seq.frames().zip(&path.states).enumerate() {
            let q: Joints = frame.try_into().map_err(|_| Error::DimensionMismatch {
                input: "demonstration",
                expected: NUM_DOF,
                got: frame.len(),
            })?;
            let now = place(&track[t]);
            frames[k] += 1;
            for (h, p) in body.hands(&q).iter().enumerate() {
                let b = start_iso.inverse_transform_point(p).coords;
                let s = &mut sums[k][h];
                s.n += 1.0;
                s.boxed += b;
                s.boxed2 += b.norm_squared();
                s.body += p.coords;
                s.body2 += p.coords.norm_squared();
                s.distance += body.box_distance(&now, p);
            }
        }
    }
    if demos == 0 {
        return Ok(None);
    }
    let mean = ref_pos / demos as f64;
    let mut states: Vec<StateOffsets> = sums
        .iter()
        .zip(&frames)
        .map(|(s, &frames)| StateOffsets {
            frames,
            hands: [s[0].stats(), s[1].stats()],
        })
        .collect();
    weigh(&mut states);
    Ok(Some(ActionOffsets {
        action,
        demonstrations: demos,
        reference: BoxPose {
            x: mean.x,
            y: mean.y,
            z: mean.z,
            yaw: ref_sin.atan2(ref_cos),
        },
        states,
    }))
}

/// The relevance rule of the module docs: sets every hand's `relevance` and `weight`.
pub(crate) fn weigh(states: &mut [StateOffsets]) {
    let n = states.len();
    for h in 0..2 {
        for s in states.iter_mut() {
            let hand = &mut s.hands[h];
            let proximity = ((FAR_M - hand.distance_m) / (FAR_M - CONTACT_M)).clamp(0.0, 1.0);
            let spread = hand.body_spread_m >= MIN_BODY_SPREAD_M
                && hand.box_spread_m <= SPREAD_RATIO * hand.body_spread_m;
            hand.relevance = if spread { 1.0 } else { proximity };
            hand.weight = hand.relevance;
        }
        let contact: Vec<usize> = (0..n)
            .filter(|&k| states[k].hands[h].relevance >= 1.0)
            .collect();
        let (Some(&first), Some(&last)) = (contact.first(), contact.last()) else {
            continue;
        };
        for (k, s) in states.iter_mut().enumerate() {
            let ramp = if k < first {
                k as f64 / first as f64
            } else if k > last {
                (n - 1 - k) as f64 / (n - 1 - last) as f64
            } else {
                1.0
            };
            let hand = &mut s.hands[h];
            hand.weight = hand.weight.max(ramp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hand(distance_m: f64, box_spread_m: f64, body_spread_m: f64) -> HandStats {
        HandStats {
            box_mean: [0.0; 3],
            box_spread_m,
            body_mean: [0.0; 3],
            body_spread_m,
            distance_m,
            relevance: 0.0,
            weight: 0.0,
        }
    }

    fn states(left: &[HandStats], right: &[HandStats]) -> Vec<StateOffsets> {
        left.iter()
            .zip(right)
            .map(|(l, r)| StateOffsets {
                frames: 10,
                hands: [*l, *r],
            })
            .collect()
    }

    fn weights(s: &[StateOffsets], h: usize) -> Vec<f64> {
        s.iter().map(|s| s.hands[h].weight).collect()
    }

    /// A push with the right hand: approach from 20 cm, contact at states 3 and 4, retreat;
    /// the left hand stays 25 cm away. Known answer: the right hand ramps 0, 1/3, 2/3 to 1,
    /// holds through contact, ramps back to 0 at the last state; the left never follows.
    #[test]
    fn a_one_handed_push_follows_the_box_at_contact_and_blends_around_it() {
        let far = hand(0.25, 0.02, 0.02);
        let right = [
            hand(0.20, 0.02, 0.02),
            hand(0.20, 0.02, 0.02),
            hand(0.12, 0.02, 0.02),
            hand(0.01, 0.01, 0.01),
            hand(0.02, 0.01, 0.01),
            hand(0.20, 0.02, 0.02),
            hand(0.25, 0.02, 0.02),
        ];
        let mut s = states(&[far; 7], &right);
        weigh(&mut s);
        let w = weights(&s, 1);
        let expect = [0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0, 1.0, 0.5, 0.0];
        for (k, (a, b)) in w.iter().zip(expect).enumerate() {
            assert!((a - b).abs() < 1e-12, "state {k}: {w:?}");
        }
        assert_eq!(
            weights(&s, 0),
            vec![0.0; 7],
            "the idle hand stays with the body"
        );
    }

    /// Near but not touching: a hand 6.5 cm from the box is half relevant (linear between 3
    /// and 10 cm), with no contact state to ramp toward.
    #[test]
    fn proximity_falls_linearly_between_contact_and_far() {
        let mut s = states(&[hand(0.065, 0.0, 0.0)], &[hand(0.10, 0.0, 0.0)]);
        weigh(&mut s);
        assert!((s[0].hands[0].weight - 0.5).abs() < 1e-12);
        assert_eq!(s[0].hands[1].weight, 0.0);
    }

    /// The spread criterion alone: far from the box, but the demonstrations moved the box 4 cm
    /// around and the hand went with it (box-frame spread 0.5 cm against body-frame 4 cm): it
    /// follows. A hand with the same small body spread does not (nothing to tell by).
    #[test]
    fn a_hand_that_moved_with_the_box_follows_it_even_far_away() {
        let mut s = states(&[hand(0.2, 0.005, 0.04)], &[hand(0.2, 0.005, 0.008)]);
        weigh(&mut s);
        assert_eq!(s[0].hands[0].relevance, 1.0);
        assert_eq!(s[0].hands[1].relevance, 0.0);
    }

    #[test]
    fn the_distance_to_a_box_is_signed() {
        let body = crate::adapt::tests::planar_body();
        let pose = BoxPose {
            x: 0.2,
            y: 0.0,
            z: 0.0,
            yaw: std::f64::consts::FRAC_PI_2,
        };
        // Half extents 0.08 × 0.065 × 0.055, turned 90°: along x the box is 0.065 deep.
        let d = body.box_distance(&pose, &Point3::new(0.2 - 0.065 - 0.01, 0.0, 0.0));
        assert!((d - 0.01).abs() < 1e-12, "{d}");
        let d = body.box_distance(&pose, &Point3::new(0.2, 0.0, 0.0));
        assert!(
            (d + 0.055).abs() < 1e-12,
            "inside: minus the nearest face, {d}"
        );
    }
}

/// Learning from demonstrations with known answers: a two-handed push scripted in the box's
/// frame on the planar test body, the box placed up to 3.5 cm aside between demonstrations.
#[cfg(test)]
mod learning {
    use super::*;
    use crate::adapt::tests::planar_body;
    use crate::{Config, Model};
    use kinematics::{Target, solve};

    const CONTACT: [[f64; 3]; 2] = [[0.0, 0.075, 0.0], [0.0, -0.075, 0.0]];
    const REST: [[f64; 3]; 2] = [[0.1, 0.2, 0.0], [0.1, -0.2, 0.0]];

    /// One demonstration with the box `dy` aside: 15 frames at rest, 15 approaching, 15 on
    /// the box's sides, 15 back; joint angles by IK, a little wobble so the HMM has variance.
    fn demonstration(body: &Body, dy: f64, wobble: f64) -> (Sequence, Vec<TrackPoint>) {
        let boxed = BoxPose {
            y: dy,
            ..body.box_pose(&[0.0; 9])
        };
        let hand_at = |t: usize, h: usize| -> Point3<f64> {
            let rest = Point3::from(REST[h]);
            let contact = boxed.isometry() * Point3::from(CONTACT[h]);
            let f = match t {
                0..15 => 0.0,
                15..30 => (t - 14) as f64 / 15.0,
                30..45 => 1.0,
                _ => 1.0 - (t - 44) as f64 / 15.0,
            };
            rest + (contact - rest) * f + Vector3::new(0.0, 0.0, 0.0)
        };
        let mut q = [0.0; NUM_DOF];
        q[vocabulary::Dof::LeftElbow.index()] = 1.0;
        q[vocabulary::Dof::RightElbow.index()] = -1.0;
        let mut frames = Vec::new();
        for t in 0..60 {
            let targets = [0, 1].map(|h| {
                (
                    &body.chains()[h],
                    Target {
                        point: body.points()[h],
                        goal: hand_at(t, h),
                        orientation: None,
                    },
                )
            });
            q = solve(&targets, body.limits(), &q, &q, body.ik()).unwrap().q;
            let mut f = q;
            for (i, v) in f.iter_mut().enumerate() {
                *v += wobble * ((t * 7 + i * 3) as f64).sin();
            }
            frames.push(f);
        }
        let track = vec![[0.0, dy, 0.0, 0.0]; 60];
        (Sequence::from_frames(&frames).unwrap(), track)
    }

    fn model(body: &Body) -> Model {
        let hmm = hmm::HmmConfig::builder().n_states(4).build().unwrap();
        let db = hmm::GestureDbConfig::builder()
            .hmm(hmm)
            .epsilon(-1e6)
            .build()
            .unwrap();
        let mut m = Model::new(Config::builder().gesture_db(db).build().unwrap()).unwrap();
        m.set_body(Some(body.clone()));
        for i in 0..8 {
            let dy = (i as f64 - 3.5) * 0.01;
            let (seq, track) = demonstration(body, dy, 1e-3);
            m.watch_tracked(seq, None, Some(track)).unwrap();
        }
        m
    }

    #[test]
    fn contact_states_are_learned_in_the_box_frame_and_follow_it() {
        let body = planar_body();
        let m = model(&body);
        assert_eq!(m.actions().len(), 1);
        let off = &m.offsets()[0];
        assert_eq!(off.demonstrations, 8);
        assert!(
            off.reference.y.abs() < 1e-12,
            "the starts average to the centre"
        );
        // The state holding most contact frames: nearest the box.
        let contact = (0..off.states.len())
            .min_by(|&a, &b| {
                off.states[a].hands[0]
                    .distance_m
                    .total_cmp(&off.states[b].hands[0].distance_m)
            })
            .unwrap();
        for (h, (s, want)) in off.states[contact].hands.iter().zip(CONTACT).enumerate() {
            let err = (Vector3::from(s.box_mean) - Vector3::from(want)).norm();
            assert!(
                err < 3e-3,
                "hand {h}: box-frame mean {:?} ({err} m off)",
                s.box_mean
            );
            assert!(s.box_spread_m < 0.5 * s.body_spread_m, "{s:?}");
            assert_eq!((s.relevance, s.weight), (1.0, 1.0), "{s:?}");
            let rest = &off.states[0].hands[h];
            assert_eq!(
                rest.weight, 0.0,
                "the rest state stays with the body: {rest:?}"
            );
        }

        // Today's box 4 cm aside, beyond every demonstration: the contact state's hands land
        // on its sides; the rest state does not move.
        let plan = m.replay_plan(off.action).unwrap();
        let a = m
            .adapt_plan(off.action, &[0.0, 0.04, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0])
            .unwrap()
            .unwrap();
        assert!(a.reachable(), "{a:?}");
        let q: Joints = a.plan.waypoints[contact].as_slice().try_into().unwrap();
        let blind: Joints = plan.waypoints[contact].as_slice().try_into().unwrap();
        let now = BoxPose {
            y: 0.04,
            ..off.reference
        };
        for (h, p) in body.hands(&q).iter().enumerate() {
            // The replayed mean's relation to the demonstrations' box, carried to today's.
            let o = Point3::from(off.states[contact].hands[h].box_mean);
            let before = body.hands(&blind)[h];
            let want = before + (now.isometry() * o - off.reference.isometry() * o);
            assert!((p - want).norm() < 1e-4, "hand {h}: {p} for {want}");
            assert!((p - before).norm() > 0.039, "it moved with the box");
        }
        assert_eq!(a.plan.waypoints[0], plan.waypoints[0]);

        // At the demonstrations' own box the adaptation is the identity.
        let at_ref = [
            0.0,
            off.reference.y,
            0.0,
            0.0,
            0.0,
            off.reference.yaw,
            1.0,
            1.0,
            1.0,
        ];
        let a = m.adapt_plan(off.action, &at_ref).unwrap().unwrap();
        assert_eq!(a.plan, plan);
    }

    #[test]
    fn offsets_persist_and_an_untracked_demonstration_adds_none() {
        let body = planar_body();
        let m = model(&body);
        let bytes = m.to_bytes().unwrap();
        let back = Model::from_bytes(&bytes, std::path::Path::new("m.db")).unwrap();
        assert_eq!(back.offsets(), m.offsets());
        assert!(
            back.body().is_none(),
            "the body is the robot's, not the file's"
        );
        // Without a body nothing is adapted, but the offsets stay.
        assert!(
            back.adapt_plan(m.offsets()[0].action, &[0.0; 9])
                .unwrap()
                .is_none()
        );

        let mut m2 = m.clone();
        let (seq, _) = demonstration(&body, 0.0, 1e-3);
        m2.watch(seq, None).unwrap();
        assert_eq!(m2.offsets()[0].demonstrations, 8, "no track, no evidence");
    }
}
