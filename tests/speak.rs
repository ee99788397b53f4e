//! Acceptance (issue 24, speech): `retarget speak` on Godette (VRM 0.x) and on the Ready Player
//! Me PreviewMesh writes a GLB that passes the glTF validator, whose morph-weight animation names
//! the character's own targets, and whose mouth-open shapes peak within 40 ms of the vowels'
//! times that espeak-ng reports, on a fixed sentence.
//!
//! The GLB is read back here by a few lines of its own (chunks, accessors, floats), not by the
//! tool's importer.

use std::path::Path;

use retarget_core::{
    face::{self, FaceSources},
    mapping::{self, JointMap},
};
use retarget_tests::{Validation, corpus, load, positions_at, run_cli, validate_gltf};
use serde_json::Value;

const SENTENCE: &str = "Hello, my name is Ada, and I am glad to talk to you today.";

/// The JSON and binary chunks of a GLB.
fn chunks(bytes: &[u8]) -> (Value, Vec<u8>) {
    assert_eq!(&bytes[..4], b"glTF");
    let u32_at = |o: usize| u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]) as usize;
    let json_len = u32_at(12);
    let json: Value = serde_json::from_slice(&bytes[20..20 + json_len]).expect("GLB JSON");
    let bin_at = 20 + json_len;
    let bin =
        if bin_at + 8 <= bytes.len() { bytes[bin_at + 8..bin_at + 8 + u32_at(bin_at)].to_vec() } else { Vec::new() };
    (json, bin)
}

/// A float accessor's values (tightly packed, as the writer writes them).
fn floats(json: &Value, bin: &[u8], accessor: usize) -> Vec<f32> {
    let a = &json["accessors"][accessor];
    assert_eq!(a["componentType"], 5126, "float accessor");
    let view = &json["bufferViews"][a["bufferView"].as_u64().expect("view") as usize];
    let width = match a["type"].as_str() {
        Some("SCALAR") => 1,
        Some("VEC3") => 3,
        Some("VEC4") => 4,
        t => panic!("type {t:?}"),
    };
    let start = view["byteOffset"].as_u64().unwrap_or(0) as usize + a["byteOffset"].as_u64().unwrap_or(0) as usize;
    let n = a["count"].as_u64().expect("count") as usize * width;
    (0..n).map(|i| f32::from_le_bytes(bin[start + 4 * i..start + 4 * i + 4].try_into().expect("4 bytes"))).collect()
}

/// Whether espeak-ng can be loaded here (in CI it must be: `.ci/run` installs it).
fn espeak_here() -> bool {
    match retarget_app::espeak::speak("a", "en") {
        Ok(_) => true,
        Err(e) => {
            assert!(std::env::var_os("CI").is_none(), "{e}");
            eprintln!("speak: skipped: {e}");
            false
        }
    }
}

fn check(path: &Path, file: &str) {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("talk.glb");
    let (code, stdout, stderr) = run_cli(&[
        "speak".as_ref(),
        "--target".as_ref(),
        path.as_os_str(),
        "--text".as_ref(),
        SENTENCE.as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
        "--json".as_ref(),
    ]);
    assert_eq!(code, 0, "{file}: {stderr}");
    let report: Value = serde_json::from_str(&stdout).expect("JSON report");
    assert!(dir.path().join("talk.wav").is_file(), "{file}: the WAV beside the GLB");
    match validate_gltf(&out) {
        Validation::Report(errors, r) => assert_eq!(errors, 0, "{file}: validator: {r}"),
        Validation::Unavailable(why) => eprintln!("{file}: not validated: {why}"),
    }
    let bytes = std::fs::read(&out).expect("read the GLB");
    let (json, bin) = chunks(&bytes);

    // The character's own targets: the source's names, and the face map's mouth-open shape.
    let src = load(path);
    let map = JointMap::from_report(&mapping::auto_map_imported(&src));
    let sources = FaceSources::from_imported(&src, &map);
    let face_map = face::auto_face_map(&sources);
    let aa = face_map.get("aa").unwrap_or_else(|| panic!("{file}: no aa"));
    assert!(!aa.binds.is_empty(), "{file}: aa binds morphs");
    let names = report["morphTargets"].as_array().expect("morphTargets");
    assert!(!names.is_empty(), "{file}: drives no morph target");
    for n in names {
        let n = n.as_str().unwrap_or_default();
        let (mesh, target) = n.split_once('/').unwrap_or(("", n));
        assert!(
            sources.targets.iter().any(|t| t.mesh_name == mesh && t.name.as_deref() == Some(target)),
            "{file}: {n} is not one of the character's targets"
        );
    }

    // The animation: weights channels on the nodes of the character's meshes.
    let anim = json["animations"].as_array().and_then(|a| a.last()).expect("an animation");
    let weights: Vec<&Value> =
        anim["channels"].as_array().expect("channels").iter().filter(|c| c["target"]["path"] == "weights").collect();
    assert!(!weights.is_empty(), "{file}: no weights channel");
    let bind = aa.binds[0];
    // The output mesh that is aa's: the same glTF mesh where the character is a glTF document,
    // else the mesh of the same name (a document made for an FBX character).
    let bind_mesh_name = sources.targets.iter().find(|t| t.mesh == bind.mesh).map(|t| t.mesh_name.as_str());
    let is_aa_mesh = |mesh: Option<u64>| match (&src.gltf, mesh) {
        (Some(_), Some(m)) => m == bind.mesh as u64,
        (None, Some(m)) => json["meshes"][m as usize]["name"].as_str() == bind_mesh_name,
        _ => false,
    };
    let channel = weights
        .iter()
        .find(|c| is_aa_mesh(json["nodes"][c["target"]["node"].as_u64().unwrap_or(0) as usize]["mesh"].as_u64()))
        .unwrap_or_else(|| panic!("{file}: no channel on the mesh of aa"));
    let sampler = &anim["samplers"][channel["sampler"].as_u64().expect("sampler") as usize];
    let times = floats(&json, &bin, sampler["input"].as_u64().expect("input") as usize);
    let values = floats(&json, &bin, sampler["output"].as_u64().expect("output") as usize);
    let targets = values.len() / times.len();
    assert_eq!(values.len(), targets * times.len());
    // The mouth opening: aa's binds on that mesh, weighted.
    let open: Vec<f32> = (0..times.len())
        .map(|f| {
            aa.binds.iter().filter(|b| b.mesh == bind.mesh).map(|b| values[f * targets + b.target] * b.weight).sum()
        })
        .collect();
    // Peaks that open the mouth at least a quarter of the way (not a ripple between consonants).
    let peaks: Vec<f32> = (1..open.len() - 1)
        .filter(|&f| open[f] >= open[f - 1] && open[f] > open[f + 1] && open[f] >= 0.25)
        .map(|f| times[f])
        .collect();
    let vowels: Vec<f64> = report["phonemes"]
        .as_array()
        .expect("phonemes")
        .iter()
        .filter(|p| p["viseme"] == "aa")
        .map(|p| p["start"].as_f64().unwrap_or(0.0))
        .collect();
    assert!(vowels.len() >= 4, "{file}: open vowels {vowels:?}");
    for v in &vowels {
        let near = peaks.iter().map(|p| (f64::from(*p) - v).abs()).fold(f64::INFINITY, f64::min);
        assert!(near <= 0.040, "{file}: the vowel at {v:.3} s: nearest mouth-open peak {near:.3} s away ({peaks:?})");
    }
    let max = open.iter().copied().fold(0.0, f32::max);
    assert!(max > 0.5, "{file}: the mouth opens to {max}");
    println!(
        "{file}: {} open vowels, each with a mouth-open peak within 40 ms; {} targets moved",
        vowels.len(),
        names.len()
    );
}

#[test]
fn speak_writes_a_valid_talking_glb_with_the_characters_own_mouth_shapes() {
    let Some(c) = corpus("speak") else { return };
    if !espeak_here() {
        return;
    }
    for file in ["models/vrm0-godette__Godette_vrm_v4.vrm", "models/rpm__PreviewMesh.glb"] {
        check(&c.join(file), file);
    }
}

#[test]
fn speak_drives_an_fbx_characters_blend_shapes() {
    if !espeak_here() {
        return;
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let fbx = dir.path().join("talking.fbx");
    std::fs::write(&fbx, retarget_tests::talking_fbx()).expect("write");
    check(&fbx, "talking.fbx");
}

#[test]
fn speak_refuses_a_character_without_a_face_and_a_bad_output_name() {
    let Some(c) = corpus("speak") else { return };
    let bvh = c.join("bvh/biovision_mocapbank.bvh");
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("x.glb");
    let (code, _, err) = run_cli(&[
        "speak".as_ref(),
        "--target".as_ref(),
        bvh.as_os_str(),
        "--text".as_ref(),
        "hi".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no face") || err.contains("no mouth"), "{err}");
    let bad = dir.path().join("x.bvh");
    let (code, _, err) = run_cli(&[
        "speak".as_ref(),
        "--target".as_ref(),
        bvh.as_os_str(),
        "--text".as_ref(),
        "hi".as_ref(),
        "--out".as_ref(),
        bad.as_os_str(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("GLB"), "{err}");
}

/// `retarget bml --target TARGET --script SCRIPT --out OUT`: exit code, stdout, stderr.
fn bml_cli(target: &Path, script: &Path, out: &Path) -> (i32, String, String) {
    run_cli(&[
        "bml".as_ref(),
        "--target".as_ref(),
        target.as_os_str(),
        "--script".as_ref(),
        script.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ])
}

/// Every joint's position per frame of a written BVH (its first clip).
fn positions(bytes: &[u8]) -> Vec<Vec<glam::Vec3>> {
    let im = retarget_core::io::import(bytes, Some(retarget_core::io::Format::Bvh), "out.bvh", &|_| None)
        .expect("the BVH reads");
    let clip = &im.clips[0];
    (0..clip.frame_count()).map(|f| positions_at(&im, clip, clip.frame_time(f))).collect()
}

#[test]
fn a_gesture_synced_to_a_word_begins_within_a_frame_of_that_word() {
    let Some(c) = corpus("speak") else { return };
    if !espeak_here() {
        return;
    }
    let (start, fps) = (0.5, 30.0);
    let target = c.join("models/vrm0-godette__Godette_vrm_v4.vrm");
    let dir = tempfile::tempdir().expect("temp dir");
    // The positions per frame and what the run printed.
    let run = |name: &str, gesture: &str| -> (Vec<Vec<glam::Vec3>>, String) {
        let script = dir.path().join(format!("{name}.bml"));
        let bml = format!(
            "<bml id=\"t\"><speech id=\"s1\" start=\"{start}\"><text>Hello there, I am going to <sync id=\"w1\"/>wave at you now.</text></speech>{gesture}</bml>"
        );
        std::fs::write(&script, bml).expect("write the script");
        let out = dir.path().join(format!("{name}.bvh"));
        let (code, stdout, err) = bml_cli(&target, &script, &out);
        assert_eq!(code, 0, "{err}");
        assert!(dir.path().join(format!("{name}.wav")).is_file(), "the voice beside the output");
        (positions(&std::fs::read(&out).expect("read the BVH")), stdout)
    };
    let (with, printed) = run("with", r#"<gesture id="g1" lexeme="WAVE" start="s1:w1"/>"#);
    let (without, _) = run("without", "");
    // The word's time as espeak-ng reported it in that run ("wave 2.024" in the words line).
    // (espeak-ng says a text a little differently the second time in a process, so the time is
    // the run's own, not a second synthesis.)
    let words = printed.lines().find(|l| l.contains("words:")).unwrap_or_else(|| panic!("no words line: {printed}"));
    let wave: f32 = words
        .split(", ")
        .find_map(|w| w.trim().rsplit_once(' ').filter(|(t, _)| t.ends_with("wave")).map(|(_, s)| s))
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no time for 'wave': {words}"));
    let expected = wave * fps;
    // The arms (the gesture waves; the head's speech nods may differ between the runs).
    let src = load(&target);
    let map = JointMap::from_report(&mapping::auto_map_imported(&src));
    let arms: Vec<usize> = ["leftUpperArm", "leftLowerArm", "leftHand", "rightUpperArm", "rightLowerArm", "rightHand"]
        .iter()
        .filter_map(|b| mapping::bone(b).and_then(|b| map.get(b)))
        .collect();
    assert_eq!(arms.len(), 6);
    let first = (0..with.len().min(without.len()))
        .find(|&f| arms.iter().any(|&j| with[f][j].distance(without[f][j]) > 1e-4))
        .expect("the gesture changes the motion");
    println!("'wave' at {wave:.3} s (frame {expected:.1}); the gesture's first frame {first}");
    assert!((first as f32 - expected).abs() <= 1.0, "the gesture begins at frame {first}, the word at {expected:.2}");
}

#[test]
fn a_face_lexeme_eases_the_characters_own_expression_in_and_out() {
    let Some(c) = corpus("speak") else { return };
    let target = c.join("models/vrm0-godette__Godette_vrm_v4.vrm");
    let dir = tempfile::tempdir().expect("temp dir");
    let script = dir.path().join("smile.bml");
    std::fs::write(
        &script,
        r#"<bml id="smile"><faceLexeme id="f" lexeme="SMILE" amount="0.8" start="0.5" end="2.5" attack="0.4" release="0.6"/></bml>"#,
    )
    .expect("write the script");
    let out = dir.path().join("smile.glb");
    let (code, _, err) = bml_cli(&target, &script, &out);
    assert_eq!(code, 0, "{err}");
    match validate_gltf(&out) {
        Validation::Report(errors, r) => assert_eq!(errors, 0, "validator: {r}"),
        Validation::Unavailable(why) => eprintln!("not validated: {why}"),
    }
    let (json, bin) = chunks(&std::fs::read(&out).expect("read the GLB"));
    let src = load(&target);
    let sources = FaceSources::from_imported(&src, &JointMap::from_report(&mapping::auto_map_imported(&src)));
    let happy = face::auto_face_map(&sources).get("happy").cloned().expect("Godette has happy (Joy)");
    let bind = happy.binds[0];
    let anim = json["animations"].as_array().and_then(|a| a.last()).expect("an animation");
    let channel = anim["channels"]
        .as_array()
        .expect("channels")
        .iter()
        .find(|c| {
            c["target"]["path"] == "weights"
                && json["nodes"][c["target"]["node"].as_u64().unwrap_or(0) as usize]["mesh"] == bind.mesh as u64
        })
        .expect("a weights channel on the face");
    let sampler = &anim["samplers"][channel["sampler"].as_u64().expect("sampler") as usize];
    let times = floats(&json, &bin, sampler["input"].as_u64().expect("input") as usize);
    let values = floats(&json, &bin, sampler["output"].as_u64().expect("output") as usize);
    let n = values.len() / times.len();
    let at = |t: f32| {
        let f = times.iter().position(|x| *x >= t - 1e-4).expect("a key at that time");
        values[f * n + bind.target]
    };
    let full = 0.8 * bind.weight;
    assert!(at(0.3).abs() < 1e-4, "before: {}", at(0.3));
    assert!((at(0.7) - full * 0.5).abs() < 0.05 * full, "halfway through the attack: {} of {full}", at(0.7));
    assert!((at(1.5) - full).abs() < 1e-3, "held: {} of {full}", at(1.5));
    assert!(at(2.2) < full && at(2.2) > 0.0, "releasing: {}", at(2.2));
    assert!(at(2.7).abs() < 1e-4, "after: {}", at(2.7));
}

#[test]
fn a_face_shape_set_by_hand_in_the_map_file_is_what_speak_drives() {
    if !espeak_here() {
        return;
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let fbx = dir.path().join("talking.fbx");
    std::fs::write(&fbx, retarget_tests::talking_fbx()).expect("write");
    let im = load(&fbx);
    // The artist says the open vowel is the smile shape (as the studio's Face section saves it).
    let mut map = JointMap::from_report(&mapping::auto_map_imported(&im));
    map.face.insert("aa".into(), "blendShape1.mouthSmile".into());
    let map_file = dir.path().join("talking.map.json");
    std::fs::write(&map_file, retarget_core::mapping::MapFile::new(&im.skeleton, &map).to_json()).expect("write");
    let driven = |with_map: bool| -> Vec<String> {
        let out = dir.path().join("talk.glb");
        let mut args: Vec<&std::ffi::OsStr> = vec![
            "speak".as_ref(),
            "--target".as_ref(),
            fbx.as_os_str(),
            "--text".as_ref(),
            SENTENCE.as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
            "--json".as_ref(),
        ];
        if with_map {
            args.extend::<[&std::ffi::OsStr; 2]>(["--target-map".as_ref(), map_file.as_os_str()]);
        }
        let (code, stdout, stderr) = run_cli(&args);
        assert_eq!(code, 0, "{stderr}");
        let report: Value = serde_json::from_str(&stdout).expect("JSON report");
        report["morphTargets"]
            .as_array()
            .expect("morphTargets")
            .iter()
            .filter_map(|n| n.as_str().map(String::from))
            .collect()
    };
    let smile = |names: &[String]| names.iter().any(|n| n.ends_with("/blendShape1.mouthSmile"));
    assert!(!smile(&driven(false)), "speech alone does not smile");
    let with_map = driven(true);
    println!("driven with the map: {with_map:?}");
    assert!(smile(&with_map), "the hand-set aa is the smile");
}
