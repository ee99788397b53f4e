//! Rest alignment, done once per pair: each mapped target bone is turned so its rest direction
//! in the world matches the source's (root to leaves), except posture bones whose rests differ
//! only by build; then the aligned rest's positions and local rotations.

use glam::{Mat4, Quat, Vec3};

use super::rules::MappedBones;
use crate::{
    mapping::{HUMANOID, JointMap, bone},
    skeleton::Skeleton,
};

/// For each canonical bone, the canonical bones whose direction from it defines the bone's
/// direction, in order of preference.
fn direction_children(name: &str) -> &'static [&'static str] {
    match name {
        "hips" => &["spine", "chest", "upperChest", "neck"],
        "spine" => &["chest", "upperChest", "neck", "head"],
        "chest" => &["upperChest", "neck", "head"],
        "upperChest" => &["neck", "head"],
        "neck" => &["head"],
        "leftShoulder" => &["leftUpperArm"],
        "rightShoulder" => &["rightUpperArm"],
        "leftUpperArm" => &["leftLowerArm"],
        "rightUpperArm" => &["rightLowerArm"],
        "leftLowerArm" => &["leftHand"],
        "rightLowerArm" => &["rightHand"],
        "leftHand" => &["leftMiddleProximal", "leftIndexProximal", "leftRingProximal"],
        "rightHand" => &["rightMiddleProximal", "rightIndexProximal", "rightRingProximal"],
        "leftUpperLeg" => &["leftLowerLeg"],
        "rightUpperLeg" => &["rightLowerLeg"],
        "leftLowerLeg" => &["leftFoot"],
        "rightLowerLeg" => &["rightFoot"],
        "leftFoot" => &["leftToes"],
        "rightFoot" => &["rightToes"],
        "leftThumbMetacarpal" => &["leftThumbProximal"],
        "leftThumbProximal" => &["leftThumbDistal"],
        "rightThumbMetacarpal" => &["rightThumbProximal"],
        "rightThumbProximal" => &["rightThumbDistal"],
        n if n.ends_with("Proximal") => match n {
            "leftIndexProximal" => &["leftIndexIntermediate"],
            "leftMiddleProximal" => &["leftMiddleIntermediate"],
            "leftRingProximal" => &["leftRingIntermediate"],
            "leftLittleProximal" => &["leftLittleIntermediate"],
            "rightIndexProximal" => &["rightIndexIntermediate"],
            "rightMiddleProximal" => &["rightMiddleIntermediate"],
            "rightRingProximal" => &["rightRingIntermediate"],
            "rightLittleProximal" => &["rightLittleIntermediate"],
            _ => &[],
        },
        n if n.ends_with("Intermediate") => match n {
            "leftIndexIntermediate" => &["leftIndexDistal"],
            "leftMiddleIntermediate" => &["leftMiddleDistal"],
            "leftRingIntermediate" => &["leftRingDistal"],
            "leftLittleIntermediate" => &["leftLittleDistal"],
            "rightIndexIntermediate" => &["rightIndexDistal"],
            "rightMiddleIntermediate" => &["rightMiddleDistal"],
            "rightRingIntermediate" => &["rightRingDistal"],
            "rightLittleIntermediate" => &["rightLittleDistal"],
            _ => &[],
        },
        _ => &[],
    }
}

/// Bones whose rest direction is anatomy rather than pose: the torso, neck, clavicles and feet. Two
/// humanoids standing at rest differ there by build (a mouse's neck leans back, a person's
/// forward; one foot is flat, another steep), not by pose, so the target keeps its own rest and
/// receives the source's rotation from rest as it is (Mixamo's result on the paired clips does
/// the same). The limbs are where rests differ by pose (T, A, arms down) and are aligned.
fn is_posture_bone(name: &str) -> bool {
    matches!(
        name,
        "hips"
            | "spine"
            | "chest"
            | "upperChest"
            | "neck"
            | "head"
            | "leftShoulder"
            | "rightShoulder"
            | "leftFoot"
            | "rightFoot"
            | "leftToes"
            | "rightToes"
    )
}

/// Beyond this angle between the source's and the target's rest direction of a posture bone the
/// rests differ by more than build (a zero-rotation rest lying along an axis) and the bone is
/// aligned like a limb.
const POSTURE_TOLERANCE_DEG: f32 = 60.0;

/// Aligned rest world rotations of the target joints, root to leaves: each mapped target bone
/// turned so its world direction (toward the first of its [`direction_children`] mapped on both
/// sides) matches the source's rest direction, unless it is a posture bone within
/// [`POSTURE_TOLERANCE_DEG`]. `tgt_rot` is the target's world-from-model rotation,
/// `src_rest_pos` the source's rest world positions and `tgt_rest_model` the target's rest model
/// transforms.
pub(super) fn aligned_rest_rotations(
    ts: &Skeleton,
    tgt_rot: Quat,
    src_rest_pos: &[Vec3],
    sm: &JointMap,
    tm: &JointMap,
    mapped: &MappedBones,
    tgt_rest_model: &[Mat4],
) -> Vec<Quat> {
    let n = ts.len();
    let (src_of_tgt, bone_of_tgt) = (&mapped.src_of_tgt, &mapped.bone_of_tgt);
    let mut aligned_world = vec![Quat::IDENTITY; n];
    for j in 0..n {
        let parent_world = ts.parent(j).map_or(tgt_rot, |p| aligned_world[p]);
        let mut w = parent_world * ts.rest_local()[j].rotation;
        if let Some(b) = bone_of_tgt[j] {
            let name = HUMANOID[b].name;
            let child = direction_children(name).iter().find_map(|c| {
                let cb = bone(c)?;
                Some((sm.get(cb)?, tm.get(cb)?))
            });
            if let (Some((cs, ct)), Some(js)) = (child, src_of_tgt[j]) {
                let dir_s = src_rest_pos[cs] - src_rest_pos[js];
                // The child's offset in this joint's frame is fixed (joints between keep rest).
                let v_local = tgt_rest_model[j].inverse().transform_point3(tgt_rest_model[ct].w_axis.truncate());
                let dir_t = w * v_local;
                if dir_s.length() > 1e-6 && dir_t.length() > 1e-6 {
                    let (dir_s, dir_t) = (dir_s.normalize(), dir_t.normalize());
                    // Posture bones keep the target's own rest unless the two rests differ
                    // by more than anatomy does (a rest that does not stand).
                    let keep = is_posture_bone(name) && dir_s.dot(dir_t) > POSTURE_TOLERANCE_DEG.to_radians().cos();
                    if !keep {
                        w = (Quat::from_rotation_arc(dir_t, dir_s) * w).normalize();
                    }
                }
            }
        }
        aligned_world[j] = w;
    }
    aligned_world
}

/// World positions (metres) of the target joints in the aligned rest: the rest translations
/// walked down the aligned rotations, from the world-from-model rotation `rot` and the scale
/// (metres per model unit) `scale`.
pub(super) fn aligned_rest_positions(ts: &Skeleton, rot: Quat, scale: f32, aligned_world: &[Quat]) -> Vec<Vec3> {
    let n = ts.len();
    let mut pos = vec![Vec3::ZERO; n];
    let mut scl = vec![scale; n];
    for j in 0..n {
        let t = &ts.rest_local()[j];
        let s = (t.scale.x + t.scale.y + t.scale.z) / 3.0;
        match ts.parent(j) {
            Some(p) => {
                pos[j] = pos[p] + aligned_world[p] * (t.translation * scl[p]);
                scl[j] = scl[p] * s;
            }
            None => {
                pos[j] = rot * (t.translation * scale);
                scl[j] = scale * s;
            }
        }
    }
    pos
}

/// Local rotations of the aligned rest (normalised), `rot` the world-from-model rotation.
pub(super) fn aligned_local_rotations(ts: &Skeleton, rot: Quat, aligned_world: &[Quat]) -> Vec<Quat> {
    let n = ts.len();
    (0..n)
        .map(|j| {
            let pw = ts.parent(j).map_or(rot, |p| aligned_world[p]);
            (pw.inverse() * aligned_world[j]).normalize()
        })
        .collect()
}
