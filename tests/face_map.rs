//! Acceptance (issue 24, point 1): every character of the corpus gets a face map with what it has
//! and no wrong entry. The table below lists, per file, each canonical shape found (not
//! approximated) and what drives it: a VRM expression or a morph target by name, or the jaw joint.
//! Every file not in the table has no face, and says so.

use std::collections::BTreeMap;

use retarget_core::{face, mapping};
use retarget_tests::{character_files, corpus, files_with, in_parallel, load, run_cli};

/// What a VRM 0.x file with the full preset set (UniVRM's and the Blender add-on's) has.
const VRM0_PRESETS: &[(&str, &str)] = &[
    ("aa", "expr:A"),
    ("E", "expr:E"),
    ("I", "expr:I"),
    ("O", "expr:O"),
    ("U", "expr:U"),
    ("blink", "expr:Blink"),
    ("blinkLeft", "expr:Blink_L"),
    ("blinkRight", "expr:Blink_R"),
    ("happy", "expr:Joy"),
    ("angry", "expr:Angry"),
    ("sad", "expr:Sorrow"),
    ("relaxed", "expr:Fun"),
    ("lookUp", "expr:LookUp"),
    ("lookDown", "expr:LookDown"),
    ("lookLeft", "expr:LookLeft"),
    ("lookRight", "expr:LookRight"),
];

/// (file, [(shape, what drives it)]): `expr:NAME`, `morph:NAME` (`+` joins two), `jaw:JOINT`.
const EXPECTED: &[(&str, &[(&str, &str)])] = &[
    ("vrm0-godette__Godette_vrm_v4.vrm", VRM0_PRESETS),
    ("vrm0-addon-test__armature_transform.vrm", VRM0_PRESETS),
    (
        "vrm1-addon-test__multi_root_armature_vrm1.vrm",
        &[
            ("aa", "expr:aa"),
            ("E", "expr:ee"),
            ("I", "expr:ih"),
            ("O", "expr:oh"),
            ("U", "expr:ou"),
            ("blink", "expr:blink"),
            ("blinkLeft", "expr:blinkLeft"),
            ("blinkRight", "expr:blinkRight"),
            ("happy", "expr:happy"),
            ("angry", "expr:angry"),
            ("sad", "expr:sad"),
            ("relaxed", "expr:relaxed"),
            ("surprised", "expr:surprised"),
            ("lookUp", "expr:lookUp"),
            ("lookDown", "expr:lookDown"),
            ("lookLeft", "expr:lookLeft"),
            ("lookRight", "expr:lookRight"),
        ],
    ),
    ("vrm1-minimal__VRMC_vrm_expressions_isBinary_Overridden.vrm", &[("blink", "expr:blink"), ("happy", "expr:happy")]),
    (
        "rpm__PreviewMesh.glb",
        &[
            ("jawOpen", "morph:mouthOpen"),
            ("happy", "morph:mouthSmile"),
            ("blink", "morph:eyesClosed"),
            ("lookUp", "morph:eyesLookUp"),
            ("lookDown", "morph:eyesLookDown"),
        ],
    ),
    ("rpm-draco__readyplayer.glb", &[("jawOpen", "morph:mouthOpen"), ("happy", "morph:mouthSmile")]),
    ("rpm-draco__readyplayer2.glb", &[("jawOpen", "morph:mouthOpen"), ("happy", "morph:mouthSmile")]),
    (
        "threejs-robotexpressive__RobotExpressive.glb",
        &[("angry", "morph:Angry"), ("sad", "morph:Sad"), ("surprised", "morph:Surprised")],
    ),
    ("makehuman_legacy_game_rig_walk.bvh", &[("jawOpen", "jaw:Jaw")]),
    ("makehuman_default_173_zup_tpose.bvh", &[("jawOpen", "jaw:jaw")]),
];

/// What drives an entry, in the table's terms.
fn drive(im: &retarget_core::Imported, src: &face::FaceSources, e: &face::FaceEntry) -> String {
    if let Some(x) = &e.expression {
        return format!("expr:{x}");
    }
    if e.jaw.is_some() {
        return format!("jaw:{}", src.jaw.map_or("?", |j| im.skeleton.name(j)));
    }
    let mut names: Vec<String> = e
        .binds
        .iter()
        .filter_map(|b| src.targets.iter().find(|t| t.mesh == b.mesh && t.index == b.target)?.name.clone())
        .collect();
    names.dedup();
    format!("morph:{}", names.join("+"))
}

#[test]
fn every_corpus_character_gets_its_face_and_no_wrong_entry() {
    let Some(c) = corpus("every_corpus_character_gets_its_face_and_no_wrong_entry") else { return };
    let mut files = files_with(&c.join("bvh"), &["bvh"]);
    files.extend(character_files(&c));
    let results = in_parallel(&files, |f| {
        let im = load(f);
        let report = mapping::auto_map_imported(&im);
        let src = face::FaceSources::from_imported(&im, &mapping::JointMap::from_report(&report));
        let m = face::auto_face_map(&src);
        let found: BTreeMap<String, String> =
            m.entries.iter().filter(|e| !e.derived).map(|e| (e.shape.to_string(), drive(&im, &src, e))).collect();
        (m, found)
    });
    let mut failures = Vec::new();
    let mut seen = 0;
    for (i, (m, found)) in results {
        let file = files[i].file_name().and_then(|n| n.to_str()).unwrap_or("?");
        let want: BTreeMap<String, String> = EXPECTED
            .iter()
            .find(|(f, _)| *f == file)
            .map(|(_, e)| e.iter().map(|(s, d)| ((*s).to_string(), (*d).to_string())).collect())
            .unwrap_or_default();
        seen += usize::from(!want.is_empty());
        println!("{file:<64} {}", m.summary);
        if found != want {
            failures.push(format!("{file}: found {found:?}, expected {want:?}"));
        }
        if want.is_empty() && !(m.is_empty() && m.summary.starts_with("no face")) {
            failures.push(format!("{file}: no face expected, got {:?}", m.summary));
        }
        // Derived entries are flagged and weaker than what they come from.
        for e in m.entries.iter().filter(|e| e.derived) {
            if e.confidence > 0.9 {
                failures.push(format!("{file}: {} approximated at confidence {}", e.shape, e.confidence));
            }
        }
    }
    assert_eq!(seen, EXPECTED.len(), "every listed file is in the corpus");
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn map_json_has_a_face_section() {
    let Some(c) = corpus("map_json_has_a_face_section") else { return };
    let godette = c.join("models/vrm0-godette__Godette_vrm_v4.vrm");
    let (code, out, err) = run_cli(&["map".as_ref(), godette.as_os_str(), "--json".as_ref()]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    let entries = v["face"]["entries"].as_array().expect("face.entries");
    let aa = entries.iter().find(|e| e["shape"] == "aa").expect("aa");
    assert_eq!(aa["expression"], "A");
    assert_eq!(aa["morphs"][0]["target"], 5, "Godette's A binds FaceMesh target 5 ('ah')");
    assert_eq!(aa["confidence"], 1.0);
    assert!(entries.iter().any(|e| e["shape"] == "SS" && e["derived"] == true));
    let bot = c.join("models/mixamo-xbot__Xbot.glb");
    let (_, out, _) = run_cli(&["map".as_ref(), bot.as_os_str(), "--json".as_ref()]);
    let v: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    assert!(v["face"]["summary"].as_str().is_some_and(|s| s.starts_with("no face")), "{}", v["face"]);
}

/// Acceptance 3 (issue 24): a character rendered with a viseme at weight 1 and at 0 differs in
/// the mouth and nowhere else: the pixels that differ are many, on the face's mid-line, in a
/// small box below the eyes; every other pixel is the same. Rendered by the CLI (GPU skinning
/// with morph targets), compared here.
#[test]
fn a_viseme_changes_the_mouth_and_nothing_else() {
    let Some(c) = corpus("a_viseme_changes_the_mouth_and_nothing_else") else { return };
    let dir = tempfile::tempdir().expect("temp dir");
    // And an FBX character's blend shapes (its face a small grid on the head).
    let fbx = dir.path().join("talking.fbx");
    std::fs::write(&fbx, retarget_tests::talking_fbx()).expect("write");
    for (file, shape) in [
        ("models/vrm0-godette__Godette_vrm_v4.vrm", "aa=1"),
        ("models/rpm__PreviewMesh.glb", "aa=1"),
        ("talking.fbx", "aa=1"),
    ] {
        let path = if file.ends_with(".fbx") { fbx.clone() } else { c.join(file) };
        let render = |name: &str, face: Option<&str>| -> image::RgbaImage {
            let out = dir.path().join(name);
            let mut args: Vec<&std::ffi::OsStr> = vec![
                "render".as_ref(),
                path.as_os_str(),
                "--view".as_ref(),
                "face".as_ref(),
                "--size".as_ref(),
                "400x400".as_ref(),
                "--out".as_ref(),
                out.as_os_str(),
            ];
            if let Some(f) = face {
                args.extend::<[&std::ffi::OsStr; 2]>(["--face".as_ref(), f.as_ref()]);
            }
            let (code, _, err) = run_cli(&args);
            if code != 0 && err.contains("adapter") && std::env::var_os("CI").is_none() {
                return image::RgbaImage::new(1, 1);
            }
            assert_eq!(code, 0, "{file}: {err}");
            image::open(&out).expect("the PNG").to_rgba8()
        };
        let (rest, open) = (render("rest.png", None), render("open.png", Some(shape)));
        if rest.width() == 1 {
            eprintln!("a_viseme_changes_the_mouth_and_nothing_else: skipped: no graphics adapter");
            return;
        }
        let differs: Vec<(u32, u32)> = rest
            .enumerate_pixels()
            .filter(|(x, y, p)| {
                let q = open.get_pixel(*x, *y);
                p.0.iter().zip(q.0).any(|(a, b)| a.abs_diff(b) > 8)
            })
            .map(|(x, y, _)| (x, y))
            .collect();
        assert!(differs.len() >= 30, "{file}: {shape} changes {} pixels", differs.len());
        let (x0, x1) = (differs.iter().map(|p| p.0).min().unwrap_or(0), differs.iter().map(|p| p.0).max().unwrap_or(0));
        let (y0, y1) = (differs.iter().map(|p| p.1).min().unwrap_or(0), differs.iter().map(|p| p.1).max().unwrap_or(0));
        let (w, h) = (rest.width() as f32, rest.height() as f32);
        let area = ((x1 - x0 + 1) * (y1 - y0 + 1)) as f32 / (w * h);
        let centre = (x0 + x1) as f32 / 2.0 / w;
        println!(
            "{file}: {shape}: {} pixels differ, all in x {x0}..{x1}, y {y0}..{y1} ({:.1} % of the image)",
            differs.len(),
            area * 100.0
        );
        assert!(area <= 0.04, "{file}: the change spreads over {:.1} % of the image", area * 100.0);
        assert!(
            (centre - 0.5).abs() <= 0.08,
            "{file}: the change is off the face's mid-line (at {centre:.2} of the width)"
        );
    }
}
