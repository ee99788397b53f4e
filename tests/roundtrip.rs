//! Acceptance (issue 1): BVH read-write-read keeps world positions; a GLB written for a corpus
//! character with a test animation passes the Khronos validator and re-imports.

use std::path::Path;

use glam::{Quat, Vec3};
use retarget_core::{
    Clip,
    io::{self, bvh},
    motion::{Interpolation, JointTrack, Track},
};
use retarget_tests::{Validation, corpus, files_with, load, positions_at, validate_gltf};

#[test]
fn bvh_round_trip_keeps_world_positions() {
    let Some(c) = corpus("bvh_round_trip_keeps_world_positions") else { return };
    let mut files = files_with(&c.join("bvh"), &["bvh"]);
    files.extend(files_with(&c.join("paired"), &["bvh"]));
    for f in files {
        let a = load(&f);
        let text = bvh::write(&a.skeleton, a.clips.first(), None);
        let b = io::import(text.as_bytes(), Some(io::Format::Bvh), "rt", &|_| None).expect("written BVH re-imports");
        assert_eq!(a.skeleton.names(), b.skeleton.names(), "{}", f.display());
        let size = a.frame.height.max(1e-6);
        let (ca, cb) = (&a.clips[0], &b.clips[0]);
        assert_eq!(ca.frame_count(), cb.frame_count(), "{}", f.display());
        let mut worst = 0.0f32;
        for fr in 0..ca.frame_count() {
            let pa = positions_at(&a, ca, ca.frame_time(fr));
            let pb = positions_at(&b, cb, cb.frame_time(fr));
            for (x, y) in pa.iter().zip(&pb) {
                worst = worst.max(x.distance(*y) / size);
            }
        }
        println!("{}: worst relative position error {worst:.2e}", f.display());
        assert!(worst < 1e-4, "{}: round trip moved a joint by {worst:.2e} of the size", f.display());
    }
}

/// A two-second test clip that raises the character's arms: every joint whose name says arm or
/// shoulder rotates about the forward axis by up to 60°, plus a root bob.
fn test_clip(im: &io::Imported) -> Clip {
    let s = &im.skeleton;
    let fwd = im.frame.forward.vector();
    let times: Vec<f32> = (0..=48).map(|i| i as f32 / 24.0).collect();
    let mut tracks = Vec::new();
    for j in 0..s.len() {
        let lower = s.name(j).to_ascii_lowercase();
        let rest = s.rest_local()[j];
        if j == 0 {
            let v: Vec<Vec3> = times.iter().map(|t| rest.translation + Vec3::Y * 0.05 * (t * 3.0).sin()).collect();
            let track = Track::new(times.clone(), v, Interpolation::Linear).expect("valid");
            tracks.push(JointTrack { joint: 0, translation: Some(track), rotation: None, scale: None });
        } else if lower.contains("arm") || lower.contains("shoulder") {
            let v: Vec<Quat> = times
                .iter()
                .map(|t| rest.rotation * Quat::from_axis_angle(fwd, (t * 1.5).sin() * 60f32.to_radians()))
                .collect();
            let track = Track::new(times.clone(), v, Interpolation::Linear).expect("valid");
            tracks.push(JointTrack { joint: j, translation: None, rotation: Some(track), scale: None });
        }
    }
    Clip::new("retarget_test_raise_arms", 24.0, tracks, s.len()).expect("valid clip")
}

fn check_glb(original: &io::Imported, glb: &[u8], name: &str, clip: &Clip) {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join(format!("{name}.glb"));
    std::fs::write(&path, glb).expect("write");
    match validate_gltf(&path) {
        Validation::Report(errors, report) => {
            assert_eq!(errors, 0, "{name}: validator errors: {report}");
            println!(
                "{name}: gltf-validator: 0 errors, {} warnings",
                report.pointer("/issues/numWarnings").unwrap_or(&serde_json::Value::Null)
            );
        }
        Validation::Unavailable(why) => println!("{name}: validation skipped: {why}"),
    }
    let back = load(Path::new(&path));
    assert_eq!(back.skeleton.names(), original.skeleton.names(), "{name}: joints");
    let new = back.clips.iter().find(|c| c.name() == clip.name()).expect("the new animation is in the file");
    assert_eq!(back.meshes.len(), original.meshes.len(), "{name}: meshes");
    let size = original.frame.height.max(1e-6);
    for k in 0..5 {
        let t = clip.duration() * k as f32 / 4.0;
        let a = positions_at(original, clip, t);
        let b = positions_at(&back, new, t);
        for (j, (x, y)) in a.iter().zip(&b).enumerate() {
            assert!(x.distance(*y) / size < 1e-3, "{name}: joint {} at t={t}: {x} vs {y}", original.skeleton.name(j));
        }
    }
}

#[test]
fn glb_export_validates_and_reimports() {
    let Some(c) = corpus("glb_export_validates_and_reimports") else { return };
    for file in [
        "models/mixamo-xbot__Xbot.glb",
        "models/threejs-soldier__Soldier.glb",
        "models/godot-xr-hand__LeftHandHumanoid.gltf",
        "models/vrm1-minimal__VRMC_vrm_expressions_isBinary_Overridden.vrm",
    ] {
        let im = load(&c.join(file));
        let clip = test_clip(&im);
        let glb = io::gltf::export_glb(&im, &[&clip]).expect("export");
        let name = Path::new(file).file_stem().and_then(|s| s.to_str()).unwrap_or("out");
        check_glb(&im, &glb, name, &clip);
    }
}

#[test]
fn bvh_skeleton_exports_as_glb() {
    let Some(c) = corpus("bvh_skeleton_exports_as_glb") else { return };
    let im = load(&c.join("bvh/cmu_daz_friendly_02_02_walk.bvh"));
    let clip = im.clips[0].clone();
    let glb = io::gltf::export_glb(&im, &[&clip]).expect("export");
    check_glb(&im, &glb, "cmu_daz_walk", &clip);
}
