//! Structure-aware FBX: a node tree of limb nodes, nulls and meshes with their transforms, skin
//! clusters and animation curves generated from the fuzzed bytes (`arbitrary`) and written as an
//! ASCII FBX 7.x file, so every input is past the tokenizer and the fuzzer spends its time in
//! the scene, skin and take readers and the mapping.
#![no_main]

use std::fmt::Write as _;

use libfuzzer_sys::{
    arbitrary::{self, Arbitrary, Unstructured},
    fuzz_target,
};
use retarget_core::io::{self, Format};

#[derive(Arbitrary, Debug)]
struct Node {
    parent: Option<u8>,
    /// Limb node, null or mesh.
    kind: u8,
    name: u8,
    translation: [i8; 3],
    rotation: Option<[i8; 3]>,
    pre_rotation: Option<[i8; 3]>,
    scale: Option<[i8; 3]>,
    /// A curve on one of the node's channels: (channel, key values).
    curve: Option<(u8, Vec<i8>)>,
    /// For a mesh: its vertices (as small integers) and the nodes whose clusters skin it.
    vertices: Vec<[i8; 3]>,
    clusters: Vec<u8>,
}

#[derive(Arbitrary, Debug)]
struct Fbx {
    version: u8,
    up_axis: u8,
    unit: u8,
    nodes: Vec<Node>,
    take_seconds: u8,
}

const NAMES: [&str; 10] =
    ["Hips", "Spine", "Head", "LeftArm", "RightArm", "LeftUpLeg", "RightUpLeg", "Armature", "mixamorig:Hips", "Body"];
const CHANNELS: [&str; 3] = ["Lcl Translation", "Lcl Rotation", "Lcl Scaling"];
const SECOND: u64 = 46_186_158_000;

fn vec3(v: [i8; 3], scale: f32) -> String {
    format!("{},{},{}", f32::from(v[0]) * scale, f32::from(v[1]) * scale, f32::from(v[2]) * scale)
}

fuzz_target!(|data: &[u8]| {
    let Ok(f) = Fbx::arbitrary(&mut Unstructured::new(data)) else { return };
    let nodes = &f.nodes[..f.nodes.len().min(48)];
    if nodes.is_empty() {
        return;
    }
    let version = [7100, 7200, 7300, 7400, 7500, 7700][usize::from(f.version) % 6];
    let mut t = format!(
        "; FBX {}.{}.0 project file\nFBXHeaderExtension:  {{\n\tFBXHeaderVersion: 1003\n\tFBXVersion: {version}\n}}\nGlobalSettings:  {{\n\tVersion: 1000\n\tProperties70:  {{\n\t\tP: \"UpAxis\", \"int\", \"Integer\", \"\",{}\n\t\tP: \"UpAxisSign\", \"int\", \"Integer\", \"\",1\n\t\tP: \"UnitScaleFactor\", \"double\", \"Number\", \"\",{}\n\t}}\n}}\nObjects:  {{\n",
        version / 1000,
        version / 100 % 10,
        f.up_axis % 3,
        [1.0, 2.54, 100.0, 0.01][usize::from(f.unit) % 4]
    );
    let mut c = String::from("Connections:  {\n");
    let stop = (u64::from(f.take_seconds % 8) + 1) * SECOND;
    let _ = write!(
        t,
        "\tAnimationStack: 9000, \"AnimStack::Take 001\", \"\" {{\n\t\tProperties70:  {{\n\t\t\tP: \"LocalStop\", \"KTime\", \"Time\", \"\",{stop}\n\t\t}}\n\t}}\n\tAnimationLayer: 9001, \"AnimLayer::BaseLayer\", \"\" {{\n\t}}\n"
    );
    c += "\tC: \"OO\",9001,9000\n";
    for (i, n) in nodes.iter().enumerate() {
        let id = 100 + i;
        let kind = ["LimbNode", "Null", "Mesh"][usize::from(n.kind) % 3];
        let name = NAMES.get(usize::from(n.name)).map_or_else(|| format!("n{i}"), |s| (*s).to_string());
        let mut props = format!("\t\t\tP: \"Lcl Translation\", \"Lcl Translation\", \"\", \"A\",{}\n", vec3(n.translation, 1.0));
        for (key, v, s) in [("Lcl Rotation", n.rotation, 3.0), ("PreRotation", n.pre_rotation, 3.0), ("Lcl Scaling", n.scale, 0.1)] {
            if let Some(v) = v {
                let _ = writeln!(props, "\t\t\tP: \"{key}\", \"{key}\", \"\", \"A\",{}", vec3(v, s));
            }
        }
        let _ = write!(t, "\tModel: {id}, \"Model::{name}\", \"{kind}\" {{\n\t\tVersion: 232\n\t\tProperties70:  {{\n{props}\t\t}}\n\t}}\n");
        if kind != "Mesh" {
            let _ = write!(t, "\tNodeAttribute: {}, \"NodeAttribute::\", \"{kind}\" {{\n\t\tTypeFlags: \"Skeleton\"\n\t}}\n", id + 1000);
            let _ = writeln!(c, "\tC: \"OO\",{},{id}", id + 1000);
        } else if n.vertices.len() >= 3 {
            let vs: Vec<String> = n.vertices.iter().take(64).map(|v| vec3(*v, 0.1)).collect();
            let count = vs.len() / 3 * 3;
            let idx: Vec<String> = (0..count).map(|k| if k % 3 == 2 { format!("{}", -(k as i64) - 1) } else { k.to_string() }).collect();
            let _ = write!(
                t,
                "\tGeometry: {}, \"Geometry::\", \"Mesh\" {{\n\t\tVertices: *{} {{\n\t\t\ta: {}\n\t\t}}\n\t\tPolygonVertexIndex: *{count} {{\n\t\t\ta: {}\n\t\t}}\n\t}}\n",
                id + 2000,
                vs.len() * 3,
                vs.join(","),
                idx.join(",")
            );
            let _ = writeln!(c, "\tC: \"OO\",{},{id}", id + 2000);
            if !n.clusters.is_empty() {
                let _ = write!(t, "\tDeformer: {}, \"Deformer::\", \"Skin\" {{\n\t}}\n", id + 3000);
                let _ = writeln!(c, "\tC: \"OO\",{},{}", id + 3000, id + 2000);
                for (k, j) in n.clusters.iter().take(8).enumerate() {
                    let cid = id * 16 + 40_000 + k;
                    let bone = 100 + usize::from(*j) % nodes.len();
                    let _ = write!(
                        t,
                        "\tDeformer: {cid}, \"SubDeformer::\", \"Cluster\" {{\n\t\tIndexes: *1 {{\n\t\t\ta: 0\n\t\t}}\n\t\tWeights: *1 {{\n\t\t\ta: 1\n\t\t}}\n\t\tTransform: *16 {{\n\t\t\ta: 1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1\n\t\t}}\n\t\tTransformLink: *16 {{\n\t\t\ta: 1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1\n\t\t}}\n\t}}\n"
                    );
                    let _ = writeln!(c, "\tC: \"OO\",{cid},{}\n\tC: \"OO\",{bone},{cid}", id + 3000);
                }
            }
        }
        let parent = n.parent.map(|p| usize::from(p) % (i + 1)).filter(|&p| p < i).map_or(0, |p| 100 + p);
        let _ = writeln!(c, "\tC: \"OO\",{id},{parent}");
        if let Some((channel, keys)) = &n.curve {
            let keys = &keys[..keys.len().min(16)];
            if !keys.is_empty() {
                let (node, curve) = (id + 5000, id + 6000);
                let times: Vec<String> = (0..keys.len()).map(|k| (k as u64 * stop / keys.len() as u64).to_string()).collect();
                let values: Vec<String> = keys.iter().map(|v| (f32::from(*v) * 2.0).to_string()).collect();
                let _ = write!(
                    t,
                    "\tAnimationCurveNode: {node}, \"AnimCurveNode::R\", \"\" {{\n\t}}\n\tAnimationCurve: {curve}, \"AnimCurve::\", \"\" {{\n\t\tDefault: 0\n\t\tKeyVer: 4008\n\t\tKeyTime: *{n} {{\n\t\t\ta: {}\n\t\t}}\n\t\tKeyValueFloat: *{n} {{\n\t\t\ta: {}\n\t\t}}\n\t\tKeyAttrFlags: *1 {{\n\t\t\ta: 24840\n\t\t}}\n\t\tKeyAttrDataFloat: *4 {{\n\t\t\ta: 0,0,255790911,0\n\t\t}}\n\t\tKeyAttrRefCount: *1 {{\n\t\t\ta: {n}\n\t\t}}\n\t}}\n",
                    times.join(","),
                    values.join(","),
                    n = keys.len()
                );
                let ch = CHANNELS[usize::from(*channel) % 3];
                let axis = ["X", "Y", "Z"][usize::from(*channel / 3) % 3];
                let _ = write!(c, "\tC: \"OO\",{node},9001\n\tC: \"OP\",{node},{id}, \"{ch}\"\n\tC: \"OP\",{curve},{node}, \"d|{axis}\"\n");
            }
        }
    }
    t += "}\n";
    t += &c;
    t += "}\n";
    if let Ok(im) = io::import(t.as_bytes(), Some(Format::Fbx), "fuzz", &|_| None) {
        let _ = retarget_core::mapping::auto_map(&im.skeleton);
    }
});
