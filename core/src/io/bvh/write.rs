//! BVH writer: the skeleton's own joint names, hierarchy and offsets, one frame per clip frame.

use std::fmt::Write as _;

use glam::Vec3;

use super::parse::euler_degrees;
use crate::{math::Transform, motion::Clip, skeleton::Skeleton};

/// Channel order written for rotations (Z, X, Y: the most common BVH order).
const ROT_ORDER: [u8; 3] = [2, 0, 1];

/// Writes `skeleton` and (optionally) `clip` as BVH text.
///
/// The root, and every joint whose translation the clip animates, get six channels; the others
/// three. Uniform scale in the rest pose (glTF armatures at 0.01) is baked into the offsets and
/// root translation so world positions are kept; `frame_rate` overrides the clip's own rate.
#[must_use]
pub fn write(skeleton: &Skeleton, clip: Option<&Clip>, frame_rate: Option<f32>) -> String {
    let n = skeleton.len();
    let mut moving = vec![false; n];
    moving[0] = true;
    if let Some(c) = clip {
        for t in c.tracks() {
            if t.translation.is_some() {
                moving[t.joint] = true;
            }
        }
    }
    // Accumulated uniform scale of each joint's parent chain (world scale applied to its offset).
    let rest = skeleton.rest_local();
    let parent_scale = parent_scales(skeleton, rest);
    let mut out = String::with_capacity(64 * n);
    out.push_str("HIERARCHY\n");
    write_joint(skeleton, 0, 0, &moving, &parent_scale, &mut out);
    out.push_str("MOTION\n");
    let rate = frame_rate.or(clip.map(Clip::frame_rate)).unwrap_or(30.0);
    let frames = clip.map_or(1, |c| ((c.duration() * rate).round() as usize) + 1);
    let _ = writeln!(out, "Frames: {frames}");
    let _ = writeln!(out, "Frame Time: {}", 1.0 / rate);
    let mut pose = rest.to_vec();
    let mut scales = parent_scale.clone();
    for f in 0..frames {
        if let Some(c) = clip {
            c.sample(skeleton, (f as f32 / rate).min(c.duration()), &mut pose);
            scales = parent_scales(skeleton, &pose);
        }
        let mut first = true;
        for j in 0..n {
            let t = &pose[j];
            if moving[j] {
                for v in (t.translation * scales[j]).to_array() {
                    push_num(&mut out, v, &mut first);
                }
            }
            for v in euler_degrees(t.rotation, ROT_ORDER) {
                push_num(&mut out, v, &mut first);
            }
        }
        out.push('\n');
    }
    out
}

/// Uniform scale that applies to each joint's local translation (product of ancestors' scales).
fn parent_scales(skeleton: &Skeleton, pose: &[Transform]) -> Vec<f32> {
    let n = skeleton.len();
    let mut world_scale = vec![1.0f32; n];
    let mut parent = vec![1.0f32; n];
    for j in 0..n {
        let own = mean_scale(pose[j].scale);
        match skeleton.parent(j) {
            Some(p) => {
                parent[j] = world_scale[p];
                world_scale[j] = world_scale[p] * own;
            }
            None => {
                parent[j] = 1.0;
                world_scale[j] = own;
            }
        }
    }
    parent
}

fn mean_scale(s: Vec3) -> f32 {
    (s.x + s.y + s.z) / 3.0
}

fn push_num(out: &mut String, v: f32, first: &mut bool) {
    if !*first {
        out.push(' ');
    }
    *first = false;
    // Shortest representation that reads back to the same f32; clean up -0.
    let v = if v == 0.0 { 0.0 } else { v };
    let _ = write!(out, "{v}");
}

fn write_joint(skeleton: &Skeleton, j: usize, depth: usize, moving: &[bool], parent_scale: &[f32], out: &mut String) {
    let ind = "\t".repeat(depth);
    let kw = if j == 0 { "ROOT" } else { "JOINT" };
    let _ = writeln!(out, "{ind}{kw} {}", skeleton.name(j));
    let _ = writeln!(out, "{ind}{{");
    let off = skeleton.rest_local()[j].translation * parent_scale[j];
    let _ = writeln!(out, "{ind}\tOFFSET {} {} {}", clean(off.x), clean(off.y), clean(off.z));
    if moving[j] {
        let _ = writeln!(out, "{ind}\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation");
    } else {
        let _ = writeln!(out, "{ind}\tCHANNELS 3 Zrotation Xrotation Yrotation");
    }
    let mut has_child = false;
    for c in skeleton.children(j) {
        has_child = true;
        write_joint(skeleton, c, depth + 1, moving, parent_scale, out);
    }
    if !has_child {
        let own = mean_scale(skeleton.rest_local()[j].scale) * parent_scale[j];
        let tip = skeleton.end_sites()[j].map_or(Vec3::ZERO, |e| e * own);
        let _ = writeln!(out, "{ind}\tEnd Site");
        let _ = writeln!(out, "{ind}\t{{");
        let _ = writeln!(out, "{ind}\t\tOFFSET {} {} {}", clean(tip.x), clean(tip.y), clean(tip.z));
        let _ = writeln!(out, "{ind}\t}}");
    }
    let _ = writeln!(out, "{ind}}}");
}

fn clean(v: f32) -> f32 {
    if v == 0.0 { 0.0 } else { v }
}
