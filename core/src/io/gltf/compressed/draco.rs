//! `KHR_draco_mesh_compression`: one primitive's Draco bitstream decoded with `draco-core` (pure
//! Rust) into the data of the accessors the primitive declares.
//!
//! The extension maps each attribute semantic to a Draco attribute id; the accessors keep their
//! declared type, component type, normalization and count (which must match the decoded point
//! count). Decoded values are written in that component type, so the document reads as if the
//! data had never been compressed. Attributes outside the extension (morph targets, which the
//! extension does not compress) keep their own buffer views.

use draco_core::{DecodeLimits, DecoderBuffer, MeshDecoder};
use serde_json::{Value, json};

use super::{DRACO, components, remove_extension, usize_at};

/// One accessor's decoded data.
struct Filled {
    /// The accessor.
    accessor: usize,
    /// Element size in bytes.
    size: usize,
    /// The elements, in the accessor's component type.
    data: Vec<u8>,
    /// Whether it is a vertex attribute (else the indices).
    is_attribute: bool,
    /// The new `min` and `max`, for an accessor that declares them (decoded values differ from
    /// the original ones by the quantization, and glTF wants the bounds exact).
    bounds: Option<(Value, Value)>,
}

/// A decoded primitive: the data of each accessor it fills.
pub(super) struct Decoded {
    /// Each attribute, then the indices.
    filled: Vec<Filled>,
    /// Triangle indices when the primitive declared no indices accessor (one is added, u32).
    new_indices: Option<Vec<u8>>,
}

/// An attribute's decoded values, before they are written in the accessor's type.
struct Values<'a> {
    semantic: &'a str,
    accessor: usize,
    comps: usize,
    values: Vec<f32>,
}

/// Decodes the Draco data of `meshes[m].primitives[p]`.
pub(super) fn decode_primitive(json: &Value, buffers: &[Vec<u8>], m: usize, p: usize) -> Result<Decoded, String> {
    let prim = json.pointer(&format!("/meshes/{m}/primitives/{p}")).ok_or("no such primitive")?;
    let ext = prim.pointer(&format!("/extensions/{DRACO}")).ok_or("no Draco extension")?;
    let view_index = usize_at(ext, "bufferView").ok_or("the extension has no bufferView")?;
    let bytes = view_bytes(json, buffers, view_index)?;
    let accessor = |i: usize| json.pointer(&format!("/accessors/{i}")).ok_or(format!("accessors[{i}] does not exist"));
    let attributes = prim.get("attributes").and_then(Value::as_object).ok_or("no attributes")?;
    let ids = ext.get("attributes").and_then(Value::as_object).ok_or("the extension has no attributes")?;

    // The decoder may make no more points and faces than the accessors declare.
    let mut max_points = 0u64;
    for (semantic, a) in attributes {
        if ids.contains_key(semantic) {
            let a =
                a.as_u64().and_then(|i| usize::try_from(i).ok()).ok_or(format!("{semantic}: bad accessor index"))?;
            max_points = max_points.max(accessor(a)?.get("count").and_then(Value::as_u64).unwrap_or(0));
        }
    }
    let indices = usize_at(prim, "indices");
    let mut limits = DecodeLimits::default().with_max_points(max_points);
    if let Some(i) = indices {
        limits = limits.with_max_faces(accessor(i)?.get("count").and_then(Value::as_u64).unwrap_or(0) / 3);
    }
    let mut buffer = DecoderBuffer::new(bytes).with_limits(limits);
    let mut mesh = draco_core::Mesh::new();
    // draco-core refuses bad data with errors; should some input still make it panic, that
    // leaves this primitive out rather than the whole file.
    let decoded =
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| MeshDecoder::new().decode(&mut buffer, &mut mesh)));
    match decoded {
        Ok(Ok(())) => {}
        Ok(Err(e)) => return Err(format!("the Draco data could not be decoded ({e})")),
        Err(_) => return Err("the Draco decoder failed on this data".into()),
    }
    let points = mesh.num_points();
    if mesh.num_faces() == 0 {
        return Err("the Draco data holds no triangles".into());
    }

    let mut decoded = Vec::new();
    for (semantic, a) in attributes {
        let Some(id) = ids.get(semantic) else { continue };
        let a = a.as_u64().and_then(|i| usize::try_from(i).ok()).ok_or(format!("{semantic}: bad accessor index"))?;
        decoded.push(attribute_values(&mesh, semantic, id, a, accessor(a)?)?);
    }
    normalize_weights(&mut decoded);
    let mut out = Decoded { filled: Vec::new(), new_indices: None };
    for v in decoded {
        let acc = accessor(v.accessor)?;
        let (size, data) =
            encode(&v.values, acc, v.comps).map_err(|e| format!("{}: accessors[{}]: {e}", v.semantic, v.accessor))?;
        let bounds = (acc.get("min").is_some() || acc.get("max").is_some()).then(|| bounds(&data, acc, v.comps));
        out.filled.push(Filled { accessor: v.accessor, size, data, is_attribute: true, bounds });
    }
    let flat: Vec<u32> = mesh.faces().iter().flatten().map(|v| v.0).collect();
    if let Some(bad) = flat.iter().find(|&&v| v as usize >= points) {
        return Err(format!("index {bad} is beyond the {points} decoded vertices"));
    }
    match indices {
        Some(i) => {
            let acc = accessor(i)?;
            let count = usize_at(acc, "count").unwrap_or(0);
            if count != flat.len() {
                return Err(format!("accessors[{i}] declares {count} indices, the Draco data holds {}", flat.len()));
            }
            let (size, data) = encode_indices(&flat, acc).map_err(|e| format!("indices: accessors[{i}]: {e}"))?;
            let bounds = (acc.get("min").is_some() || acc.get("max").is_some()).then(|| bounds(&data, acc, 1));
            out.filled.push(Filled { accessor: i, size, data, is_attribute: false, bounds });
        }
        None => {
            out.new_indices = Some(flat.iter().flat_map(|v| v.to_le_bytes()).collect());
        }
    }
    Ok(out)
}

/// The values of the Draco attribute `id` for `accessors[a]` (`semantic`), checked against the
/// accessor's count and type.
fn attribute_values<'a>(
    mesh: &draco_core::Mesh,
    semantic: &'a str,
    id: &Value,
    a: usize,
    acc: &Value,
) -> Result<Values<'a>, String> {
    let id = id.as_u64().and_then(|x| u32::try_from(x).ok()).ok_or(format!("{semantic}: bad Draco attribute id"))?;
    let points = mesh.num_points();
    let count = usize_at(acc, "count").unwrap_or(0);
    if count != points {
        return Err(format!("{semantic}: accessors[{a}] declares {count} vertices, the Draco data holds {points}"));
    }
    let comps = acc.get("type").and_then(Value::as_str).and_then(components).ok_or(format!("{semantic}: bad type"))?;
    let att = mesh.attribute_by_unique_id(id).ok_or(format!("{semantic}: Draco attribute {id} is missing"))?;
    if usize::from(att.num_components()) < comps {
        return Err(format!(
            "{semantic}: Draco attribute {id} has {} components, accessors[{a}] needs {comps}",
            att.num_components()
        ));
    }
    let values = att.read_f32s(points, comps);
    if values.iter().any(|v| !v.is_finite()) {
        return Err(format!("{semantic}: Draco attribute {id} holds NaN or infinity"));
    }
    Ok(Values { semantic, accessor: a, comps, values })
}

/// Scales each vertex's skin weights (all `WEIGHTS_n` sets together) to sum to one again:
/// Draco quantizes them, and glTF wants the sums exact.
fn normalize_weights(decoded: &mut [Values]) {
    let sets: Vec<usize> = (0..decoded.len()).filter(|&k| decoded[k].semantic.starts_with("WEIGHTS_")).collect();
    let Some(points) = sets.first().map(|&k| decoded[k].values.len() / decoded[k].comps.max(1)) else { return };
    if sets.iter().any(|&k| decoded[k].values.len() != points * decoded[k].comps) {
        return;
    }
    let comps: Vec<usize> = sets.iter().map(|&k| decoded[k].comps).collect();
    for v in 0..points {
        let span = |c: usize| v * c..(v + 1) * c;
        let sum: f64 = sets
            .iter()
            .zip(&comps)
            .flat_map(|(&k, &c)| decoded[k].values[span(c)].iter())
            .map(|&w| f64::from(w.max(0.0)))
            .sum();
        if sum <= 0.0 {
            continue;
        }
        for (&k, &c) in sets.iter().zip(&comps) {
            for w in &mut decoded[k].values[span(c)] {
                *w = (f64::from(w.max(0.0)) / sum) as f32;
            }
        }
    }
}

/// Per-component `min` and `max` of elements stored as `acc`'s component type.
fn bounds(data: &[u8], acc: &Value, comps: usize) -> (Value, Value) {
    let ty = acc.get("componentType").and_then(Value::as_u64).unwrap_or(0);
    let width = match ty {
        5120 | 5121 => 1,
        5122 | 5123 => 2,
        _ => 4,
    };
    let read = |b: &[u8]| -> f64 {
        match ty {
            5120 => f64::from(b[0] as i8),
            5121 => f64::from(b[0]),
            5122 => f64::from(i16::from_le_bytes([b[0], b[1]])),
            5123 => f64::from(u16::from_le_bytes([b[0], b[1]])),
            5125 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            _ => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        }
    };
    let mut lo = vec![f64::INFINITY; comps];
    let mut hi = vec![f64::NEG_INFINITY; comps];
    for (k, c) in data.chunks_exact(width).enumerate() {
        let x = read(c);
        lo[k % comps] = lo[k % comps].min(x);
        hi[k % comps] = hi[k % comps].max(x);
    }
    (json!(lo), json!(hi))
}

/// Writes a decoded primitive into the document: each accessor gets a buffer view in buffer
/// `buffer` (whose bytes are `out`), the primitive loses its Draco extension.
pub(super) fn apply(json: &mut Value, m: usize, p: usize, decoded: Decoded, buffer: usize, out: &mut Vec<u8>) {
    let mut views = Vec::new();
    for f in decoded.filled {
        views.push((Some((f.accessor, f.bounds)), push_view(out, buffer, f.size, &f.data, f.is_attribute)));
    }
    if let Some(data) = decoded.new_indices {
        views.push((None, push_view(out, buffer, 4, &data, false)));
    }
    let Some(obj) = json.as_object_mut() else { return };
    let first_view = obj.get("bufferViews").and_then(Value::as_array).map_or(0, Vec::len);
    let list = obj.entry("bufferViews").or_insert_with(|| Value::Array(Vec::new()));
    if let Some(list) = list.as_array_mut() {
        list.extend(views.iter().map(|(_, v)| v.clone()));
    }
    let mut new_indices = None;
    for (k, (a, _)) in views.iter().enumerate() {
        let view = first_view + k;
        match a {
            Some((a, bounds)) => {
                if let Some(acc) = obj.get_mut("accessors").and_then(|l| l.get_mut(*a)).and_then(Value::as_object_mut) {
                    acc.insert("bufferView".into(), view.into());
                    acc.remove("byteOffset");
                    if let Some((lo, hi)) = bounds {
                        acc.insert("min".into(), lo.clone());
                        acc.insert("max".into(), hi.clone());
                    }
                }
            }
            None => {
                let count = views[k].1.get("byteLength").and_then(Value::as_u64).unwrap_or(0) / 4;
                let list = obj.entry("accessors").or_insert_with(|| Value::Array(Vec::new()));
                if let Some(list) = list.as_array_mut() {
                    list.push(json!({"bufferView": view, "componentType": 5125, "count": count, "type": "SCALAR"}));
                    new_indices = Some(list.len() - 1);
                }
            }
        }
    }
    if let Some(prim) = json.pointer_mut(&format!("/meshes/{m}/primitives/{p}")) {
        remove_extension(prim, DRACO);
        if let (Some(i), Some(o)) = (new_indices, prim.as_object_mut()) {
            o.insert("indices".into(), i.into());
        }
    }
}

/// Appends `data` (elements of `size` bytes) to `out` as a new view's bytes and returns the view.
/// Vertex attributes whose elements are not a multiple of four bytes are padded to a stride that
/// is, as glTF requires.
fn push_view(out: &mut Vec<u8>, buffer: usize, size: usize, data: &[u8], is_attribute: bool) -> Value {
    while !out.len().is_multiple_of(4) {
        out.push(0);
    }
    let offset = out.len();
    let stride = if is_attribute { size.next_multiple_of(4) } else { size };
    if stride == size || size == 0 {
        out.extend_from_slice(data);
    } else {
        for element in data.chunks(size) {
            out.extend_from_slice(element);
            out.resize(out.len() + stride - size, 0);
        }
    }
    let mut view = json!({"buffer": buffer, "byteOffset": offset, "byteLength": out.len() - offset});
    if is_attribute {
        view["target"] = 34962.into();
        if stride != size {
            view["byteStride"] = stride.into();
        }
    } else {
        view["target"] = 34963.into();
    }
    view
}

/// The bytes of `bufferViews[i]`.
fn view_bytes<'a>(json: &Value, buffers: &'a [Vec<u8>], i: usize) -> Result<&'a [u8], String> {
    let view = json.pointer(&format!("/bufferViews/{i}")).ok_or(format!("bufferViews[{i}] does not exist"))?;
    let buffer = usize_at(view, "buffer").and_then(|b| buffers.get(b));
    let start = usize_at(view, "byteOffset").unwrap_or(0);
    let len = usize_at(view, "byteLength").unwrap_or(0);
    buffer
        .and_then(|b| b.get(start..start.checked_add(len)?))
        .ok_or(format!("bufferViews[{i}] lies outside its buffer"))
}

/// `values` (`comps` per element) in the accessor's component type, normalized where it says
/// so; returns the element size and the bytes.
fn encode(values: &[f32], acc: &Value, comps: usize) -> Result<(usize, Vec<u8>), String> {
    let normalized = acc.get("normalized").and_then(Value::as_bool).unwrap_or(false);
    let ty = acc.get("componentType").and_then(Value::as_u64).unwrap_or(0);
    let scale = |max: f32| if normalized { max } else { 1.0 };
    let int = |v: f32, s: f32, lo: f32, hi: f32| (v * s).round().clamp(lo, hi);
    let mut out = Vec::new();
    let width = match ty {
        5126 => {
            out.extend(values.iter().flat_map(|v| v.to_le_bytes()));
            4
        }
        5120 => {
            out.extend(values.iter().map(|&v| (int(v, scale(127.0), -128.0, 127.0) as i8).to_le_bytes()[0]));
            1
        }
        5121 => {
            out.extend(values.iter().map(|&v| int(v, scale(255.0), 0.0, 255.0) as u8));
            1
        }
        5122 => {
            out.extend(values.iter().flat_map(|&v| (int(v, scale(32767.0), -32768.0, 32767.0) as i16).to_le_bytes()));
            2
        }
        5123 => {
            out.extend(values.iter().flat_map(|&v| (int(v, scale(65535.0), 0.0, 65535.0) as u16).to_le_bytes()));
            2
        }
        other => return Err(format!("component type {other} cannot hold the decoded values")),
    };
    Ok((width * comps, out))
}

/// Triangle indices in the accessor's component type (one that holds the largest index).
fn encode_indices(indices: &[u32], acc: &Value) -> Result<(usize, Vec<u8>), String> {
    let ty = acc.get("componentType").and_then(Value::as_u64).unwrap_or(0);
    let max = indices.iter().copied().max().unwrap_or(0);
    Ok(match ty {
        5121 if max <= 0xFF => (1, indices.iter().map(|&i| i as u8).collect()),
        5123 if max <= 0xFFFF => (2, indices.iter().flat_map(|&i| (i as u16).to_le_bytes()).collect()),
        5125 => (4, indices.iter().flat_map(|&i| i.to_le_bytes()).collect()),
        other => return Err(format!("component type {other} cannot hold index {max}")),
    })
}
