#![allow(clippy::unwrap_used)] // Test helpers may unwrap: a failure is a test failure.

//! Retargeting on controlled skeletons: identity, an A-posed copy, a scaled copy.

use glam::{Quat, Vec3};
use retarget_core::{
    Clip, Skeleton, canonical,
    frame::{Axis, CoordinateFrame, Provenance},
    mapping::{JointMap, auto_map},
    math::Transform,
    motion::{Interpolation, JointTrack, Track},
    retarget::{self, RetargetOptions, Retargeter, world_fk},
};

fn frame(height: f32) -> CoordinateFrame {
    CoordinateFrame {
        up: Axis::PosY,
        up_source: Provenance::Spec,
        forward: Axis::PosZ,
        forward_source: Provenance::Spec,
        metres_per_unit: 1.0,
        unit: "m".into(),
        unit_source: Provenance::Spec,
        height,
    }
}

/// A wave: left arm raised and lowered, elbow bending, hips drifting forward.
fn wave(s: &Skeleton) -> Clip {
    let times: Vec<f32> = (0..=30).map(|i| i as f32 / 30.0).collect();
    let j = |n: &str| s.find(n).unwrap();
    let rest = s.rest_local();
    let rot = |joint: usize, f: &dyn Fn(f32) -> Quat| {
        let v: Vec<Quat> = times.iter().map(|&t| rest[joint].rotation * f(t)).collect();
        JointTrack {
            joint,
            translation: None,
            rotation: Some(Track::new(times.clone(), v, Interpolation::Linear).unwrap()),
            scale: None,
        }
    };
    let hips = j("hips");
    let hips_tr: Vec<Vec3> = times.iter().map(|&t| rest[hips].translation + Vec3::new(0.0, 0.0, t * 0.5)).collect();
    let tracks = vec![
        JointTrack {
            joint: hips,
            translation: Some(Track::new(times.clone(), hips_tr, Interpolation::Linear).unwrap()),
            rotation: None,
            scale: None,
        },
        rot(j("leftUpperArm"), &|t| Quat::from_rotation_z(t * 1.2) * Quat::from_rotation_y(t * 0.5)),
        rot(j("leftLowerArm"), &|t| Quat::from_rotation_y(-t * 1.5)),
        rot(j("rightUpperArm"), &|t| Quat::from_rotation_x(t * 0.8)),
        rot(j("spine"), &|t| Quat::from_rotation_y(t * 0.3)),
    ];
    Clip::new("wave", 30.0, tracks, s.len()).unwrap()
}

fn positions(s: &Skeleton, pose: &[Transform]) -> Vec<Vec3> {
    let n = s.len();
    let (mut r, mut p, mut sc) = (vec![Quat::IDENTITY; n], vec![Vec3::ZERO; n], vec![1.0; n]);
    world_fk(s, pose, Quat::IDENTITY, 1.0, &mut r, &mut p, &mut sc);
    p
}

fn setup(target: &Skeleton) -> (Skeleton, JointMap, JointMap, Retargeter) {
    let src = canonical::skeleton();
    let sm = JointMap::from_report(&auto_map(&src));
    let tm = JointMap::from_report(&auto_map(target));
    let opts = RetargetOptions { foot_plant: false, ..Default::default() };
    let rt = Retargeter::new((&src, &frame(1.75), &sm), (target, &frame(1.75), &tm), opts).unwrap();
    (src, sm, tm, rt)
}

#[test]
fn identity_transfer_reproduces_the_motion() {
    let tgt = canonical::skeleton();
    let (src, sm, tm, rt) = setup(&tgt);
    let clip = wave(&src);
    let poses = retarget::bake_poses(&rt, &src, &clip, &tgt, &sm, &tm);
    let mut local = src.rest_local().to_vec();
    for (f, pose) in poses.iter().enumerate() {
        clip.sample(&src, clip.frame_time(f), &mut local);
        let a = positions(&src, &local);
        let b = positions(&tgt, pose);
        for (j, (x, y)) in a.iter().zip(&b).enumerate() {
            assert!(x.distance(*y) < 1e-4, "frame {f} joint {}: {x} vs {y}", src.name(j));
        }
    }
}

#[test]
fn transferred_rotations_stay_unit_without_per_joint_normalisation() {
    // The per-frame path multiplies unit quaternions without normalising; rounding must not
    // build up along the chains (the fingers are the deepest: 9 joints from the root).
    let tgt = canonical::skeleton();
    let (src, sm, tm, rt) = setup(&tgt);
    let clip = wave(&src);
    for pose in retarget::bake_poses(&rt, &src, &clip, &tgt, &sm, &tm) {
        for (j, t) in pose.iter().enumerate() {
            assert!((t.rotation.length() - 1.0).abs() < 1e-5, "{}: |q| = {}", tgt.name(j), t.rotation.length());
        }
    }
}

#[test]
fn rest_alignment_between_t_pose_and_a_pose() {
    // The target is the canonical skeleton with its arms 40° down in the rest pose.
    let mut raw = canonical::raw();
    for j in &mut raw.joints {
        match j.name.as_str() {
            "leftUpperArm" => j.rest.rotation = Quat::from_rotation_z(-40f32.to_radians()),
            "rightUpperArm" => j.rest.rotation = Quat::from_rotation_z(40f32.to_radians()),
            _ => {}
        }
    }
    let tgt = Skeleton::from_raw(&raw).unwrap().0;
    let (src, sm, tm, rt) = setup(&tgt);
    // The source at rest (T-pose) must put the A-posed target in a T-pose.
    let mut scratch = rt.scratch();
    let mut out = tgt.rest_local().to_vec();
    rt.retarget_pose(&src, src.rest_local(), &mut scratch, &mut out);
    let p = positions(&tgt, &out);
    let (ua, hand) = (tgt.find("leftUpperArm").unwrap(), tgt.find("leftHand").unwrap());
    assert!((p[hand].y - p[ua].y).abs() < 1e-4, "arm horizontal after alignment");
    // And the wave's arm directions match the source's.
    let clip = wave(&src);
    let poses = retarget::bake_poses(&rt, &src, &clip, &tgt, &sm, &tm);
    let mut local = src.rest_local().to_vec();
    for (f, pose) in poses.iter().enumerate() {
        clip.sample(&src, clip.frame_time(f), &mut local);
        let a = positions(&src, &local);
        let b = positions(&tgt, pose);
        for (x, y) in
            [("leftUpperArm", "leftLowerArm"), ("leftLowerArm", "leftHand"), ("rightUpperArm", "rightLowerArm")]
        {
            let (sx, sy) = (src.find(x).unwrap(), src.find(y).unwrap());
            let (tx, ty) = (tgt.find(x).unwrap(), tgt.find(y).unwrap());
            let da = (a[sy] - a[sx]).normalize();
            let db = (b[ty] - b[tx]).normalize();
            assert!(da.dot(db) > 0.9999, "frame {f} {x}: {da} vs {db}");
        }
    }
}

/// World direction from joint `a` to joint `b` in a target pose.
fn dir(s: &Skeleton, pose: &[Transform], a: &str, b: &str) -> Vec3 {
    let p = positions(s, pose);
    (p[s.find(b).unwrap()] - p[s.find(a).unwrap()]).normalize()
}

#[test]
fn posture_bones_keep_the_targets_build_and_limbs_align() {
    // The target leans its neck 25° forward and its feet point 20° further down than the
    // source's (build), and its arms hang 40° (pose).
    let mut raw = canonical::raw();
    for j in &mut raw.joints {
        match j.name.as_str() {
            "neck" => j.rest.rotation = Quat::from_rotation_x(25f32.to_radians()),
            "leftFoot" | "rightFoot" => j.rest.rotation = Quat::from_rotation_x(20f32.to_radians()),
            "leftUpperArm" => j.rest.rotation = Quat::from_rotation_z(-40f32.to_radians()),
            _ => {}
        }
    }
    let tgt = Skeleton::from_raw(&raw).unwrap().0;
    let (src, _, _, rt) = setup(&tgt);
    let mut scratch = rt.scratch();
    let mut out = tgt.rest_local().to_vec();
    rt.retarget_pose(&src, src.rest_local(), &mut scratch, &mut out);
    // The source standing at rest leaves the target's neck and feet as built ...
    let rest = tgt.rest_local();
    for (a, b) in [("neck", "head"), ("leftFoot", "leftToes"), ("rightFoot", "rightToes")] {
        let built = dir(&tgt, rest, a, b);
        let got = dir(&tgt, &out, a, b);
        assert!(built.dot(got) > 0.9999, "{a}: {got} vs built {built}");
        let source = dir(&src, src.rest_local(), a, b);
        assert!(source.dot(got) < 25f32.to_radians().cos() + 0.05, "{a} was aligned to the source");
    }
    // ... and puts the hanging arm in the source's T-pose.
    let (sd, td) =
        (dir(&src, src.rest_local(), "leftUpperArm", "leftLowerArm"), dir(&tgt, &out, "leftUpperArm", "leftLowerArm"));
    assert!(sd.dot(td) > 0.9999, "arm {td} vs source {sd}");

    // A neck lying along the forward axis (90° off: a rest that does not stand) is aligned.
    let mut raw = canonical::raw();
    for j in &mut raw.joints {
        if j.name == "neck" {
            j.rest.rotation = Quat::from_rotation_x(90f32.to_radians());
        }
    }
    let tgt = Skeleton::from_raw(&raw).unwrap().0;
    let (src, _, _, rt) = setup(&tgt);
    let mut out = tgt.rest_local().to_vec();
    rt.retarget_pose(&src, src.rest_local(), &mut rt.scratch(), &mut out);
    let (sd, td) = (dir(&src, src.rest_local(), "neck", "head"), dir(&tgt, &out, "neck", "head"));
    assert!(sd.dot(td) > 0.9999, "neck {td} vs source {sd}");
}

#[test]
fn limb_lengths_never_change_and_root_scales() {
    // A target 20 % larger.
    let mut raw = canonical::raw();
    for j in &mut raw.joints {
        j.rest.translation *= 1.2;
    }
    let tgt = Skeleton::from_raw(&raw).unwrap().0;
    let (src, sm, tm, rt) = setup(&tgt);
    assert!((rt.root_scale() - 1.2).abs() < 1e-3, "hip-height ratio {}", rt.root_scale());
    let clip = wave(&src);
    let poses = retarget::bake_poses(&rt, &src, &clip, &tgt, &sm, &tm);
    let rest = positions(&tgt, tgt.rest_local());
    let last = poses.last().unwrap();
    let p = positions(&tgt, last);
    for j in 1..tgt.len() {
        let par = tgt.parent(j).unwrap();
        let l0 = rest[j].distance(rest[par]);
        if j == tgt.find("hips").unwrap() {
            continue;
        }
        assert!((p[j].distance(p[par]) - l0).abs() < 1e-4 * l0.max(1e-3), "{}", tgt.name(j));
    }
    // Hips travelled 0.5 m in the source: 0.6 m in the target.
    let h = tgt.find("hips").unwrap();
    assert!((p[h].z - rest[h].z - 0.6).abs() < 1e-3, "{}", p[h].z - rest[h].z);
}

#[test]
fn short_legs_take_shorter_strides() {
    // A target whose shins and feet sit half as far down (thigh + shin half as long): its hips
    // stand lower, but by less than its legs shrank (hip-height ratio above the leg ratio 0.5).
    let mut raw = canonical::raw();
    for j in &mut raw.joints {
        if matches!(j.name.as_str(), "leftLowerLeg" | "leftFoot" | "rightLowerLeg" | "rightFoot") {
            j.rest.translation *= 0.5;
        }
    }
    let tgt = Skeleton::from_raw(&raw).unwrap().0;
    let (src, sm, tm, rt) = setup(&tgt);
    let (ls, lt) = rt.leg_lengths();
    assert!((lt / ls - 0.5).abs() < 1e-3, "leg ratio {}", lt / ls);
    // Its hips stand lower (hip-height ratio below 1) but its stride follows its legs.
    assert!(rt.stride_scale() < rt.root_scale(), "stride {} root {}", rt.stride_scale(), rt.root_scale());
    assert!((rt.stride_scale() - 0.5).abs() < 1e-3, "stride {}", rt.stride_scale());
    let clip = wave(&src);
    let poses = retarget::bake_poses(&rt, &src, &clip, &tgt, &sm, &tm);
    let (rest, p) = (positions(&tgt, tgt.rest_local()), positions(&tgt, poses.last().unwrap()));
    // Hips travelled 0.5 m in the source: 0.25 m in the target.
    let h = tgt.find("hips").unwrap();
    assert!((p[h].z - rest[h].z - 0.25).abs() < 1e-3, "{}", p[h].z - rest[h].z);
}

#[test]
fn a_finger_the_source_lacks_follows_its_neighbour() {
    // A four-fingered source (its little fingers unmapped) curls the left ring finger; the
    // five-fingered target's little finger curls with its ring finger instead of staying straight.
    let s = canonical::skeleton();
    let mut sm = JointMap::from_report(&auto_map(&s));
    for b in ["leftLittleProximal", "leftLittleIntermediate", "leftLittleDistal"] {
        sm.joints[retarget_core::mapping::bone(b).unwrap()] = None;
    }
    let tm = JointMap::from_report(&auto_map(&s));
    let opts = RetargetOptions { foot_plant: false, ..Default::default() };
    let rt = Retargeter::new((&s, &frame(1.75), &sm), (&s, &frame(1.75), &tm), opts).unwrap();
    let times: Vec<f32> = (0..=10).map(|i| i as f32 / 10.0).collect();
    let rest = s.rest_local();
    let curl = |n: &str| {
        let joint = s.find(n).unwrap();
        let v: Vec<Quat> = times.iter().map(|&t| rest[joint].rotation * Quat::from_rotation_z(-t * 1.2)).collect();
        JointTrack {
            joint,
            translation: None,
            rotation: Some(Track::new(times.clone(), v, Interpolation::Linear).unwrap()),
            scale: None,
        }
    };
    let clip = Clip::new("curl", 10.0, vec![curl("leftRingProximal"), curl("leftRingIntermediate")], s.len()).unwrap();
    let poses = retarget::bake_poses(&rt, &s, &clip, &s, &sm, &tm);
    let last = poses.last().unwrap();
    let bend = |a: &str, b: &str| dir(&s, last, a, b).angle_between(dir(&s, rest, a, b)).to_degrees();
    let ring = bend("leftRingProximal", "leftRingIntermediate");
    let little = bend("leftLittleProximal", "leftLittleIntermediate");
    assert!(ring > 60.0, "the ring finger curls: {ring}°");
    assert!((little - ring).abs() < 3.0, "the little finger follows: {little}° vs {ring}°");
    // The other hand's little finger (mapped on both sides, not moved) stays put.
    assert!(bend("rightLittleProximal", "rightLittleIntermediate") < 0.1);
}

#[test]
fn frame_reorientation_round_trip() {
    // The target: the canonical skeleton with every joint's local frame turned by a rotation of
    // its own (as in files whose bones point along X), its rest geometry unchanged.
    let orig = canonical::raw();
    let turn = |j: usize| {
        let k = j as f32;
        Quat::from_euler(glam::EulerRot::XYZ, 0.3 + k * 0.7, -0.5 + k * 0.3, 1.1 - k * 0.2)
    };
    let mut raw = orig.clone();
    for (j, joint) in raw.joints.iter_mut().enumerate() {
        let o = &orig.joints[j];
        let rp = o.parent.map_or(Quat::IDENTITY, turn);
        joint.rest.translation = rp.inverse() * o.rest.translation;
        joint.rest.rotation = (rp.inverse() * o.rest.rotation * turn(j)).normalize();
        joint.end_site = o.end_site.map(|e| turn(j).inverse() * e);
    }
    let tgt = Skeleton::from_raw(&raw).unwrap().0;
    let (src, sm, tm, rt) = setup(&tgt);
    let clip = wave(&src);
    // There: the same motion on the other frames.
    let there = retarget::bake_poses(&rt, &src, &clip, &tgt, &sm, &tm);
    let mut local = src.rest_local().to_vec();
    for (f, pose) in there.iter().enumerate() {
        clip.sample(&src, clip.frame_time(f), &mut local);
        for (j, (a, b)) in positions(&src, &local).iter().zip(positions(&tgt, pose)).enumerate() {
            assert!(a.distance(b) < 1e-4, "there, frame {f} {}: {a} vs {b}", src.name(j));
        }
    }
    // And back: the original motion.
    let baked = retarget::poses_to_clip("there", clip.frame_period(), &tgt, &there).unwrap();
    let opts = RetargetOptions { foot_plant: false, ..Default::default() };
    let back_rt = Retargeter::new((&tgt, &frame(1.75), &tm), (&src, &frame(1.75), &sm), opts).unwrap();
    let back = retarget::bake_poses(&back_rt, &tgt, &baked, &src, &tm, &sm);
    for (f, pose) in back.iter().enumerate() {
        clip.sample(&src, clip.frame_time(f), &mut local);
        for (j, (a, b)) in positions(&src, &local).iter().zip(positions(&src, pose)).enumerate() {
            assert!(a.distance(b) < 1e-4, "back, frame {f} {}: {a} vs {b}", src.name(j));
        }
        // Rotations of joints that carry others (a leaf's own rotation moves nothing).
        for (j, (a, b)) in local.iter().zip(pose).enumerate() {
            if (0..src.len()).any(|c| src.parent(c) == Some(j)) {
                let deg = a.rotation.angle_between(b.rotation).to_degrees();
                assert!(deg < 0.1, "back, frame {f} {}: {deg}°", src.name(j));
            }
        }
    }
}
