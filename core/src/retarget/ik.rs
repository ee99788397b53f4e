//! Two-bone IK (hip, knee, ankle), in two forms.
//!
//! [`solve_analytic`], what foot plants use: closed form, a continuous function of the goal and
//! the reference pose. The knee bends about its hinge (the reference's bend axis, or a given
//! hinge where the reference leg is nearly straight) to the angle the law of cosines gives for a
//! [`soft_distance`] to the goal, then the hip swings the leg onto the goal by the smallest
//! rotation. Near full extension the distance is compressed smoothly rather than clamped, so the
//! knee never snaps straight.
//!
//! [`solve`]: Jacobian pseudo-inverse IK with a null-space term toward a reference pose (paper
//! §4.2), used by the reach controllers:
//!
//! ```text
//! Δθ = J⁺ Δx + (I − J⁺ J) Δz,   J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹   (damped near singularities)
//! ```
//! θ are small world-axis rotations of the hip and the knee (6 unknowns), Δx the offset of the
//! ankle from the goal, Δz the rotation that takes each joint back to the reference (the
//! transferred pose), so the solution stays as close to the transferred pose as the constraint
//! allows and the knee keeps bending the way it did.
//!
//! Both work in world space on the chain alone and return local rotations for the hip and the
//! knee; the caller recomputes the ankle's so the foot keeps its world orientation.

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

/// Where a soft reach starts, as a share of the chain's length: beyond it the distance to the
/// goal is compressed smoothly toward full extension instead of being clamped.
pub const SOFT_REACH: f32 = 0.97;

/// The distance the ankle is placed at for a goal `d` from the hip: `d` up to the soft reach,
/// then an exponential approach to the full `reach` (C¹ where it starts), so the knee never
/// snaps straight as the goal nears the end of the leg's reach; never closer than the chain can
/// fold (`fold`, |upper − lower|).
#[must_use]
pub fn soft_distance(d: f32, reach: f32, fold: f32) -> f32 {
    let s = reach * SOFT_REACH;
    let d = if d > s {
        let span = reach - s;
        s + span * (1.0 - (-(d - s) / span).exp())
    } else {
        d
    };
    d.max(fold + reach * 1e-3)
}

/// Two-bone IK in closed form, a continuous function of the goal and the reference pose: the
/// knee bends about the reference's own bend axis to the angle that puts the ankle at the
/// [`soft_distance`] of the goal, then the hip swings the leg onto the goal by the smallest
/// rotation. Where the reference leg is nearly straight its bend axis is undefined; `lateral`
/// (a world axis to the character's left, as the pelvis carries it) takes over gradually, so the
/// knee keeps bending forward and never flips. Returns local rotations of hip and knee.
#[must_use]
pub fn solve_analytic(c: &TwoBoneChain, reference: [Quat; 2], goal: Vec3, lateral: Vec3) -> TwoBoneSolution {
    let (p, wr) = chain_fk(c, reference);
    let (hip, knee, ankle) = (p[0], p[1], p[2]);
    let (u, w) = (knee - hip, ankle - knee);
    let (a, b) = (u.length(), w.length());
    let to_goal = goal - hip;
    let d = to_goal.length();
    if a < 1e-9 || b < 1e-9 || d < 1e-9 {
        return TwoBoneSolution { rotations: reference, error: ankle.distance(goal), reached: false };
    }
    let reach = a + b;
    let target = soft_distance(d, reach, (a - b).abs());
    // Bend axis: the reference's (|u × w| / ab is the sine of the bend), with the lateral axis
    // as a weak prior that only matters where the leg is nearly straight.
    let e1 = u / a;
    // A reference bent the other way (a knee a little hyperextended) or sideways is taken by
    // its forward share only, so the axis never passes through zero and the knee never flips.
    let prior = (lateral - e1 * lateral.dot(e1)).normalize_or_zero();
    let bend = u.cross(w) / (a * b);
    let agree = (bend.normalize_or_zero().dot(prior) / 0.2).clamp(-1.0, 1.0);
    let mut n = bend * agree + prior * 0.2;
    n -= e1 * n.dot(e1);
    let n = if n.length_squared() > 1e-12 { n.normalize() } else { e1.any_orthonormal_vector() };
    // Knee flexion for the wanted hip-to-ankle distance (law of cosines), shin rotated from the
    // thigh's direction about the bend axis.
    let cos_inner = ((a * a + b * b - target * target) / (2.0 * a * b)).clamp(-1.0, 1.0);
    let flexion = std::f32::consts::PI - cos_inner.acos();
    let shin = Quat::from_axis_angle(n, flexion) * e1;
    let knee_turn = Quat::from_rotation_arc(w / b, shin);
    let new_ankle = knee + shin * b;
    let swing = Quat::from_rotation_arc((new_ankle - hip).normalize(), to_goal / d);
    let hip_world = (swing * wr[0]).normalize();
    let knee_world = (swing * knee_turn * wr[1]).normalize();
    let rotations = [(c.parent_rot.inverse() * hip_world).normalize(), (hip_world.inverse() * knee_world).normalize()];
    let (q, _) = chain_fk(c, rotations);
    let error = q[2].distance(goal);
    TwoBoneSolution { rotations, error, reached: d <= reach * SOFT_REACH && error <= reach * 1e-4 }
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

    /// The knee joint's world position of a solution.
    fn knee(c: &TwoBoneChain, r: [Quat; 2]) -> Vec3 {
        chain_fk(c, r).0[1]
    }

    #[test]
    fn analytic_reaches_goals_within_the_soft_reach_exactly() {
        let c = leg();
        let bent = [Quat::from_rotation_x(-0.3), Quat::from_rotation_x(0.6)];
        for goal in [Vec3::new(0.15, 0.25, 0.2), Vec3::new(0.0, 0.4, -0.1), Vec3::new(0.3, 0.3, 0.0)] {
            let s = solve_analytic(&c, bent, goal, Vec3::X);
            assert!(s.error < 1e-5, "goal {goal}: error {}", s.error);
            assert!(knee_forward(&c, s.rotations) > 0.0, "goal {goal}: the knee bends backward");
            // Limb lengths are those of the chain.
            let (p, _) = chain_fk(&c, s.rotations);
            assert!((p[0].distance(p[1]) - 0.45).abs() < 1e-5 && (p[1].distance(p[2]) - 0.45).abs() < 1e-5);
        }
        // The goal already met: nothing moves.
        let (p, _) = chain_fk(&c, bent);
        let s = solve_analytic(&c, bent, p[2], Vec3::X);
        assert!(crate::math::quat_angle(s.rotations[0], bent[0]) < 1e-3);
        assert!(crate::math::quat_angle(s.rotations[1], bent[1]) < 1e-3);
    }

    #[test]
    fn analytic_is_continuous_through_full_extension() {
        // A goal that moves steadily down past the leg's reach and back, from a straight (and a
        // slightly hyperextended) reference: the knee moves by small steps, always forward, and
        // its speed changes by small steps too (no snap where the leg straightens).
        let c = leg();
        for reference in [[Quat::IDENTITY, Quat::IDENTITY], [Quat::from_rotation_x(0.02), Quat::from_rotation_x(-0.04)]]
        {
            let mut knees = Vec::new();
            for k in 0..=400 {
                let t = k as f32 / 400.0;
                let y = 0.2 - 0.2 * (t * std::f32::consts::TAU).cos();
                let goal = Vec3::new(0.1, y - 0.05, 0.02);
                let s = solve_analytic(&c, reference, goal, Vec3::X);
                assert!(knee_forward(&c, s.rotations) > 0.0, "step {k}: the knee flipped");
                knees.push(knee(&c, s.rotations));
            }
            let steps: Vec<f32> = knees.windows(2).map(|w| w[0].distance(w[1])).collect();
            let accel: Vec<f32> = knees.windows(3).map(|w| (w[2] - 2.0 * w[1] + w[0]).length()).collect();
            let max_step = steps.iter().copied().fold(0.0, f32::max);
            let max_accel = accel.iter().copied().fold(0.0, f32::max);
            assert!(max_step < 0.01, "a knee step of {max_step}");
            assert!(max_accel < 2e-3, "a knee acceleration of {max_accel} per step²");
        }
    }

    #[test]
    fn soft_distance_is_smooth_and_bounded() {
        let (reach, fold) = (1.0, 0.1);
        let mut last = soft_distance(0.5, reach, fold);
        let mut last_slope = 1.0;
        for k in 1..=2000 {
            let d = 0.5 + k as f32 * 0.001;
            let v = soft_distance(d, reach, fold);
            assert!(v <= reach && v >= last, "d {d}: {v}");
            let slope = (v - last) / 0.001;
            assert!((slope - last_slope).abs() < 0.1, "d {d}: slope {last_slope} -> {slope}");
            (last, last_slope) = (v, slope);
        }
        assert!((soft_distance(0.8, reach, fold) - 0.8).abs() < 1e-6, "identity below the soft reach");
        assert!(soft_distance(0.0, reach, fold) > fold, "never folds flat");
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
