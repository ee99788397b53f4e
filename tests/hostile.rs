//! Acceptance (issue [9], point 1): one test per class of hostile input. Each goes through the
//! real CLI code path and must exit 2 with a message that names the file and the problem,
//! without a panic and without allocating what a lying header asks for.
//!
//! Classes: counts that the file cannot hold (BVH frames, glTF accessors, FBX arrays), nesting
//! beyond any real rig (joint chains, JSON depth), non-finite and absurd values, external glTF
//! resources outside the model's folder, broken mapping files and behavior manifests.

use retarget_app::cli;
use retarget_tests::{rejects, run_cli as run, write_file as write};

/// The process's peak resident memory stayed under 1 GB (Linux; elsewhere not measured). The
/// tests of this file share the process, so this bounds all of them together.
fn assert_bounded_memory() {
    let Ok(status) = std::fs::read_to_string("/proc/self/status") else { return };
    let kb: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or(0);
    assert!(kb < 1 << 20, "peak memory {} MB", kb >> 10);
}

const BVH_HEAD: &str = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n  End Site\n  {\n    OFFSET 0 10 0\n  }\n}\nMOTION\n";

fn gltf(body: &str) -> String {
    format!(r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],{body}}}"#)
}

#[test]
fn counts_the_file_cannot_hold_are_refused_before_allocating() {
    let d = tempfile::tempdir().expect("tempdir");
    // BVH: 40 million frames declared, one present. The reader reserves what the file can hold.
    let bvh = format!("{BVH_HEAD}Frames: 40000000\nFrame Time: 0.01\n0 0 0 0 0 0\n");
    rejects(&write(d.path(), "frames.bvh", bvh.as_bytes()), &["ends after 1 of the 40000000 frames"]);
    let bvh = format!("{BVH_HEAD}Frames: 99999999999\nFrame Time: 0.01\n0 0 0 0 0 0\n");
    rejects(&write(d.path(), "too_many.bvh", bvh.as_bytes()), &["line 12", "more than the"]);
    // glTF: an accessor claiming a billion vectors in an 8-byte buffer.
    let doc = gltf(
        r#""nodes":[{"name":"a"}],"buffers":[{"byteLength":8,"uri":"data:application/octet-stream;base64,AAAAAAAAAAA="}],"bufferViews":[{"buffer":0,"byteLength":8}],"accessors":[{"bufferView":0,"componentType":5126,"count":1000000000,"type":"VEC3"}],"animations":[{"channels":[{"sampler":0,"target":{"node":0,"path":"translation"}}],"samplers":[{"input":0,"output":0}]}]"#,
    );
    rejects(&write(d.path(), "accessor.gltf", doc.as_bytes()), &["accessors[0]"]);
    // FBX: a zlib-compressed array that says it inflates to 2 GB.
    let fbx = fbx_binary(0x0E50_0001, 7400);
    rejects(&write(d.path(), "array.fbx", &fbx), &["declares more data than it can hold"]);
    assert_bounded_memory();
}

#[test]
fn nesting_beyond_any_rig_is_refused_without_recursion() {
    let d = tempfile::tempdir().expect("tempdir");
    // A BVH chain of 70 000 joints (the parser is iterative; the joint limit refuses it).
    let n = 70_000;
    let mut bvh = String::from("HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n");
    for i in 1..n {
        bvh.push_str(&format!("JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"));
    }
    bvh.push_str(&"}\n".repeat(n));
    bvh.push_str("MOTION\nFrames: 0\nFrame Time: 0.033\n");
    rejects(&write(d.path(), "chain.bvh", bvh.as_bytes()), &["70000 joints", "more than the 65536 supported"]);
    // A 2 000-joint chain is within the limits: it loads (no stack overflow) and prints.
    let mut ok = String::from("HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n");
    for i in 1..2000 {
        ok.push_str(&format!("JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"));
    }
    ok.push_str(&"}\n".repeat(2000));
    ok.push_str("MOTION\nFrames: 0\nFrame Time: 0.033\n");
    let p = write(d.path(), "long_chain.bvh", ok.as_bytes());
    let (code, out, err) = run(&["inspect".as_ref(), p.as_os_str()]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("[depth 1999] j1999"), "deep joints say their depth instead of indenting");
    assert!(out.len() < 400_000, "the tree prints in linear size ({} bytes)", out.len());
    // Writing a 20 000-joint chain back out (export) does not recurse either: the test thread's
    // 2 MB stack would overflow long before.
    let mut raw = retarget_core::RawSkeleton::default();
    for i in 0..20_000usize {
        raw.joints.push(retarget_core::skeleton::RawJoint::new(
            format!("j{i}"),
            i.checked_sub(1),
            retarget_core::Transform::from_translation(glam::Vec3::Y * 0.01),
        ));
    }
    let chain = retarget_core::Skeleton::from_raw(&raw).expect("valid").0;
    let text = retarget_core::io::bvh::write(&chain, None, None);
    assert!(text.len() < 20_000 * 400, "linear size: {} bytes", text.len());
    let back = retarget_core::io::bvh::parse(text.as_bytes(), "chain").expect("reads back");
    assert_eq!(back.skeleton.len(), 20_000);
    // glTF: JSON nested 100 000 arrays deep.
    let nest = format!(r#"{{"asset":{{"version":"2.0"}},"extras":{}{}}}"#, "[".repeat(100_000), "]".repeat(100_000));
    rejects(&write(d.path(), "nest.gltf", nest.as_bytes()), &["recursion limit"]);
    // glTF: a node chain of 70 000.
    let nodes: Vec<String> = (0..n).map(|i| format!(r#"{{"name":"n{i}","children":[{}]}}"#, i + 1)).collect();
    let mut nodes = nodes.join(",");
    nodes = nodes.replacen(&format!(r#""children":[{n}]"#), r#""children":[]"#, 1);
    let doc = gltf(&format!(r#""nodes":[{nodes}]"#));
    rejects(&write(d.path(), "chain.gltf", doc.as_bytes()), &["more than the 65536 supported"]);
    assert_bounded_memory();
}

#[test]
fn non_finite_and_absurd_values_are_errors_with_their_place() {
    let d = tempfile::tempdir().expect("tempdir");
    for (name, ft) in [("zero.bvh", "0"), ("negative.bvh", "-0.01"), ("inf.bvh", "inf"), ("nan.bvh", "NaN")] {
        let bvh = format!("{BVH_HEAD}Frames: 1\nFrame Time: {ft}\n0 0 0 0 0 0\n");
        rejects(&write(d.path(), name, bvh.as_bytes()), &["line 13", "Frame Time", "not a positive number"]);
    }
    let bvh = BVH_HEAD.replace("OFFSET 0 10 0", "OFFSET 0 1e39 0") + "Frames: 0\nFrame Time: 0.01\n";
    rejects(&write(d.path(), "offset.bvh", bvh.as_bytes()), &["line 8", "not finite"]);
    let bvh = format!("{BVH_HEAD}Frames: 1\nFrame Time: 0.01\n0 0 0 0 inf 0\n");
    rejects(&write(d.path(), "value.bvh", bvh.as_bytes()), &["line 14", "not finite"]);
    // glTF: a NaN in animation output data (bytes of a float NaN).
    let data = {
        use base64::Engine as _;
        let mut b = Vec::new();
        b.extend_from_slice(&0.0f32.to_le_bytes());
        b.extend_from_slice(&1.0f32.to_le_bytes());
        for v in [0.0f32, 0.0, 0.0, f32::NAN, 0.0, 0.0] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        base64::engine::general_purpose::STANDARD.encode(b)
    };
    let doc = gltf(&format!(
        r#""nodes":[{{"name":"root","children":[1]}},{{"name":"a","translation":[0,1,0]}}],"buffers":[{{"byteLength":32,"uri":"data:application/octet-stream;base64,{data}"}}],"bufferViews":[{{"buffer":0,"byteLength":8}},{{"buffer":0,"byteOffset":8,"byteLength":24}}],"accessors":[{{"bufferView":0,"componentType":5126,"count":2,"type":"SCALAR","min":[0],"max":[1]}},{{"bufferView":1,"componentType":5126,"count":2,"type":"VEC3"}}],"animations":[{{"channels":[{{"sampler":0,"target":{{"node":1,"path":"translation"}}}}],"samplers":[{{"input":0,"output":1}}]}}]"#
    ));
    rejects(&write(d.path(), "nan_anim.gltf", doc.as_bytes()), &["animations[0]", "channels[0]", "not finite"]);
    assert_bounded_memory();
}

#[test]
fn external_gltf_resources_outside_the_models_folder_are_refused() {
    let d = tempfile::tempdir().expect("tempdir");
    // A file the model must never reach, one folder up.
    let secret = d.path().join("secret.bin");
    std::fs::write(&secret, [0u8; 16]).expect("write");
    let models = d.path().join("models");
    std::fs::create_dir_all(&models).expect("dir");
    let cases = [
        ("parent.gltf", "../secret.bin", "steps out of the model's folder"),
        ("nested_parent.gltf", "sub/../../secret.bin", "steps out of the model's folder"),
        ("encoded_parent.gltf", "%2E%2E/secret.bin", "steps out of the model's folder"),
        ("absolute.gltf", &secret.display().to_string(), "absolute path"),
        ("file_scheme.gltf", &format!("file://{}", secret.display()), "URI scheme"),
        ("http.gltf", "http://example.com/secret.bin", "URI scheme"),
        ("drive.gltf", "C:/secret.bin", "names a drive"),
    ];
    for (name, uri, why) in cases {
        let doc = gltf(&format!(r#""nodes":[{{"name":"a"}}],"buffers":[{{"byteLength":16,"uri":"{uri}"}}]"#));
        let p = write(&models, name, doc.as_bytes());
        rejects(&p, &["buffers[0]", "is refused", why]);
    }
    // A plain relative file next to the model is read.
    std::fs::write(models.join("near.bin"), [0u8; 16]).expect("write");
    let doc = gltf(
        r#""nodes":[{"name":"a","children":[1]},{"name":"b","translation":[0,1,0]}],"buffers":[{"byteLength":16,"uri":"near.bin"}]"#,
    );
    let p = write(&models, "near.gltf", doc.as_bytes());
    let (code, _, err) = run(&["inspect".as_ref(), p.as_os_str()]);
    assert_eq!(code, 0, "{err}");
    assert_bounded_memory();
}

#[test]
fn broken_mapping_files_and_manifests_are_named_errors() {
    let d = tempfile::tempdir().expect("tempdir");
    let s = retarget_core::canonical::skeleton();
    let target = write(d.path(), "target.bvh", retarget_core::io::bvh::write(&s, None, None).as_bytes());
    let out = d.path().join("out");
    let report = retarget_core::mapping::auto_map(&s);
    let good =
        retarget_core::mapping::MapFile::new(&s, &retarget_core::mapping::JointMap::from_report(&report)).to_json();
    assert!(good.contains(r#""hips": "hips""#), "{good}");
    let unknown_joint = good.replace(r#""hips": "hips""#, r#""hips": "no such joint""#);
    let unknown_bone = good.replace(r#""hips": "hips""#, r#""tail": "hips""#);
    let maps = [
        ("syntax.map.json", "{ \"version\": 1, \"map\": { \"hips\": ", "line 1"),
        (
            "deep.map.json",
            &format!(r#"{{"version":1,"extra":{}{}}}"#, "[".repeat(10_000), "]".repeat(10_000)),
            "not a mapping file",
        ),
        ("unknown_joint.map.json", &unknown_joint, "no such joint"),
        ("unknown_bone.map.json", &unknown_bone, "tail"),
        ("version.map.json", &good.replace(r#""version": 1"#, r#""version": 99"#), "99"),
    ];
    for (name, text, needle) in maps {
        let m = write(d.path(), name, text.as_bytes());
        let args: Vec<&std::ffi::OsStr> = vec![
            "behaviors".as_ref(),
            "--target".as_ref(),
            target.as_os_str(),
            "--target-map".as_ref(),
            m.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
        ];
        let (code, _, err) = run(&args);
        assert_eq!(code, cli::EXIT_INPUT, "{name}: {err}");
        assert!(err.contains(name) && err.contains(needle), "{name}: {err}");
    }
    let sets = [
        ("syntax.json", "{ \"name\": \"x\", \"clips\": [ { \"name\": ", "line 1"),
        ("escape.json", r#"{"name":"x","clips":[{"name":"a","category":"idle","file":"../../etc/passwd"}]}"#, ".."),
        (
            "rate.json",
            r#"{"name":"x","frameRate":0,"clips":[{"name":"a","category":"idle","synth":{"kind":"idle","duration":3}}]}"#,
            "frameRate",
        ),
        (
            "long.json",
            r#"{"name":"x","clips":[{"name":"a","category":"idle","synth":{"kind":"idle","duration":1e9}}]}"#,
            "duration",
        ),
    ];
    for (name, text, needle) in sets {
        let m = write(d.path(), name, text.as_bytes());
        let args: Vec<&std::ffi::OsStr> = vec![
            "behaviors".as_ref(),
            "--set".as_ref(),
            m.as_os_str(),
            "--target".as_ref(),
            target.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
        ];
        let (code, _, err) = run(&args);
        assert_eq!(code, cli::EXIT_INPUT, "{name}: {err}");
        assert!(err.contains(name) && err.contains(needle), "{name}: {err}");
    }
    assert!(!out.join("summary.json").exists(), "nothing half-runs");
    assert_bounded_memory();
}

/// A minimal binary FBX (header `version`) whose one geometry holds a zlib-compressed `Vertices` array that
/// declares `count` doubles.
fn fbx_binary(count: u32, version: u32) -> Vec<u8> {
    use std::io::Write as _;
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    z.write_all(&[0u8; 64]).expect("zlib");
    let comp = z.finish().expect("zlib");
    let mut array = vec![b'd'];
    for v in [count, 1, comp.len() as u32] {
        array.extend_from_slice(&v.to_le_bytes());
    }
    array.extend_from_slice(&comp);
    let int = |v: i32| [&[b'I'][..], &v.to_le_bytes()].concat();
    let long = |v: i64| [&[b'L'][..], &v.to_le_bytes()].concat();
    let string = |s: &[u8]| [&[b'S'][..], &(s.len() as u32).to_le_bytes(), s].concat();
    let verts = Node("Vertices", vec![array], vec![]);
    let geometry = Node("Geometry", vec![long(1), string(b"Mesh\x00\x01Geometry"), string(b"Mesh")], vec![verts]);
    let header = Node(
        "FBXHeaderExtension",
        vec![],
        vec![Node("FBXHeaderVersion", vec![int(1003)], vec![]), Node("FBXVersion", vec![int(7400)], vec![])],
    );
    let top = [header, Node("Objects", vec![], vec![geometry])];
    let mut out = b"Kaydara FBX Binary  \x00\x1a\x00".to_vec();
    out.extend_from_slice(&version.to_le_bytes());
    for n in &top {
        let b = n.bytes(out.len());
        out.extend_from_slice(&b);
    }
    out.extend_from_slice(&[0u8; 13 + 160]);
    out
}

/// A binary FBX node record: name, properties (encoded), children.
struct Node(&'static str, Vec<Vec<u8>>, Vec<Node>);

impl Node {
    /// The record as it sits at byte `offset` of the file (end offsets are absolute).
    fn bytes(&self, offset: usize) -> Vec<u8> {
        let props: Vec<u8> = self.1.concat();
        let body = offset + 13 + self.0.len() + props.len();
        let mut kids = Vec::new();
        for c in &self.2 {
            let b = c.bytes(body + kids.len());
            kids.extend_from_slice(&b);
        }
        if !self.2.is_empty() {
            kids.extend_from_slice(&[0u8; 13]);
        }
        let mut out = Vec::new();
        for v in [(body + kids.len()) as u32, self.1.len() as u32, props.len() as u32] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.push(self.0.len() as u8);
        out.extend_from_slice(self.0.as_bytes());
        out.extend_from_slice(&props);
        out.extend_from_slice(&kids);
        out
    }
}

/// Inputs the fuzzers found (`fuzz/run.sh`), reduced to what made them fail. The FBX array
/// header asking for 30 GB is in `counts_the_file_cannot_hold_are_refused_before_allocating`.
#[test]
fn fuzzer_findings_stay_fixed() {
    let d = tempfile::tempdir().expect("tempdir");
    // gltf: an animation channel whose target path is misspelt panicked inside the gltf crate.
    let anim = |target: &str| {
        gltf(&format!(
            r#""nodes":[{{"name":"root","children":[1]}},{{"name":"a"}}],"buffers":[{{"byteLength":8,"uri":"data:application/octet-stream;base64,AAAAAAAAgD8="}}],"bufferViews":[{{"buffer":0,"byteLength":8}}],"accessors":[{{"bufferView":0,"componentType":5126,"count":2,"type":"SCALAR","min":[0],"max":[1]}}],"animations":[{{"channels":[{{"sampler":0,"target":{target}}}],"samplers":[{{"input":0,"output":0}}]}}]"#
        ))
    };
    let bad_path = anim(r#"{"node":1,"path":"traeslation"}"#);
    rejects(&write(d.path(), "path.gltf", bad_path.as_bytes()), &["animations[0].channels[0].target.path"]);
    // gltf: a mesh primitive whose POSITION names a missing accessor panicked in the gltf
    // crate's own validation.
    let mesh = gltf(r#""nodes":[{"name":"a","mesh":0}],"meshes":[{"primitives":[{"attributes":{"POSITION":5}}]}]"#);
    rejects(
        &write(d.path(), "mesh.gltf", mesh.as_bytes()),
        &["meshes[0].primitives[0].attributes.POSITION", "index that does not exist"],
    );
    let bad_node = anim(r#"{"node":9,"path":"translation"}"#);
    rejects(
        &write(d.path(), "node.gltf", bad_node.as_bytes()),
        &["animations[0].channels[0].target.node", "index that does not exist"],
    );
    // gltf (meshopt target): 12-byte positions in a view whose byteStride is 4 made the gltf
    // crate's reader assert.
    let narrow = gltf(
        r#""nodes":[{"name":"a","mesh":0}],"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],"buffers":[{"byteLength":36,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA"}],"bufferViews":[{"buffer":0,"byteLength":36,"byteStride":4}],"accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[0,0,0]}]"#,
    );
    rejects(&write(d.path(), "stride.gltf", narrow.as_bytes()), &["accessors[0]", "byteStride is 4"]);
    // gltf: a rotation sampler whose output is unsigned 32-bit integers (glTF allows float or
    // normalised 8- and 16-bit) reached an `unreachable!` in the gltf crate's reader. The
    // channel is left out with a warning; the rest of the file opens.
    let rotation = |component: u32, kind: &str| {
        gltf(&format!(
            r#""nodes":[{{"name":"hips","children":[1]}},{{"name":"spine","translation":[0,0.5,0]}}],"buffers":[{{"byteLength":64,"uri":"data:application/octet-stream;base64,{}"}}],"bufferViews":[{{"buffer":0,"byteLength":8}},{{"buffer":0,"byteLength":24,"byteOffset":8}},{{"buffer":0,"byteLength":32,"byteOffset":32}}],"accessors":[{{"bufferView":0,"componentType":5126,"count":2,"type":"SCALAR","min":[0],"max":[0.5]}},{{"bufferView":1,"componentType":5126,"count":2,"type":"VEC3"}},{{"bufferView":2,"componentType":{component},"count":2,"type":"{kind}"}}],"animations":[{{"name":"turn","channels":[{{"sampler":0,"target":{{"node":0,"path":"translation"}}}},{{"sampler":1,"target":{{"node":1,"path":"rotation"}}}}],"samplers":[{{"input":0,"output":1}},{{"input":0,"output":2}}]}}]"#,
            "AAAAAAAAAD8AAAAAAAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAAAAAAIA/AAAAAIEENT8AAAAAgQQ1Pw=="
        ))
    };
    for (component, kind, label) in [(5125, "VEC4", "U32"), (5126, "VEC3", "Vec3")] {
        let path = write(d.path(), "rotation.gltf", rotation(component, kind).as_bytes());
        let (code, out, err) = run(&["inspect".as_ref(), path.as_os_str()]);
        let text = out + &err;
        assert_eq!(code, 0, "{label}: {text}");
        assert!(
            text.contains("channels[1]") && text.contains(label) && text.contains("channel ignored"),
            "{label}: {text}"
        );
    }
    // gltf: an image in a bufferView without a mimeType (and one with neither a bufferView nor
    // a uri) panicked in the gltf crate's `Image::source`. The first is read (its type guessed
    // from its bytes), the second is left out with a warning or refused, never a panic.
    let image = |images: &str| {
        gltf(&format!(
            r#""nodes":[{{"name":"hips","children":[1]}},{{"name":"spine","translation":[0,0.5,0]}}],"buffers":[{{"byteLength":8,"uri":"data:application/octet-stream;base64,iVBORw0KGgo="}}],"bufferViews":[{{"buffer":0,"byteLength":8}}],"images":{images}"#
        ))
    };
    let path = write(d.path(), "image.gltf", image(r#"[{"bufferView":0}]"#).as_bytes());
    let (code, out, err) = run(&["inspect".as_ref(), path.as_os_str()]);
    assert_eq!(code, 0, "{out}{err}");
    let path = write(d.path(), "image2.gltf", image(r#"[{"bufferView":0},{"name":"nothing"}]"#).as_bytes());
    let (code, out, err) = run(&["inspect".as_ref(), path.as_os_str()]);
    assert!((code == 0 && (out.clone() + &err).contains("images[1]")) || code == 2, "{code}: {out}{err}");
    assert_bounded_memory();
}

#[test]
fn old_and_unreadable_fbx_files_say_so() {
    let d = tempfile::tempdir().expect("tempdir");
    // Binary FBX whose node records cannot be read: an FBX 5 header says the file is too old,
    // a current one that it is corrupt or encrypted.
    let scrambled = |version: u32| {
        let mut b = b"Kaydara FBX Binary  \x00\x1a\x00".to_vec();
        b.extend_from_slice(&version.to_le_bytes());
        b.extend((0..4000u32).map(|i| (i.wrapping_mul(37).wrapping_add(11) % 256) as u8));
        b
    };
    rejects(&write(d.path(), "v5.fbx", &scrambled(5000)), &["FBX version 5.0 (5000) is older than the FBX 6.1"]);
    rejects(&write(d.path(), "scrambled.fbx", &scrambled(7400)), &["FBX 7.4 data is corrupt or encrypted"]);
    // An FBX 5 file that does parse but holds no skeleton is refused for that.
    rejects(&write(d.path(), "v5_no_skeleton.fbx", &fbx_binary(8, 5000)), &["no skeleton"]);
    assert_bounded_memory();
}
