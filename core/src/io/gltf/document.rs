//! glTF import, the document: the GLB container, the JSON, checks the gltf crate leaves out,
//! buffers (embedded, external or data: URIs), buffer views and accessors.
//!
//! Everything here runs before any node or skin is read, so the later steps may index buffers
//! by the ranges checked here.

use base64::Engine as _;

use super::compressed;
use crate::io::ImportError;

/// The JSON chunk and the binary chunk (GLB only) of a glTF or GLB file.
///
/// # Errors
/// When a GLB container is malformed.
pub fn split_container(bytes: &[u8]) -> Result<(Vec<u8>, Option<Vec<u8>>), ImportError> {
    Ok(if bytes.starts_with(b"glTF") {
        let glb = gltf::Glb::from_slice(bytes).map_err(|e| ImportError::gltf("GLB container", e.to_string()))?;
        (glb.json.into_owned(), glb.bin.map(|b| b.into_owned()))
    } else {
        (bytes.to_vec(), None)
    })
}

/// The data of every buffer, each at least as long as it declares. `blob` is the GLB binary chunk.
pub(super) fn read_buffers(
    doc: &gltf::Document,
    blob: &Option<Vec<u8>>,
    resolve: &dyn Fn(&str) -> Option<Vec<u8>>,
) -> Result<Vec<Vec<u8>>, ImportError> {
    let mut buffers: Vec<Vec<u8>> = Vec::new();
    let mut fallbacks = Vec::new();
    for b in doc.buffers() {
        let place = format!("buffers[{}]", b.index());
        if compressed::is_fallback(&b) {
            // Filled by the decoded views (compressed/meshopt.rs): its bytes need not be in the file.
            fallbacks.push(b.index());
            buffers.push(Vec::new());
            continue;
        }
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
    // Decoded data is a bounded multiple of the compressed data, so a fallback buffer that
    // claims more, or more than the file may decode to, is refused before it is allocated.
    let present: usize = buffers.iter().map(Vec::len).sum();
    let limit = crate::io::memory_limit(present);
    for i in fallbacks {
        let len = doc.buffers().nth(i).map_or(0, |b| b.length());
        if len > limit {
            return Err(ImportError::gltf(
                format!("buffers[{i}]"),
                format!(
                    "a fallback buffer of {} MB is more than this file may decode to ({} MB)",
                    len >> 20,
                    limit >> 20
                ),
            ));
        }
        if len > present.saturating_mul(1024).saturating_add(1 << 20) {
            return Err(ImportError::gltf(
                format!("buffers[{i}]"),
                format!("a fallback buffer of {len} bytes is more than {present} bytes of compressed data can fill"),
            ));
        }
        buffers[i] = vec![0; len];
    }
    Ok(buffers)
}

/// Refuses a buffer view that reaches past its buffer, then an accessor that reaches past its view.
pub(super) fn check_views_and_accessors(doc: &gltf::Document, buffers: &[Vec<u8>]) -> Result<(), ImportError> {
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
    Ok(())
}

/// Refuses a document whose data, as read, would take more than `limit` bytes (see
/// `io::memory_limit`): one accessor that claims more, or the meshes' attributes, indices and
/// morph targets summed over every node that shows them (a primitive is read once per node).
/// Zero-filled, sparse and Draco accessors claim a count that no buffer view bounds, and one
/// accessor may serve many morph targets, primitives and nodes: these are the ways a small file
/// could ask for gigabytes.
pub(super) fn check_decoded_size(doc: &gltf::Document, limit: usize) -> Result<(), ImportError> {
    let size = |a: &gltf::Accessor| a.count().saturating_mul(a.size());
    let mb = |b: usize| format!("{} MB", b.div_ceil(1 << 20));
    for a in doc.accessors() {
        if size(&a) > limit {
            return Err(ImportError::gltf(
                format!("accessors[{}]", a.index()),
                format!(
                    "claims {} elements of {} bytes ({}), more than this file may decode to ({}): it is corrupt or hostile",
                    a.count(),
                    a.size(),
                    mb(size(&a)),
                    mb(limit)
                ),
            ));
        }
    }
    let mut total = 0usize;
    for node in doc.nodes() {
        let Some(mesh) = node.mesh() else { continue };
        for p in mesh.primitives() {
            let mut bytes = p.attributes().map(|(_, a)| size(&a)).fold(0, usize::saturating_add);
            bytes = bytes.saturating_add(p.indices().map_or(0, |a| size(&a)));
            let targets = p.morph_targets().count();
            for t in p.morph_targets() {
                for a in [t.positions(), t.normals(), t.tangents()].into_iter().flatten() {
                    bytes = bytes.saturating_add(size(&a));
                }
            }
            total = total.saturating_add(bytes);
            if total > limit {
                return Err(ImportError::gltf(
                    format!("meshes[{}].primitives[{}]", mesh.index(), p.index()),
                    format!(
                        "its attributes and {targets} morph targets take {}, and with the meshes before it (node {}) more than this file may decode to ({}): it is corrupt or hostile",
                        mb(bytes),
                        node.index(),
                        mb(limit)
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The gltf crate's validation, with the checks it leaves out (and would panic on later) first.
pub(super) fn validate(doc: &gltf::Document) -> Result<(), ImportError> {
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
    root.validate(root, gltf::json::Path::new, &mut |path, err| {
        let path = path();
        // The specification lets an accessor leave out its bufferView: it is zero-filled, unless
        // sparse values or an extension (Draco's, meshopt's) give its data. The gltf crate's
        // check is stricter than the specification; the readers treat such an accessor as the
        // zeros it stands for, or leave out what they cannot decode, with a warning.
        if matches!(err, gltf::json::validation::Error::Missing) && is_accessor_buffer_view(path.as_str()) {
            return;
        }
        // Extensions the importer reads itself (compressed/mod.rs), and textures whose image is
        // given by such an extension, are not refused.
        if matches!(err, gltf::json::validation::Error::Unsupported) && is_read_here(root, path.as_str()) {
            return;
        }
        if matches!(err, gltf::json::validation::Error::Missing) && has_extension_source(root, path.as_str()) {
            return;
        }
        errors.push((path, err));
    });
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

/// Whether a validation path is `extensionsRequired[N] = ...` for an extension read here.
fn is_read_here(root: &gltf::json::Root, path: &str) -> bool {
    path.strip_prefix("extensionsRequired[")
        .and_then(|rest| rest.split_once(']'))
        .and_then(|(n, _)| n.parse::<usize>().ok())
        .and_then(|n| root.extensions_required.get(n))
        .is_some_and(|ext| compressed::READ_HERE.contains(&ext.as_str()))
}

/// Whether a validation path is `textures[N].source` of a texture whose image an extension
/// gives (`EXT_texture_webp`, `KHR_texture_basisu`).
fn has_extension_source(root: &gltf::json::Root, path: &str) -> bool {
    path.strip_prefix("textures[")
        .and_then(|rest| rest.strip_suffix("].source"))
        .and_then(|n| n.parse::<usize>().ok())
        .and_then(|n| root.textures.get(n))
        .and_then(|t| t.extensions.as_ref())
        .is_some_and(|e| {
            e.others.iter().any(|(name, v)| compressed::READ_HERE.contains(&name.as_str()) && v.get("source").is_some())
        })
}

/// Whether a validation path is `accessors[N].bufferView`.
fn is_accessor_buffer_view(path: &str) -> bool {
    path.strip_prefix("accessors[")
        .and_then(|rest| rest.strip_suffix("].bufferView"))
        .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
}

/// Refuses an accessor (or its sparse part) whose elements do not fit in its buffer view.
fn check_accessor(a: &gltf::Accessor) -> Result<(), ImportError> {
    let place = format!("accessors[{}]", a.index());
    let size = a.size();
    if let Some(view) = a.view() {
        let stride = view.stride().unwrap_or(size);
        // Elements may not overlap (the readers slice one element per stride; found by the
        // meshopt fuzz target, where the gltf crate's reader asserted).
        if stride < size {
            return Err(ImportError::gltf(
                &place,
                format!("elements of {size} bytes in bufferViews[{}], whose byteStride is {stride}", view.index()),
            ));
        }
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

/// The bytes of a buffer or image URI: a base64 `data:` URI, or a relative file read through `resolve`
/// (absolute paths, schemes and `..` steps are refused).
pub(super) fn load_uri(uri: &str, resolve: &dyn Fn(&str) -> Option<Vec<u8>>) -> Result<Vec<u8>, String> {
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

/// Decodes `%XX` escapes; other bytes (and malformed escapes) are kept.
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
