//! The robot's 9 degrees of freedom (DESIGN.md order) and sets of them.

use crate::error::NonFinite;

/// Number of robot DOF used (paper §II-A: "a total of 9 degrees of freedom").
pub const NUM_DOF: usize = 9;

/// A robot joint-angle vector in [`Dof`] order, radians.
pub type Joints = [f64; NUM_DOF];

/// The robot DOF, in the order of every 9-vector of this workspace (DESIGN.md).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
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

    /// The left arm: shoulder pitch, roll, upper-arm twist, elbow.
    pub const LEFT_ARM: [Dof; 4] = [
        Dof::LeftShoulderPitch,
        Dof::LeftShoulderRoll,
        Dof::LeftUpperArmTwist,
        Dof::LeftElbow,
    ];

    /// The right arm: shoulder pitch, roll, upper-arm twist, elbow.
    pub const RIGHT_ARM: [Dof; 4] = [
        Dof::RightShoulderPitch,
        Dof::RightShoulderRoll,
        Dof::RightUpperArmTwist,
        Dof::RightElbow,
    ];

    /// Index into a [`Joints`] vector.
    #[must_use]
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The DOF at index `i`, `None` if `i >= NUM_DOF`.
    #[must_use]
    pub const fn from_index(i: usize) -> Option<Dof> {
        if i < NUM_DOF { Some(Dof::ALL[i]) } else { None }
    }

    /// The snake_case name, which is also the joint's name in the URDF and the CSV headers.
    #[must_use]
    pub const fn name(self) -> &'static str {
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

    /// The DOF called `name` (see [`Dof::name`]).
    #[must_use]
    pub fn from_name(name: &str) -> Option<Dof> {
        Dof::ALL.into_iter().find(|d| d.name() == name)
    }
}

impl std::fmt::Display for Dof {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Error unless every angle of `q` is finite.
///
/// # Errors
/// [`NonFinite`] naming the first DOF that is NaN or infinite.
pub fn ensure_finite(q: &Joints) -> Result<(), NonFinite> {
    match q.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(NonFinite {
            dof: Dof::ALL[i],
            value: q[i],
        }),
    }
}

/// A set of DOF, e.g. those clamped in one command. Serialized as its bits (bit `i` = DOF
/// `i`), which is also the `clamped` column of the retargeting CSV.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
pub struct DofMask(u16);

impl DofMask {
    /// The empty set.
    pub const EMPTY: DofMask = DofMask(0);
    /// Every DOF.
    pub const ALL: DofMask = DofMask((1 << NUM_DOF) - 1);

    /// The set whose bit `i` is set for DOF `i`; bits at or above [`NUM_DOF`] are dropped.
    #[must_use]
    pub const fn from_bits(bits: u16) -> DofMask {
        DofMask(bits & DofMask::ALL.0)
    }
    /// Add `dof`.
    pub fn insert(&mut self, dof: Dof) {
        self.0 |= 1 << dof.index();
    }
    /// Whether `dof` is in the set.
    #[must_use]
    pub const fn contains(self, dof: Dof) -> bool {
        self.0 & (1 << dof.index()) != 0
    }
    /// Number of DOF in the set.
    #[must_use]
    pub const fn count(self) -> u32 {
        self.0.count_ones()
    }
    /// Whether the set is empty.
    #[must_use]
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }
    /// Bit `i` set ⇔ DOF `i` in the set.
    #[must_use]
    pub const fn bits(self) -> u16 {
        self.0
    }
    /// The DOF in the set, in [`Dof`] order.
    pub fn iter(self) -> impl Iterator<Item = Dof> {
        Dof::ALL.into_iter().filter(move |&d| self.contains(d))
    }
}

impl std::ops::BitOr for DofMask {
    type Output = DofMask;
    fn bitor(self, rhs: DofMask) -> DofMask {
        DofMask(self.0 | rhs.0)
    }
}

impl std::ops::BitOrAssign for DofMask {
    fn bitor_assign(&mut self, rhs: DofMask) {
        self.0 |= rhs.0;
    }
}

impl FromIterator<Dof> for DofMask {
    fn from_iter<I: IntoIterator<Item = Dof>>(iter: I) -> Self {
        let mut m = DofMask::EMPTY;
        for d in iter {
            m.insert(d);
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dof_order_and_names_match_design() {
        for (i, d) in Dof::ALL.iter().enumerate() {
            assert_eq!(d.index(), i);
            assert_eq!(Dof::from_index(i), Some(*d));
            assert_eq!(Dof::from_name(d.name()), Some(*d));
        }
        assert_eq!(Dof::from_index(NUM_DOF), None);
        assert_eq!(Dof::from_name("l_knee"), None);
        assert_eq!(Dof::LeftElbow.name(), "l_elbow");
        assert_eq!(Dof::LEFT_ARM.map(Dof::index), [1, 2, 3, 4]);
        assert_eq!(Dof::RIGHT_ARM.map(Dof::index), [5, 6, 7, 8]);
    }

    #[test]
    fn mask_set_operations() {
        let mut m = DofMask::EMPTY;
        assert!(m.is_empty());
        m.insert(Dof::LeftShoulderRoll);
        m.insert(Dof::RightElbow);
        m.insert(Dof::RightElbow);
        assert_eq!(m.count(), 2);
        assert!(m.contains(Dof::LeftShoulderRoll) && !m.contains(Dof::WaistPitch));
        assert_eq!(
            m.iter().collect::<Vec<_>>(),
            vec![Dof::LeftShoulderRoll, Dof::RightElbow]
        );
        assert_eq!(m.bits(), 0b1_0000_0100);
        assert_eq!(DofMask::from_bits(0xffff), DofMask::ALL);
        assert_eq!(DofMask::ALL.count(), 9);
        let both: DofMask = [Dof::WaistPitch, Dof::LeftElbow].into_iter().collect();
        assert_eq!((both | m).count(), 4);
    }

    #[test]
    fn the_first_non_finite_angle_is_named() {
        let mut q = [0.0; NUM_DOF];
        assert!(ensure_finite(&q).is_ok());
        q[4] = f64::NAN;
        q[6] = f64::INFINITY;
        let e = ensure_finite(&q).unwrap_err();
        assert_eq!(e.dof, Dof::LeftElbow);
        assert_eq!(e.to_string(), "DOF 4 (l_elbow): value NaN is not finite");
    }
}
