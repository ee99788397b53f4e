//! Clips written as VRM Animation (`.vrma`, `VRMC_vrm_animation` 1.0), which plays on any VRM
//! avatar (three-vrm, VRoid Hub, UniVRM).
//!
//! The file holds the humanoid alone, one node per mapped bone (named as the character's joint),
//! parented as VRM parents its bones, in the character's T-pose (see [`super::t_pose`]) in VRM's
//! frame (+Y up, +Z forward, metres) with every rest rotation the identity: the normalized
//! humanoid space, where a bone's rotation is its world rotation away from the T-pose. Each frame
//! of a clip is measured on the character's skeleton as
//!
//! ```text
//! D(b)     = R · G_t(b) · G_T(b)⁻¹ · R⁻¹    (world delta from the T-pose, R: model -> VRM frame)
//! local(b) = D(parent bone)⁻¹ · D(b)         (the node's rotation; hips: D(hips))
//! hips     = s · R · p_t(hips)               (the hips' position, metres)
//! ```
//! so unmapped joints between two bones (extra spine, twist joints) fold into the bone below
//! them, and a reader that turns the avatar's normalized bones by these rotations gives each of
//! its bones the same world rotation away from its own T-pose.

use glam::{Quat, Vec3};
use serde_json::{Value, json};

use super::{AvatarError, t_pose};
use crate::{
    Clip, Imported,
    io::gltf::{ExportError, glb, push_accessor},
    mapping::{Bone, HUMANOID, JointMap, bone},
    retarget,
};

/// The nearest mapped bone above `b` in VRM's hierarchy.
fn parent_bone(b: Bone, mapped: &[bool]) -> Option<Bone> {
    let mut p = HUMANOID[b].parent.and_then(bone);
    while let Some(q) = p {
        if mapped[q] {
            return Some(q);
        }
        p = HUMANOID[q].parent.and_then(bone);
    }
    None
}

/// Writes `clips` (on `imported`'s skeleton) as one VRMA with one animation per clip.
///
/// # Errors
/// The map leaves out a bone VRM requires, or the character cannot be posed.
pub fn export_vrma(imported: &Imported, map: &JointMap, clips: &[&Clip]) -> Result<Vec<u8>, AvatarError> {
    super::require_bones(map)?;
    let s = &imported.skeleton;
    let n = s.len();
    let frame = retarget::facing_from_map(s, &imported.frame, map);
    let turn = retarget::world_from_model(&frame);
    let scale = frame.metres_per_unit;
    let fk = |local: &[crate::Transform], rot: &mut Vec<Quat>, pos: &mut Vec<Vec3>, sc: &mut Vec<f32>| {
        retarget::world_fk(s, local, turn, scale, rot, pos, sc);
    };
    let (mut rest_rot, mut rest_pos, mut sc) = (vec![Quat::IDENTITY; n], vec![Vec3::ZERO; n], vec![1.0; n]);
    fk(&t_pose(imported, map)?, &mut rest_rot, &mut rest_pos, &mut sc);
    let bones: Vec<(Bone, usize)> = (0..HUMANOID.len()).filter_map(|b| map.get(b).map(|j| (b, j))).collect();
    let mut mapped = vec![false; HUMANOID.len()];
    for &(b, _) in &bones {
        mapped[b] = true;
    }
    let node_of = |b: Bone| bones.iter().position(|&(x, _)| x == b);
    // Nodes in HUMANOID order (parents first), rest rotations the identity.
    let mut nodes: Vec<Value> = Vec::with_capacity(bones.len());
    let mut roots = Vec::new();
    for (k, &(b, j)) in bones.iter().enumerate() {
        let parent = parent_bone(b, &mapped);
        let offset = match parent.and_then(|p| map.get(p)) {
            Some(pj) => rest_pos[j] - rest_pos[pj],
            None => rest_pos[j],
        };
        nodes.push(json!({ "name": s.name(j), "translation": offset.to_array() }));
        match parent.and_then(node_of) {
            Some(pk) => {
                let children = nodes[pk].as_object_mut().and_then(|o| {
                    o.entry("children").or_insert_with(|| json!([])).as_array_mut().map(|a| a.push(json!(k)))
                });
                debug_assert!(children.is_some());
            }
            None => roots.push(k),
        }
    }
    let human_bones: serde_json::Map<String, Value> =
        bones.iter().enumerate().map(|(k, &(b, _))| (HUMANOID[b].name.to_string(), json!({ "node": k }))).collect();
    let mut root = json!({
        "asset": { "version": "2.0", "generator": "Retarget Studio" },
        "scene": 0,
        "scenes": [{ "nodes": roots }],
        "nodes": nodes,
        "extensionsUsed": ["VRMC_vrm_animation"],
        "extensions": { "VRMC_vrm_animation": { "specVersion": "1.0", "humanoid": { "humanBones": human_bones } } },
    });
    let obj = root.as_object_mut().ok_or_else(|| ExportError::Document("root is not an object".into()))?;
    let mut bin: Vec<u8> = Vec::new();
    let mut push = |data: &[f32], ty: &str, count: usize, min_max: Option<(f32, f32)>| {
        push_accessor(obj, &mut bin, data, count, ty, min_max.map(|(lo, hi)| (json!([lo]), json!([hi]))))
    };
    let hips = bone("hips").and_then(node_of);
    let mut animations = Vec::new();
    let (mut rot, mut pos) = (vec![Quat::IDENTITY; n], vec![Vec3::ZERO; n]);
    let mut local = s.rest_local().to_vec();
    for clip in clips {
        let frames = clip.frame_count();
        let times: Vec<f32> = (0..frames).map(|f| clip.frame_time(f)).collect();
        let mut rotations: Vec<Vec<f32>> = vec![Vec::with_capacity(frames * 4); bones.len()];
        let mut prev: Vec<Quat> = vec![Quat::IDENTITY; bones.len()];
        let mut hips_path: Vec<f32> = Vec::with_capacity(frames * 3);
        for &t in &times {
            clip.sample(s, t, &mut local);
            fk(&local, &mut rot, &mut pos, &mut sc);
            let delta = |j: usize| (rot[j] * rest_rot[j].inverse()).normalize();
            for (k, &(b, j)) in bones.iter().enumerate() {
                let d = delta(j);
                let q = match parent_bone(b, &mapped).and_then(|p| map.get(p)) {
                    Some(pj) => delta(pj).inverse() * d,
                    None => d,
                };
                let q = crate::math::same_hemisphere(prev[k], q.normalize());
                prev[k] = q;
                rotations[k].extend(q.to_array());
            }
            if let Some(h) = bone("hips").and_then(|b| map.get(b)) {
                hips_path.extend(pos[h].to_array());
            }
        }
        let (lo, hi) = (times.first().copied().unwrap_or(0.0), times.last().copied().unwrap_or(0.0));
        let input = push(&times, "SCALAR", frames, Some((lo, hi)));
        let mut samplers = Vec::new();
        let mut channels = Vec::new();
        for (k, data) in rotations.iter().enumerate() {
            let out = push(data, "VEC4", frames, None);
            samplers.push(json!({ "input": input, "output": out, "interpolation": "LINEAR" }));
            channels.push(json!({ "sampler": samplers.len() - 1, "target": { "node": k, "path": "rotation" } }));
        }
        if let Some(h) = hips {
            let out = push(&hips_path, "VEC3", frames, None);
            samplers.push(json!({ "input": input, "output": out, "interpolation": "LINEAR" }));
            channels.push(json!({ "sampler": samplers.len() - 1, "target": { "node": h, "path": "translation" } }));
        }
        animations.push(json!({ "name": clip.name(), "samplers": samplers, "channels": channels }));
    }
    if !animations.is_empty() {
        obj.insert("animations".into(), json!(animations));
        obj.insert("buffers".into(), json!([{ "byteLength": bin.len() }]));
    }
    let json_bytes = serde_json::to_vec(&root).map_err(|e| ExportError::Document(e.to_string()))?;
    Ok(glb(json_bytes, bin)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clip_standing_in_the_t_pose_is_the_identity() {
        let demo = crate::behavior::demo::character().unwrap();
        let map = JointMap::from_report(&crate::mapping::auto_map_imported(&demo));
        let pose = t_pose(&demo, &map).unwrap();
        let h = map.get(bone("hips").unwrap()).unwrap();
        let clip = retarget::poses_to_clip("still", 0.1, &demo.skeleton, &[pose.clone(), pose]).unwrap();
        let bytes = export_vrma(&demo, &map, &[&clip]).unwrap();
        let back = crate::io::import(&bytes, Some(crate::Format::Glb), "still", &|_| None).unwrap();
        assert_eq!(back.format, crate::Format::Vrma);
        let table = back.humanoid.as_ref().unwrap();
        assert_eq!(table.joint("hips"), Some(demo.skeleton.name(h)));
        // Standing in its T-pose, every bone's rotation is the identity.
        let c = &back.clips[0];
        let mut local = back.skeleton.rest_local().to_vec();
        c.sample(&back.skeleton, 0.05, &mut local);
        for (j, t) in local.iter().enumerate() {
            assert!(t.rotation.angle_between(Quat::IDENTITY) < 1e-3, "{}: {:?}", back.skeleton.name(j), t.rotation);
        }
    }
}
