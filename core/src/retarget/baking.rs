//! Whole clips: every frame transferred (all at once, or in windows for clips too long to hold),
//! foot plants enforced over them, and per-frame poses turned back into a clip.

use glam::Quat;

use super::{Retargeter, footplant};
use crate::{
    mapping::JointMap,
    math::Transform,
    motion::{Clip, ClipError, Interpolation, JointTrack, Timeline, Track},
    par::{self, Parallel, Serial},
    skeleton::Skeleton,
};

/// Transfers a whole clip, frame by frame at the source's frame rate, then (if enabled) enforces
/// foot plants. Returns one target pose (local transforms) per source frame.
#[must_use]
pub fn bake_poses(
    rt: &Retargeter,
    source: &Skeleton,
    clip: &Clip,
    target: &Skeleton,
    src_map: &JointMap,
    tgt_map: &JointMap,
) -> Vec<Vec<Transform>> {
    bake_poses_on(&Serial, rt, (source, clip, src_map), (target, tgt_map))
}

/// [`bake_poses`] with its frames (and the per-frame steps of the foot plants) run as pieces of
/// `par`; the poses are the same.
#[must_use]
pub fn bake_poses_on(
    par: &dyn Parallel,
    rt: &Retargeter,
    (source, clip, src_map): (&Skeleton, &Clip, &JointMap),
    (target, tgt_map): (&Skeleton, &JointMap),
) -> Vec<Vec<Transform>> {
    let frames = clip.frame_count();
    let grounded = rt.with_source_floor_from(source, clip, src_map);
    let rt = &grounded;
    let runs = par::map_ranges(par, frames, footplant::FRAMES_PER_PIECE, &|range| {
        let mut scratch = rt.scratch();
        let mut src_local = source.rest_local().to_vec();
        let mut poses = Vec::with_capacity(range.len());
        for f in range {
            clip.sample(source, clip.frame_time(f), &mut src_local);
            let mut out = target.rest_local().to_vec();
            rt.retarget_pose(source, &src_local, &mut scratch, &mut out);
            poses.push(out);
        }
        poses
    });
    let mut poses: Vec<Vec<Transform>> = runs.into_iter().flatten().collect();
    if rt.options.foot_plant {
        footplant::enforce_on(par, rt, (source, clip, 0), target, (src_map, tgt_map), &mut poses);
    }
    poses
}

/// [`bake_poses`] for clips too long to hold every target pose (an hour of mocap): the clip is
/// transferred in windows of `window` frames, each with foot plants enforced over the window and
/// `margin` frames either side (so plants that cross a window edge are handled whole), and
/// `sink` receives every target pose in frame order, returning false to stop early. Memory is
/// bounded by the window, not the clip; with windows longer than the clip the poses equal
/// [`bake_poses`]'s.
#[allow(clippy::too_many_arguments)]
pub fn bake_windowed(
    rt: &Retargeter,
    source: &Skeleton,
    clip: &Clip,
    target: &Skeleton,
    src_map: &JointMap,
    tgt_map: &JointMap,
    window: usize,
    margin: usize,
    sink: &mut dyn FnMut(usize, &[Transform]) -> bool,
) {
    let frames = clip.frame_count();
    let window = window.max(1);
    let grounded = rt.with_source_floor_from(source, clip, src_map);
    let rt = &grounded;
    let mut scratch = rt.scratch();
    let mut src_local = source.rest_local().to_vec();
    let span = window + 2 * margin;
    let mut poses: Vec<Vec<Transform>> = (0..span.min(frames)).map(|_| target.rest_local().to_vec()).collect();
    let mut start = 0;
    while start < frames {
        let end = (start + window).min(frames);
        let (a, b) = if rt.options.foot_plant {
            (start.saturating_sub(margin), (end + margin).min(frames))
        } else {
            (start, end)
        };
        let n = b - a;
        for (i, out) in poses[..n].iter_mut().enumerate() {
            clip.sample(source, clip.frame_time(a + i), &mut src_local);
            out.copy_from_slice(target.rest_local());
            rt.retarget_pose(source, &src_local, &mut scratch, out);
        }
        if rt.options.foot_plant {
            footplant::enforce_from(rt, source, clip, a, target, src_map, tgt_map, &mut poses[..n]);
        }
        for f in start..end {
            if !sink(f, &poses[f - a]) {
                return;
            }
        }
        start = end;
    }
}

/// [`bake_poses`] as a clip on the target skeleton (every joint's rotation, and translation
/// where it moves), at the source's frame timing.
pub fn bake(
    rt: &Retargeter,
    source: &Skeleton,
    clip: &Clip,
    target: &Skeleton,
    src_map: &JointMap,
    tgt_map: &JointMap,
) -> Result<Clip, ClipError> {
    let poses = bake_poses(rt, source, clip, target, src_map, tgt_map);
    poses_to_clip(clip.name(), clip.frame_period(), target, &poses)
}

/// Builds a clip from per-frame local poses (linear keys, one per frame): rotation tracks for
/// every joint, translation tracks where the translation moves.
pub fn poses_to_clip(name: &str, period: f32, target: &Skeleton, poses: &[Vec<Transform>]) -> Result<Clip, ClipError> {
    let times: Vec<f32> = (0..poses.len()).map(|f| f as f32 * period).collect();
    let timeline = Timeline::new(times).ok();
    let mut tracks = Vec::with_capacity(target.len());
    for j in 0..target.len() {
        let mut prev = Quat::IDENTITY;
        let rot: Vec<Quat> = poses
            .iter()
            .enumerate()
            .map(|(f, p)| {
                let q = if f == 0 { p[j].rotation } else { crate::math::same_hemisphere(prev, p[j].rotation) };
                prev = q;
                q
            })
            .collect();
        let moves = poses.iter().any(|p| p[j].translation != target.rest_local()[j].translation);
        let translation = if moves {
            timeline.as_ref().and_then(|tl| {
                Track::on(tl, poses.iter().map(|p| p[j].translation).collect(), Interpolation::Linear).ok()
            })
        } else {
            None
        };
        let rotation = timeline.as_ref().and_then(|tl| Track::on(tl, rot, Interpolation::Linear).ok());
        tracks.push(JointTrack { joint: j, translation, rotation, scale: None });
    }
    Clip::with_frame_period(name, period, tracks, target.len())
}
