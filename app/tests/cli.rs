//! The real `retarget` binary: exit codes and the `inspect` output contract.

use std::process::Command;

const BVH: &str = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n  JOINT Spine\n  {\n    OFFSET 0 10 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    End Site\n    {\n      OFFSET 0 10 0\n    }\n  }\n}\nMOTION\nFrames: 3\nFrame Time: 0.0333333\n0 90 0 0 0 0 1 2 3\n0 90 1 0 0 0 1 2 3\n0 90 2 0 0 0 1 2 3\n";

fn retarget(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_retarget")).args(args).output().expect("run retarget");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn help_and_bad_arguments() {
    let (code, out, _) = retarget(&["--help"]);
    assert_eq!(code, 0);
    assert!(out.contains("inspect"), "{out}");
    assert!(!out.contains('\x1b'), "help written to a pipe carries no colour escapes: {out:?}");
    let (code, _, err) = retarget(&["inspect"]);
    assert_eq!(code, 1, "a usage error is 'anything else': {err}");
    assert!(!err.contains('\x1b'), "{err:?}");
    let (code, _, err) = retarget(&["inspect", "x.bvh", "--up", "w"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("unknown axis"), "{err}");
}

#[test]
fn inspect_json_contract_and_overrides() {
    let d = tempfile::tempdir().expect("tempdir");
    let f = d.path().join("small.bvh");
    std::fs::write(&f, BVH).expect("write");
    let path = f.to_str().expect("utf-8 path");
    let (code, out, err) = retarget(&["inspect", path, "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("stdout is one JSON object");
    assert_eq!(v["jointCount"], 2);
    assert_eq!(v["format"], "bvh");
    assert_eq!(v["joints"][1]["name"], "Spine");
    assert_eq!(v["joints"][1]["parent"], "Hips");
    assert_eq!(v["joints"][1]["depth"], 1);
    assert_eq!(v["clips"][0]["frames"], 3);
    assert_eq!(v["up"]["axis"], "+y");
    let (code, out, err) = retarget(&["inspect", path, "--json", "--up", "-y"]);
    assert_eq!(code, 0, "`--up -y` is an axis, not an option: {err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    assert_eq!(v["up"]["axis"], "-y");
    let (code, out, _) = retarget(&["inspect", path, "--json", "--up", "z", "--unit", "cm"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    assert_eq!(v["up"]["axis"], "+z");
    assert_eq!(v["up"]["source"], "user");
    assert_eq!(v["units"]["unit"], "cm");
    assert_eq!(v["units"]["source"], "user");
    let (code, out, _) = retarget(&["inspect", path]);
    assert_eq!(code, 0);
    assert!(out.contains("Joint tree:") && out.contains("    Spine"), "{out}");
}

#[test]
fn broken_input_exits_2_naming_the_file() {
    let d = tempfile::tempdir().expect("tempdir");
    let f = d.path().join("bad.glb");
    std::fs::write(&f, b"\x89PNG\r\n\x1a\n").expect("write");
    let (code, out, err) = retarget(&["inspect", f.to_str().expect("path"), "--json"]);
    assert_eq!(code, 2);
    assert!(out.is_empty());
    assert!(err.contains("bad.glb") && err.contains("PNG"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

fn corpus() -> Option<std::path::PathBuf> {
    let Some(v) = std::env::var_os("RETARGET_CORPUS") else {
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), "skipped: RETARGET_CORPUS is not set");
        return None;
    };
    let p = std::path::PathBuf::from(v);
    let p = if p.is_absolute() { p } else { std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(p) };
    assert!(p.is_dir(), "RETARGET_CORPUS={} is not a folder", p.display());
    Some(p)
}

/// Checks the `map --json` contract: keys, types, and that map and bones agree.
fn check_map_contract(v: &serde_json::Value) {
    for key in ["file", "humanoid", "map", "bones", "ambiguous", "missingRequired", "warnings"] {
        assert!(v.get(key).is_some(), "missing key {key}: {v}");
    }
    assert!(v["file"].is_string() && v["humanoid"].is_boolean());
    let map = v["map"].as_object().expect("map is an object");
    for b in v["bones"].as_array().expect("bones is a list") {
        let bone = b["bone"].as_str().expect("bone");
        let c = b["confidence"].as_f64().expect("confidence");
        assert!((0.0..=1.0).contains(&c));
        assert!(b["reason"].is_string());
        assert!(b["runnerUp"].is_string() || b["runnerUp"].is_null());
        match b["joint"].as_str() {
            Some(j) => assert_eq!(map.get(bone).and_then(|x| x.as_str()), Some(j)),
            None => assert!(map.get(bone).is_none()),
        }
    }
    for key in ["ambiguous", "missingRequired", "warnings"] {
        assert!(v[key].as_array().expect("list").iter().all(serde_json::Value::is_string));
    }
}

#[test]
fn map_json_contract_on_bvh_glb_and_vrm() {
    let Some(c) = corpus() else { return };
    let cases = [
        ("bvh/mixamo_prefix_freebvh.bvh", "mixamorig:LeftForeArm"),
        ("models/mixamo-xbot__Xbot.glb", "mixamorig:LeftForeArm"),
        ("models/vrm0-godette__Godette_vrm_v4.vrm", "lowerarm.l_Armature"),
    ];
    for (file, left_lower_arm) in cases {
        let path = c.join(file);
        let (code, out, err) = retarget(&["map", path.to_str().expect("path"), "--json"]);
        assert_eq!(code, 0, "{file}: {err}");
        let v: serde_json::Value = serde_json::from_str(&out).expect("one JSON object");
        check_map_contract(&v);
        assert_eq!(v["humanoid"], true);
        let got = v["map"]["leftLowerArm"].as_str();
        assert!(got == Some(left_lower_arm), "{file}: leftLowerArm = {got:?}");
        assert!(v["missingRequired"].as_array().is_some_and(Vec::is_empty), "{file}: {}", v["missingRequired"]);
    }
}

#[test]
fn map_exit_codes_and_saved_file() {
    let Some(c) = corpus() else { return };
    // Non-humanoids: exit 3, JSON still printed.
    for file in [
        "bvh/nonhuman_truebones_crab.bvh",
        "bvh/nonhuman_vr_3point_godot.bvh",
        "models/godot-xr-hand__LeftHandHumanoid.gltf",
    ] {
        let path = c.join(file);
        let (code, out, _) = retarget(&["map", path.to_str().expect("path"), "--json"]);
        assert_eq!(code, 3, "{file}");
        let v: serde_json::Value = serde_json::from_str(&out).expect("json");
        check_map_contract(&v);
        assert_eq!(v["humanoid"], false);
    }
    // Table output marks ambiguous rows; --save writes a mapping file that loads back.
    let d = tempfile::tempdir().expect("tempdir");
    let save = d.path().join("godette.map.json");
    let path = c.join("models/vrm0-godette__Godette_vrm_v4.vrm");
    let (code, out, err) = retarget(&["map", path.to_str().expect("path"), "--save", save.to_str().expect("path")]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("? leftLittleProximal"), "ambiguous rows are marked: {out}");
    let text = std::fs::read_to_string(&save).expect("saved");
    let file = retarget_core::mapping::MapFile::from_json(&text).expect("valid mapping file");
    assert_eq!(file.version, 1);
    assert_eq!(file.map.get("hips").map(String::as_str), Some("pelvis_Armature"), "{text}");
    // Broken input: exit 2.
    let bad = d.path().join("bad.bvh");
    std::fs::write(&bad, "HIERARCHY\nROOT a\n{\n").expect("write");
    let (code, _, err) = retarget(&["map", bad.to_str().expect("path")]);
    assert_eq!(code, 2);
    assert!(err.contains("bad.bvh"), "{err}");
}

#[test]
fn transfer_writes_bvh_and_glb_that_reimport() {
    let Some(c) = corpus() else { return };
    let d = tempfile::tempdir().expect("tempdir");
    let walk = c.join("bvh/cmu_daz_friendly_02_02_walk.bvh");
    let xbot = c.join("models/mixamo-xbot__Xbot.glb");
    let s = |p: &std::path::Path| p.to_str().expect("utf-8").to_string();
    // GLB: the target character with the walk as an animation; passes the validator.
    let glb = d.path().join("walk_on_xbot.glb");
    let report = d.path().join("report.json");
    let (code, out, err) = retarget(&[
        "transfer",
        "--source",
        &s(&walk),
        "--target",
        &s(&xbot),
        "--out",
        &s(&glb),
        "--report",
        &s(&report),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("wrote"), "{out}");
    let (code, out, _) = retarget(&["inspect", &s(&glb), "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    assert_eq!(v["jointCount"], 65);
    assert!(
        v["clips"]
            .as_array()
            .expect("clips")
            .iter()
            .any(|c| c["name"] == "cmu_daz_friendly_02_02_walk" && c["frames"] == 299)
    );
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).expect("report")).expect("json");
    let on = r["metrics"]["footSlide"].as_f64().expect("slide");
    let off = r["withoutFootPlant"]["footSlide"].as_f64().expect("slide");
    assert!(on < off, "foot plants reduce sliding: {on} vs {off}");
    let validator = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tools/gltf-validator");
    if validator.join("node_modules/gltf-validator").is_dir() {
        let o = Command::new("node").arg(validator.join("validate.mjs")).arg(&glb).output().expect("node");
        let rep: serde_json::Value = serde_json::from_slice(&o.stdout).expect("validator json");
        assert_eq!(rep["issues"]["numErrors"], 0, "{rep}");
    } else {
        assert!(std::env::var_os("CI").is_none(), "the glTF validator must be installed in CI");
    }
    // BVH: the target's joint names and hierarchy, one frame per source frame.
    let bvh = d.path().join("walk_on_mixamo.bvh");
    let mixamo = c.join("bvh/mixamo_prefix_freebvh.bvh");
    let (code, _, err) =
        retarget(&["transfer", "--source", &s(&walk), "--target", &s(&mixamo), "--out", &s(&bvh), "--no-footplant"]);
    assert_eq!(code, 0, "{err}");
    let (code, out, _) = retarget(&["inspect", &s(&bvh), "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    assert_eq!(v["jointCount"], 55);
    assert_eq!(v["joints"][0]["name"], "mixamorig:Hips");
    assert_eq!(v["clips"][0]["frames"], 299);
    // A target that cannot be mapped fails, naming why, and writes nothing.
    let crab = c.join("bvh/nonhuman_truebones_crab.bvh");
    let none = d.path().join("crab.bvh");
    let (code, _, err) = retarget(&["transfer", "--source", &s(&walk), "--target", &s(&crab), "--out", &s(&none)]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("not a humanoid"), "{err}");
    assert!(!none.exists());
    // A broken source: exit 2, nothing written.
    let bad = d.path().join("bad.bvh");
    std::fs::write(&bad, "HIERARCHY\nROOT x\n").expect("write");
    let (code, _, err) = retarget(&["transfer", "--source", &s(&bad), "--target", &s(&xbot), "--out", &s(&none)]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("bad.bvh") && !none.exists());
}

#[test]
fn render_writes_pngs() {
    let d = tempfile::tempdir().expect("tempdir");
    let f = d.path().join("small.bvh");
    std::fs::write(&f, BVH).expect("write");
    let png = d.path().join("small.png");
    let (code, out, err) = retarget(&[
        "render",
        f.to_str().expect("path"),
        "--out",
        png.to_str().expect("path"),
        "--size",
        "200x150",
        "--view",
        "front",
    ]);
    if code == 1 && err.contains("no graphics adapter") {
        assert!(std::env::var_os("CI").is_none(), "CI must have lavapipe: {err}");
        return;
    }
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("wrote"), "{out}");
    let img = image::open(&png).expect("a PNG").to_rgba8();
    assert_eq!(img.dimensions(), (200, 150));
    // Something was drawn: not every pixel is the background.
    let bg = *img.get_pixel(0, 0);
    assert!(img.pixels().filter(|p| **p != bg).count() > 100);
    // Bad input is still exit 2, and a bad size is a usage error.
    let bad = d.path().join("bad.bvh");
    std::fs::write(&bad, "HIERARCHY\n").expect("write");
    let (code, _, err) = retarget(&["render", bad.to_str().expect("path"), "--out", png.to_str().expect("path")]);
    assert_eq!(code, 2, "{err}");
    let (code, _, _) = retarget(&["render", f.to_str().expect("path"), "--out", "x.png", "--size", "0x10"]);
    assert_eq!(code, 1);
    let Some(c) = corpus() else { return };
    let pair = d.path().join("pair.png");
    let walk = c.join("bvh/cmu_cgspeed_12_03_walk.bvh");
    let xbot = c.join("models/mixamo-xbot__Xbot.glb");
    let (code, _, err) = retarget(&[
        "render",
        "--source",
        walk.to_str().expect("p"),
        "--target",
        xbot.to_str().expect("p"),
        "--out",
        pair.to_str().expect("p"),
        "--frame",
        "100",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(image::open(&pair).expect("png").to_rgba8().dimensions(), (960, 540));
}

#[test]
fn behaviors_moves_the_default_set_and_shards_it() {
    let d = tempfile::tempdir().expect("tempdir");
    let demo = d.path().join("demo.glb");
    std::fs::write(&demo, retarget_core::behavior::demo::glb()).expect("write");
    let out = d.path().join("out");
    let (code, stdout, err) =
        retarget(&["behaviors", "--target", demo.to_str().expect("utf-8"), "--out", out.to_str().expect("utf-8")]);
    assert_eq!(code, 0, "{err}");
    let manifest =
        retarget_core::behavior::set::parse(retarget_app::behaviors::DEFAULT_MANIFEST.as_bytes()).expect("ok");
    for e in &manifest.clips {
        let f = out.join(format!("{}.bvh", e.name));
        let bytes = std::fs::read(&f).unwrap_or_else(|_| panic!("{} not written", f.display()));
        let im = retarget_core::import(&bytes, None, &e.name, &|_| None).expect("re-imports");
        assert_eq!(im.skeleton.names()[1], "Bip01 Pelvis", "the target's joints");
        assert!(stdout.contains(&e.name), "{stdout}");
    }
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).expect("summary")).expect("json");
    assert_eq!(report["clips"].as_array().map(Vec::len), Some(manifest.clips.len()));
    // A shard takes every N-th clip; GLB output.
    let shard = d.path().join("shard");
    let (code, _, err) = retarget(&[
        "behaviors",
        "--target",
        demo.to_str().expect("utf-8"),
        "--out",
        shard.to_str().expect("utf-8"),
        "--format",
        "glb",
        "--shard",
        "1/8",
    ]);
    assert_eq!(code, 0, "{err}");
    let mut names: Vec<String> = std::fs::read_dir(&shard)
        .expect("dir")
        .filter_map(Result::ok)
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let want: Vec<String> = manifest.clips.iter().skip(1).step_by(8).map(|e| format!("{}.glb", e.name)).collect();
    let mut want = want;
    want.push("summary-1-of-8.json".into());
    want.sort();
    assert_eq!(names, want);
    // Bad shard, bad manifest, missing target.
    let (code, _, err) = retarget(&["behaviors", "--target", "x.glb", "--out", "o", "--shard", "3/3"]);
    assert_eq!(code, 1, "{err}");
    let bad = d.path().join("set");
    std::fs::create_dir_all(&bad).expect("dir");
    std::fs::write(
        bad.join("manifest.json"),
        "{\"name\": \"x\",\n \"clips\": [ {\"name\": \"a\", \"category\": \"idle\", \"file\": \"../../etc/passwd\"} ]}",
    )
    .expect("write");
    let (code, _, err) = retarget(&[
        "behaviors",
        "--set",
        bad.to_str().expect("utf-8"),
        "--target",
        demo.to_str().expect("utf-8"),
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("manifest.json") && err.contains("clip #0") && err.contains(".."), "{err}");
    let (code, _, err) = retarget(&["behaviors", "--target", "missing.glb", "--out", out.to_str().expect("utf-8")]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("missing.glb"), "{err}");
}

#[test]
fn test_behaviors_runs_the_battery_and_reports_it() {
    let d = tempfile::tempdir().expect("tempdir");
    let demo = d.path().join("demo.glb");
    std::fs::write(&demo, retarget_core::behavior::demo::glb()).expect("write");
    let report = d.path().join("battery.json");
    let (code, out, err) = retarget(&[
        "test-behaviors",
        "--target",
        demo.to_str().expect("path"),
        "--report",
        report.to_str().expect("p"),
    ]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        out.contains("gaze yaw 60 pitch 0")
            && out.contains("reach right high")
            && out.contains("walk to a point and back: stop")
            && out.contains("16 of 16 tests pass"),
        "{out}"
    );
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).expect("report")).expect("json");
    assert_eq!(v["passed"], 16);
    let stop = v["tests"]
        .as_array()
        .expect("tests")
        .iter()
        .find(|t| t["name"] == "walk to a point and back: stop")
        .expect("walk");
    assert!(stop["value"].as_f64().expect("value") < 5.0 && stop["unit"] == "cm", "{stop}");
    let gaze =
        v["tests"].as_array().expect("tests").iter().find(|t| t["name"] == "gaze yaw 30 pitch 10").expect("gaze");
    assert!(gaze["value"].as_f64().expect("value") < 2.0 && gaze["unit"] == "deg");
    // A broken file: exit 2, named; a non-humanoid: a clear error.
    let bad = d.path().join("bad.glb");
    std::fs::write(&bad, b"glTF\x02\0\0\0").expect("write");
    let (code, _, err) = retarget(&["test-behaviors", "--target", bad.to_str().expect("path")]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("bad.glb"), "{err}");
    let bvh = d.path().join("two_joints.bvh");
    std::fs::write(&bvh, BVH).expect("write");
    let (code, _, err) = retarget(&["test-behaviors", "--target", bvh.to_str().expect("path")]);
    assert_ne!(code, 0);
    assert!(err.contains("two_joints.bvh") && err.contains("not a humanoid"), "{err}");
}

#[test]
fn bml_performs_a_script_and_refuses_a_broken_one() {
    let d = tempfile::tempdir().expect("tempdir");
    let demo = d.path().join("demo.glb");
    std::fs::write(&demo, retarget_core::behavior::demo::glb()).expect("write");
    let script = d.path().join("greet.bml");
    std::fs::write(
        &script,
        r#"<bml id="greet">
  <gaze id="look" target="visitor" start="0" end="4"/>
  <head id="yes" lexeme="NOD" repeats="2" start="look:ready"/>
  <animation id="hi" name="wave" start="yes:end"/>
  <reach id="take" target="0.2 1.0 0.4" start="hi:end"/>
</bml>"#,
    )
    .expect("write");
    let out = d.path().join("greet.bvh");
    let args = [
        "bml",
        "--target",
        demo.to_str().expect("p"),
        "--script",
        script.to_str().expect("p"),
        "--out",
        out.to_str().expect("p"),
        "--object",
        "visitor=0.5,1.6,2",
    ];
    let (code, stdout, err) = retarget(&args);
    assert_eq!(code, 0, "{stdout}{err}");
    assert!(stdout.contains("look") && stdout.contains("take"), "{stdout}");
    let im = retarget_core::import(&std::fs::read(&out).expect("written"), None, "greet", &|_| None).expect("bvh");
    let wave = retarget_app::behaviors::load_set(None)
        .expect("set")
        .clips
        .iter()
        .find(|c| c.name == "wave")
        .map(|c| c.clip().duration())
        .expect("wave");
    // gaze ready 0.5 + nod 1.2 + wave + reach 2.2, then half a second: frames at 30 fps.
    let expected = ((0.5 + 1.2 + wave + 2.2 + 0.5) * 30.0f32).ceil() as usize + 1;
    assert!(
        im.clips[0].frame_count().abs_diff(expected) <= 1,
        "{} frames, expected {expected}",
        im.clips[0].frame_count()
    );
    // Errors name the script and the place.
    std::fs::write(&script, "<bml>\n  <gaze id=\"g\" target=\"lamp\"/>\n</bml>").expect("write");
    let (code, _, err) = retarget(&args);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("greet.bml: line 2, column 3") && err.contains("no scene object \"lamp\""), "{err}");
}

#[test]
fn bml_walks_the_character_to_a_point_and_it_stops_there() {
    let d = tempfile::tempdir().expect("tempdir");
    let demo = d.path().join("demo.glb");
    std::fs::write(&demo, retarget_core::behavior::demo::glb()).expect("write");
    let script = d.path().join("walk.bml");
    std::fs::write(
        &script,
        r#"<bml>
  <locomotion id="w" target="door" speed="1.3"/>
  <head id="yes" lexeme="NOD" start="w:end"/>
</bml>"#,
    )
    .expect("write");
    let out = d.path().join("walk.bvh");
    let (code, stdout, err) = retarget(&[
        "bml",
        "--target",
        demo.to_str().expect("p"),
        "--script",
        script.to_str().expect("p"),
        "--out",
        out.to_str().expect("p"),
        "--object",
        "door=0.6,0,2.5",
    ]);
    assert_eq!(code, 0, "{stdout}{err}");
    // Where the hips stand on the last frame, on the floor plane: on the door's point.
    let im = retarget_core::import(&std::fs::read(&out).expect("written"), None, "walk", &|_| None).expect("bvh");
    let map = retarget_core::mapping::JointMap::from_report(&retarget_core::mapping::auto_map(&im.skeleton));
    let rig = retarget_core::behavior::locomotion::Rig::new(&im.skeleton, &im.frame, &map).expect("rig");
    let clip = &im.clips[0];
    let mut pose = im.skeleton.rest_local().to_vec();
    let mut first = pose.clone();
    clip.sample(&im.skeleton, 0.0, &mut first);
    clip.sample(&im.skeleton, clip.duration(), &mut pose);
    let (start, _) = rig.placement(&im.skeleton, &first);
    let (end, _) = rig.placement(&im.skeleton, &pose);
    assert!(start.distance(glam::Vec3::new(0.6, 0.0, 2.5)) > 2.0, "started at {start}");
    assert!(end.distance(glam::Vec3::new(0.6, 0.0, 2.5)) < 0.05, "stopped at {end}");
    // The nod starts when the walk ends, after the walk's own length (it is not 0).
    let w_end: f32 = stdout
        .lines()
        .find(|l| l.trim_start().starts_with("w "))
        .and_then(|l| l.split_whitespace().last())
        .and_then(|x| x.parse().ok())
        .expect("schedule line for w");
    assert!(w_end > 2.0, "{stdout}");
    // A frame rate that would make millions of frames is refused, nothing written.
    let out2 = d.path().join("fast.bvh");
    let (code, _, err) = retarget(&[
        "bml",
        "--target",
        demo.to_str().expect("p"),
        "--script",
        script.to_str().expect("p"),
        "--out",
        out2.to_str().expect("p"),
        "--fps",
        "100000",
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("--fps 100000") && !out2.exists(), "{err}");
}

/// A plain folder of clips (the built-in set's walks and gestures written as BVH, one of them in
/// a sub-folder, a GLB holding two of them, a broken file, a non-humanoid and a text file):
/// `behaviors --set FOLDER` moves every clip; the files that give none are listed with their
/// reasons. The library saved as a manifest reloads to the same set and writes the same summary.
#[test]
fn behaviors_reads_a_plain_folder_and_its_saved_manifest_the_same() {
    let d = tempfile::tempdir().expect("tempdir");
    let lib = d.path().join("library");
    std::fs::create_dir_all(lib.join("more")).expect("mkdir");
    let set = retarget_app::behaviors::load_set(None).expect("default set");
    let skeleton = retarget_core::canonical::skeleton();
    for (name, file) in [("walk", "walk.bvh"), ("wave", "more/wave.bvh"), ("idle", "idle.bvh")] {
        let c = set.clips.iter().find(|c| c.name == name).expect("clip");
        std::fs::write(lib.join(file), retarget_core::io::bvh::write(&skeleton, Some(c.clip()), None)).expect("write");
    }
    let two: Vec<&retarget_core::Clip> =
        set.clips.iter().filter(|c| c.name == "jog" || c.name == "nod").map(|c| c.clip()).collect();
    let canonical = retarget_core::Imported::from_motion(skeleton.clone(), Vec::new());
    std::fs::write(lib.join("pair.glb"), retarget_core::io::gltf::export_glb(&canonical, &two).expect("glb"))
        .expect("w");
    std::fs::write(lib.join("broken.bvh"), "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0").expect("write");
    std::fs::write(lib.join("stick.bvh"), BVH).expect("write");
    std::fs::write(lib.join("notes.txt"), "not motion").expect("write");
    let demo = d.path().join("demo.glb");
    std::fs::write(&demo, retarget_core::behavior::demo::glb()).expect("write");
    let run = |set: &std::path::Path, out: &std::path::Path| {
        let (code, stdout, err) = retarget(&[
            "behaviors",
            "--set",
            set.to_str().expect("utf-8"),
            "--target",
            demo.to_str().expect("utf-8"),
            "--out",
            out.to_str().expect("utf-8"),
        ]);
        assert_eq!(code, 0, "{err}\n{stdout}");
        let text = std::fs::read_to_string(out.join("summary.json")).expect("summary");
        serde_json::from_str::<serde_json::Value>(&text).expect("json")
    };
    let v = run(&lib, &d.path().join("out1"));
    let clips = v["clips"].as_array().expect("clips");
    let names: Vec<&str> = clips.iter().filter_map(|c| c["clip"].as_str()).collect();
    assert_eq!(names, ["idle", "more/wave", "pair: jog", "pair: nod", "walk"], "in name order");
    let category = |n: &str| clips.iter().find(|c| c["clip"] == n).map(|c| c["category"].clone());
    assert_eq!(category("walk"), Some(serde_json::json!("locomotion")));
    assert_eq!(category("pair: jog"), Some(serde_json::json!("locomotion")));
    assert_eq!(category("more/wave"), Some(serde_json::json!("gesture")));
    assert_eq!(category("idle"), Some(serde_json::json!("idle")));
    assert_eq!(category("pair: nod"), Some(serde_json::json!("head")));
    for c in clips {
        let f = std::path::PathBuf::from(c["file"].as_str().expect("file"));
        assert!(f.is_file(), "{} not written", f.display());
    }
    let skipped = v["skipped"].as_array().expect("skipped");
    let why = |f: &str| {
        skipped.iter().find(|s| s["file"].as_str().is_some_and(|p| p.ends_with(f))).map(|s| s["reason"].to_string())
    };
    assert!(why("broken.bvh").is_some_and(|r| r.contains("broken.bvh")), "{skipped:?}");
    assert!(why("stick.bvh").is_some_and(|r| r.contains("not a humanoid")), "{skipped:?}");
    assert_eq!(skipped.len(), 2, "{skipped:?}");
    // Saved as a manifest (speed and turn rate measured from the motion), it reloads to the
    // same set, and `behaviors` on it writes the same clips with the same figures.
    let loaded = retarget_app::behaviors::load_set(Some(&lib)).expect("library");
    let saved = retarget_app::library::save_manifest(&loaded, &lib).expect("save");
    let m = retarget_core::behavior::set::parse(&std::fs::read(&saved).expect("read")).expect("a valid manifest");
    let walk = m.clips.iter().find(|e| e.name == "walk").expect("walk");
    let speed = walk.params.speed.expect("speed measured");
    assert!((speed - 1.3).abs() < 0.2, "the walk's speed {speed} m/s (synthesised at 1.3)");
    let reloaded = retarget_app::behaviors::load_set(Some(&lib)).expect("manifest");
    assert_eq!(reloaded.manifest.clips, loaded.manifest.clips, "the same entries");
    assert!(reloaded.path.is_some(), "read from the manifest");
    let w = run(&lib, &d.path().join("out2"));
    let strip = |v: &serde_json::Value| -> Vec<serde_json::Value> {
        v["clips"]
            .as_array()
            .expect("clips")
            .iter()
            .map(|c| serde_json::json!([c["clip"], c["category"], c["frames"], c["metrics"]]))
            .collect()
    };
    assert_eq!(strip(&w), strip(&v), "the same summary from the manifest");
}

#[test]
fn vrm_writes_an_avatar_and_refuses_bad_meta_and_broken_files() {
    let d = tempfile::tempdir().expect("tempdir");
    let demo = d.path().join("demo.glb");
    std::fs::write(&demo, retarget_core::behavior::demo::glb()).expect("write the demo");
    let out = d.path().join("demo.vrm");
    let (t, o) = (demo.to_str().expect("utf-8"), out.to_str().expect("utf-8"));
    let (code, stdout, err) =
        retarget(&["vrm", "--target", t, "--out", o, "--meta", "title=Demo, the first,author=A;B"]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("VRM 1.0 avatar \"Demo, the first\""), "{stdout}");
    let (code, inspect, _) = retarget(&["inspect", o, "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&inspect).expect("json");
    assert_eq!(v["format"], "vrm");
    assert_eq!(v["restPose"]["kind"], "T-pose", "{}", v["restPose"]);
    assert_eq!(v["restPose"]["source"], "nodeTransforms", "the bind pose is the T-pose too");
    let (code, _, err) = retarget(&["vrm", "--target", t, "--out", o, "--meta", "colour=blue"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("unknown meta key \"colour\""), "{err}");
    let (code, _, err) = retarget(&["vrm", "--target", t, "--out", o, "--meta", "commercialUsage=sometimes"]);
    assert_eq!(code, 1);
    assert!(err.contains("personalNonProfit"), "{err}");
    let bad = d.path().join("bad.glb");
    std::fs::write(&bad, b"glTF\x02\x00\x00\x00").expect("write");
    let (code, _, err) = retarget(&["vrm", "--target", bad.to_str().expect("utf-8"), "--out", o]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("bad.glb"), "{err}");
}

#[test]
fn a_truncated_bvh_is_refused_alike_by_map_and_inspect() {
    let d = tempfile::tempdir().expect("tempdir");
    let f = d.path().join("cut.bvh");
    // Declares 40 frames, holds 3.
    std::fs::write(&f, BVH.replace("Frames: 3", "Frames: 40")).expect("write");
    let path = f.to_str().expect("utf-8 path");
    let (code, _, streamed) = retarget(&["map", path]);
    assert_eq!(code, 2, "{streamed}");
    let (code, _, whole) = retarget(&["inspect", path]);
    assert_eq!(code, 2, "{whole}");
    assert!(streamed.contains("cut.bvh: line 21: the file ends after 3 of the 40 frames"), "{streamed}");
    assert_eq!(streamed, whole, "map (streamed) and inspect (whole file) word it the same");
}
