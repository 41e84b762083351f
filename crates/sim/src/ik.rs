//! A small damped-least-squares inverse kinematics for positioning points of the hands,
//! used to script the teacher's demonstrations (its keyframes are hand positions relative
//! to its box, turned into joint angles here).

use nalgebra::{DMatrix, DVector, Point3, Vector3};

use crate::error::Result;
use crate::model::{LinkId, RobotModel};
use vocabulary::{Joints, NUM_DOF, ensure_finite};

/// One position goal: the point `local` of link `link` should be at `target` (base frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Goal {
    pub(crate) link: LinkId,
    pub(crate) local: Point3<f64>,
    pub(crate) target: Point3<f64>,
}

/// Solve for the pose nearest to `reference` (weighted by `regularization`) that puts
/// every goal's point on its target, moving only the DOF with `free[i]`, within the joint
/// limits. Returns the pose and the largest remaining position error, metres.
pub(crate) fn solve(
    model: &RobotModel,
    start: &Joints,
    reference: &Joints,
    goals: &[Goal],
    free: &[bool; NUM_DOF],
    regularization: f64,
) -> Result<(Joints, f64)> {
    ensure_finite(start)?;
    ensure_finite(reference)?;
    let lim = model.limits();
    let (mut q, _) = lim.clamp(start)?;
    let cols: Vec<usize> = (0..NUM_DOF).filter(|&i| free[i]).collect();
    let residual = |q: &Joints| -> DVector<f64> {
        let fk = model.forward_kinematics(q);
        let mut r = DVector::zeros(3 * goals.len());
        for (k, g) in goals.iter().enumerate() {
            let p = fk[g.link.index()] * g.local;
            let e: Vector3<f64> = g.target - p;
            r.fixed_rows_mut::<3>(3 * k).copy_from(&e);
        }
        r
    };
    let lambda = 1e-4;
    // DOF pinned at a limit that the last step pushed beyond (projected out next time).
    let mut pinned = [false; NUM_DOF];
    for _ in 0..300 {
        let r = residual(&q);
        if r.amax() < 1e-5 {
            break;
        }
        let active: Vec<usize> = cols.iter().copied().filter(|&i| !pinned[i]).collect();
        if active.is_empty() {
            break;
        }
        let mut jac = DMatrix::zeros(3 * goals.len(), active.len());
        let h = 1e-6;
        for (c, &i) in active.iter().enumerate() {
            let mut qp = q;
            qp[i] += h;
            let rp = residual(&qp);
            // r = target − p, so ∂p/∂q = −∂r/∂q.
            jac.set_column(c, &((&r - rp) / h));
        }
        // (JᵀJ + (λ + μ) I) dq = Jᵀ r − μ (q − q_ref)
        let mu = regularization;
        let mut lhs = jac.transpose() * &jac;
        for c in 0..active.len() {
            lhs[(c, c)] += lambda + mu;
        }
        let mut rhs = jac.transpose() * &r;
        for (c, &i) in active.iter().enumerate() {
            rhs[c] -= mu * (q[i] - reference[i]);
        }
        let Some(dq) = lhs.lu().solve(&rhs) else {
            break;
        };
        let step = dq.amax();
        let scale = if step > 0.2 { 0.2 / step } else { 1.0 };
        pinned = [false; NUM_DOF];
        for (c, &i) in active.iter().enumerate() {
            let v = q[i] + scale * dq[c];
            if v <= lim.lower()[i] || v >= lim.upper()[i] {
                pinned[i] = true;
            }
            q[i] = v.clamp(lim.lower()[i], lim.upper()[i]);
        }
        if step < 1e-9 {
            break;
        }
    }
    let err = residual(&q)
        .as_slice()
        .chunks(3)
        .map(|c| (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt())
        .fold(0.0, f64::max);
    Ok((q, err))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reaches_a_reachable_point() {
        let m = RobotModel::from_urdf_file(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../assets/hoap2.urdf"
        ))
        .unwrap();
        let rest = [0.0, 1.57, 0.17, 0.0, -0.44, 1.57, -0.17, 0.0, -0.44];
        // A target made by FK from a pose within limits is reachable by construction.
        let pose = [0.0, 1.57, 0.17, 0.0, -0.44, 0.5, -0.3, -0.8, -0.9];
        let target = m.forward_kinematics(&pose)[LinkId::RHand.index()] * Point3::origin();
        let goal = Goal {
            link: LinkId::RHand,
            local: Point3::origin(),
            target,
        };
        let mut free = [false; NUM_DOF];
        for d in vocabulary::Dof::RIGHT_ARM {
            let i = d.index();
            free[i] = true;
        }
        let (q, err) = solve(&m, &rest, &rest, &[goal], &free, 1e-6).unwrap();
        assert!(err < 1e-3, "{err}");
        assert!(m.limits().contains(&q));
        assert_eq!(&q[..5], &rest[..5], "left arm and waist untouched");
    }
}
