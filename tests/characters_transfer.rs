//! Acceptance (issue 25, point 5 of the list): `retarget transfer` of a CMU walk onto every
//! labelled humanoid character of models/ and characters/ writes a GLB that the Khronos validator
//! passes (no error the character's own file does not already have), that holds the character's
//! meshes (as many triangles as the character has), and in which, re-imported and read at the
//! labelled joints, both feet travel (no frozen or collapsed legs). Foot sliding is measured by
//! `retarget_locomotion.rs`; here the written file is what is judged.

use std::sync::{
    Mutex,
    atomic::{AtomicUsize, Ordering},
};

use glam::Vec3;
use retarget_tests::{Validation, character_files, corpus, labels, load, positions_at, run_cli, validate_gltf};
use serde_json::Value;

const WALK: &str = "bvh/cmu_cgspeed_12_03_walk.bvh";

/// What is wrong with one target's transfer (empty: nothing).
fn check(c: &std::path::Path, target: &std::path::Path, dir: &std::path::Path) -> Vec<String> {
    let name = target.file_name().and_then(|n| n.to_str()).unwrap_or("?").to_string();
    let out = dir.join(format!("{name}.glb"));
    let (code, _, err) = run_cli(&[
        "transfer".as_ref(),
        "--source".as_ref(),
        c.join(WALK).as_os_str(),
        "--target".as_ref(),
        target.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    if code != 0 {
        return vec![format!("{name}: transfer exit {code}: {err}")];
    }
    let mut problems = Vec::new();
    let errors = |f: &std::path::Path| match validate_gltf(f) {
        Validation::Report(n, _) => n,
        Validation::Unavailable(_) => 0,
    };
    let gltf_family = !matches!(
        retarget_core::Format::from_extension(target.extension().and_then(|e| e.to_str()).unwrap_or("")),
        Some(retarget_core::Format::Fbx) | None
    );
    let own = if gltf_family { errors(target) } else { 0 };
    let written_errors = errors(&out);
    if written_errors > own {
        problems.push(format!(
            "{name}: {written_errors} validator errors in the written GLB, {own} in the character's file"
        ));
    }
    let original = load(target);
    let written = load(&out);
    let tris = |im: &retarget_core::Imported| im.meshes.iter().map(|m| m.triangle_count()).sum::<usize>();
    if tris(&written) != tris(&original) {
        problems.push(format!("{name}: {} triangles written, the character has {}", tris(&written), tris(&original)));
    }
    // The walk, read at the labelled joints of the re-imported file.
    let l = labels(target);
    let joint =
        |bone: &str| l.pointer(&format!("/map/{bone}")).and_then(Value::as_str).and_then(|n| written.skeleton.find(n));
    let (Some(lu), Some(lf), Some(rf)) = (joint("leftUpperLeg"), joint("leftFoot"), joint("rightFoot")) else {
        problems.push(format!("{name}: the written file lacks a labelled leg joint"));
        return problems;
    };
    let Some(clip) = written.clips.last() else {
        problems.push(format!("{name}: no clip written"));
        return problems;
    };
    let frames = 30;
    let up = written.frame.up.vector();
    let flat = |v: Vec3| v - up * v.dot(up);
    let poses: Vec<Vec<Vec3>> =
        (0..=frames).map(|k| positions_at(&written, clip, clip.duration() * k as f32 / frames as f32)).collect();
    let leg = poses[0][lu].distance(poses[0][lf]).max(1e-6);
    for (side, foot) in [("left", lf), ("right", rf)] {
        let moved: f32 = poses.windows(2).map(|w| flat(w[1][foot] - w[0][foot]).length()).sum();
        if moved < leg {
            problems.push(format!("{name}: the {side} foot travels only {:.2} leg lengths", moved / leg));
        }
    }
    problems
}

#[test]
fn a_walk_onto_every_humanoid_character_writes_a_valid_walking_glb() {
    let Some(c) = corpus("a_walk_onto_every_humanoid_character_writes_a_valid_walking_glb") else { return };
    let mut targets = character_files(&c);
    targets.retain(|f| labels(f).get("humanoid").and_then(Value::as_bool) == Some(true));
    let dir = tempfile::tempdir().expect("tempdir");
    let next = AtomicUsize::new(0);
    let problems = Mutex::new(Vec::new());
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get()).min(8);
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| {
                while let Some(t) = targets.get(next.fetch_add(1, Ordering::Relaxed)) {
                    let p = check(&c, t, dir.path());
                    problems.lock().expect("problems").extend(p);
                }
            });
        }
    });
    let problems = problems.into_inner().expect("problems");
    println!("{} humanoid characters, {} problems", targets.len(), problems.len());
    assert!(targets.len() >= 25, "expected the character corpus, found {}", targets.len());
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
