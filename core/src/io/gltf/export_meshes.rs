//! GLB export of a character that has no glTF document (an FBX character): its meshes as glTF
//! meshes, skinned meshes bound to the joint nodes, rigid ones under their joint, static ones at
//! the scene root, each primitive with its base colour (and PNG or JPEG texture).
//!
//! The joint nodes are the skeleton's joints one to one (node `j` is joint `j`), so one glTF skin
//! over every joint serves each skinned mesh: a slot's inverse bind matrix is the skin's where the
//! joint is bound, else the inverse of the joint's rest (no vertex weighs it).

use glam::{Mat4, Vec3};
use serde_json::{Map, Value, json};

use super::{
    MeshKind, Primitive,
    export::{FLOAT, UNSIGNED_INT, UNSIGNED_SHORT, affine, align4, push_data},
};
use crate::io::Imported;

/// Adds the meshes, skins, materials, textures and mesh nodes of `imported` to a document whose
/// nodes `0..n` are the skeleton's joints (morph targets with their names in `extras.targetNames`,
/// as Blender and three.js read them). Returns the node of each mesh that has morph targets, by
/// its [`Imported::morph_key`].
pub(super) fn add_meshes(obj: &mut Map<String, Value>, bin: &mut Vec<u8>, imported: &Imported) -> Vec<(usize, usize)> {
    let mut morph_nodes = Vec::new();
    if imported.meshes.iter().all(|m| m.primitives.is_empty()) {
        return morph_nodes;
    }
    let skeleton = &imported.skeleton;
    let images = add_images(obj, bin, imported);
    let rest_model = skeleton.rest_model();
    let mut skins = Vec::new();
    let mut meshes = Vec::new();
    let mut materials = Vec::new();
    let mut new_nodes: Vec<(Value, Option<usize>)> = Vec::new();
    let first = obj.get("nodes").and_then(Value::as_array).map_or(0, Vec::len);
    for (mesh_index, mesh) in imported.meshes.iter().enumerate() {
        if mesh.primitives.is_empty() {
            continue;
        }
        let skinned = matches!(mesh.kind, MeshKind::Skinned { .. });
        let given = match &mesh.kind {
            MeshKind::Skinned { skin } => imported.skins.get(*skin),
            _ => None,
        };
        // Where the skin's vertices are not in model space (an FBX mesh in centimetres under a
        // skeleton in metres), they are written in model space, which glTF readers take the
        // inverse bind matrices' inverses to be (Blender builds its bind pose from them).
        let model_from_mesh = given
            .and_then(|s| Some(rest_model[*s.joints.first()?] * *s.inverse_bind.first()?))
            .filter(|m| !m.abs_diff_eq(Mat4::IDENTITY, 1e-5));
        let mesh_from_model = model_from_mesh.map_or(Mat4::IDENTITY, |m| m.inverse());
        let prims: Vec<Value> = mesh
            .primitives
            .iter()
            .map(|p| {
                materials.push(material(p, &images));
                primitive(obj, bin, p, skinned, model_from_mesh, materials.len() - 1)
            })
            .collect();
        let mut m = json!({"name": mesh.name, "primitives": prims});
        let targets = mesh.primitives[0].morph_positions.len();
        if targets > 0 && mesh.primitives.iter().all(|p| p.morph_positions.len() == targets) {
            m["weights"] = json!(vec![0.0; targets]);
            if mesh.morph_names.len() == targets {
                m["extras"] = json!({"targetNames": mesh.morph_names});
            }
            if let Some(key) = imported.morph_key(mesh_index) {
                morph_nodes.push((key, first + new_nodes.len()));
            }
        }
        meshes.push(m);
        let mut node = json!({"name": mesh.name, "mesh": meshes.len() - 1});
        let parent = match &mesh.kind {
            MeshKind::Skinned { .. } => {
                let ibm: Vec<f32> = (0..skeleton.len())
                    .flat_map(|j| {
                        let bound = given
                            .and_then(|s| s.joints.iter().position(|&x| x == j))
                            .and_then(|slot| given.and_then(|s| s.inverse_bind.get(slot)).copied());
                        let m = bound.map_or_else(|| rest_model[j].inverse(), |b| b * mesh_from_model);
                        affine(m).to_cols_array()
                    })
                    .collect();
                let bytes: Vec<u8> = ibm.iter().flat_map(|v| v.to_le_bytes()).collect();
                let acc = push_data(obj, bin, &bytes, FLOAT, skeleton.len(), "MAT4", None);
                let name = given.map_or_else(|| mesh.name.clone(), |s| s.name.clone());
                skins.push(json!({"name": name, "joints": (0..skeleton.len()).collect::<Vec<_>>(), "inverseBindMatrices": acc, "skeleton": 0}));
                node["skin"] = json!(skins.len() - 1);
                None
            }
            MeshKind::Rigid { joint, joint_from_mesh } => {
                node["matrix"] = json!(joint_from_mesh.to_cols_array());
                Some(*joint)
            }
            MeshKind::Static { model_from_mesh } => {
                node["matrix"] = json!(model_from_mesh.to_cols_array());
                None
            }
        };
        if node.get("matrix").is_some_and(|m| m == &json!(Mat4::IDENTITY.to_cols_array()))
            && let Some(n) = node.as_object_mut()
        {
            n.remove("matrix");
        }
        new_nodes.push((node, parent));
    }
    for (k, (node, parent)) in new_nodes.into_iter().enumerate() {
        let index = first + k;
        match parent {
            Some(j) => {
                if let Some(children) = obj.get_mut("nodes").and_then(|n| n.get_mut(j)).and_then(Value::as_object_mut) {
                    let list = children.entry("children").or_insert_with(|| json!([]));
                    if let Some(l) = list.as_array_mut() {
                        l.push(json!(index));
                    }
                }
            }
            None => {
                if let Some(roots) = obj
                    .get_mut("scenes")
                    .and_then(|s| s.get_mut(0))
                    .and_then(|s| s.get_mut("nodes"))
                    .and_then(Value::as_array_mut)
                {
                    roots.push(json!(index));
                }
            }
        }
        if let Some(nodes) = obj.get_mut("nodes").and_then(Value::as_array_mut) {
            nodes.push(node);
        }
    }
    obj.insert("meshes".into(), json!(meshes));
    obj.insert("materials".into(), json!(materials));
    if !skins.is_empty() {
        obj.insert("skins".into(), json!(skins));
    }
    morph_nodes
}

/// The PNG and JPEG textures as images, textures and one sampler; returns the glTF texture index
/// of every imported texture (`None` for formats core glTF cannot carry).
fn add_images(obj: &mut Map<String, Value>, bin: &mut Vec<u8>, imported: &Imported) -> Vec<Option<usize>> {
    let mut images = Vec::new();
    let mut textures = Vec::new();
    let mut index = Vec::new();
    for t in &imported.textures {
        if !(t.mime == "image/png" || t.mime == "image/jpeg") || t.bytes.is_empty() {
            index.push(None);
            continue;
        }
        align4(bin);
        let views = obj.entry("bufferViews").or_insert_with(|| json!([]));
        let view = views.as_array().map_or(0, Vec::len);
        if let Some(v) = views.as_array_mut() {
            v.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": t.bytes.len()}));
        }
        bin.extend_from_slice(&t.bytes);
        images.push(json!({"name": t.name, "mimeType": t.mime, "bufferView": view}));
        textures.push(json!({"sampler": 0, "source": images.len() - 1}));
        index.push(Some(textures.len() - 1));
    }
    if !images.is_empty() {
        obj.insert("images".into(), json!(images));
        obj.insert("textures".into(), json!(textures));
        obj.insert("samplers".into(), json!([{}]));
    }
    index
}

/// A primitive's base-colour material.
fn material(p: &Primitive, images: &[Option<usize>]) -> Value {
    let mut pbr = json!({"baseColorFactor": p.base_color, "metallicFactor": 0.0, "roughnessFactor": 1.0});
    if let Some(t) = p.base_color_texture.and_then(|t| images.get(t).copied().flatten())
        && p.uvs.is_some()
    {
        pbr["baseColorTexture"] = json!({"index": t});
    }
    json!({"pbrMetallicRoughness": pbr})
}

/// One primitive's attributes and indices as accessors.
fn primitive(
    obj: &mut Map<String, Value>,
    bin: &mut Vec<u8>,
    p: &Primitive,
    skinned: bool,
    model_from_mesh: Option<Mat4>,
    material: usize,
) -> Value {
    let n = p.positions.len();
    let floats = |v: &mut dyn Iterator<Item = f32>| -> Vec<u8> { v.flat_map(f32::to_le_bytes).collect() };
    let positions: Vec<Vec3> = match model_from_mesh {
        Some(m) => p.positions.iter().map(|q| m.transform_point3(Vec3::from(*q))).collect(),
        None => p.positions.iter().map(|q| Vec3::from(*q)).collect(),
    };
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for q in &positions {
        lo = lo.min(*q);
        hi = hi.max(*q);
    }
    let bytes = floats(&mut positions.iter().flat_map(|q| q.to_array()));
    let pos = push_data(obj, bin, &bytes, FLOAT, n, "VEC3", Some((json!(lo.to_array()), json!(hi.to_array()))));
    let mut attributes = json!({"POSITION": pos});
    if let Some(normals) = p.normals.as_ref().filter(|v| v.len() == n) {
        // Unit length, as glTF requires (a zero normal becomes +Y).
        let normal_matrix =
            model_from_mesh.map_or(glam::Mat3::IDENTITY, |m| glam::Mat3::from_mat4(m).inverse().transpose());
        let unit =
            normals.iter().flat_map(|v| (normal_matrix * Vec3::from(*v)).try_normalize().unwrap_or(Vec3::Y).to_array());
        let bytes = floats(&mut unit.into_iter());
        attributes["NORMAL"] = json!(push_data(obj, bin, &bytes, FLOAT, n, "VEC3", None));
    }
    if let Some(uvs) = p.uvs.as_ref().filter(|v| v.len() == n) {
        let bytes = floats(&mut uvs.iter().flatten().copied());
        attributes["TEXCOORD_0"] = json!(push_data(obj, bin, &bytes, FLOAT, n, "VEC2", None));
    }
    if skinned
        && let (Some(joints), Some(weights)) = (&p.joints, &p.weights)
        && joints.len() == n
        && weights.len() == n
    {
        let jb: Vec<u8> = joints.iter().flatten().flat_map(|j| j.to_le_bytes()).collect();
        attributes["JOINTS_0"] = json!(push_data(obj, bin, &jb, UNSIGNED_SHORT, n, "VEC4", None));
        // Weights sum to one, as glTF requires (a vertex weighing nothing follows its first joint).
        let unit = weights.iter().flat_map(|w| {
            let sum: f32 = w.iter().sum();
            if sum > 1e-6 { w.map(|x| x / sum) } else { [1.0, 0.0, 0.0, 0.0] }
        });
        let bytes = floats(&mut unit.into_iter());
        attributes["WEIGHTS_0"] = json!(push_data(obj, bin, &bytes, FLOAT, n, "VEC4", None));
    }
    let ib: Vec<u8> = p.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
    let indices = push_data(obj, bin, &ib, UNSIGNED_INT, p.indices.len(), "SCALAR", None);
    let mut prim = json!({"attributes": attributes, "indices": indices, "material": material});
    // Morph targets: offsets are directions, moved by the linear part of the placement.
    let linear = model_from_mesh.map_or(glam::Mat3::IDENTITY, glam::Mat3::from_mat4);
    let targets: Vec<Value> = p
        .morph_positions
        .iter()
        .map(|offsets| {
            let moved: Vec<Vec3> =
                (0..n).map(|v| linear * offsets.get(v).map_or(Vec3::ZERO, |o| Vec3::from(*o))).collect();
            let (lo, hi) = moved.iter().fold((Vec3::ZERO, Vec3::ZERO), |(lo, hi), q| (lo.min(*q), hi.max(*q)));
            let bytes = floats(&mut moved.iter().flat_map(|q| q.to_array()));
            json!({"POSITION": push_data(obj, bin, &bytes, FLOAT, n, "VEC3", Some((json!(lo.to_array()), json!(hi.to_array()))))})
        })
        .collect();
    if !targets.is_empty() {
        prim["targets"] = json!(targets);
    }
    prim
}
