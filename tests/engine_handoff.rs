//! Acceptance (issue 19, point 1): for every humanoid of `models/` and `characters/`, the map
//! saved by `retarget map --save-as unity` is a YAML HumanTemplate (read here by an independent
//! YAML parser) holding every HumanBodyBones key Unity requires (that the character has, by its
//! labels), each naming a joint of the file;
//! the one saved by `--save-as godot` is a Godot text resource (read here by a few-line reader of
//! the format) of type BoneMap over SkeletonProfileHumanoid, with every bone we mapped; and both
//! read back, through `--target-map`'s reader, to the map they were written from.
//!
//! Point 4: `behaviors --single OUT.glb` writes the character once with every clip of the set as
//! a named animation (its category in `extras`); the file passes the glTF validator and
//! re-imports with every clip by name, each where the per-clip GLB puts it (within 1e-4 of the
//! height, every joint, every frame).
//!
//! Point 2: `retarget vrm` writes every humanoid as a VRM 1.0 avatar that @pixiv/three-vrm loads
//! with the humanoid table equal to our map, in a T-pose facing +Z, passing the glTF validator.
//!
//! Point 3: the default set written as VRMA onto the canonical skeleton plays on a VRM 1.0
//! avatar through @pixiv/three-vrm-animation's `createVRMAnimationClip`, its head, hands and
//! feet within 2 % of the height of where our own transfer onto the avatar puts them, frame by
//! frame. Two things are the reader's own and not the file's, and are taken out: three-vrm
//! scales the hips' travel by the ratio of hips heights where we take strides by the leg length
//! (our hips path is compared at its stride), and it has no foot plants (ours are off here).

use std::path::Path;

use retarget_core::mapping::{self, HUMANOID};
use retarget_tests::{character_files, corpus, in_parallel, labels, load, positions_at, run_cli};
use yaml_rust2::{Yaml, YamlLoader};

/// Unity's `HumanTrait.BoneName`: every human bone a HumanTemplate may name.
const UNITY_BONES: [&str; 55] = [
    "Hips",
    "LeftUpperLeg",
    "RightUpperLeg",
    "LeftLowerLeg",
    "RightLowerLeg",
    "LeftFoot",
    "RightFoot",
    "Spine",
    "Chest",
    "UpperChest",
    "Neck",
    "Head",
    "LeftShoulder",
    "RightShoulder",
    "LeftUpperArm",
    "RightUpperArm",
    "LeftLowerArm",
    "RightLowerArm",
    "LeftHand",
    "RightHand",
    "LeftToes",
    "RightToes",
    "LeftEye",
    "RightEye",
    "Jaw",
    "Left Thumb Proximal",
    "Left Thumb Intermediate",
    "Left Thumb Distal",
    "Left Index Proximal",
    "Left Index Intermediate",
    "Left Index Distal",
    "Left Middle Proximal",
    "Left Middle Intermediate",
    "Left Middle Distal",
    "Left Ring Proximal",
    "Left Ring Intermediate",
    "Left Ring Distal",
    "Left Little Proximal",
    "Left Little Intermediate",
    "Left Little Distal",
    "Right Thumb Proximal",
    "Right Thumb Intermediate",
    "Right Thumb Distal",
    "Right Index Proximal",
    "Right Index Intermediate",
    "Right Index Distal",
    "Right Middle Proximal",
    "Right Middle Intermediate",
    "Right Middle Distal",
    "Right Ring Proximal",
    "Right Ring Intermediate",
    "Right Ring Distal",
    "Right Little Proximal",
    "Right Little Intermediate",
    "Right Little Distal",
];

/// The bones Unity's Avatar requires.
const UNITY_REQUIRED: [&str; 15] = [
    "Hips",
    "Spine",
    "Head",
    "LeftUpperLeg",
    "RightUpperLeg",
    "LeftLowerLeg",
    "RightLowerLeg",
    "LeftFoot",
    "RightFoot",
    "LeftUpperArm",
    "RightUpperArm",
    "LeftLowerArm",
    "RightLowerArm",
    "LeftHand",
    "RightHand",
];

/// Godot 4's `SkeletonProfileHumanoid` bones.
fn godot_profile_bones() -> Vec<String> {
    let mut v: Vec<String> =
        ["Root", "Hips", "Spine", "Chest", "UpperChest", "Neck", "Head", "LeftEye", "RightEye", "Jaw"]
            .map(String::from)
            .into();
    for side in ["Left", "Right"] {
        v.extend(["Shoulder", "UpperArm", "LowerArm", "Hand"].map(|b| format!("{side}{b}")));
        v.extend(["ThumbMetacarpal", "ThumbProximal", "ThumbDistal"].map(|b| format!("{side}{b}")));
        for f in ["Index", "Middle", "Ring", "Little"] {
            v.extend(["Proximal", "Intermediate", "Distal"].map(|s| format!("{side}{f}{s}")));
        }
        v.extend(["UpperLeg", "LowerLeg", "Foot", "Toes"].map(|b| format!("{side}{b}")));
    }
    v
}

/// `key = value` pairs (a section tag's attributes, or its properties).
type Pairs = Vec<(String, String)>;

/// A Godot text resource, read the way the format is written: a `[gd_resource …]` header, then
/// sections `[name key="value" …]` each with `key = value` properties.
struct GodotResource {
    header: Pairs,
    sections: Vec<(String, Pairs, Pairs)>,
}

fn tag_attributes(tag: &str) -> (String, Pairs) {
    let inner = tag.trim().trim_start_matches('[').trim_end_matches(']');
    let (name, rest) = inner.split_once(' ').unwrap_or((inner, ""));
    let mut attrs = Vec::new();
    for part in rest.split_whitespace() {
        let (k, v) = part.split_once('=').expect("key=value in a section tag");
        attrs.push((k.to_string(), v.trim_matches('"').to_string()));
    }
    (name.to_string(), attrs)
}

fn parse_godot(text: &str) -> GodotResource {
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let (name, header) = tag_attributes(lines.next().expect("a header"));
    assert_eq!(name, "gd_resource");
    let mut sections: Vec<(String, Pairs, Pairs)> = Vec::new();
    for l in lines {
        if l.starts_with('[') {
            assert!(l.ends_with(']'), "section tag {l:?}");
            let (n, a) = tag_attributes(l);
            sections.push((n, a, Vec::new()));
        } else {
            let (k, v) = l.split_once(" = ").unwrap_or_else(|| panic!("property line {l:?}"));
            sections.last_mut().expect("a property inside a section").2.push((k.to_string(), v.to_string()));
        }
    }
    GodotResource { header, sections }
}

/// A Godot `&"…"` StringName literal's text.
fn string_name(v: &str) -> String {
    let s = v.strip_prefix("&\"").and_then(|s| s.strip_suffix('"')).unwrap_or_else(|| panic!("StringName {v:?}"));
    s.replace("\\\"", "\"").replace("\\\\", "\\")
}

fn check(file: &Path, dir: &Path) -> Result<(), String> {
    let im = load(file);
    let want = mapping::JointMap::from_report(&mapping::auto_map_imported(&im));
    let stem = file.file_name().and_then(|n| n.to_str()).unwrap_or("x").to_string();
    let joints: std::collections::HashSet<&str> = (0..im.skeleton.len()).map(|j| im.skeleton.name(j)).collect();
    let godot_joints: std::collections::HashSet<String> = joints.iter().map(|j| j.replace([':', '/'], "_")).collect();
    let ht = dir.join(format!("{stem}.ht"));
    let tres = dir.join(format!("{stem}.tres"));
    for (format, out) in [("unity", &ht), ("godot", &tres)] {
        let (code, _, err) =
            run_cli(&["map".as_ref(), file.as_os_str(), "--save-as".as_ref(), format.as_ref(), out.as_os_str()]);
        if code != 0 {
            return Err(format!("{stem}: map --save-as {format} exited {code}: {err}"));
        }
    }
    // Unity: YAML, a HumanTemplate with every required key naming a joint.
    let text = std::fs::read_to_string(&ht).map_err(|e| e.to_string())?;
    let docs = YamlLoader::load_from_str(&text).map_err(|e| format!("{stem}.ht is not YAML: {e}"))?;
    let template = &docs.first().ok_or("no YAML document")?["HumanTemplate"]["m_BoneTemplate"];
    let Yaml::Hash(bones) = template else { return Err(format!("{stem}.ht: no m_BoneTemplate mapping")) };
    for (k, v) in bones {
        let (Some(k), Some(v)) = (k.as_str(), v.as_str()) else { return Err(format!("{stem}.ht: {k:?}: {v:?}")) };
        if !UNITY_BONES.contains(&k) {
            return Err(format!("{stem}.ht: {k:?} is not a Unity human bone"));
        }
        if !joints.contains(v) {
            return Err(format!("{stem}.ht: {k}: {v:?} is not a joint of the file"));
        }
    }
    // A required bone may be absent only where the character has no such joint (the labels
    // leave it unmapped: a robot whose fingers hang off the forearm has no hand).
    let truth = labels(file);
    for r in UNITY_REQUIRED {
        let vrm: String = r[..1].to_lowercase() + &r[1..];
        let has = truth["map"].get(&vrm).is_some_and(|v| !v.is_null());
        if has && template[r].as_str().is_none() {
            return Err(format!("{stem}.ht lacks the required {r}"));
        }
    }
    // Godot: a BoneMap resource over SkeletonProfileHumanoid with every bone we mapped.
    let text = std::fs::read_to_string(&tres).map_err(|e| e.to_string())?;
    let res = parse_godot(&text);
    if !res.header.contains(&("type".into(), "BoneMap".into())) || !res.header.contains(&("format".into(), "3".into()))
    {
        return Err(format!("{stem}.tres header {:?}", res.header));
    }
    let (_, sub_attrs, _) = res.sections.iter().find(|s| s.0 == "sub_resource").ok_or("no sub_resource")?;
    if !sub_attrs.contains(&("type".into(), "SkeletonProfileHumanoid".into())) {
        return Err(format!("{stem}.tres: sub_resource {sub_attrs:?}"));
    }
    let id = &sub_attrs.iter().find(|a| a.0 == "id").ok_or("sub_resource without id")?.1;
    let (_, _, props) = res.sections.iter().find(|s| s.0 == "resource").ok_or("no [resource]")?;
    if !props.contains(&("profile".into(), format!("SubResource(\"{id}\")"))) {
        return Err(format!("{stem}.tres: the profile is not the SkeletonProfileHumanoid"));
    }
    let profile = godot_profile_bones();
    let mut mapped = std::collections::HashMap::new();
    for (k, v) in props.iter().filter(|p| p.0.starts_with("bone_map/")) {
        let bone = &k["bone_map/".len()..];
        if !profile.iter().any(|p| p == bone) {
            return Err(format!("{stem}.tres: {bone:?} is not a SkeletonProfileHumanoid bone"));
        }
        let joint = string_name(v);
        if !joint.is_empty() && !godot_joints.contains(&joint) {
            return Err(format!("{stem}.tres: {bone} = {joint:?} is not a joint as Godot names it"));
        }
        mapped.insert(bone.to_string(), joint);
    }
    for (b, def) in HUMANOID.iter().enumerate() {
        if let Some(j) = want.get(b) {
            let godot_bone: String = def.name[..1].to_uppercase() + &def.name[1..];
            if mapped.get(&godot_bone).map(String::as_str) != Some(&im.skeleton.name(j).replace([':', '/'], "_")) {
                return Err(format!("{stem}.tres: {godot_bone} is {:?}", mapped.get(&godot_bone)));
            }
        }
    }
    // Both read back to the same map.
    for p in [&ht, &tres] {
        let back = retarget_app::job::read_map_file(p, &im).map_err(|e| format!("{}: {e:?}", p.display()))?;
        if back.joints != want.joints {
            return Err(format!("{} reads back to another map", p.display()));
        }
    }
    Ok(())
}

#[test]
fn unity_and_godot_presets_hold_the_map_and_read_back() {
    let Some(c) = corpus("unity_and_godot_presets_hold_the_map_and_read_back") else { return };
    let mut files = character_files(&c);
    files.retain(|f| labels(f).get("humanoid").and_then(serde_json::Value::as_bool) == Some(true));
    assert!(files.len() >= 20, "{} humanoid characters", files.len());
    let dir = tempfile::tempdir().expect("tempdir");
    let failures: Vec<String> =
        in_parallel(&files, |f| check(f, dir.path())).into_iter().filter_map(|(_, r)| r.err()).collect();
    eprintln!("presets: {} humanoid characters, {} failed", files.len(), failures.len());
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn a_preset_that_names_other_joints_is_refused_naming_them() {
    let Some(c) = corpus("a_preset_that_names_other_joints_is_refused_naming_them") else { return };
    let file = c.join("characters/mixamo-fbx-tpose__T-Pose.fbx");
    let im = load(&file);
    let dir = tempfile::tempdir().expect("tempdir");
    let ht = dir.path().join("other.ht");
    std::fs::write(&ht, "HumanTemplate:\n  m_BoneTemplate:\n    Hips: NoSuchJoint\n    Spine: \"mixamorig:Spine\"\n")
        .expect("write");
    let e = retarget_app::job::read_map_file(&ht, &im).expect_err("a joint the skeleton lacks");
    assert!(format!("{e:?}").contains("NoSuchJoint"), "{e:?}");
    let tres = dir.path().join("broken.tres");
    std::fs::write(&tres, "[gd_resource type=\"BoneMap\" format=3]\n[resource]\nbone_map/Hips = &\"x\n")
        .expect("write");
    let e = retarget_app::job::read_map_file(&tres, &im).expect_err("an unterminated string");
    let msg = format!("{e:?}");
    assert!(msg.contains("broken.tres") && msg.contains("line 3"), "{msg}");
}

/// The largest distance between where two clips put the joints, over the first clip's frames.
fn max_apart(
    im_a: &retarget_core::Imported,
    a: &retarget_core::Clip,
    im_b: &retarget_core::Imported,
    b: &retarget_core::Clip,
) -> f32 {
    let mut worst = 0.0f32;
    for f in 0..a.frame_count() {
        let t = a.frame_time(f);
        let (pa, pb) = (positions_at(im_a, a, t), positions_at(im_b, b, t));
        for (x, y) in pa.iter().zip(&pb) {
            worst = worst.max(x.distance(*y));
        }
    }
    worst
}

#[test]
fn one_glb_holds_the_whole_set_as_the_per_clip_files_do() {
    let Some(c) = corpus("one_glb_holds_the_whole_set_as_the_per_clip_files_do") else { return };
    let target = c.join("models/gdquest-mannequiny__mannequiny.glb");
    let dir = tempfile::tempdir().expect("tempdir");
    let one = dir.path().join("library.glb");
    let per_clip = dir.path().join("clips");
    let t = target.as_os_str();
    let (code, _, err) = run_cli(&["behaviors".as_ref(), "--target".as_ref(), t, "--single".as_ref(), one.as_os_str()]);
    assert_eq!(code, 0, "{err}");
    assert!(dir.path().join("library.summary.json").is_file(), "the summary beside the GLB");
    let (code, _, err) = run_cli(&[
        "behaviors".as_ref(),
        "--target".as_ref(),
        t,
        "--format".as_ref(),
        "glb".as_ref(),
        "--out".as_ref(),
        per_clip.as_os_str(),
    ]);
    assert_eq!(code, 0, "{err}");
    if let retarget_tests::Validation::Report(errors, report) = retarget_tests::validate_gltf(&one) {
        assert_eq!(errors, 0, "{report}");
    }
    // The animations' names and categories, as an engine reads the JSON.
    let bytes = std::fs::read(&one).expect("read");
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().expect("chunk length")) as usize;
    let doc: serde_json::Value = serde_json::from_slice(&bytes[20..20 + json_len]).expect("GLB JSON chunk");
    let set = retarget_app::behaviors::load_set(None).expect("the built-in set");
    let anims = doc["animations"].as_array().expect("animations");
    for clip in &set.clips {
        let a = anims.iter().find(|a| a["name"] == clip.name.as_str());
        let a = a.unwrap_or_else(|| panic!("no animation {:?}", clip.name));
        assert_eq!(a["extras"]["category"], serde_json::to_value(clip.category).expect("category"), "{}", clip.name);
    }
    // Re-imported, every clip is where the per-clip file puts it.
    let lib = load(&one);
    let height = {
        let up = lib.frame.up.vector();
        let (lo, hi) = lib
            .skeleton
            .rest_positions()
            .iter()
            .map(|v| v.dot(up))
            .fold((f32::MAX, f32::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
        hi - lo
    };
    for clip in &set.clips {
        let a = lib.clips.iter().find(|k| k.name() == clip.name).unwrap_or_else(|| panic!("{} re-imported", clip.name));
        let file = per_clip.join(format!("{}.glb", retarget_app::behaviors::file_stem(&clip.name)));
        let single = load(&file);
        let b = single.clips.iter().find(|k| k.name() == clip.name).expect("the clip in its own file");
        assert_eq!(a.frame_count(), b.frame_count(), "{}", clip.name);
        let apart = max_apart(&lib, a, &single, b);
        assert!(apart <= 1e-4 * height, "{}: {apart} apart (height {height})", clip.name);
    }
}

/// Runs `tools/three-vrm/check.mjs` on files; `None` when three-vrm is not installed (outside
/// CI only).
fn three_vrm(files: &[std::path::PathBuf]) -> Option<Vec<serde_json::Value>> {
    let dir = retarget_tests::repo_root().join("tools/three-vrm");
    if !dir.join("node_modules/@pixiv/three-vrm").is_dir() {
        assert!(std::env::var_os("CI").is_none(), "three-vrm is not installed (npm ci --prefix tools/three-vrm)");
        eprintln!("skipped: three-vrm is not installed (npm ci --prefix tools/three-vrm)");
        return None;
    }
    let out = std::process::Command::new("node").arg(dir.join("check.mjs")).args(files).output().expect("run node");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("check.mjs output is not JSON ({e}): {}", String::from_utf8_lossy(&out.stderr)));
    v.as_array().cloned()
}

/// The JSON chunk of a GLB.
fn glb_json(path: &Path) -> serde_json::Value {
    let bytes = std::fs::read(path).expect("read");
    let len = u32::from_le_bytes(bytes[12..16].try_into().expect("chunk length")) as usize;
    serde_json::from_slice(&bytes[20..20 + len]).expect("GLB JSON chunk")
}

/// An avatar written, and our map as (bone, joint name) pairs.
type Avatar = (std::path::PathBuf, Vec<(String, String)>);

#[test]
fn vrm_avatars_load_in_three_vrm_with_our_map_in_a_t_pose_facing_z() {
    let Some(c) = corpus("vrm_avatars_load_in_three_vrm_with_our_map_in_a_t_pose_facing_z") else { return };
    let mut files = character_files(&c);
    files.retain(|f| labels(f).get("humanoid").and_then(serde_json::Value::as_bool) == Some(true));
    let dir = tempfile::tempdir().expect("tempdir");
    // Write each avatar; a character without a bone VRM requires is refused, naming it.
    let written: Vec<(usize, Result<Option<Avatar>, String>)> = in_parallel(&files, |f| {
        let im = load(f);
        let map = mapping::JointMap::from_report(&mapping::auto_map_imported(&im));
        let stem = f.file_name().and_then(|n| n.to_str()).unwrap_or("x").to_string();
        let out = dir.path().join(format!("{stem}.vrm"));
        let (code, _, err) = run_cli(&[
            "vrm".as_ref(),
            "--target".as_ref(),
            f.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
            "--meta".as_ref(),
            "title=Test avatar,author=Retarget tests,license=https://creativecommons.org/publicdomain/zero/1.0/"
                .as_ref(),
        ]);
        let missing = map.missing_required();
        if !missing.is_empty() {
            let truth = labels(f);
            let really =
                missing.iter().any(|&b| truth["map"].get(HUMANOID[b].name).is_none_or(serde_json::Value::is_null));
            return if code == 1 && err.contains("VRM 1.0 requires") && really {
                Ok(None)
            } else {
                Err(format!("{stem}: refused ({code}: {err}) though the character has the bones"))
            };
        }
        if code != 0 {
            return Err(format!("{stem}: vrm exited {code}: {err}"));
        }
        if let retarget_tests::Validation::Report(errors, report) = retarget_tests::validate_gltf(&out)
            && errors > 0
        {
            return Err(format!("{stem}: {errors} glTF validator errors: {}", report["issues"]["messages"]));
        }
        // Read back here, the bind pose is the node pose (the T-pose), and nothing new is
        // wrong.
        let back = load(&out);
        // (The frame detector's second opinion on a T-pose with IK bones at the feet may
        // differ from glTF's Y-up; three-vrm's placement below checks the axes.)
        let new: Vec<&String> =
            back.warnings.iter().filter(|w| !im.warnings.contains(w) && !w.contains("geometry suggests")).collect();
        let bind_moved = back.rest.node_vs_bind_degrees.unwrap_or(0.0);
        if back.rest.source != retarget_core::io::RestSource::NodeTransforms || bind_moved > 0.1 || !new.is_empty() {
            return Err(format!(
                "{stem}: re-read with rest {:?} ({bind_moved}° from bind), new warnings {new:?}",
                back.rest.source
            ));
        }
        let ours = (0..HUMANOID.len())
            .filter_map(|b| map.get(b).map(|j| (HUMANOID[b].name.to_string(), im.skeleton.name(j).to_string())))
            .collect();
        Ok(Some((out, ours)))
    });
    let mut failures: Vec<String> = written.iter().filter_map(|(_, r)| r.as_ref().err().cloned()).collect();
    let avatars: Vec<&Avatar> = written.iter().filter_map(|(_, r)| r.as_ref().ok().and_then(Option::as_ref)).collect();
    assert!(avatars.len() >= 20, "{} avatars written:\n{}", avatars.len(), failures.join("\n"));
    let paths: Vec<std::path::PathBuf> = avatars.iter().map(|a| a.0.clone()).collect();
    if let Some(loaded) = three_vrm(&paths) {
        for ((path, ours), r) in avatars.iter().zip(&loaded) {
            let stem = path.file_name().and_then(|n| n.to_str()).unwrap_or("?");
            if let Some(e) = r.get("error") {
                failures.push(format!("{stem}: three-vrm: {e}"));
                continue;
            }
            if r["metaVersion"] != "1" || r["authors"][0] != "Retarget tests" {
                failures.push(format!("{stem}: meta {} {}", r["metaVersion"], r["authors"]));
            }
            // The humanoid table three-vrm built is our map, bone for bone.
            let nodes = glb_json(path)["nodes"].clone();
            let theirs: std::collections::BTreeMap<String, String> = r["bones"]
                .as_object()
                .into_iter()
                .flatten()
                .map(|(b, n)| {
                    (b.clone(), n.as_u64().and_then(|n| nodes[n as usize]["name"].as_str()).unwrap_or("?").to_string())
                })
                .collect();
            let ours: std::collections::BTreeMap<String, String> = ours.iter().cloned().collect();
            if theirs != ours {
                failures.push(format!("{stem}: three-vrm's table {theirs:?}\n   ours {ours:?}"));
            }
            // T-pose, facing +Z, as three-vrm places the bones: the left arm out along +X at
            // shoulder height, the right along -X, the toes ahead of the ankles.
            let at = |b: &str| {
                r["rest"][b].as_array().map(|a| {
                    glam::Vec3::new(
                        a[0].as_f64().unwrap_or(0.0) as f32,
                        a[1].as_f64().unwrap_or(0.0) as f32,
                        a[2].as_f64().unwrap_or(0.0) as f32,
                    )
                })
            };
            let (Some(head), Some(lf)) = (at("head"), at("leftFoot")) else { continue };
            let height = head.y - lf.y;
            for (side, sign) in [("left", 1.0f32), ("right", -1.0)] {
                let (Some(ua), Some(hand)) = (at(&format!("{side}UpperArm")), at(&format!("{side}Hand"))) else {
                    continue;
                };
                let arm = hand - ua;
                if arm.x * sign < 0.9 * arm.length() || (hand.y - ua.y).abs() > 0.1 * height {
                    failures.push(format!("{stem}: {side} arm {arm:?} is not out along {sign}X"));
                }
            }
            for side in ["left", "right"] {
                if let (Some(foot), Some(toes)) = (at(&format!("{side}Foot")), at(&format!("{side}Toes")))
                    && toes.z <= foot.z
                {
                    failures.push(format!("{stem}: {side} toes {toes:?} behind the ankle {foot:?}: not facing +Z"));
                }
            }
        }
    }
    eprintln!("vrm: {} humanoids, {} avatars, {} failures", files.len(), avatars.len(), failures.len());
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn vrma_of_the_default_set_plays_on_a_vrm_avatar_where_our_transfer_puts_it() {
    let Some(c) = corpus("vrma_of_the_default_set_plays_on_a_vrm_avatar_where_our_transfer_puts_it") else { return };
    let dir = tempfile::tempdir().expect("tempdir");
    // The canonical skeleton as a file, the target of the VRMA set.
    let canonical = dir.path().join("canonical.bvh");
    std::fs::write(&canonical, retarget_core::io::bvh::write(&retarget_core::canonical::skeleton(), None, None))
        .expect("write the canonical skeleton");
    let vrma_dir = dir.path().join("vrma");
    let (code, _, err) = run_cli(&[
        "behaviors".as_ref(),
        "--target".as_ref(),
        canonical.as_os_str(),
        "--format".as_ref(),
        "vrma".as_ref(),
        "--out".as_ref(),
        vrma_dir.as_os_str(),
    ]);
    assert_eq!(code, 0, "{err}");
    // The corpus's VRM 1.0 avatar with a whole humanoid (shoulders included: an avatar without
    // them loses the clavicles' motion in any VRMA reader, as three-vrm parents the upper arm to
    // the chest; the other VRM 1.0 file lacks them).
    let avatar = c.join("models/vrm1-minimal__VRMC_vrm_expressions_isBinary_Overridden.vrm");
    vrma_matches_our_transfer(&avatar, &canonical, &vrma_dir, dir.path());
}

/// Plays the VRMA set on `avatar` with three-vrm-animation and compares it, frame by frame, with
/// our own transfer of the set onto the avatar (see the test above).
fn vrma_matches_our_transfer(avatar: &Path, canonical: &Path, vrma_dir: &Path, dir: &Path) {
    // Our own transfer of the same set onto the avatar, in one GLB.
    let ours = dir.join(format!("ours-{}.glb", avatar.file_stem().and_then(|s| s.to_str()).unwrap_or("avatar")));
    let (code, _, err) = run_cli(&[
        "behaviors".as_ref(),
        "--target".as_ref(),
        avatar.as_os_str(),
        "--single".as_ref(),
        ours.as_os_str(),
        "--no-footplant".as_ref(),
    ]);
    assert_eq!(code, 0, "{err}");
    let set = retarget_app::behaviors::load_set(None).expect("the built-in set");
    let files: Vec<std::path::PathBuf> = set
        .clips
        .iter()
        .map(|k| vrma_dir.join(format!("{}.vrma", retarget_app::behaviors::file_stem(&k.name))))
        .collect();
    let script = retarget_tests::repo_root().join("tools/three-vrm/vrma.mjs");
    if !retarget_tests::repo_root().join("tools/three-vrm/node_modules/@pixiv/three-vrm-animation").is_dir() {
        assert!(std::env::var_os("CI").is_none(), "three-vrm-animation is not installed");
        return;
    }
    let out =
        std::process::Command::new("node").arg(script).arg(avatar).arg(&ours).args(&files).output().expect("node");
    let results: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("vrma.mjs output is not JSON ({e}): {}", String::from_utf8_lossy(&out.stderr)));
    assert_eq!(results.len(), set.clips.len(), "every clip loads: {}", String::from_utf8_lossy(&out.stderr));
    let im = load(avatar);
    let up = im.frame.up.vector();
    let height = {
        let p = im.skeleton.rest_positions();
        let (lo, hi) = p.iter().map(|v| v.dot(up)).fold((f32::MAX, f32::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
        hi - lo
    };
    // The two readers place the hips by their own rules: three-vrm-animation scales the clip's
    // hips translation by (avatar's rest hips height / the VRMA's), ours takes strides by the
    // leg-length ratio where it is the smaller (so feet do not slide). Its factor against ours,
    // from the rest poses alone:
    let canon = load(canonical);
    let canon_map = mapping::JointMap::from_report(&mapping::auto_map_imported(&canon));
    let avatar_map = mapping::JointMap::from_report(&mapping::auto_map_imported(&im));
    let rt = retarget_core::retarget::Retargeter::new(
        (&canon.skeleton, &canon.frame, &canon_map),
        (&im.skeleton, &im.frame, &avatar_map),
        retarget_core::retarget::RetargetOptions::default(),
    )
    .expect("retargeter");
    let hips_y = |i: &retarget_core::Imported, m: &mapping::JointMap| {
        let h = m.get(mapping::bone("hips").expect("hips")).expect("mapped hips");
        i.skeleton.rest_positions()[h].dot(i.frame.up.vector()) * i.frame.metres_per_unit
    };
    let vrma_rest = load(&files[0]);
    let vrma_map = mapping::JointMap::from_report(&mapping::auto_map_imported(&vrma_rest));
    let three_scale = hips_y(&im, &avatar_map) / hips_y(&vrma_rest, &vrma_map);
    let k = three_scale / rt.stride_scale();
    let v3 = |v: &serde_json::Value| {
        glam::Vec3::new(
            v[0].as_f64().unwrap_or(0.0) as f32,
            v[1].as_f64().unwrap_or(0.0) as f32,
            v[2].as_f64().unwrap_or(0.0) as f32,
        )
    };
    let mut table = String::new();
    let mut failures = Vec::new();
    for r in &results {
        let name = r["name"].as_str().unwrap_or("?");
        if let Some(e) = r.get("error") {
            failures.push(format!("{name}: {e}"));
            continue;
        }
        // Worst distance frame by frame: raw, and with our hips path taken at three-vrm's
        // stride (the placement relative to the hips is the file's; the stride is the reader's).
        let (mut raw, mut worst, mut at) = (0.0f32, 0.0f32, String::new());
        let frames = r["vrma"].as_array().into_iter().flatten().zip(r["ours"].as_array().into_iter().flatten());
        let first = r["ours"][0]["hips"].clone();
        for (f, (theirs, mine)) in frames.enumerate() {
            let travel = v3(&mine["hips"]) - v3(&first);
            let restride = glam::Vec3::new(travel.x * (k - 1.0), 0.0, travel.z * (k - 1.0));
            for (bone, p) in theirs.as_object().into_iter().flatten() {
                raw = raw.max(v3(p).distance(v3(&mine[bone])));
                let d = v3(p).distance(v3(&mine[bone]) + restride);
                if d > worst {
                    worst = d;
                    at = format!("{bone} at frame {f}");
                }
            }
        }
        table.push_str(&format!(
            "{name:18} {:5.2} % of the height ({at}); {:5.2} % with each reader's own stride\n",
            100.0 * worst / height,
            100.0 * raw / height
        ));
        if worst > 0.02 * height {
            failures.push(format!("{name}: {:.2} % of the height apart ({at})", 100.0 * worst / height));
        }
    }
    eprintln!("three-vrm's hips scale {three_scale:.3}, our stride scale {:.3} (x{k:.3})", rt.stride_scale());
    eprintln!("VRMA on {} (height {height:.2} m), worst distance from our transfer:\n{table}", avatar.display());
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
