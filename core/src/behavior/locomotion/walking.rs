//! The walker itself: a walk planned frame by frame (`plan`: speed profile, steering toward
//! each waypoint, stopping on the last), the step cycles blended along it ([`walk`]: by speed,
//! by turn rate, toward standing at the end, the phase advanced by the time warp), and the feet
//! planted on the result.

use glam::{Quat, Vec3};

use super::{
    LocomotionError,
    gait::Gait,
    heading_of,
    rig::{Fk, REFERENCE_LEG, Rig},
    wrap, yaw,
};
use crate::{
    mapping::JointMap,
    math::Transform,
    metrics,
    retarget::{self, footplant},
    skeleton::Skeleton,
};

/// Where and how to walk.
#[derive(Clone, Debug, PartialEq)]
pub struct Walk {
    /// World points (metres, the floor's height ignored) to pass, the last one to stop on.
    pub waypoints: Vec<Vec3>,
    /// Requested speed, m/s (clamped to the fastest clip).
    pub speed: f32,
    /// Frames per second of the result.
    pub fps: f32,
}

/// A walk performed.
#[derive(Clone, Debug)]
pub struct WalkResult {
    /// Local poses, one per frame, feet planted.
    pub poses: Vec<Vec<Transform>>,
    /// Where the hips came to rest (world, on the floor plane).
    pub end: Vec3,
    /// Final facing (yaw, radians from +Z).
    pub end_heading: f32,
    /// Horizontal distance from `end` to the last waypoint, metres.
    pub stop_error: f32,
    /// Foot slide of the walk, leg lengths per second.
    pub foot_slide: f32,
    /// Mean foot slide of the clips it blended, measured the same way.
    pub clips_foot_slide: f32,
    /// Names of the clips it blended.
    pub blended: Vec<String>,
    /// Frames at which each waypoint was reached (passed within 35 cm, or stopped on).
    pub reached: Vec<usize>,
}

/// Turn rate of the walker, radians per second.
const TURN_RATE: f32 = 2.0;
/// Sharpest turn, radians per metre walked.
const CURVATURE: f32 = 1.2;
/// Acceleration and braking, m/s².
const ACCELERATION: f32 = 1.2;
const BRAKING: f32 = 0.9;
/// Longest walk, seconds.
const MAX_SECONDS: f32 = 120.0;
/// The fastest stepping while slowing toward standing, relative to the slowest clip's cadence.
const MAX_CADENCE: f32 = 1.5;
/// A gait whose heel is down for more than this share of the cycle walks (the heel is down for
/// about half of a walk's cycle or more, the peel at its end not counted; for a third or less
/// of a jog's).
const WALK_DUTY: f32 = 0.4;
/// Width of the band of blend weights over which the walker changes between a walk and a jog.
const GAIT_CHANGE: f32 = 0.3;
/// Below this turn rate (radians per second) a clip walks straight.
const STRAIGHT: f32 = 0.15;
/// Most foot-plant passes over a walk.
const PLANT_PASSES: usize = 3;
/// Blend weights toward standing at which the slowest clip's remaining stride is measured.
const STAND_LEVELS: usize = 8;

/// The speed profile and path of a walk, without poses: hips ground positions, headings and
/// speeds per frame. Ends standing on the last waypoint (or at `MAX_SECONDS`).
fn plan(start: Vec3, heading: f32, walk: &Walk, top: f32, size: f32) -> (Vec<(Vec3, f32, f32)>, Vec<usize>) {
    let dt = 1.0 / walk.fps;
    // Distances, speeds and accelerations below are an adult's; `size` scales them to the
    // character (a doll or a giant walks the same way at its own scale).
    let (accel, braking, curvature) = (ACCELERATION * size, BRAKING * size, CURVATURE / size);
    let (mut p, mut theta, mut u) = (Vec3::new(start.x, 0.0, start.z), heading, 0.0f32);
    let mut k = 0;
    let mut out = vec![(p, theta, 0.0)];
    let mut reached = Vec::new();
    let mut still = 0;
    let max_frames = (MAX_SECONDS * walk.fps) as usize;
    while out.len() < max_frames && k < walk.waypoints.len() {
        let target = Vec3::new(walk.waypoints[k].x, 0.0, walk.waypoints[k].z);
        let last = k + 1 == walk.waypoints.len();
        let to = target - p;
        let d = to.length();
        if !last && d < 0.35 * size {
            reached.push(out.len() - 1);
            k += 1;
            continue;
        }
        let err = if d > 1e-4 * size { wrap(heading_of(to) - theta) } else { 0.0 };
        // Turns follow the steps: a bounded rate, and a bounded curvature (so a planted foot
        // never has to twist far under a slow step); on the spot only when stuck close by.
        let by_distance = curvature * u * dt;
        let near = 0.05 * size;
        let max_turn = if u < 0.05 * size && d > near { TURN_RATE * dt * 0.5 } else { by_distance.min(TURN_RATE * dt) };
        if d > near || !last {
            theta = wrap(theta + err.clamp(-max_turn, max_turn));
        }
        // Slower while turning, but walking on (an arc, not a turn on the spot) unless the
        // point is close.
        let along = err.cos().max(0.0);
        let mut want = top * if last && d < 0.5 * size { along } else { along.max(0.35) };
        if last {
            want = want.min((2.0 * braking * d).sqrt());
        }
        u = if want > u { (u + accel * dt).min(want) } else { want.max(u - 3.0 * braking * dt) };
        let step = if last { (u * dt).min(d) } else { u * dt };
        p += yaw(theta) * Vec3::Z * step;
        out.push((p, theta, u));
        if last && d < 0.005 * size {
            still += 1;
            if still as f32 > 0.6 * walk.fps {
                reached.push(out.len() - 1);
                break;
            }
        }
    }
    (out, reached)
}

/// Where the walk starts: the standing pose and its hips (world position, facing, and its
/// offset and rotation as a cycle's hips are stored: relative to the path and heading).
struct Stand<'p> {
    pose: &'p [Transform],
    pos: Vec3,
    heading: f32,
    offset: Vec3,
    rel: Quat,
}

impl<'p> Stand<'p> {
    /// The standing pose's hips.
    fn of(rig: &Rig, skeleton: &Skeleton, pose: &'p [Transform], fk: &mut Fk) -> Self {
        let (pos, rot) = rig.hips_world(skeleton, pose, fk);
        let heading = heading_of(rot * rig.hips_forward);
        let offset = Vec3::new(0.0, pos.y, 0.0);
        let rel = (yaw(-heading) * rot).normalize();
        Self { pose, pos, heading, offset, rel }
    }
}

/// Blending the slowest clip toward standing shortens its steps: per blend weight
/// `m / STAND_LEVELS`, the share of the clip's stride that is left, measured as the reach of
/// the left ankle's fore-and-aft swing about the hips' path over the cycle.
struct StrideLeft(Vec<f32>);

impl StrideLeft {
    /// Measures the slowest clip `g` blended toward `stand` at each level (`a` and `fk` are
    /// scratch).
    fn measure(rig: &Rig, skeleton: &Skeleton, g: &Gait, stand: &Stand, a: &mut [Transform], fk: &mut Fk) -> Self {
        let full = ankle_reach(rig, skeleton, g, stand, 0.0, a, fk).max(1e-6);
        Self(
            (0..=STAND_LEVELS)
                .map(|m| {
                    (ankle_reach(rig, skeleton, g, stand, m as f32 / STAND_LEVELS as f32, a, fk) / full).clamp(0.0, 1.0)
                })
                .collect(),
        )
    }

    /// The share of the stride left at blend weight `s` toward standing (interpolated).
    fn at(&self, s: f32) -> f32 {
        let stride_left = &self.0;
        let x = s.clamp(0.0, 1.0) * STAND_LEVELS as f32;
        let m = (x as usize).min(STAND_LEVELS - 1);
        stride_left[m] + (stride_left[m + 1] - stride_left[m]) * (x - m as f32)
    }
}

/// The fore-and-aft reach of the left ankle over `g`'s cycle blended by `s` toward standing.
fn ankle_reach(
    rig: &Rig,
    skeleton: &Skeleton,
    g: &Gait,
    stand: &Stand,
    s: f32,
    a: &mut [Transform],
    fk: &mut Fk,
) -> f32 {
    let n = g.poses.len();
    let (mut lo, mut hi) = (f32::MAX, f32::MIN);
    for i in 0..n {
        let (off, rel) = g.sample(i as f32 / (n - 1) as f32, a);
        for (x, y) in a.iter_mut().zip(stand.pose) {
            x.rotation = x.rotation.slerp(y.rotation, s);
        }
        let (off, rel) = (off.lerp(stand.offset, s), rel.slerp(stand.rel, s));
        rig.set_hips(a, off, rel);
        rig.hips_world(skeleton, a, fk);
        let z = fk.pos[rig.left_ankle].z;
        (lo, hi) = (lo.min(z), hi.max(z));
    }
    hi - lo
}

/// The walker's turn rate per frame, smoothed over a quarter second either side so a turning
/// clip fades in and out rather than popping in when a turn starts.
fn smoothed_turn_rate(path: &[(Vec3, f32, f32)], fps: f32) -> Vec<f32> {
    let dt = 1.0 / fps;
    let raw_rate: Vec<f32> =
        (0..path.len()).map(|f| if f == 0 { 0.0 } else { wrap(path[f].1 - path[f - 1].1) / dt }).collect();
    let half = (0.25 * fps) as usize;
    (0..path.len())
        .map(|f| {
            let w = &raw_rate[f.saturating_sub(half)..(f + half + 1).min(path.len())];
            w.iter().sum::<f32>() / w.len() as f32
        })
        .collect()
}

/// The two straight clips around the speed `u` (indices into `order`, sorted by speed) and the
/// weight of the second; below the slowest, the slowest (above the fastest, the fastest).
fn speed_pair(order: &[&Gait], u: f32) -> (usize, usize, f32) {
    match order.iter().position(|g| g.speed >= u) {
        Some(0) => (0, 0, 0.0),
        None => (order.len() - 1, order.len() - 1, 0.0),
        Some(j) => {
            let (lo, hi) = (order[j - 1], order[j]);
            // The weight whose blended stride over blended period is the speed.
            let (mut w0, mut w1) = (0.0f32, 1.0f32);
            for _ in 0..20 {
                let w = 0.5 * (w0 + w1);
                let s = (lo.stride + (hi.stride - lo.stride) * w) / (lo.period + (hi.period - lo.period) * w);
                if s < u {
                    w0 = w;
                } else {
                    w1 = w;
                }
            }
            let w = 0.5 * (w0 + w1);
            // A walk and a jog do not blend: one has both feet down at times, the other
            // both up, and a blend of their stances lets the planted foot drift. Between
            // them the walker changes gait over a short band of speeds (each clip played
            // at its own stride, its cadence following the speed), as people do.
            let walking = |g: &Gait| g.duty > WALK_DUTY;
            let w = if walking(lo) == walking(hi) { w } else { crate::math::smoothstep((w - 0.5) / GAIT_CHANGE + 0.5) };
            (j - 1, j, w)
        }
    }
}

/// The turning clip that turns the same way as `omega` at about the speed `u` (index into
/// `turning`), weighted by the share of its turn rate the walker turns at (and by how near its
/// speed is); `None` when none joins in.
fn turning_share(turning: &[&Gait], omega: f32, u: f32) -> Option<(usize, f32)> {
    turning
        .iter()
        .enumerate()
        .filter(|(_, g)| g.turn_rate * omega > 0.0)
        .map(|(k, g)| {
            let near = (1.0 - (u - g.speed).abs() / (0.5 * g.speed)).clamp(0.0, 1.0);
            (k, (omega / g.turn_rate).min(1.0) * near)
        })
        .max_by(|x, y| x.1.total_cmp(&y.1))
        .filter(|&(_, t)| t > 0.0)
}

/// What one frame blends: straight clips `i` and `j` by `w`, the turning clip `turn` (index,
/// weight), and the result toward standing by `s`.
struct Mix {
    i: usize,
    j: usize,
    w: f32,
    turn: Option<(usize, f32)>,
    s: f32,
}

/// The clips a walk blends, with scratch poses and which of them it used.
struct Blender<'g> {
    /// Straight clips, by speed.
    order: Vec<&'g Gait>,
    /// Turning clips.
    turning: Vec<&'g Gait>,
    /// Straight (`blended`) and turning (`turned`) clips that took part.
    blended: Vec<bool>,
    turned: Vec<bool>,
    a: Vec<Transform>,
    b: Vec<Transform>,
    c: Vec<Transform>,
}

impl Blender<'_> {
    /// Stride and cycle period of a mix (before the shortening toward standing).
    fn stride_and_cycle(&self, mix: &Mix) -> (f32, f32) {
        let Mix { i, j, w, turn, .. } = *mix;
        let (order, turning) = (&self.order, &self.turning);
        let mut stride = order[i].stride + (order[j].stride - order[i].stride) * w;
        let mut cycle = order[i].period + (order[j].period - order[i].period) * w;
        if let Some((k, t)) = turn {
            stride += (turning[k].stride - stride) * t;
            cycle += (turning[k].period - cycle) * t;
        }
        (stride, cycle)
    }

    /// The blended pose at phase `phi`, with its hips offset and rotation relative to the path
    /// (not yet placed), noting the clips that took part.
    fn pose(&mut self, mix: &Mix, phi: f32, stand: &Stand) -> (Vec<Transform>, Vec3, Quat) {
        let Mix { i, j, w, turn, s } = *mix;
        let (oa, ra) = self.order[i].sample(phi, &mut self.a);
        let (ob, rb) = self.order[j].sample(phi, &mut self.b);
        let mut pose = self.a.clone();
        for (x, y) in pose.iter_mut().zip(&self.b) {
            x.rotation = x.rotation.slerp(y.rotation, w);
        }
        let (mut off, mut rel) = (oa.lerp(ob, w), ra.slerp(rb, w));
        if let Some((k, t)) = turn {
            let (oc, rc) = self.turning[k].sample(phi, &mut self.c);
            for (x, y) in pose.iter_mut().zip(&self.c) {
                x.rotation = x.rotation.slerp(y.rotation, t);
            }
            off = off.lerp(oc, t);
            rel = rel.slerp(rc, t);
            self.turned[k] |= s < 1.0;
        }
        // Slower than the slowest clip: toward the standing pose.
        if s > 0.0 {
            for (x, y) in pose.iter_mut().zip(stand.pose) {
                x.rotation = x.rotation.slerp(y.rotation, s);
            }
            off = off.lerp(stand.offset, s);
            rel = rel.slerp(stand.rel, s);
        }
        if s < 1.0 {
            self.blended[i] = true;
            self.blended[j] |= w > 0.0;
        }
        (pose, off, rel)
    }

    /// The clips that took part.
    fn used(&self) -> Vec<&Gait> {
        let (order, turning) = (&self.order, &self.turning);
        order
            .iter()
            .zip(&self.blended)
            .chain(turning.iter().zip(&self.turned))
            .filter(|(_, b)| **b)
            .map(|(g, _)| *g)
            .collect()
    }
}

/// Walks the character from where it stands in `standing` along `walk`'s waypoints, blending
/// `gaits` by speed, and stops on the last waypoint, standing.
///
/// # Errors
/// `gaits` is empty.
pub fn walk(
    rig: &Rig,
    skeleton: &Skeleton,
    map: &JointMap,
    gaits: &[Gait],
    standing: &[Transform],
    walk: &Walk,
) -> Result<WalkResult, LocomotionError> {
    // Straight clips blend by speed; turning ones join in by turn rate.
    let (mut order, turning): (Vec<&Gait>, Vec<&Gait>) = gaits.iter().partition(|g| g.turn_rate.abs() < STRAIGHT);
    if order.is_empty() {
        return Err(LocomotionError::NoGaits);
    }
    order.sort_by(|a, b| a.speed.total_cmp(&b.speed));
    let top = top_speed(walk.speed, order[order.len() - 1].speed, rig.size());
    let mut fk = Fk::new(skeleton.len());
    let stand = Stand::of(rig, skeleton, standing, &mut fk);
    let size = rig.size();
    let (path, reached) = plan(stand.pos, stand.heading, walk, top, size);
    let slowest = order[0].speed;
    let rest = skeleton.rest_local();
    let mut blender = Blender {
        blended: vec![false; order.len()],
        turned: vec![false; turning.len()],
        order,
        turning,
        a: rest.to_vec(),
        b: rest.to_vec(),
        c: rest.to_vec(),
    };
    let stride_left = StrideLeft::measure(rig, skeleton, blender.order[0], &stand, &mut blender.a, &mut fk);
    let mut phi = 0.0f32;
    let dt = 1.0 / walk.fps;
    let mut poses = Vec::with_capacity(path.len());
    let rate = smoothed_turn_rate(&path, walk.fps);
    for (f, &(p, theta, u)) in path.iter().enumerate() {
        let step = if f == 0 { 0.0 } else { p.distance(path[f - 1].0) };
        let (i, j, w) = speed_pair(&blender.order, u);
        let turn = turning_share(&blender.turning, rate[f], u);
        // Slower than the slowest clip the pose blends toward standing, which shortens the
        // steps.
        let s = 1.0 - crate::math::smoothstep(u / (0.6 * slowest));
        let mix = Mix { i, j, w, turn, s };
        let (stride, cycle) = blender.stride_and_cycle(&mix);
        // The time warp: the phase advances by distance over the (shortened) stride, so stance
        // feet stay put; the steps quicken as they shorten, up to half again the clip's cadence.
        let advance = step / (stride * if s > 0.0 { stride_left.at(s) } else { 1.0 }).max(1e-4);
        phi = (phi + advance.min(MAX_CADENCE * dt / cycle)).rem_euclid(1.0);
        let (mut pose, off, rel) = blender.pose(&mix, phi, &stand);
        let ground = yaw(theta) * Vec3::new(off.x, 0.0, off.z);
        rig.set_hips(&mut pose, Vec3::new(p.x + ground.x, off.y, p.z + ground.z), yaw(theta) * rel);
        poses.push(pose);
    }
    let (poses, foot_slide) = plant_feet(rig, skeleton, map, 1.0 / walk.fps, poses);
    let used = blender.used();
    let clips_foot_slide = used.iter().map(|g| g.foot_slide).sum::<f32>() / used.len().max(1) as f32;
    let end_heading = path.last().map_or(stand.heading, |&(_, t, _)| t);
    let (hp, _) = poses.last().map_or((stand.pos, Quat::IDENTITY), |q| rig.hips_world(skeleton, q, &mut fk));
    let goal = walk.waypoints.last().copied().unwrap_or(hp);
    Ok(WalkResult {
        poses,
        end: Vec3::new(hp.x, 0.0, hp.z),
        end_heading,
        stop_error: Vec3::new(hp.x - goal.x, 0.0, hp.z - goal.z).length(),
        foot_slide,
        clips_foot_slide,
        blended: used.iter().map(|g| g.name.clone()).collect(),
        reached,
    })
}

/// Feet planted: contacts found on the walk itself, pinned by the retargeter's IK. Pinning
/// slows the feet around their plants, so the result can show a frame or two more of contact
/// than the blend did (a slow step's lift-off); each further pass pins what the previous
/// result shows, and the pass whose feet slide least is kept. Returns the poses kept and their
/// foot slide (0 when no pass could be measured).
fn plant_feet(
    rig: &Rig,
    skeleton: &Skeleton,
    map: &JointMap,
    period: f32,
    mut poses: Vec<Vec<Transform>>,
) -> (Vec<Vec<Transform>>, f32) {
    // A foot that hangs beside the leg (under the root) is blended from the clips where the
    // root left it; it goes where its shin carries it before the walk is measured and pinned.
    footplant::place_detached(&rig.identity, skeleton, &mut poses);
    let mut foot_slide = f32::INFINITY;
    let mut best = poses.clone();
    for _ in 0..PLANT_PASSES {
        let Ok(clip) = retarget::poses_to_clip("walk", period, skeleton, &poses) else { break };
        footplant::enforce_held(&rig.identity, skeleton, &clip, skeleton, map, map, &mut poses);
        let Ok(planted) = retarget::poses_to_clip("walk", period, skeleton, &poses) else { break };
        let m = metrics::evaluate(&rig.identity, skeleton, &planted, map, skeleton, &poses, map);
        if m.foot_slide < foot_slide {
            foot_slide = m.foot_slide;
            best.clone_from(&poses);
        }
        if m.foot_slide <= 0.0 {
            break;
        }
    }
    let foot_slide = if foot_slide.is_finite() { foot_slide } else { 0.0 };
    (best, foot_slide)
}

/// The requested speed within what the clips do: at most the fastest clip's, at least 0.1 m/s
/// at an adult's size, unless every clip is slower.
fn top_speed(requested: f32, fastest: f32, size: f32) -> f32 {
    requested.min(fastest).max((0.1 * size).min(fastest))
}

/// The duration (seconds) a walk from `start` (world hips position) facing `heading` would take.
#[must_use]
pub fn duration(gaits: &[Gait], start: Vec3, heading: f32, walk: &Walk) -> f32 {
    let top = gaits.iter().filter(|g| g.turn_rate.abs() < STRAIGHT).map(|g| g.speed).fold(0.0f32, f32::max);
    if top <= 0.0 {
        return 0.0;
    }
    let size = gaits.first().map_or(1.0, |g| g.leg_length / REFERENCE_LEG);
    let (path, _) = plan(start, heading, walk, top_speed(walk.speed, top, size), size);
    path.len().saturating_sub(1) as f32 / walk.fps
}
