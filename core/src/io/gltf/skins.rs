//! glTF import, the skins: inverse bind matrices, the bind pose they give, the choice between
//! bind pose and node transforms as the rest pose, and the skins remapped to skeleton joints.

use std::collections::HashMap;

use glam::{Mat4, Vec3};

use super::{
    Skin,
    nodes::{NodeTree, RawRig, node_name},
};
use crate::{
    io::{ImportError, RestInfo, RestSource},
    math::{Transform, quat_angle},
    skeleton::{RawSkeleton, Skeleton},
};

/// A skin as the file gives it, by node.
pub(super) struct FileSkin {
    /// Skin name, or `skin{i}`.
    name: String,
    /// Joint node of each slot.
    joints: Vec<usize>,
    /// Inverse bind matrix of each slot (empty when the file gives none).
    ibms: Vec<Mat4>,
}

/// The skins and the bind pose they give.
pub(super) struct BindPose {
    /// The skins, in file order.
    pub skins: Vec<FileSkin>,
    /// Bind-pose world matrix of every joint node with a usable inverse bind matrix.
    pub world: HashMap<usize, Mat4>,
}

/// Reads every skin's inverse bind matrices and places the bind pose in the world.
///
/// At bind time `joint_world * ibm = M` for every joint, where M places the mesh data in the
/// world; the spec says M = identity, exporters differ (mesh node or armature space; gltfpack's
/// quantized meshes: the mesh node's own transform, which dequantizes). M cancels
/// between parent and child, so only the root's placement depends on it; the candidate that best
/// matches the node transforms is used. `roots` are the joint roots (their parents are candidates).
pub(super) fn read_bind_pose(
    skins_doc: &[gltf::Skin],
    tree: &NodeTree,
    roots: &[usize],
    buffers: &[Vec<u8>],
    warnings: &mut Vec<String>,
) -> Result<BindPose, ImportError> {
    let mut ibm_of: HashMap<usize, Mat4> = HashMap::new();
    let mut skins: Vec<FileSkin> = Vec::new();
    let mut m_candidates: Vec<Mat4> = vec![Mat4::IDENTITY];
    for s in skins_doc {
        let skin = read_skin(s, buffers)?;
        keep_invertible(s.index(), &skin, tree, &mut ibm_of, warnings);
        for mesh_node in tree.nodes.iter().filter(|n| n.skin().is_some_and(|k| k.index() == s.index())) {
            m_candidates.push(tree.world[mesh_node.index()]);
            // gltfpack quantizes positions and folds their dequantization, which it also writes
            // as the mesh node's own transform, into the inverse bind matrices.
            m_candidates.push(Mat4::from_cols_array_2d(&mesh_node.transform().matrix()));
        }
        skins.push(skin);
    }
    for &r in roots {
        if let Some(p) = tree.parent[r] {
            m_candidates.push(tree.world[p]);
        }
    }
    let mesh_space = best_mesh_space(&m_candidates, &ibm_of, &tree.world);
    let world: HashMap<usize, Mat4> = ibm_of.iter().map(|(&n, ibm)| (n, mesh_space * ibm.inverse())).collect();
    Ok(BindPose { skins, world })
}

/// One skin's joints and inverse bind matrices; fewer matrices than joints is an error.
fn read_skin(s: &gltf::Skin, buffers: &[Vec<u8>]) -> Result<FileSkin, ImportError> {
    let reader = s.reader(|b| buffers.get(b.index()).map(Vec::as_slice));
    let ibms: Vec<Mat4> = match reader.read_inverse_bind_matrices() {
        Some(it) => it.map(|m| Mat4::from_cols_array_2d(&m)).collect(),
        None => Vec::new(),
    };
    let joints: Vec<usize> = s.joints().map(|j| j.index()).collect();
    if !ibms.is_empty() && ibms.len() < joints.len() {
        return Err(ImportError::gltf(
            format!("skins[{}].inverseBindMatrices", s.index()),
            format!("has {} matrices for {} joints", ibms.len(), joints.len()),
        ));
    }
    let name = s.name().map_or_else(|| format!("skin{}", s.index()), str::to_string);
    Ok(FileSkin { name, joints, ibms })
}

/// Records the skin's invertible inverse bind matrices in `ibm_of` (the first skin to give a
/// joint one wins); a singular one is left out with a warning.
fn keep_invertible(
    skin_index: usize,
    skin: &FileSkin,
    tree: &NodeTree,
    ibm_of: &mut HashMap<usize, Mat4>,
    warnings: &mut Vec<String>,
) {
    for (slot, &n) in skin.joints.iter().enumerate() {
        if let Some(m) = skin.ibms.get(slot) {
            if m.is_finite() && m.determinant().abs() > 1e-30 && m.inverse().is_finite() {
                ibm_of.entry(n).or_insert(*m);
            } else {
                warnings.push(format!(
                    "skins[{skin_index}]: the inverse bind matrix of joint {:?} is singular; node transforms are used for it",
                    node_name(&tree.nodes[n])
                ));
            }
        }
    }
}

/// The candidate mesh placement M whose bind pose best matches the node pose `world`.
fn best_mesh_space(candidates: &[Mat4], ibm_of: &HashMap<usize, Mat4>, world: &[Mat4]) -> Mat4 {
    let mismatch = |m: &Mat4| -> f32 {
        let mut d: Vec<f32> = ibm_of
            .iter()
            .map(|(&n, ibm)| ((*m * ibm.inverse()).w_axis - world[n].w_axis).truncate().length())
            .collect();
        // A low percentile: the right M matches the joints the node pose did not move exactly,
        // however many others (arms in an A-pose over a T-pose bind) it moved.
        d.sort_by(f32::total_cmp);
        d.get(d.len() / 5).copied().unwrap_or(0.0)
    };
    candidates.iter().copied().min_by(|a, b| mismatch(a).total_cmp(&mismatch(b))).unwrap_or(Mat4::IDENTITY)
}

/// Decides the rest pose: the bind pose where it differs from the node transforms (then the raw
/// skeleton's rest is replaced, with a warning), else the node transforms.
pub(super) fn choose_rest(rig: &mut RawRig, warnings: &mut Vec<String>) -> RestInfo {
    let height_guess = extent(&rig.node_rest_world).max(1e-6);
    let mut max_pos = 0.0f32;
    let mut max_deg = 0.0f32;
    let has_bind = rig.bind_rest_world.iter().any(Option::is_some);
    for (i, b) in rig.bind_rest_world.iter().enumerate() {
        if let Some(b) = b {
            let a = Transform::from_mat4(&rig.node_rest_world[i]);
            let bt = Transform::from_mat4(b);
            max_pos = max_pos.max(a.translation.distance(bt.translation) / height_guess);
            max_deg = max_deg.max(quat_angle(a.rotation, bt.rotation).to_degrees());
        }
    }
    let use_bind = has_bind && (max_pos > 1e-3 || max_deg > 0.5);
    if use_bind {
        rest_from_bind(&mut rig.raw, &rig.bind_rest_world);
        warnings.push(format!(
            "the node transforms hold a pose that differs from the bind pose (up to {:.1}% of the height, {max_deg:.1}°); the bind pose from inverseBindMatrices is used as the rest pose",
            max_pos * 100.0
        ));
    }
    RestInfo {
        source: if use_bind { RestSource::InverseBindMatrices } else { RestSource::NodeTransforms },
        node_vs_bind_position: has_bind.then_some(max_pos),
        node_vs_bind_degrees: has_bind.then_some(max_deg),
    }
}

/// Sets the raw joints' rest to the bind pose: bind world where given; elsewhere the parent's
/// rest world times the joint's own local. Non-finite locals keep the node transform.
fn rest_from_bind(raw: &mut RawSkeleton, bind_rest_world: &[Option<Mat4>]) {
    let count = bind_rest_world.len();
    let mut rest_world: Vec<Option<Mat4>> = bind_rest_world.to_vec();
    for start in 0..count {
        let mut chain = Vec::new();
        let mut cur = Some(start);
        while let Some(c) = cur {
            if rest_world[c].is_some() {
                break;
            }
            chain.push(c);
            cur = raw.joints[c].parent;
        }
        for &c in chain.iter().rev() {
            let pw = raw.joints[c].parent.and_then(|p| rest_world[p]).unwrap_or(Mat4::IDENTITY);
            rest_world[c] = Some(pw * raw.joints[c].rest.to_mat4());
        }
    }
    let rest_world: Vec<Mat4> = rest_world.into_iter().map(|m| m.unwrap_or(Mat4::IDENTITY)).collect();
    for i in 0..count {
        let parent_world = raw.joints[i].parent.map_or(Mat4::IDENTITY, |p| rest_world[p]);
        let l = parent_world.inverse() * rest_world[i];
        if l.is_finite() {
            raw.joints[i].rest = Transform::from_mat4(&l);
        }
    }
}

/// Largest extent of the matrices' translations along any axis.
fn extent(world: &[Mat4]) -> f32 {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for m in world {
        let p = m.w_axis.truncate();
        lo = lo.min(p);
        hi = hi.max(p);
    }
    (hi - lo).max_element().max(0.0)
}

/// The skins with skeleton joint indices; a skin without inverse bind matrices gets the inverse of
/// the rest pose.
pub(super) fn skeleton_skins(
    skins: Vec<FileSkin>,
    skeleton: &Skeleton,
    node_to_joint: &HashMap<usize, usize>,
) -> Vec<Skin> {
    skins
        .into_iter()
        .map(|FileSkin { name, joints, ibms }| {
            let model = skeleton.rest_model();
            let js: Vec<usize> = joints.iter().map(|n| node_to_joint[n]).collect();
            let inverse_bind = if ibms.is_empty() { js.iter().map(|&j| model[j].inverse()).collect() } else { ibms };
            Skin { name, joints: js, inverse_bind }
        })
        .collect()
}
