//! Binding a written document's skinned meshes to the pose its nodes stand in: every skinned
//! vertex (position, normal, tangent, morph-target deltas) is skinned once into that pose and
//! every inverse bind matrix becomes the inverse of its joint's world matrix, so the bind pose
//! and the node pose are one and the same (what a reader takes as the rest, whichever it reads).

use std::collections::{HashMap, HashSet};

use glam::{Mat4, Quat, Vec3, Vec4};
use serde_json::{Value, json};

use super::{
    attributes::read_f32,
    export::{Built, ExportError, FLOAT, affine, push_data},
};

/// World matrix of every node of the default scene (nodes outside it: their local matrix).
pub(crate) fn node_worlds(root: &Value) -> Vec<Mat4> {
    let nodes = root.get("nodes").and_then(Value::as_array).map_or(&[][..], Vec::as_slice);
    let local: Vec<Mat4> = nodes.iter().map(node_local).collect();
    let mut world = local.clone();
    let scene = root.get("scene").and_then(Value::as_u64).unwrap_or(0) as usize;
    let roots: Vec<usize> = root
        .pointer(&format!("/scenes/{scene}/nodes"))
        .and_then(Value::as_array)
        .map(|a| a.iter().filter_map(|v| v.as_u64().map(|n| n as usize)).collect())
        .unwrap_or_default();
    let mut stack: Vec<(usize, Mat4)> = roots.into_iter().map(|r| (r, Mat4::IDENTITY)).collect();
    let mut seen = HashSet::new();
    while let Some((n, parent)) = stack.pop() {
        if n >= nodes.len() || !seen.insert(n) {
            continue;
        }
        world[n] = parent * local[n];
        for c in nodes[n].get("children").and_then(Value::as_array).into_iter().flatten() {
            if let Some(c) = c.as_u64() {
                stack.push((c as usize, world[n]));
            }
        }
    }
    world
}

/// A node's local matrix (`matrix`, else TRS).
fn node_local(n: &Value) -> Mat4 {
    let floats = |k: &str| -> Option<Vec<f32>> {
        n.get(k).and_then(Value::as_array).map(|a| a.iter().filter_map(Value::as_f64).map(|x| x as f32).collect())
    };
    if let Some(m) = floats("matrix").filter(|m| m.len() == 16) {
        return Mat4::from_cols_slice(&m);
    }
    let t = floats("translation").filter(|v| v.len() == 3).map_or(Vec3::ZERO, |v| Vec3::new(v[0], v[1], v[2]));
    let r = floats("rotation")
        .filter(|v| v.len() == 4)
        .map_or(Quat::IDENTITY, |v| Quat::from_xyzw(v[0], v[1], v[2], v[3]).normalize());
    let s = floats("scale").filter(|v| v.len() == 3).map_or(Vec3::ONE, |v| Vec3::new(v[0], v[1], v[2]));
    Mat4::from_scale_rotation_translation(s, r, t)
}

/// New accessors of one primitive's attributes, and of each of its morph targets.
type Rebound = (Vec<(String, usize)>, Vec<Vec<(String, usize)>>);

/// Skins every skinned mesh of `built` into the pose of its nodes and rebinds the skins there
/// (see the module notes). A mesh used by several skinned nodes is rebound with the first.
pub(crate) fn rebind(built: &mut Built) -> Result<(), ExportError> {
    let doc_err = ExportError::Document;
    let obj = built.root.as_object_mut().ok_or_else(|| doc_err("root is not an object".into()))?;
    obj.insert("buffers".into(), json!([{ "byteLength": built.bin.len() }]));
    let bytes = serde_json::to_vec(&built.root).map_err(|e| doc_err(e.to_string()))?;
    let doc = gltf::Gltf::from_slice_without_validation(&bytes).map_err(|e| doc_err(e.to_string()))?.document;
    let world = node_worlds(&built.root);
    let buffers = vec![std::mem::take(&mut built.bin)];
    let mut bin = buffers[0].clone();
    let skin_mats = skin_matrices(&doc, &buffers, &world)?;
    let obj = built.root.as_object_mut().ok_or_else(|| doc_err("root is not an object".into()))?;
    let mut done_meshes = HashSet::new();
    let mut rebound: HashMap<(usize, usize), Rebound> = HashMap::new();
    for node in doc.nodes() {
        let (Some(mesh), Some(skin)) = (node.mesh(), node.skin()) else { continue };
        if !done_meshes.insert(mesh.index()) {
            continue;
        }
        for (p, prim) in mesh.primitives().enumerate() {
            if let Some(r) = rebind_primitive(&prim, &skin_mats[skin.index()], &buffers, obj, &mut bin)? {
                rebound.insert((mesh.index(), p), r);
            }
        }
    }
    // New inverse bind matrices: the inverse of each joint's world matrix.
    let mut new_ibms = Vec::new();
    for skin in doc.skins() {
        let inv: Vec<f32> = skin
            .joints()
            .flat_map(|j| affine(world.get(j.index()).copied().unwrap_or(Mat4::IDENTITY).inverse()).to_cols_array())
            .collect();
        let bytes: Vec<u8> = inv.iter().flat_map(|v| v.to_le_bytes()).collect();
        new_ibms.push(push_data(obj, &mut bin, &bytes, FLOAT, inv.len() / 16, "MAT4", None));
    }
    repoint(obj, &rebound, &new_ibms);
    built.bin = bin;
    Ok(())
}

/// Per skin, `world(joint) · IBM` for each of its joints.
fn skin_matrices(doc: &gltf::Document, buffers: &[Vec<u8>], world: &[Mat4]) -> Result<Vec<Vec<Mat4>>, ExportError> {
    let mut out = Vec::new();
    for skin in doc.skins() {
        let ibms: Vec<Mat4> = match skin.inverse_bind_matrices() {
            Some(a) => read_mat4(&a, buffers).map_err(ExportError::Document)?,
            None => vec![Mat4::IDENTITY; skin.joints().count()],
        };
        let at = |k: usize| ibms.get(k).copied().unwrap_or(Mat4::IDENTITY);
        out.push(
            skin.joints()
                .enumerate()
                .map(|(k, j)| world.get(j.index()).copied().unwrap_or(Mat4::IDENTITY) * at(k))
                .collect(),
        );
    }
    Ok(out)
}

/// Skins one primitive's positions, normals, tangents and morph-target deltas by `mats` and
/// appends them as new float accessors; `None` for a primitive without positions.
fn rebind_primitive(
    prim: &gltf::Primitive,
    mats: &[Mat4],
    buffers: &[Vec<u8>],
    obj: &mut serde_json::Map<String, Value>,
    bin: &mut Vec<u8>,
) -> Result<Option<Rebound>, ExportError> {
    let doc_err = ExportError::Document;
    let Some(pos_acc) = prim.get(&gltf::Semantic::Positions) else { return Ok(None) };
    let positions: Vec<[f32; 3]> = read_f32(&pos_acc, buffers).map_err(doc_err)?;
    let influences = read_influences(prim, buffers, positions.len()).map_err(doc_err)?;
    // Per-vertex blended matrix.
    let blend: Vec<Mat4> = influences
        .iter()
        .map(|inf| {
            let mut m = Mat4::ZERO;
            let mut total = 0.0;
            for &(slot, w) in inf {
                if let Some(s) = mats.get(slot) {
                    m += *s * w;
                    total += w;
                }
            }
            if total > 1e-8 { m * (1.0 / total) } else { Mat4::IDENTITY }
        })
        .collect();
    let mut attrs = Vec::new();
    let moved: Vec<Vec3> = positions.iter().zip(&blend).map(|(v, m)| m.transform_point3(Vec3::from(*v))).collect();
    attrs.push(("POSITION".to_string(), push_vec3(obj, bin, &moved, true)));
    if let Some(a) = prim.get(&gltf::Semantic::Normals) {
        let n: Vec<[f32; 3]> = read_f32(&a, buffers).map_err(doc_err)?;
        attrs.push(("NORMAL".to_string(), push_vec3(obj, bin, &turn_dirs(&n, &blend, true), false)));
    }
    if let Some(a) = prim.get(&gltf::Semantic::Tangents) {
        let t: Vec<[f32; 4]> = read_f32(&a, buffers).map_err(doc_err)?;
        let xyz: Vec<[f32; 3]> = t.iter().map(|v| [v[0], v[1], v[2]]).collect();
        let data: Vec<Vec4> = turn_dirs(&xyz, &blend, true).iter().zip(&t).map(|(d, v)| d.extend(v[3])).collect();
        let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_array()).flat_map(f32::to_le_bytes).collect();
        attrs.push(("TANGENT".to_string(), push_data(obj, bin, &bytes, FLOAT, data.len(), "VEC4", None)));
    }
    let mut targets = Vec::new();
    for target in prim.morph_targets() {
        let mut list = Vec::new();
        for (name, acc) in
            [("POSITION", target.positions()), ("NORMAL", target.normals()), ("TANGENT", target.tangents())]
        {
            let Some(a) = acc else { continue };
            let d: Vec<[f32; 3]> = read_f32(&a, buffers).map_err(doc_err)?;
            list.push((name.to_string(), push_vec3(obj, bin, &turn_dirs(&d, &blend, false), name == "POSITION")));
        }
        targets.push(list);
    }
    Ok(Some((attrs, targets)))
}

/// Points the rebound primitives and the skins at their new accessors.
fn repoint(obj: &mut serde_json::Map<String, Value>, rebound: &HashMap<(usize, usize), Rebound>, ibms: &[usize]) {
    if let Some(meshes) = obj.get_mut("meshes").and_then(Value::as_array_mut) {
        for (m, mesh) in meshes.iter_mut().enumerate() {
            let Some(prims) = mesh.get_mut("primitives").and_then(Value::as_array_mut) else { continue };
            for (p, prim) in prims.iter_mut().enumerate() {
                let Some((attrs, targets)) = rebound.get(&(m, p)) else { continue };
                for (name, acc) in attrs {
                    prim["attributes"][name] = json!(acc);
                }
                if let Some(list) = prim.get_mut("targets").and_then(Value::as_array_mut) {
                    for (target, new) in list.iter_mut().zip(targets) {
                        for (name, acc) in new {
                            target[name] = json!(acc);
                        }
                    }
                }
            }
        }
    }
    if let Some(skins) = obj.get_mut("skins").and_then(Value::as_array_mut) {
        for (s, skin) in skins.iter_mut().enumerate() {
            if let Some(&a) = ibms.get(s) {
                skin["inverseBindMatrices"] = json!(a);
            }
        }
    }
}

/// Up to eight (skin slot, weight) pairs per vertex from `JOINTS_0/1` and `WEIGHTS_0/1`.
fn read_influences(
    prim: &gltf::Primitive,
    buffers: &[Vec<u8>],
    count: usize,
) -> Result<Vec<Vec<(usize, f32)>>, String> {
    let mut out = vec![Vec::new(); count];
    for set in 0..2 {
        let (Some(j), Some(w)) = (prim.get(&gltf::Semantic::Joints(set)), prim.get(&gltf::Semantic::Weights(set)))
        else {
            continue;
        };
        let joints: Vec<[f32; 4]> = read_f32(&j, buffers)?;
        let weights: Vec<[f32; 4]> = read_f32(&w, buffers)?;
        for (v, (js, ws)) in joints.iter().zip(&weights).enumerate().take(count) {
            for k in 0..4 {
                if ws[k] > 0.0 {
                    out[v].push((js[k] as usize, ws[k]));
                }
            }
        }
    }
    Ok(out)
}

/// Directions (or deltas) turned by each vertex's blended matrix, normalised when asked.
fn turn_dirs(d: &[[f32; 3]], blend: &[Mat4], normalise: bool) -> Vec<Vec3> {
    d.iter()
        .zip(blend)
        .map(|(v, m)| {
            let r = m.transform_vector3(Vec3::from(*v));
            if normalise { r.normalize_or_zero() } else { r }
        })
        .collect()
}

/// Appends float VEC3 data (with `min`/`max`, which glTF requires of positions).
fn push_vec3(obj: &mut serde_json::Map<String, Value>, bin: &mut Vec<u8>, v: &[Vec3], bounds: bool) -> usize {
    let bytes: Vec<u8> = v.iter().flat_map(|p| p.to_array()).flat_map(f32::to_le_bytes).collect();
    let min_max = bounds.then(|| {
        let lo = v.iter().fold(Vec3::splat(f32::INFINITY), |a, b| a.min(*b));
        let hi = v.iter().fold(Vec3::splat(f32::NEG_INFINITY), |a, b| a.max(*b));
        if v.is_empty() {
            (json!([0.0, 0.0, 0.0]), json!([0.0, 0.0, 0.0]))
        } else {
            (json!(lo.to_array()), json!(hi.to_array()))
        }
    });
    push_data(obj, bin, &bytes, FLOAT, v.len(), "VEC3", min_max)
}

/// The matrices of a MAT4 accessor.
fn read_mat4(a: &gltf::Accessor, buffers: &[Vec<u8>]) -> Result<Vec<Mat4>, String> {
    let get = |b: gltf::Buffer| buffers.get(b.index()).map(Vec::as_slice);
    let it = gltf::accessor::Iter::<[[f32; 4]; 4]>::new(a.clone(), get)
        .ok_or_else(|| format!("accessors[{}]: the inverse bind matrices could not be read", a.index()))?;
    Ok(it.map(|m| Mat4::from_cols_array_2d(&m)).collect())
}
