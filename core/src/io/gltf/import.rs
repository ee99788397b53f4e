//! glTF reader: node tree, skins, inverse bind matrices, animations, meshes, textures, VRM tables.

use std::collections::HashMap;

use base64::Engine as _;
use glam::{Mat4, Quat, Vec3};
use gltf::animation::util::ReadOutputs;

use super::{GltfDocument, Mesh, MeshKind, Primitive, Skin, Texture, vrm};
use crate::{
    frame::{self, Axis, Provenance},
    io::{Format, ImportError, Imported, RestInfo, RestSource},
    math::{Transform, quat_angle},
    motion::{Clip, Interpolation, JointTrack, Track},
    skeleton::{RawJoint, RawSkeleton, Skeleton},
};

/// Largest node count accepted.
const MAX_NODES: usize = 1 << 20;

/// Imports glTF JSON or GLB bytes. `resolve` loads external URIs (relative to the file).
pub fn import(
    bytes: &[u8],
    format: Format,
    name: &str,
    resolve: &dyn Fn(&str) -> Option<Vec<u8>>,
) -> Result<Imported, ImportError> {
    // The gltf crate validates indices; as a last line of defence, a panic inside it becomes an error.
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| import_inner(bytes, format, name, resolve)))
        .unwrap_or_else(|_| Err(ImportError::gltf("document", "the glTF reader failed on this file (malformed data)")))
}

fn import_inner(
    bytes: &[u8],
    format: Format,
    clip_name: &str,
    resolve: &dyn Fn(&str) -> Option<Vec<u8>>,
) -> Result<Imported, ImportError> {
    let (json_bytes, blob): (Vec<u8>, Option<Vec<u8>>) = if bytes.starts_with(b"glTF") {
        let glb = gltf::Glb::from_slice(bytes).map_err(|e| ImportError::gltf("GLB container", e.to_string()))?;
        (glb.json.into_owned(), glb.bin.map(|b| b.into_owned()))
    } else {
        (bytes.to_vec(), None)
    };
    let json: serde_json::Value =
        serde_json::from_slice(&json_bytes).map_err(|e| ImportError::gltf("JSON", e.to_string()))?;
    let doc = gltf::Gltf::from_slice_without_validation(&json_bytes)
        .map_err(|e| ImportError::gltf("JSON", e.to_string()))?
        .document;
    validate(&doc)?;
    let mut warnings = Vec::new();

    // Buffers.
    let mut buffers: Vec<Vec<u8>> = Vec::new();
    for b in doc.buffers() {
        let place = format!("buffers[{}]", b.index());
        let data = match b.source() {
            gltf::buffer::Source::Bin => blob
                .clone()
                .ok_or_else(|| ImportError::gltf(&place, "refers to the GLB binary chunk, but the file has none"))?,
            gltf::buffer::Source::Uri(uri) => load_uri(uri, resolve).map_err(|m| ImportError::gltf(&place, m))?,
        };
        if data.len() < b.length() {
            return Err(ImportError::gltf(
                &place,
                format!("declares {} bytes but only {} are present (truncated file?)", b.length(), data.len()),
            ));
        }
        buffers.push(data);
    }
    for v in doc.views() {
        let len = buffers.get(v.buffer().index()).map_or(0, Vec::len);
        if v.offset().checked_add(v.length()).is_none_or(|end| end > len) {
            return Err(ImportError::gltf(
                format!("bufferViews[{}]", v.index()),
                format!("bytes {}..{} lie outside its buffer of {len} bytes", v.offset(), v.offset() + v.length()),
            ));
        }
    }
    for a in doc.accessors() {
        check_accessor(&a)?;
    }

    // Node hierarchy.
    let nodes: Vec<gltf::Node> = doc.nodes().collect();
    if nodes.len() > MAX_NODES {
        return Err(ImportError::gltf("nodes", format!("{} nodes is more than supported", nodes.len())));
    }
    if nodes.is_empty() {
        return Err(ImportError::gltf("nodes", "the file has no nodes, so there is no skeleton"));
    }
    let mut parent: Vec<Option<usize>> = vec![None; nodes.len()];
    for n in &nodes {
        for c in n.children() {
            let ci = c.index();
            if let Some(p) = parent[ci] {
                return Err(ImportError::gltf(
                    format!("nodes[{ci}]"),
                    format!("is a child of both nodes[{p}] and nodes[{}]", n.index()),
                ));
            }
            parent[ci] = Some(n.index());
        }
    }
    for start in 0..nodes.len() {
        let mut cur = start;
        let mut steps = 0;
        while let Some(p) = parent[cur] {
            steps += 1;
            if p == start || steps > nodes.len() {
                return Err(ImportError::gltf(
                    format!("nodes[{start}]"),
                    "the node hierarchy has a cycle (a node is its own ancestor)",
                ));
            }
            cur = p;
        }
    }
    let local: Vec<Mat4> = nodes.iter().map(|n| Mat4::from_cols_array_2d(&n.transform().matrix())).collect();
    for (i, m) in local.iter().enumerate() {
        if !m.is_finite() {
            return Err(ImportError::gltf(format!("nodes[{i}]"), "transform holds NaN or infinity"));
        }
    }
    let world = world_matrices(&parent, &local);

    // Joint set: the union of all skins' joints; without skins, every node that holds no mesh.
    let skins_doc: Vec<gltf::Skin> = doc.skins().collect();
    let mut is_joint = vec![false; nodes.len()];
    let mut joint_nodes: Vec<usize> = Vec::new();
    for s in &skins_doc {
        for j in s.joints() {
            if !is_joint[j.index()] {
                is_joint[j.index()] = true;
                joint_nodes.push(j.index());
            }
        }
    }
    if joint_nodes.is_empty() {
        for n in &nodes {
            if n.mesh().is_none() && n.camera().is_none() {
                is_joint[n.index()] = true;
                joint_nodes.push(n.index());
            }
        }
    }
    if joint_nodes.is_empty() {
        return Err(ImportError::gltf("nodes", "no skin and no plain nodes: the file has no skeleton"));
    }
    // Nearest joint ancestor of each joint; roots have none. Several roots: add their common ancestor.
    let joint_parent = |n: usize, is_joint: &[bool]| -> Option<usize> {
        let mut p = parent[n];
        while let Some(x) = p {
            if is_joint[x] {
                return Some(x);
            }
            p = parent[x];
        }
        None
    };
    let roots: Vec<usize> = joint_nodes.iter().copied().filter(|&n| joint_parent(n, &is_joint).is_none()).collect();
    let mut added_root = None;
    if roots.len() > 1 {
        let Some(lca) = common_ancestor(&parent, &roots) else {
            let names: Vec<String> = roots.iter().map(|&r| node_name(&nodes[r])).collect();
            return Err(ImportError::gltf(
                "skins",
                format!(
                    "the joints form {} separate trees ({}) with no common parent node",
                    roots.len(),
                    names.join(", ")
                ),
            ));
        };
        is_joint[lca] = true;
        joint_nodes.push(lca);
        let names: Vec<String> = roots.iter().map(|&r| node_name(&nodes[r])).collect();
        warnings.push(format!(
            "the skin's joints have {} roots ({}); their common parent node {:?} was added as the skeleton root",
            roots.len(),
            names.join(", "),
            node_name(&nodes[lca])
        ));
        added_root = Some(node_name(&nodes[lca]));
    }

    // Bind pose. At bind time `joint_world * ibm = M` for every joint, where M places the mesh data
    // in the world; the spec says M = identity, exporters differ (mesh node or armature space).
    // M cancels between parent and child, so only the root's placement depends on it; the
    // candidate that best matches the node transforms is used.
    let mut ibm_of: HashMap<usize, Mat4> = HashMap::new();
    let mut skins: Vec<(String, Vec<usize>, Vec<Mat4>)> = Vec::new();
    let mut m_candidates: Vec<Mat4> = vec![Mat4::IDENTITY];
    for s in &skins_doc {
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
        for (slot, &n) in joints.iter().enumerate() {
            if let Some(m) = ibms.get(slot) {
                if m.is_finite() && m.determinant().abs() > 1e-30 && m.inverse().is_finite() {
                    ibm_of.entry(n).or_insert(*m);
                } else {
                    warnings.push(format!(
                        "skins[{}]: the inverse bind matrix of joint {:?} is singular; node transforms are used for it",
                        s.index(),
                        node_name(&nodes[n])
                    ));
                }
            }
        }
        for mesh_node in nodes.iter().filter(|n| n.skin().is_some_and(|k| k.index() == s.index())) {
            m_candidates.push(world[mesh_node.index()]);
        }
        let name = s.name().map_or_else(|| format!("skin{}", s.index()), str::to_string);
        skins.push((name, joints, ibms));
    }
    for &r in &roots {
        if let Some(p) = parent[r] {
            m_candidates.push(world[p]);
        }
    }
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
    let mesh_space =
        m_candidates.iter().copied().min_by(|a, b| mismatch(a).total_cmp(&mismatch(b))).unwrap_or(Mat4::IDENTITY);
    let bind_world: HashMap<usize, Mat4> = ibm_of.iter().map(|(&n, ibm)| (n, mesh_space * ibm.inverse())).collect();

    // Raw skeleton in node order of joint_nodes.
    let node_to_raw: HashMap<usize, usize> = joint_nodes.iter().enumerate().map(|(i, &n)| (n, i)).collect();
    let mut names_seen: HashMap<String, usize> = HashMap::new();
    let mut raw = RawSkeleton::default();
    let mut pre_of_raw = Vec::with_capacity(joint_nodes.len());
    let mut node_rest_world = Vec::with_capacity(joint_nodes.len());
    let mut bind_rest_world = Vec::with_capacity(joint_nodes.len());
    for &n in &joint_nodes {
        let jp = joint_parent(n, &is_joint);
        // joint_from_node: non-joint nodes between the joint parent and this node (or all ancestors).
        let mut pre = Mat4::IDENTITY;
        let mut p = parent[n];
        while let Some(x) = p {
            if Some(x) == jp {
                break;
            }
            pre = local[x] * pre;
            p = parent[x];
        }
        let mut name = node_name(&nodes[n]);
        let count = names_seen.entry(name.clone()).or_insert(0);
        *count += 1;
        if *count > 1 {
            let new = format!("{name}#{count}");
            warnings
                .push(format!("nodes[{n}]: joint name {name:?} is used more than once; this one is called {new:?}"));
            name = new;
        }
        raw.joints.push(RawJoint::new(name, jp.map(|p| node_to_raw[&p]), Transform::from_mat4(&(pre * local[n]))));
        pre_of_raw.push(pre);
        node_rest_world.push(world[n]);
        bind_rest_world.push(bind_world.get(&n).copied());
    }
    // Decide the rest pose: bind pose where it differs from the node transforms.
    let height_guess = extent(&node_rest_world).max(1e-6);
    let mut max_pos = 0.0f32;
    let mut max_deg = 0.0f32;
    let has_bind = bind_rest_world.iter().any(Option::is_some);
    for (i, b) in bind_rest_world.iter().enumerate() {
        if let Some(b) = b {
            let a = Transform::from_mat4(&node_rest_world[i]);
            let bt = Transform::from_mat4(b);
            max_pos = max_pos.max(a.translation.distance(bt.translation) / height_guess);
            max_deg = max_deg.max(quat_angle(a.rotation, bt.rotation).to_degrees());
        }
    }
    let use_bind = has_bind && (max_pos > 1e-3 || max_deg > 0.5);
    if use_bind {
        // Bind world where given; elsewhere the parent's rest world times the node's own local.
        let count = joint_nodes.len();
        let mut rest_world: Vec<Option<Mat4>> = bind_rest_world.clone();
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
        warnings.push(format!(
            "the node transforms hold a pose that differs from the bind pose (up to {:.1}% of the height, {max_deg:.1}°); the bind pose from inverseBindMatrices is used as the rest pose",
            max_pos * 100.0
        ));
    }
    let (skeleton, raw_to_joint) = Skeleton::from_raw(&raw).map_err(|e| ImportError::gltf("skins", e.to_string()))?;
    let node_to_joint: HashMap<usize, usize> =
        joint_nodes.iter().enumerate().map(|(i, &n)| (n, raw_to_joint[i])).collect();
    let mut joint_nodes_sorted = vec![0usize; skeleton.len()];
    let mut joint_pre = vec![Mat4::IDENTITY; skeleton.len()];
    for (i, &n) in joint_nodes.iter().enumerate() {
        joint_nodes_sorted[raw_to_joint[i]] = n;
        joint_pre[raw_to_joint[i]] = pre_of_raw[i];
    }

    // Skins with skeleton indices.
    let skins: Vec<Skin> = skins
        .into_iter()
        .map(|(name, joints, ibms)| {
            let model = skeleton.rest_model();
            let js: Vec<usize> = joints.iter().map(|n| node_to_joint[n]).collect();
            let inverse_bind = if ibms.is_empty() { js.iter().map(|&j| model[j].inverse()).collect() } else { ibms };
            Skin { name, joints: js, inverse_bind }
        })
        .collect();

    // Textures.
    let mut textures = Vec::new();
    let mut uri_images = Vec::new();
    for img in doc.images() {
        let place = format!("images[{}]", img.index());
        let (bytes, mime, from_uri) = match img.source() {
            gltf::image::Source::View { view, mime_type } => {
                let b = &buffers[view.buffer().index()][view.offset()..view.offset() + view.length()];
                (b.to_vec(), mime_type.to_string(), false)
            }
            gltf::image::Source::Uri { uri, mime_type } => match load_uri(uri, resolve) {
                Ok(b) => {
                    let m = mime_type.map_or_else(|| guess_mime(&b).to_string(), str::to_string);
                    (b, m, true)
                }
                Err(m) => {
                    warnings.push(format!("{place}: {m}; the texture is left out"));
                    (Vec::new(), String::new(), true)
                }
            },
        };
        uri_images.push(if from_uri && !bytes.is_empty() { Some((bytes.clone(), mime.clone())) } else { None });
        let name = img.name().map_or_else(|| format!("image{}", img.index()), str::to_string);
        textures.push(Texture { name, mime, bytes });
    }

    // Meshes.
    let mut meshes = Vec::new();
    for n in &nodes {
        let Some(mesh) = n.mesh() else { continue };
        let kind = match n.skin() {
            Some(s) => MeshKind::Skinned { skin: s.index() },
            None => match nearest_joint(&parent, &is_joint, n.index()) {
                Some(jn) => MeshKind::Rigid {
                    joint: node_to_joint[&jn],
                    joint_from_mesh: world[jn].inverse() * world[n.index()],
                },
                None => MeshKind::Static { model_from_mesh: world[n.index()] },
            },
        };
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
            match read_primitive(&p, &buffers, skin_joints.as_deref(), &textures) {
                Ok(prim) => primitives.push(prim),
                Err(m) => warnings.push(format!("{place}: {m}; the primitive is left out")),
            }
        }
        let name = n.name().or(mesh.name()).map_or_else(|| format!("mesh{}", mesh.index()), str::to_string);
        meshes.push(Mesh { name, kind, primitives });
    }

    // Animations.
    let mut clips = Vec::new();
    for anim in doc.animations() {
        let aname = anim.name().map_or_else(
            || if doc.animations().count() == 1 { clip_name.to_string() } else { format!("animation{}", anim.index()) },
            str::to_string,
        );
        let place = format!("animations[{}]", anim.index());
        match read_animation(&anim, &buffers, &node_to_joint, &joint_pre, &skeleton, &aname, &mut warnings) {
            Ok(Some(c)) => clips.push(c),
            Ok(None) => warnings.push(format!("{place} ({aname:?}) animates no joint and is left out")),
            Err(AnimError::LeftOut(m)) => warnings.push(format!("{place} ({aname:?}): {m}; the animation is left out")),
            Err(AnimError::Fatal(m)) => return Err(ImportError::gltf(&place, m)),
        }
    }

    // VRM humanoid table.
    let (format, humanoid) = vrm::read(&json, &node_to_joint, &skeleton, format, &mut warnings);

    // Axes: glTF is Y-up and metres by specification; forward is detected (VRM 0.x faces -Z).
    let positions = skeleton.rest_positions();
    let mut fr = frame::detect(&[&positions], skeleton.parents());
    if fr.up != Axis::PosY {
        warnings.push(format!(
            "the skeleton's geometry suggests {} is up, but glTF is Y-up; Y-up is used (override with --up)",
            fr.up.label()
        ));
    }
    let (lo, hi) = positions.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), p| (a.min(p.y), b.max(p.y)));
    fr.height = (hi - lo).max(0.0);
    fr.up = Axis::PosY;
    fr.up_source = Provenance::Spec;
    fr.metres_per_unit = 1.0;
    fr.unit = "m".into();
    fr.unit_source = Provenance::Spec;
    if matches!(fr.forward, Axis::PosY | Axis::NegY) {
        fr.forward = Axis::PosZ;
    }

    let rest = RestInfo {
        source: if use_bind { RestSource::InverseBindMatrices } else { RestSource::NodeTransforms },
        node_vs_bind_position: has_bind.then_some(max_pos),
        node_vs_bind_degrees: has_bind.then_some(max_deg),
    };
    Ok(Imported {
        format,
        skeleton,
        clips,
        frame: fr,
        rest,
        skins,
        meshes,
        textures,
        humanoid,
        bvh_channels: None,
        gltf: Some(GltfDocument { json, buffers, uri_images, joint_nodes: joint_nodes_sorted, joint_pre }),
        added_root,
        warnings,
    })
}

fn validate(doc: &gltf::Document) -> Result<(), ImportError> {
    use gltf::json::validation::Validate as _;
    let root = doc.as_json();
    let mut errors = Vec::new();
    // The gltf crate's own check of a primitive's POSITION accessor indexes the accessor list
    // before checking the index (and panics on a bad one; found by the gltf fuzz target).
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            for (semantic, accessor) in &prim.attributes {
                if accessor.value() >= root.accessors.len() {
                    let name = match semantic {
                        gltf::json::validation::Checked::Valid(s) => s.to_string(),
                        gltf::json::validation::Checked::Invalid => "?".to_string(),
                    };
                    let place = format!("meshes[{m}].primitives[{p}].attributes.{name}");
                    return Err(ImportError::gltf(place, "refers to an index that does not exist"));
                }
            }
        }
    }
    root.validate(root, gltf::json::Path::new, &mut |path, err| errors.push((path(), err)));
    // The gltf crate leaves animation channel targets unchecked (and panics on them later).
    for (a, anim) in root.animations.iter().enumerate() {
        for (c, ch) in anim.channels.iter().enumerate() {
            let at = |field: &str| {
                gltf::json::Path::new()
                    .field("animations")
                    .index(a)
                    .field("channels")
                    .index(c)
                    .field("target")
                    .field(field)
            };
            if ch.target.node.value() >= root.nodes.len() {
                errors.push((at("node"), gltf::json::validation::Error::IndexOutOfBounds));
            }
            if matches!(ch.target.path, gltf::json::validation::Checked::Invalid) {
                errors.push((at("path"), gltf::json::validation::Error::Invalid));
            }
        }
    }
    if let Some((path, err)) = errors.first() {
        let more = if errors.len() > 1 { format!(" (and {} more problems)", errors.len() - 1) } else { String::new() };
        let msg = match err {
            gltf::json::validation::Error::IndexOutOfBounds => "refers to an index that does not exist".to_string(),
            other => other.to_string(),
        };
        return Err(ImportError::gltf(path.as_str(), format!("{msg}{more}")));
    }
    Ok(())
}

fn check_accessor(a: &gltf::Accessor) -> Result<(), ImportError> {
    let place = format!("accessors[{}]", a.index());
    let size = a.size();
    if let Some(view) = a.view() {
        let stride = view.stride().unwrap_or(size);
        if a.count() > 0 {
            let need = (a.count() - 1)
                .checked_mul(stride)
                .and_then(|x| x.checked_add(a.offset()))
                .and_then(|x| x.checked_add(size));
            if need.is_none_or(|need| need > view.length()) {
                return Err(ImportError::gltf(
                    &place,
                    format!(
                        "{} elements of {size} bytes do not fit in bufferViews[{}] ({} bytes)",
                        a.count(),
                        view.index(),
                        view.length()
                    ),
                ));
            }
        }
    }
    if let Some(sp) = a.sparse() {
        let idx = sp.indices();
        let isz = match idx.index_type() {
            gltf::accessor::sparse::IndexType::U8 => 1,
            gltf::accessor::sparse::IndexType::U16 => 2,
            gltf::accessor::sparse::IndexType::U32 => 4,
        };
        let ok_i = sp
            .count()
            .checked_mul(isz)
            .and_then(|x| x.checked_add(idx.offset()))
            .is_some_and(|e| e <= idx.view().length());
        let vals = sp.values();
        let ok_v = sp
            .count()
            .checked_mul(size)
            .and_then(|x| x.checked_add(vals.offset()))
            .is_some_and(|e| e <= vals.view().length());
        if !ok_i || !ok_v || sp.count() > a.count() {
            return Err(ImportError::gltf(
                format!("{place}.sparse"),
                "sparse indices or values do not fit in their buffer views",
            ));
        }
    }
    Ok(())
}

fn load_uri(uri: &str, resolve: &dyn Fn(&str) -> Option<Vec<u8>>) -> Result<Vec<u8>, String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let Some(comma) = rest.find(',') else { return Err("malformed data: URI (no comma)".into()) };
        let (meta, data) = rest.split_at(comma);
        if !meta.ends_with(";base64") {
            return Err("data: URI is not base64-encoded".into());
        }
        return base64::engine::general_purpose::STANDARD
            .decode(data[1..].trim())
            .map_err(|e| format!("data: URI is not valid base64 ({e})"));
    }
    let decoded = percent_decode(uri);
    if let Some(why) = crate::io::refused_uri(&decoded) {
        return Err(format!(
            "external file {decoded:?} is refused: {why} (only relative paths inside the model's own folder and data: URIs are read)"
        ));
    }
    resolve(&decoded).ok_or_else(|| format!("external file {decoded:?} could not be read"))
}

fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%'
            && i + 2 < b.len()
            && let Some(v) = std::str::from_utf8(&b[i + 1..i + 3]).ok().and_then(|h| u8::from_str_radix(h, 16).ok())
        {
            out.push(v);
            i += 3;
            continue;
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn guess_mime(b: &[u8]) -> &'static str {
    if b.starts_with(b"\x89PNG") {
        "image/png"
    } else if b.starts_with(b"\xFF\xD8") {
        "image/jpeg"
    } else {
        "application/octet-stream"
    }
}

fn node_name(n: &gltf::Node) -> String {
    match n.name() {
        Some(s) if !s.is_empty() => s.to_string(),
        _ => format!("node{}", n.index()),
    }
}

fn world_matrices(parent: &[Option<usize>], local: &[Mat4]) -> Vec<Mat4> {
    let n = local.len();
    let mut world: Vec<Option<Mat4>> = vec![None; n];
    for start in 0..n {
        // Collect the chain of not-yet-computed ancestors, then fill it top-down.
        let mut chain = Vec::new();
        let mut cur = Some(start);
        while let Some(c) = cur {
            if world[c].is_some() {
                break;
            }
            chain.push(c);
            cur = parent[c];
        }
        for &c in chain.iter().rev() {
            let pw = parent[c].and_then(|p| world[p]).unwrap_or(Mat4::IDENTITY);
            world[c] = Some(pw * local[c]);
        }
    }
    world.into_iter().map(|m| m.unwrap_or(Mat4::IDENTITY)).collect()
}

fn common_ancestor(parent: &[Option<usize>], nodes: &[usize]) -> Option<usize> {
    let ancestors = |n: usize| {
        let mut v = Vec::new();
        let mut p = parent[n];
        while let Some(x) = p {
            v.push(x);
            p = parent[x];
        }
        v
    };
    let first = ancestors(*nodes.first()?);
    first.into_iter().find(|a| nodes[1..].iter().all(|&n| ancestors(n).contains(a)))
}

fn nearest_joint(parent: &[Option<usize>], is_joint: &[bool], n: usize) -> Option<usize> {
    let mut p = parent[n];
    while let Some(x) = p {
        if is_joint[x] {
            return Some(x);
        }
        p = parent[x];
    }
    None
}

fn extent(world: &[Mat4]) -> f32 {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for m in world {
        let p = m.w_axis.truncate();
        lo = lo.min(p);
        hi = hi.max(p);
    }
    (hi - lo).max_element().max(0.0)
}

fn read_primitive(
    p: &gltf::Primitive,
    buffers: &[Vec<u8>],
    skin_joints: Option<&[usize]>,
    textures: &[Texture],
) -> Result<Primitive, String> {
    let reader = p.reader(|b| buffers.get(b.index()).map(Vec::as_slice));
    let positions: Vec<[f32; 3]> = reader.read_positions().ok_or("no POSITION attribute")?.collect();
    let n = positions.len();
    if positions.iter().any(|v| !v.iter().all(|x| x.is_finite())) {
        return Err("POSITION holds NaN or infinity".into());
    }
    let normals: Option<Vec<[f32; 3]>> = reader.read_normals().map(Iterator::collect);
    let uvs: Option<Vec<[f32; 2]>> = reader.read_tex_coords(0).map(|t| t.into_f32().collect());
    let mut joints: Option<Vec<[u16; 4]>> = reader.read_joints(0).map(|j| j.into_u16().collect());
    let weights: Option<Vec<[f32; 4]>> = reader.read_weights(0).map(|w| w.into_f32().collect());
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
    let base_color_texture = pbr
        .base_color_texture()
        .and_then(|t| t.texture().source().index().into())
        .filter(|&i: &usize| textures.get(i).is_some_and(|t| !t.bytes.is_empty()));
    Ok(Primitive {
        positions,
        normals,
        uvs,
        joints: if weights.is_some() { joints } else { None },
        weights,
        indices,
        base_color: pbr.base_color_factor(),
        base_color_texture,
    })
}

#[allow(clippy::too_many_arguments)]
/// Why an animation was not read: a problem that leaves it out (with a warning), or data no
/// file may hold (NaN or infinite values), which fails the import.
enum AnimError {
    LeftOut(String),
    Fatal(String),
}

/// A track error: non-finite values are fatal (with the channel), the rest leave the channel out.
fn track_problem(
    e: &crate::motion::TrackError,
    name: &str,
    place: &str,
    warnings: &mut Vec<String>,
) -> Option<AnimError> {
    if matches!(e, crate::motion::TrackError::NonFinite(_)) {
        return Some(AnimError::Fatal(format!("{place}: {e} (not finite)")));
    }
    warnings.push(format!("animation {name:?} {place}: {e}; channel ignored"));
    None
}

fn read_animation(
    anim: &gltf::Animation,
    buffers: &[Vec<u8>],
    node_to_joint: &HashMap<usize, usize>,
    joint_pre: &[Mat4],
    skeleton: &Skeleton,
    name: &str,
    warnings: &mut Vec<String>,
) -> Result<Option<Clip>, AnimError> {
    let mut per_joint: HashMap<usize, JointTrack> = HashMap::new();
    let mut spacing = f32::INFINITY;
    for ch in anim.channels() {
        let node = ch.target().node().index();
        let Some(&j) = node_to_joint.get(&node) else { continue };
        let reader = ch.reader(|b| buffers.get(b.index()).map(Vec::as_slice));
        let Some(times) = reader.read_inputs() else { continue };
        let times: Vec<f32> = times.collect();
        for w in times.windows(2) {
            let d = w[1] - w[0];
            if d > 1e-6 {
                spacing = spacing.min(d);
            }
        }
        let interp = match ch.sampler().interpolation() {
            gltf::animation::Interpolation::Step => Interpolation::Step,
            gltf::animation::Interpolation::Linear => Interpolation::Linear,
            gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
        };
        let pre = Transform::from_mat4(&joint_pre[j]);
        let pre_is_identity = joint_pre[j].abs_diff_eq(Mat4::IDENTITY, 1e-7);
        let entry =
            per_joint.entry(j).or_insert(JointTrack { joint: j, translation: None, rotation: None, scale: None });
        let place = format!("channels[{}]", ch.index());
        match reader.read_outputs() {
            Some(ReadOutputs::Translations(it)) => {
                let v: Vec<Vec3> = it
                    .map(|t| {
                        let t = Vec3::from(t);
                        if pre_is_identity { t } else { joint_pre[j].transform_point3(t) }
                    })
                    .collect();
                match Track::new(times, v, interp) {
                    Ok(t) => entry.translation = Some(t),
                    Err(e) => {
                        if let Some(fatal) = track_problem(&e, name, &place, warnings) {
                            return Err(fatal);
                        }
                    }
                }
            }
            Some(ReadOutputs::Rotations(it)) => {
                let tangents = interp == Interpolation::CubicSpline;
                let v: Vec<Quat> = it
                    .into_f32()
                    .enumerate()
                    .map(|(i, q)| {
                        let q = Quat::from_array(q);
                        let is_tangent = tangents && i % 3 != 1;
                        let q = if is_tangent { q } else { q.normalize() };
                        if pre_is_identity { q } else { pre.rotation * q }
                    })
                    .collect();
                match Track::new(times, v, interp) {
                    Ok(t) => entry.rotation = Some(t),
                    Err(e) => {
                        if let Some(fatal) = track_problem(&e, name, &place, warnings) {
                            return Err(fatal);
                        }
                    }
                }
            }
            Some(ReadOutputs::Scales(it)) => {
                let v: Vec<Vec3> =
                    it.map(|s| if pre_is_identity { Vec3::from(s) } else { pre.scale * Vec3::from(s) }).collect();
                match Track::new(times, v, interp) {
                    Ok(t) => entry.scale = Some(t),
                    Err(e) => {
                        if let Some(fatal) = track_problem(&e, name, &place, warnings) {
                            return Err(fatal);
                        }
                    }
                }
            }
            Some(ReadOutputs::MorphTargetWeights(_)) | None => {}
        }
    }
    let tracks: Vec<JointTrack> = per_joint
        .into_values()
        .filter(|t| t.translation.is_some() || t.rotation.is_some() || t.scale.is_some())
        .collect();
    if tracks.is_empty() {
        return Ok(None);
    }
    let rate = snap_rate(if spacing.is_finite() { 1.0 / spacing } else { 30.0 });
    Clip::new(name, rate, tracks, skeleton.len()).map(Some).map_err(|e| AnimError::LeftOut(e.to_string()))
}

/// Rounds an estimated frame rate to a common one when within 2 %.
fn snap_rate(r: f32) -> f32 {
    const COMMON: [f32; 11] = [12.0, 15.0, 24.0, 25.0, 30.0, 48.0, 50.0, 60.0, 90.0, 120.0, 240.0];
    COMMON
        .iter()
        .copied()
        .find(|c| (r - c).abs() / c < 0.02)
        .unwrap_or((r * 100.0).round() / 100.0)
        .clamp(1.0, 10_000.0)
}
