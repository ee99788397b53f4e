//! Studio flows driven through egui_kittest (no GPU needed: they query the accessibility tree
//! and click widgets by label; the viewport falls back to egui's painter).

use std::path::PathBuf;

use egui_kittest::{Harness, kittest::Queryable as _};
use retarget_app::studio::{Command, Slot, StudioApp};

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
    Harness::builder().with_size(egui::vec2(1280.0, 720.0)).build_eframe(move |_cc| StudioApp::new(&files, None))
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
    h.get_by_label_contains("Foot slide");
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
    // Choosing another clip re-bakes the preview for it.
    let wave = src.imported.clips.iter().position(|c| c.name() == "wave").expect("wave clip");
    let frames = src.imported.clips[wave].frame_count();
    h.state_mut().session.apply(Command::SelectClip(wave));
    h.run_steps(2);
    assert_eq!(h.state().session.preview.as_ref().map(|p| p.poses.len()), Some(frames));
    h.get_by_value("Clip: wave");
}
