//! FBX import, what is drawn: skinned meshes (skin deformers onto the joints) and rigid meshes
//! (under a joint), triangulated with unshared corners, and their base-colour textures.

use std::collections::HashMap;

use glam::Mat4;

use super::mat;
use crate::io::{Mesh, MeshKind, Primitive, Skin, Texture};

/// A material's base-colour image: embedded in the file, or a file next to it (relative paths
/// only, as for glTF). PNG and JPEG are read; other formats are left out with a warning.
fn read_texture(
    t: &ufbx::Texture,
    resolve: &dyn Fn(&str) -> Option<Vec<u8>>,
    warnings: &mut Vec<String>,
) -> Option<Texture> {
    let name =
        if t.element.name.is_empty() { format!("texture{}", t.element.typed_id) } else { t.element.name.to_string() };
    let bytes = if t.content.is_empty() {
        let rel = t.relative_filename.replace('\\', "/");
        let base = rel.rsplit('/').next().unwrap_or_default().to_string();
        if rel.is_empty() {
            warnings.push(format!("texture {name:?} has no image; left out"));
            return None;
        }
        if let Some(why) = crate::io::refused_uri(&rel) {
            // Exporters often write ../textures/x.png: only the file name is tried, next to the model.
            if base.is_empty() || crate::io::refused_uri(&base).is_some() {
                warnings.push(format!("texture {name:?} file {rel:?} is refused ({why}); left out"));
                return None;
            }
        }
        let found =
            (crate::io::refused_uri(&rel).is_none()).then(|| resolve(&rel)).flatten().or_else(|| resolve(&base));
        match found {
            Some(b) => b,
            None => {
                warnings.push(format!("texture {name:?}: {rel:?} is not next to the file; left out"));
                return None;
            }
        }
    } else {
        t.content.to_vec()
    };
    let mime = if bytes.starts_with(b"\x89PNG") {
        "image/png"
    } else if bytes.starts_with(b"\xFF\xD8\xFF") {
        "image/jpeg"
    } else {
        warnings.push(format!("texture {name:?} is not PNG or JPEG; left out"));
        return None;
    };
    Some(Texture { name, mime: mime.to_string(), bytes })
}

/// Most triangles read from one file (all meshes together); beyond it meshes are left out.
const MAX_TRIANGLES: usize = 4_000_000;

/// Skinned and rigid meshes, one primitive per mesh (positions, normals, up to four joints per
/// vertex by weight, the first material's base colour). Corners are not shared between faces.
pub(super) fn read_meshes(
    scene: &ufbx::Scene,
    joint_of_node: &dyn Fn(usize) -> Option<usize>,
    node_world: &[Mat4],
    resolve: &dyn Fn(&str) -> Option<Vec<u8>>,
    textures: &mut Vec<Texture>,
    warnings: &mut Vec<String>,
) -> (Vec<Skin>, Vec<Mesh>) {
    let (mut skins, mut meshes) = (Vec::new(), Vec::new());
    // FBX texture element id -> index in `textures` (None: could not be read).
    let mut texture_of: HashMap<u32, Option<usize>> = HashMap::new();
    let total: usize = scene.meshes.iter().map(|m| m.num_triangles).sum();
    if total > MAX_TRIANGLES {
        warnings.push(format!("{total} triangles in the meshes (more than {MAX_TRIANGLES}); meshes left out"));
        return (skins, meshes);
    }
    for mesh in scene.meshes.iter() {
        let name =
            if mesh.element.name.is_empty() { format!("mesh{}", meshes.len()) } else { mesh.element.name.to_string() };
        let instance = mesh.element.instances.iter().next().map(|n| &**n);
        // Joint slots of the first skin deformer.
        let deformer = mesh.skin_deformers.iter().next().map(|d| &**d);
        let (slot_of_cluster, skin) = skin_slots(deformer, &name, joint_of_node);
        // A rigid mesh: under a joint, no skin.
        let rigid = if deformer.is_none() { rigid_placement(scene, instance, joint_of_node, node_world) } else { None };
        if deformer.is_none() && rigid.is_none() {
            continue;
        }
        let corners = triangulate(mesh, deformer, &slot_of_cluster, rigid.map(|(j, _)| j));
        if corners.positions.is_empty() {
            continue;
        }
        let base_color = base_color(mesh);
        let base_color_texture = mesh.materials.iter().next().and_then(|m| {
            let t = m.pbr.base_color.texture.as_ref().or(m.fbx.diffuse_color.texture.as_ref())?;
            *texture_of.entry(t.element.typed_id).or_insert_with(|| {
                read_texture(t, resolve, warnings).map(|tex| {
                    textures.push(tex);
                    textures.len() - 1
                })
            })
        });
        let (morph_names, morphs) = blend_shapes(mesh, &corners.vertices, &name, warnings);
        let mut primitive = corners.into_primitive(base_color, base_color_texture);
        primitive.morph_positions = morphs;
        let kind = match rigid {
            Some((joint, joint_from_mesh)) => MeshKind::Rigid { joint, joint_from_mesh },
            None => {
                skins.push(skin);
                MeshKind::Skinned { skin: skins.len() - 1 }
            }
        };
        meshes.push(Mesh { name, kind, primitives: vec![primitive], gltf_mesh: None, morph_names });
    }
    (skins, meshes)
}

/// The skin of a mesh's skin deformer: the skeleton joint (as a vertex joint index) of each
/// cluster, and the skin of the clusters whose bone is a joint.
fn skin_slots(
    deformer: Option<&ufbx::SkinDeformer>,
    name: &str,
    joint_of_node: &dyn Fn(usize) -> Option<usize>,
) -> (Vec<Option<u16>>, Skin) {
    let mut slot_of_cluster: Vec<Option<u16>> = Vec::new();
    let mut skin = Skin { name: name.to_string(), joints: Vec::new(), inverse_bind: Vec::new() };
    if let Some(d) = deformer {
        for c in d.clusters.iter() {
            let joint = c.bone_node.as_ref().and_then(|b| joint_of_node(b.element.typed_id as usize));
            slot_of_cluster.push(joint.and_then(|j| u16::try_from(j).ok()));
            if let Some(j) = joint {
                skin.joints.push(j);
                skin.inverse_bind.push(mat(&c.geometry_to_bone));
            }
        }
    }
    (slot_of_cluster, skin)
}

/// A mesh without a skin that hangs under a joint: that joint and the mesh's placement in the
/// joint's frame. `None` when no ancestor of its (first) instance is a joint.
fn rigid_placement(
    scene: &ufbx::Scene,
    instance: Option<&ufbx::Node>,
    joint_of_node: &dyn Fn(usize) -> Option<usize>,
    node_world: &[Mat4],
) -> Option<(usize, Mat4)> {
    let mut p = instance.and_then(|n| n.parent.as_ref().map(|p| p.element.typed_id as usize));
    let mut found = None;
    while let Some(x) = p {
        if let Some(j) = joint_of_node(x) {
            found = Some((j, x));
            break;
        }
        p = scene.nodes.get(x).and_then(|n| n.parent.as_ref().map(|q| q.element.typed_id as usize));
    }
    match (found, instance) {
        (Some((j, x)), Some(inst)) => {
            let joint_world = node_world.get(x).copied().unwrap_or(Mat4::IDENTITY);
            Some((j, joint_world.inverse() * mat(&inst.geometry_to_world)))
        }
        _ => None,
    }
}

/// A mesh's triangle corners, each with its own attributes.
struct Corners {
    positions: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    uvs: Vec<[f32; 2]>,
    joints: Vec<[u16; 4]>,
    weights: Vec<[f32; 4]>,
    /// The mesh vertex each corner is.
    vertices: Vec<u32>,
}

/// Triangulates every face. Each corner gets its position, normal (up when the file has none),
/// UV (flipped to a top-left origin) and joints: the deformer's four heaviest (normalised) or
/// the `rigid` joint at full weight.
fn triangulate(
    mesh: &ufbx::Mesh,
    deformer: Option<&ufbx::SkinDeformer>,
    slot_of_cluster: &[Option<u16>],
    rigid: Option<usize>,
) -> Corners {
    let mut positions = Vec::with_capacity(mesh.num_triangles * 3);
    let mut normals = Vec::with_capacity(mesh.num_triangles * 3);
    let mut joints = Vec::with_capacity(mesh.num_triangles * 3);
    let mut weights = Vec::with_capacity(mesh.num_triangles * 3);
    let mut uvs = Vec::with_capacity(if mesh.vertex_uv.exists { mesh.num_triangles * 3 } else { 0 });
    let mut vertices = Vec::with_capacity(mesh.num_triangles * 3);
    let mut tri = vec![0u32; mesh.max_face_triangles * 3];
    for face in mesh.faces.iter() {
        let n = ufbx::triangulate_face(&mut tri, mesh, *face) as usize;
        for &ix in &tri[..n * 3] {
            let ix = ix as usize;
            let p = mesh.vertex_position[ix];
            positions.push([p.x as f32, p.y as f32, p.z as f32]);
            let nrm =
                if mesh.vertex_normal.exists { mesh.vertex_normal[ix] } else { ufbx::Vec3 { x: 0.0, y: 1.0, z: 0.0 } };
            normals.push([nrm.x as f32, nrm.y as f32, nrm.z as f32]);
            if mesh.vertex_uv.exists {
                // FBX puts the UV origin at the bottom left, glTF (and the renderer) at the top.
                let uv = mesh.vertex_uv[ix];
                uvs.push([uv.x as f32, 1.0 - uv.y as f32]);
            }
            let (mut js, mut ws) = ([0u16; 4], [0f32; 4]);
            let vertex = mesh.vertex_indices.get(ix).copied().unwrap_or(0);
            vertices.push(vertex);
            if let Some(d) = deformer {
                if let Some(sv) = d.vertices.get(vertex as usize) {
                    (js, ws) = heaviest_four(d, sv, slot_of_cluster);
                }
            } else if let Some(j) = rigid {
                js[0] = u16::try_from(j).unwrap_or(0);
                ws[0] = 1.0;
            }
            joints.push(js);
            weights.push(ws);
        }
    }
    Corners { positions, normals, uvs, joints, weights, vertices }
}

/// Most morph-target offsets read from one mesh (targets × corners); beyond it its blend shapes
/// are left out.
const MAX_MORPH_OFFSETS: usize = 16_000_000;

/// The mesh's blend shapes as morph targets: per blend-shape channel (of every blend deformer),
/// its name as the file gives it (Maya's `blendShape1.jawOpen` too) and the position offset of every corner from the channel's full-weight shape (in-between shapes are not read).
fn blend_shapes(
    mesh: &ufbx::Mesh,
    corner_vertex: &[u32],
    mesh_name: &str,
    warnings: &mut Vec<String>,
) -> (Vec<String>, Vec<Vec<[f32; 3]>>) {
    let channels: Vec<&ufbx::BlendChannel> =
        mesh.blend_deformers.iter().flat_map(|d| d.channels.iter().map(|c| &**c)).collect();
    if channels.len().saturating_mul(corner_vertex.len().max(mesh.num_vertices)) > MAX_MORPH_OFFSETS {
        warnings.push(format!(
            "{mesh_name}: {} blend shapes over {} corners (more than {MAX_MORPH_OFFSETS} offsets); its blend shapes are left out",
            channels.len(),
            corner_vertex.len()
        ));
        return (Vec::new(), Vec::new());
    }
    let (mut names, mut targets) = (Vec::new(), Vec::new());
    let mut dense = vec![[0f32; 3]; mesh.num_vertices];
    for ch in channels {
        let shape = ch.target_shape.as_deref().or_else(|| ch.keyframes.iter().last().map(|k| &*k.shape));
        let Some(shape) = shape else { continue };
        dense.fill([0.0; 3]);
        for (v, o) in shape.offset_vertices.iter().zip(shape.position_offsets.iter()) {
            if let Some(d) = dense.get_mut(*v as usize) {
                *d = [o.x as f32, o.y as f32, o.z as f32];
            }
        }
        if dense.iter().flatten().any(|x| !x.is_finite()) {
            warnings.push(format!(
                "{mesh_name}: blend shape {:?} has offsets that are not numbers; left out",
                ch.element.name
            ));
            continue;
        }
        targets.push(corner_vertex.iter().map(|&v| dense.get(v as usize).copied().unwrap_or([0.0; 3])).collect());
        let full = if ch.element.name.is_empty() { shape.element.name.as_ref() } else { ch.element.name.as_ref() };
        names.push(full.to_string());
    }
    (names, targets)
}

/// A skin vertex's four heaviest joints (clusters whose bone is no joint are skipped), the
/// weights normalised to sum to 1.
fn heaviest_four(
    d: &ufbx::SkinDeformer,
    sv: &ufbx::SkinVertex,
    slot_of_cluster: &[Option<u16>],
) -> ([u16; 4], [f32; 4]) {
    let (mut js, mut ws) = ([0u16; 4], [0f32; 4]);
    let mut list: Vec<(u16, f32)> = (sv.weight_begin..sv.weight_begin + sv.num_weights)
        .filter_map(|w| d.weights.get(w as usize))
        .filter_map(|w| slot_of_cluster.get(w.cluster_index as usize).copied().flatten().map(|j| (j, w.weight as f32)))
        .collect();
    list.sort_by(|a, b| b.1.total_cmp(&a.1));
    let sum: f32 = list.iter().take(4).map(|x| x.1).sum();
    for (k, (j, w)) in list.iter().take(4).enumerate() {
        js[k] = *j;
        ws[k] = if sum > 0.0 { w / sum } else { 0.0 };
    }
    (js, ws)
}

impl Corners {
    /// One indexed primitive (the corners in order); UVs, and so the texture, only where every
    /// corner has one.
    fn into_primitive(self, base_color: [f32; 4], base_color_texture: Option<usize>) -> Primitive {
        let has_uvs = self.uvs.len() == self.positions.len();
        let indices = (0..self.positions.len() as u32).collect();
        Primitive {
            positions: self.positions,
            normals: Some(self.normals),
            uvs: has_uvs.then_some(self.uvs),
            joints: Some(self.joints),
            weights: Some(self.weights),
            indices,
            base_color,
            base_color_texture: base_color_texture.filter(|_| has_uvs),
            morph_positions: Vec::new(),
        }
    }
}

/// The first material's base colour (PBR, else diffuse; opaque), or light grey when it is
/// missing, not finite or nearly black.
fn base_color(mesh: &ufbx::Mesh) -> [f32; 4] {
    mesh.materials
        .iter()
        .next()
        .map(|m| {
            let c =
                if m.pbr.base_color.has_value { m.pbr.base_color.value_vec4 } else { m.fbx.diffuse_color.value_vec4 };
            [c.x as f32, c.y as f32, c.z as f32, 1.0]
        })
        .filter(|c| c.iter().all(|x| x.is_finite()) && c[..3].iter().any(|&x| x > 0.02))
        .unwrap_or([0.8, 0.8, 0.8, 1.0])
}
