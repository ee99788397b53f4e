//! glTF reader: the entry point and the order of the steps. Each step lives beside this file,
//! named for what it reads:
//!
//! ```text
//! bytes -> document.rs (container, JSON, validation, buffers, views, accessors)
//!       -> compressed/ (Draco and meshopt data decoded: plain glTF from here on)
//!       -> nodes.rs    (node tree, joint set, raw skeleton)
//!       -> skins.rs    (inverse bind matrices, bind pose vs node transforms as rest)
//!       -> meshes.rs   (images, meshes, primitives; attributes.rs: any component type)
//!       -> animation.rs (clips)
//!       -> vrm.rs      (humanoid table), then the coordinate frame here
//! ```

use super::{GltfDocument, animation, compressed, document, meshes, nodes, skins, vrm};
use crate::{
    frame::{self, Axis, CoordinateFrame, Provenance},
    io::{Format, ImportError, Imported},
    skeleton::Skeleton,
};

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
    let (json_bytes, blob) = document::split_container(bytes)?;
    let mut json: serde_json::Value =
        serde_json::from_slice(&json_bytes).map_err(|e| ImportError::gltf("JSON", e.to_string()))?;
    let mut doc = gltf::Gltf::from_slice_without_validation(&json_bytes)
        .map_err(|e| ImportError::gltf("JSON", e.to_string()))?
        .document;
    document::validate(&doc)?;
    let mut warnings = Vec::new();
    let scene_root = nodes::add_scene_root(&mut json, &doc).map(|(root, w)| {
        warnings.push(w);
        root
    });
    if scene_root.is_some() {
        // The document with the added root node, read (and checked) again.
        let rooted = serde_json::to_vec(&json).map_err(|e| ImportError::gltf("JSON", e.to_string()))?;
        doc = gltf::Gltf::from_slice_without_validation(&rooted)
            .map_err(|e| ImportError::gltf("JSON", e.to_string()))?
            .document;
        document::validate(&doc)?;
    }
    let mut buffers = document::read_buffers(&doc, &blob, resolve)?;
    document::check_views_and_accessors(&doc, &buffers)?;
    // What the file holds: its own bytes, or its buffers where they are larger (external
    // files), not the fallback buffers that decoding fills.
    let held = bytes.len().max(
        doc.buffers()
            .filter(|b| !compressed::is_fallback(b))
            .filter_map(|b| buffers.get(b.index()))
            .map(Vec::len)
            .sum(),
    );
    document::check_decoded_size(&doc, crate::io::memory_limit(held))?;
    if compressed::decode(&mut json, &mut buffers, &mut warnings)? {
        // The decoded document is plain glTF: read (and checked) again.
        let decoded = serde_json::to_vec(&json).map_err(|e| ImportError::gltf("JSON", e.to_string()))?;
        doc = gltf::Gltf::from_slice_without_validation(&decoded)
            .map_err(|e| ImportError::gltf("decoded document", e.to_string()))?
            .document;
        document::validate(&doc)?;
        document::check_views_and_accessors(&doc, &buffers)?;
    }

    let tree = nodes::read_tree(&doc)?;
    let skins_doc: Vec<gltf::Skin> = doc.skins().collect();
    let joints = nodes::choose_joints(&skins_doc, &tree, scene_root, &mut warnings)?;
    let bind = skins::read_bind_pose(&skins_doc, &tree, &joints.roots, &buffers, &mut warnings)?;
    let mut rig = nodes::raw_skeleton(&tree, &joints, &bind.world, &mut warnings);
    let rest = skins::choose_rest(&mut rig, &mut warnings);
    let (skeleton, raw_to_joint) =
        Skeleton::from_raw(&rig.raw).map_err(|e| ImportError::gltf("skins", e.to_string()))?;
    let order = nodes::joint_order(&joints.joint_nodes, &raw_to_joint, &rig.pre_of_raw, skeleton.len());
    let skins = skins::skeleton_skins(bind.skins, &skeleton, &order.node_to_joint);

    let (textures, uri_images, texture_image) = meshes::read_textures(&doc, &buffers, resolve, &mut warnings);
    let meshes = meshes::read_meshes(
        &tree,
        &joints.is_joint,
        &order.node_to_joint,
        &skins,
        &buffers,
        (&textures, &texture_image),
        &mut warnings,
    );
    let clips = animation::read_animations(
        &doc,
        &buffers,
        &order.node_to_joint,
        &order.joint_pre,
        &skeleton,
        clip_name,
        &mut warnings,
    )?;
    let (format, humanoid) = vrm::read(&json, &order.node_to_joint, &skeleton, format, &mut warnings);
    let frame = gltf_frame(&skeleton, &mut warnings);
    Ok(Imported {
        format,
        skeleton,
        clips,
        frame,
        rest,
        skins,
        meshes,
        textures,
        humanoid,
        bvh_channels: None,
        gltf: Some(GltfDocument {
            json,
            buffers,
            uri_images,
            joint_nodes: order.joint_nodes,
            joint_pre: order.joint_pre,
        }),
        added_root: joints.added_root,
        warnings,
    })
}

/// Axes: glTF is Y-up and metres by specification; forward is detected (VRM 0.x faces -Z). A
/// skeleton that looks like another axis is up gets a warning.
fn gltf_frame(skeleton: &Skeleton, warnings: &mut Vec<String>) -> CoordinateFrame {
    let positions = skeleton.rest_positions();
    let mut fr = frame::detect(&[&positions], skeleton.parents());
    // One joint (a file without a skeleton) has no geometry to tell.
    if fr.up != Axis::PosY && skeleton.len() > 1 {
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
    fr
}
