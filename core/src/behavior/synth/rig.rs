//! The canonical skeleton's joints as the synthesiser uses them, and the pose-building helpers:
//! world-space goals (a bone direction, an ankle position) turned into local rotations.
//!
//! The canonical rest pose has identity rotations everywhere, so a joint's world rotation is the
//! product of the local rotations above it and "rest direction" is just the child's offset.

use glam::{Mat3, Quat, Vec3};

use crate::{canonical, math::Transform, skeleton::Skeleton};

/// Left (index 0, +X) or right (index 1, -X).
pub const SIDES: [f32; 2] = [1.0, -1.0];

/// Joint indices of one side.
#[derive(Clone, Copy, Debug)]
pub struct Limbs {
    pub upper_leg: usize,
    pub lower_leg: usize,
    pub foot: usize,
    pub toes: usize,
    pub shoulder: usize,
    pub upper_arm: usize,
    pub lower_arm: usize,
    pub twist: usize,
    pub hand: usize,
    /// Finger joints: (joint, finger 0 = thumb .. 4 = little, segment 0..3).
    pub fingers: [(usize, usize, usize); 15],
}

/// The canonical skeleton with its joints looked up once.
pub struct Rig {
    pub skeleton: Skeleton,
    pub hips: usize,
    pub spine: [usize; 4],
    pub neck: usize,
    pub head: usize,
    pub eyes: [usize; 2],
    pub side: [Limbs; 2],
    /// Rest offsets (local translations) per joint.
    pub offset: Vec<Vec3>,
}

impl Rig {
    /// Looks up the canonical joints.
    ///
    /// # Panics
    /// Never: the canonical skeleton has every joint named here (a unit test checks it).
    #[must_use]
    #[allow(clippy::expect_used)]
    pub fn canonical() -> Self {
        let skeleton = canonical::skeleton();
        let f = |n: &str| skeleton.find(n).expect("canonical joint");
        let limbs = |p: &str| {
            let mut fingers = [(0, 0, 0); 15];
            let mut k = 0;
            for (fi, finger) in ["Thumb", "Index", "Middle", "Ring", "Little"].iter().enumerate() {
                let segs: [&str; 3] =
                    if fi == 0 { ["Metacarpal", "Proximal", "Distal"] } else { ["Proximal", "Intermediate", "Distal"] };
                for (si, s) in segs.iter().enumerate() {
                    fingers[k] = (f(&format!("{p}{finger}{s}")), fi, si);
                    k += 1;
                }
            }
            Limbs {
                upper_leg: f(&format!("{p}UpperLeg")),
                lower_leg: f(&format!("{p}LowerLeg")),
                foot: f(&format!("{p}Foot")),
                toes: f(&format!("{p}Toes")),
                shoulder: f(&format!("{p}Shoulder")),
                upper_arm: f(&format!("{p}UpperArm")),
                lower_arm: f(&format!("{p}LowerArm")),
                twist: f(&format!("{p}ForearmTwist")),
                hand: f(&format!("{p}Hand")),
                fingers,
            }
        };
        let offset = skeleton.rest_local().iter().map(|t| t.translation).collect();
        Self {
            hips: f("hips"),
            spine: [f("spine"), f("spineMid"), f("chest"), f("upperChest")],
            neck: f("neck"),
            head: f("head"),
            eyes: [f("leftEye"), f("rightEye")],
            side: [limbs("left"), limbs("right")],
            offset,
            skeleton,
        }
    }

    /// Lengths of thigh and shin.
    #[must_use]
    pub fn leg_lengths(&self) -> (f32, f32) {
        let l = &self.side[0];
        (self.offset[l.lower_leg].length(), self.offset[l.foot].length())
    }

    /// Height of the ankle above the floor in the rest pose.
    #[must_use]
    pub fn ankle_height(&self) -> f32 {
        self.skeleton.rest_positions()[self.side[0].foot].y
    }

    /// Offset of the hip joint from the hips (pelvis) joint, for a side.
    #[must_use]
    pub fn hip_offset(&self, s: usize) -> Vec3 {
        self.offset[self.side[s].upper_leg]
    }

    /// World rotation of a joint from the local rotations of `pose` (rest rotations are identity).
    #[must_use]
    pub fn world_rotation(&self, pose: &[Transform], joint: usize) -> Quat {
        let mut q = pose[joint].rotation;
        let mut cur = self.skeleton.parent(joint);
        while let Some(p) = cur {
            q = pose[p].rotation * q;
            cur = self.skeleton.parent(p);
        }
        q
    }

    /// World position of a joint.
    #[must_use]
    pub fn world_position(&self, pose: &[Transform], joint: usize) -> Vec3 {
        let mut chain = [0usize; 32];
        let mut n = 0;
        let mut cur = Some(joint);
        while let Some(j) = cur {
            if n < chain.len() {
                chain[n] = j;
                n += 1;
            }
            cur = self.skeleton.parent(j);
        }
        let (mut p, mut q) = (Vec3::ZERO, Quat::IDENTITY);
        for &j in chain[..n].iter().rev() {
            p += q * pose[j].translation;
            q *= pose[j].rotation;
        }
        p
    }

    /// Poses one leg so the ankle reaches `ankle` with the knee toward `knee_forward`, the foot
    /// at world rotation `foot_rot` and the toes at `toes_rot`. The hips' local transform must be
    /// set already. Returns false when the ankle was out of reach (the leg then points at it).
    pub fn set_leg(
        &self,
        pose: &mut [Transform],
        s: usize,
        ankle: Vec3,
        knee_forward: Vec3,
        foot_rot: Quat,
        toes_rot: Quat,
    ) -> bool {
        let l = &self.side[s];
        let hips = pose[self.hips];
        let hip = hips.translation + hips.rotation * self.offset[l.upper_leg];
        let (v1, v2) = (self.offset[l.lower_leg], self.offset[l.foot]);
        let (knee, reached) = two_bone_knee(hip, v1.length(), v2.length(), ankle, knee_forward);
        let ankle_pos = knee + (ankle - knee).normalize_or_zero() * v2.length();
        let r1 = align(v1, Vec3::Z, knee - hip, knee_forward);
        let r2 = align(v2, Vec3::Z, ankle_pos - knee, knee_forward);
        pose[l.upper_leg].rotation = (hips.rotation.inverse() * r1).normalize();
        pose[l.lower_leg].rotation = (r1.inverse() * r2).normalize();
        pose[l.foot].rotation = (r2.inverse() * foot_rot).normalize();
        pose[l.toes].rotation = (foot_rot.inverse() * toes_rot).normalize();
        reached
    }

    /// Poses one arm so the wrist reaches `wrist` with the elbow toward `elbow_dir`, the hand at
    /// world rotation `hand_rot` (or following the forearm). Spine and shoulder must be set already.
    pub fn set_arm_ik(
        &self,
        pose: &mut [Transform],
        s: usize,
        wrist: Vec3,
        elbow_dir: Vec3,
        hand_rot: Option<Quat>,
    ) -> bool {
        let l = &self.side[s];
        let parent_rot = self.world_rotation(pose, l.shoulder);
        let shoulder_joint = self.world_position(pose, l.upper_arm);
        let v1 = self.offset[l.lower_arm];
        let v2 = self.offset[l.twist] + self.offset[l.hand];
        let (elbow, reached) = two_bone_knee(shoulder_joint, v1.length(), v2.length(), wrist, elbow_dir);
        let wrist_pos = elbow + (wrist - elbow).normalize_or_zero() * v2.length();
        // Palm-down reference axis (-Y) in the rest pose keeps the twist stable.
        let r1 = align(v1, -Vec3::Y, elbow - shoulder_joint, elbow_dir);
        let r2 = align(v2, -Vec3::Y, wrist_pos - elbow, elbow_dir);
        pose[l.upper_arm].rotation = (parent_rot.inverse() * r1).normalize();
        // Forearm twist joint takes half the pronation between elbow and hand.
        let elbow_to_hand = r2;
        pose[l.lower_arm].rotation = (r1.inverse() * elbow_to_hand).normalize();
        let rel = hand_rot.map_or(Quat::IDENTITY, |h| elbow_to_hand.inverse() * h);
        let (twist, swing) = twist_swing(rel, v2.normalize_or_zero());
        let half = Quat::IDENTITY.slerp(twist, 0.5);
        pose[l.twist].rotation = half;
        pose[l.hand].rotation = (half.inverse() * twist * swing).normalize();
        reached
    }
}

/// Rotation taking the frame (`dir_from`, `ref_from`) to (`dir_to`, `ref_to`): `dir_from` maps
/// exactly onto `dir_to`'s direction, and the reference axis as close as it can.
#[must_use]
pub fn align(dir_from: Vec3, ref_from: Vec3, dir_to: Vec3, ref_to: Vec3) -> Quat {
    let basis = |d: Vec3, r: Vec3| {
        let e1 = d.normalize_or_zero();
        let mut e3 = r - e1 * r.dot(e1);
        if e3.length_squared() < 1e-10 {
            e3 = e1.any_orthonormal_vector();
        }
        let e3 = e3.normalize();
        let e2 = e3.cross(e1);
        Mat3::from_cols(e1, e2, e3)
    };
    let m = basis(dir_to, ref_to) * basis(dir_from, ref_from).transpose();
    Quat::from_mat3(&m).normalize()
}

/// Knee (or elbow) position of a two-bone chain from `root` to `goal`, bending toward `pole`.
/// The goal is clamped to the chain's reach; the flag says whether it was within it.
#[must_use]
pub fn two_bone_knee(root: Vec3, l1: f32, l2: f32, goal: Vec3, pole: Vec3) -> (Vec3, bool) {
    let to = goal - root;
    let d_raw = to.length();
    let max = (l1 + l2) * 0.9999;
    let min = (l1 - l2).abs() + 1e-4;
    let reached = d_raw <= max;
    let d = d_raw.clamp(min, max);
    let u = if d_raw > 1e-9 { to / d_raw } else { -Vec3::Y };
    let a = (l1 * l1 - l2 * l2 + d * d) / (2.0 * d);
    let h = (l1 * l1 - a * a).max(0.0).sqrt();
    let mut p = pole - u * pole.dot(u);
    if p.length_squared() < 1e-10 {
        p = u.any_orthonormal_vector();
    }
    (root + u * a + p.normalize() * h, reached)
}

/// Splits `q` into a twist about `axis` and the remaining swing, `q = twist * swing`.
#[must_use]
pub fn twist_swing(q: Quat, axis: Vec3) -> (Quat, Quat) {
    let r = Vec3::new(q.x, q.y, q.z);
    let p = axis * r.dot(axis);
    let twist = Quat::from_xyzw(p.x, p.y, p.z, q.w);
    let twist = if twist.length_squared() < 1e-12 { Quat::IDENTITY } else { twist.normalize() };
    let swing = (twist.inverse() * q).normalize();
    (twist, swing)
}

/// Rotation about the vertical axis.
#[must_use]
pub fn yaw(a: f32) -> Quat {
    Quat::from_rotation_y(a)
}

/// Minimum-jerk ease 0..1 (zero velocity and acceleration at both ends).
#[must_use]
pub fn ease(u: f32) -> f32 {
    let u = u.clamp(0.0, 1.0);
    u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
}

/// Smooth bump 0 → 1 → 0 over 0..1 with zero slope at both ends.
#[must_use]
pub fn bump(u: f32) -> f32 {
    let u = u.clamp(0.0, 1.0);
    16.0 * u * u * (1.0 - u) * (1.0 - u)
}

/// Envelope over a clip: eases in over `attack` seconds, holds, eases out over `release`.
#[must_use]
pub fn envelope(t: f32, start: f32, attack: f32, end: f32, release: f32) -> f32 {
    if t <= start || t >= end {
        return 0.0;
    }
    ease((t - start) / attack.max(1e-3)).min(ease((end - t) / release.max(1e-3)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rig_finds_joints_and_legs_reach() {
        let rig = Rig::canonical();
        let (a, b) = rig.leg_lengths();
        assert!((a + b - 0.83).abs() < 0.01, "leg {a} + {b}");
        assert!((rig.ankle_height() - 0.07).abs() < 1e-4);
        let mut pose = rig.skeleton.rest_local().to_vec();
        let goal = Vec3::new(0.1, 0.15, 0.2);
        assert!(rig.set_leg(&mut pose, 0, goal, Vec3::Z, Quat::IDENTITY, Quat::IDENTITY));
        let p = rig.world_position(&pose, rig.side[0].foot);
        assert!(p.distance(goal) < 1e-4, "{p} vs {goal}");
        // Knee bends forward.
        let k = rig.world_position(&pose, rig.side[0].lower_leg);
        assert!(k.z > 0.2, "knee {k}");
        // Foot keeps its world rotation.
        let r = rig.world_rotation(&pose, rig.side[0].foot);
        assert!(crate::math::quat_angle(r, Quat::IDENTITY) < 1e-4);
    }

    #[test]
    fn arm_ik_reaches() {
        let rig = Rig::canonical();
        let mut pose = rig.skeleton.rest_local().to_vec();
        let goal = Vec3::new(0.3, 1.2, 0.4);
        assert!(rig.set_arm_ik(&mut pose, 0, goal, Vec3::new(1.0, -1.0, 0.0), Some(Quat::IDENTITY)));
        let p = rig.world_position(&pose, rig.side[0].hand);
        assert!(p.distance(goal) < 1e-4, "{p} vs {goal}");
        let r = rig.world_rotation(&pose, rig.side[0].hand);
        assert!(crate::math::quat_angle(r, Quat::IDENTITY) < 1e-3);
    }

    #[test]
    fn align_maps_direction() {
        let q = align(Vec3::X, Vec3::Z, Vec3::new(0.0, -1.0, 1.0), Vec3::Z);
        assert!((q * Vec3::X).abs_diff_eq(Vec3::new(0.0, -1.0, 1.0).normalize(), 1e-5));
    }
}
