//! Studio flows driven through egui_kittest with the real app on wgpu (lavapipe in CI): they
//! query the accessibility tree, click widgets by label and joints where they are drawn. Without
//! an adapter (outside CI) the viewport falls back to egui's painter.

use std::path::PathBuf;

use egui_kittest::{
    Harness,
    kittest::{NodeT as _, Queryable as _},
};
use retarget_app::studio::{Command, Slot, StudioApp};

mod common;
use common::corpus_file;

/// The canonical skeleton with a short arm wave, written as BVH, and a copy whose joints are
/// renamed Biped-style: a source and a target that both map.
fn files() -> (tempfile::TempDir, PathBuf, PathBuf, PathBuf) {
    let d = tempfile::tempdir().expect("tempdir");
    let s = retarget_core::canonical::skeleton();
    let j = s.find("leftUpperArm").expect("joint");
    let times: Vec<f32> = (0..=20).map(|i| i as f32 / 20.0).collect();
    let rot: Vec<glam::Quat> = times.iter().map(|t| glam::Quat::from_rotation_z(t * 1.0)).collect();
    let track =
        retarget_core::motion::Track::new(times, rot, retarget_core::motion::Interpolation::Linear).expect("track");
    let clip = retarget_core::Clip::new(
        "wave",
        20.0,
        vec![retarget_core::motion::JointTrack { joint: j, translation: None, rotation: Some(track), scale: None }],
        s.len(),
    )
    .expect("clip");
    let source = d.path().join("canonical_wave.bvh");
    std::fs::write(&source, retarget_core::io::bvh::write(&s, Some(&clip), None)).expect("write");
    let mut raw = s.to_raw();
    for j in &mut raw.joints {
        j.name = format!("Bip01 {}", j.name);
    }
    let renamed = retarget_core::Skeleton::from_raw(&raw).expect("valid").0;
    let target = d.path().join("biped.bvh");
    std::fs::write(&target, retarget_core::io::bvh::write(&renamed, None, None)).expect("write");
    let bad = d.path().join("broken.glb");
    std::fs::write(&bad, b"\x89PNG\r\n\x1a\n not a model").expect("write");
    (d, source, target, bad)
}

fn harness(files: &[PathBuf]) -> Harness<'static, StudioApp> {
    let files = files.to_vec();
    Harness::builder().with_size(egui::vec2(1280.0, 720.0)).wgpu().build_eframe(move |_cc| StudioApp::new(&files, None))
}

#[test]
fn opens_a_file_and_shows_its_joint_map() {
    let (_d, source, _, _) = files();
    let mut h = harness(&[source]);
    h.run_steps(3);
    h.get_by_label("Source: canonical_wave.bvh");
    h.get_by_label("Joint map");
    // The map table lists the bone and the joint it found (same names here).
    assert!(h.query_all_by_label("leftUpperArm").count() >= 2);
    // Clicking the joint in the table (the first row, in view) selects it.
    let joint = h.state().session.source.as_ref().and_then(|d| d.imported.skeleton.find("hips")).expect("joint");
    h.query_all_by_label("hips").nth(1).expect("joint cell").click();
    h.run_steps(2);
    assert_eq!(h.state().session.selected, Some((Slot::Source, joint)));
}

#[test]
fn source_and_target_retarget_and_play() {
    let (_d, source, target, _) = files();
    let mut h = harness(&[source, target]);
    h.run_steps(3);
    let s = &h.state().session;
    assert!(s.target.is_some());
    let preview = s.preview.as_ref().expect("both map, so the retarget is baked");
    assert_eq!(preview.poses.len(), 21);
    assert!(preview.metrics.arm_direction_error_deg < 0.5, "{}", preview.metrics.arm_direction_error_deg);
    h.get_by_label("Foot slide");
    h.get_by_label_contains("(off 0.");
    // Turning foot plants off retargets again, live, without them.
    h.get_by_label("Foot plants").click();
    h.run_steps(2);
    assert!(!h.state().session.options.foot_plant);
    assert!(h.state().session.preview.as_ref().is_some_and(|p| p.raw_metrics.is_none()));
    h.get_by_label("Foot plants").click();
    h.run_steps(2);
    assert!(h.state().session.preview.as_ref().is_some_and(|p| p.raw_metrics.is_some()));
    h.get_by_label("Target: biped.bvh");
    // Pause, then the target panel shows the Biped names.
    h.get_by_label("Pause").click();
    h.run_steps(2);
    assert!(!h.state().session.playing);
    h.get_by_label("Target").click();
    h.run_steps(2);
    assert_eq!(h.state().session.active, Some(Slot::Target));
    h.get_by_label("Bip01 leftHand");
}

#[test]
fn a_bad_file_shows_an_error_and_keeps_the_session() {
    let (_d, source, _, bad) = files();
    let mut h = harness(std::slice::from_ref(&source));
    h.run_steps(2);
    h.state_mut().session.apply(Command::OpenInto(Slot::Source, bad.clone()));
    h.run_steps(2);
    let status = h.state().session.status.clone().expect("status");
    assert!(status.is_error);
    assert!(status.text.contains("broken.glb") && status.text.contains("PNG"), "{}", status.text);
    h.get_by_label_contains("looks like a PNG");
    let doc = h.state().session.source.as_ref().expect("document kept");
    assert_eq!(doc.path, source);
}

#[test]
fn opens_on_the_built_in_content_without_files() {
    let mut h = harness(&[]);
    h.run_steps(3);
    h.get_by_label("Source: Built-in: default behavior set");
    h.get_by_label("Target: Built-in: demo character");
    let s = &h.state().session;
    let src = s.source.as_ref().expect("built-in source");
    assert!(src.imported.clips.len() >= 18, "{} clips", src.imported.clips.len());
    assert_eq!(src.imported.clips[0].name(), "walk_slow");
    let tgt = s.target.as_ref().expect("demo target");
    assert!(tgt.report.humanoid);
    let preview = s.preview.as_ref().expect("the default set plays on the demo character");
    assert_eq!(preview.poses.len(), src.imported.clips[0].frame_count());
    assert!(s.playing);
    // The demo's two toe links are flagged for the artist, and the status line says so.
    let status = s.status.clone().expect("status");
    assert!(status.text.contains("leftToes") && status.text.contains("rightToes"), "{}", status.text);
    h.get_by_value("Clip: walk_slow");
    h.get_by_label("Open source…");
    // The viewport is drawn by the wgpu renderer (lavapipe in CI), not the painter fallback.
    if std::env::var_os("CI").is_some() {
        assert!(h.state().gpu_frames > 0, "the studio drew no frame with wgpu");
    }
    // Choosing another clip re-bakes the preview for it.
    let wave = src.imported.clips.iter().position(|c| c.name() == "wave").expect("wave clip");
    let frames = src.imported.clips[wave].frame_count();
    h.state_mut().session.apply(Command::SelectClip(wave));
    h.run_steps(2);
    assert_eq!(h.state().session.preview.as_ref().map(|p| p.poses.len()), Some(frames));
    h.get_by_value("Clip: wave");
}

/// The demo character written to a temporary folder, and the canonical source with a clip.
fn demo_files() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let (d, source, _, _) = files();
    let demo = d.path().join("demo.glb");
    std::fs::write(&demo, retarget_core::behavior::demo::glb()).expect("write");
    (d, source, demo)
}

fn bone(name: &str) -> usize {
    retarget_core::mapping::bone(name).expect("canonical bone")
}

fn joint_of(h: &Harness<'static, StudioApp>, slot: Slot, b: &str) -> Option<String> {
    let d = h.state().session.doc(slot).expect("doc");
    d.map.get(bone(b)).map(|j| d.imported.skeleton.name(j).to_string())
}

#[test]
fn fix_an_ambiguous_joint_undo_redo_and_it_is_saved_next_to_the_file() {
    let (_d, source, demo) = demo_files();
    let mut h = harness(&[source.clone(), demo.clone()]);
    h.run_steps(3);
    assert_eq!(joint_of(&h, Slot::Target, "leftToes").as_deref(), Some("Bip01 L Toe0"));
    // Show only the doubtful rows, then click one: the bone editor opens for it.
    h.get_by_label("Target").click();
    h.run_steps(2);
    h.get_by_label("Only doubtful").click();
    h.run_steps(2);
    assert!(h.query_by_label("leftUpperArm").is_none(), "confident rows are hidden");
    h.get_by_label("rightToes");
    h.get_by_label("leftToes").click();
    h.run_steps(2);
    assert_eq!(h.state().session.selected_bone, Some((Slot::Target, bone("leftToes"))));
    h.get_by_label("Pick in view");
    // Assign the runner-up (what the joint list and viewport pick both emit).
    let toe1 = h.state().session.target.as_ref().and_then(|d| d.imported.skeleton.find("Bip01 L Toe1")).expect("j");
    h.state_mut().session.apply(Command::Assign { slot: Slot::Target, bone: bone("leftToes"), joint: Some(toe1) });
    h.run_steps(2);
    assert_eq!(joint_of(&h, Slot::Target, "leftToes").as_deref(), Some("Bip01 L Toe1"));
    let d = h.state().session.target.as_ref().expect("doc");
    assert!(d.map.locked[bone("leftToes")], "a hand edit is locked");
    assert!(h.state().session.preview.is_some(), "the retarget follows the edit");
    // Now hand-set, it is no longer doubtful: the filter hides it; without the filter it shows
    // as set by hand, away from the automatic guess.
    assert!(h.query_by_label("leftToes (hand ≠ guess)").is_none());
    h.get_by_label("Only doubtful").click();
    h.run_steps(2);
    h.get_by_label("leftToes (hand ≠ guess)");
    // Saved atomically next to the character, and nothing else written there.
    let sidecar = retarget_app::studio::sidecar_path(&demo);
    let saved = std::fs::read_to_string(&sidecar).expect("sidecar written");
    assert!(saved.contains("\"leftToes\": \"Bip01 L Toe1\""), "{saved}");
    // Undo, redo (buttons and the session agree).
    h.get_by_label("Undo").click();
    h.run_steps(2);
    assert_eq!(joint_of(&h, Slot::Target, "leftToes").as_deref(), Some("Bip01 L Toe0"));
    let saved = std::fs::read_to_string(&sidecar).expect("sidecar");
    assert!(saved.contains("\"leftToes\": \"Bip01 L Toe0\""), "undo is saved too: {saved}");
    h.get_by_label("Redo").click();
    h.run_steps(2);
    assert_eq!(joint_of(&h, Slot::Target, "leftToes").as_deref(), Some("Bip01 L Toe1"));
    // Re-running the automatic map keeps the hand-set bone.
    h.get_by_label("Re-run auto map").click();
    h.run_steps(2);
    assert_eq!(joint_of(&h, Slot::Target, "leftToes").as_deref(), Some("Bip01 L Toe1"));
    // Opening the character again restores the edit from the sidecar.
    drop(h);
    let mut h2 = harness(&[source, demo]);
    h2.run_steps(3);
    assert_eq!(joint_of(&h2, Slot::Target, "leftToes").as_deref(), Some("Bip01 L Toe1"));
    let status = h2.state().session.status.clone().expect("status");
    assert!(status.text.contains("restored the joint map"), "{}", status.text);
    // The input file itself is never written.
    assert_eq!(std::fs::read(_d.path().join("demo.glb")).expect("demo"), retarget_core::behavior::demo::glb());
}

#[test]
fn clearing_a_required_bone_stops_the_retarget_and_says_why() {
    let (_d, source, demo) = demo_files();
    let mut h = harness(&[source, demo]);
    h.run_steps(3);
    h.state_mut().session.apply(Command::Assign { slot: Slot::Target, bone: bone("leftUpperArm"), joint: None });
    h.run_steps(2);
    assert!(h.state().session.preview.is_none());
    let status = h.state().session.status.clone().expect("status");
    assert!(status.is_error && status.text.contains("target leftUpperArm"), "{}", status.text);
    h.state_mut().session.apply(Command::Undo);
    h.run_steps(2);
    assert!(h.state().session.preview.is_some());
}

#[test]
fn mirror_copies_the_left_side_to_the_right() {
    let (_d, source, demo) = demo_files();
    let mut h = harness(&[source, demo]);
    h.run_steps(3);
    let toe1 = h.state().session.target.as_ref().and_then(|d| d.imported.skeleton.find("Bip01 L Toe1")).expect("j");
    h.state_mut().session.apply(Command::Assign { slot: Slot::Target, bone: bone("leftToes"), joint: Some(toe1) });
    h.state_mut().session.apply(Command::MirrorLeftToRight(Slot::Target));
    h.run_steps(2);
    assert_eq!(joint_of(&h, Slot::Target, "rightToes").as_deref(), Some("Bip01 R Toe1"));
    assert_eq!(joint_of(&h, Slot::Target, "rightLowerArm").as_deref(), Some("Bip01 R Forearm"));
    // One undo takes the whole mirror back.
    h.state_mut().session.apply(Command::Undo);
    assert_eq!(joint_of(&h, Slot::Target, "rightToes").as_deref(), Some("Bip01 R Toe0"));
}

#[test]
fn swap_left_and_right_is_one_undoable_edit() {
    let (_d, source, demo) = demo_files();
    let mut h = harness(&[source, demo]);
    h.run_steps(3);
    h.get_by_label("Target").click();
    h.run_steps(2);
    h.get_by_label("Swap left and right").click();
    h.run_steps(2);
    assert_eq!(joint_of(&h, Slot::Target, "leftLowerArm").as_deref(), Some("Bip01 R Forearm"));
    assert_eq!(joint_of(&h, Slot::Target, "rightUpperLeg").as_deref(), Some("Bip01 L Thigh"));
    assert_eq!(joint_of(&h, Slot::Target, "hips").as_deref(), Some("Bip01 Pelvis"));
    // One undo takes the whole swap back.
    h.get_by_label("Undo").click();
    h.run_steps(2);
    assert_eq!(joint_of(&h, Slot::Target, "leftLowerArm").as_deref(), Some("Bip01 L Forearm"));
    assert_eq!(joint_of(&h, Slot::Target, "rightUpperLeg").as_deref(), Some("Bip01 R Thigh"));
}

/// A corpus file, or `None` (after saying so) when `RETARGET_CORPUS` is unset.

#[test]
fn the_view_frames_the_whole_mesh_of_a_big_headed_character() {
    // KayKit's chibi knight: the helmet reaches far above the head joint.
    let Some(knight) = corpus_file("characters/kaykit-adventurers__Knight.glb") else { return };
    let mut h = harness(&[]);
    h.state_mut().session = retarget_app::studio::Session::default();
    h.state_mut().session.apply(Command::OpenInto(Slot::Target, knight));
    h.run_steps(3);
    let doc = h.state().session.target.as_ref().expect("the knight opens");
    let im = &doc.imported;
    let rest = im.skeleton.rest_local().to_vec();
    let mesh = retarget_app::framing::skinned_vertices(im, &rest);
    let joints = retarget_app::render::world_positions(im, &rest);
    let top = |ps: &[glam::Vec3]| ps.iter().map(|p| p.y).fold(f32::NEG_INFINITY, f32::max);
    let bottom = mesh.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
    let height = top(&mesh) - bottom;
    assert!(top(&mesh) > top(&joints) + 0.1 * height, "the test needs a mesh well above the joints");
    let rect = h.state().slot_rect(Slot::Target).expect("the target is drawn");
    let outside = mesh
        .iter()
        .filter(|p| !h.state().world_screen_pos(Slot::Target, **p).is_some_and(|q| rect.contains(q)))
        .count();
    assert_eq!(outside, 0, "{outside} of {} vertices outside the view", mesh.len());
}

#[test]
fn export_all_clips_in_the_background_with_a_summary() {
    let mut h = harness(&[]);
    h.run_steps(3);
    let out = tempfile::tempdir().expect("tempdir");
    h.get_by_label("Export all…");
    let n = h.state().session.source.as_ref().map_or(0, |d| d.imported.clips.len());
    h.state_mut().start_export((0..n).collect(), retarget_app::behaviors::ExportFormat::Bvh, out.path().to_path_buf());
    for _ in 0..600 {
        h.run_steps(1);
        if !h.state().exporting() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(!h.state().exporting(), "the export finished");
    h.run_steps(2);
    h.get_by_label("Export summary");
    let results = h.state().export_summary.clone().expect("summary");
    assert_eq!(results.len(), n);
    for r in results {
        let e = r.expect("clip exported");
        let bytes = std::fs::read(&e.path).expect("file written");
        let im = retarget_core::import(&bytes, None, &e.name, &|_| None).expect("re-imports");
        assert_eq!(im.skeleton.names()[1], "Bip01 Pelvis");
        assert_eq!(im.clips[0].frame_count(), e.frames);
    }
    let status = h.state().session.status.clone().expect("status");
    assert!(status.text.contains(&format!("Exported {n} of {n}")), "{}", status.text);
    h.get_by_label("Close").click();
    h.run_steps(2);
    assert!(h.state().export_summary.is_none());
}

fn wait_loaded(h: &mut Harness<'static, StudioApp>) {
    for _ in 0..500 {
        h.run_steps(1);
        if !h.state().loading() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    assert!(!h.state().loading(), "the file finished loading");
    h.run_steps(2);
}

#[test]
fn files_load_in_the_background_into_the_right_slot_and_are_remembered() {
    let (d, source, _, bad) = files();
    let (_keep, _, demo) = demo_files();
    let mut h = harness(&[]);
    h.run_steps(2);
    let config = d.path().join("config");
    h.state_mut().set_config_dir(config.clone());
    // A motion file without a mesh goes to the source, a character with a mesh to the target.
    h.state_mut().start_load(None, source.clone());
    wait_loaded(&mut h);
    assert_eq!(h.state().session.source.as_ref().map(|d| d.path.clone()), Some(source.clone()));
    h.state_mut().start_load(None, demo.clone());
    wait_loaded(&mut h);
    assert_eq!(h.state().session.target.as_ref().map(|d| d.path.clone()), Some(demo.clone()));
    assert!(h.state().session.preview.is_some());
    // Both are in the recent list, saved in the settings folder.
    assert_eq!(h.state().recent.len(), 2);
    let saved = std::fs::read_to_string(config.join("studio.json")).expect("settings written");
    assert!(saved.contains("demo.glb") && saved.contains("canonical_wave.bvh"), "{saved}");
    h.get_by_label("Recent");
    // A broken file: an error naming it, and nothing lost.
    h.state_mut().start_load(Some(Slot::Target), bad);
    wait_loaded(&mut h);
    let status = h.state().session.status.clone().expect("status");
    assert!(status.is_error && status.text.contains("broken.glb"), "{}", status.text);
    assert_eq!(h.state().session.target.as_ref().map(|d| d.path.clone()), Some(demo));
}

#[test]
fn timeline_steps_loops_and_changes_speed() {
    let mut h = harness(&[]);
    h.run_steps(2);
    let period = h.state().session.current_clip().map(|c| c.frame_period()).expect("clip");
    h.state_mut().session.apply(Command::SetTime(0.0));
    h.state_mut().session.apply(Command::Step(3));
    assert!((h.state().session.time - 3.0 * period).abs() < 1e-5);
    assert!(!h.state().session.playing, "stepping pauses");
    h.state_mut().session.apply(Command::Step(-10));
    assert_eq!(h.state().session.time, 0.0);
    h.state_mut().session.apply(Command::SetSpeed(9.0));
    assert_eq!(h.state().session.speed, 4.0);
    // Without looping, playback stops at the end.
    h.state_mut().session.apply(Command::SetLoop(false));
    let end = h.state().session.duration();
    h.state_mut().session.apply(Command::SetTime(end - 0.01));
    h.state_mut().session.apply(Command::SetPlaying(true));
    h.run_steps(5);
    assert!(!h.state().session.playing);
    assert!((h.state().session.time - end).abs() < 1e-3, "{} vs {end}", h.state().session.time);
    h.get_by_label("?").click();
    h.run_steps(2);
    h.get_by_label("Keyboard and mouse");
    h.get_by_label("previous / next frame");
}

/// The corpus folder, or `None` (and a note) when `RETARGET_CORPUS` is unset.
fn corpus() -> Option<PathBuf> {
    let Some(v) = std::env::var_os("RETARGET_CORPUS") else {
        eprintln!("skipped: RETARGET_CORPUS is not set");
        return None;
    };
    let p = PathBuf::from(v);
    let p = if p.is_absolute() { p } else { PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").join(p) };
    Some(p)
}

#[test]
fn artist_fixes_a_mixamo_joint_by_list_and_by_picking_in_the_view() {
    let Some(c) = corpus() else { return };
    // Copies, so the sidecar is written next to them and never into the corpus.
    let d = tempfile::tempdir().expect("tempdir");
    let (bvh, glb) = (d.path().join("walk.bvh"), d.path().join("Xbot.glb"));
    std::fs::copy(c.join("bvh/cmu_cgspeed_12_03_walk.bvh"), &bvh).expect("copy");
    std::fs::copy(c.join("models/mixamo-xbot__Xbot.glb"), &glb).expect("copy");
    let mut h = harness(&[]);
    h.run_steps(2);
    // Opened the way the Open dialogs open files: read in the background, then adopted.
    h.state_mut().start_load(Some(Slot::Source), bvh);
    wait_loaded(&mut h);
    h.state_mut().start_load(Some(Slot::Target), glb.clone());
    wait_loaded(&mut h);
    h.state_mut().session.apply(Command::SetPlaying(false));
    h.run_steps(3);
    assert!(h.state().session.preview.is_some(), "the walk plays on Xbot");
    let skel = h.state().session.target.as_ref().map(|d| d.imported.skeleton.clone()).expect("target");
    let name_of = |h: &Harness<'static, StudioApp>, b: &str| joint_of(h, Slot::Target, b);
    assert_eq!(name_of(&h, "head").as_deref(), Some("mixamorig:Head"));
    // Fold the file facts and the body view, as an artist does to give the table the room.
    h.get_by_label("File").click();
    h.get_by_label("Body").click();
    h.run_steps(2);
    // By the list: click the bone, open its joint list, type to search, choose.
    h.get_by_label("head").click();
    h.run_steps(2);
    assert_eq!(h.state().session.selected_bone, Some((Slot::Target, bone("head"))), "the bone editor is open");
    h.get_by_value("mixamorig:Head").click();
    h.run_steps(2);
    h.get_by_role(egui::accesskit::Role::TextInput).type_text("headtop");
    h.run_steps(2);
    h.get_by_label("mixamorig:HeadTop_End").click();
    h.run_steps(2);
    assert_eq!(name_of(&h, "head").as_deref(), Some("mixamorig:HeadTop_End"));
    let sidecar = retarget_app::studio::sidecar_path(&glb);
    let saved = std::fs::read_to_string(&sidecar).expect("saved");
    assert!(saved.contains("\"head\": \"mixamorig:HeadTop_End\""), "{saved}");
    h.get_by_label("Undo").click();
    h.run_steps(2);
    assert_eq!(name_of(&h, "head").as_deref(), Some("mixamorig:Head"));
    assert!(std::fs::read_to_string(&sidecar).expect("saved").contains("\"head\": \"mixamorig:Head\""));
    h.get_by_label("Redo").click();
    h.run_steps(2);
    assert_eq!(name_of(&h, "head").as_deref(), Some("mixamorig:HeadTop_End"));
    // By picking: Pick in view, then click the real head joint where it is drawn.
    h.get_by_label("Pick in view").click();
    h.run_steps(2);
    assert!(h.state().session.pick_mode);
    let head = skel.find("mixamorig:Head").expect("joint");
    let pos = h.state().joint_screen_pos(Slot::Target, head).expect("drawn");
    h.hover_at(pos);
    h.run_steps(1);
    h.drag_at(pos);
    h.run_steps(1);
    h.drop_at(pos);
    h.run_steps(3);
    assert_eq!(name_of(&h, "head").as_deref(), Some("mixamorig:Head"), "picked in the view");
    assert_eq!(h.state().session.selected, Some((Slot::Target, head)), "the picked joint is the selected row");
    assert!(std::fs::read_to_string(&sidecar).expect("saved").contains("\"head\": \"mixamorig:Head\""));
}

#[test]
fn the_body_view_flags_the_doubtful_bones_and_opens_them_on_click() {
    let mut h = harness(&[]);
    h.run_steps(3);
    h.get_by_label("Target").click();
    h.run_steps(2);
    h.get_by_label("Body");
    // One marker per canonical bone of the built-in profile (fingers included).
    let markers = h.query_all_by_label_contains("body ").count();
    assert_eq!(markers, retarget_core::mapping::HUMANOID.len(), "a marker per canonical bone");
    // The demo's ambiguous toe: clicking its marker opens the bone editor for it.
    h.get_by_label("body leftToes").click();
    h.run_steps(2);
    assert_eq!(h.state().session.selected_bone, Some((Slot::Target, bone("leftToes"))));
    h.get_by_label("Pick in view");
    h.get_by_label("body leftToes").click();
    h.run_steps(2);
    assert_eq!(h.state().session.selected_bone, None, "a second click closes the editor");
}

#[test]
fn the_source_foot_paths_are_scaled_onto_the_target_floor_with_contacts() {
    let mut h = harness(&[]);
    h.run_steps(3);
    let s = &h.state().session;
    let p = s.preview.as_ref().expect("built-in preview");
    assert_eq!(p.source_paths.len(), 2);
    assert_eq!(p.scaled_source_paths.len(), 2);
    let src = s.source.as_ref().expect("source");
    let tgt = s.target.as_ref().expect("target");
    let hip_height = |d: &retarget_app::studio::Document| {
        let hips = d.map.get(bone("hips")).expect("hips");
        let rest = d.imported.skeleton.rest_positions();
        (rest[hips].y - rest.iter().map(|q| q.y).fold(f32::INFINITY, f32::min)) * d.imported.frame.metres_per_unit
    };
    // Hip-height root scaling: the scaled path covers ratio × the source's ground distance.
    let ratio = hip_height(tgt) / hip_height(src);
    let travel = |path: &[glam::Vec3]| {
        let (a, b) = (path[0], path[path.len() - 1]);
        glam::Vec2::new(b.x - a.x, b.z - a.z).length()
    };
    let (ts, tt) = (travel(&p.source_paths[0]), travel(&p.scaled_source_paths[0]));
    assert!(ts > 0.5, "walk_slow travels ({ts} m)");
    assert!((tt / ts - ratio).abs() < 0.02 * ratio, "scaled travel {tt} / {ts} vs ratio {ratio}");
    // The scaled path sits on the target's floor like the target's own (final) path.
    let low = |path: &[glam::Vec3]| path.iter().map(|q| q.y).fold(f32::INFINITY, f32::min);
    let (ls, lf) = (low(&p.scaled_source_paths[0]), low(&p.foot_paths[0]));
    assert!((ls - lf).abs() < 0.03, "scaled source low {ls} vs target final low {lf}");
    // Walking: each foot is planted for part of the clip, not all of it.
    for c in &p.contacts {
        assert_eq!(c.len(), p.poses.len());
        let share = c.iter().filter(|&&x| x).count() as f32 / c.len() as f32;
        assert!((0.3..0.9).contains(&share), "planted share {share}");
    }
    // The overlay toggles are there.
    for label in ["Source foot paths", "Contacts", "Skeleton", "Mesh", "Paths without foot plants"] {
        h.get_by_label(label);
    }
}

#[test]
fn options_and_overlays_persist_between_runs() {
    let d = tempfile::tempdir().expect("tempdir");
    let config = d.path().join("config");
    let mut h = harness(&[]);
    h.run_steps(2);
    h.state_mut().set_config_dir(config.clone());
    h.get_by_label("Contacts").click();
    h.get_by_label("Skeleton").click();
    h.run_steps(2);
    h.get_by_label("Foot plants").click();
    h.run_steps(2);
    h.state_mut().session.apply(Command::SetSpeed(0.5));
    h.run_steps(2);
    let saved = std::fs::read_to_string(config.join("studio.json")).expect("settings written");
    assert!(saved.contains("\"footPlant\": false") && saved.contains("\"showContacts\": false"), "{saved}");
    drop(h);
    // A new studio reading the same folder comes back as it was left.
    let mut h2 = harness(&[]);
    h2.run_steps(2);
    h2.state_mut().set_config_dir(config);
    h2.run_steps(2);
    let app = h2.state();
    assert!(!app.session.options.foot_plant);
    assert!(!app.show_contacts && !app.show_skeleton && app.show_mesh);
    assert_eq!(app.session.speed, 0.5);
    assert!(app.session.preview.as_ref().is_some_and(|p| p.raw_metrics.is_none()), "retargeted without plants");
}

#[test]
fn a_long_take_previews_its_first_minute_and_exports_whole() {
    // Six minutes at 120 Hz: longer than the preview and than the whole-clip export path.
    let d = tempfile::tempdir().expect("tempdir");
    let take = d.path().join("six_minutes.bvh");
    let mut f = std::io::BufWriter::new(std::fs::File::create(&take).expect("create"));
    let frames = retarget_core::behavior::synth::long::write_walk_bvh(360.0, 120.0, &mut f).expect("generate");
    drop(f);
    let (_keep, _, demo) = demo_files();
    let mut h = harness(&[]);
    h.run_steps(2);
    h.state_mut().start_load(Some(Slot::Source), take.clone());
    h.state_mut().start_load(Some(Slot::Target), demo);
    wait_loaded(&mut h);
    let s = &h.state().session;
    let p = s.preview.as_ref().expect("preview");
    assert!(p.truncated);
    assert_eq!(p.poses.len(), retarget_app::studio::PREVIEW_FRAMES);
    assert!((s.duration() - (p.poses.len() - 1) as f32 / 120.0).abs() < 1e-3, "plays what was baked");
    let status = s.status.clone().expect("status");
    assert!(status.text.contains("6:00 long") && status.text.contains("first 1:00"), "{}", status.text);
    // Export moves the whole take, streamed in windows, without whole-clip metrics.
    let out = d.path().join("on_demo.bvh");
    h.state_mut().start_export(vec![0], retarget_app::behaviors::ExportFormat::Bvh, out.clone());
    for _ in 0..3000 {
        h.run_steps(1);
        if !h.state().exporting() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(!h.state().exporting(), "the export finished");
    let results = h.state().export_summary.clone().expect("summary");
    let e = results[0].as_ref().expect("exported");
    assert_eq!(e.frames, frames);
    assert!(e.metrics.is_none());
    let im = retarget_core::import(&std::fs::read(&out).expect("written"), None, "x", &|_| None).expect("re-imports");
    assert_eq!(im.clips[0].frame_count(), frames);
    assert_eq!(im.skeleton.names()[1], "Bip01 Pelvis");
}

#[test]
fn behavior_tests_and_a_bml_script_run_on_the_target() {
    let mut h = harness(&[]);
    h.run_steps(3);
    h.get_by_label("Behaviors…").click();
    h.run_steps(2);
    h.get_by_label("Run behavior tests").click();
    h.run_steps(2);
    let trials = h.state().session.behavior_tests.as_ref().expect("tests ran");
    // The controllers' 14 and walking to a point and back (stop, foot slide) with the default
    // set's walking clips.
    assert_eq!(trials.len(), 16);
    assert!(trials.iter().all(|t| t.result.pass), "every test passes on the demo character");
    h.get_by_label("gaze yaw 60 pitch 0");
    h.get_by_label("walk to a point and back: stop");
    assert_eq!(h.query_all_by_label("pass").count(), 16);
    // A row shows that test's pose on the target.
    h.get_by_label("head nod 15 deg").click();
    h.run_steps(2);
    let shown = h.state().session.shown_trial.expect("shown");
    assert_eq!(
        h.state().session.behavior_tests.as_ref().map(|t| t[shown].result.name.clone()).as_deref(),
        Some("head nod 15 deg")
    );
    h.get_by_label("Back to the clip").click();
    h.run_steps(2);
    assert!(h.state().session.shown_trial.is_none());
    // The default script performs with the source's wave and idle.
    h.get_by_label("Perform").click();
    h.run_steps(2);
    let p = h.state().session.performance.as_ref().expect("performing");
    assert_eq!(p.schedule.iter().map(|t| t.id.as_str()).collect::<Vec<_>>(), ["look", "yes", "hi", "take"]);
    assert!(h.state().session.duration() > 5.0);
    assert!(h.state().session.playing);
    // A script that walks: the target walks to the door with the source's walking clips, moved
    // onto it, and nods there; its last frame stands on the door's point.
    h.state_mut().bml_text =
        "<bml>\n  <locomotion id=\"w\" target=\"1 0 2\"/>\n  <head id=\"n\" lexeme=\"NOD\" start=\"w:end\"/>\n</bml>"
            .into();
    h.get_by_label("Perform").click();
    h.run_steps(2);
    {
        let session = &h.state().session;
        let p = session.performance.as_ref().expect("walking");
        assert!(p.schedule[1].times[0] > 1.5, "the nod waits for the walk: {:?}", p.schedule[1].times);
        let tgt = session.target.as_ref().expect("target");
        let rig = retarget_core::behavior::locomotion::Rig::new(&tgt.imported.skeleton, &tgt.imported.frame, &tgt.map)
            .expect("rig");
        let (end, _) = rig.placement(&tgt.imported.skeleton, p.poses.last().expect("frames"));
        assert!(end.distance(glam::Vec3::new(1.0, 0.0, 2.0)) < 0.05, "stopped at {end}");
    }
    // A broken script says where, and the performance stops nothing else.
    h.state_mut().bml_text = "<bml>\n  <head id=\"h\" lexeme=\"WINK\"/>\n</bml>".into();
    h.get_by_label("Perform").click();
    h.run_steps(2);
    let status = h.state().session.status.clone().expect("status");
    assert!(
        status.is_error && status.text.contains("line 2, column 3") && status.text.contains("WINK"),
        "{}",
        status.text
    );
    assert!(h.state().session.performance.is_some(), "the last good performance keeps playing");
    h.get_by_label("Stop").click();
    h.run_steps(2);
    assert!(h.state().session.performance.is_none());
}

#[test]
fn a_joint_chain_thousands_deep_lists_without_nesting_forever() {
    // 3 000 joints in one chain (a hostile file): the joint tree nests 24 levels, then lists.
    let d = tempfile::tempdir().expect("tempdir");
    let mut bvh = String::from("HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n");
    for i in 1..3000 {
        bvh.push_str(&format!("JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"));
    }
    bvh.push_str(&"}\n".repeat(3000));
    bvh.push_str("MOTION\nFrames: 1\nFrame Time: 0.033\n");
    bvh.push_str(&vec!["0"; 9000].join(" "));
    bvh.push('\n');
    let path = d.path().join("chain.bvh");
    std::fs::write(&path, bvh).expect("write");
    // A tall window, so the rows below the nesting limit are on screen.
    let files = vec![path];
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 3000.0))
        .wgpu()
        .build_eframe(move |_cc| StudioApp::new(&files, None));
    h.run_steps(3);
    // The side panel's "Joints" section (the file facts also say "Joints").
    for n in h.query_all_by_label("Joints") {
        n.click();
    }
    h.run_steps(3);
    h.get_by_label("j23");
    h.get_by_label("[depth 24] j24");
    h.get_by_label("[depth 60] j60");
}

#[test]
fn dragging_a_scene_object_moves_it_and_the_script_follows() {
    let mut h = harness(&[]);
    h.run_steps(3);
    h.get_by_label("Behaviors…").click();
    h.run_steps(2);
    h.get_by_label("Perform").click();
    h.run_steps(3);
    assert!(h.state().session.performance.is_some());
    let visitor = h.state().session.objects.iter().position(|o| o.0 == "visitor").expect("visitor");
    let before = h.state().session.objects[visitor].1;
    let from = h.state().object_screen_pos(visitor).expect("drawn");
    // Drag it 80 points to the right in the view.
    h.drag_at(from);
    h.run_steps(1);
    for k in 1..=8 {
        h.hover_at(from + egui::vec2(10.0 * k as f32, 0.0));
        h.run_steps(1);
    }
    h.drop_at(from + egui::vec2(80.0, 0.0));
    h.run_steps(3);
    let after = h.state().session.objects[visitor].1;
    assert!(after.distance(before) > 0.1, "moved from {before} to {after}");
    assert!((after.y - before.y).abs() < 0.05, "a horizontal drag keeps its height");
    let now = h.state().object_screen_pos(visitor).expect("drawn");
    assert!((now.x - (from.x + 80.0)).abs() < 6.0, "it follows the pointer: {now:?} vs {from:?}");
    // The script performed again with the new position: the gaze ends on it.
    let s = &h.state().session;
    let p = s.performance.as_ref().expect("still performing");
    assert_eq!(p.objects[visitor].1, after);
}

/// A body that lost its left arm opens with its partial map: not a humanoid, the reason and the
/// bones still to map in the side panel, no preview. Once the artist maps the required bones by
/// hand, the target plays.
#[test]
fn a_partial_map_is_shown_and_completed_by_hand() {
    let (d, source, _, _) = files();
    let s = retarget_core::canonical::skeleton();
    let cut = s.find("leftShoulder").expect("joint");
    let mut raw = s.to_raw();
    let gone: Vec<bool> =
        (0..s.len()).map(|j| std::iter::successors(Some(j), |&k| s.parent(k)).any(|k| k == cut)).collect();
    let mut index = vec![usize::MAX; s.len()];
    let mut kept = Vec::new();
    for (j, joint) in raw.joints.drain(..).enumerate() {
        if !gone[j] {
            index[j] = kept.len();
            kept.push(joint);
        }
    }
    for j in &mut kept {
        j.parent = j.parent.map(|p| index[p]);
    }
    // A strap hanging behind the chest, which no guess takes for an arm: joints for the artist.
    let chest = index[s.find("chest").expect("joint")];
    for (k, name) in ["Strap1", "Strap2", "Strap3"].into_iter().enumerate() {
        let parent = if k == 0 { chest } else { kept.len() - 1 };
        let rest = retarget_core::Transform { translation: glam::vec3(0.0, -0.1, -0.12), ..Default::default() };
        kept.push(retarget_core::skeleton::RawJoint::new(name.to_string(), Some(parent), rest));
    }
    raw.joints = kept;
    let one_arm = retarget_core::Skeleton::from_raw(&raw).expect("valid").0;
    let target = d.path().join("one_arm.bvh");
    std::fs::write(&target, retarget_core::io::bvh::write(&one_arm, None, None)).expect("write");
    let mut h = harness(&[source, target]);
    h.run_steps(3);
    let status = h.state().session.status.as_ref().map(|s| s.text.clone()).unwrap_or_default();
    assert!(status.contains("partial map"), "{status}");
    {
        let tgt = h.state().session.target.as_ref().expect("the one-armed body opens");
        assert!(!tgt.report.humanoid && !tgt.is_humanoid());
        assert!(tgt.report.reason.as_deref().is_some_and(|r| r.contains("one arm")), "{:?}", tgt.report.reason);
        assert_eq!(tgt.map.get(bone("rightLowerArm")), one_arm.find("rightLowerArm"));
        assert_eq!(tgt.map.get(bone("leftLowerArm")), None);
    }
    assert!(h.state().session.preview.is_none());
    h.get_by_label("Target").click();
    h.run_steps(2);
    h.get_by_label("no: partial map");
    h.get_by_label("Still to map (click a red bone in the joint map):");
    // The artist maps what the guess left out (here onto the strap, for the test's sake).
    for (b, j) in [("leftUpperArm", "Strap1"), ("leftLowerArm", "Strap2"), ("leftHand", "Strap3")] {
        let joint = one_arm.find(j);
        h.state_mut().session.apply(Command::Assign { slot: Slot::Target, bone: bone(b), joint });
    }
    h.run_steps(2);
    assert!(h.state().session.target.as_ref().is_some_and(|t| t.is_humanoid()));
    assert!(h.state().session.preview.is_some(), "{:?}", h.state().session.status.as_ref().map(|s| &s.text));
    h.get_by_label("yes, completed by hand");
}

#[test]
fn the_status_bar_shows_the_cpu_and_gpu_time_per_frame() {
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 720.0))
        .wgpu_setup(retarget_app::studio::with_gpu_timing(egui_kittest::wgpu::default_wgpu_setup()))
        .build_eframe(|_cc| StudioApp::new(&[], None));
    // A frame's GPU time comes back a frame or two after it was drawn.
    h.run_steps(12);
    assert!(h.state().gpu_frames > 0, "the viewport is drawn with wgpu");
    // A label's text is its accesskit value.
    let label = h.query_by_label_contains("CPU ").and_then(|n| n.accesskit_node().value());
    let label = label.expect("the frame times in the status bar");
    assert!(label.starts_with("CPU "), "{label}");
    match h.state().gpu_ms {
        Some(ms) => {
            // The label was laid out a frame before the latest time came back.
            let shown: f32 = label
                .split("GPU ")
                .nth(1)
                .and_then(|t| t.strip_suffix(" ms"))
                .and_then(|t| t.parse().ok())
                .unwrap_or_else(|| panic!("no GPU time in {label:?}"));
            assert!(ms > 0.0 && shown > 0.0, "{ms} ms: {label}");
        }
        // lavapipe (CI) has timestamp queries; another adapter may not.
        None => {
            assert!(std::env::var_os("CI").is_none(), "no GPU time on CI: {label}");
            assert!(label.ends_with("GPU –"), "{label}");
        }
    }
}
