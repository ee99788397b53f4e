//! Retargeting (paper §4): rest-pose alignment, rotation transfer through canonical world frames,
//! root translation scaled by the hip-height ratio, then foot-plant enforcement.
//!
//! ```text
//!  source model ──A_S──► canonical world (Y up, Z forward, metres) ◄──A_T── target model
//!
//!  rest alignment (once):  W'_T(b) = C(b) · W_T(b),  C(b) turns the target bone b so its world
//!                          direction in the rest pose matches the source's (root to leaves)
//!  per frame:              D(b)    = G_S,t(b) · G_S,rest(b)⁻¹      (the source's world delta)
//!                          G_T,t(b) = D(b) · W'_T(b)                (applied to the aligned rest)
//!                          local    = G_T,t(parent)⁻¹ · G_T,t(b)
//! ```
//! This is the paper's `q' = q_init R_G⁻¹ q R_G` written with world frames: copying the world
//! delta of each bone is copying `q` in the canonical frame. The limbs are aligned (rests differ
//! there by pose: T, A, arms down); the torso, neck, clavicles and feet keep the target's own
//! rest unless the two rests differ there by more than build can (`POSTURE_TOLERANCE_DEG`), so a
//! hunched character stays hunched and a flat foot stays flat. Unmapped joints between two mapped
//! bones (extra spine joints, twist joints) take an even share of the relative rotation, so a
//! chain bends smoothly and twist joints carry part of the twist. Only rotations are transferred,
//! plus the hips position, so the target's limb lengths never change.
//!
//! [`Retargeter::new`] precomputes everything; [`Retargeter::retarget_pose`] works on
//! caller-owned buffers and allocates nothing. [`bake`] runs a whole clip and then enforces foot
//! plants ([`footplant`]).
//!
//! Where it lives: this file holds the options, the per-character world frames (`Side`),
//! [`Retargeter::new`] as named steps and the per-frame [`Retargeter::retarget_pose`]; the rest
//! alignment is in `align.rs`, the per-joint rules (which source joint drives each target joint)
//! in `rules.rs`, whole clips ([`bake`], [`bake_poses`], [`bake_windowed`], [`poses_to_clip`]) in
//! `baking.rs`, foot contacts in `contacts.rs`, foot plants in [`footplant`] and the leg IK in
//! [`ik`].

mod align;
mod baking;
mod contacts;
pub mod footplant;
pub mod ik;
mod rules;

pub use baking::{bake, bake_poses, bake_poses_on, bake_windowed, poses_to_clip};

use glam::{Mat3, Mat4, Quat, Vec3};

use crate::{
    frame::CoordinateFrame,
    mapping::{JointMap, bone},
    math::Transform,
    motion::Clip,
    skeleton::{JointIndex, Skeleton},
};
use rules::{JointRule, MappedBones, with_neighbour_fingers};

/// How the root translation is scaled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum RootScale {
    /// Ratio of rest hip heights above the floor (default).
    #[default]
    HipHeight,
    /// Ratio of thigh + shin lengths.
    LegLength,
}

/// Options of a retargeter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RetargetOptions {
    /// Root translation scaling.
    pub root_scale: RootScale,
    /// Enforce foot plants after the transfer.
    pub foot_plant: bool,
}

impl Default for RetargetOptions {
    fn default() -> Self {
        Self { root_scale: RootScale::HipHeight, foot_plant: true }
    }
}

/// Why a retargeter could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RetargetError {
    /// Bones both skeletons need are missing.
    #[error("the {which} skeleton lacks required bones: {}", .missing.join(", "))]
    MissingBones {
        /// `source` or `target`.
        which: &'static str,
        /// VRM names of the missing bones.
        missing: Vec<String>,
    },
    /// A mapped joint index is out of range.
    #[error("the {0} joint map refers to joints the skeleton does not have")]
    BadMap(&'static str),
}

/// One side of a retargeting pair, with what is derived from it once.
#[derive(Clone, Debug)]
struct Side {
    /// `world_from_model` rotation (up -> +Y, forward -> +Z).
    rot: Quat,
    /// Metres per model unit.
    scale: f32,
    /// Rest world rotation of every joint (including `rot`).
    rest_world: Vec<Quat>,
    /// Rest world position of every joint, metres.
    rest_pos: Vec<Vec3>,
    /// Floor height (world Y) under the rest pose.
    floor: f32,
    /// Hips height above the floor in the rest pose.
    hip_height: f32,
    /// Thigh + shin length, metres.
    leg_length: f32,
}

/// World rotation that takes the file's up to +Y and forward to +Z.
#[must_use]
pub fn world_from_model(frame: &CoordinateFrame) -> Quat {
    let up = frame.up.vector();
    let mut fwd = frame.forward.vector();
    if fwd.cross(up).length_squared() < 1e-6 {
        fwd = up.any_orthonormal_vector();
    }
    let left = up.cross(fwd).normalize();
    let fwd = left.cross(up).normalize();
    // Rows (left, up, fwd): R·left = X, R·up = Y, R·fwd = Z.
    Quat::from_mat3(&Mat3::from_cols(left, up, fwd).transpose()).normalize()
}

/// Per-joint world rotations, positions and uniform scales from local transforms.
/// `out_rot`, `out_pos` and `out_scale` are caller-owned, one entry per joint.
pub fn world_fk(
    skeleton: &Skeleton,
    local: &[Transform],
    root_rot: Quat,
    root_scale: f32,
    out_rot: &mut [Quat],
    out_pos: &mut [Vec3],
    out_scale: &mut [f32],
) {
    let n = skeleton.len().min(local.len()).min(out_rot.len()).min(out_pos.len()).min(out_scale.len());
    for j in 0..n {
        fk_joint(skeleton, local, (root_rot, root_scale), j, (out_rot, out_pos, out_scale));
    }
}

/// [`world_fk`] of `joints` alone (increasing, each one's ancestors among them: see
/// [`with_ancestors`]); the other joints' outputs are left as they were.
pub(crate) fn world_fk_of(
    skeleton: &Skeleton,
    local: &[Transform],
    root: (Quat, f32),
    joints: &[usize],
    out: (&mut [Quat], &mut [Vec3], &mut [f32]),
) {
    let n = skeleton.len().min(local.len()).min(out.0.len()).min(out.1.len()).min(out.2.len());
    for &j in joints.iter().filter(|&&j| j < n) {
        fk_joint(skeleton, local, root, j, (&mut *out.0, &mut *out.1, &mut *out.2));
    }
}

/// `joints` and every ancestor of theirs, in increasing order (parents come first).
pub(crate) fn with_ancestors(skeleton: &Skeleton, joints: impl IntoIterator<Item = usize>) -> Vec<usize> {
    let mut wanted = vec![false; skeleton.len()];
    for j in joints {
        let mut at = Some(j);
        while let Some(k) = at.filter(|&k| k < wanted.len() && !wanted[k]) {
            wanted[k] = true;
            at = skeleton.parent(k);
        }
    }
    (0..wanted.len()).filter(|&j| wanted[j]).collect()
}

/// One joint's world transform from its parent's (already computed) and its local.
#[inline]
fn fk_joint(
    skeleton: &Skeleton,
    local: &[Transform],
    (root_rot, root_scale): (Quat, f32),
    j: usize,
    (out_rot, out_pos, out_scale): (&mut [Quat], &mut [Vec3], &mut [f32]),
) {
    let t = &local[j];
    let s = (t.scale.x + t.scale.y + t.scale.z) / 3.0;
    match skeleton.parent(j) {
        Some(p) => {
            out_pos[j] = out_pos[p] + out_rot[p] * (t.translation * out_scale[p]);
            out_rot[j] = out_rot[p] * t.rotation;
            out_scale[j] = out_scale[p] * s;
        }
        None => {
            out_pos[j] = root_rot * (t.translation * root_scale);
            out_rot[j] = root_rot * t.rotation;
            out_scale[j] = root_scale * s;
        }
    }
}

/// The file's frame with forward taken from the map: left = up × forward, so the mapped left and
/// right legs (else arms) in the rest pose say which way the character faces. A detected forward
/// (from a few leaf joints) can point backward; a forward the user gave is kept, and so is the
/// frame when the map's sides do not part along one horizontal axis.
#[must_use]
pub fn facing_from_map(s: &Skeleton, frame: &CoordinateFrame, map: &JointMap) -> CoordinateFrame {
    let mut out = frame.clone();
    if frame.forward_source == crate::frame::Provenance::User {
        return out;
    }
    let up = frame.up.vector();
    let p = s.rest_positions();
    let at = |name: &str| bone(name).and_then(|b| map.get(b)).and_then(|j| p.get(j).copied());
    let pairs =
        [("leftUpperLeg", "rightUpperLeg"), ("leftUpperArm", "rightUpperArm"), ("leftShoulder", "rightShoulder")];
    let Some(left) = pairs.iter().find_map(|(l, r)| {
        let d = at(l)? - at(r)?;
        let d = d - up * d.dot(up);
        (d.length() > 1e-6).then_some(d)
    }) else {
        return out;
    };
    let fwd = left.cross(up).normalize_or_zero();
    let axis = (0..3).filter(|&i| i != frame.up.index()).max_by(|&a, &b| fwd[a].abs().total_cmp(&fwd[b].abs()));
    if let Some(i) = axis
        && fwd[i].abs() > 0.7
    {
        out.forward = crate::frame::Axis::from_index(i, fwd[i] > 0.0);
    }
    out
}

impl Side {
    fn new(s: &Skeleton, frame: &CoordinateFrame, map: &JointMap) -> Self {
        let frame = &facing_from_map(s, frame, map);
        let rot = world_from_model(frame);
        let scale = frame.metres_per_unit;
        let n = s.len();
        let (mut rest_world, mut rest_pos, mut sc) = (vec![Quat::IDENTITY; n], vec![Vec3::ZERO; n], vec![1.0; n]);
        world_fk(s, s.rest_local(), rot, scale, &mut rest_world, &mut rest_pos, &mut sc);
        let mut side =
            Self { rot, scale, rest_world, rest_pos: Vec::new(), floor: 0.0, hip_height: 1.0, leg_length: 1.0 };
        side.set_rest_positions(rest_pos, map);
        side
    }

    /// Sets the rest positions and derives floor, hip height and leg length from them.
    fn set_rest_positions(&mut self, rest_pos: Vec<Vec3>, map: &JointMap) {
        let j = |name: &str| bone(name).and_then(|b| map.get(b));
        let feet: Vec<usize> = ["leftFoot", "rightFoot", "leftToes", "rightToes"].iter().filter_map(|b| j(b)).collect();
        let floor = if feet.is_empty() {
            rest_pos.iter().map(|p| p.y).fold(f32::INFINITY, f32::min)
        } else {
            feet.iter().map(|&f| rest_pos[f].y).fold(f32::INFINITY, f32::min)
        };
        let hips = j("hips").unwrap_or(0);
        let mut leg_length = 0.0;
        let mut legs = 0.0;
        for side in ["left", "right"] {
            if let (Some(u), Some(k), Some(f)) =
                (j(&format!("{side}UpperLeg")), j(&format!("{side}LowerLeg")), j(&format!("{side}Foot")))
            {
                leg_length += rest_pos[u].distance(rest_pos[k]) + rest_pos[k].distance(rest_pos[f]);
                legs += 1.0;
            }
        }
        let hip_height = (rest_pos[hips].y - floor).max(1e-4);
        let leg_length = if legs > 0.0 { leg_length / legs } else { hip_height };
        // A rest pose whose legs do not stand (a zero-rotation rest built from rotated local
        // frames) says nothing about the hip height; the leg length stands in for it.
        self.hip_height = if hip_height < 0.8 * leg_length { leg_length } else { hip_height };
        self.leg_length = leg_length;
        self.floor = floor;
        self.rest_pos = rest_pos;
    }
}

/// A source/target pair, precomputed once.
#[derive(Clone, Debug)]
pub struct Retargeter {
    src_len: usize,
    tgt_len: usize,
    src: Side,
    tgt: Side,
    /// (source joint, target joint) of every bone mapped on both sides, in target joint order.
    pairs: Vec<(JointIndex, JointIndex)>,
    /// Per pair, `G_S,rest⁻¹ · W'_T`.
    pair_offset: Vec<Quat>,
    /// Per target joint.
    rules: Vec<JointRule>,
    /// Target aligned rest world rotations and local rotations.
    aligned_world: Vec<Quat>,
    aligned_local: Vec<Quat>,
    /// Target joint that receives the root translation (the hips) and the inverse of its parent's
    /// rest model transform.
    tgt_hips: JointIndex,
    hips_parent_inv: Mat4,
    /// Root translation scale, target metres per source metre: vertical (hip height).
    root_scale: f32,
    /// Horizontal root and foot travel scale: the root scale, or the leg-length ratio where the
    /// target's legs are shorter for its hip height than the source's (they could not cover a
    /// stride scaled by hip height, and its feet would be dragged).
    stride_scale: f32,
    options: RetargetOptions,
    target_rest: Vec<Transform>,
    tgt_parents: Vec<Option<usize>>,
    src_parents: Vec<Option<usize>>,
    /// The source hips and its ancestors, root first.
    src_hips_chain: Vec<JointIndex>,
    /// Mapped target joints that hang elsewhere than under their bone's parent (an IK-style
    /// rig's feet under the root): placed each frame where their bone's parent carries them.
    detached: Vec<Detached>,
}

/// A mapped target joint outside the subtree of its canonical parent's joint (the `anchor`),
/// with where it sits in the anchor's world frame in the rest pose (metres).
#[derive(Clone, Copy, Debug)]
struct Detached {
    joint: JointIndex,
    anchor: JointIndex,
    offset: Vec3,
}

/// The mapped target joints that do not hang under their canonical parent's joint, each with its
/// rest offset in that joint's frame, so a frame can put it where the parent carries it.
fn detached_joints(ts: &Skeleton, tm: &JointMap, rot: Quat, scale: f32) -> Vec<Detached> {
    let n = ts.len();
    let (mut w_rot, mut w_pos, mut w_scale) = (vec![Quat::IDENTITY; n], vec![Vec3::ZERO; n], vec![1.0; n]);
    world_fk(ts, ts.rest_local(), rot, scale, &mut w_rot, &mut w_pos, &mut w_scale);
    let is_ancestor = |a: usize, j: usize| std::iter::successors(ts.parent(j), |&x| ts.parent(x)).any(|x| x == a);
    // Limb links only: a rig may hang its clavicles or neck from another spine joint than the
    // map's, and those keep their own place.
    const LINKS: [(&str, &str); 10] = [
        ("leftLowerLeg", "leftUpperLeg"),
        ("leftFoot", "leftLowerLeg"),
        ("leftToes", "leftFoot"),
        ("rightLowerLeg", "rightUpperLeg"),
        ("rightFoot", "rightLowerLeg"),
        ("rightToes", "rightFoot"),
        ("leftLowerArm", "leftUpperArm"),
        ("leftHand", "leftLowerArm"),
        ("rightLowerArm", "rightUpperArm"),
        ("rightHand", "rightLowerArm"),
    ];
    let mut out = Vec::new();
    for (child, parent) in LINKS {
        let (Some(joint), Some(anchor)) = (bone(child).and_then(|b| tm.get(b)), bone(parent).and_then(|b| tm.get(b)))
        else {
            continue;
        };
        if joint != anchor && !is_ancestor(anchor, joint) {
            out.push(Detached { joint, anchor, offset: w_rot[anchor].inverse() * (w_pos[joint] - w_pos[anchor]) });
        }
    }
    out
}

/// Per-frame scratch buffers, sized once for a retargeter (no allocation per frame).
#[derive(Clone, Debug)]
pub struct Scratch {
    src_rot: Vec<Quat>,
    src_pos: Vec<Vec3>,
    src_scale: Vec<f32>,
    tgt_world: Vec<Quat>,
    /// Target world positions and scales (only where a joint hangs detached, see `Detached`).
    tgt_pos: Vec<Vec3>,
    tgt_scale: Vec<f32>,
}

/// The bones both skeletons must map.
const REQUIRED: &[&str] = &[
    "hips",
    "leftUpperLeg",
    "leftLowerLeg",
    "leftFoot",
    "rightUpperLeg",
    "rightLowerLeg",
    "rightFoot",
    "leftUpperArm",
    "leftLowerArm",
    "rightUpperArm",
    "rightLowerArm",
];

/// Whether retargeting needs `bone` mapped on both skeletons.
#[must_use]
pub fn needs(bone_name: &str) -> bool {
    REQUIRED.contains(&bone_name)
}

/// What a transfer loses when the target (or source) leaves `bone_name` unmapped, in a line for
/// the artist.
#[must_use]
pub fn missing_bone_cost(bone_name: &str) -> &'static str {
    match bone_name {
        b if needs(b) => "needed to transfer motion: transfer is refused until it is mapped",
        "leftHand" | "rightHand" => "the hand keeps its pose on the forearm and the fingers are not driven",
        "spine" | "chest" | "upperChest" => "the back bends only at the spine joints that are mapped",
        "neck" => "the head still turns as the source's, but the neck does not bend",
        "head" => "the head keeps its pose on the neck",
        "leftShoulder" | "rightShoulder" => "the clavicle keeps its pose; the arm still follows",
        "leftToes" | "rightToes" => "the toes keep their pose on the foot; foot plants use the heel",
        _ => "keeps its pose relative to its parent",
    }
}

/// Checks that a map refers only to joints the skeleton has and maps every [`REQUIRED`] bone.
fn check_map(which: &'static str, s: &Skeleton, m: &JointMap) -> Result<(), RetargetError> {
    if m.joints.iter().flatten().any(|&j| j >= s.len()) {
        return Err(RetargetError::BadMap(which));
    }
    let missing: Vec<String> =
        REQUIRED.iter().filter(|b| bone(b).and_then(|b| m.get(b)).is_none()).map(|b| (*b).to_string()).collect();
    if !missing.is_empty() {
        return Err(RetargetError::MissingBones { which, missing });
    }
    Ok(())
}

impl Retargeter {
    /// Builds a retargeter. Both skeletons need their hips, legs and arms mapped.
    pub fn new(
        source: (&Skeleton, &CoordinateFrame, &JointMap),
        target: (&Skeleton, &CoordinateFrame, &JointMap),
        options: RetargetOptions,
    ) -> Result<Self, RetargetError> {
        let (ss, sf, sm) = source;
        let (ts, tf, tm) = target;
        for (which, s, m) in [("source", ss, sm), ("target", ts, tm)] {
            check_map(which, s, m)?;
        }
        let src = Side::new(ss, sf, sm);
        let mut tgt = Side::new(ts, tf, tm);
        let n = ts.len();
        // Fingers the target has and the source lacks follow their neighbour on the source.
        let filled = with_neighbour_fingers(sm, tm);
        let sm = &filled;

        // Bones mapped on both sides, by target joint.
        let mapped = MappedBones::new(sm, tm, n);

        // Rest alignment, root to leaves: turn each mapped target bone so its world direction
        // matches the source's.
        let tgt_rest_model = ts.rest_model();
        let aligned_world = align::aligned_rest_rotations(ts, tgt.rot, &src.rest_pos, sm, tm, &mapped, &tgt_rest_model);
        // The aligned rest is the pose the target stands in when the source stands at rest: its
        // floor and hip height (not those of a zero-rotation rest that may not stand at all).
        let aligned_pos = align::aligned_rest_positions(ts, tgt.rot, tgt.scale, &aligned_world);
        tgt.set_rest_positions(aligned_pos.clone(), tm);
        let aligned_local = align::aligned_local_rotations(ts, tgt.rot, &aligned_world);

        // Rules. Pairs are listed in target joint order.
        let (pairs, rules) = rules::joint_rules(ts, &mapped, &aligned_pos);

        let j_s = |b: &str| bone(b).and_then(|b| sm.get(b)).unwrap_or(0);
        let j_t = |b: &str| bone(b).and_then(|b| tm.get(b)).unwrap_or(0);
        let (src_hips, tgt_hips) = (j_s("hips"), j_t("hips"));
        let hips_parent_inv = ts.parent(tgt_hips).map_or(Mat4::IDENTITY, |p| tgt_rest_model[p].inverse());
        let leg_ratio = tgt.leg_length / src.leg_length.max(1e-6);
        let root_scale = match options.root_scale {
            RootScale::HipHeight => tgt.hip_height / src.hip_height,
            RootScale::LegLength => leg_ratio,
        };
        let stride_scale = root_scale.min(leg_ratio);
        let pair_offset =
            pairs.iter().map(|&(sj, tj)| (src.rest_world[sj].inverse() * aligned_world[tj]).normalize()).collect();
        let detached = detached_joints(ts, tm, tgt.rot, tgt.scale);
        Ok(Self {
            pair_offset,
            src_len: ss.len(),
            tgt_len: n,
            src,
            tgt,
            pairs,
            rules,
            aligned_world,
            aligned_local,
            tgt_hips,
            hips_parent_inv,
            root_scale,
            stride_scale,
            options,
            target_rest: ts.rest_local().to_vec(),
            tgt_parents: ts.parents().to_vec(),
            src_parents: ss.parents().to_vec(),
            src_hips_chain: {
                let mut chain: Vec<JointIndex> = std::iter::successors(Some(src_hips), |&j| ss.parent(j)).collect();
                chain.reverse();
                chain
            },
            detached,
        })
    }

    /// Buffers for [`Self::retarget_pose`].
    #[must_use]
    pub fn scratch(&self) -> Scratch {
        Scratch {
            src_rot: vec![Quat::IDENTITY; self.src_len],
            src_pos: vec![Vec3::ZERO; self.src_len],
            src_scale: vec![1.0; self.src_len],
            tgt_world: vec![Quat::IDENTITY; self.tgt_len],
            tgt_pos: vec![Vec3::ZERO; self.tgt_len],
            tgt_scale: vec![1.0; self.tgt_len],
        }
    }

    /// Target metres per source metre for the root translation's height.
    #[must_use]
    pub fn root_scale(&self) -> f32 {
        self.root_scale
    }

    /// Target metres per source metre for horizontal travel (root and feet): the root scale,
    /// unless the target's legs are short for its hip height, then the leg-length ratio.
    #[must_use]
    pub fn stride_scale(&self) -> f32 {
        self.stride_scale
    }

    /// A source displacement (world, metres) as the target travels it: horizontal components by
    /// [`Self::stride_scale`], the vertical by [`Self::root_scale`].
    #[must_use]
    pub fn scale_travel(&self, d: Vec3) -> Vec3 {
        Vec3::new(d.x * self.stride_scale, d.y * self.root_scale, d.z * self.stride_scale)
    }

    /// The options.
    #[must_use]
    pub fn options(&self) -> RetargetOptions {
        self.options
    }

    /// Transfers one source pose (local transforms of the source skeleton) onto the target,
    /// writing target local transforms into `out`. Allocation-free.
    pub fn retarget_pose(
        &self,
        source: &Skeleton,
        src_local: &[Transform],
        scratch: &mut Scratch,
        out: &mut [Transform],
    ) {
        // Source world rotations; of the positions only the hips' is needed, walked down its
        // ancestors alone.
        let ns = self.src_len.min(source.len()).min(src_local.len()).min(scratch.src_rot.len());
        for (j, t) in src_local.iter().enumerate().take(ns) {
            let q = t.rotation;
            scratch.src_rot[j] = match self.src_parents[j] {
                Some(p) => scratch.src_rot[p] * q,
                None => self.src.rot * q,
            };
        }
        let (mut hips_pos, mut scale) = (Vec3::ZERO, self.src.scale);
        for &j in &self.src_hips_chain {
            let t = src_local.get(j).copied().unwrap_or_default();
            hips_pos = match self.src_parents[j] {
                Some(p) => hips_pos + scratch.src_rot[p] * (t.translation * scale),
                None => self.src.rot * (t.translation * scale),
            };
            scale *= (t.scale.x + t.scale.y + t.scale.z) / 3.0;
        }
        // Root translation: the hips follow the source hips, scaled, over the floor.
        let rel = self.scale_travel(Vec3::new(hips_pos.x, hips_pos.y - self.src.floor, hips_pos.z));
        let world = Vec3::new(rel.x, rel.y + self.tgt.floor, rel.z);
        let model = (self.tgt.rot.inverse() * world) / self.tgt.scale;
        let hips_translation = self.hips_parent_inv.transform_point3(model);
        let positions = !self.detached.is_empty();
        let n = self.tgt_len.min(out.len()).min(scratch.tgt_pos.len());
        for (j, slot) in out.iter_mut().enumerate().take(n) {
            let parent_world = self.tgt_parents[j].map_or(self.tgt.rot, |p| scratch.tgt_world[p]);
            let mut t = self.target_rest[j];
            if j == self.tgt_hips {
                t.translation = hips_translation;
            }
            let world = match self.rules[j] {
                JointRule::Mapped(k) => self.desired(k, scratch),
                JointRule::Rest => parent_world * self.aligned_local[j],
                JointRule::Share { pair, k, n, twist_axis } => {
                    // The mapped descendant's desired rotation relative to this chain's start:
                    // spread evenly, each joint taking its share on top of its aligned rest.
                    let (_, tj) = self.pairs[pair];
                    let target_world = self.desired(pair, scratch);
                    let rest_world = self.aligned_world[tj];
                    let delta = target_world * rest_world.inverse();
                    let parent_rest = self.tgt_parents[j].map_or(self.tgt.rot, |p| self.aligned_world[p]);
                    let parent_delta = parent_world * parent_rest.inverse();
                    let rel = parent_delta.inverse() * delta;
                    // The short way round: q and -q are the same rotation, slerp from identity is not.
                    let rel = if rel.w < 0.0 { -rel } else { rel };
                    // In a limb segment, only the twist about the segment's axis.
                    let rel = match twist_axis {
                        Some(a) => {
                            let v = a * Vec3::new(rel.x, rel.y, rel.z).dot(a);
                            let t = Quat::from_xyzw(v.x, v.y, v.z, rel.w);
                            if t.length_squared() < 1e-12 { Quat::IDENTITY } else { t.normalize() }
                        }
                        None => rel,
                    };
                    // Joint k of the n - 1 in the chain takes an equal part of what is left.
                    let share = Quat::IDENTITY.slerp(rel, 1.0 / f32::from(n - k + 1));
                    (parent_delta * share * self.aligned_world[j]).normalize()
                }
            };
            scratch.tgt_world[j] = world;
            if positions {
                let (pos, scale) = match self.tgt_parents[j] {
                    Some(p) => (scratch.tgt_pos[p], scratch.tgt_scale[p]),
                    None => (Vec3::ZERO, self.tgt.scale),
                };
                scratch.tgt_pos[j] = pos + parent_world * (t.translation * scale);
                scratch.tgt_scale[j] = scale * (t.scale.x + t.scale.y + t.scale.z) / 3.0;
            }
            // Unit within rounding: every factor is (tracks store unit rotations, the offsets
            // are normalised once), so no per-joint normalisation on this path.
            t.rotation = parent_world.inverse() * world;
            *slot = t;
        }
        // Detached joints go where their bone's parent carries them.
        for d in &self.detached {
            if d.joint >= n || d.anchor >= n {
                continue;
            }
            let want = scratch.tgt_pos[d.anchor] + scratch.tgt_world[d.anchor] * d.offset;
            let (pos, rot, scale) = match self.tgt_parents[d.joint] {
                Some(p) => (scratch.tgt_pos[p], scratch.tgt_world[p], scratch.tgt_scale[p]),
                None => (Vec3::ZERO, self.tgt.rot, self.tgt.scale),
            };
            out[d.joint].translation = rot.inverse() * (want - pos) / scale.max(1e-12);
        }
    }

    fn desired(&self, k: usize, scratch: &Scratch) -> Quat {
        // (G_S,t · G_S,rest⁻¹) · W'_T = G_S,t · (G_S,rest⁻¹ · W'_T), the bracket precomputed.
        let (sj, _) = self.pairs[k];
        // Products of unit quaternions stay unit within rounding.
        scratch.src_rot[sj] * self.pair_offset[k]
    }

    /// A copy whose source floor is where the feet of `clip` actually rest (the 5th percentile
    /// of the lowest foot each frame), not the rest pose's: mocap files often place their
    /// ground elsewhere than the zero pose suggests.
    #[must_use]
    pub fn with_source_floor_from(&self, source: &Skeleton, clip: &Clip, src_map: &JointMap) -> Self {
        let feet: Vec<usize> = ["leftFoot", "rightFoot", "leftToes", "rightToes"]
            .iter()
            .filter_map(|b| bone(b).and_then(|b| src_map.get(b)))
            .collect();
        let frames = clip.frame_count();
        if feet.is_empty() || frames == 0 {
            return self.clone();
        }
        let step = (frames / 200).max(1);
        let mut local = source.rest_local().to_vec();
        let mut scratch = self.scratch();
        let mut lows = Vec::with_capacity(frames / step + 1);
        for f in (0..frames).step_by(step) {
            clip.sample(source, clip.frame_time(f), &mut local);
            world_fk(
                source,
                &local,
                self.src.rot,
                self.src.scale,
                &mut scratch.src_rot,
                &mut scratch.src_pos,
                &mut scratch.src_scale,
            );
            lows.push(feet.iter().map(|&j| scratch.src_pos[j].y).fold(f32::INFINITY, f32::min));
        }
        lows.sort_by(f32::total_cmp);
        let floor = lows[lows.len() / 20];
        let mut out = self.clone();
        if floor.is_finite() {
            out.src.floor = floor;
        }
        out
    }

    /// Target floor height (world, metres) and world_from_model rotation and scale.
    #[must_use]
    pub fn target_world(&self) -> (f32, Quat, f32) {
        (self.tgt.floor, self.tgt.rot, self.tgt.scale)
    }

    /// Leg lengths (thigh + shin, metres) of source and target.
    #[must_use]
    pub fn leg_lengths(&self) -> (f32, f32) {
        (self.src.leg_length, self.tgt.leg_length)
    }

    /// Rest world positions (metres) of the target joints.
    #[must_use]
    pub fn target_rest_positions(&self) -> &[Vec3] {
        &self.tgt.rest_pos
    }

    /// World rest positions of the source's joints (metres, the rest facing +Z).
    #[must_use]
    pub fn source_rest_positions(&self) -> &[Vec3] {
        &self.src.rest_pos
    }

    /// Source floor height (world, metres) and world_from_model rotation and scale.
    #[must_use]
    pub fn source_world(&self) -> (f32, Quat, f32) {
        (self.src.floor, self.src.rot, self.src.scale)
    }
}
