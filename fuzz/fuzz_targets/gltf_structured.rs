//! Structure-aware glTF: nodes, skins, accessors (every component type and element type,
//! strides, sparse and zero-filled ones), meshes with morph targets and animations generated
//! from the fuzzed bytes (`arbitrary`) and written as well-formed glTF JSON over one buffer, as
//! GLB or as JSON with a data URI, so the fuzzer spends its time past the parser's first checks,
//! in the skeleton, skin, mesh and animation readers and the mapping. Indices are mostly valid,
//! sometimes one past the end.
#![no_main]

use base64::Engine as _;
use libfuzzer_sys::{
    arbitrary::{self, Arbitrary, Unstructured},
    fuzz_target,
};
use retarget_core::io::{self, Format};
use serde_json::{Value, json};

#[derive(Arbitrary, Debug)]
struct Node {
    parent: Option<u8>,
    translation: Option<[i8; 3]>,
    rotation: Option<[i8; 4]>,
    scale: Option<[i8; 3]>,
    mesh: Option<u8>,
    skin: Option<u8>,
    name: u8,
}

#[derive(Arbitrary, Debug)]
struct Accessor {
    offset: u16,
    length: u16,
    stride: Option<u8>,
    component: u8,
    kind: u8,
    count: u16,
    normalized: bool,
    zero_filled: bool,
    sparse: Option<(u8, u16, u16)>,
}

#[derive(Arbitrary, Debug)]
struct Primitive {
    position: u8,
    normal: Option<u8>,
    joints: Option<u8>,
    weights: Option<u8>,
    indices: Option<u8>,
    targets: Vec<u8>,
    mode: u8,
}

#[derive(Arbitrary, Debug)]
struct Doc {
    nodes: Vec<Node>,
    skins: Vec<(Vec<u8>, Option<u8>)>,
    accessors: Vec<Accessor>,
    meshes: Vec<Vec<Primitive>>,
    animations: Vec<(Vec<(u8, u8, u8)>, Vec<(u8, u8, u8)>)>,
    buffer: Vec<u8>,
    glb: bool,
}

const COMPONENTS: [u32; 6] = [5120, 5121, 5122, 5123, 5125, 5126];
const KINDS: [&str; 7] = ["SCALAR", "VEC2", "VEC3", "VEC4", "MAT2", "MAT3", "MAT4"];
const PATHS: [&str; 4] = ["translation", "rotation", "scale", "weights"];
const INTERPOLATIONS: [&str; 3] = ["LINEAR", "STEP", "CUBICSPLINE"];
const NAMES: [&str; 8] = ["Hips", "Spine", "Head", "LeftArm", "RightArm", "LeftUpLeg", "RightUpLeg", "Armature"];

/// An index into a list of `len`: valid seven times in eight (when the list has any), else one
/// past the end.
fn pick(i: u8, len: usize) -> usize {
    if len == 0 || i % 8 == 7 { len } else { usize::from(i / 8) % len }
}

fn document(d: &Doc) -> Value {
    let n = d.nodes.len().min(64);
    let nodes = &d.nodes[..n];
    let (na, nm, ns) = (d.accessors.len().min(32), d.meshes.len().min(4), d.skins.len().min(4));
    let mut children = vec![Vec::new(); n];
    let mut roots = Vec::new();
    for (i, node) in nodes.iter().enumerate() {
        // A parent comes before its child, so the tree has no cycle.
        match node.parent.map(|p| usize::from(p) % (i + 1)) {
            Some(p) if p < i => children[p].push(i),
            _ => roots.push(i),
        }
    }
    let nodes: Vec<Value> = nodes
        .iter()
        .enumerate()
        .map(|(i, node)| {
            let mut v = json!({"name": NAMES.get(usize::from(node.name)).map_or_else(|| format!("n{i}"), |s| (*s).to_string())});
            if !children[i].is_empty() {
                v["children"] = json!(children[i]);
            }
            if let Some(t) = node.translation {
                v["translation"] = json!(t.map(|c| f32::from(c) / 16.0));
            }
            if let Some(r) = node.rotation {
                v["rotation"] = json!(r.map(|c| f32::from(c) / 128.0));
            }
            if let Some(s) = node.scale {
                v["scale"] = json!(s.map(|c| f32::from(c) / 16.0));
            }
            if let Some(m) = node.mesh {
                v["mesh"] = json!(pick(m, nm));
            }
            if let Some(s) = node.skin {
                v["skin"] = json!(pick(s, ns));
            }
            v
        })
        .collect();
    let len = d.buffer.len();
    let mut views = Vec::new();
    let accessors: Vec<Value> = d.accessors[..na]
        .iter()
        .map(|a| {
            let mut v = json!({"componentType": COMPONENTS[usize::from(a.component) % 6],
                "type": KINDS[usize::from(a.kind) % 7], "count": a.count.max(1)});
            if a.normalized {
                v["normalized"] = true.into();
            }
            if !a.zero_filled {
                let mut view = json!({"buffer": 0, "byteOffset": usize::from(a.offset) % (len + 1), "byteLength": a.length});
                if let Some(s) = a.stride {
                    view["byteStride"] = json!(4 + 4 * (usize::from(s) % 63));
                }
                v["bufferView"] = json!(views.len());
                views.push(view);
            }
            if let Some((count, indices, values)) = a.sparse {
                views.push(json!({"buffer": 0, "byteOffset": usize::from(indices) % (len + 1), "byteLength": 64}));
                views.push(json!({"buffer": 0, "byteOffset": usize::from(values) % (len + 1), "byteLength": 256}));
                v["sparse"] = json!({"count": count.max(1),
                    "indices": {"bufferView": views.len() - 2, "componentType": 5121},
                    "values": {"bufferView": views.len() - 1}});
            }
            v
        })
        .collect();
    let meshes: Vec<Value> = d.meshes[..nm]
        .iter()
        .map(|prims| {
            let prims: Vec<Value> = prims
                .iter()
                .take(4)
                .map(|p| {
                    let mut attributes = json!({"POSITION": pick(p.position, na)});
                    for (key, a) in [("NORMAL", p.normal), ("JOINTS_0", p.joints), ("WEIGHTS_0", p.weights)] {
                        if let Some(a) = a {
                            attributes[key] = json!(pick(a, na));
                        }
                    }
                    let mode = [4, 4, 4, 0, 1, 5][usize::from(p.mode) % 6];
                    let mut v = json!({"attributes": attributes, "mode": mode});
                    if let Some(i) = p.indices {
                        v["indices"] = json!(pick(i, na));
                    }
                    if !p.targets.is_empty() {
                        let targets: Vec<Value> = p.targets.iter().take(8).map(|t| json!({"POSITION": pick(*t, na)})).collect();
                        v["targets"] = json!(targets);
                    }
                    v
                })
                .collect();
            json!({"primitives": prims})
        })
        .collect();
    let skins: Vec<Value> = d.skins[..ns]
        .iter()
        .map(|(joints, ibm)| {
            let joints: Vec<usize> = joints.iter().take(64).map(|j| pick(*j, n)).collect();
            let mut v = json!({"joints": joints});
            if let Some(i) = ibm {
                v["inverseBindMatrices"] = json!(pick(*i, na));
            }
            v
        })
        .collect();
    let animations: Vec<Value> = d
        .animations
        .iter()
        .take(4)
        .map(|(channels, samplers)| {
            let ns = samplers.len().min(8);
            let channels: Vec<Value> = channels
                .iter()
                .take(16)
                .map(|(node, path, sampler)| {
                    json!({"sampler": pick(*sampler, ns), "target": {"node": pick(*node, n), "path": PATHS[usize::from(*path) % 4]}})
                })
                .collect();
            let samplers: Vec<Value> = samplers[..ns]
                .iter()
                .map(|(input, output, interpolation)| {
                    json!({"input": pick(*input, na), "output": pick(*output, na),
                        "interpolation": INTERPOLATIONS[usize::from(*interpolation) % 3]})
                })
                .collect();
            json!({"channels": channels, "samplers": samplers})
        })
        .collect();
    let mut doc = json!({
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": roots}],
        "nodes": nodes, "accessors": accessors, "bufferViews": views, "meshes": meshes,
        "skins": skins, "animations": animations,
        "buffers": [{"byteLength": len}],
    });
    if !d.glb {
        let data = base64::engine::general_purpose::STANDARD.encode(&d.buffer);
        doc["buffers"][0]["uri"] = json!(format!("data:application/octet-stream;base64,{data}"));
    }
    doc
}

fuzz_target!(|data: &[u8]| {
    let Ok(mut d) = Doc::arbitrary(&mut Unstructured::new(data)) else { return };
    if d.nodes.is_empty() {
        return;
    }
    // The buffer holds the bytes it declares.
    d.buffer.resize(d.buffer.len().max(1), 0);
    let Ok(json) = serde_json::to_vec(&document(&d)) else { return };
    let (bytes, format) = if d.glb {
        let Ok(glb) = io::gltf::glb(json, d.buffer.clone()) else { return };
        (glb, Format::Glb)
    } else {
        (json, Format::Gltf)
    };
    if let Ok(im) = io::import(&bytes, Some(format), "fuzz", &|_| None) {
        let _ = retarget_core::mapping::auto_map(&im.skeleton);
    }
});
