//! Joint limits of the 9 DOF.

use crate::dof::{Dof, DofMask, Joints, NUM_DOF, ensure_finite};
use crate::error::{Error, NonFinite, Result};

/// Lower and upper joint limits, radians, in [`Dof`] order. Serialized as
/// `{"lower_rad": [9], "upper_rad": [9]}`, validated on the way in.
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
    /// The HOAP-2 limits of DESIGN.md's table; `assets/hoap2.urdf` has the same numbers
    /// (the simulator's test `urdf_limits_are_the_design_table` keeps them equal).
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
    /// [`Error::Limits`] naming the first DOF whose bounds are not finite or `lower > upper`.
    pub fn new(lower: Joints, upper: Joints) -> Result<Self> {
        for d in Dof::ALL {
            let (lo, hi) = (lower[d.index()], upper[d.index()]);
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(Error::Limits {
                    dof: d,
                    lower: lo,
                    upper: hi,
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
    /// `q` clamped into the limits, and the DOF that had to be changed.
    ///
    /// # Errors
    /// [`NonFinite`] if an angle is NaN or infinite: such a target is refused, never clamped
    /// into something sendable.
    pub fn clamp(&self, q: &Joints) -> Result<(Joints, DofMask), NonFinite> {
        ensure_finite(q)?;
        let mut out = *q;
        let mut mask = DofMask::EMPTY;
        for d in Dof::ALL {
            let i = d.index();
            let c = q[i].clamp(self.lower[i], self.upper[i]);
            if c != q[i] {
                mask.insert(d);
            }
            out[i] = c;
        }
        Ok((out, mask))
    }
    /// Angle `v` of DOF `dof` clamped into its limits (NaN stays NaN).
    #[must_use]
    pub fn clamp_one(&self, dof: Dof, v: f64) -> f64 {
        v.clamp(self.lower[dof.index()], self.upper[dof.index()])
    }
    /// Whether every DOF of `q` is finite and within the limits.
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
    fn clamp_reports_clamped_dofs_and_refuses_non_finite() {
        let l = JointLimits::HOAP2;
        let mut q = [0.0; NUM_DOF];
        q[0] = -0.5; // waist below −1°
        q[4] = 0.5; // left elbow hyper-extended
        let (c, m) = l.clamp(&q).unwrap();
        assert_eq!(
            m.iter().collect::<Vec<_>>(),
            vec![Dof::WaistPitch, Dof::LeftElbow]
        );
        assert_eq!(c[0], -0.0175);
        assert_eq!(c[4], 0.01745);
        assert!(l.contains(&c) && !l.contains(&q));
        q[2] = f64::NAN;
        assert_eq!(l.clamp(&q).unwrap_err().dof, Dof::LeftShoulderRoll);
        assert!(!l.contains(&q));
        assert_eq!(l.clamp_one(Dof::LeftElbow, 1.0), 0.01745);
    }

    #[test]
    fn limits_are_validated_and_roundtrip_json() {
        let mut lo = *JointLimits::HOAP2.lower();
        lo[3] = 5.0;
        let e = JointLimits::new(lo, *JointLimits::HOAP2.upper()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "joint limits of DOF 3 (l_upper_arm_twist): [5, 1.5882] is not a finite interval"
        );
        let s = serde_json::to_string(&JointLimits::HOAP2).unwrap();
        assert!(s.contains("lower_rad"));
        let back: JointLimits = serde_json::from_str(&s).unwrap();
        assert_eq!(back, JointLimits::HOAP2);
        let bad = s.replace("1.5708", "-9.0");
        assert!(serde_json::from_str::<JointLimits>(&bad).is_err());
    }
}
