//! glTF import, what is drawn: images (embedded or by URI) and meshes, each placed as skinned,
//! rigid under a joint or static, with their triangle primitives.

use std::collections::HashMap;

use super::{
    Mesh, MeshKind, Primitive, Skin, Texture,
    attributes::{read_f32, transform_uvs},
    document::load_uri,
    nodes::{NodeTree, nearest_joint},
};

/// The bytes and MIME type of an image given by URI (`None`: embedded, or not read).
type UriImage = Option<(Vec<u8>, String)>;

/// What [`read_textures`] reads: every image, the URI images again, and the image of each glTF
/// texture (`None` where it has none that can be decoded).
pub(super) type Images = (Vec<Texture>, Vec<UriImage>, Vec<Option<usize>>);

/// Every image's encoded bytes, and for the images given by URI their bytes and MIME type again
/// (for writing the document back). An image that cannot be loaded is left empty, with a warning.
/// A texture's image is its `source`, else the one `EXT_texture_webp` gives (WebP, which the app
/// decodes); a KTX2 image (`KHR_texture_basisu`) is not decoded: that texture is left out, with a
/// warning.
pub(super) fn read_textures(
    doc: &gltf::Document,
    buffers: &[Vec<u8>],
    resolve: &dyn Fn(&str) -> Option<Vec<u8>>,
    warnings: &mut Vec<String>,
) -> Images {
    let mut textures = Vec::new();
    let mut uri_images = Vec::new();
    for img in doc.images() {
        let place = format!("images[{}]", img.index());
        // From the JSON, not `Image::source`, which panics on an image with a bufferView but no
        // mimeType, or with neither a bufferView nor a uri (both found by the fuzzer).
        let json = doc.as_json().images.get(img.index());
        let mime_type = json.and_then(|j| j.mime_type.as_ref()).map(|m| m.0.as_str());
        let view = json.and_then(|j| j.buffer_view.as_ref()).map(|v| v.value());
        let uri = json.and_then(|j| j.uri.as_deref());
        let (bytes, mime, from_uri) = match (view, uri) {
            (Some(v), _) => {
                let b = doc.views().nth(v).and_then(|view| {
                    buffers.get(view.buffer().index())?.get(view.offset()..view.offset().checked_add(view.length())?)
                });
                match b {
                    Some(b) => {
                        let m = mime_type.map_or_else(|| guess_mime(b).to_string(), str::to_string);
                        (b.to_vec(), m, false)
                    }
                    None => {
                        warnings
                            .push(format!("{place}: its bufferView {v} is not in the file; the texture is left out"));
                        (Vec::new(), String::new(), false)
                    }
                }
            }
            (None, Some(uri)) => match load_uri(uri, resolve) {
                Ok(b) => {
                    let m = mime_type.map_or_else(|| guess_mime(&b).to_string(), str::to_string);
                    (b, m, true)
                }
                Err(m) => {
                    warnings.push(format!("{place}: {m}; the texture is left out"));
                    (Vec::new(), String::new(), true)
                }
            },
            (None, None) => {
                warnings.push(format!("{place}: it has neither a bufferView nor a uri; the texture is left out"));
                (Vec::new(), String::new(), false)
            }
        };
        uri_images.push(if from_uri && !bytes.is_empty() { Some((bytes.clone(), mime.clone())) } else { None });
        let name = img.name().map_or_else(|| format!("image{}", img.index()), str::to_string);
        textures.push(Texture { name, mime, bytes });
    }
    let of_texture = doc.as_json().textures.iter().enumerate().map(|(i, t)| texture_image(i, t, warnings)).collect();
    (textures, uri_images, of_texture)
}

/// The image a texture shows: its `source`, else its `EXT_texture_webp` source.
fn texture_image(i: usize, t: &gltf::json::Texture, warnings: &mut Vec<String>) -> Option<usize> {
    if t.source.value() != u32::MAX as usize {
        return Some(t.source.value());
    }
    let ext = |name: &str| t.extensions.as_ref().and_then(|e| e.others.get(name));
    if let Some(source) = ext("EXT_texture_webp").and_then(|w| w.get("source")).and_then(serde_json::Value::as_u64) {
        return usize::try_from(source).ok();
    }
    if ext("KHR_texture_basisu").is_some() {
        warnings.push(format!(
            "textures[{i}]: its image is KTX2 (KHR_texture_basisu), which is not decoded; the texture is left out"
        ));
    } else {
        warnings.push(format!("textures[{i}]: no image this importer can read; the texture is left out"));
    }
    None
}

/// The mesh on every node that holds one. A primitive that is not a triangle list or cannot be
/// read is left out with a warning.
pub(super) fn read_meshes(
    tree: &NodeTree,
    is_joint: &[bool],
    node_to_joint: &HashMap<usize, usize>,
    skins: &[Skin],
    buffers: &[Vec<u8>],
    (textures, texture_image): (&[Texture], &[Option<usize>]),
    warnings: &mut Vec<String>,
) -> Vec<Mesh> {
    let mut meshes = Vec::new();
    for n in &tree.nodes {
        let Some(mesh) = n.mesh() else { continue };
        let kind = mesh_kind(n, tree, is_joint, node_to_joint);
        let skin_joints = match &kind {
            MeshKind::Skinned { skin } => skins.get(*skin).map(|s| s.joints.clone()),
            _ => None,
        };
        let mut primitives = Vec::new();
        for p in mesh.primitives() {
            let place = format!("meshes[{}].primitives[{}]", mesh.index(), p.index());
            if p.mode() != gltf::mesh::Mode::Triangles {
                warnings.push(format!("{place}: mode {:?} is not drawn (only triangles are)", p.mode()));
                continue;
            }
            match read_primitive(&p, buffers, skin_joints.as_deref(), (textures, texture_image)) {
                Ok(mut prim) => {
                    match read_morphs(&p, buffers, prim.positions.len()) {
                        Ok(m) => prim.morph_positions = m,
                        Err(m) => warnings.push(format!("{place}: {m}; its morph targets are left out")),
                    }
                    primitives.push(prim);
                }
                Err(m) => warnings.push(format!("{place}: {m}; the primitive is left out")),
            }
        }
        let name = n.name().or(mesh.name()).map_or_else(|| format!("mesh{}", mesh.index()), str::to_string);
        meshes.push(Mesh { name, kind, primitives, gltf_mesh: Some(mesh.index()), morph_names: Vec::new() });
    }
    meshes
}

/// Skinned when the node has a skin; else rigid under its nearest joint ancestor; else static.
fn mesh_kind(n: &gltf::Node, tree: &NodeTree, is_joint: &[bool], node_to_joint: &HashMap<usize, usize>) -> MeshKind {
    match n.skin() {
        Some(s) => MeshKind::Skinned { skin: s.index() },
        None => match nearest_joint(&tree.parent, is_joint, n.index()) {
            Some(jn) => MeshKind::Rigid {
                joint: node_to_joint[&jn],
                joint_from_mesh: tree.world[jn].inverse() * tree.world[n.index()],
            },
            None => MeshKind::Static { model_from_mesh: tree.world[n.index()] },
        },
    }
}

/// One triangle primitive: attributes of any component type (`attributes.rs`) checked against
/// the vertex count, joints remapped from skin slots to skeleton joints, indices checked, the
/// base colour (and its texture, where that image was read, with its texture transform applied
/// to the UVs).
fn read_primitive(
    p: &gltf::Primitive,
    buffers: &[Vec<u8>],
    skin_joints: Option<&[usize]>,
    (textures, texture_image): (&[Texture], &[Option<usize>]),
) -> Result<Primitive, String> {
    let reader = p.reader(|b| buffers.get(b.index()).map(Vec::as_slice));
    let attribute = |s: gltf::Semantic| p.get(&s);
    let what = |name: &'static str| move |e: String| format!("{name}: {e}");
    let positions: Vec<[f32; 3]> =
        read_f32(&attribute(gltf::Semantic::Positions).ok_or("no POSITION attribute")?, buffers)
            .map_err(what("POSITION"))?;
    let n = positions.len();
    if positions.iter().any(|v| !v.iter().all(|x| x.is_finite())) {
        return Err("POSITION holds NaN or infinity".into());
    }
    let normals =
        attribute(gltf::Semantic::Normals).map(|a| read_f32::<3>(&a, buffers)).transpose().map_err(what("NORMAL"))?;
    let mut uvs = attribute(gltf::Semantic::TexCoords(0))
        .map(|a| read_f32::<2>(&a, buffers))
        .transpose()
        .map_err(what("TEXCOORD_0"))?;
    let mut joints: Option<Vec<[u16; 4]>> = reader.read_joints(0).map(|j| j.into_u16().collect());
    let weights = attribute(gltf::Semantic::Weights(0))
        .map(|a| read_f32::<4>(&a, buffers))
        .transpose()
        .map_err(what("WEIGHTS_0"))?;
    for (what, len) in [
        ("NORMAL", normals.as_ref().map(Vec::len)),
        ("TEXCOORD_0", uvs.as_ref().map(Vec::len)),
        ("JOINTS_0", joints.as_ref().map(Vec::len)),
        ("WEIGHTS_0", weights.as_ref().map(Vec::len)),
    ] {
        if let Some(l) = len
            && l != n
        {
            return Err(format!("{what} has {l} entries for {n} vertices"));
        }
    }
    if let (Some(js), Some(skin)) = (joints.as_mut(), skin_joints) {
        for v in js.iter_mut() {
            for slot in v.iter_mut() {
                let Some(&j) = skin.get(*slot as usize) else {
                    return Err(format!("JOINTS_0 refers to skin joint {} but the skin has {}", slot, skin.len()));
                };
                *slot = u16::try_from(j).map_err(|_| "joint index beyond 65535")?;
            }
        }
    } else {
        joints = None;
    }
    let mut indices: Vec<u32> = match reader.read_indices() {
        Some(i) => i.into_u32().collect(),
        None => (0..n as u32).collect(),
    };
    if let Some(bad) = indices.iter().find(|&&i| i as usize >= n) {
        return Err(format!("index {bad} is beyond the {n} vertices"));
    }
    indices.truncate(indices.len() / 3 * 3);
    let mat = p.material();
    let pbr = mat.pbr_metallic_roughness();
    let info = pbr.base_color_texture();
    let base_color_texture = info
        .as_ref()
        .and_then(|t| texture_image.get(t.texture().index()).copied().flatten())
        .filter(|&i: &usize| textures.get(i).is_some_and(|t| !t.bytes.is_empty()));
    if let (Some(uvs), Some(info)) = (uvs.as_mut(), info.as_ref()) {
        transform_uvs(uvs, info);
    }
    Ok(Primitive {
        positions,
        normals,
        uvs,
        joints: if weights.is_some() { joints } else { None },
        weights,
        indices,
        base_color: pbr.base_color_factor(),
        base_color_texture,
        morph_positions: Vec::new(),
    })
}

/// The position offsets of a primitive's morph targets, one list of `n` per target (zeros for a
/// target without positions).
fn read_morphs(p: &gltf::Primitive, buffers: &[Vec<u8>], n: usize) -> Result<Vec<Vec<[f32; 3]>>, String> {
    let mut out = Vec::new();
    for (k, t) in p.morph_targets().enumerate() {
        let d = match t.positions() {
            Some(a) => read_f32::<3>(&a, buffers).map_err(|e| format!("targets[{k}].POSITION: {e}"))?,
            None => vec![[0.0; 3]; n],
        };
        if d.len() != n {
            return Err(format!("targets[{k}].POSITION has {} entries for {n} vertices", d.len()));
        }
        if d.iter().any(|v| !v.iter().all(|x| x.is_finite())) {
            return Err(format!("targets[{k}].POSITION holds NaN or infinity"));
        }
        out.push(d);
    }
    Ok(out)
}

/// MIME type of encoded image bytes, from their signature.
fn guess_mime(b: &[u8]) -> &'static str {
    if b.starts_with(b"\x89PNG") {
        "image/png"
    } else if b.starts_with(b"\xFF\xD8") {
        "image/jpeg"
    } else if b.len() >= 12 && b.starts_with(b"RIFF") && &b[8..12] == b"WEBP" {
        "image/webp"
    } else if b.starts_with(b"\xABKTX 20\xBB") {
        "image/ktx2"
    } else {
        "application/octet-stream"
    }
}
