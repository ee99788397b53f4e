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
    let (json, bin) = retarget_core::io::gltf::glb_chunks(bytes).expect("a GLB");
    (serde_json::from_slice(&json).expect("GLB JSON"), bin.unwrap_or_default())
}

/// A GLB from a JSON document and a binary chunk.
fn glb_bytes(json: &Value, bin: Vec<u8>) -> Vec<u8> {
    retarget_core::io::gltf::glb(serde_json::to_vec(json).expect("JSON"), bin).expect("GLB")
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
    retarget_tests::keep(&file);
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
    // inspect describes the blend shapes it read.
    assert!(out.contains("Morphs:") && out.contains("jawOpen") && out.contains("mouthSmileLeft"), "{out}");
}

/// Model-space bounding box `(min, max)` of points.
fn bbox(points: impl IntoIterator<Item = glam::Vec3>) -> (glam::Vec3, glam::Vec3) {
    points.into_iter().fold((glam::Vec3::splat(f32::INFINITY), glam::Vec3::splat(f32::NEG_INFINITY)), |(lo, hi), p| {
        (lo.min(p), hi.max(p))
    })
}

/// Every skinned vertex placed by linear blend skinning in the rest pose (the skeleton's rest
/// model matrices times each joint's inverse bind matrix), as the renderer draws it.
fn skinned_rest_positions(im: &retarget_core::Imported) -> Vec<glam::Vec3> {
    use retarget_core::io::gltf::MeshKind;
    let rest = im.skeleton.rest_model();
    let mut out = Vec::new();
    for mesh in &im.meshes {
        let MeshKind::Skinned { skin } = mesh.kind else { continue };
        let skin = &im.skins[skin];
        let mut ibm = vec![glam::Mat4::IDENTITY; im.skeleton.len()];
        for (slot, &j) in skin.joints.iter().enumerate() {
            ibm[j] = skin.inverse_bind[slot];
        }
        for p in &mesh.primitives {
            let (Some(js), Some(ws)) = (&p.joints, &p.weights) else { continue };
            for ((v, j), w) in p.positions.iter().zip(js).zip(ws) {
                let m: glam::Mat4 = (0..4).map(|k| (rest[j[k] as usize] * ibm[j[k] as usize]) * w[k]).sum();
                out.push(m.transform_point3(glam::Vec3::from(*v)));
            }
        }
    }
    out
}

fn triangles(im: &retarget_core::Imported) -> u64 {
    im.meshes.iter().map(|m| m.triangle_count() as u64).sum()
}

/// The GLB's JSON names `ext` among the extensions it uses.
fn uses_extension(file: &std::path::Path, ext: &str) -> bool {
    let (json, _) = glb_chunks(&std::fs::read(file).expect("read"));
    json["extensionsUsed"].as_array().is_some_and(|a| a.iter().any(|e| e.as_str() == Some(ext)))
}

/// Union of the `min`/`max` the file declares for its POSITION accessors (mesh space).
fn declared_position_bounds(file: &std::path::Path) -> (glam::Vec3, glam::Vec3) {
    let (json, _) = glb_chunks(&std::fs::read(file).expect("read"));
    let v3 = |v: &Value| {
        glam::Vec3::from_slice(
            &v.as_array().expect("min/max").iter().map(|x| x.as_f64().expect("number") as f32).collect::<Vec<_>>(),
        )
    };
    let mut corners = Vec::new();
    for mesh in json["meshes"].as_array().expect("meshes") {
        for prim in mesh["primitives"].as_array().expect("primitives") {
            let acc = &json["accessors"][prim["attributes"]["POSITION"].as_u64().expect("POSITION") as usize];
            corners.push(v3(&acc["min"]));
            corners.push(v3(&acc["max"]));
        }
    }
    bbox(corners)
}

#[test]
fn draco_characters_open_with_labelled_triangles_joints_and_mesh() {
    // Draco-compressed characters (glTF-Transform's Ready Player Me avatars, two with WebP
    // textures, and Blender's morph-only Flamingo without a skeleton) open with the triangles
    // and joints their labels count, and vertices where the file says they are.
    let Some(c) = corpus("draco_characters_open_with_labelled_triangles_joints_and_mesh") else { return };
    let files: Vec<_> = files_with(&c.join("characters"), &["glb"])
        .into_iter()
        .filter(|f| uses_extension(f, "KHR_draco_mesh_compression"))
        .collect();
    assert!(files.len() >= 4, "expected the Draco characters, found {}", files.len());
    for f in &files {
        let im = load(f);
        let l = labels(f);
        let name = f.display();
        assert_eq!(Some(triangles(&im)), l.pointer("/verify/triangles").and_then(Value::as_u64), "{name}: triangles");
        let joints = l.pointer("/verify/jointCount").and_then(Value::as_u64).expect("jointCount");
        assert_eq!(im.skeleton.len() as u64, joints + u64::from(im.added_root.is_some()), "{name}: joints");
        for j in labelled_names(&l) {
            assert!(im.skeleton.find(&j).is_some(), "{name}: labelled joint {j:?} missing");
        }
        // Decoded positions fill the box the file declares for them (Draco quantizes: 1%).
        let positions: Vec<glam::Vec3> = im
            .meshes
            .iter()
            .flat_map(|m| &m.primitives)
            .flat_map(|p| &p.positions)
            .map(|v| glam::Vec3::from(*v))
            .collect();
        assert!(positions.iter().all(|p| p.is_finite()), "{name}: finite positions");
        let (lo, hi) = bbox(positions.iter().copied());
        let (want_lo, want_hi) = declared_position_bounds(f);
        let tol = 0.01 * (want_hi - want_lo).max_element();
        assert!(
            lo.abs_diff_eq(want_lo, tol) && hi.abs_diff_eq(want_hi, tol),
            "{name}: {lo}..{hi} vs {want_lo}..{want_hi}"
        );
        // A skinned character's mesh stands around its skeleton: as tall within 20%, and its
        // joints inside (with a margin) the mesh's box.
        let skinned = skinned_rest_positions(&im);
        if joints > 0 {
            assert!(!skinned.is_empty(), "{name}: skinned vertices");
            let (mlo, mhi) = bbox(skinned);
            let (jlo, jhi) = bbox(im.skeleton.rest_positions());
            let (mesh_h, skel_h) = (mhi.y - mlo.y, jhi.y - jlo.y);
            assert!((mesh_h - skel_h).abs() <= 0.2 * skel_h, "{name}: mesh height {mesh_h} vs skeleton {skel_h}");
            let margin = glam::Vec3::splat(0.1 * skel_h);
            assert!(
                jlo.cmpge(mlo - margin).all() && jhi.cmple(mhi + margin).all(),
                "{name}: joints {jlo}..{jhi} outside mesh {mlo}..{mhi}"
            );
        }
        // Written back (as `retarget transfer` does), it is valid, uncompressed glTF.
        let glb = retarget_core::io::gltf::export_glb(&im, &[]).expect("export");
        let (json, _) = glb_chunks(&glb);
        assert!(!json.to_string().contains("KHR_draco_mesh_compression"), "{name}: exported GLB still compressed");
        let dir = tempfile::tempdir().expect("tempdir");
        let written = retarget_tests::write_file(dir.path(), "written.glb", &glb);
        if let retarget_tests::Validation::Report(errors, report) = retarget_tests::validate_gltf(&written) {
            assert_eq!(errors, 0, "{name}: {report}");
        }
        // WebP textures are kept and decode (the app draws them).
        if uses_extension(f, "EXT_texture_webp") {
            let used: Vec<usize> =
                im.meshes.iter().flat_map(|m| &m.primitives).filter_map(|p| p.base_color_texture).collect();
            assert!(!used.is_empty(), "{name}: no textured primitive");
            for t in used {
                let tex = &im.textures[t];
                assert_eq!(tex.mime, "image/webp", "{name}: {}", tex.name);
                assert!(image::load_from_memory(&tex.bytes).is_ok(), "{name}: {} does not decode", tex.name);
            }
        }
        println!("{name}: {} joints, {} triangles, {} meshes", im.skeleton.len(), triangles(&im), im.meshes.len());
    }
}

/// gltfpack from the validator's npm folder; `None` (after printing "skipped") when it is not
/// installed outside CI.
///
/// # Panics
/// In CI (`CI` set) when gltfpack is missing.
fn gltfpack(test: &str) -> Option<std::path::PathBuf> {
    let bin = retarget_tests::repo_root().join("tools/gltf-validator/node_modules/.bin/gltfpack");
    if bin.is_file() {
        return Some(bin);
    }
    let why = "gltfpack is not installed (run `npm ci --prefix tools/gltf-validator`)";
    assert!(std::env::var_os("CI").is_none(), "{test}: {why}");
    use std::io::Write as _;
    let _ = writeln!(std::io::stderr(), "skipped {test}: {why}");
    None
}

#[test]
fn gltfpack_output_opens_like_its_source() {
    // gltfpack (meshoptimizer's glTF packer) writes KHR_mesh_quantization (16-bit positions,
    // 8-bit normals, dequantized through the node and the inverse bind matrices) by default,
    // and EXT_meshopt_compression on top with -c and -cc. Each output opens as its source:
    // the same joints at the same rest positions, the same triangles, the same skinned mesh.
    let Some(c) = corpus("gltfpack_output_opens_like_its_source") else { return };
    let Some(gltfpack) = gltfpack("gltfpack_output_opens_like_its_source") else { return };
    let dir = tempfile::tempdir().expect("tempdir");
    for model in ["mixamo-xbot__Xbot.glb", "threejs-soldier__Soldier.glb"] {
        let src = c.join("models").join(model);
        let original = load(&src);
        let (slo, shi) = bbox(skinned_rest_positions(&original));
        let height = (shi - slo).max_element();
        for (flags, compressed) in [(&[][..], false), (&["-c"][..], true), (&["-cc"][..], true)] {
            let out = dir.path().join(format!("{model}{}.glb", flags.join("")));
            // Keep named nodes and materials and extras: the skeleton must survive as it is.
            let status = std::process::Command::new(&gltfpack)
                .args(["-i".as_ref(), src.as_os_str(), "-o".as_ref(), out.as_os_str()])
                .args(["-kn", "-km", "-ke"])
                .args(flags)
                .output()
                .expect("run gltfpack");
            assert!(status.status.success(), "gltfpack {flags:?}: {}", String::from_utf8_lossy(&status.stderr));
            retarget_tests::keep(&out);
            let what = format!("{model} {flags:?}");
            assert!(uses_extension(&out, "KHR_mesh_quantization"), "{what}: not quantized");
            assert_eq!(uses_extension(&out, "EXT_meshopt_compression"), compressed, "{what}: meshopt");
            let im = load(&out);
            let sorted = |im: &retarget_core::Imported| {
                let mut n = im.skeleton.names().to_vec();
                n.sort();
                n
            };
            assert_eq!(sorted(&im), sorted(&original), "{what}: joint names");
            let (ours, theirs) = (im.skeleton.rest_positions(), original.skeleton.rest_positions());
            for (j, name) in original.skeleton.names().iter().enumerate() {
                let k = im.skeleton.find(name).expect("names compared above");
                let (a, b) = (ours[k], theirs[j]);
                assert!(a.abs_diff_eq(b, 1e-3 * height), "{what}: {name} at {a} instead of {b}");
            }
            assert_eq!(triangles(&im), triangles(&original), "{what}: triangles");
            let (lo, hi) = bbox(skinned_rest_positions(&im));
            let tol = 0.01 * height;
            assert!(lo.abs_diff_eq(slo, tol) && hi.abs_diff_eq(shi, tol), "{what}: skinned {lo}..{hi} vs {slo}..{shi}");
            // Written back, it is valid glTF without the compression.
            let glb = retarget_core::io::gltf::export_glb(&im, &[]).expect("export");
            let (json, _) = glb_chunks(&glb);
            assert!(!json.to_string().contains("EXT_meshopt_compression"), "{what}: exported GLB still compressed");
            let written = retarget_tests::write_file(dir.path(), "written.glb", &glb);
            if let retarget_tests::Validation::Report(errors, report) = retarget_tests::validate_gltf(&written) {
                assert_eq!(errors, 0, "{what}: {report}");
            }
            let off = (lo - slo).abs().max((hi - shi).abs()).max_element() / height;
            println!(
                "{what}: {} joints, {} triangles, skinned box {lo}..{hi} ({:.4}% of the height off the source's)",
                im.skeleton.len(),
                triangles(&im),
                off * 100.0
            );
        }
    }
}
