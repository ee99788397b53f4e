//! Writes the fuzz targets' small seeds (issue 20): tiny files that each exercise one feature,
//! so the fuzzer starts past the parsers' first checks instead of mutating megabyte characters.
//! `cargo run -p retarget-core --example fuzz_seeds -- fuzz/seeds`
//!
//! - bvh: every rotation order, end sites, a six-channel joint below the root, a root without
//!   channels, CRLF and tabs, names with spaces and colons, exponents and signs;
//! - gltf: a skinned triangle with each accessor component type and normalisation for its
//!   weights, a sparse accessor, morph targets with names, a data URI, two skins, two root
//!   trees, and animation samplers of each interpolation on each path;
//! - fbx: an ASCII skeleton with a take (FBX 7.4 and 7.5 headers);
//! - draco: a Draco-encoded quad; meshopt: encoded vertex and index streams with the fuzz
//!   target's three leading bytes (mode, count).

use std::{io, path::Path};

use base64::Engine as _;
use serde_json::{Value, json};

fn main() -> io::Result<()> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "fuzz/seeds".into());
    let out = Path::new(&out);
    let put = |target: &str, name: &str, bytes: &[u8]| -> io::Result<()> {
        let dir = out.join(target);
        std::fs::create_dir_all(&dir)?;
        std::fs::write(dir.join(name), bytes)
    };
    for (name, text) in bvh_seeds() {
        put("bvh", &name, text.as_bytes())?;
    }
    for (name, doc) in gltf_seeds() {
        put("gltf", &name, &serde_json::to_vec(&doc).map_err(io::Error::other)?)?;
    }
    for (name, text) in fbx_seeds() {
        put("fbx", name, text.as_bytes())?;
    }
    put("draco", "quad.drc", &draco_quad())?;
    for (name, bytes) in meshopt_seeds() {
        put("meshopt", name, &bytes)?;
    }
    println!("seeds written under {}", out.display());
    Ok(())
}

fn bvh_seeds() -> Vec<(String, String)> {
    let orders = ["Xrotation Yrotation Zrotation", "Xrotation Zrotation Yrotation", "Yrotation Xrotation Zrotation"];
    let orders = orders.iter().chain(&[
        "Yrotation Zrotation Xrotation",
        "Zrotation Xrotation Yrotation",
        "Zrotation Yrotation Xrotation",
    ]);
    let mut seeds: Vec<(String, String)> = orders
        .enumerate()
        .map(|(k, o)| {
            let text = format!(
                "HIERARCHY\nROOT Hips\n{{\n\tOFFSET 0 90 0\n\tCHANNELS 6 Xposition Yposition Zposition {o}\n\tJOINT Spine\n\t{{\n\t\tOFFSET 0 10 0\n\t\tCHANNELS 3 {o}\n\t\tEnd Site\n\t\t{{\n\t\t\tOFFSET 0 5 0\n\t\t}}\n\t}}\n}}\nMOTION\nFrames: 2\nFrame Time: 0.0333333\n0 90 0 10 -20 30 1.5 2.5 -3.5\n1 91 0 11 -21 31 -1.5e1 2.5E-1 +3\n"
            );
            (format!("order{k}.bvh"), text)
        })
        .collect();
    seeds.push((
        "six_channel_joint.bvh".into(),
        "HIERARCHY\r\nROOT root\r\n{\r\n  OFFSET 0 0 0\r\n  JOINT mixamorig:Hips\r\n  {\r\n    OFFSET 0 1 0\r\n    CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\r\n    JOINT Left Up Leg\r\n    {\r\n      OFFSET 0.1 -0.1 0\r\n      CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\r\n      End Site\r\n      {\r\n        OFFSET 0 -0.4 0\r\n      }\r\n    }\r\n  }\r\n}\r\nMOTION\r\nFrames: 1\r\nFrame Time: 0.00833333\r\n0 1 0 -0 0 0 0.1 -0.1 0 5 0 0\r\n"
            .into(),
    ));
    seeds
}

/// A document around `body` (fields merged over a one-node scene).
fn doc(body: Value) -> Value {
    let mut d = json!({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}]});
    if let (Some(d), Value::Object(b)) = (d.as_object_mut(), body) {
        d.extend(b);
    }
    d
}

fn data_uri(bytes: &[u8]) -> String {
    format!("data:application/octet-stream;base64,{}", base64::engine::general_purpose::STANDARD.encode(bytes))
}

fn f32s(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn gltf_seeds() -> Vec<(String, Value)> {
    // A triangle skinned to two joints: positions, joints (u8), weights, inverse bind matrices.
    let positions = f32s(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    let ibm = f32s(&[1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0].repeat(2));
    let mut seeds = Vec::new();
    for (k, (component, size, normalized)) in
        [(5126u32, 4usize, false), (5121, 1, true), (5123, 2, true)].into_iter().enumerate()
    {
        let one: Vec<u8> = match size {
            4 => 1.0f32.to_le_bytes().to_vec(),
            1 => vec![255],
            _ => 65535u16.to_le_bytes().to_vec(),
        };
        let zero = vec![0u8; size];
        let weights: Vec<u8> =
            (0..3).flat_map(|_| [one.clone(), zero.clone(), zero.clone(), zero.clone()].concat()).collect();
        let joints: Vec<u8> = (0..3).flat_map(|v| [u8::from(v > 0), 0, 0, 0]).collect();
        let mut bin = positions.clone();
        bin.extend(&joints);
        bin.extend(&weights);
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let ibm_at = bin.len();
        bin.extend(&ibm);
        let mut weights_accessor = json!({"bufferView": 2, "componentType": component, "count": 3, "type": "VEC4"});
        if normalized {
            weights_accessor["normalized"] = true.into();
        }
        seeds.push((
            format!("skinned_weights{k}.gltf"),
            doc(json!({
                "scenes": [{"nodes": [0, 3]}],
                "nodes": [{"name": "hips", "children": [1], "translation": [0, 1, 0]}, {"name": "spine", "translation": [0, 0.5, 0]},
                          {"name": "body", "mesh": 0, "skin": 0}, {"name": "second root", "children": [2]}],
                "skins": [{"joints": [0, 1], "inverseBindMatrices": 3}, {"joints": [1]}],
                "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "JOINTS_0": 1, "WEIGHTS_0": 2},
                    "targets": [{"POSITION": 4}, {"POSITION": 5}]}], "extras": {"targetNames": ["mouthOpen", "eyeBlinkLeft"]}, "weights": [0.0, 0.5]}],
                "accessors": [
                    {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
                    {"bufferView": 1, "componentType": 5121, "count": 3, "type": "VEC4"},
                    weights_accessor,
                    {"bufferView": 3, "componentType": 5126, "count": 2, "type": "MAT4"},
                    {"componentType": 5126, "count": 3, "type": "VEC3"},
                    {"componentType": 5126, "count": 3, "type": "VEC3", "sparse": {"count": 1,
                        "indices": {"bufferView": 1, "componentType": 5121}, "values": {"bufferView": 0}}}
                ],
                "bufferViews": [{"buffer": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 12},
                                {"buffer": 0, "byteOffset": 48, "byteLength": weights.len()},
                                {"buffer": 0, "byteOffset": ibm_at, "byteLength": 128}],
                "buffers": [{"byteLength": bin.len(), "uri": data_uri(&bin)}],
            })),
        ));
    }
    // Animation samplers: each interpolation on each path.
    let times = f32s(&[0.0, 0.5]);
    let vec3 = f32s(&[0.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let quat = f32s(&[0.0, 0.0, 0.0, 1.0, 0.0, h, 0.0, h]);
    let cubic = f32s(&[0.0; 18]);
    for interpolation in ["LINEAR", "STEP", "CUBICSPLINE"] {
        let cubic_spline = interpolation == "CUBICSPLINE";
        let mut bin = times.clone();
        bin.extend(if cubic_spline { &cubic } else { &vec3 });
        let rot_at = bin.len();
        bin.extend(if cubic_spline { f32s(&[0.0, 0.0, 0.0, 1.0].repeat(6)) } else { quat.clone() });
        let n = if cubic_spline { 6 } else { 2 };
        seeds.push((
            format!("animation_{}.gltf", interpolation.to_lowercase()),
            doc(json!({
                "nodes": [{"name": "hips", "children": [1]}, {"name": "spine", "translation": [0, 0.5, 0]}],
                "animations": [{"name": interpolation, "channels": [
                    {"sampler": 0, "target": {"node": 0, "path": "translation"}},
                    {"sampler": 1, "target": {"node": 1, "path": "rotation"}},
                    {"sampler": 0, "target": {"node": 1, "path": "scale"}}],
                    "samplers": [{"input": 0, "output": 1, "interpolation": interpolation},
                                 {"input": 0, "output": 2, "interpolation": interpolation}]}],
                "accessors": [
                    {"bufferView": 0, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0.0], "max": [0.5]},
                    {"bufferView": 1, "componentType": 5126, "count": n, "type": "VEC3"},
                    {"bufferView": 2, "componentType": 5126, "count": n, "type": "VEC4"}],
                "bufferViews": [{"buffer": 0, "byteLength": 8}, {"buffer": 0, "byteOffset": 8, "byteLength": n * 12},
                                {"buffer": 0, "byteOffset": rot_at, "byteLength": n * 16}],
                "buffers": [{"byteLength": bin.len(), "uri": data_uri(&bin)}],
            })),
        ));
    }
    seeds
}

fn fbx_seeds() -> Vec<(&'static str, String)> {
    let body = r#"
GlobalSettings:  {
	Version: 1000
	Properties70:  {
		P: "UpAxis", "int", "Integer", "",1
		P: "UpAxisSign", "int", "Integer", "",1
		P: "FrontAxis", "int", "Integer", "",2
		P: "FrontAxisSign", "int", "Integer", "",1
		P: "UnitScaleFactor", "double", "Number", "",1
	}
}
Objects:  {
	NodeAttribute: 10, "NodeAttribute::", "LimbNode" {
		TypeFlags: "Skeleton"
	}
	NodeAttribute: 11, "NodeAttribute::", "LimbNode" {
		TypeFlags: "Skeleton"
	}
	Model: 20, "Model::Hips", "LimbNode" {
		Version: 232
		Properties70:  {
			P: "Lcl Translation", "Lcl Translation", "", "A",0,100,0
		}
	}
	Model: 21, "Model::Spine", "LimbNode" {
		Version: 232
		Properties70:  {
			P: "Lcl Translation", "Lcl Translation", "", "A",0,10,0
			P: "Lcl Rotation", "Lcl Rotation", "", "A",0,0,15
		}
	}
	AnimationStack: 100, "AnimStack::Take 001", "" {
		Properties70:  {
			P: "LocalStart", "KTime", "Time", "",0
			P: "LocalStop", "KTime", "Time", "",46186158000
		}
	}
	AnimationLayer: 101, "AnimLayer::BaseLayer", "" {
	}
	AnimationCurveNode: 102, "AnimCurveNode::R", "" {
		Properties70:  {
			P: "d|X", "Number", "", "A",0
		}
	}
	AnimationCurve: 103, "AnimCurve::", "" {
		Default: 0
		KeyVer: 4008
		KeyTime: *2 {
			a: 0,46186158000
		}
		KeyValueFloat: *2 {
			a: 0,45
		}
		KeyAttrFlags: *1 {
			a: 24840
		}
		KeyAttrDataFloat: *4 {
			a: 0,0,255790911,0
		}
		KeyAttrRefCount: *1 {
			a: 2
		}
	}
}
Connections:  {
	C: "OO",20,0
	C: "OO",10,20
	C: "OO",21,20
	C: "OO",11,21
	C: "OO",101,100
	C: "OO",102,101
	C: "OP",102,21, "Lcl Rotation"
	C: "OP",103,102, "d|X"
}
"#;
    vec![
        (
            "ascii74.fbx",
            format!(
                "; FBX 7.4.0 project file\nFBXHeaderExtension:  {{\n\tFBXHeaderVersion: 1003\n\tFBXVersion: 7400\n}}{body}"
            ),
        ),
        (
            "ascii75.fbx",
            format!(
                "; FBX 7.5.0 project file\nFBXHeaderExtension:  {{\n\tFBXHeaderVersion: 1004\n\tFBXVersion: 7500\n}}{body}"
            ),
        ),
    ]
}

/// A quad as a Draco bitstream (positions, two triangles).
fn draco_quad() -> Vec<u8> {
    use draco_core::{DataType, EncoderBuffer, EncoderOptions, FaceIndex, GeometryAttributeType, PointIndex};
    let quad = [[0.0f32, 0.0, 0.0], [0.5, 0.0, 0.0], [0.5, 0.25, 0.0], [0.0, 0.25, -0.5]];
    let mut mesh = draco_core::Mesh::new();
    let mut position = draco_core::PointAttribute::new();
    position.init(GeometryAttributeType::Position, 3, DataType::Float32, false, 4);
    for (i, p) in quad.iter().enumerate() {
        position.buffer_mut().write(i * 12, &f32s(p));
    }
    mesh.add_attribute(position);
    mesh.set_num_faces(2);
    for (f, t) in [[0u32, 1, 2], [0, 2, 3]].iter().enumerate() {
        mesh.set_face(FaceIndex(f as u32), t.map(PointIndex));
    }
    let mut encoder = draco_core::MeshEncoder::new();
    encoder.set_mesh(mesh);
    let mut out = EncoderBuffer::new();
    match encoder.encode(&EncoderOptions::new(), &mut out) {
        Ok(()) => out.data().to_vec(),
        Err(e) => {
            eprintln!("draco encoding failed: {e:?}");
            Vec::new()
        }
    }
}

/// Streams for the meshopt target: its leading bytes (mode pick, element count low and high)
/// and the encoded elements.
fn meshopt_seeds() -> Vec<(&'static str, Vec<u8>)> {
    let mut seeds = Vec::new();
    let vertices: Vec<[u8; 12]> =
        (0..4u8).map(|v| std::array::from_fn(|k| v.wrapping_mul(17).wrapping_add(k as u8))).collect();
    if let Ok(enc) = meshopt::encode_vertex_buffer(&vertices) {
        seeds.push(("vertices.bin", [vec![0, 4, 0], enc].concat()));
    }
    let normals: Vec<[i8; 4]> = meshopt::encode_filter_oct(&[[0.0, 1.0, 0.0, 0.0]; 4], 8);
    if let Ok(enc) = meshopt::encode_vertex_buffer(&normals) {
        seeds.push(("octahedral.bin", [vec![2, 4, 0], enc].concat()));
    }
    if let Ok(enc) = meshopt::encode_index_buffer(&[0, 1, 2, 0, 2, 3], 4) {
        seeds.push(("triangles.bin", [vec![6, 2, 0], enc].concat()));
    }
    seeds
}
