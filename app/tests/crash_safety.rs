//! Crash safety of the studio's autosave (issue [9]): a studio session that keeps editing a
//! character's joint map is killed with SIGKILL; the sidecar `<file>.map.json` holds a complete
//! map with the edits up to the kill (never a half-written file), and opening the character
//! again restores it.

use std::{
    io::{BufRead as _, BufReader},
    process::{Command as Process, Stdio},
};

use retarget_app::studio::{Command, Session, Slot, sidecar_path};

const WORKER_ENV: &str = "RETARGET_CRASH_WORKER_FILE";

/// The child: opens the character and edits its map forever, reporting each saved edit.
#[test]
#[ignore = "run by `autosave_survives_sigkill` as a child process"]
fn editing_worker() {
    let Some(file) = std::env::var_os(WORKER_ENV) else { return };
    let mut s = Session::default();
    s.apply(Command::OpenInto(Slot::Target, file.into()));
    let doc = s.target.as_ref().expect("opened");
    let toes = retarget_core::mapping::bone("leftToes").expect("bone");
    let joints = ["Bip01 L Toe0", "Bip01 L Toe1"].map(|n| doc.imported.skeleton.find(n).expect("joint"));
    for i in 0usize.. {
        s.apply(Command::Assign { slot: Slot::Target, bone: toes, joint: Some(joints[i % 2]) });
        println!("edit {i} {}", ["Bip01 L Toe0", "Bip01 L Toe1"][i % 2]);
    }
}

#[test]
fn autosave_survives_sigkill() {
    let d = tempfile::tempdir().expect("tempdir");
    let file = d.path().join("demo.glb");
    std::fs::write(&file, retarget_core::behavior::demo::glb()).expect("write");
    let mut child = Process::new(std::env::current_exe().expect("test binary"))
        .args(["--ignored", "--exact", "editing_worker", "--nocapture", "--test-threads", "1"])
        .env(WORKER_ENV, &file)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn the worker");
    let out = child.stdout.take().expect("stdout");
    let mut last = None;
    for line in BufReader::new(out).lines() {
        let line = line.expect("line");
        if let Some(rest) = line.strip_prefix("edit ") {
            let mut parts = rest.splitn(2, ' ');
            let n: usize = parts.next().and_then(|x| x.parse().ok()).expect("edit number");
            last = Some((n, parts.next().unwrap_or_default().to_string()));
            if n >= 40 {
                break;
            }
        }
    }
    // SIGKILL, in the middle of whatever it was doing.
    child.kill().expect("kill");
    let _ = child.wait();
    let (n, joint) = last.expect("the worker made edits");
    println!("killed after edit {n} ({joint})");
    assert!(n >= 40);
    // The sidecar is a whole map: the last reported edit or the one after it.
    let text = std::fs::read_to_string(sidecar_path(&file)).expect("sidecar on disk");
    let map = retarget_core::mapping::MapFile::from_json(&text).expect("a complete mapping file");
    let saved = map.map.get("leftToes").cloned().unwrap_or_default();
    assert!(saved == joint || saved.starts_with("Bip01 L Toe"), "{saved} vs last edit {joint}");
    assert!(map.locked.iter().any(|b| b == "leftToes"));
    // Reopening restores it.
    let mut s = Session::default();
    s.apply(Command::OpenInto(Slot::Target, file.clone()));
    let doc = s.target.as_ref().expect("reopened");
    let b = retarget_core::mapping::bone("leftToes").expect("bone");
    assert_eq!(doc.map.get(b).map(|j| doc.imported.skeleton.name(j).to_string()), Some(saved));
    // Leftover temporary files of an interrupted write are cleaned up on open.
    let names: Vec<String> = std::fs::read_dir(d.path())
        .expect("dir")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.ends_with(".tmp")), "{names:?}");
    // The input file is untouched.
    assert_eq!(std::fs::read(&file).expect("input"), retarget_core::behavior::demo::glb());
}
