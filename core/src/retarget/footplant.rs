//! Foot-plant enforcement after the transfer (paper §4.2, and beyond it).
//!
//! 1. Contacts are detected on the source, per foot and separately for heel (ankle) and toes:
//!    low (relative to that point's lowest height in the clip) and slow (relative to the leg
//!    length), cleaned of one-frame flickers ([`detect_contacts`], [`foot_contacts`]; they live in
//!    `contacts.rs`, beside this file, and are re-exported here).
//! 2. The target foot trajectory is warped from the source's,
//!    `p'(t + dt) = p'(t) + s_r (p_s(t + dt) − p_s(t))` (`s_r` horizontally the retargeter's
//!    stride scale, vertically its root scale), starting from the transferred pose at
//!    each touch-down; a planted point stands at that trajectory's mean over the plant,
//!    following it only up and down (a heel peeling off), or held still ([`Pins`]).
//! 3. Where heel and ball are both down the heel carries the plant until the ball takes over,
//!    then the ball alone (the foot pivots about it). Between plants the foot follows the
//!    transferred swing plus an offset that moves smoothly (smootherstep) from where the last
//!    plant left the foot to where the next one takes it, so it never races to catch up; at each
//!    edge of a plant the plant's own rate carries on for a moment, fading, so the foot leaves and
//!    reaches a plant from rest (its path has no corner there); before the first and after the
//!    last plant the offset eases out over a swing's length. The pelvis drop (where a planted leg
//!    cannot reach) is smoothed with a Gaussian over time; the floor lift starts softly.
//! 4. Every frame, planted or not, a closed-form two-bone IK ([`super::ik::solve_analytic`])
//!    moves hip and knee: the knee bends about its own hinge (learned from the transferred clip,
//!    carried by the thigh) and the reach is soft near full extension, so the knee never snaps
//!    straight or flips and the leg never switches between a solved and an unsolved pose. The
//!    foot keeps its world orientation, and neither heel nor toes go below the floor. A foot
//!    that hangs beside the leg (an IK-style rig's foot under the root) is first put where its
//!    shin carries it, and its shin is that rest offset.
//!
//! The damped, iterative Jacobian solve ([`super::ik::solve`]) that this step used before made
//! the knee jump from frame to frame where a leg nears full extension (its result depends on
//! where it starts and when it stops); the closed form is a continuous function of the goal and
//! the transferred pose.
//!
//! [`enforce_from`] runs these as named steps, in this order: `foot_tracks` (source and target
//! foot positions, after `place_detached`), per leg `leg_goals` (contacts, `warped_pins`, `toe_preference`, `hand_over`,
//! `plant_offsets`, `fill_swing`, `ankle_goals`), `pelvis_drop`, and `apply_plants` (the IK).

use glam::{Quat, Vec3};

pub use super::contacts::{detect_contacts, foot_contacts};
use super::{
    Retargeter,
    ik::{self, TwoBoneChain},
    with_ancestors, world_fk, world_fk_of,
};
use crate::{
    mapping::{JointMap, bone},
    math::Transform,
    motion::Clip,
    par::{self, Parallel, Serial},
    skeleton::Skeleton,
};

/// How long a plant takes to blend in and out, and one pin to hand over to the other, seconds: a
/// time, not a count of frames, so a 120 Hz take blends as smoothly as a 30 Hz one.
const BLEND_SECONDS: f32 = 0.1;

/// [`BLEND_SECONDS`] in frames of `period` seconds (at least one).
fn blend_frames(period: f32) -> usize {
    ((BLEND_SECONDS / period.max(1e-6)).round() as usize).max(1)
}

/// About the length of a walking step's swing: the time over which a foot eases back to the
/// transferred path after the last plant of a clip (and into the first).
const SWING_SECONDS: f32 = 0.3;

/// How long a foot keeps its plant's rate as it lifts off (and takes on the next plant's before
/// it touches down), seconds, in motion made here ([`Pins::Held`]).
const RATE_SECONDS: f32 = 0.05;

/// How long a foot keeps a transferred plant's rate as it lifts off, seconds (within half the
/// swing): about a quarter of a step, so the knee does not race where the leg leaves the floor.
const LIFT_SECONDS: f32 = 0.25;

/// How long a transferred foot takes on the next plant's rate before it touches down, seconds.
const APPROACH_SECONDS: f32 = 0.25;

/// The standard deviation of the Gaussian that smooths the ankle offsets and the pelvis drop over
/// time, seconds: long enough to round the corners where plants start and end, short beside a
/// step.
const SMOOTH_SECONDS: f32 = 0.05;

/// One leg of the target (and the matching source joints).
struct Leg {
    src_ankle: usize,
    src_toe: Option<usize>,
    hip: usize,
    knee: usize,
    ankle: usize,
    toe: Option<usize>,
    /// Where the ankle sits in the knee's frame (metres) when it hangs elsewhere than under the
    /// knee (an IK-style foot under the root): the shin, which lowering the hips would otherwise
    /// stretch or shrink.
    shin: Option<Vec3>,
}

fn legs(rt: &Retargeter, src_map: &JointMap, tgt_map: &JointMap) -> Vec<Leg> {
    let mut out = Vec::new();
    for side in ["left", "right"] {
        let s = |b: &str| bone(&format!("{side}{b}")).and_then(|b| src_map.get(b));
        let t = |b: &str| bone(&format!("{side}{b}")).and_then(|b| tgt_map.get(b));
        if let (Some(src_ankle), Some(hip), Some(knee), Some(ankle)) =
            (s("Foot"), t("UpperLeg"), t("LowerLeg"), t("Foot"))
        {
            let shin = rt.detached.iter().find(|d| d.joint == ankle && d.anchor == knee).map(|d| d.offset);
            out.push(Leg { src_ankle, src_toe: s("Toes"), hip, knee, ankle, toe: t("Toes"), shin });
        }
    }
    out
}

/// Smooth weight 0..1 of frame `f` for a set of pinned frames: 1 inside, easing to 0 over
/// `blend` frames outside.
fn weight(pinned: &[Option<Vec3>], f: usize, blend: usize) -> (f32, Option<Vec3>) {
    if let Some(p) = pinned[f] {
        return (1.0, Some(p));
    }
    let mut best: (f32, Option<Vec3>) = (0.0, None);
    for d in 1..=blend {
        for g in [f.checked_sub(d), f.checked_add(d).filter(|&x| x < pinned.len())].into_iter().flatten() {
            if let Some(p) = pinned[g] {
                let w = crate::math::smoothstep(1.0 - d as f32 / (blend + 1) as f32);
                if w > best.0 {
                    best = (w, Some(p));
                }
            }
        }
    }
    best
}

/// How plants treat the motion they fix.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pins {
    /// A transfer, whose source is the truth: a planted point stands where the warped source
    /// trajectory (paper §4.2) puts it on average over the plant and follows that trajectory up
    /// and down (a heel that peels off rises as the source's does, so it does not leave the floor
    /// all at once), and at lift-off and touch-down the foot keeps the plant's rate for
    /// [`LIFT_SECONDS`] and [`APPROACH_SECONDS`], so it leaves and reaches the floor gently.
    Warped,
    /// Motion made here (a walk blended from clips) that the plants clean up: every planted point
    /// held still, the plant's rate kept for only [`RATE_SECONDS`] at its edges (the walk is
    /// judged by the same contact test as its clips, which counts a slow lift-off as a sliding
    /// contact).
    Held,
}

/// Enforces foot plants in place on the transferred target poses (one per source frame).
pub fn enforce(
    rt: &Retargeter,
    source: &Skeleton,
    clip: &Clip,
    target: &Skeleton,
    src_map: &JointMap,
    tgt_map: &JointMap,
    poses: &mut [Vec<Transform>],
) {
    enforce_from(rt, source, clip, 0, target, src_map, tgt_map, poses);
}

/// [`enforce`] with every plant held where it touched down ([`Pins::Held`]).
pub fn enforce_held(
    rt: &Retargeter,
    source: &Skeleton,
    clip: &Clip,
    target: &Skeleton,
    src_map: &JointMap,
    tgt_map: &JointMap,
    poses: &mut [Vec<Transform>],
) {
    enforce_pins(&Serial, rt, (source, clip, 0), target, (src_map, tgt_map), poses, Pins::Held);
}

/// [`enforce`] on a window of the clip: `poses[i]` is the transfer of source frame `first + i`.
///
/// The steps: the source and target foot tracks over the window (`foot_tracks`); per leg, the
/// ankle goals from the plants (`leg_goals`); the pelvis drop where a planted leg cannot reach
/// its goal (`pelvis_drop`); then, frame by frame, the drop and the leg IK (`apply_plants`).
#[allow(clippy::too_many_arguments)]
pub fn enforce_from(
    rt: &Retargeter,
    source: &Skeleton,
    clip: &Clip,
    first: usize,
    target: &Skeleton,
    src_map: &JointMap,
    tgt_map: &JointMap,
    poses: &mut [Vec<Transform>],
) {
    enforce_on(&Serial, rt, (source, clip, first), target, (src_map, tgt_map), poses);
}

/// [`enforce_from`] with its per-frame steps (the foot tracks and the IK) run as pieces of `par`;
/// the poses are the same.
pub fn enforce_on(
    par: &dyn Parallel,
    rt: &Retargeter,
    (source, clip, first): (&Skeleton, &Clip, usize),
    target: &Skeleton,
    (src_map, tgt_map): (&JointMap, &JointMap),
    poses: &mut [Vec<Transform>],
) {
    enforce_pins(par, rt, (source, clip, first), target, (src_map, tgt_map), poses, Pins::Warped);
}

/// Frames per piece of a transfer's per-frame steps (the bake's, the foot plants') worth
/// handing to another thread.
pub(super) const FRAMES_PER_PIECE: usize = 128;

/// The steps of [`enforce_from`], with plants that follow `pins`.
fn enforce_pins(
    par: &dyn Parallel,
    rt: &Retargeter,
    (source, clip, first): (&Skeleton, &Clip, usize),
    target: &Skeleton,
    (src_map, tgt_map): (&JointMap, &JointMap),
    poses: &mut [Vec<Transform>],
    pins: Pins,
) {
    let frames = poses.len();
    let legs = legs(rt, src_map, tgt_map);
    if frames == 0 || legs.is_empty() {
        return;
    }
    let (floor, _, _) = rt.target_world();
    place_detached_on(par, rt, target, poses);
    // Only the legs' joints and their ancestors are posed in the steps below.
    let joints = FkJoints::of(source, target, &legs);
    let tracks = foot_tracks(par, rt, (source, clip, first), target, (&legs, &joints), poses);
    // Rest heights of the target ankle and toes above the floor: the lowest they may go.
    let rest_ankle_h: Vec<f32> = legs.iter().map(|l| rt.tgt.rest_pos[l.ankle].y - floor).collect();
    let rest_toe_h: Vec<f32> = legs.iter().map(|l| l.toe.map_or(0.0, |t| rt.tgt.rest_pos[t].y - floor)).collect();

    // Per leg and frame: the ankle goal, where it differs from the transferred pose.
    let mut goals: Vec<Vec<Vec3>> = Vec::with_capacity(legs.len());
    let mut planted: Vec<Vec<bool>> = Vec::with_capacity(legs.len());
    for (k, track) in tracks.iter().enumerate() {
        let (g, p) = leg_goals(rt, (clip.frame_period(), pins), track, floor, rest_ankle_h[k], rest_toe_h[k]);
        goals.push(g);
        planted.push(p);
    }
    let smooth = pelvis_drop(&legs, &tracks, &goals, &planted, frames, clip.frame_period());
    let hinges: Vec<Vec3> = tracks.iter().map(|t| t.hinge.normalize_or_zero()).collect();
    par::for_runs_mut(par, poses, FRAMES_PER_PIECE, &|first, run| {
        apply_plants(rt, target, (&legs, &joints.target), (&goals, &hinges, &smooth), first, run);
    });
}

/// Puts every joint that hangs elsewhere than under its bone's parent (an IK-style rig's feet
/// under the root) where that parent carries it, as the retargeter's transfer does: poses made
/// otherwise (a walk blended from clips, whose hips travel while the root stays) would leave such
/// a foot behind, and the leg's IK would reach for it.
pub(crate) fn place_detached(rt: &Retargeter, target: &Skeleton, poses: &mut [Vec<Transform>]) {
    place_detached_on(&Serial, rt, target, poses);
}

/// [`place_detached`], its frames run as pieces of `par`.
fn place_detached_on(par: &dyn Parallel, rt: &Retargeter, target: &Skeleton, poses: &mut [Vec<Transform>]) {
    if rt.detached.is_empty() {
        return;
    }
    par::for_runs_mut(par, poses, FRAMES_PER_PIECE, &|_, run| place_detached_run(rt, target, run));
}

/// [`place_detached`] on one run of frames.
fn place_detached_run(rt: &Retargeter, target: &Skeleton, poses: &mut [Vec<Transform>]) {
    let mut fk = WorldPose::new(target.len());
    let fk = &mut fk;
    let (_, t_rot, t_scale) = rt.target_world();
    for pose in poses.iter_mut() {
        world_fk(target, pose, t_rot, t_scale, &mut fk.rot, &mut fk.pos, &mut fk.scale);
        for d in &rt.detached {
            if d.joint >= pose.len() || d.anchor >= pose.len() {
                continue;
            }
            let want = fk.pos[d.anchor] + fk.rot[d.anchor] * d.offset;
            let (pos, rot, scale) = match target.parent(d.joint) {
                Some(p) => (fk.pos[p], fk.rot[p], fk.scale[p]),
                None => (Vec3::ZERO, t_rot, t_scale),
            };
            pose[d.joint].translation = rot.inverse() * (want - pos) / scale.max(1e-12);
        }
    }
}

/// World rotations, positions and scales of one pose (the outputs of [`world_fk`]), one entry
/// per joint, reused from frame to frame.
struct WorldPose {
    rot: Vec<Quat>,
    pos: Vec<Vec3>,
    scale: Vec<f32>,
}

impl WorldPose {
    fn new(n: usize) -> Self {
        Self { rot: vec![Quat::IDENTITY; n], pos: vec![Vec3::ZERO; n], scale: vec![1.0; n] }
    }

    fn outputs(&mut self) -> (&mut [Quat], &mut [Vec3], &mut [f32]) {
        (&mut self.rot, &mut self.pos, &mut self.scale)
    }
}

/// The joints the foot tracks and the IK pose: the legs' and their ancestors (increasing).
struct FkJoints {
    source: Vec<usize>,
    /// `source` as a mask over the source's joints (which tracks to sample).
    source_mask: Vec<bool>,
    target: Vec<usize>,
}

impl FkJoints {
    fn of(source: &Skeleton, target: &Skeleton, legs: &[Leg]) -> Self {
        let source_joints = with_ancestors(source, legs.iter().flat_map(|l| [Some(l.src_ankle), l.src_toe]).flatten());
        let mut source_mask = vec![false; source.len()];
        for &j in &source_joints {
            source_mask[j] = true;
        }
        let target = with_ancestors(
            target,
            legs.iter().flat_map(|l| [Some(l.hip), Some(l.knee), Some(l.ankle), l.toe]).flatten(),
        );
        Self { source: source_joints, source_mask, target }
    }
}

/// One leg's world positions (metres) per frame: `src` the source heel (ankle) and toes, `tgt`
/// the target ankle and toes, `hip` the target hip. Without a toe joint the toes are the ankle.
struct LegTrack {
    src: [Vec<Vec3>; 2],
    tgt: [Vec<Vec3>; 2],
    hip: Vec<Vec3>,
    /// The knee's bend axis in the thigh's frame, from the transferred clip: the sum over frames
    /// of thigh × shin, so the frames that bend most decide it (zero if the knee never bends).
    hinge: Vec3,
    /// Each frame's thigh × shin in the thigh's frame, whose sum is `hinge`.
    bend: Vec<Vec3>,
    /// The leg's reach (thigh + shin) per frame in the transferred pose (a foot that hangs beside
    /// the leg is placed where the shin carries it, not at its rest).
    reach: Vec<f32>,
}

/// The source and target tracks of every leg over the window: the source sampled at frames
/// `first..`, the target from the transferred `poses`; runs of frames as pieces of `par`, joined.
fn foot_tracks(
    par: &dyn Parallel,
    rt: &Retargeter,
    (source, clip, first): (&Skeleton, &Clip, usize),
    target: &Skeleton,
    (legs, joints): (&[Leg], &FkJoints),
    poses: &[Vec<Transform>],
) -> Vec<LegTrack> {
    let runs = par::map_ranges(par, poses.len(), FRAMES_PER_PIECE, &|range| {
        let start = range.start;
        foot_tracks_run(rt, (source, clip, first + start), target, (legs, joints), &poses[range])
    });
    let mut runs = runs.into_iter();
    let mut tracks = runs.next().unwrap_or_default();
    for run in runs {
        for (track, more) in tracks.iter_mut().zip(run) {
            for (a, b) in track.src.iter_mut().chain(track.tgt.iter_mut()).zip(more.src.into_iter().chain(more.tgt)) {
                a.extend(b);
            }
            track.hip.extend(more.hip);
            track.bend.extend(more.bend);
            track.reach.extend(more.reach);
        }
    }
    // Summed in frame order, so the hinge does not depend on how the frames were cut.
    for track in &mut tracks {
        track.hinge = track.bend.iter().sum();
    }
    tracks
}

/// [`foot_tracks`] over one run of frames, `poses[i]` the transfer of source frame `first + i`.
fn foot_tracks_run(
    rt: &Retargeter,
    (source, clip, first): (&Skeleton, &Clip, usize),
    target: &Skeleton,
    (legs, joints): (&[Leg], &FkJoints),
    poses: &[Vec<Transform>],
) -> Vec<LegTrack> {
    let frames = poses.len();
    let (_, s_rot, s_scale) = rt.source_world();
    let (_, t_rot, t_scale) = rt.target_world();
    let mut src_fk = WorldPose::new(source.len());
    let mut fk = WorldPose::new(target.len());
    let mut local = source.rest_local().to_vec();
    let mut tracks: Vec<LegTrack> = legs
        .iter()
        .map(|_| LegTrack {
            src: [Vec::with_capacity(frames), Vec::with_capacity(frames)],
            tgt: [Vec::with_capacity(frames), Vec::with_capacity(frames)],
            hip: Vec::with_capacity(frames),
            hinge: Vec3::ZERO,
            bend: Vec::with_capacity(frames),
            reach: Vec::with_capacity(frames),
        })
        .collect();
    for (f, pose) in poses.iter().enumerate() {
        clip.sample_only(clip.frame_time(first + f), &joints.source_mask, &mut local);
        world_fk_of(source, &local, (s_rot, s_scale), &joints.source, src_fk.outputs());
        world_fk_of(target, pose, (t_rot, t_scale), &joints.target, fk.outputs());
        let (spos, tpos) = (&src_fk.pos, &fk.pos);
        for (leg, track) in legs.iter().zip(tracks.iter_mut()) {
            track.src[0].push(spos[leg.src_ankle]);
            track.src[1].push(leg.src_toe.map_or(spos[leg.src_ankle], |t| spos[t]));
            track.tgt[0].push(tpos[leg.ankle]);
            track.tgt[1].push(leg.toe.map_or(tpos[leg.ankle], |t| tpos[t]));
            track.hip.push(tpos[leg.hip]);
            let bend = (tpos[leg.knee] - tpos[leg.hip]).cross(tpos[leg.ankle] - tpos[leg.knee]);
            track.bend.push(fk.rot[leg.hip].inverse() * bend);
            let reach = tpos[leg.knee].distance(tpos[leg.hip]) + tpos[leg.ankle].distance(tpos[leg.knee]);
            track.reach.push(reach);
        }
    }
    tracks
}

/// One leg's ankle goal per frame (`None` where the transferred pose stands) and whether the
/// frame is planted: contacts on the source, pins warped from it, the heel-to-ball hand-over,
/// the planted offsets, the swing between plants and the floor. `period` is the frame time,
/// `pins` what a plant follows, `rest_ankle_h` and `rest_toe_h` the target's rest heights above
/// the `floor`.
fn leg_goals(
    rt: &Retargeter,
    (period, pins): (f32, Pins),
    track: &LegTrack,
    floor: f32,
    rest_ankle_h: f32,
    rest_toe_h: f32,
) -> (Vec<Vec3>, Vec<bool>) {
    let src_size = rt.src.leg_length;
    let blend = blend_frames(period);
    let [heel, toes] = foot_contacts(&track.src[0], &track.src[1], src_size, period);
    // Pins: the warped trajectory from each touch-down, held exactly while planted.
    let mut heel_pin = warped_pins(rt, pins, &heel, (&track.src[0], &track.tgt[0]), floor, rest_ankle_h * 0.7);
    let mut toe_pin = warped_pins(rt, pins, &toes, (&track.src[1], &track.tgt[1]), floor, rest_toe_h.min(0.0));
    let toe_pref = toe_preference(&track.src[0], &track.src[1], src_size, &toe_pin);
    let toe_carries = hand_over(&mut heel_pin, &mut toe_pin, &toe_pref, &track.tgt, blend);
    let offset = plant_offsets(&heel_pin, &toe_pin, &toe_pref, &toe_carries, &track.tgt, blend);
    let planted: Vec<bool> = offset.iter().map(Option::is_some).collect();
    // Before the first and after the last plant the offset eases out over about a swing's
    // length, so the clip's last lift-off moves like the others instead of hurrying back to
    // the transferred path.
    let span = ((SWING_SECONDS / period).round() as usize).max(blend + 1);
    let (lift, approach) = match pins {
        Pins::Warped => (LIFT_SECONDS, APPROACH_SECONDS),
        Pins::Held => (RATE_SECONDS, RATE_SECONDS),
    };
    let offset = fill_swing(&offset, span, (lift / period, approach / period));
    (ankle_goals(&offset, &track.tgt, floor, rest_ankle_h, rt.tgt.leg_length), planted)
}

/// Pins of one point (heel or toes) per frame from its contact `flags`: over each plant the
/// warped trajectory from the touch-down, `p'(t) = p'(t0) + s_r (p_s(t) - p_s(t0))`, averaged and
/// held (horizontally only for [`Pins::Warped`], which follows it up and down), at least `min_h`
/// above the `floor`.
/// `src` and `tgt` are the point's source and transferred target positions.
fn warped_pins(
    rt: &Retargeter,
    pins: Pins,
    flags: &[bool],
    (src, tgt): (&[Vec3], &[Vec3]),
    floor: f32,
    min_h: f32,
) -> Vec<Option<Vec3>> {
    let frames = src.len();
    let mut out: Vec<Option<Vec3>> = vec![None; frames];
    let mut f = 0;
    while f < frames {
        if !flags[f] {
            f += 1;
            continue;
        }
        let start = f;
        while f < frames && flags[f] {
            f += 1;
        }
        let warped = |g: usize| tgt[start] + rt.scale_travel(src[g] - src[start]);
        let held = (start..f).map(warped).sum::<Vec3>() / (f - start) as f32;
        for (g, p) in out.iter_mut().enumerate().take(f).skip(start) {
            let mut pin = match pins {
                Pins::Held => held,
                // Held where it stands on the floor, following the source up and down (a heel
                // that rises as it peels off rises the same).
                Pins::Warped => Vec3::new(held.x, warped(g).y, held.z),
            };
            pin.y = pin.y.max(floor + min_h);
            *p = Some(pin);
        }
    }
    out
}

/// Per frame, 0..1, how much the ball rather than the heel should carry the plant: the heel's
/// source speed over the ball's, smoothed over five frames, and never falling within a toe plant
/// once the ball has taken over. `src_heel` and `src_toe` are the source tracks, `src_size` the
/// source leg length.
fn toe_preference(src_heel: &[Vec3], src_toe: &[Vec3], src_size: f32, toe_pin: &[Option<Vec3>]) -> Vec<f32> {
    let frames = src_heel.len();
    // Where heel and toes are both down, the one that moves less in the source carries the
    // plant: the heel while the foot rolls onto it, the ball while the heel peels off (a
    // pinned heel under a pitching foot would drag the toes). Smoothed so it never pops.
    let speed = |pts: &[Vec3], f: usize| {
        let (a, b) = (f.saturating_sub(1), (f + 1).min(frames - 1));
        pts[b].distance(pts[a]) / (b - a).max(1) as f32
    };
    let raw_pref: Vec<f32> = (0..frames)
        .map(|f| {
            let (vh, vt) = (speed(src_heel, f), speed(src_toe, f));
            (((vh - vt) / (vh + vt + 1e-4 * src_size)) * 2.0).clamp(0.0, 1.0)
        })
        .collect();
    let mut toe_pref: Vec<f32> = (0..frames)
        .map(|f| {
            let w = &raw_pref[f.saturating_sub(2)..(f + 3).min(frames)];
            w.iter().sum::<f32>() / w.len() as f32
        })
        .collect();
    // Once the ball has taken over within a toe plant, the heel has left the ground: it
    // does not take the plant back when it slows down at the top of its peel.
    let mut run = 0.0f32;
    for f in 0..frames {
        run = if toe_pin[f].is_some() { run.max(toe_pref[f]) } else { 0.0 };
        toe_pref[f] = run;
    }
    toe_pref
}

/// The hand-over from heel to ball within each toe plant that overlaps a heel plant: the toe
/// pin re-anchored where the heel-pinned foot puts the ball, the heel pin cleared from the
/// hand-over on. Where the ball came down first (by more than `blend` frames) it is the heel's
/// plant that is re-anchored, to where the ball-pinned foot puts the heel as it comes down: a
/// planted point is never moved. Returns, per frame, whether the ball alone carries the plant. `tgt` are the
/// target ankle and toe tracks.
fn hand_over(
    heel_pin: &mut [Option<Vec3>],
    toe_pin: &mut [Option<Vec3>],
    toe_pref: &[f32],
    tgt: &[Vec<Vec3>; 2],
    blend: usize,
) -> Vec<bool> {
    let frames = toe_pin.len();
    // A toe plant that overlaps a heel plant continues it: the ball is held where the
    // heel-pinned foot put it when the ball takes over, so the hand-over never moves the foot.
    // From the hand-over on the ball alone carries the plant (the foot pivots about it); a
    // blend of the two pins would hold neither.
    let mut toe_carries = vec![false; frames];
    let mut f = 0;
    while f < frames {
        if toe_pin[f].is_none() {
            f += 1;
            continue;
        }
        let start = f;
        while f < frames && toe_pin[f].is_some() {
            f += 1;
        }
        let overlap: Vec<usize> = (start..f).filter(|&g| heel_pin[g].is_some()).collect();
        let Some(&last) = overlap.last() else { continue };
        // The ball is anchored on the last frame before it takes over (the foot is still as
        // the heel plant holds it), so the hand-over starts without a jump.
        let first_toe = overlap.iter().copied().find(|&g| toe_pref[g] >= 0.5).unwrap_or(last);
        let switch = overlap.iter().copied().rev().find(|&g| g < first_toe).unwrap_or(first_toe);
        let heel_down = overlap[0];
        if heel_down > start + blend {
            // The ball came down first (a toe strike, a shuffle) and has carried the foot since:
            // the heel's plant is anchored where the ball-pinned foot puts the heel as it comes
            // down, and the ball stays where it is.
            if let (Some(hp), Some(tp)) = (heel_pin[heel_down], toe_pin[heel_down]) {
                let shift = tp - (tgt[1][heel_down] - tgt[0][heel_down]) - hp;
                let mut g = heel_down;
                while g < frames && heel_pin[g].is_some() {
                    heel_pin[g] = heel_pin[g].map(|p| p + shift);
                    g += 1;
                }
            }
        } else if let (Some(hp), Some(tp)) = (heel_pin[switch], toe_pin[switch]) {
            let shift = hp + (tgt[1][switch] - tgt[0][switch]) - tp;
            for p in toe_pin.iter_mut().take(f).skip(start) {
                *p = p.map(|p| p + shift);
            }
        }
        // From the hand-over on, the heel is off the ground for the rest of its plant.
        if (switch..f).any(|g| toe_pref[g] >= 0.5) {
            let mut g = switch + 1;
            while g < frames && heel_pin[g].is_some() {
                heel_pin[g] = None;
                g += 1;
            }
            for c in toe_carries.iter_mut().take((f + blend).min(frames)).skip(switch + 1) {
                *c = true;
            }
        }
    }
    toe_carries
}

/// Per planted frame (a heel or toe pin), the offset from the transferred ankle to its goal: the
/// heel pin, or the toe pin carried back to the ankle along the foot, whichever carries the plant
/// (`toe_pref`, `toe_carries`), blended in and out over `blend` frames. `None` on the other
/// frames. `tgt` are the target ankle and toe tracks.
fn plant_offsets(
    heel_pin: &[Option<Vec3>],
    toe_pin: &[Option<Vec3>],
    toe_pref: &[f32],
    toe_carries: &[bool],
    tgt: &[Vec<Vec3>; 2],
    blend: usize,
) -> Vec<Option<Vec3>> {
    let frames = toe_pin.len();
    // Planted frames: the goal from the pins.
    let mut offset: Vec<Option<Vec3>> = vec![None; frames];
    for (f, off) in offset.iter_mut().enumerate() {
        if heel_pin[f].is_none() && toe_pin[f].is_none() {
            continue;
        }
        let ankle = tgt[0][f];
        let toe = tgt[1][f];
        let (wh, ph) = weight(heel_pin, f, blend);
        let (wt, pt) = weight(toe_pin, f, blend);
        // Goal for the ankle: the heel pin, or the toe pin carried back to the ankle along
        // the foot as it is oriented in the transferred pose.
        let from_heel = ph.map(|p| ankle.lerp(p, wh));
        let from_toe = pt.map(|p| ankle.lerp(p - (toe - ankle), wt));
        let goal = match (from_heel, from_toe) {
            (_, Some(t)) if toe_carries[f] => t,
            (Some(h), Some(t)) => {
                // One of the two holds, the one that moves less in the source (a blend of
                // two pins holds neither once the foot turns, as it does in a turn); the
                // ball takes over as the heel's plant fades out.
                let a = if toe_pref[f] >= 0.5 { wt } else { (wt - wh).max(0.0) };
                h.lerp(t, (a / wt.max(1e-6)).clamp(0.0, 1.0))
            }
            (Some(h), None) => h,
            (None, Some(t)) => t,
            (None, None) => ankle,
        };
        *off = Some(goal - ankle);
    }
    offset
}

/// The offset of every frame: the planted ones as they are, the swing frames between (those
/// without an offset) filled so the foot follows the transferred trajectory warped by an offset
/// that moves from where the last plant left the foot to where the next one takes it
/// (smootherstep: no jump in rate or acceleration of its own), and eases out over `span` frames
/// before the first and after the last plant.
///
/// While planted, the offset cancels the transferred ankle's motion (the goal stands still); at
/// each edge of a plant the fill also carries the plant's rate on for about `rate_len` frames,
/// fading, so the foot leaves a plant from rest and comes to rest as it touches down: its path
/// has no corner at lift-off or touch-down.
fn fill_swing(offset: &[Option<Vec3>], span: usize, (rate_len, approach_len): (f32, f32)) -> Vec<Vec3> {
    let frames = offset.len();
    let at = |f: Option<usize>| f.and_then(|f| offset.get(f).copied().flatten());
    // Value and rate (per frame) of the planted offsets at frame `f`, looking back (`dir` = -1,
    // the end of a plant) or ahead (+1, the start of one).
    let state = |f: usize, dir: isize| {
        let p0 = at(Some(f)).unwrap_or_default();
        let rate = at(f.checked_add_signed(dir)).map_or(Vec3::ZERO, |p1| (p1 - p0) * dir as f32);
        (p0, rate)
    };
    let mut out: Vec<Vec3> = offset.iter().map(|o| o.unwrap_or_default()).collect();
    let mut fill = |a: f32, sa: (Vec3, Vec3), b: f32, sb: (Vec3, Vec3), from: usize, to: usize| {
        let len = (b - a).max(1.0);
        let tau = rate_len.min(len * 0.5).max(1.0);
        let tau_b = approach_len.min(len * 0.5).max(1.0);
        for (g, o) in out.iter_mut().enumerate().take(to.min(frames)).skip(from) {
            let t = g as f32;
            *o = sa.0.lerp(sb.0, smootherstep((t - a) / len)) + sa.1 * (tau * rate_ease((t - a) / tau))
                - sb.1 * (tau_b * rate_ease((b - t) / tau_b));
        }
    };
    let rest = (Vec3::ZERO, Vec3::ZERO);
    let mut prev: Option<usize> = None;
    let mut f = 0;
    while f < frames {
        if offset[f].is_some() {
            prev = Some(f);
            f += 1;
            continue;
        }
        let next = (f..frames).find(|&g| offset[g].is_some());
        let end = next.unwrap_or(frames);
        match (prev, next) {
            (Some(a), Some(b)) => fill(a as f32, state(a, -1), b as f32, state(b, 1), f, end),
            // After the last plant and before the first: to and from rest, a span away.
            (Some(a), None) => fill(a as f32, state(a, -1), (a + span) as f32, rest, f, end),
            (None, Some(b)) => fill(b as f32 - span as f32, rest, b as f32, state(b, 1), f, end),
            (None, None) => {}
        }
        f = end;
    }
    out
}

/// The smootherstep ease 0..1 (zero rate and acceleration at both ends).
fn smootherstep(s: f32) -> f32 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (s * (6.0 * s - 15.0) + 10.0)
}

/// A bump that starts at 0 with slope 1 and has faded out, flat, by `x` = 1: added at a plant's
/// edge with the plant's rate, it carries the plant's motion into the swing for a moment.
fn rate_ease(x: f32) -> f32 {
    if (0.0..1.0).contains(&x) { x * (1.0 - x).powi(3) } else { 0.0 }
}

/// The ankle goal per frame: the transferred ankle plus its offset, lifted so neither heel nor
/// toes go below the floor; `None` where it does not move the ankle.
fn ankle_goals(offset: &[Vec3], tgt: &[Vec<Vec3>; 2], floor: f32, rest_ankle_h: f32, size: f32) -> Vec<Vec3> {
    let mut goals = vec![Vec3::ZERO; offset.len()];
    for (f, off) in offset.iter().enumerate() {
        let ankle = tgt[0][f];
        let toe = tgt[1][f];
        let mut goal = ankle + *off;
        // Never below the floor: neither heel nor toes; the lift starts softly (over a hundredth
        // of the leg), so the foot does not jerk where it begins.
        let toe_goal = goal + (toe - ankle);
        let need = (floor + rest_ankle_h * 0.5 - goal.y).max(floor - toe_goal.y);
        let lift = crate::math::soft_ramp(need, size * 0.01);
        goal.y += lift;
        goals[f] = goal;
    }
    goals
}

/// The pelvis drop per frame (world metres, smoothed over time so it never pops) where a
/// planted leg cannot reach its goal, as an animator would bend the other knee.
fn pelvis_drop(
    legs: &[Leg],
    tracks: &[LegTrack],
    goals: &[Vec<Vec3>],
    planted: &[Vec<bool>],
    frames: usize,
    period: f32,
) -> Vec<f32> {
    // Reach: where a planted leg cannot reach its goal, the pelvis comes down just enough
    // (smoothed over time so it never pops), as an animator would bend the other knee.
    // The IK places the ankle exactly within the soft reach; the pelvis keeps planted goals there.

    let mut drop = vec![0.0f32; frames];

    for (f, d) in drop.iter_mut().enumerate() {
        for k in 0..legs.len() {
            if !planted[k][f] {
                continue;
            }
            let g = goals[k][f];
            let h = tracks[k].hip[f];
            let flat = Vec3::new(h.x - g.x, 0.0, h.z - g.z).length();
            let v = h.y - g.y;
            let reach = tracks[k].reach[f] * ik::SOFT_REACH;
            if flat < reach && (flat * flat + v * v).sqrt() > reach {
                *d = d.max(v - (reach * reach - flat * flat).sqrt());
            }
        }
    }
    // Each frame's need held over the Gaussian's reach on either side, then smoothed: the result
    // is never below what a frame needs, and has no corner.
    let sigma = (SMOOTH_SECONDS / period).max(blend_frames(period) as f32);
    let window = (sigma * 3.0).ceil() as usize;
    let peak: Vec<f32> = (0..frames)
        .map(|f| drop[f.saturating_sub(window)..(f + window + 1).min(frames)].iter().copied().fold(0.0, f32::max))
        .collect();
    crate::math::gaussian_smooth(&peak, sigma)
}

/// Lowers the hips by the pelvis drop and solves each leg toward its goal, frame by frame; `fk`
/// holds the target's world pose buffers, `hinges` each knee's bend axis in its thigh's frame.
#[allow(clippy::too_many_arguments)]
fn apply_plants(
    rt: &Retargeter,
    target: &Skeleton,
    (legs, joints): (&[Leg], &[usize]),
    (goals, hinges, smooth): (&[Vec<Vec3>], &[Vec3], &[f32]),
    first: usize,
    poses: &mut [Vec<Transform>],
) {
    let (_, t_rot, t_scale) = rt.target_world();
    let hips = rt.tgt_hips;
    let fk = &mut WorldPose::new(target.len());
    for (i, pose) in poses.iter_mut().enumerate() {
        let f = first + i;
        if smooth[f] > 0.0 {
            let down_world = Vec3::new(0.0, -smooth[f], 0.0);
            let down_model = (t_rot.inverse() * down_world) / t_scale;
            let down_local = rt.hips_parent_inv.transform_vector3(down_model);
            pose[hips].translation += down_local;
        }
        // Every frame is solved, planted or not, so the leg never switches between the
        // transferred pose and a solved one. One forward pass serves both legs: each leg's IK
        // changes only its own subtree.
        world_fk_of(target, pose, (t_rot, t_scale), joints, fk.outputs());
        for (k, leg) in legs.iter().enumerate() {
            apply_ik(rt, target, pose, leg, goals[k][f], hinges[k], t_rot, fk);
        }
    }
}

/// Solves one leg toward `goal`; `fk` holds the pose's world rotations and positions.
#[allow(clippy::too_many_arguments)]
fn apply_ik(
    rt: &Retargeter,
    target: &Skeleton,
    pose: &mut [Transform],
    leg: &Leg,
    goal: Vec3,
    hinge: Vec3,
    t_rot: Quat,
    fk: &WorldPose,
) {
    let (rot, pos) = (&fk.rot, &fk.pos);
    let (hip, knee, ankle) = (leg.hip, leg.knee, leg.ankle);
    let (parent_rot, parent_pos, pelvis_left) = match target.parent(hip) {
        Some(p) => (rot[p], pos[p], rot[p] * (rt.tgt.rest_world[p].inverse() * Vec3::X)),
        None => (t_rot, Vec3::ZERO, Vec3::X),
    };
    // The knee's hinge as the transferred thigh carries it (else the pelvis's left).
    let hinge = if hinge == Vec3::ZERO { pelvis_left } else { rot[hip] * hinge };
    // Fold any joints between hip, knee and ankle (twist joints) into rigid offsets, in world units.
    let chain = TwoBoneChain {
        parent_rot,
        parent_pos,
        parent_scale: 1.0,
        translations: [
            parent_rot.inverse() * (pos[hip] - parent_pos),
            rot[hip].inverse() * (pos[knee] - pos[hip]),
            leg.shin.unwrap_or_else(|| rot[knee].inverse() * (pos[ankle] - pos[knee])),
        ],
        scales: [1.0, 1.0],
    };
    let start = [(parent_rot.inverse() * rot[hip]).normalize(), (rot[hip].inverse() * rot[knee]).normalize()];
    let sol = ik::solve_analytic(&chain, start, goal, hinge);
    let new_hip_world = (parent_rot * sol.rotations[0]).normalize();
    let new_knee_world = (new_hip_world * sol.rotations[1]).normalize();
    // Write back: joints between keep their locals (rigid relative to the hip / knee).
    pose[hip].rotation = sol.rotations[0];
    let knee_parent = target.parent(knee).unwrap_or(hip);
    let knee_parent_world = new_hip_world * (rot[hip].inverse() * rot[knee_parent]);
    pose[knee].rotation = (knee_parent_world.inverse() * new_knee_world).normalize();
    let ankle_parent = target.parent(ankle).unwrap_or(knee);
    if !std::iter::successors(Some(ankle), |&j| target.parent(j)).any(|j| j == knee) {
        // An IK-style foot hangs elsewhere (under the root): the legs' solve does not carry it,
        // so it moves to where the solved shin ends, its world orientation unchanged.
        let knee_pos = pos[hip] + new_hip_world * chain.translations[1];
        let ankle_pos = knee_pos + new_knee_world * chain.translations[2];
        let scale = fk.scale[ankle_parent].max(1e-12);
        pose[ankle].translation = rot[ankle_parent].inverse() * (ankle_pos - pos[ankle_parent]) / scale;
        return;
    }
    let ankle_parent_world = new_knee_world * (rot[knee].inverse() * rot[ankle_parent]);
    // The foot keeps its world orientation.
    pose[ankle].rotation = (ankle_parent_world.inverse() * rot[ankle]).normalize();
}
