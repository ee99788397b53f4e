//! Jacobian pseudo-inverse IK for a two-bone chain (hip, knee, ankle) with a null-space term
//! toward a reference pose (paper §4.2):
//!
//! ```text
//! Δθ = J⁺ Δx + (I − J⁺ J) Δz,   J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹   (damped near singularities)
//! ```
//! θ are small world-axis rotations of the hip and the knee (6 unknowns), Δx the offset of the
//! ankle from the goal, Δz the rotation that takes each joint back to the reference (the
//! transferred pose), so the solution stays as close to the transferred pose as the constraint
//! allows and the knee keeps bending the way it did.
//!
//! Works in world space on the chain alone; returns corrected local rotations for the hip and
//! the knee. The ankle's local rotation is recomputed so the foot keeps its world orientation.

use glam::{Mat3, Quat, Vec3};

/// A two-bone chain in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBoneChain {
    /// World rotation of the hip's parent.
    pub parent_rot: Quat,
    /// World position of the hip's parent.
    pub parent_pos: Vec3,
    /// World scale of the hip's parent (uniform).
    pub parent_scale: f32,
    /// Local translations (parent units) of hip, knee and ankle.
    pub translations: [Vec3; 3],
    /// Local scales (uniform) of hip and knee.
    pub scales: [f32; 2],
}

/// Input of one solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBoneIk {
    /// The chain.
    pub chain: TwoBoneChain,
    /// Local rotations of hip and knee to start from.
    pub start: [Quat; 2],
    /// Local rotations of hip and knee of the reference pose (null-space target).
    pub reference: [Quat; 2],
    /// Where the ankle should be (world).
    pub goal: Vec3,
    /// Iterations (10–20 is plenty).
    pub iterations: usize,
    /// Stop when closer than this (world units).
    pub tolerance: f32,
}

/// Output of one solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBoneSolution {
    /// New local rotations of hip and knee.
    pub rotations: [Quat; 2],
    /// Distance from the ankle to the goal after solving.
    pub error: f32,
    /// Whether the goal was within reach (if not, the leg points at it, nearly straight).
    pub reached: bool,
}

/// World positions of hip, knee and ankle, and world rotations of hip and knee.
#[must_use]
pub fn chain_fk(c: &TwoBoneChain, rot: [Quat; 2]) -> ([Vec3; 3], [Quat; 2]) {
    let hip_pos = c.parent_pos + c.parent_rot * (c.translations[0] * c.parent_scale);
    let hip_rot = c.parent_rot * rot[0];
    let s_hip = c.parent_scale * c.scales[0];
    let knee_pos = hip_pos + hip_rot * (c.translations[1] * s_hip);
    let knee_rot = hip_rot * rot[1];
    let s_knee = s_hip * c.scales[1];
    let ankle_pos = knee_pos + knee_rot * (c.translations[2] * s_knee);
    ([hip_pos, knee_pos, ankle_pos], [hip_rot, knee_rot])
}

/// Rotation vector (axis × angle) of a unit quaternion, shortest way.
fn log(q: Quat) -> Vec3 {
    let q = if q.w < 0.0 { -q } else { q };
    let v = Vec3::new(q.x, q.y, q.z);
    let s = v.length();
    if s < 1e-9 { v * 2.0 } else { v / s * 2.0 * s.atan2(q.w) }
}

fn exp(v: Vec3) -> Quat {
    let a = v.length();
    if a < 1e-12 { Quat::IDENTITY } else { Quat::from_axis_angle(v / a, a) }
}

/// Solves the chain. Never fails: an unreachable goal gives the closest pose and `reached: false`.
#[must_use]
pub fn solve(ik: &TwoBoneIk) -> TwoBoneSolution {
    let c = &ik.chain;
    let mut rot = ik.start;
    let (p0, _) = chain_fk(c, rot);
    let upper = p0[0].distance(p0[1]);
    let lower = p0[1].distance(p0[2]);
    let reach = upper + lower;
    // Out of reach: aim at the goal's direction at 99.9 % of the reach.
    let to_goal = ik.goal - p0[0];
    let reachable = to_goal.length() <= reach * 0.999;
    let goal = if reachable || to_goal.length() < 1e-9 { ik.goal } else { p0[0] + to_goal.normalize() * reach * 0.999 };
    for it in 0..ik.iterations {
        let (p, wr) = chain_fk(c, rot);
        let e = goal - p[2];
        if e.length() < ik.tolerance {
            break;
        }
        // Damping shrinks with the error, so the last steps converge exactly; the damped
        // pseudo-inverse's null space leaks a little into the task, so the pull toward the
        // reference is left out of the final third of the iterations.
        let lambda = reach * 0.05 * (e.length() / (0.1 * reach)).min(1.0);
        let null_gain = if it * 3 < ik.iterations * 2 { 0.3 } else { 0.0 };
        // Jacobian columns: world axes at hip and knee.
        let mut cols = [Vec3::ZERO; 6];
        for (i, joint) in [p[0], p[1]].iter().enumerate() {
            let r = p[2] - *joint;
            cols[i * 3] = Vec3::X.cross(r);
            cols[i * 3 + 1] = Vec3::Y.cross(r);
            cols[i * 3 + 2] = Vec3::Z.cross(r);
        }
        // J Jᵀ + λ² I (3x3), then J⁺ e = Jᵀ (J Jᵀ + λ² I)⁻¹ e.
        let mut jjt = Mat3::from_diagonal(Vec3::splat(lambda * lambda));
        for col in &cols {
            jjt += Mat3::from_cols(*col * col.x, *col * col.y, *col * col.z);
        }
        let inv = jjt.inverse();
        if !inv.is_finite() {
            break;
        }
        let y = inv * e;
        let mut d = [0.0f32; 6];
        for k in 0..6 {
            d[k] = cols[k].dot(y);
        }
        // Null space: Δz toward the reference world rotations, projected with (I − J⁺J).
        let (_, ref_wr) = chain_fk(c, ik.reference);
        let mut z = [0.0f32; 6];
        for i in 0..2 {
            let v = log(ref_wr[i] * wr[i].inverse()) * null_gain;
            z[i * 3] = v.x;
            z[i * 3 + 1] = v.y;
            z[i * 3 + 2] = v.z;
        }
        // J z, then J⁺ (J z).
        let mut jz = Vec3::ZERO;
        for k in 0..6 {
            jz += cols[k] * z[k];
        }
        let yz = inv * jz;
        for k in 0..6 {
            d[k] += z[k] - cols[k].dot(yz);
        }
        // Apply as world rotations about each joint, converted to local rotations.
        let dh = exp(Vec3::new(d[0], d[1], d[2]));
        let dk = exp(Vec3::new(d[3], d[4], d[5]));
        let hip_world = (dh * wr[0]).normalize();
        let knee_world = (dk * dh * wr[1]).normalize();
        rot[0] = (c.parent_rot.inverse() * hip_world).normalize();
        rot[1] = (hip_world.inverse() * knee_world).normalize();
    }
    let (p, _) = chain_fk(c, rot);
    let error = p[2].distance(ik.goal);
    TwoBoneSolution { rotations: rot, error, reached: reachable && error <= ik.tolerance.max(reach * 1e-4) }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn leg() -> TwoBoneChain {
        TwoBoneChain {
            parent_rot: Quat::IDENTITY,
            parent_pos: Vec3::new(0.0, 1.0, 0.0),
            parent_scale: 1.0,
            translations: [Vec3::new(0.1, 0.0, 0.0), Vec3::new(0.0, -0.45, 0.0), Vec3::new(0.0, -0.45, 0.0)],
            scales: [1.0, 1.0],
        }
    }

    fn knee_forward(c: &TwoBoneChain, r: [Quat; 2]) -> f32 {
        let (p, _) = chain_fk(c, r);
        // Knee ahead (+Z) of the hip-ankle line.
        (p[1] - (p[0] + p[2]) * 0.5).z
    }

    #[test]
    fn reaches_a_reachable_goal() {
        let c = leg();
        let bent = [Quat::from_rotation_x(-0.3), Quat::from_rotation_x(0.6)];
        let goal = Vec3::new(0.15, 0.25, 0.2);
        let s = solve(&TwoBoneIk { chain: c, start: bent, reference: bent, goal, iterations: 60, tolerance: 1e-5 });
        assert!(s.reached, "error {}", s.error);
        assert!(s.error < 1e-4, "error {}", s.error);
        // Limb lengths unchanged by construction; the knee still bends forward.
        assert!(knee_forward(&c, s.rotations) > 0.0);
    }

    #[test]
    fn reports_an_unreachable_goal() {
        let c = leg();
        let start = [Quat::from_rotation_x(-0.2), Quat::from_rotation_x(0.4)];
        let goal = Vec3::new(0.1, -2.0, 0.0);
        let s = solve(&TwoBoneIk { chain: c, start, reference: start, goal, iterations: 60, tolerance: 1e-5 });
        assert!(!s.reached);
        let (p, _) = chain_fk(&c, s.rotations);
        // Points at the goal, nearly straight.
        assert!((p[2] - p[0]).normalize().dot((goal - p[0]).normalize()) > 0.999);
        assert!(s.rotations.iter().all(|q| q.is_finite()));
    }

    #[test]
    fn no_knee_flip_when_the_goal_comes_close() {
        let c = leg();
        let mut r = [Quat::from_rotation_x(-0.2), Quat::from_rotation_x(0.4)];
        // Sweep the goal up toward the hip and back: the knee stays in front the whole way.
        for k in 0..40 {
            let t = k as f32 / 39.0;
            let goal = Vec3::new(0.1, 0.15 + 0.5 * (t * std::f32::consts::PI).sin(), 0.05);
            let s = solve(&TwoBoneIk { chain: c, start: r, reference: r, goal, iterations: 30, tolerance: 1e-5 });
            r = s.rotations;
            assert!(knee_forward(&c, r) > 0.0, "knee flipped at step {k}");
        }
    }

    #[test]
    fn null_space_keeps_the_reference() {
        // Goal already met: the solve must not move the leg.
        let c = leg();
        let r = [Quat::from_rotation_x(-0.3), Quat::from_rotation_x(0.6)];
        let (p, _) = chain_fk(&c, r);
        let s = solve(&TwoBoneIk { chain: c, start: r, reference: r, goal: p[2], iterations: 20, tolerance: 1e-6 });
        assert!(crate::math::quat_angle(s.rotations[0], r[0]) < 1e-4);
        assert!(crate::math::quat_angle(s.rotations[1], r[1]) < 1e-4);
    }
}
