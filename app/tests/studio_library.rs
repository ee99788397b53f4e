//! The library in the studio, driven through egui_kittest with the real app: a folder of clips
//! opened as a library (on the command line, as `retarget FOLDER CHARACTER` does), every clip
//! measured on the target in the background, sorted, previewed by click and by keyboard, a
//! clip's map fixed in place, and the studio drawing frames while a big library loads.

use std::path::{Path, PathBuf};

use egui_kittest::{Harness, kittest::Queryable as _};
use retarget_app::studio::{Command, LibrarySort, Slot, StudioApp};

fn harness(files: &[PathBuf]) -> Harness<'static, StudioApp> {
    let files = files.to_vec();
    Harness::builder().with_size(egui::vec2(1280.0, 720.0)).wgpu().build_eframe(move |_cc| StudioApp::new(&files, None))
}

fn corpus() -> Option<PathBuf> {
    match std::env::var_os("RETARGET_CORPUS") {
        Some(p) if Path::new(&p).is_dir() => Some(PathBuf::from(p)),
        _ => {
            eprintln!("skipped: RETARGET_CORPUS is not set");
            None
        }
    }
}

/// Steps the studio until the library is read and, with a target, every clip measured on it.
fn wait_measured(h: &mut Harness<'static, StudioApp>) {
    for _ in 0..36_000 {
        h.step();
        let app = h.state();
        let lib = app.session.library.as_ref();
        let no_target = app.session.target.is_none();
        let done = !app.library_loading()
            && !app.measuring()
            && lib.is_some_and(|l| no_target || l.rows.iter().all(|r| r.quality.is_some() || r.problem.is_some()));
        if done {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    panic!("the library did not finish loading and measuring");
}

/// The labelled files of a corpus folder: (file name, humanoid).
fn labelled(dir: &Path) -> Vec<(String, bool)> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).expect("corpus folder").filter_map(Result::ok) {
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(file) = name.strip_suffix(".labels.json") {
            let text = std::fs::read_to_string(e.path()).expect("labels");
            let v: serde_json::Value = serde_json::from_str(&text).expect("labels json");
            out.push((file.to_string(), v["humanoid"].as_bool().unwrap_or(false)));
        }
    }
    out.sort();
    out
}

#[test]
fn the_corpus_bvh_folder_opens_as_a_library_measured_sorted_and_previewed() {
    let Some(c) = corpus() else { return };
    let dir = c.join("bvh");
    let target = c.join("models/mixamo-xbot__Xbot.glb");
    let mut h = harness(&[dir.clone(), target]);
    wait_measured(&mut h);
    let labels = labelled(&dir);
    let app = h.state();
    let lib = app.session.library.as_ref().expect("library");
    // Every labelled file is a row or skipped with its reason: humanoids are listed unless their
    // animation is still (a rest pose); every non-humanoid is skipped as one.
    let listed = |f: &str| lib.rows.iter().any(|r| r.file.file_name().is_some_and(|n| n == f));
    let skipped = |f: &str| lib.skipped.iter().find(|s| s.path.file_name().is_some_and(|n| n == f));
    let mut humanoids = 0;
    for (file, humanoid) in &labels {
        if *humanoid {
            humanoids += 1;
            let still = skipped(file).is_some_and(|s| s.reason.contains("moves no joint"));
            assert!(listed(file) || still, "{file}: a humanoid with motion is not listed");
        } else {
            let s = skipped(file).unwrap_or_else(|| panic!("{file}: a non-humanoid is not listed as skipped"));
            assert!(s.reason.contains("not a humanoid"), "{file}: {}", s.reason);
        }
    }
    assert_eq!(lib.rows.len() + lib.skipped.len(), labels.len(), "one row or one skip per file");
    println!(
        "{} files: {} clips listed, {} skipped ({} humanoid files); {} other files passed over",
        labels.len(),
        lib.rows.len(),
        lib.skipped.len(),
        humanoids,
        lib.ignored
    );
    assert!(lib.rows.len() >= 20, "{} clips", lib.rows.len());
    assert!(lib.rows.iter().all(|r| r.quality.is_some()), "every clip is measured on the character");
    // The panel shows the counts and a row per clip.
    h.get_by_label_contains(&format!("{} clips, {} skipped", lib.rows.len(), lib.skipped.len()));
    // Sorted by foot slide through the panel's menu: the worst come first.
    h.get_by_label("Sort clips").click();
    h.step();
    h.step();
    // The menu's entry (the metrics panel has a "Foot slide" label too).
    h.get_by_role_and_label(egui::accesskit::Role::Button, "Foot slide").click();
    h.step();
    h.get_by_label("By category").click();
    // Two frames: the rows are laid out again without their group headers before the click.
    h.step();
    h.step();
    let app = h.state();
    assert_eq!(app.session.library.as_ref().map(|l| l.sort), Some(LibrarySort::Slide));
    let order = app.session.library_order();
    let slides: Vec<f32> = order
        .iter()
        .filter_map(|&id| app.session.library_row(id).and_then(|r| r.quality.as_ref()).map(|q| q.slide_ratio()))
        .collect();
    assert_eq!(slides.len(), order.len());
    assert!(slides.windows(2).all(|w| w[0] >= w[1]), "not worst first: {slides:?}");
    let worst = app.session.library_row(order[0]).expect("row");
    println!("worst slide: {} at {:.2}x the source's", worst.entry.name, slides[0]);
    // Clicking a row previews that clip: its file becomes the source and it plays on the target.
    let pick = order[order.len() / 2];
    let (name, file) = {
        let r = app.session.library_row(pick).expect("row");
        (r.entry.name.clone(), r.file.clone())
    };
    h.get_by_label(&name).click();
    h.step();
    let s = &h.state().session;
    assert_eq!(s.library.as_ref().and_then(|l| l.current), Some(pick));
    assert_eq!(s.source.as_ref().map(|d| d.path.clone()), Some(file));
    assert!(s.preview.is_some(), "the clip plays on the target");
    // Down steps to the next row, as in a file browser.
    h.key_press(egui::Key::ArrowDown);
    h.step();
    let s = &h.state().session;
    let at = order.iter().position(|&r| r == pick).unwrap_or(0);
    assert_eq!(s.library.as_ref().and_then(|l| l.current), order.get(at + 1).copied());
    // A clip whose map has doubtful bones opens that map in the joint-map editor.
    if s.library.as_ref().is_some_and(|l| l.rows.iter().any(|r| r.doubtful > 0)) {
        h.query_all_by_label_contains("map ?").next().expect("a doubtful row is flagged").click();
        h.step();
        let s = &h.state().session;
        assert!(!s.library_shown && s.active == Some(Slot::Source), "the source's map is shown");
        let row = s.library.as_ref().and_then(|l| l.current).and_then(|id| s.library_row(id)).expect("previewed");
        assert!(row.doubtful > 0, "{} has no doubtful bone", row.entry.name);
        assert_eq!(s.source.as_ref().map(|d| d.path.clone()), Some(row.file.clone()));
        h.step();
        h.get_by_label("Joint map");
    }
}

/// Copies `from` (a corpus file) to `to`, making folders.
fn copy(from: &Path, to: &Path) {
    if let Some(d) = to.parent() {
        std::fs::create_dir_all(d).expect("mkdir");
    }
    std::fs::copy(from, to).unwrap_or_else(|e| panic!("{}: {e}", from.display()));
}

#[test]
fn a_folder_mixing_bvh_fbx_and_glb_opens_and_a_clip_map_is_fixed_in_place() {
    let Some(c) = corpus() else { return };
    let d = tempfile::tempdir().expect("tempdir");
    let lib = d.path().join("mixed");
    copy(&c.join("bvh/cmu_cgspeed_12_03_walk.bvh"), &lib.join("walks/walk.bvh"));
    copy(&c.join("models/mixamo-fbx-anim__BreathingIdle.fbx"), &lib.join("idle.fbx"));
    copy(&c.join("models/threejs-soldier__Soldier.glb"), &lib.join("soldier.glb"));
    copy(&c.join("bvh/nonhuman_truebones_crab.bvh"), &lib.join("crab.bvh"));
    std::fs::write(lib.join("broken.bvh"), "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0").expect("write");
    std::fs::write(lib.join("notes.txt"), "not motion").expect("write");
    let mut h = harness(&[lib.clone(), c.join("models/mixamo-xbot__Xbot.glb")]);
    wait_measured(&mut h);
    let app = h.state();
    let library = app.session.library.as_ref().expect("library");
    let files: Vec<String> = library
        .rows
        .iter()
        .map(|r| r.file.strip_prefix(&lib).map_or_else(|_| String::new(), |p| p.display().to_string()))
        .collect();
    for f in ["walks/walk.bvh", "idle.fbx", "soldier.glb"] {
        assert!(files.iter().any(|x| x == f), "{f} is not listed: {files:?}");
    }
    // The soldier's animations are a row each, named after the file and the animation.
    assert!(library.rows.iter().filter(|r| r.file.ends_with("soldier.glb")).count() >= 3);
    assert!(
        library.rows.iter().any(|r| r.entry.name == "soldier: Walk"),
        "{:?}",
        library.rows.iter().map(|r| &r.entry.name).collect::<Vec<_>>()
    );
    let reasons: Vec<&str> = library.skipped.iter().map(|s| s.reason.as_str()).collect();
    assert_eq!(library.skipped.len(), 2, "{reasons:?}");
    assert!(reasons.iter().any(|r| r.contains("crab.bvh") && r.contains("not a humanoid")), "{reasons:?}");
    assert!(reasons.iter().any(|r| r.contains("broken.bvh")), "{reasons:?}");
    assert_eq!(library.ignored, 1, "notes.txt is passed over");
    assert!(library.rows.iter().all(|r| r.quality.is_some()), "every clip measured on the target");
    // Fix the walk's source map in the editor: preview it, clear a bone; the sidecar appears
    // next to that clip and its row is measured again with the fixed map.
    let walk = library.rows.iter().find(|r| r.file.ends_with("walk.bvh")).map(|r| (r.id, r.version)).expect("walk");
    h.get_by_label("walks/walk").click();
    h.step();
    assert_eq!(h.state().session.library.as_ref().and_then(|l| l.current), Some(walk.0));
    let toes = retarget_core::mapping::bone("leftToes").expect("bone");
    assert!(h.state().session.source.as_ref().is_some_and(|d| d.map.get(toes).is_some()), "the walk maps its toes");
    h.state_mut().session.apply(Command::Assign { slot: Slot::Source, bone: toes, joint: None });
    h.step();
    let sidecar = lib.join("walks/walk.bvh.map.json");
    assert!(sidecar.is_file(), "the fix is saved next to the clip");
    let row = h.state().session.library_row(walk.0).map(|r| (r.version, r.source.map.get(toes)));
    assert_eq!(row, Some((walk.1 + 1, None)), "the row takes the fixed map");
    wait_measured(&mut h);
    assert!(h.state().session.library_row(walk.0).is_some_and(|r| r.quality.is_some()), "measured again");
    // Undo restores the map, and the row follows.
    h.state_mut().session.apply(Command::Undo);
    h.step();
    assert!(h.state().session.library_row(walk.0).is_some_and(|r| r.source.map.get(toes).is_some()));
    // Export all: every clip of the library onto the target, one BVH each, named as its row.
    let out = d.path().join("exported");
    h.state_mut().start_library_export(retarget_app::behaviors::ExportFormat::Bvh, out.clone());
    for _ in 0..60_000 {
        h.step();
        if !h.state().exporting() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let rows = h.state().session.library.as_ref().map_or(0, |l| l.rows.len());
    let written = std::fs::read_dir(&out).map_or(0, |r| r.filter_map(Result::ok).count());
    assert_eq!(written, rows, "one file per clip");
    assert!(out.join("walks_walk.bvh").is_file() && out.join("soldier__Walk.bvh").is_file());
    // Export all as one GLB: the target once, every row an animation by its name.
    let one = d.path().join("library.glb");
    h.state_mut().start_library_one_glb(one.clone());
    for _ in 0..60_000 {
        h.step();
        if !h.state().exporting() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let back = retarget_app::load::load_path(&one, &retarget_app::load::LoadOptions::default()).expect("the GLB reads");
    let names: Vec<String> = h
        .state()
        .session
        .library
        .as_ref()
        .map_or_else(Vec::new, |l| l.rows.iter().map(|r| r.entry.name.clone()).collect());
    for n in &names {
        assert!(
            back.clips.iter().any(|c| c.name() == n),
            "{n} in the one GLB ({:?})",
            back.clips.iter().map(|c| c.name()).collect::<Vec<_>>()
        );
    }
    // Reopened, the library reads the sidecar: the walk's map is the saved one.
    h.state_mut().session.apply(Command::Redo);
    h.step();
    let mut again = harness(std::slice::from_ref(&lib));
    wait_measured(&mut again);
    let r = again
        .state()
        .session
        .library
        .as_ref()
        .and_then(|l| l.rows.iter().find(|r| r.file.ends_with("walk.bvh")).map(|r| r.source.map.get(toes)));
    assert_eq!(r, Some(None), "the sidecar's map is read with the library");
}

/// A library of `n` clips: the built-in set's clips written as BVH files on the canonical
/// skeleton, each several times under other names.
fn big_library(dir: &Path, n: usize) {
    let set = retarget_app::behaviors::load_set(None).expect("default set");
    let skeleton = retarget_core::canonical::skeleton();
    for i in 0..n {
        let c = &set.clips[i % set.clips.len()];
        let text = retarget_core::io::bvh::write(&skeleton, Some(c.clip()), None);
        std::fs::write(dir.join(format!("{:02}_{}.bvh", i, c.name)), repeated(&text, 8)).expect("write");
    }
}

/// A BVH whose motion plays `times` times over: a library that takes a while to load (and to
/// measure) even where the studio's first frame is slow, as under a loaded CI machine.
fn repeated(bvh: &str, times: usize) -> String {
    let (head, motion) = bvh.split_once("Frame Time:").expect("a MOTION section");
    let (period, rows) = motion.split_once('\n').expect("rows");
    let rows: Vec<&str> = rows.lines().filter(|l| !l.trim().is_empty()).collect();
    let frames = rows.len() * times;
    let head = match head.rsplit_once("Frames:") {
        Some((before, _)) => format!("{before}Frames: {frames}\n"),
        None => head.to_string(),
    };
    let mut out = format!("{head}Frame Time:{period}\n");
    for _ in 0..times {
        for r in &rows {
            out.push_str(r);
            out.push('\n');
        }
    }
    out
}

#[test]
fn a_40_clip_library_loads_in_the_background_with_progress_while_frames_keep_coming() {
    let d = tempfile::tempdir().expect("tempdir");
    big_library(d.path(), 40);
    let mut h = harness(&[d.path().to_path_buf()]);
    let mut frames_while_loading = 0;
    let mut saw_progress = false;
    let mut counts = std::collections::BTreeSet::new();
    for _ in 0..60_000 {
        h.step();
        if !h.state().library_loading() {
            break;
        }
        frames_while_loading += 1;
        if let Some((done, _)) = h.state().session.library.as_ref().map(|l| l.progress) {
            counts.insert(done);
        }
        // The bar's label, as drawn last frame ("Loading library: 12 of 40 files").
        if h.query_by_label_contains("Loading library: ").is_some_and(|n| format!("{n:?}").contains(" of 40 files")) {
            saw_progress = true;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let lib = h.state().session.library.as_ref().expect("library");
    assert_eq!(lib.rows.len(), 40);
    println!("{frames_while_loading} frames drawn while the 40 files loaded");
    assert!(frames_while_loading >= 3, "the studio blocked while loading ({frames_while_loading} frames)");
    assert!(saw_progress, "the progress was not shown");
    // The status bar shows the studio's time per frame.
    assert!(h.state().frame_ms > 0.0);
    h.get_by_label_contains("CPU ");
    assert!(counts.len() >= 2, "the count did not move while frames came: {counts:?}");
    // The first clip read played as soon as it was ready; categories are guessed from motion.
    assert!(h.state().session.source.is_some());
    let walks = lib
        .rows
        .iter()
        .filter(|r| r.entry.name.ends_with("_walk"))
        .all(|r| r.entry.category == retarget_core::behavior::set::Category::Locomotion);
    assert!(walks, "the walks are guessed as locomotion");
    // Saved as a manifest, the folder reopens through it: the same clips, names and categories.
    let entries = |h: &Harness<'static, StudioApp>| {
        let mut e: Vec<(String, String)> = h.state().session.library.as_ref().map_or_else(Vec::new, |l| {
            l.rows.iter().map(|r| (r.entry.name.clone(), format!("{:?}", r.entry.category))).collect()
        });
        e.sort();
        e
    };
    let before = entries(&h);
    let manifest = d.path().join("manifest.json");
    h.state_mut().session.apply(Command::SaveLibrary(manifest.clone()));
    let m = retarget_core::behavior::set::parse(&std::fs::read(&manifest).expect("saved")).expect("valid manifest");
    assert_eq!(m.clips.len(), 40);
    let mut again = harness(&[d.path().to_path_buf()]);
    wait_measured(&mut again);
    assert_eq!(entries(&again), before);
}
