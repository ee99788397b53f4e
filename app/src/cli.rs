//! Headless command-line interface. Exit codes: 0 success, 2 unreadable or malformed input,
//! 1 anything else (bad arguments, failed writes).

use std::{
    ffi::OsString,
    io::Write,
    path::{Path, PathBuf},
};

use clap::{Args, Parser, Subcommand};
use retarget_core::{Imported, io::MeshKind, mapping};
use serde_json::json;

use crate::load::{self, LoadError, LoadOptions};

/// Exit code: success.
pub const EXIT_OK: i32 = 0;
/// Exit code: anything else (bad arguments, failed output).
pub const EXIT_OTHER: i32 = 1;
/// Exit code: input cannot be read or is malformed.
pub const EXIT_INPUT: i32 = 2;
/// Exit code of `map`: the skeleton is not a humanoid (the report is still printed).
pub const EXIT_NOT_HUMANOID: i32 = 3;

/// Retarget Studio: automatic joint mapping and motion retargeting for humanoid characters.
#[derive(Parser, Debug)]
#[command(name = "retarget", version, about, args_conflicts_with_subcommands = true)]
pub struct Cli {
    /// Subcommand; without one the studio opens.
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Files to open in the studio (BVH, glTF, GLB, VRM, VRMA).
    pub files: Vec<PathBuf>,
    /// Studio: render a few frames, save a screenshot to this PNG and quit (for CI and docs).
    #[arg(long, value_name = "PNG")]
    pub smoke: Option<PathBuf>,
}

/// Headless subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Print a file's joint tree, units, axes, rest pose, skins, meshes, clips and warnings.
    Inspect(InspectArgs),
    /// Guess the joint map to the canonical humanoid, with confidence and runner-up per bone.
    Map(MapArgs),
    /// Retarget a clip onto another character and write BVH or GLB.
    Transfer(TransferArgs),
    /// Render a file, or a retarget side by side with foot paths, to a PNG (no window needed).
    Render(RenderArgs),
    /// Retarget a whole behavior set (default: the built-in one) onto a character.
    Behaviors(BehaviorsArgs),
    /// Run the behavior battery (gaze, nod, shake, reaches) on a character and print each measure.
    TestBehaviors(TestBehaviorsArgs),
    /// Perform a BML script on a character and write it as BVH or GLB.
    Bml(BmlArgs),
}

/// `retarget bml`.
#[derive(Args, Debug)]
pub struct BmlArgs {
    /// The character (BVH, glTF, GLB, VRM, FBX).
    #[arg(long)]
    pub target: PathBuf,
    /// The script (BML 1.0 subset: gaze, head, animation, reach, pointing).
    #[arg(long)]
    pub script: PathBuf,
    /// Output file: `.bvh` or `.glb`.
    #[arg(long)]
    pub out: PathBuf,
    /// A named scene object for targets, `NAME=X,Y,Z` in metres (repeatable).
    #[arg(long = "object", value_name = "NAME=X,Y,Z", value_parser = parse_object)]
    pub objects: Vec<(String, glam::Vec3)>,
    /// Mapping file for the target (default: the automatic map).
    #[arg(long, value_name = "MAP")]
    pub target_map: Option<PathBuf>,
    /// The behavior set whose clips `animation` plays (default: the built-in one).
    #[arg(long, value_name = "DIR_OR_MANIFEST")]
    pub set: Option<PathBuf>,
    /// Frames per second of the output.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f32,
}

/// Parses `NAME=X,Y,Z`.
fn parse_object(s: &str) -> Result<(String, glam::Vec3), String> {
    let (name, xyz) = s.split_once('=').ok_or_else(|| format!("{s:?} is not NAME=X,Y,Z"))?;
    let v: Vec<f32> = xyz
        .split(',')
        .map(|x| x.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("{xyz:?} is not three numbers"))?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|c| c.is_finite()) && !name.trim().is_empty() => {
            Ok((name.trim().to_string(), glam::Vec3::new(*x, *y, *z)))
        }
        _ => Err(format!("{s:?} is not NAME=X,Y,Z")),
    }
}

/// `retarget test-behaviors`.
#[derive(Args, Debug)]
pub struct TestBehaviorsArgs {
    /// The character (BVH, glTF, GLB, VRM, FBX).
    #[arg(long)]
    pub target: PathBuf,
    /// Mapping file for the target (default: the automatic map).
    #[arg(long, value_name = "MAP")]
    pub target_map: Option<PathBuf>,
    /// Also write the measures as JSON.
    #[arg(long, value_name = "R.json")]
    pub report: Option<PathBuf>,
    /// Also render each test's measured pose, with its target, to a PNG in this folder.
    #[arg(long, value_name = "DIR")]
    pub frames: Option<PathBuf>,
}

/// Output format of `behaviors`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutFormat {
    /// One BVH per clip with the target's joints.
    Bvh,
    /// One GLB per clip: the target character with the clip as its animation.
    Glb,
}

/// `retarget behaviors`.
#[derive(Args, Debug)]
pub struct BehaviorsArgs {
    /// The behavior set: a folder holding `manifest.json`, or a manifest file (default: the
    /// built-in set).
    #[arg(long, value_name = "DIR_OR_MANIFEST")]
    pub set: Option<PathBuf>,
    /// The character that receives the set (BVH, glTF, GLB, VRM, FBX).
    #[arg(long)]
    pub target: PathBuf,
    /// Output folder (created if missing); gets one file per clip and `summary.json`.
    #[arg(long)]
    pub out: PathBuf,
    /// Output format.
    #[arg(long, value_enum, default_value = "bvh")]
    pub format: OutFormat,
    /// Mapping file for the target (default: the automatic map).
    #[arg(long, value_name = "MAP")]
    pub target_map: Option<PathBuf>,
    /// Process every N-th clip starting at I (0-based), e.g. `--shard 0/4`, so large libraries
    /// can be split across machines.
    #[arg(long, value_name = "I/N", value_parser = parse_shard)]
    pub shard: Option<(usize, usize)>,
    /// Skip foot-plant enforcement.
    #[arg(long)]
    pub no_footplant: bool,
}

/// Parses `I/N` with `I < N`.
pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (i, n) = s.split_once('/').ok_or_else(|| format!("{s:?}: expected I/N, e.g. 0/4"))?;
    let i: usize = i.trim().parse().map_err(|_| format!("{s:?}: I is not a number"))?;
    let n: usize = n.trim().parse().map_err(|_| format!("{s:?}: N is not a number"))?;
    if n == 0 || i >= n {
        return Err(format!("{s:?}: need 0 <= I < N"));
    }
    Ok((i, n))
}

/// `retarget render`.
#[derive(Args, Debug)]
pub struct RenderArgs {
    /// The file to render (omit with --source and --target).
    pub file: Option<PathBuf>,
    /// Output PNG.
    #[arg(long)]
    pub out: PathBuf,
    /// Side-by-side mode: the clip to transfer.
    #[arg(long, requires = "target", conflicts_with = "file")]
    pub source: Option<PathBuf>,
    /// Side-by-side mode: the character that receives it.
    #[arg(long, requires = "source")]
    pub target: Option<PathBuf>,
    /// Which clip (default: the first).
    #[arg(long)]
    pub clip: Option<String>,
    /// Frame of the clip (default 0; the rest pose when the file has no clip).
    #[arg(long, default_value_t = 0)]
    pub frame: usize,
    /// Image size.
    #[arg(long, default_value = "960x540", value_parser = crate::render::parse_size)]
    pub size: (u32, u32),
    /// Camera.
    #[arg(long, value_enum, default_value = "three-quarter")]
    pub view: crate::render::ViewPreset,
    /// Draw only the skeleton, not the skinned meshes.
    #[arg(long)]
    pub skeleton_only: bool,
}

/// Root-translation scaling for `transfer`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum RootScaleArg {
    /// Ratio of rest hip heights above the floor.
    HipHeight,
    /// Ratio of thigh + shin lengths.
    LegLength,
}

/// `retarget transfer`.
#[derive(Args, Debug)]
pub struct TransferArgs {
    /// The clip to transfer (BVH, glTF, GLB, VRM, VRMA).
    #[arg(long)]
    pub source: PathBuf,
    /// The character that receives it (BVH, glTF, GLB, VRM).
    #[arg(long)]
    pub target: PathBuf,
    /// Output file: `.bvh` (the target's joints, one frame per source frame) or `.glb` (the
    /// target character with the clip as an animation).
    #[arg(long)]
    pub out: PathBuf,
    /// Mapping file for the source (default: the automatic map).
    #[arg(long, value_name = "MAP")]
    pub source_map: Option<PathBuf>,
    /// Mapping file for the target (default: the automatic map).
    #[arg(long, value_name = "MAP")]
    pub target_map: Option<PathBuf>,
    /// Which clip of the source (default: the first).
    #[arg(long)]
    pub clip: Option<String>,
    /// Skip foot-plant enforcement.
    #[arg(long)]
    pub no_footplant: bool,
    /// How the root translation is scaled.
    #[arg(long, value_enum, default_value = "hip-height")]
    pub root_scale: RootScaleArg,
    /// Write the quality metrics (with and without foot-plant enforcement) as JSON.
    #[arg(long, value_name = "REPORT.json")]
    pub report: Option<PathBuf>,
}

/// `retarget map`.
#[derive(Args, Debug)]
pub struct MapArgs {
    /// The character or motion file.
    pub file: PathBuf,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also write the map as a mapping file (`.map.json`).
    #[arg(long, value_name = "OUT.map.json")]
    pub save: Option<PathBuf>,
    /// Unit and axis overrides.
    #[command(flatten)]
    pub frame: FrameArgs,
}

/// Unit and axis overrides shared by subcommands.
#[derive(Args, Debug, Clone, Default)]
pub struct FrameArgs {
    /// Up axis of the file: x, y, z, -x, -y, -z (default: detected).
    #[arg(long, value_parser = load::parse_axis)]
    pub up: Option<retarget_core::Axis>,
    /// Length unit of the file: m, dm, cm, mm, in, ft, asf, or metres per unit (default: detected).
    #[arg(long, value_parser = load::parse_unit)]
    pub unit: Option<(String, f32)>,
}

impl FrameArgs {
    fn options(&self) -> LoadOptions {
        LoadOptions { up: self.up, unit: self.unit.clone() }
    }
}

/// `retarget inspect`.
#[derive(Args, Debug)]
pub struct InspectArgs {
    /// The file to inspect.
    pub file: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Unit and axis overrides.
    #[command(flatten)]
    pub frame: FrameArgs,
}

/// Parses arguments; on `--help`/`--version` or a usage error, prints and returns the exit code.
pub fn parse(args: Vec<OsString>, out: &mut dyn Write, err: &mut dyn Write) -> Result<Cli, i32> {
    Cli::try_parse_from(args).map_err(|e| {
        let code = if e.use_stderr() { EXIT_OTHER } else { EXIT_OK };
        let text = e.render().ansi().to_string();
        let _ = if e.use_stderr() { write!(err, "{text}") } else { write!(out, "{text}") };
        code
    })
}

/// Runs a headless subcommand and returns the process exit code.
pub fn run(command: &Command, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    match command {
        Command::Inspect(a) => inspect(a, out, err),
        Command::Map(a) => map(a, out, err),
        Command::Transfer(a) => transfer(a, out, err),
        Command::Render(a) => render(a, out, err),
        Command::Behaviors(a) => behaviors(a, out, err),
        Command::TestBehaviors(a) => test_behaviors(a, out, err),
        Command::Bml(a) => bml(a, out, err),
    }
}

/// `bml`: parse and schedule the script, move the behavior set's clips it names (and its
/// idle, as the base) onto the character, perform, write.
fn bml(a: &BmlArgs, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    use retarget_core::behavior::bml;
    let ext = a.out.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    if !matches!(ext.as_deref(), Some("bvh" | "glb")) {
        return fail(err, EXIT_OTHER, format!("{}: the output must be .bvh or .glb", a.out.display()));
    }
    if !(1.0..=240.0).contains(&a.fps) {
        return fail(err, EXIT_OTHER, format!("--fps {} is outside 1 to 240 frames per second", a.fps));
    }
    let text = match std::fs::read(&a.script) {
        Ok(b) => String::from_utf8_lossy(&b).into_owned(),
        Err(e) => return fail(err, EXIT_INPUT, format!("{}: cannot read the script: {e}", a.script.display())),
    };
    let script = match bml::parse(&text) {
        Ok(s) => s,
        Err(e) => return fail(err, EXIT_INPUT, format!("{}: {e}", a.script.display())),
    };
    let set = match crate::behaviors::load_set(a.set.as_deref()) {
        Ok(s) => s,
        Err(msg) => return fail(err, EXIT_INPUT, msg),
    };
    let (tgt, map) = match load_mapped(&a.target, a.target_map.as_deref(), err) {
        Ok(x) => x,
        Err(code) => return code,
    };
    let body = match retarget_core::behavior::controllers::Body::new(&tgt.skeleton, &tgt.frame, &map) {
        Ok(b) => b,
        Err(e) => return fail(err, EXIT_OTHER, format!("{}: cannot perform behaviors: {e}", a.target.display())),
    };
    // The clips the script names, and the idle, moved onto the character.
    let wanted: Vec<usize> = (0..set.clips.len())
        .filter(|&i| {
            let n = &set.clips[i].name;
            n == "idle"
                || script.behaviors.iter().any(|b| matches!(&b.kind, bml::Kind::Animation { name } if name == n))
        })
        .collect();
    let target = crate::behaviors::Mapped { imported: tgt, map };
    let moved: Vec<crate::behaviors::Transferred> =
        crate::behaviors::transfer_set(&set, &wanted, &target, retarget_core::retarget::RetargetOptions::default())
            .into_iter()
            .filter_map(Result::ok)
            .collect();
    let clip = |name: &str| moved.iter().find(|t| t.name == name).map(|t| &t.clip);
    let walks = script.behaviors.iter().any(|b| matches!(b.kind, bml::Kind::Locomotion { .. }));
    let walker = if walks { crate::behaviors::walker(&set, &target) } else { None };
    let objects = |name: &str| a.objects.iter().find(|(n, _)| n == name).map(|(_, p)| *p);
    let skel = &target.imported.skeleton;
    let base = |t: f32, p: &mut [retarget_core::Transform]| match clip("idle") {
        Some(c) if c.duration() > 0.0 => c.sample(skel, t % c.duration(), p),
        _ => p.copy_from_slice(skel.rest_local()),
    };
    let timed = match bml::schedule(&script, &|k| match k {
        bml::Kind::Animation { name } => clip(name).map(retarget_core::Clip::duration),
        bml::Kind::Locomotion { target, speed } => {
            let to = match target {
                bml::Target::Point(p) => Some(*p),
                bml::Target::Object(name) => objects(name),
            };
            // How long the walk from where the character stands takes.
            Some(match (&walker, to) {
                (Some(w), Some(to)) => {
                    let mut standing = skel.rest_local().to_vec();
                    base(0.0, &mut standing);
                    let (at, heading) = w.rig.placement(skel, &standing);
                    let walk =
                        retarget_core::behavior::locomotion::Walk { waypoints: vec![to], speed: *speed, fps: a.fps };
                    retarget_core::behavior::locomotion::duration(&w.gaits, at, heading, &walk)
                }
                _ => 4.0,
            })
        }
        _ => None,
    }) {
        Ok(t) => t,
        Err(e) => return fail(err, EXIT_INPUT, format!("{}: {e}", a.script.display())),
    };
    let animation = |name: &str, t: f32, p: &mut [retarget_core::Transform]| match clip(name) {
        Some(c) => {
            c.sample(skel, t.min(c.duration()), p);
            true
        }
        None => false,
    };
    let stage = bml::Stage {
        body: &body,
        skeleton: skel,
        base: &base,
        animation: &animation,
        objects: &objects,
        walker: walker.as_ref(),
    };
    let poses = match bml::perform(&stage, &timed, a.fps) {
        Ok(p) => p,
        Err(e) => return fail(err, EXIT_INPUT, format!("{}: {e}", a.script.display())),
    };
    let name = a.script.file_stem().and_then(|s| s.to_str()).unwrap_or("bml");
    let baked = match retarget_core::retarget::poses_to_clip(name, 1.0 / a.fps.max(1.0), skel, &poses) {
        Ok(c) => c,
        Err(e) => return fail(err, EXIT_OTHER, format!("cannot build the clip: {e}")),
    };
    let bytes = match crate::behaviors::encode(
        &target.imported,
        &baked,
        if ext.as_deref() == Some("glb") {
            crate::behaviors::ExportFormat::Glb
        } else {
            crate::behaviors::ExportFormat::Bvh
        },
    ) {
        Ok(b) => b,
        Err(e) => return fail(err, EXIT_OTHER, format!("cannot write the output: {e}")),
    };
    if let Err(e) = crate::save::write_atomic(&a.out, &bytes) {
        return fail(err, EXIT_OTHER, format!("{}: cannot write: {e}", a.out.display()));
    }
    let _ = writeln!(out, "wrote {} ({} frames at {} fps)", a.out.display(), poses.len(), a.fps);
    for t in &timed {
        let [s0, r, st, re, e] = t.times;
        let _ =
            writeln!(out, "  {:12} start {s0:6.2}  ready {r:6.2}  stroke {st:6.2}  relax {re:6.2}  end {e:6.2}", t.id);
    }
    EXIT_OK
}

/// `test-behaviors`: the battery of `core::controllers` on the character standing in its rest
/// pose. Exit 0 when every test meets its bar, 1 when one does not.
fn test_behaviors(a: &TestBehaviorsArgs, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let (tgt, map) = match load_mapped(&a.target, a.target_map.as_deref(), err) {
        Ok(x) => x,
        Err(code) => return code,
    };
    let body = match retarget_core::behavior::controllers::Body::new(&tgt.skeleton, &tgt.frame, &map) {
        Ok(b) => b,
        Err(e) => return fail(err, EXIT_OTHER, format!("{}: cannot run the behaviors: {e}", a.target.display())),
    };
    let trials = retarget_core::behavior::controllers::battery_trials(&body, &tgt.skeleton, tgt.skeleton.rest_local());
    if let Some(dir) = &a.frames {
        if let Err(e) = std::fs::create_dir_all(dir) {
            return fail(err, EXIT_OTHER, format!("{}: cannot create the folder: {e}", dir.display()));
        }
        let ctx = match retarget_renderer::RenderContext::headless() {
            Ok(c) => c,
            Err(e) => return fail(err, EXIT_OTHER, e.to_string()),
        };
        for t in &trials {
            let path = dir.join(format!("{}.png", crate::behaviors::file_stem(&t.result.name.replace(' ', "_"))));
            // Gazes from the front, with the line of sight to the target drawn 60 cm long;
            // nods from the side; reaches from the front left.
            let (view, markers, rays) = match (t.gaze_origin, t.target) {
                (Some(o), Some(target)) => {
                    let end = o + (target - o).normalize_or_zero() * 0.6;
                    (crate::render::ViewPreset::Front, vec![end], vec![(o, end)])
                }
                (None, Some(target)) => (crate::render::ViewPreset::ThreeQuarter, vec![target], Vec::new()),
                _ => (crate::render::ViewPreset::Side, Vec::new(), Vec::new()),
            };
            let req =
                crate::render::RenderRequest { out: &path, size: (640, 480), view, frame: 0, skeleton_only: false };
            if let Err(e) = crate::render::render_pose(&ctx, &tgt, &t.pose, &markers, &rays, &req) {
                return fail(err, EXIT_OTHER, e);
            }
        }
    }
    let mut results: Vec<retarget_core::behavior::controllers::TestResult> =
        trials.into_iter().map(|t| t.result).collect();
    // Walking, with the default set's walking clips moved onto the character.
    let target = crate::behaviors::Mapped { imported: tgt, map };
    let set = crate::behaviors::load_set(None).ok();
    let walker = set.as_ref().and_then(|set| crate::behaviors::walker(set, &target));
    // It stands as in the set's idle (a T-pose rest is not how anyone stands).
    let skel = &target.imported.skeleton;
    let mut standing = skel.rest_local().to_vec();
    if let Some(set) = &set {
        let idle: Vec<usize> = (0..set.clips.len()).filter(|&i| set.clips[i].name == "idle").collect();
        if let Some(Ok(t)) =
            crate::behaviors::transfer_set(set, &idle, &target, retarget_core::retarget::RetargetOptions::default())
                .into_iter()
                .next()
        {
            t.clip.sample(skel, 0.0, &mut standing);
        }
    }
    match &walker {
        Some(w) => results.extend(crate::behaviors::walk_tests(w, skel, &standing)),
        None => results.push(retarget_core::behavior::controllers::TestResult {
            name: "walk to a point and back: no walking clip makes a step cycle on this character".into(),
            value: f32::NAN,
            unit: "",
            bar: "walks".into(),
            pass: false,
        }),
    }
    let _ = writeln!(out, "{:40} {:>9}  {:22} result", "test", "measure", "bar");
    for r in &results {
        let _ = writeln!(
            out,
            "{:40} {:>6.*} {:3} {:22} {}",
            r.name,
            crate::behaviors::measure_decimals(r.unit),
            r.value,
            r.unit,
            r.bar,
            if r.pass { "pass" } else { "FAIL" }
        );
    }
    let passed = results.iter().filter(|r| r.pass).count();
    let _ = writeln!(out, "{passed} of {} tests pass", results.len());
    if let Some(path) = &a.report {
        let report = json!({ "target": a.target.display().to_string(), "passed": passed, "tests": results });
        let text = serde_json::to_string_pretty(&report).unwrap_or_default();
        if let Err(e) = crate::save::write_atomic(path, text.as_bytes()) {
            return fail(err, EXIT_OTHER, format!("{}: cannot write the report: {e}", path.display()));
        }
    }
    if passed == results.len() { EXIT_OK } else { EXIT_OTHER }
}

/// Writes `error: msg` and returns `code`.
fn fail(err: &mut dyn Write, code: i32, msg: String) -> i32 {
    let _ = writeln!(err, "error: {msg}");
    code
}

/// Loads a character and maps it (from `map_file`, else automatically); on failure the error
/// is written and its exit code returned.
fn load_mapped(
    path: &Path,
    map_file: Option<&Path>,
    err: &mut dyn Write,
) -> Result<(Imported, retarget_core::mapping::JointMap), i32> {
    let im = load::load_path(path, &LoadOptions::default()).map_err(|e| report_load_error(&e, err))?;
    let map = joint_map(&im, path, map_file).map_err(|(code, msg)| fail(err, code, msg))?;
    Ok((im, map))
}

fn report_load_error(e: &LoadError, err: &mut dyn Write) -> i32 {
    let _ = writeln!(err, "error: {e}");
    EXIT_INPUT
}

fn inspect(a: &InspectArgs, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let imported = match load::load_path(&a.file, &a.frame.options()) {
        Ok(i) => i,
        Err(e) => return report_load_error(&e, err),
    };
    let r = if a.json {
        let v = inspect_json(&a.file, &imported);
        serde_json::to_writer_pretty(&mut *out, &v).map_err(std::io::Error::other).and_then(|()| writeln!(out))
    } else {
        write!(out, "{}", inspect_text(&a.file, &imported))
    };
    match r {
        Ok(()) => EXIT_OK,
        Err(e) => {
            let _ = writeln!(err, "error: cannot write the output: {e}");
            EXIT_OTHER
        }
    }
}

/// The joint map of a file: from a mapping file, or guessed.
fn joint_map(
    im: &Imported,
    file: &std::path::Path,
    map_file: Option<&std::path::Path>,
) -> Result<mapping::JointMap, (i32, String)> {
    match map_file {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| (EXIT_INPUT, format!("{}: cannot read the mapping file: {e}", p.display())))?;
            let f = mapping::MapFile::from_json(&text).map_err(|e| (EXIT_INPUT, format!("{}: {e}", p.display())))?;
            f.apply(&im.skeleton)
                .map_err(|e| (EXIT_INPUT, format!("{}: does not fit {}: {e}", p.display(), file.display())))
        }
        None => {
            let r = mapping::auto_map_imported(im);
            if !r.humanoid {
                return Err((
                    EXIT_OTHER,
                    format!("{}: not a humanoid: {}", file.display(), r.reason.unwrap_or_default()),
                ));
            }
            Ok(mapping::JointMap::from_report(&r))
        }
    }
}

fn transfer(a: &TransferArgs, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    use retarget_core::retarget::{self, RetargetOptions, RootScale};
    let ext = a.out.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    if !matches!(ext.as_deref(), Some("bvh" | "glb")) {
        return fail(err, EXIT_OTHER, format!("{}: the output must end in .bvh or .glb", a.out.display()));
    }
    let opts = LoadOptions::default();
    let src = match load::load_path(&a.source, &opts) {
        Ok(i) => i,
        Err(e) => return report_load_error(&e, err),
    };
    let tgt = match load::load_path(&a.target, &opts) {
        Ok(i) => i,
        Err(e) => return report_load_error(&e, err),
    };
    let clip = match &a.clip {
        Some(name) => src.clips.iter().find(|c| c.name() == name),
        None => src.clips.first(),
    };
    let Some(clip) = clip else {
        let names: Vec<&str> = src.clips.iter().map(|c| c.name()).collect();
        let what = a.clip.as_ref().map_or_else(
            || "has no animation".to_string(),
            |n| format!("has no clip {n:?} (clips: {})", names.join(", ")),
        );
        return fail(err, EXIT_OTHER, format!("{}: {what}", a.source.display()));
    };
    let sm = match joint_map(&src, &a.source, a.source_map.as_deref()) {
        Ok(m) => m,
        Err((code, msg)) => return fail(err, code, msg),
    };
    let tm = match joint_map(&tgt, &a.target, a.target_map.as_deref()) {
        Ok(m) => m,
        Err((code, msg)) => return fail(err, code, msg),
    };
    let root_scale = match a.root_scale {
        RootScaleArg::HipHeight => RootScale::HipHeight,
        RootScaleArg::LegLength => RootScale::LegLength,
    };
    let build = |foot_plant: bool| {
        retarget::Retargeter::new(
            (&src.skeleton, &src.frame, &sm),
            (&tgt.skeleton, &tgt.frame, &tm),
            RetargetOptions { root_scale, foot_plant },
        )
    };
    let rt = match build(!a.no_footplant) {
        Ok(r) => r,
        Err(e) => {
            return fail(
                err,
                EXIT_OTHER,
                format!("cannot retarget {} onto {}: {e}", a.source.display(), a.target.display()),
            );
        }
    };
    if ext.as_deref() == Some("bvh") && clip.frame_count() > crate::behaviors::LONG_CLIP_FRAMES {
        return transfer_long(a, &rt, &src, &sm, clip, &tgt, &tm, out, err);
    }
    let poses = retarget::bake_poses(&rt, &src.skeleton, clip, &tgt.skeleton, &sm, &tm);
    let baked = match retarget::poses_to_clip(clip.name(), clip.frame_period(), &tgt.skeleton, &poses) {
        Ok(c) => c,
        Err(e) => return fail(err, EXIT_OTHER, format!("cannot build the output clip: {e}")),
    };
    let bytes = if ext.as_deref() == Some("bvh") {
        retarget_core::io::bvh::write(&tgt.skeleton, Some(&baked), None).into_bytes()
    } else {
        match retarget_core::io::gltf::export_glb(&tgt, &[&baked]) {
            Ok(b) => b,
            Err(e) => return fail(err, EXIT_OTHER, format!("cannot write the GLB: {e}")),
        }
    };
    if let Err(e) = crate::save::write_atomic(&a.out, &bytes) {
        return fail(err, EXIT_OTHER, format!("{}: cannot write: {e}", a.out.display()));
    }
    let with = retarget_core::metrics::evaluate(&rt, &src.skeleton, clip, &sm, &tgt.skeleton, &poses, &tm);
    let without = match build(false) {
        Ok(rt0) => {
            let p0 = retarget::bake_poses(&rt0, &src.skeleton, clip, &tgt.skeleton, &sm, &tm);
            retarget_core::metrics::evaluate(&rt0, &src.skeleton, clip, &sm, &tgt.skeleton, &p0, &tm)
        }
        Err(_) => with,
    };
    let _ = writeln!(
        out,
        "wrote {} ({} frames at {:.2} fps); foot slide {:.4} leg lengths/s (source {:.4}, without foot plants {:.4}), arm direction error {:.2}°",
        a.out.display(),
        baked.frame_count(),
        baked.frame_rate(),
        with.foot_slide,
        with.source_foot_slide,
        without.foot_slide,
        with.arm_direction_error_deg
    );
    if let Some(path) = &a.report {
        let report = json!({
            "source": a.source.display().to_string(),
            "target": a.target.display().to_string(),
            "clip": clip.name(),
            "frames": baked.frame_count(),
            "frameRate": baked.frame_rate(),
            "rootScale": rt.root_scale(),
            "strideScale": rt.stride_scale(),
            "footPlant": !a.no_footplant,
            "metrics": with,
            "withoutFootPlant": without,
        });
        let text = serde_json::to_string_pretty(&report).unwrap_or_default();
        if let Err(e) = crate::save::write_atomic(path, text.as_bytes()) {
            return fail(err, EXIT_OTHER, format!("{}: cannot write the report: {e}", path.display()));
        }
    }
    EXIT_OK
}

/// `transfer` of a long clip to BVH: windowed bake (one-minute windows, two-second margins for
/// foot plants) streamed into the output file; the whole-clip metrics are not computed.
#[allow(clippy::too_many_arguments)]
fn transfer_long(
    a: &TransferArgs,
    rt: &retarget_core::retarget::Retargeter,
    src: &Imported,
    sm: &retarget_core::mapping::JointMap,
    clip: &retarget_core::Clip,
    tgt: &Imported,
    tm: &retarget_core::mapping::JointMap,
    out: &mut dyn Write,
    err: &mut dyn Write,
) -> i32 {
    let frames = clip.frame_count();
    let written = crate::behaviors::write_bvh_windowed(rt, &src.skeleton, sm, clip, &tgt.skeleton, tm, &a.out);
    if let Err(e) = written {
        let _ = writeln!(err, "error: {}: cannot write: {e}", a.out.display());
        return EXIT_OTHER;
    }
    let _ = writeln!(
        out,
        "wrote {} ({frames} frames at {:.2} fps, transferred in one-minute windows; metrics are not computed for clips over {} frames)",
        a.out.display(),
        clip.frame_rate(),
        crate::behaviors::LONG_CLIP_FRAMES
    );
    EXIT_OK
}

fn behaviors(a: &BehaviorsArgs, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    use retarget_core::retarget::RetargetOptions;
    let set = match crate::behaviors::load_set(a.set.as_deref()) {
        Ok(s) => s,
        Err(msg) => return fail(err, EXIT_INPUT, msg),
    };
    let (tgt, map) = match load_mapped(&a.target, a.target_map.as_deref(), err) {
        Ok(x) => x,
        Err(code) => return code,
    };
    let target = crate::behaviors::Mapped { imported: tgt, map };
    let (first, step) = a.shard.unwrap_or((0, 1));
    let which: Vec<usize> = (first..set.clips.len()).step_by(step).collect();
    if let Err(e) = std::fs::create_dir_all(&a.out) {
        return fail(err, EXIT_OTHER, format!("{}: cannot create the folder: {e}", a.out.display()));
    }
    let options = RetargetOptions { foot_plant: !a.no_footplant, ..RetargetOptions::default() };
    let results = crate::behaviors::transfer_set(&set, &which, &target, options);
    let ext = match a.format {
        OutFormat::Bvh => "bvh",
        OutFormat::Glb => "glb",
    };
    let mut code = EXIT_OK;
    let mut rows = Vec::new();
    let _ = writeln!(out, "{:18} {:>7} {:>11} {:>11} {:>9}  file", "clip", "frames", "foot slide", "source", "arm err");
    for (&i, r) in which.iter().zip(results) {
        let name = &set.clips[i].name;
        let t = match r {
            Ok(t) => t,
            Err(msg) => {
                code = fail(err, EXIT_OTHER, format!("cannot retarget clip {name:?}: {msg}"));
                continue;
            }
        };
        let bytes = match a.format {
            OutFormat::Bvh => {
                retarget_core::io::bvh::write(&target.imported.skeleton, Some(&t.clip), None).into_bytes()
            }
            OutFormat::Glb => match retarget_core::io::gltf::export_glb(&target.imported, &[&t.clip]) {
                Ok(b) => b,
                Err(e) => {
                    code = fail(err, EXIT_OTHER, format!("clip {name:?}: cannot write the GLB: {e}"));
                    continue;
                }
            },
        };
        let path = a.out.join(format!("{}.{ext}", crate::behaviors::file_stem(name)));
        if let Err(e) = crate::save::write_atomic(&path, &bytes) {
            code = fail(err, EXIT_OTHER, format!("{}: cannot write: {e}", path.display()));
            continue;
        }
        let m = t.metrics;
        let _ = writeln!(
            out,
            "{:18} {:>7} {:>11.4} {:>11.4} {:>8.2}°  {}",
            name,
            t.clip.frame_count(),
            m.foot_slide,
            m.source_foot_slide,
            m.arm_direction_error_deg,
            path.display()
        );
        rows.push(
            json!({ "clip": name, "file": path.display().to_string(), "frames": t.clip.frame_count(), "metrics": m }),
        );
    }
    let report = json!({
        "set": set.path.as_ref().map_or_else(|| "built-in default".to_string(), |p| p.display().to_string()),
        "target": a.target.display().to_string(),
        "shard": a.shard.map(|(i, n)| format!("{i}/{n}")),
        "footPlant": !a.no_footplant,
        "clips": rows,
    });
    let report_name = a.shard.map_or_else(|| "summary.json".to_string(), |(i, n)| format!("summary-{i}-of-{n}.json"));
    let text = serde_json::to_string_pretty(&report).unwrap_or_default();
    if let Err(e) = crate::save::write_atomic(&a.out.join(&report_name), text.as_bytes()) {
        return fail(err, EXIT_OTHER, format!("{}: cannot write the report: {e}", a.out.display()));
    }
    code
}

fn render(a: &RenderArgs, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let req = crate::render::RenderRequest {
        out: &a.out,
        size: a.size,
        view: a.view,
        frame: a.frame,
        skeleton_only: a.skeleton_only,
    };
    let opts = LoadOptions::default();
    fn pick_clip<'i>(im: &'i Imported, name: Option<&String>) -> Option<&'i retarget_core::Clip> {
        match name {
            Some(n) => im.clips.iter().find(|c| c.name() == n),
            None => im.clips.first(),
        }
    }
    // Load first: unreadable input is exit 2 whatever the GPU situation.
    enum Job {
        One(Box<Imported>),
        Pair(Box<Imported>, Box<Imported>, mapping::JointMap, mapping::JointMap),
    }
    let job = match (&a.file, &a.source, &a.target) {
        (Some(f), None, None) => match load::load_path(f, &opts) {
            Ok(i) => Job::One(Box::new(i)),
            Err(e) => return report_load_error(&e, err),
        },
        (None, Some(s), Some(t)) => {
            let src = match load::load_path(s, &opts) {
                Ok(i) => i,
                Err(e) => return report_load_error(&e, err),
            };
            let tgt = match load::load_path(t, &opts) {
                Ok(i) => i,
                Err(e) => return report_load_error(&e, err),
            };
            let sm = match joint_map(&src, s, None) {
                Ok(m) => m,
                Err((code, msg)) => return fail(err, code, msg),
            };
            let tm = match joint_map(&tgt, t, None) {
                Ok(m) => m,
                Err((code, msg)) => return fail(err, code, msg),
            };
            Job::Pair(Box::new(src), Box::new(tgt), sm, tm)
        }
        _ => return fail(err, EXIT_OTHER, "give a FILE, or --source and --target".into()),
    };
    let ctx = match retarget_renderer::RenderContext::headless() {
        Ok(c) => c,
        Err(e) => return fail(err, EXIT_OTHER, e.to_string()),
    };
    let result = match &job {
        Job::One(im) => crate::render::render_file(&ctx, im, pick_clip(im, a.clip.as_ref()), &req),
        Job::Pair(src, tgt, sm, tm) => match pick_clip(src, a.clip.as_ref()) {
            Some(clip) => crate::render::render_pair(&ctx, src, sm, tgt, tm, clip, &req),
            None => Err(format!(
                "{}: has no animation to transfer",
                a.source.as_deref().unwrap_or(Path::new("?")).display()
            )),
        },
    };
    match result {
        Ok(()) => {
            let _ = writeln!(out, "wrote {} ({}x{}, {})", a.out.display(), a.size.0, a.size.1, ctx.adapter);
            EXIT_OK
        }
        Err(msg) => fail(err, EXIT_OTHER, msg),
    }
}

fn map(a: &MapArgs, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let imported = match load::load_path(&a.file, &a.frame.options()) {
        Ok(i) => i,
        Err(e) => return report_load_error(&e, err),
    };
    let report = mapping::auto_map_imported(&imported);
    let r = if a.json {
        let v = map_json(&a.file, &imported, &report);
        serde_json::to_writer_pretty(&mut *out, &v).map_err(std::io::Error::other).and_then(|()| writeln!(out))
    } else {
        write!(out, "{}", map_text(&a.file, &imported, &report))
    };
    if let Err(e) = r {
        let _ = writeln!(err, "error: cannot write the output: {e}");
        return EXIT_OTHER;
    }
    if let Some(path) = &a.save {
        let file = mapping::MapFile::new(&imported.skeleton, &mapping::JointMap::from_report(&report));
        if let Err(e) = crate::save::write_atomic(path, file.to_json().as_bytes()) {
            let _ = writeln!(err, "error: {}: cannot write the mapping file: {e}", path.display());
            return EXIT_OTHER;
        }
    }
    if report.humanoid { EXIT_OK } else { EXIT_NOT_HUMANOID }
}

/// `map --json` object (the contract other tools rely on).
#[must_use]
pub fn map_json(path: &std::path::Path, im: &Imported, r: &mapping::MappingReport) -> serde_json::Value {
    let s = &im.skeleton;
    let name = |j: Option<usize>| j.map(|j| s.name(j).to_string());
    let mut map = serde_json::Map::new();
    for g in &r.bones {
        if let Some(j) = g.joint {
            map.insert(mapping::HUMANOID[g.bone].name.to_string(), json!(s.name(j)));
        }
    }
    let bones: Vec<serde_json::Value> = r
        .bones
        .iter()
        .filter(|g| g.joint.is_some() || mapping::HUMANOID[g.bone].required)
        .map(|g| {
            json!({
                "bone": mapping::HUMANOID[g.bone].name,
                "joint": name(g.joint),
                "confidence": (g.confidence * 1000.0).round() / 1000.0,
                "runnerUp": name(g.runner_up),
                "reason": g.reason,
            })
        })
        .collect();
    let mut warnings = r.warnings.clone();
    if let Some(why) = &r.reason {
        warnings.insert(0, format!("not a humanoid: {why}"));
    }
    json!({
        "file": path.display().to_string(),
        "humanoid": r.humanoid,
        "map": map,
        "bones": bones,
        "ambiguous": r.ambiguous().iter().map(|&b| mapping::HUMANOID[b].name).collect::<Vec<_>>(),
        "missingRequired": r.missing_required().iter().map(|&b| mapping::HUMANOID[b].name).collect::<Vec<_>>(),
        "warnings": warnings,
    })
}

/// `map` table: one row per bone, ambiguous rows marked.
#[must_use]
pub fn map_text(path: &std::path::Path, im: &Imported, r: &mapping::MappingReport) -> String {
    use std::fmt::Write as _;
    let s = &im.skeleton;
    let mut o = String::new();
    let _ = writeln!(o, "File:      {}", path.display());
    match &r.reason {
        Some(why) => {
            let _ = writeln!(o, "Humanoid:  no — {why}");
        }
        None => {
            let _ = writeln!(o, "Humanoid:  yes");
        }
    }
    let _ = writeln!(o, "\n  {:<24} {:<32} {:>5}  {:<28} reason", "bone", "joint", "conf", "runner-up");
    for g in &r.bones {
        let def = &mapping::HUMANOID[g.bone];
        if g.joint.is_none() && !def.required {
            continue;
        }
        let flag = match g.joint {
            None => "!",
            Some(_) if g.confidence < mapping::AMBIGUOUS => "?",
            _ => " ",
        };
        let _ = writeln!(
            o,
            "{flag} {:<24} {:<32} {:>5.2}  {:<28} {}",
            def.name,
            g.joint.map_or("-", |j| s.name(j)),
            g.confidence,
            g.runner_up.map_or("-", |j| s.name(j)),
            g.reason
        );
    }
    let amb = r.ambiguous();
    let miss = r.missing_required();
    let _ = writeln!(
        o,
        "\n? ambiguous ({}): {}",
        amb.len(),
        amb.iter().map(|&b| mapping::HUMANOID[b].name).collect::<Vec<_>>().join(", ")
    );
    let _ = writeln!(
        o,
        "! missing required ({}): {}",
        miss.len(),
        miss.iter().map(|&b| mapping::HUMANOID[b].name).collect::<Vec<_>>().join(", ")
    );
    for w in &r.warnings {
        let _ = writeln!(o, "warning: {w}");
    }
    o
}

/// `inspect --json` object.
#[must_use]
pub fn inspect_json(path: &std::path::Path, im: &Imported) -> serde_json::Value {
    let s = &im.skeleton;
    let depths = s.depths();
    let joints: Vec<serde_json::Value> = (0..s.len())
        .map(|j| {
            let mut v = json!({
                "name": s.name(j),
                "parent": s.parent(j).map(|p| s.name(p)),
                "depth": depths[j],
            });
            if let Some(ch) = im.bvh_channels.as_ref().and_then(|c| c.get(j)) {
                v["channels"] = json!(ch.len());
            }
            v
        })
        .collect();
    let rp = im.rest_pose();
    let meshes: Vec<serde_json::Value> = im
        .meshes
        .iter()
        .map(|m| {
            json!({
                "name": m.name,
                "kind": match m.kind { MeshKind::Skinned { .. } => "skinned", MeshKind::Rigid { .. } => "rigid", MeshKind::Static { .. } => "static" },
                "primitives": m.primitives.len(),
                "vertices": m.primitives.iter().map(|p| p.positions.len()).sum::<usize>(),
                "triangles": m.triangle_count(),
            })
        })
        .collect();
    json!({
        "file": path.display().to_string(),
        "format": im.format,
        "jointCount": s.len(),
        "maxDepth": depths.iter().max().copied().unwrap_or(0),
        "joints": joints,
        "units": {
            "unit": im.frame.unit,
            "metresPerUnit": im.frame.metres_per_unit,
            "source": im.frame.unit_source,
            "height": im.frame.height,
            "heightMetres": im.frame.height * im.frame.metres_per_unit,
        },
        "up": { "axis": im.frame.up, "source": im.frame.up_source },
        "forward": { "axis": im.frame.forward, "source": im.frame.forward_source },
        "restPose": {
            "kind": rp.kind,
            "armAngleBelowHorizontalDeg": rp.arm_angle_below_horizontal,
            "source": im.rest.source,
            "nodeVsBindPosition": im.rest.node_vs_bind_position,
            "nodeVsBindDegrees": im.rest.node_vs_bind_degrees,
        },
        "addedRoot": im.added_root,
        "skins": im.skins.iter().map(|k| json!({"name": k.name, "joints": k.joints.len()})).collect::<Vec<_>>(),
        "meshes": meshes,
        "textures": im.textures.len(),
        "clips": im.clips.iter().map(|c| json!({
            "name": c.name(),
            "frames": c.frame_count(),
            "frameRate": c.frame_rate(),
            "duration": c.duration(),
            "animatedJoints": c.tracks().len(),
        })).collect::<Vec<_>>(),
        "humanoid": im.humanoid.as_ref().map(|h| json!({
            "source": h.source,
            "bones": h.bones.iter().map(|(b, j)| (b.clone(), json!(j))).collect::<serde_json::Map<_, _>>(),
        })),
        "warnings": im.warnings,
    })
}

/// Deepest indentation of the printed joint tree.
const MAX_INDENT: usize = 40;

/// `inspect` text report.
#[must_use]
pub fn inspect_text(path: &std::path::Path, im: &Imported) -> String {
    use std::fmt::Write as _;
    let s = &im.skeleton;
    let depths = s.depths();
    let mut o = String::new();
    let f = &im.frame;
    let _ = writeln!(o, "File:      {}", path.display());
    let _ = writeln!(o, "Format:    {:?}", im.format);
    let _ = writeln!(o, "Joints:    {} (max depth {})", s.len(), depths.iter().max().copied().unwrap_or(0));
    let _ = writeln!(
        o,
        "Units:     {} ({}), 1 unit = {} m; height {:.3} units = {:.2} m",
        f.unit,
        prov(f.unit_source),
        f.metres_per_unit,
        f.height,
        f.height * f.metres_per_unit
    );
    let _ = writeln!(
        o,
        "Up:        {} ({})   Forward: {} ({})",
        f.up.label(),
        prov(f.up_source),
        f.forward.label(),
        prov(f.forward_source)
    );
    let rp = im.rest_pose();
    let angle = rp.arm_angle_below_horizontal.map_or(String::new(), |a| format!(", arms {a:.1}° below horizontal"));
    let src = match im.rest.source {
        retarget_core::io::RestSource::Offsets => "BVH offsets".to_string(),
        retarget_core::io::RestSource::NodeTransforms => "node transforms".to_string(),
        retarget_core::io::RestSource::InverseBindMatrices => format!(
            "inverse bind matrices (node transforms differ by up to {:.1}% of height, {:.1}°)",
            im.rest.node_vs_bind_position.unwrap_or(0.0) * 100.0,
            im.rest.node_vs_bind_degrees.unwrap_or(0.0)
        ),
    };
    let _ = writeln!(o, "Rest pose: {}{angle}; from {src}", rp.kind.label());
    let _ = writeln!(o, "Skins:     {}", im.skins.len());
    for k in &im.skins {
        let _ = writeln!(o, "  {} ({} joints)", k.name, k.joints.len());
    }
    let tris: usize = im.meshes.iter().map(|m| m.triangle_count()).sum();
    let _ = writeln!(o, "Meshes:    {} ({} triangles, {} textures)", im.meshes.len(), tris, im.textures.len());
    let _ = writeln!(o, "Clips:     {}", im.clips.len());
    for c in &im.clips {
        let _ = writeln!(
            o,
            "  {:<32} {:>6} frames  {:>7.2} fps  {:>8.3} s",
            c.name(),
            c.frame_count(),
            c.frame_rate(),
            c.duration()
        );
    }
    if let Some(h) = &im.humanoid {
        let _ = writeln!(o, "Humanoid:  {} table with {} bones", h.source, h.bones.len());
        for (b, j) in &h.bones {
            let _ = writeln!(o, "  {b:<24} {j}");
        }
    }
    let _ = writeln!(o, "Joint tree:");
    for (j, depth) in depths.iter().enumerate() {
        let ch =
            im.bvh_channels.as_ref().and_then(|c| c.get(j)).map_or(String::new(), |c| format!("  [{} ch]", c.len()));
        // Indentation stops at depth 40 (deeper joints say their depth), so a hostile chain of
        // thousands of joints prints in linear size.
        let deep = if *depth > MAX_INDENT { format!("[depth {depth}] ") } else { String::new() };
        let _ = writeln!(o, "  {}{deep}{}{ch}", "  ".repeat((*depth).min(MAX_INDENT)), s.name(j));
    }
    if im.warnings.is_empty() {
        let _ = writeln!(o, "Warnings:  none");
    } else {
        let _ = writeln!(o, "Warnings:");
        for w in &im.warnings {
            let _ = writeln!(o, "  - {w}");
        }
    }
    o
}

fn prov(p: retarget_core::frame::Provenance) -> &'static str {
    match p {
        retarget_core::frame::Provenance::Spec => "format spec",
        retarget_core::frame::Provenance::Detected => "detected",
        retarget_core::frame::Provenance::User => "set by user",
    }
}
