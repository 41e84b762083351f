//! A serial chain from the base frame to a hand: fixed transforms and revolute joints.

use nalgebra::{Isometry3, Point3, SMatrix, Unit, UnitQuaternion, Vector3};
use vocabulary::{Dof, DofMask, Joints, NUM_DOF};

use crate::error::{Error, Result};

/// Most revolute joints a chain may hold (the HOAP-2's hand chains have five: waist and arm).
pub(crate) const MAX_REVOLUTE: usize = 12;

/// One step along a chain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Element {
    /// A fixed transform to the next frame.
    Fixed(Isometry3<f64>),
    /// A rotation by `sign × q[dof]` about `axis` of the current frame (`sign` is −1 where the
    /// chain runs against the joint's own direction, e.g. the waist seen from the pelvis).
    Revolute {
        /// The DOF that drives it.
        dof: Dof,
        /// Its axis in the current frame.
        axis: Unit<Vector3<f64>>,
        /// +1 or −1.
        sign: f64,
    },
}

/// A serial chain: the product of its elements, base frame first.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    elements: Vec<Element>,
    dofs: DofMask,
}

impl Chain {
    /// A chain of `elements`, applied in order from the base frame.
    ///
    /// # Errors
    /// [`Error::Chain`] for a non-finite transform or axis, a sign other than ±1, or more
    /// than 12 revolute joints.
    pub fn new(elements: Vec<Element>) -> Result<Self> {
        let mut dofs = DofMask::EMPTY;
        let mut revolute = 0;
        for (index, e) in elements.iter().enumerate() {
            match e {
                Element::Fixed(t) => {
                    let finite = t.translation.vector.iter().all(|v| v.is_finite())
                        && t.rotation.coords.iter().all(|v| v.is_finite());
                    if !finite {
                        return Err(Error::Chain {
                            index,
                            reason: "the transform is not finite",
                        });
                    }
                }
                Element::Revolute { dof, axis, sign } => {
                    if !axis.iter().all(|v| v.is_finite()) {
                        return Err(Error::Chain {
                            index,
                            reason: "the axis is not finite",
                        });
                    }
                    if *sign != 1.0 && *sign != -1.0 {
                        return Err(Error::Chain {
                            index,
                            reason: "the sign must be +1 or -1",
                        });
                    }
                    revolute += 1;
                    if revolute > MAX_REVOLUTE {
                        return Err(Error::Chain {
                            index,
                            reason: "more than 12 revolute joints",
                        });
                    }
                    dofs.insert(*dof);
                }
            }
        }
        Ok(Self { elements, dofs })
    }

    /// The DOF that move the chain's end.
    #[must_use]
    pub fn dofs(&self) -> DofMask {
        self.dofs
    }

    /// The chain's end frame in the base frame for pose `q`.
    #[must_use]
    pub fn frame(&self, q: &Joints) -> Isometry3<f64> {
        let mut pose = Isometry3::identity();
        for e in &self.elements {
            match e {
                Element::Fixed(t) => pose *= t,
                Element::Revolute { dof, axis, sign } => {
                    pose *= UnitQuaternion::from_axis_angle(axis, sign * q[dof.index()]);
                }
            }
        }
        pose
    }

    /// Point `local` of the end frame, in the base frame.
    #[must_use]
    pub fn point(&self, q: &Joints, local: &Point3<f64>) -> Point3<f64> {
        self.frame(q) * local
    }

    /// Point `local` of the end frame in the base frame, and its exact Jacobian
    /// ∂p/∂q (3 × 9, zero in the columns of DOF the chain does not hold): for a revolute
    /// joint with axis `a` through `o` (base frame), the column is `sign · a × (p − o)`.
    /// No allocation.
    #[must_use]
    pub fn point_jacobian(
        &self,
        q: &Joints,
        local: &Point3<f64>,
    ) -> (Point3<f64>, SMatrix<f64, 3, NUM_DOF>) {
        let mut pose = Isometry3::identity();
        let mut joints = [(0usize, Vector3::zeros(), Point3::origin(), 0.0); MAX_REVOLUTE];
        let mut n = 0;
        for e in &self.elements {
            match e {
                Element::Fixed(t) => pose *= t,
                Element::Revolute { dof, axis, sign } => {
                    let a = pose.rotation * axis.into_inner();
                    joints[n] = (dof.index(), a, Point3::from(pose.translation.vector), *sign);
                    n += 1;
                    pose *= UnitQuaternion::from_axis_angle(axis, sign * q[dof.index()]);
                }
            }
        }
        let p = pose * local;
        let mut jac = SMatrix::<f64, 3, NUM_DOF>::zeros();
        for &(dof, a, o, sign) in &joints[..n] {
            let col = a.cross(&(p - o)) * sign;
            for r in 0..3 {
                jac[(r, dof)] += col[r];
            }
        }
        (p, jac)
    }

    /// The end frame's rotation in the base frame and its angular Jacobian (3 × 9): a small
    /// change `dq` turns the end frame by the rotation vector `J dq` (base frame); for a
    /// revolute joint with axis `a` (base frame) the column is `sign · a`. No allocation.
    #[must_use]
    pub fn rotation_jacobian(&self, q: &Joints) -> (UnitQuaternion<f64>, SMatrix<f64, 3, NUM_DOF>) {
        let mut pose = Isometry3::identity();
        let mut jac = SMatrix::<f64, 3, NUM_DOF>::zeros();
        for e in &self.elements {
            match e {
                Element::Fixed(t) => pose *= t,
                Element::Revolute { dof, axis, sign } => {
                    let a = pose.rotation * axis.into_inner() * *sign;
                    for r in 0..3 {
                        jac[(r, dof.index())] += a[r];
                    }
                    pose *= UnitQuaternion::from_axis_angle(axis, sign * q[dof.index()]);
                }
            }
        }
        (pose.rotation, jac)
    }
}

#[cfg(test)]
mod rotation_tests {
    use super::*;

    /// The angular Jacobian against central differences of the end frame's rotation.
    #[test]
    fn the_angular_jacobian_is_exact() {
        let chain = tests::chain();
        for k in 0..10 {
            let q: Joints = std::array::from_fn(|i| ((k * 9 + i) as f64 * 0.41).sin());
            let (r, jac) = chain.rotation_jacobian(&q);
            assert!((r.angle_to(&chain.frame(&q).rotation)) < 1e-12);
            let h = 1e-6;
            for c in 0..NUM_DOF {
                let (mut qp, mut qm) = (q, q);
                qp[c] += h;
                qm[c] -= h;
                let rp = chain.frame(&qp).rotation;
                let rm = chain.frame(&qm).rotation;
                let w = (rp * rm.inverse()).scaled_axis() / (2.0 * h);
                for row in 0..3 {
                    assert!((w[row] - jac[(row, c)]).abs() < 1e-6, "dof {c} row {row}");
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    /// A spatial 3-DOF chain with a reversed joint, offsets and tilted axes.
    pub(super) fn chain() -> Chain {
        Chain::new(vec![
            Element::Revolute {
                dof: Dof::WaistPitch,
                axis: Vector3::y_axis(),
                sign: -1.0,
            },
            Element::Fixed(Isometry3::new(
                Vector3::new(0.02, 0.09, 0.1),
                Vector3::new(0.1, 0.0, 0.2),
            )),
            Element::Revolute {
                dof: Dof::LeftShoulderPitch,
                axis: Vector3::y_axis(),
                sign: 1.0,
            },
            Element::Revolute {
                dof: Dof::LeftShoulderRoll,
                axis: Unit::new_normalize(Vector3::new(0.0, 0.3, 1.0)),
                sign: 1.0,
            },
            Element::Fixed(Isometry3::translation(0.0, 0.0, -0.11)),
            Element::Revolute {
                dof: Dof::LeftElbow,
                axis: Vector3::y_axis(),
                sign: 1.0,
            },
            Element::Fixed(Isometry3::translation(0.0, 0.0, -0.12)),
        ])
        .unwrap()
    }

    #[test]
    fn a_planar_arm_has_its_textbook_position_and_jacobian() {
        let z = Vector3::z_axis();
        let c = Chain::new(vec![
            Element::Revolute {
                dof: Dof::LeftShoulderPitch,
                axis: z,
                sign: 1.0,
            },
            Element::Fixed(Isometry3::translation(0.3, 0.0, 0.0)),
            Element::Revolute {
                dof: Dof::LeftElbow,
                axis: z,
                sign: 1.0,
            },
            Element::Fixed(Isometry3::translation(0.2, 0.0, 0.0)),
        ])
        .unwrap();
        let mut q = [0.0; NUM_DOF];
        let (t1, t2) = (0.4, -0.7);
        q[1] = t1;
        q[4] = t2;
        let (p, j) = c.point_jacobian(&q, &Point3::origin());
        let (l1, l2) = (0.3, 0.2);
        assert_relative_eq!(p.x, l1 * t1.cos() + l2 * (t1 + t2).cos(), epsilon = 1e-12);
        assert_relative_eq!(p.y, l1 * t1.sin() + l2 * (t1 + t2).sin(), epsilon = 1e-12);
        assert_relative_eq!(
            j[(0, 1)],
            -l1 * t1.sin() - l2 * (t1 + t2).sin(),
            epsilon = 1e-12
        );
        assert_relative_eq!(j[(1, 4)], l2 * (t1 + t2).cos(), epsilon = 1e-12);
        assert_eq!(j.column(0).norm(), 0.0, "the waist is not in this chain");
        assert_eq!(c.dofs().count(), 2);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// The exact Jacobian equals central differences of the forward kinematics.
        #[test]
        fn the_jacobian_is_the_derivative(qs in prop::array::uniform9(-1.5f64..1.5)) {
            let c = chain();
            let local = Point3::new(0.01, -0.02, 0.03);
            let (p, j) = c.point_jacobian(&qs, &local);
            prop_assert!((p - c.point(&qs, &local)).norm() < 1e-12);
            let h = 1e-6;
            for d in 0..NUM_DOF {
                let (mut a, mut b) = (qs, qs);
                a[d] += h;
                b[d] -= h;
                let num = (c.point(&a, &local) - c.point(&b, &local)) / (2.0 * h);
                for r in 0..3 {
                    prop_assert!((num[r] - j[(r, d)]).abs() < 1e-7, "dof {} row {}", d, r);
                }
            }
        }
    }

    #[test]
    fn bad_chains_are_refused_with_their_element() {
        let bad = Chain::new(vec![
            Element::Fixed(Isometry3::identity()),
            Element::Revolute {
                dof: Dof::LeftElbow,
                axis: Vector3::y_axis(),
                sign: 2.0,
            },
        ]);
        assert_eq!(
            bad.unwrap_err(),
            Error::Chain {
                index: 1,
                reason: "the sign must be +1 or -1"
            }
        );
        let nan = Chain::new(vec![Element::Fixed(Isometry3::translation(
            f64::NAN,
            0.0,
            0.0,
        ))]);
        assert!(matches!(nan, Err(Error::Chain { index: 0, .. })));
    }
}
