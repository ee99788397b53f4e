//! The session's commands, driven without a window: opening (built-in content and a file through
//! the studio's own path), joint-map edits (assign, clear, re-run, mirror) and undo and redo.

use std::{
    path::{Path, PathBuf},
    sync::Arc,
};

use retarget_core::mapping::{self, HUMANOID, JointMap, MapFile};

use super::{Command, Loaded, Session, Slot, sidecar_path};

/// The demo character written as GLB into a fresh folder (kept alive by the returned guard).
fn demo_file() -> (tempfile::TempDir, PathBuf) {
    let d = tempfile::tempdir().expect("tempdir");
    let path = d.path().join("demo.glb");
    std::fs::write(&path, retarget_core::behavior::demo::glb()).expect("write the demo character");
    (d, path)
}

/// A session with the demo character opened as the target, the way the studio opens a file.
fn session_with_demo(path: &Path) -> Session {
    let mut s = Session::default();
    s.apply(Command::OpenInto(Slot::Target, path.to_path_buf()));
    assert!(s.target.is_some(), "the demo character opens: {:?}", s.status);
    s
}

fn bone(name: &str) -> mapping::Bone {
    mapping::bone(name).expect("a canonical bone")
}

fn map(s: &Session) -> JointMap {
    s.target.as_ref().expect("target").map.clone()
}

/// The target joint named `name`.
fn joint(s: &Session, name: &str) -> usize {
    s.target.as_ref().expect("target").imported.skeleton.find(name).expect("a demo joint")
}

/// The name of the target joint a bone is mapped to.
fn mapped_name(s: &Session, b: &str) -> Option<String> {
    let d = s.target.as_ref().expect("target");
    d.map.get(bone(b)).map(|j| d.imported.skeleton.name(j).to_string())
}

fn assign(s: &mut Session, b: &str, j: Option<usize>) {
    s.apply(Command::Assign { slot: Slot::Target, bone: bone(b), joint: j });
}

/// The map saved next to the file, as bone -> joint names.
fn sidecar(path: &Path) -> MapFile {
    let text = std::fs::read_to_string(sidecar_path(path)).expect("sidecar written");
    MapFile::from_json(&text).expect("a whole mapping file")
}

#[test]
fn open_builtin_fills_both_slots_and_retargets() {
    let mut s = Session::default();
    s.open_builtin();
    let src = s.source.as_ref().expect("built-in source");
    assert!(src.imported.clips.len() >= 18, "{} clips", src.imported.clips.len());
    assert_eq!(src.imported.clips[0].name(), "walk_slow");
    assert_eq!(src.path, PathBuf::from("Built-in: default behavior set"));
    assert!(src.sidecar.is_none(), "built-in content saves no sidecar");
    let tgt = s.target.as_ref().expect("demo target");
    assert!(tgt.report.humanoid);
    assert_eq!(tgt.path, PathBuf::from("Built-in: demo character"));
    assert!(tgt.sidecar.is_none());
    // Fresh automatic maps, nothing set by hand, nothing to undo.
    assert_eq!(tgt.map, JointMap::from_report(&tgt.report));
    assert!(tgt.map.locked.iter().all(|&l| !l));
    assert!(s.undo.is_empty() && s.redo.is_empty());
    assert_ne!(src.id, tgt.id);
    assert_eq!(s.active, Some(Slot::Target));
    assert_eq!(s.clip, 0);
    let preview = s.preview.as_ref().expect("the default set plays on the demo character");
    assert_eq!(preview.poses.len(), s.current_clip().expect("clip").frame_count());
    assert_eq!(preview.poses[0].len(), tgt.imported.skeleton.len());
    let status = s.status.as_ref().expect("status");
    assert!(!status.is_error, "{}", status.text);
    assert!(status.text.starts_with("Built-in default set retargeted onto the demo character"), "{}", status.text);
}

#[test]
fn opens_a_file_as_the_studio_does() {
    let (_d, path) = demo_file();
    // Open goes to the first empty slot: the source.
    let mut s = Session::default();
    s.apply(Command::Open(path.clone()));
    assert!(s.source.is_some() && s.target.is_none());
    assert_eq!(s.active, Some(Slot::Source));
    // OpenInto puts it in the slot asked for, with its automatic map and its sidecar path.
    let s = session_with_demo(&path);
    let d = s.target.as_ref().expect("target");
    assert_eq!(d.path, path);
    assert_eq!(d.sidecar.as_deref(), Some(sidecar_path(&path).as_path()));
    assert!(d.report.humanoid);
    assert_eq!(d.map, JointMap::from_report(&d.report));
    assert_eq!(d.imported.skeleton.len(), retarget_core::behavior::demo::raw_skeleton().joints.len());
    assert_eq!(mapped_name(&s, "hips").as_deref(), Some("Bip01 Pelvis"));
    assert_eq!(mapped_name(&s, "leftUpperLeg").as_deref(), Some("Bip01 L Thigh"));
    let status = s.status.as_ref().expect("status");
    assert!(!status.is_error, "{}", status.text);
    assert!(status.text.starts_with("Opened ") && status.text.contains("demo.glb as target"), "{}", status.text);
    // Opening writes nothing until the map is edited.
    assert!(!sidecar_path(&path).exists());
}

#[test]
fn a_file_read_in_the_background_is_adopted() {
    let (_d, path) = demo_file();
    let imported = crate::load::load_path(&path, &crate::load::LoadOptions::default()).expect("load");
    let joints = imported.skeleton.len();
    let mut s = Session::default();
    s.apply(Command::Adopt(Slot::Target, path.clone(), Loaded(Arc::new(imported))));
    let d = s.target.as_ref().expect("adopted");
    assert_eq!(d.path, path);
    assert_eq!(d.imported.skeleton.len(), joints);
    assert_eq!(s.active, Some(Slot::Target));
}

#[test]
fn a_file_that_fails_to_open_leaves_the_session() {
    let (d, path) = demo_file();
    let mut s = session_with_demo(&path);
    let before = map(&s);
    s.apply(Command::OpenInto(Slot::Target, d.path().join("missing.glb")));
    let status = s.status.as_ref().expect("status");
    assert!(status.is_error && status.text.starts_with("Could not open"), "{}", status.text);
    assert_eq!(s.target.as_ref().expect("kept").path, path);
    assert_eq!(map(&s), before);
}

#[test]
fn assign_sets_a_bone_by_hand_and_saves_it() {
    let (_d, path) = demo_file();
    let mut s = session_with_demo(&path);
    let auto = map(&s);
    let toes = bone("leftToes");
    let toe1 = joint(&s, "Bip01 L Toe1");
    assert_ne!(auto.get(toes), Some(toe1), "the test needs a change");
    assign(&mut s, "leftToes", Some(toe1));
    let m = map(&s);
    assert_eq!(m.get(toes), Some(toe1));
    assert!(m.locked[toes]);
    // Only that bone changed.
    for b in (0..HUMANOID.len()).filter(|&b| b != toes) {
        assert_eq!((m.joints[b], m.locked[b]), (auto.joints[b], auto.locked[b]), "{}", HUMANOID[b].name);
    }
    assert_eq!(s.selected, Some((Slot::Target, toe1)));
    assert_eq!(s.undo.len(), 1);
    assert_eq!(s.undo[0].label, "leftToes = Bip01 L Toe1");
    assert_eq!((&s.undo[0].before, &s.undo[0].after), (&auto, &m));
    assert!(s.redo.is_empty());
    assert_eq!(s.status.as_ref().map(|st| st.text.as_str()), Some("Map: leftToes = Bip01 L Toe1"));
    // The edit is saved next to the file, and a new session restores it.
    let saved = sidecar(&path);
    assert_eq!(saved.map.get("leftToes").map(String::as_str), Some("Bip01 L Toe1"));
    assert!(saved.locked.iter().any(|b| b == "leftToes"));
    let again = session_with_demo(&path);
    assert_eq!(map(&again), m);
    assert!(again.undo.is_empty());
    let status = again.status.as_ref().expect("status");
    assert!(
        status.text.contains("restored the joint map") && status.text.contains("1 hand-set bones"),
        "{}",
        status.text
    );
}

#[test]
fn assign_takes_the_joint_from_another_bone() {
    let (_d, path) = demo_file();
    let mut s = session_with_demo(&path);
    let right = map(&s).get(bone("rightToes")).expect("the demo's right toes map");
    assign(&mut s, "leftToes", Some(right));
    let m = map(&s);
    assert_eq!(m.get(bone("leftToes")), Some(right));
    assert_eq!(m.get(bone("rightToes")), None, "a joint stands for one bone");
    assert!(!m.locked[bone("rightToes")], "the bone it was taken from is not set by hand");
    assert_eq!(m.joints.iter().filter(|&&j| j == Some(right)).count(), 1);
}

#[test]
fn assign_ignores_a_joint_that_is_not_there() {
    let (_d, path) = demo_file();
    let mut s = session_with_demo(&path);
    let before = map(&s);
    let n = s.target.as_ref().expect("target").imported.skeleton.len();
    assign(&mut s, "leftToes", Some(n));
    assert_eq!(map(&s), before);
    assert!(s.undo.is_empty());
    // Assigning what is already there records nothing either.
    let hips = before.get(bone("hips")).expect("hips");
    assign(&mut s, "hips", Some(hips));
    assert_eq!(map(&s).get(bone("hips")), Some(hips));
    assert!(map(&s).locked[bone("hips")]);
    assert_eq!(s.undo.len(), 1, "locking the bone is an edit");
    assign(&mut s, "hips", Some(hips));
    assert_eq!(s.undo.len(), 1, "the same edit again changes nothing");
}

#[test]
fn clear_unmaps_a_bone_by_hand() {
    let (_d, path) = demo_file();
    let mut s = session_with_demo(&path);
    let toes = bone("leftToes");
    assert!(map(&s).get(toes).is_some(), "the demo's left toes map");
    assign(&mut s, "leftToes", None);
    let m = map(&s);
    assert_eq!(m.get(toes), None);
    assert!(m.locked[toes], "cleared by hand stays cleared");
    assert_eq!(s.selected, None);
    assert_eq!(s.undo.last().map(|e| e.label.as_str()), Some("cleared leftToes"));
    let saved = sidecar(&path);
    assert!(!saved.map.contains_key("leftToes"));
    assert!(saved.locked.iter().any(|b| b == "leftToes"));
    // Re-running the automatic map keeps it cleared.
    s.apply(Command::Rerun(Slot::Target));
    assert_eq!(map(&s).get(toes), None);
}

#[test]
fn rerun_restores_the_automatic_map_and_keeps_hand_set_bones() {
    let (_d, path) = demo_file();
    let mut s = session_with_demo(&path);
    let auto = map(&s);
    // Nothing to re-run on a fresh map: no edit is recorded.
    s.apply(Command::Rerun(Slot::Target));
    assert_eq!(map(&s), auto);
    assert!(s.undo.is_empty());
    // Take the right toes' joint for the left toes (the right toes lose it, not by hand), then
    // set the left toes by hand to another joint: the right toes' joint is free again.
    let right = auto.get(bone("rightToes")).expect("right toes");
    let toe1 = joint(&s, "Bip01 L Toe1");
    assign(&mut s, "leftToes", Some(right));
    assign(&mut s, "leftToes", Some(toe1));
    assert_eq!(map(&s).get(bone("rightToes")), None);
    s.apply(Command::Rerun(Slot::Target));
    let m = map(&s);
    assert_eq!(m.get(bone("rightToes")), Some(right), "the automatic guess is back");
    assert!(!m.locked[bone("rightToes")]);
    assert_eq!(m.get(bone("leftToes")), Some(toe1), "the hand-set bone is kept");
    assert!(m.locked[bone("leftToes")]);
    for b in (0..HUMANOID.len()).filter(|&b| b != bone("leftToes")) {
        assert_eq!(m.joints[b], auto.joints[b], "{}", HUMANOID[b].name);
    }
    assert_eq!(s.undo.last().map(|e| e.label.as_str()), Some("re-ran the automatic map, keeping hand-set bones"));
    assert_eq!(s.undo.len(), 3);
}

#[test]
fn rerun_does_not_give_a_hand_set_joint_to_another_bone() {
    let (_d, path) = demo_file();
    let mut s = session_with_demo(&path);
    // The left toes set by hand to the right toes' joint: the right toes stay empty on re-run.
    let right = map(&s).get(bone("rightToes")).expect("right toes");
    assign(&mut s, "leftToes", Some(right));
    s.apply(Command::Rerun(Slot::Target));
    let m = map(&s);
    assert_eq!(m.get(bone("leftToes")), Some(right));
    assert_eq!(m.get(bone("rightToes")), None);
}

#[test]
fn mirror_sets_each_right_bone_to_the_mirror_of_its_left_bone() {
    let (_d, path) = demo_file();
    let mut s = session_with_demo(&path);
    let toe1 = joint(&s, "Bip01 L Toe1");
    assign(&mut s, "leftToes", Some(toe1));
    assert_ne!(mapped_name(&s, "rightToes").as_deref(), Some("Bip01 R Toe1"), "the test needs a change");
    s.apply(Command::MirrorLeftToRight(Slot::Target));
    let m = map(&s);
    assert_eq!(mapped_name(&s, "rightToes").as_deref(), Some("Bip01 R Toe1"));
    // The demo rig is symmetric: every mapped left bone's mirror is the same joint on the right.
    let mut mirrored = 0;
    for (b, def) in HUMANOID.iter().enumerate() {
        let Some(rest) = def.name.strip_prefix("left") else { continue };
        let Some(left) = mapped_name(&s, def.name) else { continue };
        let rb = bone(&format!("right{rest}"));
        assert_eq!(mapped_name(&s, &format!("right{rest}")), Some(left.replace(" L ", " R ")), "{}", def.name);
        assert!(m.locked[rb], "right{rest} is set by hand");
        assert!(!m.locked[b] || def.name == "leftToes", "the left side is left alone");
        mirrored += 1;
    }
    assert!(mirrored >= 20, "{mirrored} bones mirrored");
    assert_eq!(s.undo.last().map(|e| e.label.as_str()), Some("mirrored the left side to the right"));
    // Mirroring again changes nothing and records nothing.
    let edits = s.undo.len();
    s.apply(Command::MirrorLeftToRight(Slot::Target));
    assert_eq!(map(&s), m);
    assert_eq!(s.undo.len(), edits);
}

#[test]
fn undo_and_redo_walk_the_edits() {
    let (_d, path) = demo_file();
    let mut s = session_with_demo(&path);
    let m0 = map(&s);
    // Undo and redo with nothing recorded do nothing.
    s.apply(Command::Undo);
    s.apply(Command::Redo);
    assert_eq!(map(&s), m0);
    assert!(s.undo.is_empty() && s.redo.is_empty());
    let toe1 = joint(&s, "Bip01 L Toe1");
    assign(&mut s, "leftToes", Some(toe1));
    let m1 = map(&s);
    assign(&mut s, "rightToes", None);
    let m2 = map(&s);
    s.apply(Command::MirrorLeftToRight(Slot::Target));
    let m3 = map(&s);
    assert!(m0 != m1 && m1 != m2 && m2 != m3);
    assert_eq!(s.undo.len(), 3);
    // Undo, several times: each goes back one edit, and the sidecar follows.
    s.apply(Command::Undo);
    assert_eq!(map(&s), m2);
    assert_eq!(s.status.as_ref().map(|st| st.text.as_str()), Some("Undid: mirrored the left side to the right"));
    s.apply(Command::Undo);
    assert_eq!(map(&s), m1);
    assert_eq!(s.status.as_ref().map(|st| st.text.as_str()), Some("Undid: cleared rightToes"));
    assert_eq!((s.undo.len(), s.redo.len()), (1, 2));
    let saved = sidecar(&path);
    assert_eq!(saved.map.get("leftToes").map(String::as_str), Some("Bip01 L Toe1"));
    assert!(saved.map.contains_key("rightToes"), "the cleared bone is back on disk");
    // Redo after undo: forward again, in order.
    s.apply(Command::Redo);
    assert_eq!(map(&s), m2);
    assert_eq!(s.status.as_ref().map(|st| st.text.as_str()), Some("Redid: cleared rightToes"));
    s.apply(Command::Redo);
    assert_eq!(map(&s), m3);
    assert!(s.redo.is_empty());
    s.apply(Command::Redo);
    assert_eq!(map(&s), m3, "nothing left to redo");
    // Undo everything: the automatic map again.
    for _ in 0..3 {
        s.apply(Command::Undo);
    }
    assert_eq!(map(&s), m0);
    assert!(s.undo.is_empty());
    assert_eq!(s.redo.len(), 3);
    // A new edit clears what could be redone.
    s.apply(Command::Redo);
    assert_eq!(map(&s), m1);
    assign(&mut s, "leftToes", None);
    assert!(s.redo.is_empty());
    s.apply(Command::Redo);
    assert_eq!(map(&s).get(bone("leftToes")), None, "redo after a new edit does nothing");
    assert_eq!(s.undo.len(), 2);
    s.apply(Command::Undo);
    assert_eq!(map(&s), m1);
}

#[test]
fn opening_a_slot_again_drops_its_undo_history() {
    let (_d, path) = demo_file();
    let mut s = Session::default();
    s.open_builtin();
    let src_auto = s.source.as_ref().expect("source").map.clone();
    s.apply(Command::Assign { slot: Slot::Source, bone: bone("leftToes"), joint: None });
    assert_eq!(s.undo.len(), 1);
    assert_eq!(s.undo[0].slot, Slot::Source);
    // Built-in content has no sidecar: the edit stays in memory.
    assert_ne!(s.source.as_ref().expect("source").map, src_auto);
    s.apply(Command::OpenInto(Slot::Target, path));
    assert_eq!(s.undo.len(), 1, "the source's edits are kept");
    s.apply(Command::OpenInto(Slot::Source, s.target.as_ref().expect("target").path.clone()));
    assert!(s.undo.is_empty(), "the source was replaced");
    s.apply(Command::Undo);
    assert!(s.redo.is_empty());
}

#[test]
fn advance_plays_loops_and_stops_at_the_end() {
    let mut s = Session::default();
    s.open_builtin();
    assert!(s.playing, "a source with clips plays when opened");
    let d = s.duration();
    assert!(d > 1.0, "{d}");
    s.apply(Command::Advance(0.05));
    assert!((s.time - 0.05).abs() < 1e-6, "{}", s.time);
    // Twice the speed, twice as far.
    s.apply(Command::SetSpeed(2.0));
    s.apply(Command::Advance(0.05));
    assert!((s.time - 0.15).abs() < 1e-6, "{}", s.time);
    // Past the end it starts over.
    s.apply(Command::SetSpeed(1.0));
    s.apply(Command::SetTime(d - 0.01));
    s.apply(Command::Advance(0.05));
    assert!(s.playing);
    assert!((s.time - ((d - 0.01 + 0.05) % d)).abs() < 1e-6 && s.time < 0.05, "{}", s.time);
    // Without looping it stops at the end.
    s.apply(Command::SetLoop(false));
    s.apply(Command::SetTime(d - 0.01));
    s.apply(Command::Advance(0.05));
    assert_eq!(s.time, d);
    assert!(!s.playing);
    // Paused, time stands still.
    s.apply(Command::SetTime(0.5));
    s.apply(Command::Advance(0.05));
    assert_eq!(s.time, 0.5);
}

#[test]
fn export_finished_says_how_it_went() {
    let mut s = Session::default();
    s.apply(Command::ExportFinished { ok: 3, total: 3, failed: false, cancelled: false });
    let st = s.status.clone().expect("status");
    assert_eq!((st.text.as_str(), st.is_error), ("Exported 3 of 3 clips", false));
    s.apply(Command::ExportFinished { ok: 1, total: 4, failed: true, cancelled: true });
    let st = s.status.clone().expect("status");
    assert_eq!((st.text.as_str(), st.is_error), ("Exported 1 of 4 clips (cancelled)", true));
}

#[test]
fn swap_exchanges_every_left_bone_with_its_right_twin() {
    let (_d, path) = demo_file();
    let mut s = session_with_demo(&path);
    let auto = map(&s);
    s.apply(Command::SwapSides(Slot::Target));
    let m = map(&s);
    let mut pairs = 0;
    for (b, def) in HUMANOID.iter().enumerate() {
        let Some(rest) = def.name.strip_prefix("left") else {
            if !def.name.starts_with("right") {
                assert_eq!(m.joints[b], auto.joints[b], "{} has no side and stays", def.name);
            }
            continue;
        };
        let rb = bone(&format!("right{rest}"));
        assert_eq!(m.joints[b], auto.joints[rb], "{} takes right{rest}'s joint", def.name);
        assert_eq!(m.joints[rb], auto.joints[b], "right{rest} takes {}'s joint", def.name);
        if auto.joints[b].is_some() {
            assert!(m.locked[b] && m.locked[rb], "{} and right{rest} are set by hand", def.name);
            pairs += 1;
        }
    }
    assert!(pairs >= 20, "{pairs} pairs swapped");
    assert_eq!(mapped_name(&s, "leftLowerArm").as_deref(), Some("Bip01 R Forearm"));
    assert_eq!(s.undo.last().map(|e| e.label.as_str()), Some("swapped left and right"));
    assert_eq!(sidecar(&path).map.get("leftLowerArm").map(String::as_str), Some("Bip01 R Forearm"));
    // The artist's sides survive a re-run of the automatic map.
    s.apply(Command::Rerun(Slot::Target));
    assert_eq!(map(&s), m);
    // Swapping again gives the joints back; one undo takes the whole swap back.
    s.apply(Command::SwapSides(Slot::Target));
    assert_eq!(map(&s).joints, auto.joints);
    s.apply(Command::Undo);
    assert_eq!(map(&s), m);
    s.apply(Command::Undo);
    assert_eq!(map(&s), auto);
    assert_eq!(mapped_name(&s, "leftLowerArm").as_deref(), Some("Bip01 L Forearm"));
}

#[test]
fn an_engine_preset_exports_and_imports_back_showing_where_it_disagrees() {
    let (d, path) = demo_file();
    let mut s = session_with_demo(&path);
    let auto = map(&s);
    // Export as Unity and Godot presets; both read back to the map in use.
    for name in ["demo.ht", "demo.tres"] {
        let p = d.path().join(name);
        s.apply(Command::ExportMap(Slot::Target, p.clone()));
        assert!(s.status.as_ref().is_some_and(|st| !st.is_error), "{:?}", s.status);
        assert!(p.is_file(), "{name} written");
    }
    // As a VRM 1.0 avatar: the character with the map as its humanoid table.
    let vrm = d.path().join("demo.vrm");
    s.apply(Command::ExportMap(Slot::Target, vrm.clone()));
    assert!(s.status.as_ref().is_some_and(|st| !st.is_error && st.text.contains("VRM 1.0")), "{:?}", s.status);
    let back = crate::load::load_path(&vrm, &crate::load::LoadOptions::default()).expect("the avatar reads");
    assert_eq!(back.humanoid.as_ref().map(|t| t.source.as_str()), Some("VRM 1.0"));
    // A preset made in an engine with the left toes on another joint: one edit, the preset's
    // bones hand-set, and the status names the bone it disagrees on.
    let toe1 = "Bip01 L Toe1";
    let ht = std::fs::read_to_string(d.path().join("demo.ht")).expect("read");
    let toes = mapped_name(&s, "leftToes").expect("the demo's left toes");
    let edited = ht.replace(&format!("LeftToes: \"{toes}\""), &format!("LeftToes: \"{toe1}\""));
    assert_ne!(edited, ht, "the preset names the left toes: {ht}");
    let p = d.path().join("engine.ht");
    std::fs::write(&p, edited).expect("write");
    s.apply(Command::ImportMap(Slot::Target, p));
    assert_eq!(mapped_name(&s, "leftToes").as_deref(), Some(toe1));
    let status = s.status.clone().expect("status");
    assert!(
        !status.is_error && status.text.contains("1 bone differ") && status.text.contains("leftToes"),
        "{status:?}"
    );
    assert!(map(&s).locked[bone("leftToes")] && map(&s).locked[bone("hips")], "the preset's bones are hand-set");
    assert_eq!(sidecar(&path).map.get("leftToes").map(String::as_str), Some(toe1), "saved at once");
    s.apply(Command::Undo);
    assert_eq!(map(&s), auto, "one edit, undone in one step");
    // The Godot preset reads back to the automatic map: it agrees.
    s.apply(Command::ImportMap(Slot::Target, d.path().join("demo.tres")));
    assert_eq!(map(&s).joints, auto.joints);
    assert!(s.status.as_ref().is_some_and(|st| st.text.contains("agrees")), "{:?}", s.status);
    // A broken preset is refused with the file and line; the map stays.
    let bad = d.path().join("bad.tres");
    std::fs::write(&bad, "[gd_resource type=\"BoneMap\" format=3]\n[resource]\nbone_map/Hips = &\"x\n").expect("write");
    let before = map(&s);
    s.apply(Command::ImportMap(Slot::Target, bad));
    let st = s.status.clone().expect("status");
    assert!(st.is_error && st.text.contains("bad.tres") && st.text.contains("line 3"), "{st:?}");
    assert_eq!(map(&s), before);
}

#[test]
fn a_face_shape_set_by_hand_is_one_undoable_edit_saved_with_the_map() {
    let Some(corpus) = std::env::var_os("RETARGET_CORPUS") else {
        eprintln!("a_face_shape_set_by_hand…: skipped (RETARGET_CORPUS not set)");
        return;
    };
    // RobotExpressive: morph targets Angry, Surprised, Sad on its head.
    let d = tempfile::tempdir().expect("tempdir");
    let path = d.path().join("robot.glb");
    // A relative corpus path is the repository root's (as CI sets it), not this crate's.
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(corpus);
    std::fs::copy(corpus.join("models/threejs-robotexpressive__RobotExpressive.glb"), &path).expect("copy the robot");
    let mut s = session_with_demo(&path);
    let face = |s: &Session| s.target.as_ref().expect("target").face.1.clone();
    let found = |s: &Session, shape: &str| face(s).get(shape).map(|e| e.found.clone());
    assert!(found(&s, "angry").is_some_and(|f| f.contains("Angry")), "{:?}", face(&s));
    assert_eq!(found(&s, "happy"), None);
    // The artist says the robot's Surprised is its happy face, and that it has no sad one.
    s.apply(Command::SetFace { slot: Slot::Target, shape: "happy", target: Some("Surprised".into()) });
    s.apply(Command::SetFace { slot: Slot::Target, shape: "sad", target: Some(String::new()) });
    let e = face(&s).get("happy").cloned().expect("happy set");
    assert!(e.found.contains("Surprised") && e.reason == "set by hand" && (e.confidence - 1.0).abs() < 1e-6, "{e:?}");
    assert_eq!(found(&s, "sad"), None);
    // Saved with the map, and read back as the studio reopens the file.
    let saved = sidecar(&path);
    assert_eq!(saved.face.get("happy").map(String::as_str), Some("Surprised"));
    assert_eq!(saved.face.get("sad").map(String::as_str), Some(""));
    let reopened = session_with_demo(&path);
    assert!(found(&reopened, "happy").is_some_and(|f| f.contains("Surprised")));
    // Each was one edit.
    s.apply(Command::Undo);
    assert!(found(&s, "sad").is_some_and(|f| f.contains("Sad")), "undo gives the automatic sad back");
    s.apply(Command::Undo);
    assert_eq!(found(&s, "happy"), None);
    s.apply(Command::Redo);
    assert!(found(&s, "happy").is_some_and(|f| f.contains("Surprised")));
}
