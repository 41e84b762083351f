//! The robot's 9 degrees of freedom (DESIGN.md order) and small helpers around them.

use crate::error::{Error, Result};

/// Number of robot DOF used (paper §II-A: "a total of 9 degrees of freedom").
pub const N_DOF: usize = 9;

/// A robot joint-angle vector, radians, in the order of [`DOF_NAMES`].
///
/// This is the plain type at every API boundary of the crate (the `retarget` crate's
/// `Joints` is the same `[f64; 9]`).
pub type JointAngles = [f64; N_DOF];

/// DOF names in vector order; they are also the URDF joint names.
pub const DOF_NAMES: [&str; N_DOF] = [
    "waist_pitch",
    "l_shoulder_pitch",
    "l_shoulder_roll",
    "l_upper_arm_twist",
    "l_elbow",
    "r_shoulder_pitch",
    "r_shoulder_roll",
    "r_upper_arm_twist",
    "r_elbow",
];

/// DOF indices of the left arm (pitch, roll, twist, elbow).
pub const LEFT_ARM: [usize; 4] = [1, 2, 3, 4];
/// DOF indices of the right arm (pitch, roll, twist, elbow).
pub const RIGHT_ARM: [usize; 4] = [5, 6, 7, 8];

/// A set of DOF (bit `i` = DOF `i`), e.g. those clamped in one command.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
pub struct DofMask(pub u16);

impl DofMask {
    /// The empty set.
    pub const EMPTY: DofMask = DofMask(0);

    /// Add DOF `i` (ignored if `i >= N_DOF`).
    pub fn insert(&mut self, i: usize) {
        if i < N_DOF {
            self.0 |= 1 << i;
        }
    }
    /// Whether DOF `i` is in the set.
    #[must_use]
    pub fn contains(self, i: usize) -> bool {
        i < N_DOF && self.0 & (1 << i) != 0
    }
    /// Number of DOF in the set.
    #[must_use]
    pub fn count(self) -> u32 {
        self.0.count_ones()
    }
    /// Whether the set is empty.
    #[must_use]
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
    /// The DOF in the set, ascending.
    pub fn iter(self) -> impl Iterator<Item = usize> {
        (0..N_DOF).filter(move |&i| self.contains(i))
    }
}

/// Error unless every angle is finite.
///
/// # Errors
/// [`Error::NonFiniteTarget`] naming the first offending DOF.
pub fn ensure_finite(q: &JointAngles) -> Result<()> {
    match q.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(dof) => Err(Error::NonFiniteTarget {
            dof,
            name: DOF_NAMES[dof],
            value: q[dof],
        }),
    }
}

/// Joint limits of the 9 DOF, radians.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JointLimits {
    /// Lower limit per DOF.
    pub lower: JointAngles,
    /// Upper limit per DOF.
    pub upper: JointAngles,
}

impl JointLimits {
    /// Clamp `q` into the limits; returns the clamped vector and the DOF that were changed.
    ///
    /// # Errors
    /// [`Error::NonFiniteTarget`] if an angle is NaN or infinite (such a target is never
    /// clamped into something sendable: it is refused).
    pub fn clamp(&self, q: &JointAngles) -> Result<(JointAngles, DofMask)> {
        ensure_finite(q)?;
        let mut out = *q;
        let mut mask = DofMask::EMPTY;
        for i in 0..N_DOF {
            let c = q[i].clamp(self.lower[i], self.upper[i]);
            if c != q[i] {
                mask.insert(i);
            }
            out[i] = c;
        }
        Ok((out, mask))
    }

    /// Whether `q` is finite and inside the limits.
    #[must_use]
    pub fn contains(&self, q: &JointAngles) -> bool {
        (0..N_DOF).all(|i| q[i].is_finite() && q[i] >= self.lower[i] && q[i] <= self.upper[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mask_basics() {
        let mut m = DofMask::EMPTY;
        m.insert(3);
        m.insert(8);
        m.insert(42);
        assert_eq!(m.count(), 2);
        assert!(m.contains(3) && m.contains(8) && !m.contains(0));
        assert_eq!(m.iter().collect::<Vec<_>>(), vec![3, 8]);
    }

    #[test]
    fn clamp_reports_changed_dofs_and_refuses_nan() {
        let lim = JointLimits {
            lower: [-1.0; N_DOF],
            upper: [1.0; N_DOF],
        };
        let mut q = [0.0; N_DOF];
        q[2] = 3.0;
        q[5] = -2.0;
        let (c, m) = lim.clamp(&q).unwrap();
        assert_eq!(c[2], 1.0);
        assert_eq!(c[5], -1.0);
        assert_eq!(m.iter().collect::<Vec<_>>(), vec![2, 5]);
        q[4] = f64::NAN;
        assert!(matches!(
            lim.clamp(&q),
            Err(Error::NonFiniteTarget { dof: 4, .. })
        ));
    }
}
