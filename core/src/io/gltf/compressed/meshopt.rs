//! `EXT_meshopt_compression`: buffer views compressed with meshoptimizer's vertex and index
//! codecs (what `gltfpack -c` writes), decoded with the `meshopt` crate (the reference C++
//! decoder, which is safe on untrusted input) and its filters (octahedral normals, quaternions,
//! exponent-mantissa floats).
//!
//! A compressed view says where its compressed bytes are (`extensions.EXT_meshopt_compression`)
//! and, as an ordinary view, where the decoded bytes go: usually a "fallback" buffer that has no
//! data in the file (the importer gives it zeros, `document.rs`). Decoding fills those bytes, so
//! every accessor on the view reads as uncompressed data.
//!
//! The C++ decoder asserts its preconditions (vertex size a multiple of 4 up to 256, a whole
//! number of triangles, the filters' strides); they are checked here first, so bad input is an
//! error and never reaches an assertion.

use serde_json::Value;

use super::{MESHOPT, remove_extension, usize_at};

/// Decoded bytes may be at most this many times the compressed bytes (plus a little): more than
/// any codec mode can reach, and a bound on what a corrupt count may make us allocate.
const MAX_RATIO: usize = 1024;

/// Decodes every compressed view of `json` into its buffer and removes the extension from the
/// views and the fallback buffers. `None` when no view was compressed; else the views that
/// could not be decoded, with why (their bytes are left as zeros).
pub(super) fn decode_views(json: &mut Value, buffers: &mut [Vec<u8>]) -> Option<Vec<(usize, String)>> {
    let ext_ptr = format!("/extensions/{MESHOPT}");
    let views = json.get_mut("bufferViews").and_then(Value::as_array_mut)?;
    let mut any = false;
    let mut failed = Vec::new();
    for (i, view) in views.iter_mut().enumerate() {
        let Some(ext) = view.pointer(&ext_ptr) else { continue };
        any = true;
        match decode_view(view, ext, buffers) {
            Ok((buffer, offset, bytes)) => {
                match buffers.get_mut(buffer).and_then(|b| b.get_mut(offset..offset + bytes.len())) {
                    Some(dst) => dst.copy_from_slice(&bytes),
                    None => failed.push((i, "the decoded bytes do not fit in the view's buffer".to_string())),
                }
            }
            Err(why) => failed.push((i, why)),
        }
        remove_extension(view, MESHOPT);
    }
    if !any {
        return None;
    }
    for b in json.get_mut("buffers").and_then(Value::as_array_mut).into_iter().flatten() {
        remove_extension(b, MESHOPT);
    }
    Some(failed)
}

/// Whether a buffer is a fallback buffer: it need not hold data, decoded views fill it.
pub(in crate::io::gltf) fn is_fallback(buffer: &gltf::Buffer) -> bool {
    buffer
        .extensions()
        .and_then(|e| e.get(MESHOPT))
        .and_then(|m| m.get("fallback"))
        .and_then(Value::as_bool)
        .unwrap_or(false)
}

/// The decoded bytes of one view: `(buffer, byte offset, bytes)` of where they go.
fn decode_view(view: &Value, ext: &Value, buffers: &[Vec<u8>]) -> Result<(usize, usize, Vec<u8>), String> {
    let field = |key: &str| usize_at(ext, key).ok_or(format!("the extension has no valid {key}"));
    let (src_buffer, stride, count) = (field("buffer")?, field("byteStride")?, field("count")?);
    let src_offset = usize_at(ext, "byteOffset").unwrap_or(0);
    let src_len = field("byteLength")?;
    let src = buffers
        .get(src_buffer)
        .and_then(|b| b.get(src_offset..src_offset.checked_add(src_len)?))
        .ok_or(format!("the compressed bytes lie outside buffers[{src_buffer}]"))?;
    let size = count.checked_mul(stride).ok_or("count times byteStride overflows")?;
    let view_len = usize_at(view, "byteLength").unwrap_or(0);
    if size > view_len {
        return Err(format!("{count} elements of {stride} bytes do not fit in the view's {view_len} bytes"));
    }
    if size > src_len.saturating_mul(MAX_RATIO).saturating_add(1 << 16) {
        return Err(format!("{size} decoded bytes from {src_len} compressed bytes is more than the codec can give"));
    }
    let mode = ext.get("mode").and_then(Value::as_str).unwrap_or("");
    let filter = ext.get("filter").and_then(Value::as_str).unwrap_or("NONE");
    let mut bytes = match mode {
        "ATTRIBUTES" => vertices(src, count, stride)?,
        "TRIANGLES" if !count.is_multiple_of(3) => return Err(format!("{count} indices are not whole triangles")),
        "TRIANGLES" | "INDICES" => indices(src, count, stride, mode == "TRIANGLES")?,
        other => return Err(format!("unknown mode {other:?}")),
    };
    if filter != "NONE" && mode != "ATTRIBUTES" {
        return Err(format!("filter {filter} on {mode} data"));
    }
    apply_filter(&mut bytes, filter, stride)?;
    let buffer = usize_at(view, "buffer").ok_or("the view has no buffer")?;
    Ok((buffer, usize_at(view, "byteOffset").unwrap_or(0), bytes))
}

/// One vertex of `N` bytes, for the decoder's element size.
#[derive(Clone, Copy)]
struct Vertex<const N: usize>([u8; N]);

impl<const N: usize> Default for Vertex<N> {
    fn default() -> Self {
        Self([0; N])
    }
}

fn decode_vertices<const N: usize>(src: &[u8], count: usize) -> Result<Vec<u8>, String> {
    let v: Vec<Vertex<N>> =
        meshopt::decode_vertex_buffer(src, count).map_err(|e| format!("the vertex data could not be decoded ({e})"))?;
    Ok(v.iter().flat_map(|x| x.0).collect())
}

/// `count` vertices of `stride` bytes (a multiple of 4, at most 256: the codec's own limits).
fn vertices(src: &[u8], count: usize, stride: usize) -> Result<Vec<u8>, String> {
    macro_rules! by_stride {
        ($($n:literal)*) => {
            match stride {
                $($n => decode_vertices::<$n>(src, count),)*
                _ => Err(format!("byteStride {stride} is not a multiple of 4 from 4 to 256")),
            }
        };
    }
    by_stride!(4 8 12 16 20 24 28 32 36 40 44 48 52 56 60 64 68 72 76 80 84 88 92 96 100 104 108 112 116
        120 124 128 132 136 140 144 148 152 156 160 164 168 172 176 180 184 188 192 196 200 204 208 212
        216 220 224 228 232 236 240 244 248 252 256)
}

/// `count` indices of `stride` bytes (2 or 4), a triangle list or any index sequence.
fn indices(src: &[u8], count: usize, stride: usize, triangles: bool) -> Result<Vec<u8>, String> {
    let fail = |e: meshopt::Error| format!("the index data could not be decoded ({e})");
    Ok(match (stride, triangles) {
        (2, true) => meshopt::decode_index_buffer::<u16>(src, count)
            .map_err(fail)?
            .iter()
            .flat_map(|i| i.to_le_bytes())
            .collect(),
        (4, true) => meshopt::decode_index_buffer::<u32>(src, count)
            .map_err(fail)?
            .iter()
            .flat_map(|i| i.to_le_bytes())
            .collect(),
        (2, false) => meshopt::decode_index_sequence::<u16>(src, count)
            .map_err(fail)?
            .iter()
            .flat_map(|i| i.to_le_bytes())
            .collect(),
        (4, false) => meshopt::decode_index_sequence::<u32>(src, count)
            .map_err(fail)?
            .iter()
            .flat_map(|i| i.to_le_bytes())
            .collect(),
        _ => return Err(format!("byteStride {stride} is not 2 or 4 for indices")),
    })
}

/// Undoes a vertex filter in place.
fn apply_filter(bytes: &mut [u8], filter: &str, stride: usize) -> Result<(), String> {
    match (filter, stride) {
        ("NONE", _) => {}
        ("OCTAHEDRAL", 4) => {
            let mut v: Vec<[i8; 4]> = bytes.chunks_exact(4).map(|c| [0, 1, 2, 3].map(|k| c[k] as i8)).collect();
            meshopt::decode_filter_oct(&mut v);
            for (dst, src) in bytes.chunks_exact_mut(4).zip(&v) {
                dst.copy_from_slice(&src.map(|x| x as u8));
            }
        }
        ("OCTAHEDRAL", 8) | ("QUATERNION", 8) => {
            let mut v: Vec<[i16; 4]> = bytes
                .chunks_exact(8)
                .map(|c| [0, 1, 2, 3].map(|k| i16::from_le_bytes([c[2 * k], c[2 * k + 1]])))
                .collect();
            if filter == "OCTAHEDRAL" {
                meshopt::decode_filter_oct(&mut v);
            } else {
                meshopt::decode_filter_quat(&mut v);
            }
            for (dst, src) in bytes.chunks_exact_mut(8).zip(&v) {
                for (k, x) in src.iter().enumerate() {
                    dst[2 * k..2 * k + 2].copy_from_slice(&x.to_le_bytes());
                }
            }
        }
        ("EXPONENTIAL", s) if s.is_multiple_of(4) => {
            let mut v: Vec<[u32; 1]> =
                bytes.chunks_exact(4).map(|c| [u32::from_le_bytes([c[0], c[1], c[2], c[3]])]).collect();
            meshopt::decode_filter_exp(&mut v);
            for (dst, src) in bytes.chunks_exact_mut(4).zip(&v) {
                dst.copy_from_slice(&src[0].to_le_bytes());
            }
        }
        (other, s) => return Err(format!("filter {other} with byteStride {s} is not supported")),
    }
    Ok(())
}
