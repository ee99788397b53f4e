//! FBX (binary 6.x/7.x and ASCII) through the `ufbx` crate: the skeleton from the limb-node
//! hierarchy with pre/post-rotations and rotation orders folded by ufbx, converted to Y-up metres;
//! the bind pose from the skin clusters when the node pose is an animation frame; animation
//! stacks sampled at the file's frame rate. Meshes are not read yet.

use std::collections::HashMap;

use glam::{Mat4, Vec3, Vec4};

use crate::{
    frame::{Axis, Provenance},
    io::{Format, ImportError, Imported, Mesh, MeshKind, Primitive, RestInfo, RestSource, Skin, Texture, detect_frame},
    math::{Transform, quat_angle},
    motion::{Clip, Interpolation, JointTrack, Track},
    skeleton::{RawJoint, RawSkeleton, Skeleton},
};

/// Most frames sampled from one animation stack.
const MAX_FRAMES: usize = 100_000;

fn mat(m: &ufbx::Matrix) -> Mat4 {
    Mat4::from_cols(
        Vec4::new(m.m00 as f32, m.m10 as f32, m.m20 as f32, 0.0),
        Vec4::new(m.m01 as f32, m.m11 as f32, m.m21 as f32, 0.0),
        Vec4::new(m.m02 as f32, m.m12 as f32, m.m22 as f32, 0.0),
        Vec4::new(m.m03 as f32, m.m13 as f32, m.m23 as f32, 1.0),
    )
}

fn err(place: &str, message: impl Into<String>) -> ImportError {
    ImportError::Gltf { place: place.into(), message: message.into() }
}

/// Memory the FBX parser may use per byte of input, and its floor and ceiling.
const FBX_MEMORY_PER_BYTE: usize = 48;
const FBX_MEMORY_MIN: usize = 256 << 20;
const FBX_MEMORY_MAX: usize = 1536 << 20;

/// The version a binary FBX header (`Kaydara FBX Binary`, then a u32 at byte 23) or an ASCII
/// one (`; FBX 7.4.0 project file`) declares, as 7400.
fn header_version(bytes: &[u8]) -> Option<u32> {
    if bytes.starts_with(b"Kaydara FBX Binary") {
        let v = bytes.get(23..27)?;
        return Some(u32::from_le_bytes([v[0], v[1], v[2], v[3]]));
    }
    let head = std::str::from_utf8(&bytes[..bytes.len().min(200)]).ok()?;
    let rest = head.trim_start_matches('\u{feff}').trim_start().strip_prefix("; FBX ")?;
    let mut parts = rest.split(['.', ' ']).map(|p| p.parse::<u32>().ok());
    let (major, minor) = (parts.next()??, parts.next()??);
    Some(major * 1000 + minor * 100)
}

/// A readable message for a ufbx error: what went wrong in words, then the parser's own
/// description and where it stopped.
fn describe_error(e: &ufbx::Error, limit: usize) -> String {
    use ufbx::ErrorType as T;
    let what = match e.type_ {
        T::MemoryLimit | T::AllocationLimit | T::OutOfMemory => format!(
            "the file declares more data than it can hold (reading it would take over {} MB); it is corrupt or hostile",
            limit >> 20
        ),
        T::TruncatedFile => "the file is truncated".to_string(),
        T::NodeDepthLimit => "nodes are nested too deeply".to_string(),
        T::UnsupportedVersion => "this FBX version is not supported (FBX 6.1 / 2006 and newer are)".to_string(),
        T::UnrecognizedFileFormat => "not an FBX file".to_string(),
        T::EmptyFile => "the file is empty".to_string(),
        _ => String::new(),
    };
    let frames = (e.stack_size as usize).min(e.stack.len());
    let detail: Vec<String> =
        e.stack[..frames].iter().map(|f| f.description.trim().to_string()).filter(|d| !d.is_empty()).collect();
    let mut parts = vec![what, e.description.trim().to_string(), e.info().trim().to_string()];
    if let Some(inner) = detail.first() {
        parts.push(format!("({inner})"));
    }
    parts.retain(|p| !p.is_empty());
    parts.dedup();
    parts.join(": ")
}

/// Imports FBX bytes.
pub fn import(
    bytes: &[u8],
    clip_name: &str,
    resolve: &dyn Fn(&str) -> Option<Vec<u8>>,
) -> Result<Imported, ImportError> {
    // A hostile header can declare arrays far larger than the file could hold (compressed
    // arrays say how large they inflate): ufbx refuses to allocate past this.
    let limit = bytes.len().saturating_mul(FBX_MEMORY_PER_BYTE).clamp(FBX_MEMORY_MIN, FBX_MEMORY_MAX);
    let allocator = || ufbx::AllocatorOpts { memory_limit: limit, ..Default::default() };
    let opts = ufbx::LoadOpts {
        temp_allocator: allocator(),
        result_allocator: allocator(),
        target_axes: ufbx::CoordinateAxes::right_handed_y_up(),
        target_unit_meters: 1.0,
        space_conversion: ufbx::SpaceConversion::AdjustTransforms,
        ignore_geometry: false,
        generate_missing_normals: true,
        load_external_files: false,
        ..Default::default()
    };
    let scene = ufbx::load_memory(bytes, opts).map_err(|e| {
        let mut msg = describe_error(&e, limit);
        if matches!(e.type_, ufbx::ErrorType::Unknown | ufbx::ErrorType::None) {
            msg = match header_version(bytes) {
                Some(v) if v < 6100 => format!(
                    "FBX version {}.{} ({v}) is older than the FBX 6.1 (2006) files this reads: {msg}",
                    v / 1000,
                    v % 1000 / 100
                ),
                Some(v) => format!("the FBX {}.{} data is corrupt or encrypted: {msg}", v / 1000, v % 1000 / 100),
                None => format!("the FBX data is corrupt or encrypted: {msg}"),
            };
        }
        err("FBX", msg)
    })?;
    let nodes: Vec<&ufbx::Node> = scene.nodes.iter().map(|n| &**n).collect();
    let index_of = |n: &ufbx::Node| n.element.typed_id as usize;
    let mut is_joint = vec![false; nodes.len()];
    for n in &nodes {
        if n.bone.is_some() && !n.is_root {
            is_joint[index_of(n)] = true;
        }
    }
    let mut bind: HashMap<usize, Mat4> = HashMap::new();
    for c in scene.skin_clusters.iter() {
        if let Some(b) = c.bone_node.as_ref() {
            is_joint[index_of(b)] = true;
            bind.entry(index_of(b)).or_insert_with(|| mat(&c.bind_to_world));
        }
    }
    let joint_nodes: Vec<usize> = (0..nodes.len()).filter(|&i| is_joint[i]).collect();
    if joint_nodes.is_empty() {
        return Err(err("FBX", "the file has no skeleton (no limb nodes and no skin clusters)"));
    }
    let parent_of = |i: usize| nodes[i].parent.as_ref().map(|p| index_of(p));
    let joint_parent = |i: usize, is_joint: &[bool]| {
        let mut p = parent_of(i);
        while let Some(x) = p {
            if is_joint[x] {
                return Some(x);
            }
            p = parent_of(x);
        }
        None
    };
    let mut warnings = Vec::new();
    let mut joint_nodes = joint_nodes;
    let roots: Vec<usize> = joint_nodes.iter().copied().filter(|&n| joint_parent(n, &is_joint).is_none()).collect();
    if roots.len() > 1 {
        // Their nearest common ancestor (not the scene root) becomes the skeleton root.
        let ancestors = |n: usize| {
            let mut v = Vec::new();
            let mut p = parent_of(n);
            while let Some(x) = p {
                v.push(x);
                p = parent_of(x);
            }
            v
        };
        let first = ancestors(roots[0]);
        let lca =
            first.into_iter().find(|a| !nodes[*a].is_root && roots[1..].iter().all(|&r| ancestors(r).contains(a)));
        let Some(lca) = lca else {
            let names: Vec<&str> = roots.iter().map(|&r| &*nodes[r].element.name).collect();
            return Err(err("FBX", format!("the skeleton has {} separate roots ({})", roots.len(), names.join(", "))));
        };
        is_joint[lca] = true;
        joint_nodes.push(lca);
        warnings.push(format!(
            "the joints have {} roots; their common parent {:?} was added as the root",
            roots.len(),
            &*nodes[lca].element.name
        ));
    }
    let node_world: Vec<Mat4> = nodes.iter().map(|n| mat(&n.node_to_world)).collect();
    // Rest pose: the skin clusters' bind pose where the node pose differs from it.
    let height = {
        let ys: Vec<f32> = joint_nodes.iter().map(|&n| node_world[n].w_axis.y).collect();
        let (lo, hi) = ys.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), y| (a.min(*y), b.max(*y)));
        (hi - lo).max(1e-6)
    };
    let (mut max_pos, mut max_deg) = (0.0f32, 0.0f32);
    for (&n, b) in &bind {
        let a = Transform::from_mat4(&node_world[n]);
        let c = Transform::from_mat4(b);
        max_pos = max_pos.max(a.translation.distance(c.translation) / height);
        max_deg = max_deg.max(quat_angle(a.rotation, c.rotation).to_degrees());
    }
    let use_bind = !bind.is_empty() && (max_pos > 1e-3 || max_deg > 0.5);
    let rest_world = |n: usize| if use_bind { bind.get(&n).copied().unwrap_or(node_world[n]) } else { node_world[n] };
    let raw_index: HashMap<usize, usize> = joint_nodes.iter().enumerate().map(|(i, &n)| (n, i)).collect();
    let mut raw = RawSkeleton::default();
    let mut seen: HashMap<String, usize> = HashMap::new();
    for &n in &joint_nodes {
        let jp = joint_parent(n, &is_joint);
        let parent_world = jp.map_or(Mat4::IDENTITY, rest_world);
        let local = parent_world.inverse() * rest_world(n);
        let mut name = nodes[n].element.name.to_string();
        if name.is_empty() {
            name = format!("node{n}");
        }
        let count = seen.entry(name.clone()).or_insert(0);
        *count += 1;
        if *count > 1 {
            name = format!("{name}#{count}");
        }
        let t = Transform::from_mat4(&local);
        if !t.is_finite() {
            return Err(err(&format!("node {name:?}"), "transform holds NaN or infinity"));
        }
        raw.joints.push(RawJoint::new(name, jp.map(|p| raw_index[&p]), t));
    }
    let (skeleton, raw_to_joint) = Skeleton::from_raw(&raw).map_err(|e| err("FBX skeleton", e.to_string()))?;
    let joint_of_raw = |r: usize| raw_to_joint[r];

    // Animation stacks, sampled at the file's rate.
    let fps = if scene.settings.frames_per_second > 0.0 { scene.settings.frames_per_second } else { 30.0 };
    let mut clips = Vec::new();
    for (k, stack) in scene.anim_stacks.iter().enumerate() {
        let span = (stack.time_end - stack.time_begin).max(0.0);
        let frames = ((span * fps).round() as usize + 1).min(MAX_FRAMES);
        if frames < 2 {
            continue;
        }
        let times: Vec<f32> = (0..frames).map(|f| (f as f64 / fps) as f32).collect();
        let mut tr: Vec<Vec<Vec3>> = vec![Vec::with_capacity(frames); joint_nodes.len()];
        let mut ro: Vec<Vec<glam::Quat>> = vec![Vec::with_capacity(frames); joint_nodes.len()];
        let mut sc: Vec<Vec<Vec3>> = vec![Vec::with_capacity(frames); joint_nodes.len()];
        for f in 0..frames {
            let t = stack.time_begin + f as f64 / fps;
            let ev = ufbx::evaluate_scene(&scene, &stack.anim, t, ufbx::EvaluateOpts::default())
                .map_err(|e| err("FBX animation", e.description.to_string()))?;
            let world: Vec<Mat4> = ev.nodes.iter().map(|n| mat(&n.node_to_world)).collect();
            for (r, &n) in joint_nodes.iter().enumerate() {
                let pw = joint_parent(n, &is_joint)
                    .map_or(Mat4::IDENTITY, |p| world.get(p).copied().unwrap_or(Mat4::IDENTITY));
                let w = world.get(n).copied().unwrap_or(Mat4::IDENTITY);
                let l = Transform::from_mat4(&(pw.inverse() * w));
                let q = match ro[r].last() {
                    Some(prev) => crate::math::same_hemisphere(*prev, l.rotation),
                    None => l.rotation,
                };
                tr[r].push(l.translation);
                ro[r].push(q);
                sc[r].push(l.scale);
            }
        }
        let mut tracks = Vec::new();
        for r in 0..joint_nodes.len() {
            let translation = Track::new(times.clone(), std::mem::take(&mut tr[r]), Interpolation::Linear).ok();
            let rotation = Track::new(times.clone(), std::mem::take(&mut ro[r]), Interpolation::Linear).ok();
            let scale_vals = std::mem::take(&mut sc[r]);
            let scale = if scale_vals.iter().any(|s| (*s - Vec3::ONE).abs().max_element() > 1e-4) {
                Track::new(times.clone(), scale_vals, Interpolation::Linear).ok()
            } else {
                None
            };
            tracks.push(JointTrack { joint: joint_of_raw(r), translation, rotation, scale });
        }
        let name =
            if stack.element.name.is_empty() { format!("{clip_name}{k}") } else { stack.element.name.to_string() };
        match Clip::with_frame_period(name, (1.0 / fps) as f32, tracks, skeleton.len()) {
            Ok(c) => clips.push(c),
            Err(e) => warnings.push(format!("animation stack {k}: {e}; left out")),
        }
    }

    // Meshes: skinned (skin deformers onto the joints) and rigid (under a joint).
    let joint_of_node = |n: usize| raw_index.get(&n).map(|&r| joint_of_raw(r));
    let mut textures = Vec::new();
    let (skins, meshes) = read_meshes(&scene, &joint_of_node, &node_world, resolve, &mut textures, &mut warnings);

    let mut frame = detect_frame(&skeleton, None);
    frame.up = Axis::PosY;
    frame.up_source = Provenance::Spec;
    frame.metres_per_unit = 1.0;
    frame.unit = "m".into();
    frame.unit_source = Provenance::Spec;
    let positions = skeleton.rest_positions();
    let (lo, hi) = positions.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), p| (a.min(p.y), b.max(p.y)));
    frame.height = (hi - lo).max(0.0);
    warnings.push(format!(
        "converted from the file's units ({} m per unit) and axes to Y-up metres",
        scene.settings.original_unit_meters as f32
    ));
    Ok(Imported {
        format: Format::Fbx,
        skeleton,
        clips,
        frame,
        rest: RestInfo {
            source: if use_bind { RestSource::InverseBindMatrices } else { RestSource::NodeTransforms },
            node_vs_bind_position: (!bind.is_empty()).then_some(max_pos),
            node_vs_bind_degrees: (!bind.is_empty()).then_some(max_deg),
        },
        skins,
        meshes,
        textures,
        humanoid: None,
        bvh_channels: None,
        gltf: None,
        added_root: None,
        warnings,
    })
}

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
fn read_meshes(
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
        let instance = mesh.element.instances.iter().next();
        // Joint slots of the first skin deformer.
        let deformer = mesh.skin_deformers.iter().next();
        let mut slot_of_cluster: Vec<Option<u16>> = Vec::new();
        let mut skin = Skin { name: name.clone(), joints: Vec::new(), inverse_bind: Vec::new() };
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
        // A rigid mesh: under a joint, no skin.
        let rigid = if deformer.is_none() {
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
        } else {
            None
        };
        if deformer.is_none() && rigid.is_none() {
            continue;
        }
        let mut positions = Vec::with_capacity(mesh.num_triangles * 3);
        let mut normals = Vec::with_capacity(mesh.num_triangles * 3);
        let mut joints = Vec::with_capacity(mesh.num_triangles * 3);
        let mut weights = Vec::with_capacity(mesh.num_triangles * 3);
        let mut uvs = Vec::with_capacity(if mesh.vertex_uv.exists { mesh.num_triangles * 3 } else { 0 });
        let mut tri = vec![0u32; mesh.max_face_triangles * 3];
        for face in mesh.faces.iter() {
            let n = ufbx::triangulate_face(&mut tri, mesh, *face) as usize;
            for &ix in &tri[..n * 3] {
                let ix = ix as usize;
                let p = mesh.vertex_position[ix];
                positions.push([p.x as f32, p.y as f32, p.z as f32]);
                let nrm = if mesh.vertex_normal.exists {
                    mesh.vertex_normal[ix]
                } else {
                    ufbx::Vec3 { x: 0.0, y: 1.0, z: 0.0 }
                };
                normals.push([nrm.x as f32, nrm.y as f32, nrm.z as f32]);
                if mesh.vertex_uv.exists {
                    // FBX puts the UV origin at the bottom left, glTF (and the renderer) at the top.
                    let uv = mesh.vertex_uv[ix];
                    uvs.push([uv.x as f32, 1.0 - uv.y as f32]);
                }
                let (mut js, mut ws) = ([0u16; 4], [0f32; 4]);
                if let Some(d) = deformer {
                    let v = mesh.vertex_indices.get(ix).copied().unwrap_or(0) as usize;
                    if let Some(sv) = d.vertices.get(v) {
                        let mut list: Vec<(u16, f32)> = (sv.weight_begin..sv.weight_begin + sv.num_weights)
                            .filter_map(|w| d.weights.get(w as usize))
                            .filter_map(|w| {
                                slot_of_cluster
                                    .get(w.cluster_index as usize)
                                    .copied()
                                    .flatten()
                                    .map(|j| (j, w.weight as f32))
                            })
                            .collect();
                        list.sort_by(|a, b| b.1.total_cmp(&a.1));
                        let sum: f32 = list.iter().take(4).map(|x| x.1).sum();
                        for (k, (j, w)) in list.iter().take(4).enumerate() {
                            js[k] = *j;
                            ws[k] = if sum > 0.0 { w / sum } else { 0.0 };
                        }
                    }
                } else if let Some((j, _)) = rigid {
                    js[0] = u16::try_from(j).unwrap_or(0);
                    ws[0] = 1.0;
                }
                joints.push(js);
                weights.push(ws);
            }
        }
        if positions.is_empty() {
            continue;
        }
        let base_color = mesh
            .materials
            .iter()
            .next()
            .map(|m| {
                let c = if m.pbr.base_color.has_value {
                    m.pbr.base_color.value_vec4
                } else {
                    m.fbx.diffuse_color.value_vec4
                };
                [c.x as f32, c.y as f32, c.z as f32, 1.0]
            })
            .filter(|c| c.iter().all(|x| x.is_finite()) && c[..3].iter().any(|&x| x > 0.02))
            .unwrap_or([0.8, 0.8, 0.8, 1.0]);
        let base_color_texture = mesh.materials.iter().next().and_then(|m| {
            let t = m.pbr.base_color.texture.as_ref().or(m.fbx.diffuse_color.texture.as_ref())?;
            *texture_of.entry(t.element.typed_id).or_insert_with(|| {
                read_texture(t, resolve, warnings).map(|tex| {
                    textures.push(tex);
                    textures.len() - 1
                })
            })
        });
        let has_uvs = uvs.len() == positions.len();
        let indices = (0..positions.len() as u32).collect();
        let primitive = Primitive {
            positions,
            normals: Some(normals),
            uvs: has_uvs.then_some(uvs),
            joints: Some(joints),
            weights: Some(weights),
            indices,
            base_color,
            base_color_texture: base_color_texture.filter(|_| has_uvs),
        };
        let kind = match rigid {
            Some((joint, joint_from_mesh)) => MeshKind::Rigid { joint, joint_from_mesh },
            None => {
                skins.push(skin);
                MeshKind::Skinned { skin: skins.len() - 1 }
            }
        };
        meshes.push(Mesh { name, kind, primitives: vec![primitive] });
    }
    (skins, meshes)
}
