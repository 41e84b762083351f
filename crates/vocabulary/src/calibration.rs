//! The O_h ↔ O_r calibration of the learner's states.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::origin::{OBSERVATION_LEN, Origin};

/// The linear O_h ↔ O_r correspondence of the learner's states (§II-C: "all observations
/// are translated, rotated, and scaled to match the current coordinate origin").
///
/// The learner needs "the same numbers are the same state" on both sides. Scaling by the
/// teacher's size makes the arms' reach agree, but the box is the same physical box on two
/// tables (DESIGN.md "One box, two bodies"): resting on the teacher's table its centre sits
/// 3.5× lower in O_h units than on the robot's. So positions are taken relative to where the
/// box starts on each side's table — the calibration a lab does once by placing the box —
/// angles as they are, and σ as the box's own size relative to the scene's box
/// ([`Origin::observe`] divides it by the origin's scale; it is multiplied back: both sides
/// handle the same box).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    teacher: Origin,
    teacher_start: [f64; 3],
    robot_start: [f64; 3],
}

impl Calibration {
    /// The calibration of a teacher at origin `teacher` whose box starts at `teacher_box` (in
    /// O_v), and a robot at `robot` (scale 1) whose box starts at `robot_box`.
    #[must_use]
    pub fn new(
        teacher: Origin,
        teacher_box: &Isometry3<f64>,
        robot: &Origin,
        robot_box: &Isometry3<f64>,
    ) -> Self {
        let one = Vector3::repeat(1.0);
        let t = teacher.observe(teacher_box, &one);
        let r = robot.observe(robot_box, &one);
        Self {
            teacher,
            teacher_start: [t[0], t[1], t[2]],
            robot_start: [r[0], r[1], r[2]],
        }
    }

    /// The teacher's origin O_h.
    #[must_use]
    pub fn teacher(&self) -> &Origin {
        &self.teacher
    }

    /// The teacher's box, observed in O_v, as a learner state.
    #[must_use]
    pub fn teacher_state(&self, pose: &[f64; OBSERVATION_LEN]) -> [f64; OBSERVATION_LEN] {
        let p = pose;
        let iso = Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2]),
            UnitQuaternion::from_euler_angles(p[3], p[4], p[5]),
        );
        let mut s = self.teacher.observe(&iso, &Vector3::new(p[6], p[7], p[8]));
        for (v, k) in s[6..9].iter_mut().zip(self.teacher.scale().iter()) {
            *v *= k;
        }
        for (v, z) in s.iter_mut().zip(self.teacher_start) {
            *v -= z;
        }
        s
    }

    /// The robot's box, observed in O_r (scale 1), as a learner state.
    #[must_use]
    pub fn robot_state(&self, pose: &[f64; OBSERVATION_LEN]) -> [f64; OBSERVATION_LEN] {
        let mut s = *pose;
        for (v, z) in s.iter_mut().zip(self.robot_start) {
            *v -= z;
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use std::f64::consts::PI;

    #[test]
    fn the_same_push_is_the_same_state_on_both_sides() {
        // The teacher (3.5×) faces −x from x = 3; the robot faces +x from the lab's origin.
        let teacher = Origin::uniform(
            Isometry3::new(Vector3::new(3.0, 0.0, 3.5), Vector3::new(0.0, 0.0, PI)),
            3.5,
        )
        .unwrap();
        let robot = Origin::uniform(Isometry3::translation(0.0, 0.0, 1.0), 1.0).unwrap();
        let t_box = Isometry3::translation(3.0 - 0.7, 0.0, 3.0);
        let r_box = Isometry3::translation(0.2, 0.0, 0.9);
        let c = Calibration::new(teacher, &t_box, &robot, &r_box);
        // The teacher pushes its box 0.35 m to its left (−y of O_v, it faces −x): 0.1 units.
        let pushed = [3.0 - 0.7, -0.35, 3.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        let s = c.teacher_state(&pushed);
        assert_relative_eq!(s[0], 0.0, epsilon = 1e-12);
        assert_relative_eq!(s[1], 0.1, epsilon = 1e-12);
        assert_relative_eq!(s[2], 0.0, epsilon = 1e-12);
        assert_relative_eq!(s[6], 1.0, epsilon = 1e-12); // the same box: σ back to 1
        // The robot's box 0.1 m to its left (+y of O_r) is that same state.
        let r = c.robot_state(&[0.2, 0.1, -0.1, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
        assert_relative_eq!(r[1], 0.1, epsilon = 1e-12);
        assert_relative_eq!(r[0], 0.0, epsilon = 1e-12);
        assert_relative_eq!(r[2], 0.0, epsilon = 1e-12);
    }
}
