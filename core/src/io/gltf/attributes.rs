//! glTF import, vertex attributes of any component type, widened to `f32`.
//!
//! Core glTF stores positions and normals as floats, texture coordinates and weights also as
//! normalized `u8`/`u16`; `KHR_mesh_quantization` allows every attribute to be a signed or
//! unsigned 8- or 16-bit integer, normalized or not (gltfpack writes 14-bit positions as plain
//! `u16` and 8-bit normals as normalized `i8`, and folds the dequantization into the node or the
//! inverse bind matrices). The gltf crate's readers assume the core types (and panic on some
//! others), so attributes are read here by their component type.

use gltf::accessor::{DataType, Dimensions, Item, Iter};

/// The values of an attribute accessor with `N` components (2, 3 or 4), as floats: normalized
/// integers mapped to [0, 1] or [-1, 1] as glTF defines, plain integers as they are.
pub(super) fn read_f32<const N: usize>(accessor: &gltf::Accessor, buffers: &[Vec<u8>]) -> Result<Vec<[f32; N]>, String>
where
    [i8; N]: Item,
    [u8; N]: Item,
    [i16; N]: Item,
    [u16; N]: Item,
    [u32; N]: Item,
    [f32; N]: Item,
{
    let want = match N {
        2 => Dimensions::Vec2,
        3 => Dimensions::Vec3,
        _ => Dimensions::Vec4,
    };
    if accessor.dimensions() != want {
        return Err(format!("accessors[{}] is {:?}, not VEC{N}", accessor.index(), accessor.dimensions()));
    }
    let norm = accessor.normalized();
    let get = |b: gltf::Buffer| buffers.get(b.index()).map(Vec::as_slice);
    let a = accessor.clone();
    let values = match accessor.data_type() {
        DataType::F32 => Iter::<[f32; N]>::new(a, get).map(Iterator::collect),
        DataType::I8 => widen(Iter::<[i8; N]>::new(a, get), |c| signed(f32::from(c), 127.0, norm)),
        DataType::U8 => widen(Iter::<[u8; N]>::new(a, get), |c| unsigned(f32::from(c), 255.0, norm)),
        DataType::I16 => widen(Iter::<[i16; N]>::new(a, get), |c| signed(f32::from(c), 32767.0, norm)),
        DataType::U16 => widen(Iter::<[u16; N]>::new(a, get), |c| unsigned(f32::from(c), 65535.0, norm)),
        DataType::U32 => widen(Iter::<[u32; N]>::new(a, get), |c| c as f32),
    };
    values.ok_or_else(|| format!("accessors[{}]: the data could not be read", accessor.index()))
}

fn widen<T: Copy, const N: usize>(it: Option<Iter<'_, [T; N]>>, f: impl Fn(T) -> f32) -> Option<Vec<[f32; N]>>
where
    [T; N]: Item,
{
    Some(it?.map(|v| v.map(&f)).collect())
}

/// A signed component: normalized to [-1, 1] (`max(c / max, -1)`), or as it is.
fn signed(c: f32, max: f32, normalized: bool) -> f32 {
    if normalized { (c / max).max(-1.0) } else { c }
}

/// An unsigned component: normalized to [0, 1], or as it is.
fn unsigned(c: f32, max: f32, normalized: bool) -> f32 {
    if normalized { c / max } else { c }
}

/// UVs with a texture's `KHR_texture_transform` applied (`offset`, `rotation`, `scale`, in the
/// order the extension defines: scale, then rotate, then offset), as gltfpack's quantized UVs
/// need it.
pub(super) fn transform_uvs(uvs: &mut [[f32; 2]], info: &gltf::texture::Info) {
    let Some(t) = info.extensions().and_then(|e| e.get("KHR_texture_transform")) else { return };
    let pair = |key: &str, default: [f32; 2]| {
        t.get(key)
            .and_then(serde_json::Value::as_array)
            .and_then(|a| Some([a.first()?.as_f64()? as f32, a.get(1)?.as_f64()? as f32]))
            .unwrap_or(default)
    };
    let (offset, scale) = (pair("offset", [0.0, 0.0]), pair("scale", [1.0, 1.0]));
    let rotation = t.get("rotation").and_then(serde_json::Value::as_f64).unwrap_or(0.0) as f32;
    let (s, c) = rotation.sin_cos();
    if !(offset.iter().chain(&scale).all(|x| x.is_finite()) && rotation.is_finite()) {
        return;
    }
    for uv in uvs {
        let (u, v) = (uv[0] * scale[0], uv[1] * scale[1]);
        *uv = [c * u + s * v + offset[0], -s * u + c * v + offset[1]];
    }
}
