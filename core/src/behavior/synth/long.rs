//! Long takes for scale tests and benchmarks: an hour of walking as BVH, written a frame at a
//! time (the take itself is never held in memory).

use std::io::Write;

use glam::Vec3;

use super::{Direction, Spec, synthesize};
use crate::{
    canonical,
    io::bvh::StreamWriter,
    mapping::{Group, HUMANOID},
    math::Transform,
    skeleton::{RawSkeleton, Skeleton},
};

/// The canonical body without finger joints (about the joint count of common mocap rigs), and
/// for each of its joints the canonical joint it copies.
#[must_use]
pub fn body_skeleton() -> (Skeleton, Vec<usize>) {
    let c = canonical::skeleton();
    let is_finger = |j: usize| {
        let mut cur = Some(j);
        while let Some(k) = cur {
            if HUMANOID.iter().any(|b| b.group == Group::Hand && b.name == c.name(k)) {
                return true;
            }
            cur = c.parent(k);
        }
        false
    };
    let keep: Vec<usize> = (0..c.len()).filter(|&j| !is_finger(j)).collect();
    let mut raw = c.to_raw();
    let new_of = |j: usize| keep.iter().position(|&k| k == j);
    raw.joints = keep
        .iter()
        .map(|&j| {
            let mut joint = raw.joints[j].clone();
            joint.parent = joint.parent.and_then(new_of);
            joint
        })
        .collect();
    let sk = RawSkeleton { joints: raw.joints };
    #[allow(clippy::expect_used)]
    let (s, order) = Skeleton::from_raw(&sk).expect("a subset of the canonical skeleton is valid");
    let mut source = vec![0; s.len()];
    for (old, &new) in order.iter().enumerate() {
        source[new] = keep[old];
    }
    (s, source)
}

/// Writes `seconds` of steady walking at `rate` frames per second as BVH on
/// [`body_skeleton`]: one synthesised gait cycle repeated, travelling on. Returns the frames
/// written.
///
/// # Errors
/// The writer's.
pub fn write_walk_bvh(seconds: f32, rate: f32, out: &mut dyn Write) -> std::io::Result<usize> {
    write_walk_bvh_with(seconds, rate, false, out)
}

/// [`write_walk_bvh`], on the whole canonical skeleton (fingers included, 71 joints: more
/// than a Mixamo rig's 65) when `fingers`, else on [`body_skeleton`].
///
/// # Errors
/// The writer's.
pub fn write_walk_bvh_with(seconds: f32, rate: f32, fingers: bool, out: &mut dyn Write) -> std::io::Result<usize> {
    let spec = Spec::Locomotion {
        speed: 1.3,
        turn_rate: 0.0,
        direction: Direction::Forward,
        cycles: 2,
        start: false,
        stop: false,
    };
    let walk = synthesize(&spec, rate).map_err(|e| std::io::Error::other(e.to_string()))?;
    let (body, from) = if fingers {
        let c = canonical::skeleton();
        let all = (0..c.len()).collect();
        (c, all)
    } else {
        body_skeleton()
    };
    let cycle = walk.poses.len().saturating_sub(1).max(1);
    // The hips travel this far per repetition of the cycle.
    let hips_of = |p: &[Transform]| p.first().map_or(Vec3::ZERO, |t| t.translation);
    let travel = hips_of(&walk.poses[cycle]) - hips_of(&walk.poses[0]);
    let travel = Vec3::new(travel.x, 0.0, travel.z);
    let frames = (seconds * rate).round().max(1.0) as usize;
    let (mut writer, header) = StreamWriter::new(&body, &[], frames, 1.0 / rate);
    out.write_all(header.as_bytes())?;
    let mut pose = body.rest_local().to_vec();
    let mut line = String::new();
    for f in 0..frames {
        let (rep, k) = (f / cycle, f % cycle);
        let src = &walk.poses[k];
        for (j, p) in pose.iter_mut().enumerate() {
            *p = src[from[j]];
        }
        pose[0].translation += travel * rep as f32;
        line.clear();
        writer.frame(&body, &pose, &mut line);
        out.write_all(line.as_bytes())?;
    }
    Ok(frames)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_minute_of_walking_reads_back() {
        let mut bytes = Vec::new();
        let frames = write_walk_bvh(60.0, 30.0, &mut bytes).expect("write");
        assert_eq!(frames, 1800);
        let im = crate::io::import(&bytes, Some(crate::Format::Bvh), "walk", &|_| None).expect("import");
        let clip = &im.clips[0];
        assert_eq!(clip.frame_count(), 1800);
        assert!(im.skeleton.len() < 40 && im.skeleton.find("leftIndexProximal").is_none(), "{}", im.skeleton.len());
        // It walks on at about 1.3 m/s.
        let mut a = im.skeleton.rest_local().to_vec();
        let mut b = a.clone();
        clip.sample(&im.skeleton, 0.0, &mut a);
        clip.sample(&im.skeleton, clip.duration(), &mut b);
        let d = b[0].translation - a[0].translation;
        let speed = Vec3::new(d.x, 0.0, d.z).length() / clip.duration();
        assert!((speed - 1.3).abs() < 0.15, "{speed} m/s");
        // With fingers: every canonical joint, the hands included.
        let mut bytes = Vec::new();
        write_walk_bvh_with(2.0, 30.0, true, &mut bytes).expect("write");
        let im = crate::io::import(&bytes, Some(crate::Format::Bvh), "walk", &|_| None).expect("import");
        assert!(im.skeleton.len() >= 65 && im.skeleton.find("leftIndexProximal").is_some(), "{}", im.skeleton.len());
    }
}
