//! Joint limits of the 9 DOF. The numbers come from the robot's URDF (read by the simulator's
//! model); this type has none of its own.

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

#[cfg(test)]
mod tests {
    use super::*;

    /// Limits shaped like the HOAP-2's (waist bends forward only, elbows flex only).
    fn limits() -> JointLimits {
        let mut lo = [-1.5; NUM_DOF];
        let mut hi = [1.5; NUM_DOF];
        lo[0] = -0.0175;
        hi[4] = 0.01745;
        JointLimits::new(lo, hi).unwrap()
    }

    #[test]
    fn clamp_reports_clamped_dofs_and_refuses_non_finite() {
        let l = limits();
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
        let mut lo = *limits().lower();
        lo[3] = 5.0;
        let e = JointLimits::new(lo, *limits().upper()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "joint limits of DOF 3 (l_upper_arm_twist): [5, 1.5] is not a finite interval"
        );
        let s = serde_json::to_string(&limits()).unwrap();
        assert!(s.contains("lower_rad"));
        let back: JointLimits = serde_json::from_str(&s).unwrap();
        assert_eq!(back, limits());
        let bad = s.replace("0.01745", "-9.0");
        assert!(serde_json::from_str::<JointLimits>(&bad).is_err());
    }
}
