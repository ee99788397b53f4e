#![allow(clippy::unwrap_used)] // Test helpers may unwrap: a failure is a test failure.

//! The automatic mapper on the canonical skeleton and controlled variants of it: names removed,
//! sibling order shuffled, sides named the wrong way round, an A-pose, twist joints, and bodies
//! that are not humanoid.

use glam::{Quat, Vec3};
use retarget_core::{
    RawSkeleton, Skeleton, canonical,
    mapping::{HUMANOID, auto_map},
};

fn expect_all(s: &Skeleton, name_of: impl Fn(usize) -> String) {
    expect(s, name_of, false);
}

/// Every canonical bone maps to the joint of the same name (eyes and jaw only when names may
/// be used: they are small leaves that geometry alone does not tell apart from face helpers).
fn expect(s: &Skeleton, name_of: impl Fn(usize) -> String, skip_face: bool) {
    let r = auto_map(s);
    assert!(r.humanoid, "{:?}", r.reason);
    for g in &r.bones {
        if skip_face && matches!(HUMANOID[g.bone].name, "leftEye" | "rightEye" | "jaw") {
            continue;
        }
        let got = g.joint.map(&name_of);
        assert_eq!(got.as_deref(), Some(HUMANOID[g.bone].name), "{}: {}", HUMANOID[g.bone].name, g.reason);
    }
}

#[test]
fn renamed_joints_map_by_topology_and_geometry() {
    let mut raw = canonical::raw();
    let original: Vec<String> = raw.joints.iter().map(|j| j.name.clone()).collect();
    for (i, j) in raw.joints.iter_mut().enumerate() {
        j.name = format!("j{i}");
    }
    let (s, map) = Skeleton::from_raw(&raw).unwrap();
    let mut back = vec![String::new(); s.len()];
    for (old, new) in map.iter().enumerate() {
        back[*new] = original[old].clone();
    }
    // The body, hands included, needs no names: finger order comes from geometry.
    expect(&s, |j| back[j].clone(), true);
}

#[test]
fn shuffled_siblings_do_not_matter() {
    let raw = canonical::raw();
    let n = raw.joints.len();
    // Reverse the joint list: every sibling group is visited in the opposite order.
    let order: Vec<usize> = (0..n).rev().collect();
    let mut pos = vec![0; n];
    for (r, &o) in order.iter().enumerate() {
        pos[o] = r;
    }
    let joints = order
        .iter()
        .map(|&o| {
            let mut j = raw.joints[o].clone();
            j.parent = j.parent.map(|p| pos[p]);
            j
        })
        .collect();
    let s = Skeleton::from_raw(&RawSkeleton { joints }).unwrap().0;
    expect_all(&s, |j| s.name(j).to_string());
}

#[test]
fn geometry_beats_swapped_side_names() {
    let mut raw = canonical::raw();
    for j in &mut raw.joints {
        j.name = if let Some(r) = j.name.strip_prefix("left") {
            format!("right{r}")
        } else if let Some(r) = j.name.strip_prefix("right") {
            format!("left{r}")
        } else {
            j.name.clone()
        };
    }
    let s = Skeleton::from_raw(&raw).unwrap().0;
    let r = auto_map(&s);
    let lh = r.joint(retarget_core::mapping::bone("leftHand").unwrap()).unwrap();
    // The joint on the character's left (+X when facing +Z) is the left hand, whatever its name.
    assert!(s.rest_positions()[lh].x > 0.0);
    assert_eq!(s.name(lh), "rightHand");
    assert!(r.warnings.iter().any(|w| w.contains("other way round")), "{:?}", r.warnings);
}

#[test]
fn a_pose_maps_the_same() {
    let mut raw = canonical::raw();
    for j in &mut raw.joints {
        let down = match j.name.as_str() {
            "leftUpperArm" => Some(-45f32),
            "rightUpperArm" => Some(45f32),
            _ => None,
        };
        if let Some(a) = down {
            j.rest.rotation = Quat::from_rotation_z(a.to_radians());
        }
    }
    let s = Skeleton::from_raw(&raw).unwrap().0;
    let y = s.rest_positions()[s.find("leftHand").unwrap()].y;
    assert!(y < 1.2, "arms are down: hand at {y}");
    expect_all(&s, |j| s.name(j).to_string());
}

#[test]
fn twist_joints_are_never_mapped() {
    let s = canonical::skeleton();
    let r = auto_map(&s);
    for g in &r.bones {
        if let Some(j) = g.joint {
            assert!(
                !s.name(j).contains("Twist") && !s.name(j).ends_with("Tip") && !s.name(j).ends_with("End"),
                "{}",
                s.name(j)
            );
        }
    }
}

#[test]
fn every_guess_has_confidence_reason_and_runner_up() {
    let s = canonical::skeleton();
    let r = auto_map(&s);
    for g in r.bones.iter().filter(|g| g.joint.is_some()) {
        assert!((0.0..=1.0).contains(&g.confidence));
        assert!(!g.reason.is_empty());
    }
    let upper = r.bones.iter().find(|g| HUMANOID[g.bone].name == "leftUpperArm").unwrap();
    assert!(upper.runner_up.is_some(), "a limb joint always has an alternative");
    assert!(r.missing_required().is_empty());
}

fn without(names_starting: &[&str]) -> Skeleton {
    let raw = canonical::raw();
    let removed: Vec<bool> = {
        let mut r = vec![false; raw.joints.len()];
        for i in 0..raw.joints.len() {
            let own = names_starting.iter().any(|p| raw.joints[i].name.starts_with(p));
            let parent_removed = raw.joints[i].parent.is_some_and(|p| r[p]);
            r[i] = own || parent_removed;
        }
        r
    };
    let mut new_index = vec![usize::MAX; raw.joints.len()];
    let mut joints = Vec::new();
    for (i, j) in raw.joints.iter().enumerate() {
        if !removed[i] {
            new_index[i] = joints.len();
            let mut j = j.clone();
            j.parent = j.parent.map(|p| new_index[p]);
            joints.push(j);
        }
    }
    Skeleton::from_raw(&RawSkeleton { joints }).unwrap().0
}

#[test]
fn not_humanoid_when_limbs_are_missing() {
    let no_legs = without(&["leftUpperLeg", "rightUpperLeg"]);
    let r = auto_map(&no_legs);
    assert!(!r.humanoid);
    assert!(r.reason.as_deref().unwrap_or("").contains("legs"), "{:?}", r.reason);
    let no_arms = without(&["leftShoulder", "rightShoulder"]);
    let r = auto_map(&no_arms);
    assert!(!r.humanoid);
    assert!(r.reason.as_deref().unwrap_or("").contains("arms"), "{:?}", r.reason);
}

#[test]
fn one_missing_bone_does_not_abort() {
    // No clavicles: the upper arms hang straight from the upper chest.
    let mut raw = canonical::raw();
    for i in 0..raw.joints.len() {
        if raw.joints[i].name.ends_with("UpperArm") {
            let clav = raw.joints[i].parent.unwrap();
            let off = raw.joints[clav].rest.translation;
            raw.joints[i].parent = raw.joints[clav].parent;
            raw.joints[i].rest.translation += off;
        }
    }
    let joints: Vec<_> = raw.joints.iter().filter(|j| !j.name.ends_with("Shoulder")).cloned().collect();
    let names: Vec<String> = raw.joints.iter().map(|j| j.name.clone()).collect();
    let keep: Vec<usize> = (0..names.len()).filter(|&i| !names[i].ends_with("Shoulder")).collect();
    let mut pos = vec![usize::MAX; names.len()];
    for (new, &old) in keep.iter().enumerate() {
        pos[old] = new;
    }
    let joints: Vec<_> = joints
        .into_iter()
        .map(|mut j| {
            j.parent = j.parent.map(|p| pos[p]);
            j
        })
        .collect();
    let s = Skeleton::from_raw(&RawSkeleton { joints }).unwrap().0;
    let r = auto_map(&s);
    assert!(r.humanoid, "{:?}", r.reason);
    let b = |n: &str| r.joint(retarget_core::mapping::bone(n).unwrap()).map(|j| s.name(j).to_string());
    assert_eq!(b("leftShoulder"), None);
    assert_eq!(b("leftUpperArm").as_deref(), Some("leftUpperArm"));
    assert_eq!(b("leftHand").as_deref(), Some("leftHand"));
    let _ = Vec3::ZERO;
}

#[test]
fn japanese_mmd_names_are_evidence() {
    let mmd = [
        ("hips", "下半身"),
        ("spine", "上半身"),
        ("chest", "上半身2"),
        ("neck", "首"),
        ("head", "頭"),
        ("leftShoulder", "左肩"),
        ("leftUpperArm", "左腕"),
        ("leftLowerArm", "左ひじ"),
        ("leftHand", "左手首"),
        ("leftUpperLeg", "左足"),
        ("leftLowerLeg", "左ひざ"),
        ("leftFoot", "左足首"),
        ("leftToes", "左つま先"),
        ("rightShoulder", "右肩"),
        ("rightUpperArm", "右腕"),
        ("rightLowerArm", "右ひじ"),
        ("rightHand", "右手首"),
        ("rightUpperLeg", "右足"),
        ("rightLowerLeg", "右ひざ"),
        ("rightFoot", "右足首"),
        ("rightToes", "右つま先"),
    ];
    let mut raw = canonical::raw();
    for j in &mut raw.joints {
        if let Some((_, jp)) = mmd.iter().find(|(en, _)| *en == j.name) {
            j.name = (*jp).to_string();
        }
    }
    let s = Skeleton::from_raw(&raw).unwrap().0;
    let r = auto_map(&s);
    assert!(r.humanoid, "{:?}", r.reason);
    for (en, jp) in mmd {
        let g = &r.bones[retarget_core::mapping::bone(en).unwrap()];
        assert_eq!(g.joint.map(|j| s.name(j)), Some(jp), "{en}");
        if en.contains("Arm") || en.contains("Leg") || en.ends_with("Hand") || en.ends_with("Foot") {
            assert!(g.reason.contains("name agrees"), "{en}: {}", g.reason);
        }
    }
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
}
