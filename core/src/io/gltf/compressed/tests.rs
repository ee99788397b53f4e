//! Hand-made compressed and quantized documents: a quad (two triangles) under one joint, its
//! data stored quantized (`KHR_mesh_quantization`), meshopt-compressed (`EXT_meshopt_compression`,
//! encoded here with the same crate) and Draco-compressed (encoded with `draco-core`'s encoder),
//! each read back to the same positions; corrupt data leaves the primitive out with a warning.

use serde_json::{Value, json};

use crate::io::{Imported, import};

/// The quad's corners and triangles.
const QUAD: [[f32; 3]; 4] = [[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.5, 0.25, 0.0], [0.0, 0.25, -0.5]];
const TRIANGLES: [u16; 6] = [0, 1, 2, 0, 2, 3];

/// A GLB from a JSON document and its binary chunk.
fn glb(json: &Value, bin: Vec<u8>) -> Vec<u8> {
    crate::io::gltf::glb(serde_json::to_vec(json).unwrap(), bin).unwrap()
}

/// A document with one joint ("root") and the quad's mesh node under it; `primitive`,
/// `accessors`, `views` and `buffers` are the mesh's own.
fn document(primitive: Value, accessors: Value, views: Value, buffers: Value, required: &[&str]) -> Value {
    json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": required,
        "extensionsRequired": required,
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "root", "children": [1]}, {"name": "quad", "mesh": 0}],
        "meshes": [{"primitives": [primitive]}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": buffers,
    })
}

fn open(bytes: &[u8]) -> Imported {
    import(bytes, None, "test", &|_| None).unwrap()
}

fn le16(v: &[u16]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn assert_quad(im: &Imported, tolerance: f32) {
    assert_eq!(im.meshes.len(), 1, "{:?}", im.warnings);
    let prim = &im.meshes[0].primitives[0];
    assert_eq!(prim.indices, TRIANGLES.map(u32::from).to_vec());
    for (got, want) in prim.positions.iter().zip(QUAD) {
        for k in 0..3 {
            assert!((got[k] - want[k]).abs() <= tolerance, "{got:?} vs {want:?}");
        }
    }
}

/// Positions as normalized i16 (padded to 8 bytes a vertex, as glTF aligns them), normals as
/// normalized i8, UVs as plain u8: types only `KHR_mesh_quantization` allows.
fn quantized() -> (Vec<u8>, Vec<u8>, Vec<u8>) {
    let q = |x: f32| (x * 32767.0).round() as i16;
    let positions: Vec<u8> =
        QUAD.iter().flat_map(|p| [q(p[0]), q(p[1]), q(p[2]), 0]).flat_map(i16::to_le_bytes).collect();
    let normals: Vec<u8> = QUAD.iter().flat_map(|_| [0i8, 127, 0, 0]).map(|x| x as u8).collect();
    let uvs: Vec<u8> = QUAD.iter().flat_map(|p| [(p[0] * 4.0) as u8, (p[1] * 4.0) as u8, 0, 0]).collect();
    (positions, normals, uvs)
}

fn quantized_accessors() -> Value {
    json!([
        {"bufferView": 0, "componentType": 5122, "normalized": true, "count": 4, "type": "VEC3",
         "min": [0.0, 0.0, -0.5], "max": [0.5, 0.25, 0.0]},
        {"bufferView": 1, "componentType": 5120, "normalized": true, "count": 4, "type": "VEC3"},
        {"bufferView": 2, "componentType": 5121, "count": 4, "type": "VEC2"},
        {"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"},
    ])
}

const PRIMITIVE: &str = r#"{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3}"#;

#[test]
fn quantized_attributes_are_widened() {
    let (positions, normals, uvs) = quantized();
    let mut bin = positions.clone();
    bin.extend(&normals);
    bin.extend(&uvs);
    bin.extend(le16(&TRIANGLES));
    let views = json!([
        {"buffer": 0, "byteOffset": 0, "byteLength": 32, "byteStride": 8},
        {"buffer": 0, "byteOffset": 32, "byteLength": 16, "byteStride": 4},
        {"buffer": 0, "byteOffset": 48, "byteLength": 16, "byteStride": 4},
        {"buffer": 0, "byteOffset": 64, "byteLength": 12},
    ]);
    let prim: Value = serde_json::from_str(PRIMITIVE).unwrap();
    let doc = document(prim, quantized_accessors(), views, json!([{"byteLength": 76}]), &["KHR_mesh_quantization"]);
    let im = open(&glb(&doc, bin));
    assert_quad(&im, 1.0 / 32767.0);
    let prim = &im.meshes[0].primitives[0];
    assert_eq!(prim.normals.as_ref().unwrap()[0], [0.0, 1.0, 0.0]);
    assert_eq!(prim.uvs.as_ref().unwrap()[2], [2.0, 1.0], "plain integers are kept as they are");
}

/// The quantized quad with every view meshopt-compressed into buffer 0, decoded into the
/// fallback buffer 1. Normals go through the octahedral filter.
fn meshopt_quad(corrupt: bool) -> Vec<u8> {
    let (positions, _, uvs) = quantized();
    let as_words = |b: &[u8], n: usize| -> Vec<[u8; 8]> {
        b.chunks(n).map(|c| std::array::from_fn(|k| c.get(k).copied().unwrap_or(0))).collect()
    };
    let normals: Vec<[i8; 4]> = meshopt::encode_filter_oct(&[[0.0, 1.0, 0.0, 0.0]; 4], 8);
    let encoded = [
        meshopt::encode_vertex_buffer(&as_words(&positions, 8)).unwrap(),
        meshopt::encode_vertex_buffer(&normals).unwrap(),
        meshopt::encode_vertex_buffer(&uvs.chunks(4).map(|c| [c[0], c[1], c[2], c[3]]).collect::<Vec<_>>()).unwrap(),
        meshopt::encode_index_buffer(&TRIANGLES.map(u32::from), 4).unwrap(),
    ];
    let mut bin = Vec::new();
    let mut views = Vec::new();
    let layout = [(0, 32, 8, "ATTRIBUTES", 4, "NONE"), (32, 16, 4, "ATTRIBUTES", 4, "OCTAHEDRAL")];
    let layout = layout.into_iter().chain([(48, 16, 4, "ATTRIBUTES", 4, "NONE"), (64, 12, 2, "TRIANGLES", 6, "NONE")]);
    for ((offset, len, stride, mode, count, filter), data) in layout.zip(&encoded) {
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let mut ext = json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": data.len(),
                             "byteStride": stride, "mode": mode, "count": count});
        if filter != "NONE" {
            ext["filter"] = filter.into();
        }
        let mut view = json!({"buffer": 1, "byteOffset": offset, "byteLength": len,
                              "extensions": {"EXT_meshopt_compression": ext}});
        if mode == "ATTRIBUTES" {
            view["byteStride"] = stride.into();
        }
        views.push(view);
        let mut data = data.clone();
        if corrupt && mode == "TRIANGLES" {
            data.truncate(3);
        }
        bin.extend(data);
    }
    let buffers = json!([{"byteLength": bin.len()},
                         {"byteLength": 76, "extensions": {"EXT_meshopt_compression": {"fallback": true}}}]);
    let prim: Value = serde_json::from_str(PRIMITIVE).unwrap();
    let required = ["KHR_mesh_quantization", "EXT_meshopt_compression"];
    glb(&document(prim, quantized_accessors(), Value::Array(views), buffers, &required), bin)
}

#[test]
fn meshopt_views_decode_into_the_fallback_buffer() {
    let im = open(&meshopt_quad(false));
    assert!(im.warnings.is_empty(), "{:?}", im.warnings);
    assert_quad(&im, 1.0 / 32767.0);
    let n = im.meshes[0].primitives[0].normals.as_ref().unwrap()[0];
    assert!((n[1] - 1.0).abs() < 0.01 && n[0].abs() < 0.01, "octahedral filter undone: {n:?}");
    // The kept document is plain glTF: no compression extension is left to need.
    let doc = im.gltf.as_ref().unwrap();
    let text = doc.json.to_string();
    assert!(!text.contains("EXT_meshopt_compression"), "{text}");
    assert!(text.contains("KHR_mesh_quantization"));
}

#[test]
fn corrupt_meshopt_data_leaves_the_primitive_out() {
    let im = open(&meshopt_quad(true));
    assert_eq!(triangles(&im), 0);
    let w = im.warnings.join("\n");
    assert!(w.contains("meshes[0].primitives[0]: bufferViews[3]: EXT_meshopt_compression"), "{w}");
    assert_eq!(im.skeleton.len(), 1, "the skeleton still opens, the mesh node is no joint");
    // An exported GLB drops the mesh left empty (glTF wants at least one primitive) and the
    // node's reference to it.
    let out = crate::io::gltf::export_glb(&im, &[]).unwrap();
    let (json, _) = split(&out);
    assert_eq!(json["meshes"].as_array().map_or(0, Vec::len), 0);
    assert!(json["nodes"][1].get("mesh").is_none());
}

fn triangles(im: &Imported) -> usize {
    im.meshes.iter().map(crate::io::gltf::Mesh::triangle_count).sum()
}

#[test]
fn a_fallback_buffer_larger_than_any_decoding_is_refused() {
    let bytes = meshopt_quad(false);
    let (mut doc, bin) = split(&bytes);
    doc["buffers"][1]["byteLength"] = json!(1u64 << 40);
    let err = import(&glb(&doc, bin), None, "test", &|_| None).unwrap_err().to_string();
    assert!(err.contains("buffers[1]"), "{err}");
}

fn split(bytes: &[u8]) -> (Value, Vec<u8>) {
    let g = gltf::Glb::from_slice(bytes).unwrap();
    (serde_json::from_slice(&g.json).unwrap(), g.bin.unwrap().into_owned())
}

/// The quad as a Draco bitstream (positions float, Draco attribute 0).
fn draco_bitstream() -> Vec<u8> {
    use draco_core::{DataType, EncoderBuffer, EncoderOptions, FaceIndex, GeometryAttributeType, PointIndex};
    let mut mesh = draco_core::Mesh::new();
    let mut position = draco_core::PointAttribute::new();
    position.init(GeometryAttributeType::Position, 3, DataType::Float32, false, 4);
    for (i, p) in QUAD.iter().enumerate() {
        position.buffer_mut().write(i * 12, &p.iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<u8>>());
    }
    mesh.add_attribute(position);
    mesh.set_num_faces(2);
    for (f, t) in TRIANGLES.chunks(3).enumerate() {
        mesh.set_face(FaceIndex(f as u32), [0, 1, 2].map(|k| PointIndex(u32::from(t[k]))));
    }
    let mut encoder = draco_core::MeshEncoder::new();
    encoder.set_mesh(mesh);
    let mut out = EncoderBuffer::new();
    encoder.encode(&EncoderOptions::new(), &mut out).unwrap();
    out.data().to_vec()
}

fn draco_quad(bitstream: Vec<u8>) -> Vec<u8> {
    let prim = json!({"attributes": {"POSITION": 0}, "indices": 1,
        "extensions": {"KHR_draco_mesh_compression": {"bufferView": 0, "attributes": {"POSITION": 0}}}});
    let accessors = json!([
        {"componentType": 5126, "count": 4, "type": "VEC3", "min": [0.0, 0.0, -0.5], "max": [0.5, 0.25, 0.0]},
        {"componentType": 5123, "count": 6, "type": "SCALAR"},
    ]);
    let views = json!([{"buffer": 0, "byteOffset": 0, "byteLength": bitstream.len()}]);
    let buffers = json!([{"byteLength": bitstream.len()}]);
    glb(&document(prim, accessors, views, buffers, &["KHR_draco_mesh_compression"]), bitstream)
}

#[test]
fn draco_primitives_decode_to_plain_accessors() {
    let im = open(&draco_quad(draco_bitstream()));
    assert!(im.warnings.is_empty(), "{:?}", im.warnings);
    let prim = &im.meshes[0].primitives[0];
    assert_eq!(prim.indices.len(), 6);
    // Draco may renumber the points: each decoded triangle is one of the quad's (positions are
    // quantized by the encoder).
    let corners = |p: &[[f32; 3]], t: &[u32]| -> Vec<[f32; 3]> { t.iter().map(|&i| p[i as usize]).collect() };
    for t in prim.indices.chunks(3) {
        let got = corners(&prim.positions, t);
        let found = TRIANGLES.chunks(3).any(|want| {
            let want: Vec<[f32; 3]> = want.iter().map(|&i| QUAD[i as usize]).collect();
            got.iter().all(|g| want.iter().any(|w| (0..3).all(|k| (g[k] - w[k]).abs() < 1e-3)))
        });
        assert!(found, "{got:?}");
    }
    let text = im.gltf.as_ref().unwrap().json.to_string();
    assert!(!text.contains("KHR_draco_mesh_compression"), "{text}");
}

#[test]
fn corrupt_draco_data_leaves_the_primitive_out() {
    let mut bitstream = draco_bitstream();
    let half = bitstream.len() / 2;
    bitstream.truncate(half);
    let im = open(&draco_quad(bitstream));
    assert_eq!(triangles(&im), 0);
    let w = im.warnings.join("\n");
    assert!(w.contains("meshes[0].primitives[0]: KHR_draco_mesh_compression"), "{w}");
    assert_eq!(im.skeleton.len(), 1);
}

#[test]
fn garbage_for_draco_data_leaves_the_primitive_out() {
    let im = open(&draco_quad(vec![0xAB; 64]));
    assert_eq!(triangles(&im), 0);
    assert!(im.warnings.iter().any(|w| w.starts_with("meshes[0].primitives[0]: KHR_draco")), "{:?}", im.warnings);
}

#[test]
fn every_corrupted_byte_of_compressed_data_opens_or_leaves_the_primitive_out() {
    // Each byte of the Draco bitstream, then of the meshopt-compressed data, flipped in turn:
    // the file always opens with its skeleton; the primitive decodes (to something) or is left
    // out with a warning.
    let draco = draco_bitstream();
    for i in 0..draco.len() {
        let mut bad = draco.clone();
        bad[i] ^= 0xFF;
        let im = open(&draco_quad(bad));
        assert_eq!(im.skeleton.len(), 1);
        assert!(triangles(&im) == 2 || im.warnings.iter().any(|w| w.contains("meshes[0].primitives[0]")), "byte {i}");
    }
    let bytes = meshopt_quad(false);
    let (doc, bin) = split(&bytes);
    for i in 0..bin.len() {
        let mut bad = bin.clone();
        bad[i] ^= 0xFF;
        let im = open(&glb(&doc, bad));
        assert_eq!(im.skeleton.len(), 1);
    }
}

/// A Draco stream that holds more points than its accessors declare is decoded no further than
/// they allow (the decoder's limits come from the accessors): the primitive is left out with a
/// warning naming it, and the file opens.
#[test]
fn a_draco_stream_holding_more_points_than_its_accessors_declare_is_left_out() {
    let bytes = draco_quad(draco_bitstream());
    let (mut doc, bin) = split(&bytes);
    doc["accessors"][0]["count"] = 2.into();
    let im = open(&glb(&doc, bin));
    assert_eq!(triangles(&im), 0);
    assert!(im.warnings.iter().any(|w| w.starts_with("meshes[0].primitives[0]: KHR_draco")), "{:?}", im.warnings);
}
