//! FBX (binary 6.x/7.x and ASCII) through the `ufbx` crate: the skeleton from the limb-node
//! hierarchy with pre/post-rotations and rotation orders folded by ufbx, converted to Y-up metres;
//! the bind pose from the skin clusters when the node pose is an animation frame; animation
//! stacks sampled at the file's frame rate. Meshes and their textures are read in `mesh.rs`.

mod mesh;

use std::collections::HashMap;

use glam::{Mat4, Vec3, Vec4};

use crate::{
    frame::{Axis, CoordinateFrame, Provenance},
    io::{Format, ImportError, Imported, RestInfo, RestSource, detect_frame},
    math::{Transform, quat_angle},
    motion::{Clip, Interpolation, JointTrack, Track},
    skeleton::{RawJoint, RawSkeleton, Skeleton},
};

/// Most frames sampled from one animation stack.
const MAX_FRAMES: usize = 100_000;

/// A ufbx affine matrix as a glam matrix.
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
    let scene = load_scene(bytes)?;
    let mut joints = find_joints(&scene)?;
    let mut warnings = Vec::new();
    let roots: Vec<usize> = joints.joint_nodes.iter().copied().filter(|&n| joints.joint_parent(n).is_none()).collect();
    if roots.len() > 1 {
        add_common_root(&mut joints, &roots, &mut warnings)?;
    }
    let node_world: Vec<Mat4> = joints.nodes.iter().map(|n| mat(&n.node_to_world)).collect();
    // Rest pose: the skin clusters' bind pose where the node pose differs from it.
    let rest = choose_rest(&joints, &node_world);
    let raw_index: HashMap<usize, usize> = joints.joint_nodes.iter().enumerate().map(|(i, &n)| (n, i)).collect();
    // The bind pose is the rest where the node pose differs from it.
    let use_bind = rest.source == RestSource::InverseBindMatrices;
    let bind_world = if use_bind { bind_rest_world(&joints, &node_world) } else { HashMap::new() };
    let raw = raw_skeleton(&joints, &raw_index, |n: usize| bind_world.get(&n).copied().unwrap_or(node_world[n]))?;
    let (skeleton, raw_to_joint) = Skeleton::from_raw(&raw).map_err(|e| err("FBX skeleton", e.to_string()))?;
    let clips = read_clips(&scene, &joints, &raw_to_joint, &skeleton, clip_name, &mut warnings)?;

    let joint_of_node = |n: usize| raw_index.get(&n).map(|&r| raw_to_joint[r]);
    let mut textures = Vec::new();
    let (skins, meshes) = mesh::read_meshes(&scene, &joint_of_node, &node_world, resolve, &mut textures, &mut warnings);
    let frame = fbx_frame(&skeleton, &scene, &mut warnings);
    Ok(Imported {
        format: Format::Fbx,
        skeleton,
        clips,
        frame,
        rest,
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

/// Parses the bytes with ufbx (Y-up metres, within a memory limit sized by the input), with a
/// readable error.
fn load_scene(bytes: &[u8]) -> Result<ufbx::SceneRoot, ImportError> {
    // A hostile header can declare arrays far larger than the file could hold (compressed
    // arrays say how large they inflate): ufbx refuses to allocate past this.
    let limit = crate::io::memory_limit(bytes.len());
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
    ufbx::load_memory(bytes, opts).map_err(|e| {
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
    })
}

/// The scene's nodes and which of them are skeleton joints.
struct Joints<'s> {
    /// Every node, by `typed_id`.
    nodes: Vec<&'s ufbx::Node>,
    /// Per node: is it a joint.
    is_joint: Vec<bool>,
    /// Joint nodes in node order (then an added common root).
    joint_nodes: Vec<usize>,
    /// The first skin cluster's `bind_to_world` of each bone node.
    bind: HashMap<usize, Mat4>,
}

/// A node's index in [`Joints::nodes`].
fn index_of(n: &ufbx::Node) -> usize {
    n.element.typed_id as usize
}

impl Joints<'_> {
    fn parent_of(&self, i: usize) -> Option<usize> {
        self.nodes[i].parent.as_ref().map(|p| index_of(p))
    }

    /// The nearest proper ancestor of node `i` that is a joint.
    fn joint_parent(&self, i: usize) -> Option<usize> {
        let mut p = self.parent_of(i);
        while let Some(x) = p {
            if self.is_joint[x] {
                return Some(x);
            }
            p = self.parent_of(x);
        }
        None
    }
}

/// Joints: limb nodes (other than the scene root) and the bones of skin clusters.
fn find_joints(scene: &ufbx::Scene) -> Result<Joints<'_>, ImportError> {
    let nodes: Vec<&ufbx::Node> = scene.nodes.iter().map(|n| &**n).collect();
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
    Ok(Joints { nodes, is_joint, joint_nodes, bind })
}

/// The name of the scene root when it becomes the skeleton root and has no name of its own.
const SCENE_ROOT: &str = "Scene";

/// Several joint roots: their nearest common ancestor becomes the skeleton root, with a warning.
/// The scene root is that ancestor only where no other node is (two bone trees side by side, as
/// low-poly packs export a body and a prop or a second rig part): the scene is their common root.
fn add_common_root(joints: &mut Joints, roots: &[usize], warnings: &mut Vec<String>) -> Result<(), ImportError> {
    let ancestors = |n: usize| {
        let mut v = Vec::new();
        let mut p = joints.parent_of(n);
        while let Some(x) = p {
            v.push(x);
            p = joints.parent_of(x);
        }
        v
    };
    let first = ancestors(roots[0]);
    let common: Vec<usize> =
        first.into_iter().filter(|a| roots[1..].iter().all(|&r| ancestors(r).contains(a))).collect();
    let lca = common.iter().copied().find(|&a| !joints.nodes[a].is_root).or_else(|| common.first().copied());
    let Some(lca) = lca else {
        let names: Vec<&str> = roots.iter().map(|&r| &*joints.nodes[r].element.name).collect();
        return Err(err("FBX", format!("the skeleton has {} separate roots ({})", roots.len(), names.join(", "))));
    };
    joints.is_joint[lca] = true;
    joints.joint_nodes.push(lca);
    let names: Vec<&str> = roots.iter().map(|&r| &*joints.nodes[r].element.name).collect();
    warnings.push(if joints.nodes[lca].is_root {
        format!(
            "the joints form {} separate trees ({}); the scene root was added as the skeleton root ({SCENE_ROOT:?})",
            roots.len(),
            names.join(", ")
        )
    } else {
        format!(
            "the joints have {} roots; their common parent {:?} was added as the root",
            roots.len(),
            &*joints.nodes[lca].element.name
        )
    });
    Ok(())
}

/// The bind pose of every joint: the skin clusters' bind where they give one; elsewhere (end
/// markers, IK targets and other nodes no cluster binds) the parent's bind pose times the joint's
/// own node-pose local, so such a joint stays where it sits relative to its parent.
fn bind_rest_world(joints: &Joints, node_world: &[Mat4]) -> HashMap<usize, Mat4> {
    fn place(n: usize, joints: &Joints, node_world: &[Mat4], out: &mut HashMap<usize, Mat4>, depth: usize) -> Mat4 {
        if let Some(&m) = out.get(&n) {
            return m;
        }
        let m = match (joints.bind.get(&n), joints.joint_parent(n)) {
            (Some(&b), _) => b,
            (None, Some(p)) if depth < 10_000 => {
                let parent = place(p, joints, node_world, out, depth + 1);
                parent * node_world[p].inverse() * node_world[n]
            }
            (None, _) => node_world[n],
        };
        out.insert(n, m);
        m
    }
    let mut out = HashMap::new();
    for &n in &joints.joint_nodes {
        place(n, joints, node_world, &mut out, 0);
    }
    out
}

/// How far the node pose lies from the skin clusters' bind pose, and which of them is the rest:
/// the bind pose where they differ.
fn choose_rest(joints: &Joints, node_world: &[Mat4]) -> RestInfo {
    let bind = &joints.bind;
    let height = {
        let ys: Vec<f32> = joints.joint_nodes.iter().map(|&n| node_world[n].w_axis.y).collect();
        let (lo, hi) = ys.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), y| (a.min(*y), b.max(*y)));
        (hi - lo).max(1e-6)
    };
    let (mut max_pos, mut max_deg) = (0.0f32, 0.0f32);
    for (&n, b) in bind {
        let a = Transform::from_mat4(&node_world[n]);
        let c = Transform::from_mat4(b);
        max_pos = max_pos.max(a.translation.distance(c.translation) / height);
        max_deg = max_deg.max(quat_angle(a.rotation, c.rotation).to_degrees());
    }
    let use_bind = !bind.is_empty() && (max_pos > 1e-3 || max_deg > 0.5);
    RestInfo {
        source: if use_bind { RestSource::InverseBindMatrices } else { RestSource::NodeTransforms },
        node_vs_bind_position: (!bind.is_empty()).then_some(max_pos),
        node_vs_bind_degrees: (!bind.is_empty()).then_some(max_deg),
    }
}

/// The raw skeleton, one joint per joint node, with rest locals from `rest_world` (repeated names
/// become `name#2`...; a non-finite transform is an error).
fn raw_skeleton(
    joints: &Joints,
    raw_index: &HashMap<usize, usize>,
    rest_world: impl Fn(usize) -> Mat4,
) -> Result<RawSkeleton, ImportError> {
    let mut raw = RawSkeleton::default();
    let mut seen: HashMap<String, usize> = HashMap::new();
    for &n in &joints.joint_nodes {
        let jp = joints.joint_parent(n);
        let parent_world = jp.map_or(Mat4::IDENTITY, &rest_world);
        let local = parent_world.inverse() * rest_world(n);
        let mut name = joints.nodes[n].element.name.to_string();
        if name.is_empty() {
            name = if joints.nodes[n].is_root { SCENE_ROOT.to_string() } else { format!("node{n}") };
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
    Ok(raw)
}

/// Every animation stack (take) of two or more frames, sampled at the file's rate (30 fps when it
/// has none). The first clip is the default: the longest take that moves a joint (Mixamo's
/// "Take 001" beside the real take keys nothing, and a Blender export's takes share one span);
/// the others follow in file order. A stack that does not make a clip is left out with a warning.
fn read_clips(
    scene: &ufbx::Scene,
    joints: &Joints,
    raw_to_joint: &[usize],
    skeleton: &Skeleton,
    clip_name: &str,
    warnings: &mut Vec<String>,
) -> Result<Vec<Clip>, ImportError> {
    let fps = if scene.settings.frames_per_second > 0.0 { scene.settings.frames_per_second } else { 30.0 };
    let joint_elements: std::collections::HashSet<u32> =
        joints.joint_nodes.iter().map(|&n| joints.nodes[n].element.element_id).collect();
    let mut clips = Vec::new();
    let mut default: Option<(usize, usize)> = None;
    for (k, stack) in scene.anim_stacks.iter().enumerate() {
        let span = (stack.time_end - stack.time_begin).max(0.0);
        let frames = ((span * fps).round() as usize + 1).min(MAX_FRAMES);
        if frames < 2 {
            continue;
        }
        let tracks = sample_stack(scene, stack, joints, raw_to_joint, fps, frames)?;
        let name =
            if stack.element.name.is_empty() { format!("{clip_name}{k}") } else { stack.element.name.to_string() };
        match Clip::with_frame_period(name, (1.0 / fps) as f32, tracks, skeleton.len()) {
            Ok(c) => {
                if moves_a_joint(stack, &joint_elements) && default.is_none_or(|(_, f)| frames > f) {
                    default = Some((clips.len(), frames));
                }
                clips.push(c);
            }
            Err(e) => warnings.push(format!("animation stack {k}: {e}; left out")),
        }
    }
    if let Some((d, _)) = default {
        let c = clips.remove(d);
        clips.insert(0, c);
    }
    Ok(clips)
}

/// Whether any layer of the stack holds a curve on a joint whose value changes.
fn moves_a_joint(stack: &ufbx::AnimStack, joint_elements: &std::collections::HashSet<u32>) -> bool {
    stack.layers.iter().any(|layer| {
        layer.anim_props.iter().any(|p| {
            joint_elements.contains(&p.element.element_id)
                && p.anim_value.curves.iter().flatten().any(|c| c.max_value - c.min_value > 1e-6)
        })
    })
}

/// One track per joint: the stack's local translation and rotation at every frame, and scale
/// where it leaves 1.
fn sample_stack(
    scene: &ufbx::Scene,
    stack: &ufbx::AnimStack,
    joints: &Joints,
    raw_to_joint: &[usize],
    fps: f64,
    frames: usize,
) -> Result<Vec<JointTrack>, ImportError> {
    let joint_nodes = &joints.joint_nodes;
    let times: Vec<f32> = (0..frames).map(|f| (f as f64 / fps) as f32).collect();
    let mut tr: Vec<Vec<Vec3>> = vec![Vec::with_capacity(frames); joint_nodes.len()];
    let mut ro: Vec<Vec<glam::Quat>> = vec![Vec::with_capacity(frames); joint_nodes.len()];
    let mut sc: Vec<Vec<Vec3>> = vec![Vec::with_capacity(frames); joint_nodes.len()];
    for f in 0..frames {
        let t = stack.time_begin + f as f64 / fps;
        let ev = ufbx::evaluate_scene(scene, &stack.anim, t, ufbx::EvaluateOpts::default())
            .map_err(|e| err("FBX animation", e.description.to_string()))?;
        let world: Vec<Mat4> = ev.nodes.iter().map(|n| mat(&n.node_to_world)).collect();
        for (r, &n) in joint_nodes.iter().enumerate() {
            let pw = joints.joint_parent(n).map_or(Mat4::IDENTITY, |p| world.get(p).copied().unwrap_or(Mat4::IDENTITY));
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
    let timeline = crate::motion::Timeline::new(times).ok();
    let mut tracks = Vec::new();
    for r in 0..joint_nodes.len() {
        let translation =
            timeline.as_ref().and_then(|tl| Track::on(tl, std::mem::take(&mut tr[r]), Interpolation::Linear).ok());
        let rotation =
            timeline.as_ref().and_then(|tl| Track::on(tl, std::mem::take(&mut ro[r]), Interpolation::Linear).ok());
        let scale_vals = std::mem::take(&mut sc[r]);
        let scale = if scale_vals.iter().any(|s| (*s - Vec3::ONE).abs().max_element() > 1e-4) {
            timeline.as_ref().and_then(|tl| Track::on(tl, scale_vals, Interpolation::Linear).ok())
        } else {
            None
        };
        tracks.push(JointTrack { joint: raw_to_joint[r], translation, rotation, scale });
    }
    Ok(tracks)
}

/// FBX is converted to Y-up metres on load; forward is detected. Says so in a warning (with the
/// file's own unit).
fn fbx_frame(skeleton: &Skeleton, scene: &ufbx::Scene, warnings: &mut Vec<String>) -> CoordinateFrame {
    let mut frame = detect_frame(skeleton, None);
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
    frame
}
