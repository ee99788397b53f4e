//! glTF import, compressed geometry: `EXT_meshopt_compression` (gltfpack's buffer views) and
//! `KHR_draco_mesh_compression` (Draco primitives) are decoded into plain glTF before any node,
//! skin or mesh is read.
//!
//! # How it works
//!
//! ```text
//! JSON + buffers ─► meshopt.rs: every compressed buffer view decoded into its (fallback) buffer,
//!                   the view's extension and the buffers' fallback flags removed
//!                ─► draco.rs:   every Draco primitive decoded; its accessors get buffer views in
//!                   one new buffer, written in their own component types; the extension removed
//!                ─► primitives that could not be decoded are removed (export drops a mesh left
//!                   empty),
//!                   the two extensions leave extensionsUsed and extensionsRequired
//! ```
//!
//! The rest of the importer then reads a document that needs neither extension, and GLB export
//! writes it as it is: valid, uncompressed glTF. `KHR_mesh_quantization` (integer vertex
//! attributes) is no compression of the data but a widening of the types allowed, so it stays:
//! `attributes.rs` reads those types.
//!
//! Rejected alternative: decoding inside the primitive reader. The kept document would still
//! hold accessors whose data lives only in compressed bytes, and every later reader (skins,
//! animations: gltfpack compresses those too) and the exporter would need the same decoding.
//!
//! **Invariant:** decoding never panics on corrupt data: a primitive whose data cannot be
//! decoded is left out with a warning naming it (`meshes[3].primitives[0]: ...`); a compressed
//! view that anything other than a primitive needs (inverse bind matrices, keyframes) is an
//! error naming the view.

mod draco;
mod meshopt;

pub(super) use meshopt::is_fallback;

use std::collections::BTreeSet;

use serde_json::Value;

use crate::io::ImportError;

/// Draco's extension name.
pub(super) const DRACO: &str = "KHR_draco_mesh_compression";
/// meshoptimizer's extension name.
pub(super) const MESHOPT: &str = "EXT_meshopt_compression";

/// Extensions the importer reads itself, so a file that requires them is not refused: the two
/// decoded here, integer vertex attributes (`attributes.rs`), texture transforms (applied to the
/// base colour texture's UVs) and textures whose image is given in an extension (WebP is kept
/// for the app to decode, KTX2 left out with a warning; `meshes.rs`).
pub(super) const READ_HERE: &[&str] =
    &[DRACO, MESHOPT, "KHR_mesh_quantization", "KHR_texture_transform", "EXT_texture_webp", "KHR_texture_basisu"];

/// Decodes the compressed geometry of `json` and `buffers` in place. Returns whether anything
/// changed (the caller then reads the document again from `json`).
pub(super) fn decode(
    json: &mut Value,
    buffers: &mut Vec<Vec<u8>>,
    warnings: &mut Vec<String>,
) -> Result<bool, ImportError> {
    let mut changed = false;
    let mut left_out: BTreeSet<(usize, usize)> = BTreeSet::new();
    let failed = meshopt::decode_views(json, buffers);
    if uses(json, MESHOPT) || failed.is_some() {
        for (view, why) in failed.iter().flatten() {
            leave_out_users(json, *view, why, &mut left_out, warnings)?;
        }
        drop_extension_names(json, MESHOPT);
        changed = true;
    }
    if uses(json, DRACO) || !draco_primitives(json).is_empty() {
        let new_buffer = buffers.len();
        let mut out = Vec::new();
        for (m, p) in draco_primitives(json) {
            if left_out.contains(&(m, p)) {
                continue;
            }
            match draco::decode_primitive(json, buffers, m, p) {
                Ok(decoded) => draco::apply(json, m, p, decoded, new_buffer, &mut out),
                Err(why) => {
                    warnings.push(format!("meshes[{m}].primitives[{p}]: {DRACO}: {why}; the primitive is left out"));
                    left_out.insert((m, p));
                }
            }
        }
        if !out.is_empty() {
            push_buffer(json, out.len());
            buffers.push(out);
        }
        drop_extension_names(json, DRACO);
        changed = true;
    }
    if !left_out.is_empty() {
        remove_primitives(json, &left_out);
    }
    Ok(changed)
}

/// Whether `extensionsUsed` or `extensionsRequired` names `ext`.
fn uses(json: &Value, ext: &str) -> bool {
    ["extensionsUsed", "extensionsRequired"]
        .iter()
        .any(|k| json.get(k).and_then(Value::as_array).is_some_and(|a| a.iter().any(|e| e.as_str() == Some(ext))))
}

/// `(mesh, primitive)` of every primitive with a Draco extension, in file order.
fn draco_primitives(json: &Value) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for (m, mesh) in json.get("meshes").and_then(Value::as_array).into_iter().flatten().enumerate() {
        for (p, prim) in mesh.get("primitives").and_then(Value::as_array).into_iter().flatten().enumerate() {
            if prim.pointer(&format!("/extensions/{DRACO}")).is_some() {
                out.push((m, p));
            }
        }
    }
    out
}

/// Removes `ext` from `extensionsUsed` and `extensionsRequired` (dropping a list left empty).
fn drop_extension_names(json: &mut Value, ext: &str) {
    let Some(obj) = json.as_object_mut() else { return };
    for key in ["extensionsUsed", "extensionsRequired"] {
        if let Some(list) = obj.get_mut(key).and_then(Value::as_array_mut) {
            list.retain(|e| e.as_str() != Some(ext));
            if list.is_empty() {
                obj.remove(key);
            }
        }
    }
}

/// Removes `name` from an object's `extensions` (and `extensions` itself when left empty).
pub(super) fn remove_extension(obj: &mut Value, name: &str) {
    let Some(o) = obj.as_object_mut() else { return };
    let empty = match o.get_mut("extensions").and_then(Value::as_object_mut) {
        Some(exts) => {
            exts.remove(name);
            exts.is_empty()
        }
        None => false,
    };
    if empty {
        o.remove("extensions");
    }
}

/// Appends `{"byteLength": len}` to the document's buffers.
fn push_buffer(json: &mut Value, len: usize) {
    if let Some(obj) = json.as_object_mut() {
        let list = obj.entry("buffers").or_insert_with(|| Value::Array(Vec::new()));
        if let Some(a) = list.as_array_mut() {
            a.push(serde_json::json!({ "byteLength": len }));
        }
    }
}

/// A compressed view that could not be decoded: the primitives that read it are left out with a
/// warning; anything else that reads it (a skin, an animation, an image) makes it an error.
fn leave_out_users(
    json: &Value,
    view: usize,
    why: &str,
    left_out: &mut BTreeSet<(usize, usize)>,
    warnings: &mut Vec<String>,
) -> Result<(), ImportError> {
    let place = format!("bufferViews[{view}]");
    let error = || ImportError::gltf(&place, format!("{MESHOPT}: {why}"));
    let accessors: BTreeSet<usize> = json
        .get("accessors")
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
        .enumerate()
        .filter(|(_, a)| {
            ["/bufferView", "/sparse/indices/bufferView", "/sparse/values/bufferView"]
                .iter()
                .any(|ptr| a.pointer(ptr).and_then(Value::as_u64) == Some(view as u64))
        })
        .map(|(i, _)| i)
        .collect();
    let reads = |v: Option<&Value>| v.and_then(Value::as_u64).is_some_and(|i| accessors.contains(&(i as usize)));
    for skin in json.get("skins").and_then(Value::as_array).into_iter().flatten() {
        if reads(skin.get("inverseBindMatrices")) {
            return Err(error());
        }
    }
    for anim in json.get("animations").and_then(Value::as_array).into_iter().flatten() {
        for s in anim.get("samplers").and_then(Value::as_array).into_iter().flatten() {
            if reads(s.get("input")) || reads(s.get("output")) {
                return Err(error());
            }
        }
    }
    let images = json.get("images").and_then(Value::as_array).into_iter().flatten();
    if images.into_iter().any(|img| img.get("bufferView").and_then(Value::as_u64) == Some(view as u64)) {
        return Err(error());
    }
    for (m, mesh) in json.get("meshes").and_then(Value::as_array).into_iter().flatten().enumerate() {
        for (p, prim) in mesh.get("primitives").and_then(Value::as_array).into_iter().flatten().enumerate() {
            let attrs = prim.get("attributes").and_then(Value::as_object).into_iter().flat_map(|o| o.values());
            let targets = prim
                .get("targets")
                .and_then(Value::as_array)
                .into_iter()
                .flatten()
                .filter_map(Value::as_object)
                .flat_map(|o| o.values());
            let mut used = attrs.chain(targets).any(|v| reads(Some(v)));
            used |= reads(prim.get("indices"));
            if used && left_out.insert((m, p)) {
                warnings
                    .push(format!("meshes[{m}].primitives[{p}]: {place}: {MESHOPT}: {why}; the primitive is left out"));
            }
        }
    }
    Ok(())
}

/// Removes the primitives in `left_out`. A mesh left with none stays (empty) while importing,
/// so its node is still no joint; GLB export drops it.
fn remove_primitives(json: &mut Value, left_out: &BTreeSet<(usize, usize)>) {
    let Some(meshes) = json.get_mut("meshes").and_then(Value::as_array_mut) else { return };
    for (m, mesh) in meshes.iter_mut().enumerate() {
        if let Some(prims) = mesh.get_mut("primitives").and_then(Value::as_array_mut) {
            let mut p = 0;
            prims.retain(|_| {
                p += 1;
                !left_out.contains(&(m, p - 1))
            });
        }
    }
}

/// A JSON field as an index or count.
fn usize_at(v: &Value, key: &str) -> Option<usize> {
    v.get(key).and_then(Value::as_u64).and_then(|x| usize::try_from(x).ok())
}

/// The number of components of an accessor `type`.
fn components(ty: &str) -> Option<usize> {
    Some(match ty {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" | "MAT2" => 4,
        "MAT3" => 9,
        "MAT4" => 16,
        _ => return None,
    })
}

#[cfg(test)]
mod tests;
