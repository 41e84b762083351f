//! The teacher's keyframe scripts: for every action and variant, the wrist targets (relative
//! to the box), postures, claw yaws, grips and durations that the inverse kinematics turns
//! into joint angles. One table per action, in the order they are performed.

use nalgebra::{Point3, Vector3};
use vocabulary::Joints;

use super::{Action, ActionKind, Teacher, inner};

/// A keyframe of a script.
#[derive(Debug, Clone)]
pub(super) struct Key {
    /// Wrist targets (base frame) for the left and right hand; `None` = follow the posture.
    pub(super) targets: [Option<Point3<f64>>; 2],
    pub(super) posture: Joints,
    pub(super) yaw: [f64; 2],
    pub(super) grip: [f64; 2],
    /// Seconds to reach this key from the previous one, at speed 1.
    pub(super) duration: f64,
}

/// Waist lean of the one-handed postures: the teacher bends forward to reach across.
const LEAN: f64 = 0.3;

/// `[0, p, r, t, e, p, −r, −t, e]`: a symmetric posture from left-arm angles.
fn both(p: f64, r: f64, t: f64, e: f64) -> Joints {
    [0.0, p, r, t, e, p, -r, -t, e]
}

/// The right arm at `(p, r, t, e)` (left-arm sign convention), the left arm at `rest`.
fn right(rest: &Joints, p: f64, r: f64, t: f64, e: f64) -> Joints {
    let mut q = *rest;
    q[0] = LEAN;
    q[5] = p;
    q[6] = -r;
    q[7] = -t;
    q[8] = e;
    q
}

/// Mirror of [`right`] for the left arm.
fn left(rest: &Joints, p: f64, r: f64, t: f64, e: f64) -> Joints {
    let mut q = *rest;
    q[0] = LEAN;
    q[1] = p;
    q[2] = r;
    q[3] = t;
    q[4] = e;
    q
}

impl Teacher {
    /// The nominal keyframes of an action on the box at `b` (teacher base frame).
    // One keyframe per line: targets, posture, yaw, grip, duration (s).
    #[rustfmt::skip]
    pub(super) fn script(&self, action: Action, amplitude: f64, b: Point3<f64>) -> Vec<Key> {
        let spec = &self.scene.teacher.hand;
        let [pl, w, t] = spec.palm;
        let h = spec.pad_height;
        let c = spec.inner_offset;
        let half = Vector3::from(self.scene.box_spec.size) * 0.5;
        let rest = self.scene.teacher.station.rest_pose;
        let v = action.variant;
        // Wrist height that centres the pads on the box's mid-height.
        let mid_z = b.z + 0.5 * t + 0.5 * h;
        let far = if v == 1 { 1.3 } else { 1.0 };
        let low = if v == 2 { 0.015 } else { 0.0 };
        let key = |targets, posture, yaw, grip, duration| Key {
            targets,
            posture,
            yaw,
            grip,
            duration,
        };
        match action.kind {
            ActionKind::LiftTwoHands => {
                // Inner pads on the box's ±y faces, pressed 6 mm in.
                let depth = 0.006;
                let wy = half.y - depth + c + 0.5 * w;
                let wx = b.x - 0.5 * pl;
                let lift = 0.32 * amplitude * far;
                let sq = |x: f64, z: f64| {
                    [
                        Some(Point3::new(x, b.y + wy, z)),
                        Some(Point3::new(x, b.y - wy, z)),
                    ]
                };
                let pull = if v == 2 { 0.1 } else { 0.0 };
                vec![
                    key([None, None], both(0.35, 0.8, 1.5, -0.3), [0.0; 2], [0.0; 2], 1.0),
                    // Wide of the box, pads 5 cm above the table, then in to squeeze.
                    key([Some(Point3::new(wx, b.y + wy + 0.15, mid_z + 0.03)), Some(Point3::new(wx, b.y - wy - 0.15, mid_z + 0.03))], both(0.42, 0.5, 1.5, -0.4), [0.0; 2], [0.0; 2], 0.8),
                    key(sq(wx, mid_z), both(0.45, 0.0, 1.5, -0.4), [0.0; 2], [0.0; 2], 0.7),
                    key(sq(wx, mid_z + lift), both(-0.1, 0.0, 1.5, -0.4), [0.0; 2], [0.0; 2], 1.2),
                    key(sq(wx - pull, mid_z + lift + 0.5 * pull), both(-0.1, 0.0, 1.5, -0.4), [0.0; 2], [0.0; 2], 0.6),
                ]
            }
            ActionKind::LiftOneHand => {
                // Right claw centred over the box (its centre is `c` inward of the wrist).
                let wx = b.x - 0.5 * pl;
                let wy = b.y - c;
                let above = b.z + half.z + 0.5 * t + h + 0.04;
                let grasp = b.z + half.z + 0.5 * t + 0.006;
                let lift = 0.32 * amplitude * far;
                let carry = if v == 2 { -0.12 } else { 0.0 };
                let r = |p: Point3<f64>| [None, Some(p)];
                let post = |p, rr, tt, e| {
                    let mut q = right(&rest, p, rr, tt, e);
                    q[0] = 0.55;
                    q
                };
                vec![
                    key([None, None], post(1.5, 0.3, 0.0, -1.9), [0.0; 2], [0.0; 2], 0.8),
                    // Up in front of the chest, clear of the table edge.
                    key([None, None], post(0.9, 0.5, 0.0, -1.9), [0.0; 2], [0.0; 2], 0.6),
                    key(r(Point3::new(wx - 0.15, wy - 0.15, above + 0.05)), post(0.4, 0.1, 1.0, -1.3), [0.0; 2], [0.0; 2], 0.7),
                    key(r(Point3::new(wx, wy, above)), post(0.2, 0.0, 1.25, -1.2), [0.0; 2], [0.0; 2], 0.8),
                    key(r(Point3::new(wx, wy, grasp)), post(0.2, 0.0, 1.25, -1.1), [0.0; 2], [0.0; 2], 0.7),
                    key(r(Point3::new(wx, wy, grasp)), post(0.2, 0.0, 1.25, -1.1), [0.0; 2], [0.0, 1.0], 0.5),
                    key(r(Point3::new(wx, wy, grasp + lift)), post(-0.2, 0.0, 1.25, -1.3), [0.0; 2], [0.0, 1.0], 1.2),
                    key(r(Point3::new(wx, wy + carry, grasp + lift)), post(-0.2, 0.0, 1.25, -1.3), [0.0; 2], [0.0, 1.0], 0.6),
                ]
            }
            ActionKind::PushLeft | ActionKind::PushRight => {
                // The pushing hand's inner pad on the box's near side face.
                let hand = if action.kind == ActionKind::PushLeft {
                    1
                } else {
                    0
                };
                let s = -inner(hand); // side of the box the hand starts on: −1 = right (−y)
                let dist = 0.15 * amplitude * far;
                let wy0 = b.y + s * (half.y + 0.006 + c + 0.5 * w);
                let wx = b.x - 0.5 * pl;
                let z = mid_z + low;
                let at = |y: f64, z: f64| {
                    let p = Some(Point3::new(wx, y, z));
                    if hand == 0 { [p, None] } else { [None, p] }
                };
                let post = |p, rr, tt, e| {
                    if hand == 0 {
                        left(&rest, p, rr, tt, e)
                    } else {
                        right(&rest, p, rr, tt, e)
                    }
                };
                vec![
                    key([None, None], post(1.5, 0.3, 0.0, -1.9), [0.0; 2], [0.0; 2], 0.8),
                    // Up in front of the chest, clear of the table edge.
                    key([None, None], post(0.9, 0.5, 0.0, -1.9), [0.0; 2], [0.0; 2], 0.6),
                    key(at(wy0 + s * 0.15, z + 0.12), post(0.6, 0.4, 1.3, -0.5), [0.0; 2], [0.0; 2], 0.7),
                    key(at(wy0 + s * 0.06, z), post(0.5, 0.3, 1.4, -0.4), [0.0; 2], [0.0; 2], 0.7),
                    key(at(wy0 - s * dist, z), post(0.5, 0.0, 1.5, -0.8), [0.0; 2], [0.0; 2], 1.3),
                    key(at(wy0 - s * dist + s * 0.08, z + 0.1), post(0.5, 0.1, 1.5, -0.6), [0.0; 2], [0.0; 2], 0.6),
                ]
            }
            ActionKind::PushForward => {
                // Right claw turned +90° so that its thumb pad faces forward against the
                // box's near face; the claw then extends along +y from the wrist.
                let yaw = std::f64::consts::FRAC_PI_2;
                let thumb_face = 0.5 * w - c; // behind the pad face to the wrist, along x
                let wy = b.y - 0.5 * pl;
                let wx0 = b.x - half.x - 0.006 - thumb_face;
                let dist = 0.15 * amplitude * far;
                let z = mid_z + low;
                let r = |x: f64, z: f64| [None, Some(Point3::new(x, wy, z))];
                let post = |p, rr, tt, e| right(&rest, p, rr, tt, e);
                vec![
                    key([None, None], post(1.5, 0.3, 0.0, -1.9), [0.0; 2], [0.0; 2], 0.8),
                    // Up in front of the chest, clear of the table edge.
                    key([None, None], post(0.9, 0.5, 0.0, -1.9), [0.0; 2], [0.0; 2], 0.6),
                    key(r(wx0 - 0.15, z + 0.15), post(0.8, 0.2, 1.0, -1.2), [0.0, yaw], [0.0; 2], 0.7),
                    key(r(wx0 - 0.06, z), post(0.7, 0.1, 1.1, -1.0), [0.0, yaw], [0.0; 2], 0.7),
                    key(r(wx0 + dist, z), post(0.4, 0.0, 1.2, -0.5), [0.0, yaw], [0.0; 2], 1.3),
                    key(r(wx0 + dist - 0.1, z + 0.1), post(0.5, 0.1, 1.2, -0.7), [0.0, yaw], [0.0; 2], 0.6),
                ]
            }
        }
    }
}
