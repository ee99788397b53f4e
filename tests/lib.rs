//! Helpers shared by the end-to-end tests: the third-party corpus, label files, the glTF validator.
//!
//! The corpus is read from `$RETARGET_CORPUS` (CI sets `../shared/corpus`, relative to the
//! repository root). When the variable is unset the corpus tests print that they are skipped.

use std::path::{Path, PathBuf};

use retarget_core::Imported;
use serde_json::Value;

pub mod variants;

/// Repository root.
#[must_use]
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

/// The corpus folder, or `None` (after printing "skipped") when `RETARGET_CORPUS` is unset.
///
/// # Panics
/// When the variable is set but the folder does not exist: a misconfigured CI must fail.
#[must_use]
pub fn corpus(test: &str) -> Option<PathBuf> {
    let Some(v) = std::env::var_os("RETARGET_CORPUS") else {
        // Written to the real stderr (not the captured test output) so a run shows the skip.
        use std::io::Write as _;
        let _ =
            writeln!(std::io::stderr(), "skipped {test}: RETARGET_CORPUS is not set (CI sets it to ../shared/corpus)");
        return None;
    };
    let p = PathBuf::from(v);
    let p = if p.is_absolute() { p } else { repo_root().join(p) };
    assert!(p.is_dir(), "RETARGET_CORPUS={} is not a folder", p.display());
    Some(p)
}

/// Files in `dir` whose extension (lower case) is one of `exts`, sorted.
#[must_use]
pub fn files_with(dir: &Path, exts: &[&str]) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> =
        std::fs::read_dir(dir).map(|rd| rd.filter_map(Result::ok).map(|e| e.path()).collect()).unwrap_or_default();
    v.retain(|p| {
        p.extension().and_then(|e| e.to_str()).is_some_and(|e| exts.contains(&e.to_ascii_lowercase().as_str()))
    });
    v.sort();
    v
}

/// The `.labels.json` next to a corpus file.
///
/// # Panics
/// When the label file is missing or not JSON.
#[must_use]
pub fn labels(file: &Path) -> Value {
    let mut p = file.as_os_str().to_owned();
    p.push(".labels.json");
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", PathBuf::from(&p).display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", PathBuf::from(&p).display()))
}

/// Every joint name a label file mentions (map, spineChain, twist, unmapped, extraJoints,
/// alternatives, partialMap), without nulls. `acceptAlso` is left out: some of its entries are
/// descriptions ("ENDSITE (node 0, the head end site)") rather than names.
#[must_use]
pub fn labelled_names(l: &Value) -> Vec<String> {
    let mut out = Vec::new();
    let mut push = |v: &Value| match v {
        Value::String(s) => out.push(s.clone()),
        Value::Array(a) => out.extend(a.iter().filter_map(|x| x.as_str().map(str::to_string))),
        _ => {}
    };
    for key in ["map", "partialMap", "alternatives"] {
        if let Some(o) = l.get(key).and_then(Value::as_object) {
            for v in o.values() {
                push(v);
            }
        }
    }
    for key in ["spineChain", "twist", "unmapped", "extraJoints"] {
        if let Some(v) = l.get(key) {
            push(v);
        }
    }
    out.sort();
    out.dedup();
    out
}

/// Loads a file through the app's loader (the same code path as the CLI and studio).
///
/// # Panics
/// When the file does not load.
#[must_use]
pub fn load(path: &Path) -> Imported {
    retarget_app::load::load_path(path, &retarget_app::load::LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// Result of running the Khronos glTF validator.
pub enum Validation {
    /// The report's error count and the report.
    Report(u64, Value),
    /// The validator is not installed (outside CI only).
    Unavailable(String),
}

/// Runs `tools/gltf-validator/validate.mjs` on a file.
///
/// # Panics
/// In CI (`CI` set) when node or the validator is missing.
#[must_use]
pub fn validate_gltf(file: &Path) -> Validation {
    let script = repo_root().join("tools/gltf-validator/validate.mjs");
    let installed = repo_root().join("tools/gltf-validator/node_modules/gltf-validator").is_dir();
    let out = if installed { std::process::Command::new("node").arg(&script).arg(file).output().ok() } else { None };
    let Some(out) = out else {
        let why = "the glTF validator is not installed (run `npm ci --prefix tools/gltf-validator`)".to_string();
        assert!(std::env::var_os("CI").is_none(), "{why}");
        return Validation::Unavailable(why);
    };
    let report: Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("validator output is not JSON ({e}): {}", String::from_utf8_lossy(&out.stderr)));
    let errors = report.pointer("/issues/numErrors").and_then(Value::as_u64).unwrap_or(u64::MAX);
    Validation::Report(errors, report)
}

/// World (model-space) positions of every joint at time `t` of a clip.
#[must_use]
pub fn positions_at(im: &Imported, clip: &retarget_core::Clip, t: f32) -> Vec<glam::Vec3> {
    let s = &im.skeleton;
    let mut local = s.rest_local().to_vec();
    clip.sample(s, t, &mut local);
    let mut m = vec![glam::Mat4::IDENTITY; s.len()];
    retarget_core::pose::local_to_model(s, &local, &mut m);
    m.iter().map(|x| x.w_axis.truncate()).collect()
}

/// The corpus's full walks (not cut short), for foot-slide and motion-quality sweeps.
pub const WALKS: &[&str] = &[
    "bvh/cmu_cgspeed_12_03_walk.bvh",
    "bvh/cmu_daz_friendly_02_02_walk.bvh",
    "bvh/animdrawings_fair1_zup_walk.bvh",
    "bvh/pymo_emotional_8walk_inches.bvh",
];

/// Canonical bones that acceptance counts as "core".
pub const CORE_BONES: &[&str] = &[
    "hips",
    "neck",
    "head",
    "leftShoulder",
    "leftUpperArm",
    "leftLowerArm",
    "leftHand",
    "leftUpperLeg",
    "leftLowerLeg",
    "leftFoot",
    "leftToes",
    "rightShoulder",
    "rightUpperArm",
    "rightLowerArm",
    "rightHand",
    "rightUpperLeg",
    "rightLowerLeg",
    "rightFoot",
    "rightToes",
];

/// The joint name of a label entry: `"ENDSITE (node 0, the head end site)"` names `ENDSITE`.
fn label_name(entry: &str) -> String {
    entry.split_once(" (").map_or(entry, |(name, _)| name).to_string()
}

/// Whether `predicted` (a joint name) is an accepted answer for `bone` under the labels
/// (`map`, `alternatives`, `acceptAlso`; a bone absent from `map` may be left unmapped).
#[must_use]
pub fn accepted(l: &Value, bone: &str, predicted: Option<&str>) -> bool {
    let expected = l.pointer(&format!("/map/{bone}")).and_then(Value::as_str);
    let mut alts: Vec<Option<String>> = Vec::new();
    for key in ["alternatives", "acceptAlso"] {
        match l.get(key).and_then(|o| o.get(bone)) {
            Some(Value::Array(a)) => alts.extend(a.iter().map(|v| v.as_str().map(label_name))),
            Some(Value::String(s)) => alts.push(Some(label_name(s))),
            Some(Value::Null) => alts.push(None),
            _ => {}
        }
    }
    if expected.is_none() {
        alts.push(None);
    }
    let pred = predicted.map(str::to_string);
    expected.map(str::to_string) == pred || alts.contains(&pred)
}

/// Every character file of `models/` and `characters/` (glTF/GLB/VRM/VRMA and FBX), sorted by folder.
#[must_use]
pub fn character_files(c: &Path) -> Vec<PathBuf> {
    let exts = ["gltf", "glb", "vrm", "vrma", "fbx"];
    let mut v = files_with(&c.join("models"), &exts);
    v.extend(files_with(&c.join("characters"), &exts));
    v
}

/// The humanoid corpus files the mapping acceptance covers (BVH, glTF/GLB/VRM/VRMA and FBX).
#[must_use]
pub fn humanoid_files(c: &Path) -> Vec<PathBuf> {
    let mut v = files_with(&c.join("bvh"), &["bvh"]);
    v.extend(character_files(c));
    v.retain(|f| labels(f).get("humanoid").and_then(Value::as_bool) == Some(true));
    v
}

/// The non-humanoid corpus files (BVH, glTF and FBX).
#[must_use]
pub fn non_humanoid_files(c: &Path) -> Vec<PathBuf> {
    let mut v = files_with(&c.join("bvh"), &["bvh"]);
    v.extend(character_files(c));
    v.retain(|f| labels(f).get("humanoid").and_then(Value::as_bool) == Some(false));
    v
}

/// Every joint renamed `j0..jN` (names carry nothing).
#[must_use]
pub fn renamed(im: &Imported) -> Imported {
    variants::renamed(im).imported
}

/// Sibling order shuffled (deterministically from `seed`): joints are listed in a scrambled order
/// so the depth-first rebuild visits children in another order.
#[must_use]
pub fn shuffled(im: &Imported, seed: u64) -> Imported {
    let n = im.skeleton.len();
    let mut order: Vec<usize> = (0..n).collect();
    let mut x = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
    for i in (1..n).rev() {
        x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        let k = (x >> 33) as usize % (i + 1);
        order.swap(i, k);
    }
    variants::reordered(im, "shuffled", &order).imported
}

/// Left and right swapped in every joint name (`Left`/`Right`, `.L`/`.R`, `_l`/`_r`, `l_`/`r_`,
/// `L `/`R `): names now contradict the geometry.
#[must_use]
pub fn sides_swapped(im: &Imported) -> Imported {
    variants::names_changed(im, "sides swapped", &|_, name| swap_side_name(name)).imported
}

/// Left and right exchanged in one joint name (`Left`/`Right`, `.L`/`.R`, `_l`/`_r`, `l_`/`r_`,
/// `L `/`R `, `lShldr`/`rShldr`).
#[must_use]
pub fn swap_side_name(name: &str) -> String {
    let swap = |name: &str| -> String {
        let pairs = [
            ("Left", "Right"),
            ("left", "right"),
            ("LEFT", "RIGHT"),
            (".L", ".R"),
            (".l", ".r"),
            ("_L", "_R"),
            ("_l", "_r"),
            (" L ", " R "),
        ];
        let mut s = name.to_string();
        for (i, (a, b)) in pairs.iter().enumerate() {
            s = s.replace(a, &format!("\u{1}{i}a\u{1}")).replace(b, &format!("\u{1}{i}b\u{1}"));
        }
        for (i, (a, b)) in pairs.iter().enumerate() {
            s = s.replace(&format!("\u{1}{i}a\u{1}"), b).replace(&format!("\u{1}{i}b\u{1}"), a);
        }
        // Single-letter prefixes: l_hand / r_hand, lShldr / rShldr, LThumb / RThumb.
        let b: Vec<char> = s.chars().collect();
        if b.len() > 2 {
            let second_upper_or_sep = b[1] == '_' || b[1].is_ascii_uppercase();
            match b[0] {
                'l' | 'L' | 'r' | 'R' if second_upper_or_sep => {
                    let c = match b[0] {
                        'l' => 'r',
                        'r' => 'l',
                        'L' => 'R',
                        _ => 'L',
                    };
                    s = std::iter::once(c).chain(b[1..].iter().copied()).collect();
                }
                _ => {}
            }
        }
        s
    };
    swap(name)
}

/// Runs the `retarget` CLI in-process (the real code path); returns (exit code, stdout, stderr).
pub fn run_cli(args: &[&std::ffi::OsStr]) -> (i32, String, String) {
    let mut argv: Vec<std::ffi::OsString> = vec!["retarget".into()];
    argv.extend(args.iter().map(|a| a.to_os_string()));
    let (mut out, mut err) = (Vec::new(), Vec::new());
    let code = match retarget_app::cli::parse(argv, &mut out, &mut err, retarget_app::cli::Terminals::default()) {
        #[allow(clippy::expect_used)]
        Ok(c) => retarget_app::cli::run(c.command.as_ref().expect("subcommand"), &mut out, &mut err),
        Err(code) => code,
    };
    (code, String::from_utf8_lossy(&out).into_owned(), String::from_utf8_lossy(&err).into_owned())
}

/// `f` of every file, in the files' order, on a few threads (the corpus sweeps are thousands of
/// mappings or dozens of transfers).
///
/// # Panics
/// When a worker panics.
#[allow(clippy::expect_used)]
pub fn in_parallel<T: Send>(files: &[PathBuf], f: impl Fn(&Path) -> T + Sync) -> Vec<(usize, T)> {
    use std::sync::{
        Mutex,
        atomic::{AtomicUsize, Ordering},
    };
    let next = AtomicUsize::new(0);
    let results = Mutex::new(Vec::new());
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get()).min(8);
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(file) = files.get(i) else { break };
                    let r = f(file);
                    results.lock().expect("results").push((i, r));
                }
            });
        }
    });
    let mut results = results.into_inner().expect("results");
    results.sort_by_key(|r| r.0);
    results
}

/// Writes a test file and returns its path.
#[allow(clippy::expect_used)]
pub fn write_file(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).expect("write test file");
    p
}

/// Copies a file a test built into `$RETARGET_KEEP` when that names a folder, so a person can
/// open it in the studio or another tool (the ARKit-morph avatar, the gltfpack outputs).
pub fn keep(file: &Path) {
    if let (Some(dir), Some(name)) = (std::env::var_os("RETARGET_KEEP"), file.file_name()) {
        let to = Path::new(&dir).join(name);
        if let Err(e) = std::fs::create_dir_all(&dir).and_then(|()| std::fs::copy(file, &to)) {
            println!("could not keep {}: {e}", to.display());
        }
    }
}

/// `retarget inspect FILE` exits 2 with nothing on stdout and a message that names the file
/// and contains every `needle`.
pub fn rejects(path: &Path, needles: &[&str]) {
    let (code, out, err) = run_cli(&["inspect".as_ref(), path.as_os_str()]);
    assert_eq!(code, retarget_app::cli::EXIT_INPUT, "exit code for {}: stdout {out} stderr {err}", path.display());
    assert!(out.is_empty(), "nothing on stdout on failure: {out}");
    assert!(err.contains(&path.display().to_string()), "message names the file: {err}");
    for n in needles {
        assert!(err.contains(n), "message for {} should contain {n:?}: {err}", path.display());
    }
}

/// The morph targets of [`talking_fbx`]: name and the offset of each of its face grid's 3×3
/// vertices (row-major from the top left, as the character sees it from the front).
pub const TALKING_FBX_SHAPES: [(&str, [[f32; 3]; 9]); 4] = {
    const Z: [f32; 3] = [0.0, 0.0, 0.0];
    const DOWN: [f32; 3] = [0.0, -0.03, 0.0];
    const LID: [f32; 3] = [0.0, -0.012, 0.0];
    const UP: [f32; 3] = [0.0, 0.01, 0.0];
    [
        ("jawOpen", [Z, Z, Z, Z, Z, Z, DOWN, DOWN, DOWN]),
        ("eyeBlinkLeft", [Z, Z, LID, Z, Z, Z, Z, Z, Z]),
        ("eyeBlinkRight", [LID, Z, Z, Z, Z, Z, Z, Z, Z]),
        ("blendShape1.mouthSmile", [Z, Z, Z, UP, Z, UP, Z, Z, Z]),
    ]
};

/// An ASCII FBX 7.4 written here: the canonical humanoid skeleton as limb nodes (metres, Y up),
/// and a face on its head, a 3×3 grid of vertices (8 triangles as 4 quads) 12 cm in front of
/// the head joint, with the blend shapes [`TALKING_FBX_SHAPES`] (a blend-shape deformer, one
/// channel and one shape geometry each, as Maya and Blender write them).
#[must_use]
pub fn talking_fbx() -> String {
    use std::fmt::Write as _;
    let s = retarget_core::canonical::skeleton();
    let list = |v: &[f32]| v.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(",");
    let mut objects = String::new();
    let mut connections = String::new();
    for j in 0..s.len() {
        let t = s.rest_local()[j].translation;
        let (model, attr) = (1000 + j, 5000 + j);
        let _ = write!(
            objects,
            "\tNodeAttribute: {attr}, \"NodeAttribute::\", \"LimbNode\" {{\n\t\tTypeFlags: \"Skeleton\"\n\t}}\n\tModel: {model}, \"Model::{name}\", \"LimbNode\" {{\n\t\tVersion: 232\n\t\tProperties70:  {{\n\t\t\tP: \"Lcl Translation\", \"Lcl Translation\", \"\", \"A\",{x},{y},{z}\n\t\t}}\n\t}}\n",
            name = s.name(j),
            x = t.x,
            y = t.y,
            z = t.z
        );
        let parent = s.parent(j).map_or(0, |p| 1000 + p);
        let _ = writeln!(connections, "\tC: \"OO\",{model},{parent}\n\tC: \"OO\",{attr},{model}");
    }
    // The face grid: x from the character's right to its left (+x is its left, facing +z).
    let mut grid = Vec::new();
    for row in 0..3 {
        for col in 0..3 {
            grid.extend([-0.04 + 0.04 * col as f32, 0.04 - 0.04 * row as f32, 0.0]);
        }
    }
    let quads = [[0, 3, 4, 1], [1, 4, 5, 2], [3, 6, 7, 4], [4, 7, 8, 5]];
    let polygon: Vec<String> = quads
        .iter()
        .flat_map(|q| [q[0].to_string(), q[1].to_string(), q[2].to_string(), format!("{}", -q[3] - 1)])
        .collect();
    let head = s.find("head").expect("the canonical skeleton has a head");
    let _ = write!(
        objects,
        "\tModel: 20, \"Model::Face\", \"Mesh\" {{\n\t\tVersion: 232\n\t\tProperties70:  {{\n\t\t\tP: \"Lcl Translation\", \"Lcl Translation\", \"\", \"A\",0,0.08,0.12\n\t\t}}\n\t}}\n\tGeometry: 30, \"Geometry::Face\", \"Mesh\" {{\n\t\tVertices: *27 {{\n\t\t\ta: {}\n\t\t}}\n\t\tPolygonVertexIndex: *16 {{\n\t\t\ta: {}\n\t\t}}\n\t}}\n\tDeformer: 40, \"Deformer::Face\", \"BlendShape\" {{\n\t\tVersion: 100\n\t}}\n",
        list(&grid),
        polygon.join(",")
    );
    let _ = write!(connections, "\tC: \"OO\",20,{}\n\tC: \"OO\",30,20\n\tC: \"OO\",40,30\n", 1000 + head);
    for (k, (name, offsets)) in TALKING_FBX_SHAPES.iter().enumerate() {
        let moved: Vec<usize> = (0..9).filter(|&v| offsets[v] != [0.0; 3]).collect();
        let idx: Vec<String> = moved.iter().map(ToString::to_string).collect();
        let off: Vec<f32> = moved.iter().flat_map(|&v| offsets[v]).collect();
        let (channel, shape) = (50 + k, 60 + k);
        let _ = write!(
            objects,
            "\tDeformer: {channel}, \"SubDeformer::{name}\", \"BlendShapeChannel\" {{\n\t\tVersion: 100\n\t\tDeformPercent: 0\n\t\tFullWeights: *1 {{\n\t\t\ta: 100\n\t\t}}\n\t}}\n\tGeometry: {shape}, \"Geometry::{name}\", \"Shape\" {{\n\t\tVersion: 100\n\t\tIndexes: *{n} {{\n\t\t\ta: {idx}\n\t\t}}\n\t\tVertices: *{n3} {{\n\t\t\ta: {off}\n\t\t}}\n\t}}\n",
            n = idx.len(),
            n3 = off.len(),
            idx = idx.join(","),
            off = list(&off)
        );
        let _ = write!(connections, "\tC: \"OO\",{channel},40\n\tC: \"OO\",{shape},{channel}\n");
    }
    format!(
        "; FBX 7.4.0 project file\nFBXHeaderExtension:  {{\n\tFBXHeaderVersion: 1003\n\tFBXVersion: 7400\n}}\nGlobalSettings:  {{\n\tVersion: 1000\n\tProperties70:  {{\n\t\tP: \"UpAxis\", \"int\", \"Integer\", \"\",1\n\t\tP: \"UpAxisSign\", \"int\", \"Integer\", \"\",1\n\t\tP: \"FrontAxis\", \"int\", \"Integer\", \"\",2\n\t\tP: \"FrontAxisSign\", \"int\", \"Integer\", \"\",1\n\t\tP: \"CoordAxis\", \"int\", \"Integer\", \"\",0\n\t\tP: \"CoordAxisSign\", \"int\", \"Integer\", \"\",1\n\t\tP: \"UnitScaleFactor\", \"double\", \"Number\", \"\",100\n\t}}\n}}\nObjects:  {{\n{objects}}}\nConnections:  {{\n{connections}}}\n"
    )
}
