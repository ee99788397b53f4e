//! Retargeting throughput (issue 3): 20 clips x 10 s x 120 Hz from the canonical skeleton onto a
//! 65+-joint target (an A-posed, 10 % taller copy with other joint names), transfer alone and
//! with foot-plant enforcement. Reports bone-frames per second.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::{Quat, Vec3};
use retarget_core::{
    Clip, Skeleton, canonical,
    frame::{Axis, CoordinateFrame, Provenance},
    mapping::{JointMap, auto_map},
    motion::{Interpolation, JointTrack, Track},
    retarget::{self, RetargetOptions, Retargeter},
};

fn frame() -> CoordinateFrame {
    CoordinateFrame {
        up: Axis::PosY,
        up_source: Provenance::Spec,
        forward: Axis::PosZ,
        forward_source: Provenance::Spec,
        metres_per_unit: 1.0,
        unit: "m".into(),
        unit_source: Provenance::Spec,
        height: 1.75,
    }
}

/// A 10 s walk-like cycle at 120 Hz: legs and arms swing, the hips travel forward and bob.
fn walk(s: &Skeleton, phase: f32) -> Clip {
    let times: Vec<f32> = (0..1200).map(|i| i as f32 * (1.0 / 120.0)).collect();
    let rest = s.rest_local();
    let mut tracks = Vec::new();
    for (j, rest_j) in rest.iter().enumerate() {
        let name = s.name(j);
        let swing = |t: f32| (t * 6.0 + phase).sin();
        let q = |t: f32| -> Quat {
            match name {
                "leftUpperLeg" => Quat::from_rotation_x(0.5 * swing(t)),
                "rightUpperLeg" => Quat::from_rotation_x(-0.5 * swing(t)),
                "leftLowerLeg" | "rightLowerLeg" => Quat::from_rotation_x(0.6 * (1.0 + swing(t)) * 0.5),
                "leftUpperArm" => Quat::from_rotation_z(-1.2) * Quat::from_rotation_x(-0.3 * swing(t)),
                "rightUpperArm" => Quat::from_rotation_z(1.2) * Quat::from_rotation_x(0.3 * swing(t)),
                "spine" => Quat::from_rotation_y(0.1 * swing(t)),
                _ => Quat::IDENTITY,
            }
        };
        let rot: Vec<Quat> = times.iter().map(|&t| rest_j.rotation * q(t)).collect();
        let translation = (name == "hips").then(|| {
            let v: Vec<Vec3> =
                times.iter().map(|&t| rest_j.translation + Vec3::new(0.0, 0.02 * (t * 12.0).sin(), 1.2 * t)).collect();
            Track::new(times.clone(), v, Interpolation::Linear).expect("valid")
        });
        tracks.push(JointTrack {
            joint: j,
            translation,
            rotation: Some(Track::new(times.clone(), rot, Interpolation::Linear).expect("valid")),
            scale: None,
        });
    }
    Clip::new("walk", 120.0, tracks, s.len()).expect("valid")
}

fn bench(c: &mut Criterion) {
    let src = canonical::skeleton();
    let mut raw = canonical::raw();
    for j in &mut raw.joints {
        j.rest.translation *= 1.1;
        match j.name.as_str() {
            "leftUpperArm" => j.rest.rotation = Quat::from_rotation_z(-0.7),
            "rightUpperArm" => j.rest.rotation = Quat::from_rotation_z(0.7),
            _ => {}
        }
        j.name = format!("Bip01 {}", j.name);
    }
    let tgt = Skeleton::from_raw(&raw).expect("valid").0;
    let sm = JointMap::from_report(&auto_map(&src));
    let tm = JointMap::from_report(&auto_map(&tgt));
    let clips: Vec<Clip> = (0..20).map(|i| walk(&src, i as f32 * 0.3)).collect();
    let bone_frames = (20 * 1200 * tgt.len()) as u64;
    let mut g = c.benchmark_group(format!("retarget_20x10s_120Hz_{}_joints", tgt.len()));
    g.sample_size(10);
    g.throughput(Throughput::Elements(bone_frames));
    // Transfer alone: the per-frame path (sample, transfer) into reused buffers, no allocation.
    let rt = Retargeter::new(
        (&src, &frame(), &sm),
        (&tgt, &frame(), &tm),
        RetargetOptions { foot_plant: false, ..Default::default() },
    )
    .expect("maps");
    let mut scratch = rt.scratch();
    let mut src_local = src.rest_local().to_vec();
    let mut out = tgt.rest_local().to_vec();
    g.bench_function("transfer_only", |b| {
        b.iter(|| {
            for clip in &clips {
                for f in 0..clip.frame_count() {
                    clip.sample(&src, clip.frame_time(f), &mut src_local);
                    rt.retarget_pose(&src, &src_local, &mut scratch, &mut out);
                }
            }
            out[0].translation
        });
    });
    // Whole clips baked with foot-plant enforcement (contacts, warping, IK), poses returned.
    let rt = Retargeter::new((&src, &frame(), &sm), (&tgt, &frame(), &tm), RetargetOptions::default()).expect("maps");
    g.bench_function("bake_with_foot_plant", |b| {
        b.iter(|| {
            for clip in &clips {
                let poses = retarget::bake_poses(&rt, &src, clip, &tgt, &sm, &tm);
                assert_eq!(poses.len(), 1200);
            }
        });
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
