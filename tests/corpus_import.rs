//! Acceptance (issue 1): every corpus file loads, joint counts and labelled names match, and the
//! rest pose of skinned files matches the one the labels measured from inverse bind matrices.

use retarget_core::io::RestSource;
use retarget_tests::{corpus, files_with, labelled_names, labels, load};
use serde_json::Value;

#[test]
fn every_bvh_loads_with_labelled_joints() {
    let Some(c) = corpus("every_bvh_loads_with_labelled_joints") else { return };
    let mut checked = 0;
    for dir in ["bvh", "paired"] {
        for f in files_with(&c.join(dir), &["bvh"]) {
            let im = load(&f);
            let l = labels(&f);
            if let Some(n) = l.pointer("/stats/joints").and_then(Value::as_u64) {
                assert_eq!(im.skeleton.len() as u64, n, "{}: joint count", f.display());
            }
            if let Some(frames) = l.pointer("/stats/frames").and_then(Value::as_u64) {
                assert_eq!(im.clips[0].frame_count() as u64, frames, "{}: frame count", f.display());
            }
            for name in labelled_names(&l) {
                assert!(im.skeleton.find(&name).is_some(), "{}: labelled joint {name:?} missing", f.display());
            }
            checked += 1;
        }
    }
    println!("{checked} BVH files loaded");
    assert!(checked >= 27, "expected the whole BVH corpus, found {checked}");
}

#[test]
fn every_gltf_vrm_loads_with_labelled_joints() {
    let Some(c) = corpus("every_gltf_vrm_loads_with_labelled_joints") else { return };
    let files = files_with(&c.join("models"), &["gltf", "glb", "vrm", "vrma"]);
    assert!(files.len() >= 12, "expected the model corpus, found {}", files.len());
    for f in &files {
        let im = load(f);
        let l = labels(f);
        if let Some(n) = l.pointer("/verify/jointCount").and_then(Value::as_u64) {
            // A skin whose joints form several trees gets their common parent node as root.
            let extra = u64::from(im.added_root.is_some());
            assert_eq!(im.skeleton.len() as u64, n + extra, "{}: joint count", f.display());
        }
        for name in labelled_names(&l) {
            assert!(im.skeleton.find(&name).is_some(), "{}: labelled joint {name:?} missing", f.display());
        }
        if let Some(tris) = l.pointer("/verify/triangles").and_then(Value::as_u64) {
            let ours: usize = im.meshes.iter().map(|m| m.triangle_count()).sum();
            assert_eq!(ours as u64, tris, "{}: triangles", f.display());
        }
        println!("{}: {} joints, {} meshes, {} clips", f.display(), im.skeleton.len(), im.meshes.len(), im.clips.len());
    }
}

#[test]
fn vrm_humanoid_tables_are_exposed() {
    let Some(c) = corpus("vrm_humanoid_tables_are_exposed") else { return };
    for f in files_with(&c.join("models"), &["vrm", "vrma"]) {
        let im = load(&f);
        let table = im.humanoid.as_ref().unwrap_or_else(|| panic!("{}: no humanoid table", f.display()));
        let l = labels(&f);
        // The file's own table (copied into the labels, except where the labels say otherwise).
        let file_table =
            l.get("fileHumanoid").and_then(Value::as_object).or_else(|| l.get("map").and_then(Value::as_object));
        let Some(expected) = file_table else { continue };
        let mut agree = 0;
        for (bone, joint) in expected {
            let Some(joint) = joint.as_str() else { continue };
            if table.joint(bone) == Some(joint) {
                agree += 1;
            }
        }
        let share = agree as f32 / expected.len().max(1) as f32;
        println!(
            "{}: {} table, {} bones, {:.0}% agree with the labels",
            f.display(),
            table.source,
            table.bones.len(),
            share * 100.0
        );
        assert!(share >= 0.9, "{}: only {agree}/{} bones agree", f.display(), expected.len());
    }
}

#[test]
fn rest_pose_matches_bind_pose_labels() {
    let Some(c) = corpus("rest_pose_matches_bind_pose_labels") else { return };
    let mut checked = 0;
    for f in files_with(&c.join("models"), &["gltf", "glb", "vrm", "vrma"]) {
        let l = labels(&f);
        let Some(kind) = l.pointer("/verify/restPoseBind").and_then(Value::as_str) else { continue };
        if !matches!(kind, "T-pose" | "A-pose") {
            continue;
        }
        let im = load(&f);
        let rp = im.rest_pose();
        assert_eq!(rp.kind.label(), kind, "{}: rest pose kind", f.display());
        if let Some(angle) = l.pointer("/verify/armAngleBelowHorizontalDeg/bind").and_then(Value::as_f64) {
            let ours = rp.arm_angle_below_horizontal.expect("arms found") as f64;
            assert!((ours - angle).abs() < 6.0, "{}: arm angle {ours:.1} vs labelled {angle:.1}", f.display());
        }
        let node_kind = l.pointer("/verify/restPoseNodeTRS").and_then(Value::as_str).unwrap_or("");
        if node_kind != kind {
            // The node transforms hold another pose: the bind pose must have been used.
            assert_eq!(im.rest.source, RestSource::InverseBindMatrices, "{}", f.display());
        }
        println!(
            "{}: {} ({:?}), source {:?}",
            f.display(),
            rp.kind.label(),
            rp.arm_angle_below_horizontal,
            im.rest.source
        );
        checked += 1;
    }
    assert!(checked >= 8, "expected at least 8 labelled bind poses, found {checked}");
}

#[test]
fn detected_units_and_axes_follow_the_index() {
    let Some(c) = corpus("detected_units_and_axes_follow_the_index") else { return };
    // Facts stated in the corpus INDEX/labels for files with unusual axes or units.
    let cases = [
        ("bvh/animdrawings_fair1_zup_walk.bvh", "+z", None),
        ("bvh/makehuman_default_173_zup_tpose.bvh", "+z", Some("dm")),
        ("bvh/makehuman_legacy_game_rig_walk.bvh", "+z", Some("dm")),
        ("bvh/pymo_emotional_8walk_inches.bvh", "+y", Some("in")),
        ("bvh/cmu_cgspeed_metres_pfnn.bvh", "+y", Some("m")),
        ("bvh/mixamo_prefix_freebvh.bvh", "+y", Some("cm")),
        ("bvh/bandai_namco_walk_normal.bvh", "+y", Some("cm")),
        ("bvh/lafan1_walk1_subject1_first5.bvh", "+y", Some("cm")),
        ("bvh/max_character_studio_csbvh.bvh", "+y", Some("in")),
        ("bvh/unity_humanbodybones_shadermotion.bvh", "+y", Some("m")),
    ];
    for (file, up, unit) in cases {
        let im = load(&c.join(file));
        assert_eq!(im.frame.up.label(), up, "{file}: up");
        if let Some(u) = unit {
            assert_eq!(im.frame.unit, u, "{file}: unit");
        }
    }
    // Every humanoid BVH is detected upright with a plausible human height in metres.
    for f in files_with(&c.join("bvh"), &["bvh"]) {
        if labels(&f).get("humanoid").and_then(Value::as_bool) != Some(true) {
            continue;
        }
        let im = load(&f);
        let h = im.frame.height * im.frame.metres_per_unit;
        assert!((1.0..2.7).contains(&h), "{}: height {h:.2} m", f.display());
    }
}

/// The JSON and binary chunks of a GLB.
fn glb_chunks(bytes: &[u8]) -> (Value, Vec<u8>) {
    let word = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes")) as usize;
    let json_len = word(12);
    let json: Value = serde_json::from_slice(&bytes[20..20 + json_len]).expect("GLB JSON");
    let bin_at = 20 + json_len;
    let bin = bytes[bin_at + 8..bin_at + 8 + word(bin_at)].to_vec();
    (json, bin)
}

/// A GLB from a JSON document and a binary chunk (both padded to four bytes).
fn glb_bytes(json: &Value, mut bin: Vec<u8>) -> Vec<u8> {
    let mut j = serde_json::to_vec(json).expect("JSON");
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let mut out = b"glTF".to_vec();
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&((12 + 8 + j.len() + 8 + bin.len()) as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

#[test]
fn an_avatar_with_zero_filled_arkit_morph_targets_opens() {
    // Ready Player Me's ARKit avatars keep blendshapes the template does not use as accessors
    // without a bufferView: valid glTF (zero-filled), which must open. Built here from a corpus
    // avatar: every primitive of every skinned mesh gets ARKit-named morph targets whose
    // accessors have no bufferView, one of them sparse (a single vertex moved).
    let Some(c) = corpus("an_avatar_with_zero_filled_arkit_morph_targets_opens") else { return };
    let src = c.join("models/mixamo-xbot__Xbot.glb");
    let original = load(&src);
    let (mut json, mut bin) = glb_chunks(&std::fs::read(&src).expect("read"));
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    // One sparse index (u32 0) and its value, in a new buffer view each.
    let (index_at, value_at) = (bin.len(), bin.len() + 4);
    bin.extend_from_slice(&0u32.to_le_bytes());
    for v in [0.0f32, 0.01, 0.0] {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    json["buffers"][0]["byteLength"] = bin.len().into();
    let views = json["bufferViews"].as_array_mut().expect("bufferViews");
    views.push(serde_json::json!({"buffer": 0, "byteOffset": index_at, "byteLength": 4}));
    views.push(serde_json::json!({"buffer": 0, "byteOffset": value_at, "byteLength": 12}));
    let (index_view, value_view) = (views.len() - 2, views.len() - 1);
    let names = ["browInnerUp", "jawOpen", "mouthSmileLeft"];
    let mut morphed = 0;
    let meshes = json["meshes"].as_array().expect("meshes").len();
    for m in 0..meshes {
        let prims = json["meshes"][m]["primitives"].as_array().map_or(0, Vec::len);
        for p in 0..prims {
            let pos = json["meshes"][m]["primitives"][p]["attributes"]["POSITION"].as_u64().expect("POSITION");
            let count = json["accessors"][pos as usize]["count"].clone();
            let accessors = json["accessors"].as_array_mut().expect("accessors");
            let mut targets = Vec::new();
            for (k, _) in names.iter().enumerate() {
                let mut a = serde_json::json!({"componentType": 5126, "count": count, "type": "VEC3"});
                if k == 1 {
                    a["sparse"] = serde_json::json!({"count": 1,
                        "indices": {"bufferView": index_view, "componentType": 5125},
                        "values": {"bufferView": value_view}});
                    a["min"] = serde_json::json!([0.0, 0.0, 0.0]);
                    a["max"] = serde_json::json!([0.0, 0.01, 0.0]);
                } else {
                    a["min"] = serde_json::json!([0.0, 0.0, 0.0]);
                    a["max"] = serde_json::json!([0.0, 0.0, 0.0]);
                }
                accessors.push(a);
                targets.push(serde_json::json!({"POSITION": accessors.len() - 1}));
            }
            json["meshes"][m]["primitives"][p]["targets"] = targets.into();
            morphed += 1;
        }
        json["meshes"][m]["weights"] = serde_json::json!([0.0, 0.0, 0.0]);
        json["meshes"][m]["extras"] = serde_json::json!({"targetNames": names});
    }
    assert!(morphed > 0);
    let dir = tempfile::tempdir().expect("tempdir");
    let file = retarget_tests::write_file(dir.path(), "arkit_avatar.glb", &glb_bytes(&json, bin));
    // The Khronos validator agrees the file is valid glTF ...
    if let retarget_tests::Validation::Report(errors, report) = retarget_tests::validate_gltf(&file) {
        assert_eq!(errors, 0, "{report}");
    }
    // ... and it opens as the avatar it was made from, skinned meshes and all.
    let im = load(&file);
    assert_eq!(im.skeleton.len(), original.skeleton.len());
    assert_eq!(im.meshes.len(), original.meshes.len());
    let tris = |im: &retarget_core::Imported| im.meshes.iter().map(|m| m.triangle_count()).sum::<usize>();
    assert_eq!(tris(&im), tris(&original));
    let (code, out, err) = retarget_tests::run_cli(&["inspect".as_ref(), file.as_os_str()]);
    assert_eq!(code, 0, "inspect: {out}{err}");
}
