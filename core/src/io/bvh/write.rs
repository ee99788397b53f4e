//! BVH writer: the skeleton's own joint names, hierarchy and offsets, one frame per clip frame.

use std::fmt::Write as _;

use glam::Vec3;

use super::euler::euler_degrees;
use crate::{math::Transform, motion::Clip, skeleton::Skeleton};

/// Rotation channel orders to choose from, the most common BVH order first.
const ORDERS: [[u8; 3]; 6] = [[2, 0, 1], [2, 1, 0], [0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0]];

fn order_name(order: [u8; 3]) -> String {
    order.iter().map(|a| format!("{}rotation", ["X", "Y", "Z"][*a as usize])).collect::<Vec<_>>().join(" ")
}

/// Writes `skeleton` and (optionally) `clip` as BVH text.
///
/// The root, and every joint whose translation the clip animates, get six channels; the others
/// three. Uniform scale in the rest pose (glTF armatures at 0.01) is baked into the offsets and
/// root translation so world positions are kept; `frame_rate` overrides the clip's own rate.
#[must_use]
pub fn write(skeleton: &Skeleton, clip: Option<&Clip>, frame_rate: Option<f32>) -> String {
    let n = skeleton.len();
    let mut moving = vec![false; n];
    if let Some(c) = clip {
        for t in c.tracks() {
            if t.translation.is_some() && t.joint < n {
                moving[t.joint] = true;
            }
        }
    }
    let period = frame_rate.map(|r| 1.0 / r).or(clip.map(Clip::frame_period)).unwrap_or(1.0 / 30.0);
    let frames = clip.map_or(1, |c| ((c.duration() / period).round() as usize) + 1);
    let orders = choose_orders(skeleton, clip, period, frames);
    let (mut w, mut out) = StreamWriter::with_orders(skeleton, &moving, orders, frames, period);
    // One allocation for the whole text: about 10 bytes a channel (growing a string of hundreds
    // of megabytes by doubling copies it again and again).
    out.reserve(frames.saturating_mul(w.line_bytes()));
    let mut pose = skeleton.rest_local().to_vec();
    for f in 0..frames {
        if let Some(c) = clip {
            c.sample(skeleton, (f as f32 * period).min(c.duration()), &mut pose);
        }
        w.frame(skeleton, &pose, &mut out);
    }
    out
}

/// Writes `poses` (local transforms, one vector per frame, `period` seconds apart) as BVH text,
/// as [`write`] writes the clip they make: the same channels and orders, without building the
/// clip. Each pose holds every joint of `skeleton`; no poses write the rest pose as one frame.
#[must_use]
pub fn write_poses(skeleton: &Skeleton, poses: &[Vec<Transform>], period: f32) -> String {
    let (mut w, mut out) = StreamWriter::for_poses(skeleton, poses, period);
    out.reserve(poses.len().max(1).saturating_mul(w.line_bytes()));
    if poses.is_empty() {
        w.frame(skeleton, skeleton.rest_local(), &mut out);
    }
    for p in poses {
        w.frame(skeleton, p, &mut out);
    }
    out
}

/// Writes BVH motion a frame at a time, for motion too long to hold as a clip and one string
/// (an hour of mocap): the header comes from [`StreamWriter::new`], then each [`StreamWriter::frame`]
/// appends one line. Rotations use the common ZXY channel order; no allocation per frame
/// beyond the caller's string. A clone writes the same channels, so frames may be formatted in
/// parts (on several threads) and joined in order.
#[derive(Clone, Debug)]
pub struct StreamWriter {
    moving: Vec<bool>,
    orders: Vec<[u8; 3]>,
    world_scale: Vec<f32>,
    parent_scale: Vec<f32>,
}

impl StreamWriter {
    /// A writer and the header (hierarchy, `Frames:`, `Frame Time:`) for `frames` frames
    /// `period` seconds apart. The root, and joints marked in `translating`, get position channels.
    #[must_use]
    pub fn new(skeleton: &Skeleton, translating: &[bool], frames: usize, period: f32) -> (Self, String) {
        Self::with_orders(skeleton, translating, vec![ORDERS[0]; skeleton.len()], frames, period)
    }

    /// A writer and the header for `poses` (see [`write_poses`]): position channels on the root
    /// and on every joint whose translation leaves its rest, channel orders chosen per joint away
    /// from gimbal lock over the poses.
    #[must_use]
    pub fn for_poses(skeleton: &Skeleton, poses: &[Vec<Transform>], period: f32) -> (Self, String) {
        let n = skeleton.len();
        let rest = skeleton.rest_local();
        let mut orders = OrderChooser::new(n);
        let mut translating = vec![false; n];
        for p in poses {
            for (j, (t, r)) in p.iter().zip(rest).enumerate().take(n) {
                orders.note(j, t.rotation);
                translating[j] |= t.translation != r.translation;
            }
        }
        if poses.is_empty() {
            for (j, r) in rest.iter().enumerate() {
                orders.note(j, r.rotation);
            }
        }
        Self::with_orders(skeleton, &translating, orders.finish(), poses.len().max(1), period)
    }

    /// About how many bytes one frame line takes (for reserving).
    #[must_use]
    pub fn line_bytes(&self) -> usize {
        (3 * self.moving.len() + 3 * self.moving.iter().filter(|m| **m).count()) * 10 + 1
    }

    fn with_orders(
        skeleton: &Skeleton,
        translating: &[bool],
        orders: Vec<[u8; 3]>,
        frames: usize,
        period: f32,
    ) -> (Self, String) {
        let n = skeleton.len();
        let mut moving: Vec<bool> = (0..n).map(|j| translating.get(j).copied().unwrap_or(false)).collect();
        if let Some(m) = moving.first_mut() {
            *m = true;
        }
        // Accumulated uniform scale of each joint's parent chain (world scale applied to its offset).
        let parent_scale = parent_scales(skeleton, skeleton.rest_local());
        let mut out = String::with_capacity(64 * n);
        out.push_str("HIERARCHY\n");
        if n > 0 {
            write_joint(skeleton, 0, 0, &moving, &orders, &parent_scale, &mut out);
        }
        out.push_str("MOTION\n");
        let _ = writeln!(out, "Frames: {frames}");
        let _ = writeln!(out, "Frame Time: {period}");
        (Self { moving, orders, world_scale: vec![1.0; n], parent_scale }, out)
    }

    /// Appends one frame line for `pose` (local transforms, one per joint).
    pub fn frame(&mut self, skeleton: &Skeleton, pose: &[Transform], out: &mut String) {
        let n = skeleton.len().min(pose.len()).min(self.moving.len());
        for (j, t) in pose.iter().enumerate().take(n) {
            let p = skeleton.parent(j).map_or(1.0, |p| self.world_scale[p]);
            self.parent_scale[j] = p;
            self.world_scale[j] = p * mean_scale(t.scale);
        }
        let mut first = true;
        for (j, t) in pose.iter().enumerate().take(n) {
            if self.moving[j] {
                for v in (t.translation * self.parent_scale[j]).to_array() {
                    push_num(out, v, &mut first);
                }
            }
            for v in euler_degrees(t.rotation, self.orders[j]) {
                push_num(out, v, &mut first);
            }
        }
        out.push('\n');
    }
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
    // Shortest representation that reads back to the same f32 (Schubfach, several times faster
    // than the standard formatter; large and tiny values in exponent form, which every BVH
    // reader parses), `1` rather than `1.0`; clean up -0.
    let v = if v == 0.0 { 0.0 } else { v };
    let mut buf = zmij::Buffer::new();
    let s = buf.format(v);
    out.push_str(s.strip_suffix(".0").unwrap_or(s));
}

/// Per joint, the Euler order that stays farthest from gimbal lock (middle angle near ±90°)
/// over the clip, so angles written and read back reproduce the rotation precisely.
fn choose_orders(skeleton: &Skeleton, clip: Option<&Clip>, period: f32, frames: usize) -> Vec<[u8; 3]> {
    let n = skeleton.len();
    let Some(c) = clip else { return vec![ORDERS[0]; n] };
    let mut orders = OrderChooser::new(n);
    // Only rotations matter: the rest rotation where no track turns a joint, else each frame's
    // sample of its track (the frames the writer writes).
    let mut turned = vec![false; n];
    let tracks: Vec<_> =
        c.tracks().iter().filter(|t| t.joint < n).filter_map(|t| Some((t.joint, t.rotation.as_ref()?))).collect();
    for &(j, _) in &tracks {
        turned[j] = true;
    }
    for (j, rest) in skeleton.rest_local().iter().enumerate().take(n) {
        if !turned[j] {
            orders.note(j, rest.rotation);
        }
    }
    for f in 0..frames {
        let t = (f as f32 * period).min(c.duration());
        for &(j, r) in &tracks {
            orders.note(j, r.sample(t));
        }
    }
    orders.finish()
}

/// The rotations each joint takes, noted one by one, and the channel order chosen from them.
struct OrderChooser {
    /// Per joint and order, the largest |sin| of the middle angle seen.
    worst: Vec<[f32; 6]>,
}

impl OrderChooser {
    fn new(joints: usize) -> Self {
        Self { worst: vec![[0.0; 6]; joints] }
    }

    /// For q = R_a(α) R_b(β) R_c(γ) (channels a, b, c), sin β = ±M[a][c] of q's matrix: the
    /// middle angle of every order from one matrix, without the full Euler decomposition. Kept
    /// as |sin β|, which orders as |β| does.
    fn note(&mut self, joint: usize, q: glam::Quat) {
        let m = glam::Mat3::from_quat(q);
        let w = &mut self.worst[joint];
        for (k, [a, _, c]) in ORDERS.iter().enumerate() {
            w[k] = w[k].max(m.col(usize::from(*c))[usize::from(*a)].abs());
        }
    }

    /// Keep the common order unless it comes within 30° of the lock and another is better.
    fn finish(self) -> Vec<[u8; 3]> {
        let near_lock = 60f32.to_radians().sin();
        self.worst
            .iter()
            .map(|w| {
                let mut best = 0;
                for k in 1..6 {
                    if w[0] > near_lock && w[k] < w[best] {
                        best = k;
                    }
                }
                ORDERS[best]
            })
            .collect()
    }
}

/// Deepest indentation written (deeper joints keep it; BVH readers ignore whitespace), so a
/// hostile chain of thousands of joints writes in linear size.
const MAX_INDENT: usize = 40;

/// Writes the hierarchy below `root`, iteratively (no recursion however deep the chain).
fn write_joint(
    skeleton: &Skeleton,
    root: usize,
    depth: usize,
    moving: &[bool],
    orders: &[[u8; 3]],
    parent_scale: &[f32],
    out: &mut String,
) {
    // (joint, depth, closing brace only)
    let mut stack: Vec<(usize, usize, bool)> = vec![(root, depth, false)];
    while let Some((j, depth, closing)) = stack.pop() {
        let ind = "\t".repeat(depth.min(MAX_INDENT));
        if closing {
            let _ = writeln!(out, "{ind}}}");
            continue;
        }
        let kw = if j == 0 { "ROOT" } else { "JOINT" };
        let _ = writeln!(out, "{ind}{kw} {}", skeleton.name(j));
        let _ = writeln!(out, "{ind}{{");
        let off = skeleton.rest_local()[j].translation * parent_scale[j];
        let _ = writeln!(out, "{ind}\tOFFSET {} {} {}", clean(off.x), clean(off.y), clean(off.z));
        if moving[j] {
            let _ = writeln!(out, "{ind}\tCHANNELS 6 Xposition Yposition Zposition {}", order_name(orders[j]));
        } else {
            let _ = writeln!(out, "{ind}\tCHANNELS 3 {}", order_name(orders[j]));
        }
        let children: Vec<usize> = skeleton.children(j).collect();
        if children.is_empty() {
            let own = mean_scale(skeleton.rest_local()[j].scale) * parent_scale[j];
            let tip = skeleton.end_sites()[j].map_or(Vec3::ZERO, |e| e * own);
            let _ = writeln!(out, "{ind}\tEnd Site");
            let _ = writeln!(out, "{ind}\t{{");
            let _ = writeln!(out, "{ind}\t\tOFFSET {} {} {}", clean(tip.x), clean(tip.y), clean(tip.z));
            let _ = writeln!(out, "{ind}\t}}");
            let _ = writeln!(out, "{ind}}}");
        } else {
            stack.push((j, depth, true));
            for c in children.into_iter().rev() {
                stack.push((c, depth + 1, false));
            }
        }
    }
}

fn clean(v: f32) -> f32 {
    if v == 0.0 { 0.0 } else { v }
}

#[cfg(test)]
mod tests {
    use super::push_num;

    /// Every number written reads back as the same `f32`, and a whole number is written without
    /// a fraction.
    #[test]
    fn numbers_written_read_back_exactly() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut out = String::new();
        for i in 0..100_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let v = match i % 3 {
                0 => f32::from_bits((state >> 32) as u32 & 0x7f7f_ffff) * if state & 1 == 0 { 1.0 } else { -1.0 },
                1 => ((state >> 40) as f32 / 16_777_216.0 - 0.5) * 360.0,
                _ => ((state >> 40) % 2000) as f32 - 1000.0,
            };
            out.clear();
            let mut first = true;
            push_num(&mut out, v, &mut first);
            let back: f32 = out.parse().unwrap_or(f32::NAN);
            assert_eq!(back.to_bits(), if v == 0.0 { 0.0f32 } else { v }.to_bits(), "{v} written as {out}");
            if v.fract() == 0.0 && v.abs() < 1e6 {
                assert!(!out.contains('.'), "{v} written as {out}");
            }
        }
    }
}
