//! GLB writer: the character as it was read (nodes, skins, meshes, extensions) plus new animations.

use glam::{Mat4, Quat, Vec3};
use serde_json::{Value, json};

use crate::{io::Imported, math::Transform, motion::Clip};

/// Why a GLB could not be written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExportError {
    /// The kept document is not a JSON object as expected.
    #[error("the source glTF document is malformed: {0}")]
    Document(String),
    /// A clip does not fit the character's skeleton.
    #[error("clip {clip:?} animates joint #{joint}, but the character has {count} joints")]
    ClipMismatch {
        /// Clip name.
        clip: String,
        /// Offending joint index.
        joint: usize,
        /// Joints in the skeleton.
        count: usize,
    },
    /// The output would exceed the 4 GiB GLB limit.
    #[error("the GLB would be larger than 4 GiB")]
    TooLarge,
}

/// Writes a `.glb` with the character of `imported` and `clips` (on its skeleton) as new
/// animations, after any animations the file already had. A character without a glTF source
/// (a BVH skeleton, an FBX character) is written as a node hierarchy with its meshes, skins and
/// base-colour materials.
pub fn export_glb(imported: &Imported, clips: &[&Clip]) -> Result<Vec<u8>, ExportError> {
    let plain: Vec<(&Clip, Value)> = clips.iter().map(|c| (*c, Value::Null)).collect();
    export_glb_library(imported, &plain)
}

/// [`export_glb`] with each animation's `extras` (an animation library's clips keep their
/// category and other facts this way; `Value::Null` writes none).
pub fn export_glb_library(imported: &Imported, clips: &[(&Clip, Value)]) -> Result<Vec<u8>, ExportError> {
    build(imported, clips, None)?.pack()
}

/// Morph-target weights over time, to play with a clip: per mesh with morph targets (by its
/// [`Imported::morph_key`]: its index in the character's glTF document, if it has one), the weight of every one of its targets at each of the clip's
/// frames, frame-major (`frames × targets`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MorphWeights {
    /// `(mesh, targets, weights)` per animated mesh.
    pub meshes: Vec<(usize, usize, Vec<f32>)>,
}

/// [`export_glb`] with one clip whose animation also sets morph weights (`weights` channels on
/// every node that shows an animated mesh), as a talking face plays with its head and jaw. A
/// mesh whose target count does not match is left out.
pub fn export_glb_with_morphs(imported: &Imported, clip: &Clip, morphs: &MorphWeights) -> Result<Vec<u8>, ExportError> {
    let mut built = build(imported, &[(clip, Value::Null)], None)?;
    add_morph_channels(&mut built, imported.gltf.as_ref().map(|d| &d.json), clip, morphs)?;
    let obj = built.root.as_object_mut().ok_or_else(|| ExportError::Document("root is not an object".into()))?;
    // An animation must have a channel: a clip with no track and no morphs is not written.
    if let Some(anims) = obj.get_mut("animations").and_then(Value::as_array_mut) {
        anims.retain(|a| a.get("channels").and_then(Value::as_array).is_some_and(|c| !c.is_empty()));
        if anims.is_empty() {
            obj.remove("animations");
        }
    }
    built.pack()
}

/// Adds the `weights` channels of `morphs` to the last animation of `built` (the clip's), on
/// every node of the source document `source` that shows an animated mesh and still does in
/// `built`; without a source document, on the nodes `built` made for the meshes.
fn add_morph_channels(
    built: &mut Built,
    source: Option<&Value>,
    clip: &Clip,
    morphs: &MorphWeights,
) -> Result<(), ExportError> {
    let frames = clip.frame_count();
    // (morph key, node) of every node that shows a mesh.
    let mesh_nodes: Vec<(usize, usize)> = match source {
        Some(src) => src
            .get("nodes")
            .and_then(Value::as_array)
            .map(|nodes| {
                nodes.iter().enumerate().filter_map(|(i, n)| Some((n.get("mesh")?.as_u64()? as usize, i))).collect()
            })
            .unwrap_or_default(),
        None => built.morph_nodes.clone(),
    };
    let obj = built.root.as_object_mut().ok_or_else(|| ExportError::Document("root is not an object".into()))?;
    let out_targets = |obj: &serde_json::Map<String, Value>, node: usize| -> Option<usize> {
        let mesh = obj.get("nodes")?.get(node)?.get("mesh")?.as_u64()? as usize;
        let prims = obj.get("meshes")?.get(mesh)?.get("primitives")?.as_array()?;
        prims.first()?.get("targets").and_then(Value::as_array).map(Vec::len)
    };
    let mut channels: Vec<(usize, usize)> = Vec::new(); // (node, morph entry)
    for (k, (mesh, targets, weights)) in morphs.meshes.iter().enumerate() {
        if weights.len() != frames * targets || *targets == 0 {
            continue;
        }
        for &(key, node) in &mesh_nodes {
            if key == *mesh && out_targets(obj, node) == Some(*targets) {
                channels.push((node, k));
            }
        }
    }
    if channels.is_empty() || frames == 0 {
        return Ok(());
    }
    // The clip's key times, else new ones.
    let last = obj.get("animations").and_then(Value::as_array).and_then(|a| a.last()).cloned();
    let input = last.as_ref().and_then(|a| a.pointer("/samplers/0/input")).and_then(Value::as_u64).map(|i| i as usize);
    let input = match input {
        Some(i) => i,
        None => {
            let times: Vec<f32> = (0..frames).map(|f| clip.frame_time(f)).collect();
            let (lo, hi) = (times[0], times[frames - 1]);
            push_accessor(obj, &mut built.bin, &times, frames, "SCALAR", Some((json!([lo]), json!([hi]))))
        }
    };
    let mut outputs = vec![None; morphs.meshes.len()];
    let mut samplers = Vec::new();
    let mut new_channels = Vec::new();
    let first_sampler = last.as_ref().and_then(|a| a.get("samplers")).and_then(Value::as_array).map_or(0, Vec::len);
    for (node, k) in channels {
        let (_, targets, weights) = &morphs.meshes[k];
        let out = *outputs[k]
            .get_or_insert_with(|| push_accessor(obj, &mut built.bin, weights, frames * targets, "SCALAR", None));
        samplers.push(json!({"input": input, "output": out, "interpolation": "LINEAR"}));
        new_channels
            .push(json!({"sampler": first_sampler + samplers.len() - 1, "target": {"node": node, "path": "weights"}}));
    }
    let anims = obj.entry("animations").or_insert_with(|| json!([]));
    let anims = anims.as_array_mut().ok_or_else(|| ExportError::Document("animations is not a list".into()))?;
    if anims.is_empty() {
        anims.push(json!({"name": clip.name(), "samplers": [], "channels": []}));
    }
    let anim = anims.last_mut().ok_or_else(|| ExportError::Document("no animation".into()))?;
    for (key, items) in [("samplers", samplers), ("channels", new_channels)] {
        let list = anim.as_object_mut().map(|o| o.entry(key).or_insert_with(|| json!([])));
        if let Some(Value::Array(l)) = list {
            l.extend(items);
        }
    }
    Ok(())
}

/// A glTF document being written: its JSON, its one binary buffer, and the node of every joint.
pub(crate) struct Built {
    /// The document JSON.
    pub root: Value,
    /// The binary chunk.
    pub bin: Vec<u8>,
    /// glTF node of every skeleton joint.
    pub joint_nodes: Vec<usize>,
    /// For a document built without a source document: the node of each mesh with morph targets,
    /// by its morph key.
    pub morph_nodes: Vec<(usize, usize)>,
}

impl Built {
    /// Declares the buffer and the generator and packs the GLB.
    pub fn pack(self) -> Result<Vec<u8>, ExportError> {
        let Self { mut root, mut bin, .. } = self;
        align4(&mut bin);
        let obj = root.as_object_mut().ok_or_else(|| ExportError::Document("root is not an object".into()))?;
        if bin.is_empty() {
            obj.remove("buffers");
        } else {
            obj.insert("buffers".into(), json!([{"byteLength": bin.len()}]));
        }
        let asset = obj.entry("asset").or_insert_with(|| json!({"version": "2.0"}));
        asset["generator"] = json!("Retarget Studio");
        let json_bytes = serde_json::to_vec(&root).map_err(|e| ExportError::Document(e.to_string()))?;
        glb(json_bytes, bin)
    }
}

/// The document of [`export_glb_library`], unpacked; with `rest`, every joint's node stands in
/// that pose (joint-local transforms on the skeleton) instead of the file's.
pub(crate) fn build(
    imported: &Imported,
    clips: &[(&Clip, Value)],
    rest: Option<&[Transform]>,
) -> Result<Built, ExportError> {
    let skeleton = &imported.skeleton;
    let mut bin: Vec<u8> = Vec::new();
    let mut morph_nodes = Vec::new();
    let (mut root, joint_nodes, joint_pre): (Value, Vec<usize>, Vec<Mat4>) = match &imported.gltf {
        Some(doc) => {
            let mut root = doc.json.clone();
            let obj = root.as_object_mut().ok_or_else(|| ExportError::Document("root is not an object".into()))?;
            // Merge every buffer into the GLB binary chunk.
            let mut base = Vec::with_capacity(doc.buffers.len());
            for b in &doc.buffers {
                align4(&mut bin);
                base.push(bin.len());
                bin.extend_from_slice(b);
            }
            if let Some(views) = obj.get_mut("bufferViews").and_then(Value::as_array_mut) {
                for v in views {
                    let old = v.get("buffer").and_then(Value::as_u64).unwrap_or(0) as usize;
                    let off = v.get("byteOffset").and_then(Value::as_u64).unwrap_or(0) as usize;
                    let b = base.get(old).copied().unwrap_or(0);
                    v["buffer"] = json!(0);
                    v["byteOffset"] = json!(b + off);
                }
            }
            // Embed images that were given by URI.
            let mut new_views = Vec::new();
            if let Some(images) = obj.get_mut("images").and_then(Value::as_array_mut) {
                for (i, img) in images.iter_mut().enumerate() {
                    if let Some(Some((bytes, mime))) = doc.uri_images.get(i)
                        && let Some(o) = img.as_object_mut()
                    {
                        align4(&mut bin);
                        new_views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()}));
                        bin.extend_from_slice(bytes);
                        o.remove("uri");
                        o.insert("mimeType".into(), json!(mime));
                        o.insert("bufferView".into(), json!(usize::MAX)); // patched below
                    }
                }
            }
            let views = obj.entry("bufferViews").or_insert_with(|| json!([]));
            let views =
                views.as_array_mut().ok_or_else(|| ExportError::Document("bufferViews is not a list".into()))?;
            let first_new = views.len();
            views.extend(new_views);
            if let Some(images) = obj.get_mut("images").and_then(Value::as_array_mut) {
                let mut k = first_new;
                for img in images {
                    if img.get("bufferView").and_then(Value::as_u64) == Some(usize::MAX as u64) {
                        img["bufferView"] = json!(k);
                        k += 1;
                    }
                }
            }
            drop_empty_meshes(obj);
            normalize_weights(obj, &mut bin);
            (root, doc.joint_nodes.clone(), doc.joint_pre.clone())
        }
        None => {
            let mut nodes = Vec::with_capacity(skeleton.len());
            for j in 0..skeleton.len() {
                let t = skeleton.rest_local()[j];
                let children: Vec<usize> = skeleton.children(j).collect();
                let mut n = json!({
                    "name": skeleton.name(j),
                    "translation": t.translation.to_array(),
                    "rotation": t.rotation.normalize().to_array(),
                });
                if t.scale != Vec3::ONE {
                    n["scale"] = json!(t.scale.to_array());
                }
                if !children.is_empty() {
                    n["children"] = json!(children);
                }
                nodes.push(n);
            }
            let mut root = json!({
                "asset": {"version": "2.0", "generator": "Retarget Studio"},
                "scene": 0,
                "scenes": [{"nodes": [0]}],
                "nodes": nodes,
            });
            // The character's meshes (an FBX character's, say), skinned to the joint nodes.
            if let Some(obj) = root.as_object_mut() {
                morph_nodes = super::export_meshes::add_meshes(obj, &mut bin, imported);
            }
            (root, (0..skeleton.len()).collect(), vec![Mat4::IDENTITY; skeleton.len()])
        }
    };

    if let Some(rest) = rest {
        set_rest(&mut root, rest, &joint_nodes, &joint_pre)?;
    }
    for (clip, extras) in clips {
        if let Some(t) = clip.tracks().iter().find(|t| t.joint >= skeleton.len()) {
            return Err(ExportError::ClipMismatch { clip: clip.name().into(), joint: t.joint, count: skeleton.len() });
        }
        add_animation(&mut root, &mut bin, imported, clip, extras, &joint_nodes, &joint_pre)?;
    }
    Ok(Built { root, bin, joint_nodes, morph_nodes })
}

/// Sets every joint's node to `rest` (joint-local), through the node's `joint_pre`.
fn set_rest(
    root: &mut Value,
    rest: &[Transform],
    joint_nodes: &[usize],
    joint_pre: &[Mat4],
) -> Result<(), ExportError> {
    let nodes =
        root.get_mut("nodes").and_then(Value::as_array_mut).ok_or_else(|| ExportError::Document("no nodes".into()))?;
    for (j, t) in rest.iter().enumerate() {
        let (Some(&n), Some(pre)) = (joint_nodes.get(j), joint_pre.get(j)) else { continue };
        let Some(node) = nodes.get_mut(n).and_then(Value::as_object_mut) else { continue };
        let local = if pre.abs_diff_eq(Mat4::IDENTITY, 1e-7) {
            *t
        } else {
            Transform::from_mat4(&(pre.inverse() * t.to_mat4()))
        };
        node.remove("matrix");
        node.insert("translation".into(), json!(local.translation.to_array()));
        node.insert("rotation".into(), json!(local.rotation.normalize().to_array()));
        if local.scale.abs_diff_eq(Vec3::ONE, 1e-6) {
            node.remove("scale");
        } else {
            node.insert("scale".into(), json!(local.scale.to_array()));
        }
    }
    Ok(())
}

fn add_animation(
    root: &mut Value,
    bin: &mut Vec<u8>,
    imported: &Imported,
    clip: &Clip,
    extras: &Value,
    joint_nodes: &[usize],
    joint_pre: &[Mat4],
) -> Result<(), ExportError> {
    let skeleton = &imported.skeleton;
    let frames = clip.frame_count();
    let times: Vec<f32> = (0..frames).map(|f| clip.frame_time(f)).collect();
    let mut pose = skeleton.rest_local().to_vec();
    // Node-local samples per animated joint.
    let animated: Vec<usize> = clip.tracks().iter().map(|t| t.joint).collect();
    let mut tr: Vec<Vec<Vec3>> = vec![Vec::with_capacity(frames); animated.len()];
    let mut ro: Vec<Vec<Quat>> = vec![Vec::with_capacity(frames); animated.len()];
    let mut sc: Vec<Vec<Vec3>> = vec![Vec::with_capacity(frames); animated.len()];
    let inv_pre: Vec<Mat4> = animated.iter().map(|&j| joint_pre[j].inverse()).collect();
    for &t in &times {
        clip.sample(skeleton, t, &mut pose);
        for (k, &j) in animated.iter().enumerate() {
            let local = if inv_pre[k].abs_diff_eq(Mat4::IDENTITY, 1e-7) {
                pose[j]
            } else {
                Transform::from_mat4(&(inv_pre[k] * pose[j].to_mat4()))
            };
            tr[k].push(local.translation);
            let q = local.rotation.normalize();
            let q = match ro[k].last() {
                Some(prev) => crate::math::same_hemisphere(*prev, q),
                None => q,
            };
            ro[k].push(q);
            sc[k].push(local.scale);
        }
    }
    let obj = root.as_object_mut().ok_or_else(|| ExportError::Document("root is not an object".into()))?;
    let min_t = times.first().copied().unwrap_or(0.0);
    let max_t = times.last().copied().unwrap_or(0.0);
    let input = push_accessor(obj, bin, &times, frames, "SCALAR", Some((json!([min_t]), json!([max_t]))));
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    for (k, &j) in animated.iter().enumerate() {
        let track = &clip.tracks()[k];
        let node = joint_nodes[j];
        let mut add = |obj: &mut serde_json::Map<String, Value>, data: Vec<f32>, ty: &str, path: &str| {
            let out = push_accessor(obj, bin, &data, frames, ty, None);
            samplers.push(json!({"input": input, "output": out, "interpolation": "LINEAR"}));
            channels.push(json!({"sampler": samplers.len() - 1, "target": {"node": node, "path": path}}));
        };
        add(obj, ro[k].iter().flat_map(|q| q.to_array()).collect(), "VEC4", "rotation");
        if track.translation.is_some() || j == 0 {
            add(obj, tr[k].iter().flat_map(|v| v.to_array()).collect(), "VEC3", "translation");
        }
        if track.scale.is_some() {
            add(obj, sc[k].iter().flat_map(|v| v.to_array()).collect(), "VEC3", "scale");
        }
    }
    let anims = obj.entry("animations").or_insert_with(|| json!([]));
    if let Some(a) = anims.as_array_mut() {
        let mut anim = json!({"name": clip.name(), "samplers": samplers, "channels": channels});
        if !extras.is_null() {
            anim["extras"] = extras.clone();
        }
        a.push(anim);
    }
    Ok(())
}

/// Appends float data as a new bufferView + accessor; returns the accessor index.
pub(crate) fn push_accessor(
    obj: &mut serde_json::Map<String, Value>,
    bin: &mut Vec<u8>,
    data: &[f32],
    count: usize,
    ty: &str,
    min_max: Option<(Value, Value)>,
) -> usize {
    let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
    push_data(obj, bin, &bytes, FLOAT, count, ty, min_max)
}

/// `m` with its last row exactly (0, 0, 0, 1), as glTF requires of an inverse bind matrix
/// (an inversion leaves 0.99999994).
pub(super) fn affine(mut m: Mat4) -> Mat4 {
    m.x_axis.w = 0.0;
    m.y_axis.w = 0.0;
    m.z_axis.w = 0.0;
    m.w_axis.w = 1.0;
    m
}

/// glTF component types.
pub(super) const FLOAT: u32 = 5126;
pub(super) const UNSIGNED_SHORT: u32 = 5123;
pub(super) const UNSIGNED_INT: u32 = 5125;

/// Appends little-endian `bytes` as a new bufferView and an accessor of `count` elements of
/// `ty` (`SCALAR`, `VEC3`, ...) and `component`; returns the accessor index.
pub(super) fn push_data(
    obj: &mut serde_json::Map<String, Value>,
    bin: &mut Vec<u8>,
    bytes: &[u8],
    component: u32,
    count: usize,
    ty: &str,
    min_max: Option<(Value, Value)>,
) -> usize {
    align4(bin);
    let offset = bin.len();
    bin.extend_from_slice(bytes);
    let views = obj.entry("bufferViews").or_insert_with(|| json!([]));
    let view_index = views.as_array().map_or(0, Vec::len);
    if let Some(v) = views.as_array_mut() {
        v.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len()}));
    }
    let mut acc = json!({"bufferView": view_index, "componentType": component, "count": count, "type": ty});
    if let Some((min, max)) = min_max {
        acc["min"] = min;
        acc["max"] = max;
    }
    let accessors = obj.entry("accessors").or_insert_with(|| json!([]));
    let index = accessors.as_array().map_or(0, Vec::len);
    if let Some(a) = accessors.as_array_mut() {
        a.push(acc);
    }
    index
}

/// Rewrites float `WEIGHTS_0` accessors whose vertex weights do not sum to one (as some exporters
/// write them and glTF forbids) as normalised copies, so the written file is valid where the
/// character's was not. Primitives with more weight sets, or normalised or sparse weights, are
/// left as they are.
fn normalize_weights(obj: &mut serde_json::Map<String, Value>, bin: &mut Vec<u8>) {
    let mut attrs: Vec<(usize, usize, usize)> = Vec::new();
    for (m, mesh) in obj.get("meshes").and_then(Value::as_array).into_iter().flatten().enumerate() {
        for (p, prim) in mesh.get("primitives").and_then(Value::as_array).into_iter().flatten().enumerate() {
            let a = prim.get("attributes");
            if let Some(w) = a.and_then(|a| a.get("WEIGHTS_0")).and_then(Value::as_u64)
                && a.and_then(|a| a.get("WEIGHTS_1")).is_none()
            {
                attrs.push((m, p, w as usize));
            }
        }
    }
    let mut rewritten: std::collections::HashMap<usize, usize> = std::collections::HashMap::new();
    for (m, p, acc) in attrs {
        let new = match rewritten.get(&acc) {
            Some(&n) => Some(n),
            None => normalized_copy(obj, bin, acc).inspect(|&n| {
                rewritten.insert(acc, n);
            }),
        };
        if let Some(n) = new {
            obj["meshes"][m]["primitives"][p]["attributes"]["WEIGHTS_0"] = json!(n);
        }
    }
}

/// A normalised copy of float VEC4 accessor `acc` when some element's weights do not sum to one
/// (an element weighing nothing follows its first joint).
fn normalized_copy(obj: &mut serde_json::Map<String, Value>, bin: &mut Vec<u8>, acc: usize) -> Option<usize> {
    let a = obj.get("accessors")?.get(acc)?;
    if a.get("componentType")?.as_u64()? != u64::from(FLOAT)
        || a.get("type")?.as_str()? != "VEC4"
        || a.get("sparse").is_some()
    {
        return None;
    }
    let count = a.get("count")?.as_u64()? as usize;
    let view = obj.get("bufferViews")?.get(a.get("bufferView")?.as_u64()? as usize)?;
    let start = view.get("byteOffset").and_then(Value::as_u64).unwrap_or(0) as usize
        + a.get("byteOffset").and_then(Value::as_u64).unwrap_or(0) as usize;
    let stride = view.get("byteStride").and_then(Value::as_u64).map_or(16, |s| s as usize);
    let mut weights = Vec::with_capacity(count);
    for i in 0..count {
        let at = start + i * stride;
        let bytes = bin.get(at..at + 16)?;
        let w: [f32; 4] = std::array::from_fn(|k| {
            f32::from_le_bytes([bytes[4 * k], bytes[4 * k + 1], bytes[4 * k + 2], bytes[4 * k + 3]])
        });
        weights.push(w);
    }
    if weights.iter().all(|w| (w.iter().sum::<f32>() - 1.0).abs() <= 1e-6) {
        return None;
    }
    let bytes: Vec<u8> = weights
        .iter()
        .flat_map(|w| {
            let sum: f32 = w.iter().sum();
            let unit = if sum > 0.0 { w.map(|x| x / sum) } else { [1.0, 0.0, 0.0, 0.0] };
            unit.into_iter().flat_map(f32::to_le_bytes)
        })
        .collect();
    Some(push_data(obj, bin, &bytes, FLOAT, count, "VEC4", None))
}

/// Removes meshes without primitives (the import left out every primitive, say for data it could
/// not decode; glTF wants at least one): the nodes that held one lose it with their skin and
/// morph weights, the other nodes' mesh indices follow.
fn drop_empty_meshes(obj: &mut serde_json::Map<String, Value>) {
    let Some(meshes) = obj.get_mut("meshes").and_then(Value::as_array_mut) else { return };
    let empty: Vec<usize> = meshes
        .iter()
        .enumerate()
        .filter(|(_, m)| m.get("primitives").and_then(Value::as_array).is_none_or(Vec::is_empty))
        .map(|(i, _)| i)
        .collect();
    if empty.is_empty() {
        return;
    }
    let mut i = 0;
    meshes.retain(|_| {
        i += 1;
        !empty.contains(&(i - 1))
    });
    for node in obj.get_mut("nodes").and_then(Value::as_array_mut).into_iter().flatten() {
        let Some(old) = node.get("mesh").and_then(Value::as_u64).map(|m| m as usize) else { continue };
        let Some(n) = node.as_object_mut() else { continue };
        if empty.contains(&old) {
            for key in ["mesh", "skin", "weights"] {
                n.remove(key);
            }
        } else {
            n.insert("mesh".into(), json!(old - empty.iter().filter(|&&e| e < old).count()));
        }
    }
}

pub(super) fn align4(v: &mut Vec<u8>) {
    while !v.len().is_multiple_of(4) {
        v.push(0);
    }
}

/// A GLB container from a JSON document and a binary chunk (left out when empty), each padded
/// to four bytes.
pub fn glb(mut json: Vec<u8>, mut bin: Vec<u8>) -> Result<Vec<u8>, ExportError> {
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    align4(&mut bin);
    let total = 12 + 8 + json.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let total32 = u32::try_from(total).map_err(|_| ExportError::TooLarge)?;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total32.to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    if !bin.is_empty() {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn floats(v: &[f32]) -> Vec<u8> {
        v.iter().flat_map(|x| x.to_le_bytes()).collect()
    }

    fn read(obj: &serde_json::Map<String, Value>, bin: &[u8], acc: usize) -> Vec<f32> {
        let a = &obj["accessors"][acc];
        let view = &obj["bufferViews"][a["bufferView"].as_u64().unwrap_or(0) as usize];
        let start = view["byteOffset"].as_u64().unwrap_or(0) as usize;
        let n = a["count"].as_u64().unwrap_or(0) as usize * 4;
        bin[start..start + 4 * n].chunks(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
    }

    /// Weights that do not sum to one are written as a normalised copy (shared accessors once);
    /// normalised ones, and primitives with a second weight set, are left alone.
    #[test]
    fn vertex_weights_are_normalised_where_the_file_has_them_off() {
        let off = floats(&[0.6, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let fine = floats(&[0.25, 0.75, 0.0, 0.0]);
        let mut bin = off.clone();
        bin.extend_from_slice(&fine);
        let doc = json!({
            "bufferViews": [
                {"buffer": 0, "byteOffset": 0, "byteLength": off.len()},
                {"buffer": 0, "byteOffset": off.len(), "byteLength": fine.len()}
            ],
            "accessors": [
                {"bufferView": 0, "componentType": FLOAT, "count": 2, "type": "VEC4"},
                {"bufferView": 1, "componentType": FLOAT, "count": 1, "type": "VEC4"}
            ],
            "meshes": [
                {"primitives": [{"attributes": {"WEIGHTS_0": 0}}, {"attributes": {"WEIGHTS_0": 0}}]},
                {"primitives": [{"attributes": {"WEIGHTS_0": 1}}, {"attributes": {"WEIGHTS_0": 0, "WEIGHTS_1": 1}}]}
            ]
        });
        let Value::Object(mut obj) = doc else { unreachable!("an object") };
        normalize_weights(&mut obj, &mut bin);
        let attr = |m: usize, p: usize| obj["meshes"][m]["primitives"][p]["attributes"]["WEIGHTS_0"].as_u64();
        assert_eq!(obj["accessors"].as_array().map(Vec::len), Some(3), "one copy for the shared accessor");
        assert_eq!((attr(0, 0), attr(0, 1), attr(1, 0), attr(1, 1)), (Some(2), Some(2), Some(1), Some(0)));
        let w = read(&obj, &bin, 2);
        assert!((w[0] - 0.6 / 1.1).abs() < 1e-6 && (w[1] - 0.5 / 1.1).abs() < 1e-6, "{w:?}");
        assert_eq!(&w[4..], &[1.0, 0.0, 0.0, 0.0], "a vertex weighing nothing follows its first joint");
        assert_eq!(read(&obj, &bin, 0), [0.6, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], "the original is left as it was");
    }
}
