//! The project's reference humanoid: every VRM 1.0 bone (fingers, eyes and jaw included) plus
//! the extra joints SmartBody used (a four-joint spine and forearm twist joints) and end joints,
//! in a T-pose, Y-up, metres, facing +Z, with adult proportions (1.75 m).
//!
//! Joints that are canonical bones carry the VRM name (`leftUpperArm`); the extras are named
//! `spineMid`, `leftForearmTwist`, `headTop`, `leftToesEnd`, `leftIndexTip` and so on.

use glam::Vec3;

use crate::{
    math::Transform,
    skeleton::{RawJoint, RawSkeleton, Skeleton},
};

/// Height of the canonical character, metres.
pub const HEIGHT: f32 = 1.75;

struct Builder {
    raw: RawSkeleton,
}

impl Builder {
    fn add(&mut self, name: &str, parent: Option<usize>, offset: Vec3) -> usize {
        self.raw.joints.push(RawJoint::new(name, parent, Transform::from_translation(offset)));
        self.raw.joints.len() - 1
    }
}

/// Offsets of one side (x > 0 is the character's left); `s` is +1 for left, -1 for right.
fn side(b: &mut Builder, s: f32, prefix: &str, hips: usize, upper_chest: usize) {
    let m = |v: Vec3| Vec3::new(v.x * s, v.y, v.z);
    let n = |name: &str| format!("{prefix}{name}");
    // Leg.
    let up_leg = b.add(&n("UpperLeg"), Some(hips), m(Vec3::new(0.09, -0.05, 0.0)));
    let low_leg = b.add(&n("LowerLeg"), Some(up_leg), m(Vec3::new(0.0, -0.43, 0.01)));
    let foot = b.add(&n("Foot"), Some(low_leg), m(Vec3::new(0.0, -0.40, -0.03)));
    let toes = b.add(&n("Toes"), Some(foot), m(Vec3::new(0.0, -0.06, 0.13)));
    b.add(&n("ToesEnd"), Some(toes), m(Vec3::new(0.0, 0.0, 0.06)));
    // Arm.
    let shoulder = b.add(&n("Shoulder"), Some(upper_chest), m(Vec3::new(0.03, 0.08, 0.0)));
    let up_arm = b.add(&n("UpperArm"), Some(shoulder), m(Vec3::new(0.13, 0.0, 0.0)));
    let low_arm = b.add(&n("LowerArm"), Some(up_arm), m(Vec3::new(0.28, 0.0, 0.0)));
    let twist = b.add(&n("ForearmTwist"), Some(low_arm), m(Vec3::new(0.125, 0.0, 0.0)));
    let hand = b.add(&n("Hand"), Some(twist), m(Vec3::new(0.125, 0.0, 0.0)));
    // Thumb: metacarpal (CMC), proximal, distal, tip.
    let t1 = b.add(&n("ThumbMetacarpal"), Some(hand), m(Vec3::new(0.02, -0.01, 0.03)));
    let t2 = b.add(&n("ThumbProximal"), Some(t1), m(Vec3::new(0.035, 0.0, 0.02)));
    let t3 = b.add(&n("ThumbDistal"), Some(t2), m(Vec3::new(0.03, 0.0, 0.01)));
    b.add(&n("ThumbTip"), Some(t3), m(Vec3::new(0.025, 0.0, 0.005)));
    for (finger, z, len) in [("Index", 0.025, 1.0), ("Middle", 0.0, 1.08), ("Ring", -0.02, 1.0), ("Little", -0.04, 0.8)]
    {
        let p = b.add(&n(&format!("{finger}Proximal")), Some(hand), m(Vec3::new(0.09 * len, 0.0, z)));
        let i = b.add(&n(&format!("{finger}Intermediate")), Some(p), m(Vec3::new(0.04 * len, 0.0, 0.0)));
        let d = b.add(&n(&format!("{finger}Distal")), Some(i), m(Vec3::new(0.025 * len, 0.0, 0.0)));
        b.add(&n(&format!("{finger}Tip")), Some(d), m(Vec3::new(0.022 * len, 0.0, 0.0)));
    }
}

/// Builds the canonical raw skeleton (depth-first, parents first).
#[must_use]
pub fn raw() -> RawSkeleton {
    let mut b = Builder { raw: RawSkeleton::default() };
    let hips = b.add("hips", None, Vec3::new(0.0, 0.95, 0.0));
    let spine = b.add("spine", Some(hips), Vec3::new(0.0, 0.10, -0.01));
    let mid = b.add("spineMid", Some(spine), Vec3::new(0.0, 0.10, 0.0));
    let chest = b.add("chest", Some(mid), Vec3::new(0.0, 0.10, 0.0));
    let upper_chest = b.add("upperChest", Some(chest), Vec3::new(0.0, 0.12, 0.01));
    let neck = b.add("neck", Some(upper_chest), Vec3::new(0.0, 0.13, 0.0));
    let head = b.add("head", Some(neck), Vec3::new(0.0, 0.10, 0.01));
    b.add("headTop", Some(head), Vec3::new(0.0, 0.15, 0.0));
    b.add("leftEye", Some(head), Vec3::new(0.032, 0.06, 0.08));
    b.add("rightEye", Some(head), Vec3::new(-0.032, 0.06, 0.08));
    b.add("jaw", Some(head), Vec3::new(0.0, -0.01, 0.05));
    side(&mut b, 1.0, "left", hips, upper_chest);
    side(&mut b, -1.0, "right", hips, upper_chest);
    b.raw
}

/// The canonical skeleton.
///
/// # Panics
/// Never: the table above is valid (a unit test checks it).
#[must_use]
pub fn skeleton() -> Skeleton {
    #[allow(clippy::expect_used)]
    Skeleton::from_raw(&raw()).expect("the canonical skeleton is valid").0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::{HUMANOID, auto_map};

    #[test]
    fn proportions_and_pose() {
        let s = skeleton();
        let p = s.rest_positions();
        let y = |n: &str| p[s.find(n).unwrap()].y;
        assert!((y("headTop") - HEIGHT).abs() < 0.01, "height {}", y("headTop"));
        assert!(y("leftToesEnd").abs() < 0.01, "feet on the floor");
        assert!(p[s.find("leftHand").unwrap()].x > 0.6, "left arm along +X in a T-pose");
        assert!((y("leftHand") - y("leftUpperArm")).abs() < 1e-5);
        for b in HUMANOID {
            assert!(s.find(b.name).is_some(), "canonical skeleton lacks {}", b.name);
        }
    }

    #[test]
    fn maps_onto_itself() {
        let s = skeleton();
        let r = auto_map(&s);
        assert!(r.humanoid, "{:?}", r.reason);
        for g in &r.bones {
            let got = g.joint.map(|j| s.name(j));
            assert_eq!(got, Some(HUMANOID[g.bone].name), "{}: {}", HUMANOID[g.bone].name, g.reason);
        }
    }
}
