//! The robot's 9 degrees of freedom (DESIGN.md order), joint limits and DOF masks.

use crate::error::{Error, Result};

/// Number of robot DOF used (paper §II-A: "a total of 9 degrees of freedom").
pub const NUM_DOF: usize = 9;

/// A robot joint angle vector in [`Dof`] order, radians.
pub type Joints = [f64; NUM_DOF];

/// The robot DOF, in the order of every 9-vector of this workspace (DESIGN.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[repr(u8)]
pub enum Dof {
    /// Waist pitch; positive bends the torso forward.
    WaistPitch = 0,
    /// Left shoulder pitch (about y); +π/2 hangs the arm down, −π/2 raises it.
    LeftShoulderPitch = 1,
    /// Left shoulder roll (about z); positive swings the arm out to the left.
    LeftShoulderRoll = 2,
    /// Left upper-arm twist (about the arm, x).
    LeftUpperArmTwist = 3,
    /// Left elbow (about y); negative flexes.
    LeftElbow = 4,
    /// Right shoulder pitch.
    RightShoulderPitch = 5,
    /// Right shoulder roll; negative swings the arm out to the right.
    RightShoulderRoll = 6,
    /// Right upper-arm twist.
    RightUpperArmTwist = 7,
    /// Right elbow; negative flexes.
    RightElbow = 8,
}

impl Dof {
    /// All DOF in order.
    pub const ALL: [Dof; NUM_DOF] = [
        Dof::WaistPitch,
        Dof::LeftShoulderPitch,
        Dof::LeftShoulderRoll,
        Dof::LeftUpperArmTwist,
        Dof::LeftElbow,
        Dof::RightShoulderPitch,
        Dof::RightShoulderRoll,
        Dof::RightUpperArmTwist,
        Dof::RightElbow,
    ];

    /// Index into a [`Joints`] vector.
    #[must_use]
    pub fn index(self) -> usize {
        self as usize
    }

    /// A snake_case name, e.g. for CSV headers.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Dof::WaistPitch => "waist_pitch",
            Dof::LeftShoulderPitch => "l_shoulder_pitch",
            Dof::LeftShoulderRoll => "l_shoulder_roll",
            Dof::LeftUpperArmTwist => "l_upper_arm_twist",
            Dof::LeftElbow => "l_elbow",
            Dof::RightShoulderPitch => "r_shoulder_pitch",
            Dof::RightShoulderRoll => "r_shoulder_roll",
            Dof::RightUpperArmTwist => "r_upper_arm_twist",
            Dof::RightElbow => "r_elbow",
        }
    }
}

/// A set of DOF, e.g. those clamped in one frame.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
pub struct DofMask(u16);

impl DofMask {
    /// The empty set.
    pub const EMPTY: DofMask = DofMask(0);

    /// Add DOF index `i` (ignored if `i >= NUM_DOF`).
    pub fn insert(&mut self, i: usize) {
        if i < NUM_DOF {
            self.0 |= 1 << i;
        }
    }
    /// Whether DOF index `i` is in the set.
    #[must_use]
    pub fn contains(self, i: usize) -> bool {
        i < NUM_DOF && self.0 & (1 << i) != 0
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
    /// Bit `i` set ⇔ DOF `i` in the set.
    #[must_use]
    pub fn bits(self) -> u16 {
        self.0
    }
    /// The DOF indices in the set, ascending.
    pub fn iter(self) -> impl Iterator<Item = usize> {
        (0..NUM_DOF).filter(move |&i| self.contains(i))
    }
}

impl std::ops::BitOr for DofMask {
    type Output = DofMask;
    fn bitor(self, rhs: DofMask) -> DofMask {
        DofMask(self.0 | rhs.0)
    }
}

/// Lower and upper joint limits, radians, in [`Dof`] order.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "LimitsRepr", into = "LimitsRepr")]
pub struct JointLimits {
    lower: Joints,
    upper: Joints,
}

#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct LimitsRepr {
    lower_rad: Joints,
    upper_rad: Joints,
}

impl TryFrom<LimitsRepr> for JointLimits {
    type Error = Error;
    fn try_from(r: LimitsRepr) -> Result<Self> {
        JointLimits::new(r.lower_rad, r.upper_rad)
    }
}

impl From<JointLimits> for LimitsRepr {
    fn from(l: JointLimits) -> Self {
        LimitsRepr {
            lower_rad: l.lower,
            upper_rad: l.upper,
        }
    }
}

impl JointLimits {
    /// The HOAP-2 limits of DESIGN.md.
    // The waist's upper limit is the table's 1.5708 rad (90°), not π/2 itself.
    #[allow(clippy::approx_constant)]
    pub const HOAP2: JointLimits = JointLimits {
        lower: [
            -0.0175, -1.5882, -0.0175, -1.5882, -2.0071, -1.5882, -1.6755, -1.5882, -2.0071,
        ],
        upper: [
            1.5708, 2.6354, 1.6755, 1.5882, 0.01745, 2.6354, 0.0175, 1.5882, 0.01745,
        ],
    };

    /// Limits from lower and upper bounds.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if a bound is not finite or `lower > upper`.
    pub fn new(lower: Joints, upper: Joints) -> Result<Self> {
        for i in 0..NUM_DOF {
            if !(lower[i].is_finite() && upper[i].is_finite() && lower[i] <= upper[i]) {
                return Err(Error::InvalidParameter {
                    what: "joint limits",
                    reason: format!(
                        "DOF {i} ({}): [{}, {}] is not a finite interval",
                        Dof::ALL[i].name(),
                        lower[i],
                        upper[i]
                    ),
                });
            }
        }
        Ok(Self { lower, upper })
    }
    /// Lower bounds.
    #[must_use]
    pub fn lower(&self) -> &Joints {
        &self.lower
    }
    /// Upper bounds.
    #[must_use]
    pub fn upper(&self) -> &Joints {
        &self.upper
    }
    /// Clamp `q` in place to the limits; returns the DOF that were outside.
    pub fn clamp(&self, q: &mut Joints) -> DofMask {
        let mut m = DofMask::EMPTY;
        for (i, v) in q.iter_mut().enumerate() {
            let c = v.clamp(self.lower[i], self.upper[i]);
            if c != *v {
                m.insert(i);
                *v = c;
            }
        }
        m
    }
    /// Whether every DOF of `q` is within the limits.
    #[must_use]
    pub fn contains(&self, q: &Joints) -> bool {
        (0..NUM_DOF).all(|i| q[i] >= self.lower[i] && q[i] <= self.upper[i])
    }
}

impl Default for JointLimits {
    fn default() -> Self {
        Self::HOAP2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dof_order_matches_design() {
        for (i, d) in Dof::ALL.iter().enumerate() {
            assert_eq!(d.index(), i);
        }
        assert_eq!(Dof::LeftElbow.name(), "l_elbow");
    }

    #[test]
    fn mask_set_operations() {
        let mut m = DofMask::EMPTY;
        assert!(m.is_empty());
        m.insert(2);
        m.insert(8);
        m.insert(9); // out of range: ignored
        assert_eq!(m.count(), 2);
        assert!(m.contains(2) && m.contains(8) && !m.contains(9));
        assert_eq!(m.iter().collect::<Vec<_>>(), vec![2, 8]);
        assert_eq!(m.bits(), 0b1_0000_0100);
    }

    #[test]
    fn clamp_reports_clamped_dofs() {
        let l = JointLimits::HOAP2;
        let mut q = [0.0; NUM_DOF];
        q[0] = -0.5; // waist below −1°
        q[4] = 0.5; // left elbow hyper-extended
        let m = l.clamp(&mut q);
        assert_eq!(m.iter().collect::<Vec<_>>(), vec![0, 4]);
        assert_eq!(q[0], -0.0175);
        assert_eq!(q[4], 0.01745);
        assert!(l.contains(&q));
    }

    #[test]
    fn limits_are_validated_and_roundtrip_json() {
        let mut lo = *JointLimits::HOAP2.lower();
        lo[3] = 5.0;
        assert!(JointLimits::new(lo, *JointLimits::HOAP2.upper()).is_err());
        let s = serde_json::to_string(&JointLimits::HOAP2).unwrap();
        assert!(s.contains("lower_rad"));
        let back: JointLimits = serde_json::from_str(&s).unwrap();
        assert_eq!(back, JointLimits::HOAP2);
        let bad = s.replace("1.5708", "-9.0");
        assert!(serde_json::from_str::<JointLimits>(&bad).is_err());
    }
}
