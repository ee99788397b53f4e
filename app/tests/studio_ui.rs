//! Studio shell flows driven through egui_kittest (no GPU needed for these: they query the
//! accessibility tree and click widgets by label).

use std::path::PathBuf;

use egui_kittest::{Harness, kittest::Queryable as _};
use retarget_app::studio::{Command, StudioApp};

const BVH: &str = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 90 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n  JOINT LeftUpLeg\n  {\n    OFFSET 10 0 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    End Site\n    {\n      OFFSET 0 -80 0\n    }\n  }\n  JOINT RightUpLeg\n  {\n    OFFSET -10 0 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    End Site\n    {\n      OFFSET 0 -80 0\n    }\n  }\n  JOINT Spine\n  {\n    OFFSET 0 20 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    End Site\n    {\n      OFFSET 0 60 0\n    }\n  }\n}\nMOTION\nFrames: 2\nFrame Time: 0.0333333\n0 90 0 0 0 0 0 0 0 0 0 0 0 0 0\n0 90 1 0 0 0 0 0 0 0 0 0 0 0 0\n";

fn files() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let d = tempfile::tempdir().expect("tempdir");
    let good = d.path().join("walk.bvh");
    std::fs::write(&good, BVH).expect("write");
    let bad = d.path().join("broken.glb");
    std::fs::write(&bad, b"\x89PNG\r\n\x1a\n not a model").expect("write");
    (d, good, bad)
}

#[test]
fn opens_a_file_and_shows_its_joint_tree() {
    let (_d, good, _) = files();
    let mut h =
        Harness::builder().with_size(egui::vec2(1280.0, 720.0)).build_eframe(|_cc| StudioApp::new(&[good], None));
    h.run_steps(3);
    h.get_by_label("Hips");
    h.get_by_label("Spine");
    h.get_by_label("walk.bvh");
    // Clicking a joint in the tree selects it.
    h.get_by_label("Spine").click();
    h.run_steps(2);
    let spine = h.state().session.document.as_ref().and_then(|d| d.imported.skeleton.find("Spine"));
    assert_eq!(h.state().session.selected, spine);
}

#[test]
fn a_bad_file_shows_an_error_and_keeps_the_session() {
    let (_d, good, bad) = files();
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 720.0))
        .build_eframe(|_cc| StudioApp::new(std::slice::from_ref(&good), None));
    h.run_steps(2);
    h.state_mut().session.apply(Command::Open(bad.clone()));
    h.run_steps(2);
    let status = h.state().session.status.clone().expect("status");
    assert!(status.is_error);
    assert!(status.text.contains("broken.glb") && status.text.contains("PNG"), "{}", status.text);
    h.get_by_label_contains("looks like a PNG");
    // The file that was open is still open.
    let doc = h.state().session.document.as_ref().expect("document kept");
    assert_eq!(doc.path, good);
    h.get_by_label("Hips");
}

#[test]
fn starts_empty_without_files() {
    let mut h = Harness::builder().with_size(egui::vec2(1280.0, 720.0)).build_eframe(|_cc| StudioApp::new(&[], None));
    h.run_steps(2);
    h.get_by_label("No file open.");
    h.get_by_label("Open…");
}
