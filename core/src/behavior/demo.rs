//! The demo target character, built by code: a 1.64 m stocky figure on a 3ds Max Biped-style rig
//! (`Bip01 Pelvis`, `Bip01 L Thigh`, `Bip01 R Finger12`, ...) in an A-pose, with a floor-level
//! root above the pelvis, two neck links and a ponytail, two toe links per foot, twist joints in the arm chains (upper
//! arm and forearm), three-joint fingers with end nubs and a prop joint on the right hand, so
//! the automatic mapping has real work to do.
//!
//! The mesh is tapered tubes and spheres around the bones with smooth linear-blend skin weights
//! (each ring blends with the neighbouring bone near a joint), in three materials. The character
//! is written as a GLB and read back through the normal importer, so it is a character like any
//! other (it can be exported, inspected and mapped).

use std::f32::consts::TAU;

use glam::{Mat4, Vec3};
use serde_json::{Value, json};

use crate::{
    io::{self, Format, ImportError, Imported},
    math::Transform,
    skeleton::{RawJoint, RawSkeleton, Skeleton},
};

const SKIN: [f32; 4] = [0.80, 0.56, 0.42, 1.0];
const SHIRT: [f32; 4] = [0.16, 0.42, 0.58, 1.0];
const TROUSERS: [f32; 4] = [0.22, 0.22, 0.26, 1.0];

fn push(raw: &mut RawSkeleton, name: &str, parent: Option<usize>, offset: Vec3) -> usize {
    raw.joints.push(RawJoint::new(name, parent, Transform::from_translation(offset)));
    raw.joints.len() - 1
}

/// The demo rig (rest pose: A-pose, Y up, metres, facing +Z).
#[must_use]
pub fn raw_skeleton() -> RawSkeleton {
    let mut r = RawSkeleton::default();
    let root = push(&mut r, "Bip01", None, Vec3::ZERO);
    let pelvis = push(&mut r, "Bip01 Pelvis", Some(root), Vec3::new(0.0, 0.86, 0.0));
    let spine = push(&mut r, "Bip01 Spine", Some(pelvis), Vec3::new(0.0, 0.09, 0.0));
    let spine1 = push(&mut r, "Bip01 Spine1", Some(spine), Vec3::new(0.0, 0.13, 0.01));
    let spine2 = push(&mut r, "Bip01 Spine2", Some(spine1), Vec3::new(0.0, 0.13, 0.0));
    let neck = push(&mut r, "Bip01 Neck", Some(spine2), Vec3::new(0.0, 0.13, -0.01));
    // Two neck links and a ponytail, as Biped allows: the head is less obvious.
    let neck1 = push(&mut r, "Bip01 Neck1", Some(neck), Vec3::new(0.0, 0.05, 0.01));
    let head = push(&mut r, "Bip01 Head", Some(neck1), Vec3::new(0.0, 0.05, 0.01));
    push(&mut r, "Bip01 HeadNub", Some(head), Vec3::new(0.0, 0.24, 0.0));
    let tail = push(&mut r, "Bip01 Ponytail1", Some(head), Vec3::new(0.0, 0.14, -0.11));
    let tail = push(&mut r, "Bip01 Ponytail11", Some(tail), Vec3::new(0.0, -0.08, -0.04));
    push(&mut r, "Bip01 Ponytail1Nub", Some(tail), Vec3::new(0.0, -0.08, -0.01));
    for (s, tag) in [(1.0f32, "L"), (-1.0, "R")] {
        let m = |v: Vec3| Vec3::new(v.x * s, v.y, v.z);
        let n = |part: &str| format!("Bip01 {tag} {part}");
        // Legs.
        let thigh = push(&mut r, &n("Thigh"), Some(pelvis), m(Vec3::new(0.10, -0.04, 0.0)));
        let calf = push(&mut r, &n("Calf"), Some(thigh), m(Vec3::new(0.0, -0.39, 0.01)));
        let foot = push(&mut r, &n("Foot"), Some(calf), m(Vec3::new(0.0, -0.36, -0.02)));
        // Two toe links, as a Biped foot may have: the big toe and the others.
        let toe = push(&mut r, &n("Toe0"), Some(foot), m(Vec3::new(-0.015, -0.065, 0.12)));
        push(&mut r, &n("Toe0Nub"), Some(toe), m(Vec3::new(0.0, 0.0, 0.05)));
        let toe1 = push(&mut r, &n("Toe1"), Some(foot), m(Vec3::new(0.025, -0.065, 0.11)));
        push(&mut r, &n("Toe1Nub"), Some(toe1), m(Vec3::new(0.0, 0.0, 0.04)));
        // Arms in an A-pose: 40 degrees below the horizontal.
        let dir = m(Vec3::new(40f32.to_radians().cos(), -(40f32.to_radians().sin()), 0.0));
        let clavicle = push(&mut r, &n("Clavicle"), Some(spine2), m(Vec3::new(0.03, 0.10, 0.0)));
        let upper = push(&mut r, &n("UpperArm"), Some(clavicle), m(Vec3::new(0.15, -0.01, 0.0)));
        // The upper-arm twist sits in the chain (a common game-rig variant), halfway to the elbow.
        let up_twist = push(&mut r, &n("UpArmTwist"), Some(upper), dir * 0.135);
        let fore = push(&mut r, &n("Forearm"), Some(up_twist), dir * 0.135);
        let twist = push(&mut r, &n("ForeTwist"), Some(fore), dir * 0.125);
        let hand = push(&mut r, &n("Hand"), Some(twist), dir * 0.125);
        // Fingers: the palm faces down and in; fingers spread along Z.
        let down = Vec3::new(-dir.y * s, dir.x * s, 0.0) * -s;
        for f in 0..5 {
            let (base, len) = if f == 0 {
                (dir * 0.025 + Vec3::Z * 0.035 + down * 0.015, 0.032)
            } else {
                (dir * 0.085 + Vec3::Z * (0.033 - 0.022 * (f - 1) as f32), [0.042, 0.046, 0.043, 0.034][f - 1])
            };
            let fdir = if f == 0 { (dir + Vec3::Z).normalize() } else { dir };
            let mut parent = push(&mut r, &n(&format!("Finger{f}")), Some(hand), base);
            for k in 1..3 {
                parent = push(&mut r, &n(&format!("Finger{f}{k}")), Some(parent), fdir * len * (1.0 - 0.2 * k as f32));
            }
            push(&mut r, &n(&format!("Finger{f}Nub")), Some(parent), fdir * len * 0.5);
        }
        if s < 0.0 {
            push(&mut r, "Bip01 Prop1", Some(hand), dir * 0.06 + down * 0.045);
        }
    }
    r
}

/// A tube around a bone: from joint `a` to joint `b`, radii at both ends, a cross-section
/// squash (x, z scale in the body frame) and a material.
struct Segment {
    a: usize,
    b: usize,
    r: (f32, f32),
    squash: (f32, f32),
    material: usize,
}

struct Part {
    positions: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    joints: Vec<[u16; 4]>,
    weights: Vec<[f32; 4]>,
    indices: Vec<u32>,
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    crate::math::smoothstep((x - e0) / (e1 - e0))
}

fn add_vertex(part: &mut Part, p: Vec3, n: Vec3, w: &[(usize, f32)]) {
    let mut joints = [0u16; 4];
    let mut weights = [0f32; 4];
    let mut k = 0;
    for &(j, wt) in w {
        if wt <= 1e-4 || k == 4 {
            continue;
        }
        if let Some(i) = joints[..k].iter().position(|&x| x as usize == j) {
            weights[i] += wt;
        } else {
            joints[k] = j as u16;
            weights[k] = wt;
            k += 1;
        }
    }
    let sum: f32 = weights.iter().sum();
    for x in &mut weights {
        *x /= sum.max(1e-6);
    }
    part.positions.push(p.to_array());
    part.normals.push(n.normalize_or_zero().to_array());
    part.joints.push(joints);
    part.weights.push(weights);
}

fn tube(part: &mut Part, s: &Skeleton, pos: &[Vec3], seg: &Segment) {
    const AROUND: usize = 14;
    const ALONG: usize = 7;
    let (pa, pb) = (pos[seg.a], pos[seg.b]);
    let axis = (pb - pa).normalize_or_zero();
    // Cross-section frame: keep "x" as close to the body's X as the axis allows.
    let mut u = Vec3::X - axis * axis.x;
    if u.length_squared() < 1e-4 {
        u = Vec3::Z - axis * axis.z;
    }
    let u = u.normalize();
    let v = axis.cross(u);
    let parent = s.parent(seg.a);
    let base = part.positions.len() as u32;
    for i in 0..=ALONG {
        let t = i as f32 / ALONG as f32;
        let r = seg.r.0 + (seg.r.1 - seg.r.0) * t;
        // Rounded ends.
        let cap = 1.0 - 0.25 * (1.0 - (2.0 * t - 1.0).abs()).mul_add(-1.0, 1.0).powi(3);
        let c = pa.lerp(pb, t);
        let wb = 0.5 * smoothstep(0.55, 1.0, t);
        let wp = 0.5 * (1.0 - smoothstep(0.0, 0.45, t));
        let mut w = vec![(seg.a, 1.0 - wb - if parent.is_some() { wp } else { 0.0 }), (seg.b, wb)];
        if let Some(p) = parent {
            w.push((p, wp));
        }
        for k in 0..AROUND {
            let a = k as f32 / AROUND as f32 * TAU;
            let d = u * (a.cos() * seg.squash.0) + v * (a.sin() * seg.squash.1);
            let n = u * (a.cos() / seg.squash.0) + v * (a.sin() / seg.squash.1);
            add_vertex(part, c + d * r * cap, n, &w);
        }
    }
    for i in 0..ALONG as u32 {
        for k in 0..AROUND as u32 {
            let k1 = (k + 1) % AROUND as u32;
            let (a, b) = (base + i * AROUND as u32 + k, base + i * AROUND as u32 + k1);
            let (c, d) = (a + AROUND as u32, b + AROUND as u32);
            part.indices.extend_from_slice(&[a, c, b, b, c, d]);
        }
    }
    // End caps (a fan to a centre vertex at each end).
    for (ring, centre, normal, joint) in
        [(0u32, pa - axis * seg.r.0 * 0.6, -axis, seg.a), (ALONG as u32, pb + axis * seg.r.1 * 0.6, axis, seg.a)]
    {
        let wb = if ring == 0 { 0.0 } else { 0.5 };
        let ci = part.positions.len() as u32;
        add_vertex(part, centre, normal, &[(joint, 1.0 - wb), (seg.b, wb)]);
        for k in 0..AROUND as u32 {
            let k1 = (k + 1) % AROUND as u32;
            let (a, b) = (base + ring * AROUND as u32 + k, base + ring * AROUND as u32 + k1);
            if ring == 0 {
                part.indices.extend_from_slice(&[ci, a, b]);
            } else {
                part.indices.extend_from_slice(&[ci, b, a]);
            }
        }
    }
}

fn sphere(part: &mut Part, centre: Vec3, radius: Vec3, joint: usize) {
    const RINGS: usize = 12;
    const AROUND: usize = 18;
    let base = part.positions.len() as u32;
    for i in 0..=RINGS {
        let th = i as f32 / RINGS as f32 * std::f32::consts::PI;
        for k in 0..AROUND {
            let ph = k as f32 / AROUND as f32 * TAU;
            let d = Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin());
            add_vertex(part, centre + d * radius, d / radius, &[(joint, 1.0)]);
        }
    }
    for i in 0..RINGS as u32 {
        for k in 0..AROUND as u32 {
            let k1 = (k + 1) % AROUND as u32;
            let (a, b) = (base + i * AROUND as u32 + k, base + i * AROUND as u32 + k1);
            let (c, d) = (a + AROUND as u32, b + AROUND as u32);
            part.indices.extend_from_slice(&[a, b, c, b, d, c]);
        }
    }
}

fn mesh_parts(s: &Skeleton) -> Vec<(Part, [f32; 4])> {
    let pos = s.rest_positions();
    let j = |n: &str| s.find(n).unwrap_or(0);
    let mut segs = vec![
        Segment { a: j("Bip01 Pelvis"), b: j("Bip01 Spine"), r: (0.14, 0.135), squash: (1.0, 0.7), material: 2 },
        Segment { a: j("Bip01 Spine"), b: j("Bip01 Spine1"), r: (0.135, 0.14), squash: (1.0, 0.68), material: 1 },
        Segment { a: j("Bip01 Spine1"), b: j("Bip01 Spine2"), r: (0.14, 0.155), squash: (1.0, 0.66), material: 1 },
        Segment { a: j("Bip01 Spine2"), b: j("Bip01 Neck"), r: (0.155, 0.09), squash: (1.0, 0.66), material: 1 },
        Segment { a: j("Bip01 Neck"), b: j("Bip01 Neck1"), r: (0.05, 0.05), squash: (1.0, 1.0), material: 0 },
        Segment { a: j("Bip01 Neck1"), b: j("Bip01 Head"), r: (0.05, 0.05), squash: (1.0, 1.0), material: 0 },
        Segment {
            a: j("Bip01 Ponytail1"),
            b: j("Bip01 Ponytail11"),
            r: (0.035, 0.03),
            squash: (1.0, 1.0),
            material: 2,
        },
        Segment {
            a: j("Bip01 Ponytail11"),
            b: j("Bip01 Ponytail1Nub"),
            r: (0.03, 0.015),
            squash: (1.0, 1.0),
            material: 2,
        },
    ];
    for tag in ["L", "R"] {
        let n = |p: &str| j(&format!("Bip01 {tag} {p}"));
        segs.extend([
            Segment { a: n("Clavicle"), b: n("UpperArm"), r: (0.06, 0.055), squash: (1.0, 1.0), material: 1 },
            Segment { a: n("UpperArm"), b: n("UpArmTwist"), r: (0.055, 0.05), squash: (1.0, 1.0), material: 1 },
            Segment { a: n("UpArmTwist"), b: n("Forearm"), r: (0.05, 0.045), squash: (1.0, 1.0), material: 1 },
            Segment { a: n("Forearm"), b: n("ForeTwist"), r: (0.045, 0.038), squash: (1.0, 1.0), material: 0 },
            Segment { a: n("ForeTwist"), b: n("Hand"), r: (0.038, 0.03), squash: (1.0, 1.0), material: 0 },
            Segment { a: n("Hand"), b: n("Finger2"), r: (0.035, 0.035), squash: (0.45, 1.1), material: 0 },
            Segment { a: n("Thigh"), b: n("Calf"), r: (0.08, 0.055), squash: (1.0, 1.0), material: 2 },
            Segment { a: n("Calf"), b: n("Foot"), r: (0.055, 0.04), squash: (1.0, 1.0), material: 2 },
            Segment { a: n("Foot"), b: n("Toe0"), r: (0.045, 0.04), squash: (1.0, 0.6), material: 2 },
            Segment { a: n("Toe0"), b: n("Toe0Nub"), r: (0.04, 0.035), squash: (1.0, 0.55), material: 2 },
        ]);
        for f in 0..5 {
            let names = [format!("Finger{f}"), format!("Finger{f}1"), format!("Finger{f}2"), format!("Finger{f}Nub")];
            for w in names.windows(2) {
                segs.push(Segment { a: n(&w[0]), b: n(&w[1]), r: (0.01, 0.009), squash: (1.0, 1.0), material: 0 });
            }
        }
    }
    let mut parts: Vec<(Part, [f32; 4])> = [SKIN, SHIRT, TROUSERS]
        .into_iter()
        .map(|c| {
            let p = Part { positions: vec![], normals: vec![], joints: vec![], weights: vec![], indices: vec![] };
            (p, c)
        })
        .collect();
    for seg in &segs {
        tube(&mut parts[seg.material].0, s, &pos, seg);
    }
    let head = j("Bip01 Head");
    let centre = (pos[head] + pos[j("Bip01 HeadNub")]) * 0.5 + Vec3::new(0.0, 0.0, 0.015);
    sphere(&mut parts[0].0, centre, Vec3::new(0.1, 0.125, 0.115), head);
    parts
}

struct Bin {
    data: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Bin {
    fn add(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.data.len().is_multiple_of(4) {
            self.data.push(0);
        }
        let mut v = json!({ "buffer": 0, "byteOffset": self.data.len(), "byteLength": bytes.len() });
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.data.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }

    fn accessor(&mut self, bytes: &[u8], target: Option<u32>, component: u32, count: usize, kind: &str) -> usize {
        let view = self.add(bytes, target);
        self.accessors.push(json!({ "bufferView": view, "componentType": component, "count": count, "type": kind }));
        self.accessors.len() - 1
    }
}

fn f32_bytes(v: impl IntoIterator<Item = f32>) -> Vec<u8> {
    v.into_iter().flat_map(f32::to_le_bytes).collect()
}

/// The demo character as GLB bytes.
///
/// # Panics
/// Never: the rig table above is valid (a unit test checks it).
#[must_use]
#[allow(clippy::expect_used)]
pub fn glb() -> Vec<u8> {
    let raw = raw_skeleton();
    let (skeleton, _) = Skeleton::from_raw(&raw).expect("the demo rig is valid");
    let n = skeleton.len();
    let mut bin = Bin { data: Vec::new(), views: Vec::new(), accessors: Vec::new() };
    let model = skeleton.rest_model();
    let ibm =
        bin.accessor(&f32_bytes(model.iter().flat_map(|m: &Mat4| m.inverse().to_cols_array())), None, 5126, n, "MAT4");
    let mut primitives = Vec::new();
    let mut materials = Vec::new();
    for (i, (part, colour)) in mesh_parts(&skeleton).into_iter().enumerate() {
        let count = part.positions.len();
        let lo = part.positions.iter().fold([f32::MAX; 3], |a, p| [a[0].min(p[0]), a[1].min(p[1]), a[2].min(p[2])]);
        let hi = part.positions.iter().fold([f32::MIN; 3], |a, p| [a[0].max(p[0]), a[1].max(p[1]), a[2].max(p[2])]);
        let p = bin.accessor(&f32_bytes(part.positions.iter().flatten().copied()), Some(34962), 5126, count, "VEC3");
        bin.accessors[p]["min"] = json!(lo);
        bin.accessors[p]["max"] = json!(hi);
        let nrm = bin.accessor(&f32_bytes(part.normals.iter().flatten().copied()), Some(34962), 5126, count, "VEC3");
        let jb: Vec<u8> = part.joints.iter().flatten().flat_map(|j| j.to_le_bytes()).collect();
        let jt = bin.accessor(&jb, Some(34962), 5123, count, "VEC4");
        let wt = bin.accessor(&f32_bytes(part.weights.iter().flatten().copied()), Some(34962), 5126, count, "VEC4");
        let ib: Vec<u8> = part.indices.iter().flat_map(|x| x.to_le_bytes()).collect();
        let idx = bin.accessor(&ib, Some(34963), 5125, part.indices.len(), "SCALAR");
        primitives.push(json!({
            "attributes": { "POSITION": p, "NORMAL": nrm, "JOINTS_0": jt, "WEIGHTS_0": wt },
            "indices": idx,
            "material": i,
        }));
        let name = ["skin", "shirt", "trousers"][i];
        materials.push(json!({
            "name": name,
            "pbrMetallicRoughness": { "baseColorFactor": colour, "metallicFactor": 0.0, "roughnessFactor": 0.8 },
        }));
    }
    let mut nodes: Vec<Value> = (0..n)
        .map(|j| {
            let t = skeleton.rest_local()[j].translation;
            let children: Vec<usize> = skeleton.children(j).collect();
            let mut node = json!({ "name": skeleton.name(j), "translation": t.to_array() });
            if !children.is_empty() {
                node["children"] = json!(children);
            }
            node
        })
        .collect();
    nodes.push(json!({ "name": "DemoBody", "mesh": 0, "skin": 0 }));
    while !bin.data.len().is_multiple_of(4) {
        bin.data.push(0);
    }
    let doc = json!({
        "asset": { "version": "2.0", "generator": "Retarget Studio demo character" },
        "scene": 0,
        "scenes": [{ "name": "Demo", "nodes": [0, n] }],
        "nodes": nodes,
        "meshes": [{ "name": "DemoBody", "primitives": primitives }],
        "materials": materials,
        "skins": [{ "name": "Bip01", "joints": (0..n).collect::<Vec<_>>(), "inverseBindMatrices": ibm, "skeleton": 0 }],
        "accessors": bin.accessors,
        "bufferViews": bin.views,
        "buffers": [{ "byteLength": bin.data.len() }],
    });
    let mut json_bytes = doc.to_string().into_bytes();
    while !json_bytes.len().is_multiple_of(4) {
        json_bytes.push(b' ');
    }
    let total = 12 + 8 + json_bytes.len() + 8 + bin.data.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json_bytes);
    out.extend_from_slice(&(bin.data.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin.data);
    out
}

/// The demo character, imported from [`glb`] like any file.
pub fn character() -> Result<Imported, ImportError> {
    io::import(&glb(), Some(Format::Glb), "demo_character", &|_| None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::{HUMANOID, auto_map};

    #[test]
    fn imports_with_mesh_and_maps() {
        let im = character().unwrap();
        assert_eq!(im.skeleton.len(), raw_skeleton().joints.len() + usize::from(im.added_root.is_some()));
        assert_eq!(im.meshes.len(), 1);
        assert!(im.meshes[0].triangle_count() > 5000);
        let r = auto_map(&im.skeleton);
        assert!(r.humanoid, "{:?}", r.reason);
        let name = |b: &str| {
            let g = r.bones.iter().find(|g| HUMANOID[g.bone].name == b).unwrap();
            g.joint.map(|j| im.skeleton.name(j).to_string())
        };
        assert_eq!(name("hips").as_deref(), Some("Bip01 Pelvis"));
        assert_eq!(name("leftUpperLeg").as_deref(), Some("Bip01 L Thigh"));
        assert_eq!(name("rightHand").as_deref(), Some("Bip01 R Hand"));
        assert_eq!(name("leftLowerArm").as_deref(), Some("Bip01 L Forearm"));
        assert_eq!(name("head").as_deref(), Some("Bip01 Head"));
        for b in HUMANOID.iter().filter(|b| b.required) {
            assert!(name(b.name).is_some(), "{} not mapped", b.name);
        }
        // The two toe links per foot leave the toes open: flagged for the artist, with the
        // other toe as the runner-up.
        let ambiguous: Vec<&str> = r.ambiguous().iter().map(|&b| HUMANOID[b].name).collect();
        assert_eq!(ambiguous, ["leftToes", "rightToes"]);
        let toes = r.bones.iter().find(|g| HUMANOID[g.bone].name == "leftToes").unwrap();
        assert_eq!(toes.runner_up.map(|j| im.skeleton.name(j)), Some("Bip01 L Toe1"));
    }
}
