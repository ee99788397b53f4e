//! Acceptance (issue 1): malformed inputs give exit code 2 and a message that names the file
//! and the problem, through the real CLI code path, and never panic.

use std::path::Path;

use retarget_app::cli;
use retarget_tests::{rejects, run_cli as run, write_file as write};

const BVH: &str = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n  JOINT Spine\n  {\n    OFFSET 0 10 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    End Site\n    {\n      OFFSET 0 10 0\n    }\n  }\n}\nMOTION\nFrames: 3\nFrame Time: 0.0333333\n0 90 0 0 0 0 1 2 3\n0 90 1 0 0 0 1 2 3\n0 90 2 0 0 0 1 2 3\n";

#[test]
fn good_bvh_is_accepted() {
    let d = tempfile::tempdir().expect("tempdir");
    let p = write(d.path(), "good.bvh", BVH.as_bytes());
    let (code, out, err) = run(&["inspect".as_ref(), p.as_os_str()]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("Joints:    2"), "{out}");
}

#[test]
fn truncated_bvh() {
    let d = tempfile::tempdir().expect("tempdir");
    // Cut after a whole frame, and in the middle of a frame.
    let last_line = BVH.trim_end().rfind('\n').expect("lines") + 1;
    rejects(&write(d.path(), "truncated.bvh", &BVH.as_bytes()[..last_line]), &["ends after 2 of the 3 frames"]);
    rejects(
        &write(d.path(), "cut.bvh", &BVH.as_bytes()[..last_line + 7]),
        &["line 21", "frame 3 has 3 numbers, expected 9"],
    );
    let header_only = &BVH[..BVH.find("  JOINT").expect("joint")];
    rejects(&write(d.path(), "cut_in_hierarchy.bvh", header_only.as_bytes()), &["ends inside the HIERARCHY"]);
}

#[test]
fn wrong_channel_counts() {
    let d = tempfile::tempdir().expect("tempdir");
    let bad_decl = BVH.replace("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 4 Zrotation Xrotation Yrotation");
    rejects(&write(d.path(), "channels.bvh", bad_decl.as_bytes()), &["line 9", "CHANNELS says 4 channels but lists 3"]);
    let short_row = BVH.replace("0 90 1 0 0 0 1 2 3", "0 90 1 0 0 0 1 2");
    rejects(&write(d.path(), "short_row.bvh", short_row.as_bytes()), &["line 20", "frame 2 has 8 numbers, expected 9"]);
    let long_row = BVH.replace("0 90 1 0 0 0 1 2 3", "0 90 1 0 0 0 1 2 3 4");
    rejects(&write(d.path(), "long_row.bvh", long_row.as_bytes()), &["line 20", "more than the 9 numbers"]);
}

#[test]
fn nan_values() {
    let d = tempfile::tempdir().expect("tempdir");
    let nan_motion = BVH.replace("0 90 2 0 0 0 1 2 3", "0 90 2 0 nan 0 1 2 3");
    rejects(&write(d.path(), "nan.bvh", nan_motion.as_bytes()), &["line 21", "not finite"]);
    let nan_offset = BVH.replace("OFFSET 0 10 0\n    CHANNELS", "OFFSET 0 NaN 0\n    CHANNELS");
    rejects(&write(d.path(), "nan_offset.bvh", nan_offset.as_bytes()), &["line 8", "OFFSET value NaN is not finite"]);
    let inf = gltf_doc(r#"[{"name":"a","children":[1],"translation":[0,1e39,0]},{"name":"b"}]"#, "");
    // 1e39 does not fit a glTF float: refused where the JSON holds it (line and column).
    rejects(&write(d.path(), "inf.gltf", inf.as_bytes()), &["out of range", "line 1 column"]);
}

/// A minimal glTF with the given nodes and optional skins, scene with node 0.
fn gltf_doc(nodes: &str, skins: &str) -> String {
    let skins = if skins.is_empty() { String::new() } else { format!(r#","skins":{skins}"#) };
    format!(r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":{nodes}{skins}}}"#)
}

#[test]
fn gltf_node_cycle() {
    let d = tempfile::tempdir().expect("tempdir");
    let doc =
        gltf_doc(r#"[{"name":"root","children":[1]},{"name":"a","children":[2]},{"name":"b","children":[1]}]"#, "");
    rejects(&write(d.path(), "cycle.gltf", doc.as_bytes()), &["cycle"]);
    let self_loop = gltf_doc(r#"[{"name":"root","children":[0]}]"#, "");
    rejects(&write(d.path(), "self.gltf", self_loop.as_bytes()), &["nodes[0]"]);
}

#[test]
fn gltf_skin_joint_outside_node_list() {
    let d = tempfile::tempdir().expect("tempdir");
    let doc = gltf_doc(r#"[{"name":"root","children":[1]},{"name":"a"}]"#, r#"[{"joints":[0,1,7]}]"#);
    rejects(&write(d.path(), "skin.gltf", doc.as_bytes()), &["skins[0].joints[2]", "index that does not exist"]);
}

#[test]
fn empty_file() {
    let d = tempfile::tempdir().expect("tempdir");
    for name in ["empty.bvh", "empty.glb", "empty.gltf"] {
        rejects(&write(d.path(), name, b""), &["empty"]);
    }
}

#[test]
fn png_renamed_glb() {
    let d = tempfile::tempdir().expect("tempdir");
    let png = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR\0\0\0\x01\0\0\0\x01\x08\x06\0\0\0\x1f\x15\xc4\x89";
    rejects(&write(d.path(), "picture.glb", png), &["looks like a PNG", "89 50 4E 47"]);
}

#[test]
fn truncated_and_garbage_binaries() {
    let d = tempfile::tempdir().expect("tempdir");
    // A GLB header that promises more than the file holds.
    let mut glb = b"glTF".to_vec();
    glb.extend_from_slice(&2u32.to_le_bytes());
    glb.extend_from_slice(&1000u32.to_le_bytes());
    glb.extend_from_slice(&[0u8; 10]);
    rejects(&write(d.path(), "short.glb", &glb), &["GLB"]);
    // Deterministic pseudo-random bytes.
    let mut x: u32 = 12345;
    let noise: Vec<u8> = (0..4096)
        .map(|_| {
            x = x.wrapping_mul(1_103_515_245).wrapping_add(12345);
            (x >> 16) as u8
        })
        .collect();
    rejects(&write(d.path(), "noise.bvh", &noise), &["not a BVH"]);
    // A buffer view that points past its buffer.
    let doc = r#"{"asset":{"version":"2.0"},"nodes":[{"name":"a"}],"buffers":[{"byteLength":4,"uri":"data:application/octet-stream;base64,AAAAAA=="}],"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":64}]}"#;
    rejects(&write(d.path(), "view.gltf", doc.as_bytes()), &["bufferViews[0]", "outside its buffer"]);
}

#[test]
fn corpus_files_cut_short_are_rejected_without_panic() {
    let Some(c) = retarget_tests::corpus("corpus_files_cut_short_are_rejected_without_panic") else { return };
    let d = tempfile::tempdir().expect("tempdir");
    for f in [
        "bvh/cmu_daz_friendly_02_02_walk.bvh",
        "models/mixamo-xbot__Xbot.glb",
        "models/vrm0-godette__Godette_vrm_v4.vrm",
    ] {
        let bytes = std::fs::read(c.join(f)).expect("corpus file");
        let name = Path::new(f).file_name().and_then(|n| n.to_str()).expect("name");
        for frac in [0.9, 0.5, 0.1] {
            let cut = &bytes[..(bytes.len() as f64 * frac) as usize];
            let (code, _, err) = run(&["inspect".as_ref(), write(d.path(), name, cut).as_os_str()]);
            assert_eq!(code, cli::EXIT_INPUT, "{f} cut to {frac}: {err}");
            assert!(err.contains(name), "{err}");
        }
    }
}

#[test]
fn missing_file_is_an_input_error() {
    let (code, _, err) = run(&["inspect".as_ref(), Path::new("/nonexistent/dir/nothing.bvh").as_os_str()]);
    assert_eq!(code, cli::EXIT_INPUT);
    assert!(err.contains("/nonexistent/dir/nothing.bvh") && err.contains("cannot read"), "{err}");
}

/// A model with no skeleton at all (no skin; its one node holds a mesh, as a morph-animated bird
/// or a static prop): the file opens and is described, and `map` refuses it as a target with
/// exit code 3 and the reason.
#[test]
fn a_model_without_a_skeleton_opens_and_is_refused_as_a_target() {
    // One triangle: 3 VEC3 float positions (36 bytes) and 3 u16 indices (6 bytes, padded to 8).
    let mut bin = Vec::new();
    for v in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        for x in v {
            bin.extend_from_slice(&x.to_le_bytes());
        }
    }
    for i in [0u16, 1, 2, 0] {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    use base64::Engine as _;
    let data = base64::engine::general_purpose::STANDARD.encode(&bin);
    let doc = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
        "nodes":[{{"name":"Prop","mesh":0}}],
        "meshes":[{{"name":"PropMesh","primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],
        "buffers":[{{"byteLength":{},"uri":"data:application/octet-stream;base64,{data}"}}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":6}}],
        "accessors":[
          {{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
          {{"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}}]}}"#,
        bin.len()
    );
    let d = tempfile::tempdir().expect("tempdir");
    let p = write(d.path(), "prop.gltf", doc.as_bytes());
    let (code, out, err) = run(&["inspect".as_ref(), p.as_os_str()]);
    assert_eq!(code, 0, "inspect opens it: {err}");
    assert!(out.contains("1 triangles"), "the mesh is described: {out}");
    assert!(out.contains("no skeleton"), "the warning says there is no skeleton: {out}");
    let (code, out, err) = run(&["map".as_ref(), p.as_os_str()]);
    assert_eq!(code, cli::EXIT_NOT_HUMANOID, "map refuses it: {out} {err}");
    assert!(format!("{out}{err}").contains("no skeleton"), "and says why: {out} {err}");
}
