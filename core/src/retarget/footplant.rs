//! Foot-plant enforcement after the transfer (paper §4.2, and beyond it).
//!
//! 1. Contacts are detected on the source, per foot and separately for heel (ankle) and toes:
//!    low (relative to that point's lowest height in the clip) and slow (relative to the leg
//!    length), cleaned of one-frame flickers.
//! 2. The target foot trajectory is warped from the source's,
//!    `p'(t + dt) = p'(t) + s_r (p_s(t + dt) − p_s(t))` (`s_r` horizontally the retargeter's
//!    stride scale, vertically its root scale), starting from the transferred pose at
//!    each touch-down; a planted point is pinned at its touch-down position exactly.
//! 3. Where heel and ball are both down the heel carries the plant until the ball takes over,
//!    then the ball alone (the foot pivots about it). Between plants the foot follows the
//!    transferred swing plus an offset that moves smoothly (smoothstep) from where the last plant
//!    left the foot to where the next one takes it, so it never races to catch up; before the
//!    first and after the last plant the offset eases out over a swing's length. No pops.
//! 4. Per frame, a Jacobian pseudo-inverse IK ([`super::ik`]) with a null-space pull toward the
//!    transferred pose moves hip and knee; the foot keeps its world orientation, and neither
//!    heel nor toes go below the floor.

use glam::{Quat, Vec3};

use super::{
    Retargeter,
    ik::{self, TwoBoneChain, TwoBoneIk},
    world_fk,
};
use crate::{
    mapping::{JointMap, bone},
    math::Transform,
    motion::Clip,
    skeleton::Skeleton,
};

/// Frames over which a plant blends in and out.
const BLEND_FRAMES: usize = 4;

/// About the length of a walking step's swing: the time over which a foot eases back to the
/// transferred path after the last plant of a clip (and into the first).
const SWING_SECONDS: f32 = 0.3;

/// A point's resting height over a clip: a low percentile (the 5th) of its heights, not the
/// minimum (mocap files often start with a reference frame in another place or pose).
fn resting_height(points: &[Vec3]) -> f32 {
    let mut heights: Vec<f32> = points.iter().map(|p| p.y).collect();
    heights.sort_by(f32::total_cmp);
    heights.get((heights.len() / 20).min(heights.len().saturating_sub(1))).copied().unwrap_or(0.0)
}

/// Contact flags of one point over a clip: low and slow.
///
/// `points` are world positions (Y up) per frame, `size` the leg length, `period` the frame
/// time. A point is in contact when within 6 % of `size` of its resting height (the 5th
/// percentile of its heights over the clip) and
/// moving slower than 40 % of `size` per second; runs shorter than 3 frames are dropped and gaps
/// shorter than 3 frames filled.
#[must_use]
pub fn detect_contacts(points: &[Vec3], size: f32, period: f32) -> Vec<bool> {
    let n = points.len();
    if n == 0 {
        return Vec::new();
    }
    let low = resting_height(points);
    let mut c: Vec<bool> = (0..n)
        .map(|f| {
            let a = points[f.saturating_sub(1)];
            let b = points[(f + 1).min(n - 1)];
            let dt = period * ((f + 1).min(n - 1) - f.saturating_sub(1)).max(1) as f32;
            let v = Vec3::new(b.x - a.x, 0.0, b.z - a.z).length() / dt;
            points[f].y - low < 0.06 * size && v < 0.4 * size
        })
        .collect();
    // Fill short gaps, then drop short runs.
    for (want, min_len) in [(false, 3usize), (true, 3usize)] {
        let mut f = 0;
        while f < n {
            if c[f] == want {
                let start = f;
                while f < n && c[f] == want {
                    f += 1;
                }
                let bounded = start > 0 && f < n;
                if f - start < min_len && (bounded || want) {
                    for x in c.iter_mut().take(f).skip(start) {
                        *x = !want;
                    }
                }
            } else {
                f += 1;
            }
        }
    }
    c
}

/// Contact flags of one foot's heel (ankle) and ball (toes): [`detect_contacts`] on each, and
/// then the foot as a whole. A heel still flagged "down" after the ball of the same foot has
/// lifted, while it is raised above the ground, is the end of a peel that the height band
/// still covers: with both the ball up and the heel up the foot is in the air. (A heel that is
/// down, toes raised, stays in contact.) Without a toe joint pass the ankle twice.
#[must_use]
pub fn foot_contacts(heel: &[Vec3], toes: &[Vec3], size: f32, period: f32) -> [Vec<bool>; 2] {
    let mut h = detect_contacts(heel, size, period);
    let t = detect_contacts(toes, size, period);
    let n = heel.len().min(toes.len());
    if n == 0 {
        return [h, t];
    }
    let low = resting_height(heel);
    // Whether the ball has been down during the heel's current run of contact.
    let mut ball_was_down = false;
    for f in 0..n {
        if !h[f] {
            ball_was_down = false;
            continue;
        }
        if t[f] {
            ball_was_down = true;
        } else if ball_was_down && heel[f].y - low > HEEL_RAISED * size {
            h[f] = false;
        }
    }
    [h, t]
}

/// A heel this far above its resting height (share of the leg length) is off the ground when
/// the ball of its foot is up too.
const HEEL_RAISED: f32 = 0.02;

/// One leg of the target (and the matching source joints).
struct Leg {
    src_ankle: usize,
    src_toe: Option<usize>,
    hip: usize,
    knee: usize,
    ankle: usize,
    toe: Option<usize>,
}

fn legs(src_map: &JointMap, tgt_map: &JointMap) -> Vec<Leg> {
    let mut out = Vec::new();
    for side in ["left", "right"] {
        let s = |b: &str| bone(&format!("{side}{b}")).and_then(|b| src_map.get(b));
        let t = |b: &str| bone(&format!("{side}{b}")).and_then(|b| tgt_map.get(b));
        if let (Some(src_ankle), Some(hip), Some(knee), Some(ankle)) =
            (s("Foot"), t("UpperLeg"), t("LowerLeg"), t("Foot"))
        {
            out.push(Leg { src_ankle, src_toe: s("Toes"), hip, knee, ankle, toe: t("Toes") });
        }
    }
    out
}

/// Smooth weight 0..1 of frame `f` for a set of pinned frames: 1 inside, easing to 0 over
/// [`BLEND_FRAMES`] outside.
fn weight(pinned: &[Option<Vec3>], f: usize) -> (f32, Option<Vec3>) {
    if let Some(p) = pinned[f] {
        return (1.0, Some(p));
    }
    let mut best: (f32, Option<Vec3>) = (0.0, None);
    for d in 1..=BLEND_FRAMES {
        for g in [f.checked_sub(d), f.checked_add(d).filter(|&x| x < pinned.len())].into_iter().flatten() {
            if let Some(p) = pinned[g] {
                let w = crate::math::smoothstep(1.0 - d as f32 / (BLEND_FRAMES + 1) as f32);
                if w > best.0 {
                    best = (w, Some(p));
                }
            }
        }
    }
    best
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

/// [`enforce`] on a window of the clip: `poses[i]` is the transfer of source frame `first + i`.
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
    let frames = poses.len();
    let legs = legs(src_map, tgt_map);
    if frames == 0 || legs.is_empty() {
        return;
    }
    let (_, s_rot, s_scale) = rt.source_world();
    let (floor, t_rot, t_scale) = rt.target_world();
    let (sn, tn) = (source.len(), target.len());
    let (mut srot, mut spos, mut ssc) = (vec![Quat::IDENTITY; sn], vec![Vec3::ZERO; sn], vec![1.0; sn]);
    let (mut trot, mut tpos, mut tsc) = (vec![Quat::IDENTITY; tn], vec![Vec3::ZERO; tn], vec![1.0; tn]);
    let mut local = source.rest_local().to_vec();
    // Source and target world positions of ankles and toes per frame.
    let mut src_pts: Vec<[Vec<Vec3>; 2]> =
        legs.iter().map(|_| [Vec::with_capacity(frames), Vec::with_capacity(frames)]).collect();
    let mut tgt_pts: Vec<[Vec<Vec3>; 2]> =
        legs.iter().map(|_| [Vec::with_capacity(frames), Vec::with_capacity(frames)]).collect();
    let mut tgt_hip: Vec<Vec<Vec3>> = legs.iter().map(|_| Vec::with_capacity(frames)).collect();
    for (f, pose) in poses.iter().enumerate() {
        clip.sample(source, clip.frame_time(first + f), &mut local);
        world_fk(source, &local, s_rot, s_scale, &mut srot, &mut spos, &mut ssc);
        world_fk(target, pose, t_rot, t_scale, &mut trot, &mut tpos, &mut tsc);
        for (k, leg) in legs.iter().enumerate() {
            src_pts[k][0].push(spos[leg.src_ankle]);
            src_pts[k][1].push(leg.src_toe.map_or(spos[leg.src_ankle], |t| spos[t]));
            tgt_pts[k][0].push(tpos[leg.ankle]);
            tgt_pts[k][1].push(leg.toe.map_or(tpos[leg.ankle], |t| tpos[t]));
            tgt_hip[k].push(tpos[leg.hip]);
        }
    }
    let src_size = rt.src.leg_length;
    // Rest heights of the target ankle and toes above the floor: the lowest they may go.
    let rest_ankle_h: Vec<f32> = legs.iter().map(|l| rt.tgt.rest_pos[l.ankle].y - floor).collect();
    let rest_toe_h: Vec<f32> = legs.iter().map(|l| l.toe.map_or(0.0, |t| rt.tgt.rest_pos[t].y - floor)).collect();

    // Per leg and frame: the ankle goal, where it differs from the transferred pose.
    let mut goals: Vec<Vec<Option<Vec3>>> = vec![vec![None; frames]; legs.len()];
    let mut planted: Vec<Vec<bool>> = vec![vec![false; frames]; legs.len()];
    for (k, _) in legs.iter().enumerate() {
        let [heel, toes] = foot_contacts(&src_pts[k][0], &src_pts[k][1], src_size, clip.frame_period());
        // Pins: the warped trajectory from each touch-down, held exactly while planted.
        let mut heel_pin: Vec<Option<Vec3>> = vec![None; frames];
        let mut toe_pin: Vec<Option<Vec3>> = vec![None; frames];
        for (flags, src, tgt, pins, min_h) in [
            (&heel, &src_pts[k][0], &tgt_pts[k][0], &mut heel_pin, rest_ankle_h[k] * 0.7),
            (&toes, &src_pts[k][1], &tgt_pts[k][1], &mut toe_pin, rest_toe_h[k].min(0.0)),
        ] {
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
                // Warp: p'(t) = p'(t0) + s_r (p_s(t) - p_s(t0)); planted, the source barely moves,
                // and the pin is its mean over the plant, held constant.
                let mut mean = Vec3::ZERO;
                for g in start..f {
                    mean += tgt[start] + rt.scale_travel(src[g] - src[start]);
                }
                let mut pin = mean / (f - start) as f32;
                pin.y = pin.y.max(floor + min_h);
                for p in pins.iter_mut().take(f).skip(start) {
                    *p = Some(pin);
                }
            }
        }
        // Where heel and toes are both down, the one that moves less in the source carries the
        // plant: the heel while the foot rolls onto it, the ball while the heel peels off (a
        // pinned heel under a pitching foot would drag the toes). Smoothed so it never pops.
        let speed = |pts: &[Vec3], f: usize| {
            let (a, b) = (f.saturating_sub(1), (f + 1).min(frames - 1));
            pts[b].distance(pts[a]) / (b - a).max(1) as f32
        };
        let raw_pref: Vec<f32> = (0..frames)
            .map(|f| {
                let (vh, vt) = (speed(&src_pts[k][0], f), speed(&src_pts[k][1], f));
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
            if let Some(hp) = heel_pin[switch] {
                let anchor = hp + (tgt_pts[k][1][switch] - tgt_pts[k][0][switch]);
                for p in toe_pin.iter_mut().take(f).skip(start) {
                    *p = Some(anchor);
                }
            }
            // From the hand-over on, the heel is off the ground for the rest of its plant.
            if (switch..f).any(|g| toe_pref[g] >= 0.5) {
                let mut g = switch + 1;
                while g < frames && heel_pin[g].is_some() {
                    heel_pin[g] = None;
                    g += 1;
                }
                for c in toe_carries.iter_mut().take((f + BLEND_FRAMES).min(frames)).skip(switch + 1) {
                    *c = true;
                }
            }
        }
        // Planted frames: the goal from the pins.
        let mut offset: Vec<Option<Vec3>> = vec![None; frames];
        for (f, off) in offset.iter_mut().enumerate() {
            if heel_pin[f].is_none() && toe_pin[f].is_none() {
                continue;
            }
            let ankle = tgt_pts[k][0][f];
            let toe = tgt_pts[k][1][f];
            let (wh, ph) = weight(&heel_pin, f);
            let (wt, pt) = weight(&toe_pin, f);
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
            planted[k][f] = true;
        }
        // Swing: the foot follows the transferred trajectory, warped by an offset that moves
        // smoothly from where the last plant left the foot to where the next one takes it, so
        // the foot never races to catch up at lift-off or touch-down.
        let ease = crate::math::smoothstep;
        // Before the first and after the last plant the offset eases out over about a swing's
        // length, so the clip's last lift-off moves like the others instead of hurrying back to
        // the transferred path.
        let span = ((SWING_SECONDS / clip.frame_period()).round() as usize).max(BLEND_FRAMES + 1);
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
            for g in f..end {
                let o = match (prev, next) {
                    (Some(a), Some(b)) => {
                        let (oa, ob) = (offset[a].unwrap_or_default(), offset[b].unwrap_or_default());
                        oa.lerp(ob, ease((g - a) as f32 / (b - a) as f32))
                    }
                    (Some(a), None) => offset[a].unwrap_or_default() * (1.0 - ease((g - a) as f32 / span as f32)),
                    (None, Some(b)) => offset[b].unwrap_or_default() * (1.0 - ease((b - g) as f32 / span as f32)),
                    (None, None) => Vec3::ZERO,
                };
                offset[g] = Some(o);
            }
            f = end;
        }
        for (f, off) in offset.iter().enumerate() {
            let ankle = tgt_pts[k][0][f];
            let toe = tgt_pts[k][1][f];
            let mut goal = ankle + off.unwrap_or_default();
            // Never below the floor: neither heel nor toes.
            let toe_goal = goal + (toe - ankle);
            let lift = (floor + rest_ankle_h[k] * 0.5 - goal.y).max(floor - toe_goal.y).max(0.0);
            goal.y += lift;
            if goal.distance(ankle) >= 1e-5 * src_size.max(1e-3) {
                goals[k][f] = Some(goal);
            }
        }
    }

    // Reach: where a planted leg cannot reach its goal, the pelvis comes down just enough
    // (smoothed over time so it never pops), as an animator would bend the other knee.
    let reach: Vec<f32> = legs
        .iter()
        .map(|l| {
            let r = &rt.tgt.rest_pos;
            (r[l.hip].distance(r[l.knee]) + r[l.knee].distance(r[l.ankle])) * 0.995
        })
        .collect();
    let mut drop = vec![0.0f32; frames];
    for (f, d) in drop.iter_mut().enumerate() {
        for k in 0..legs.len() {
            let Some(g) = goals[k][f].filter(|_| planted[k][f]) else { continue };
            let h = tgt_hip[k][f];
            let flat = Vec3::new(h.x - g.x, 0.0, h.z - g.z).length();
            let v = h.y - g.y;
            if flat < reach[k] && (flat * flat + v * v).sqrt() > reach[k] {
                *d = d.max(v - (reach[k] * reach[k] - flat * flat).sqrt());
            }
        }
    }
    let window = BLEND_FRAMES * 2;
    let peak: Vec<f32> = (0..frames)
        .map(|f| drop[f.saturating_sub(window)..(f + window + 1).min(frames)].iter().copied().fold(0.0, f32::max))
        .collect();
    let smooth: Vec<f32> = (0..frames)
        .map(|f| {
            let w = &peak[f.saturating_sub(window)..(f + window + 1).min(frames)];
            w.iter().sum::<f32>() / w.len() as f32
        })
        .collect();
    let hips = rt.tgt_hips;
    for (f, pose) in poses.iter_mut().enumerate() {
        if smooth[f] > 0.0 {
            let down_world = Vec3::new(0.0, -smooth[f], 0.0);
            let down_model = (t_rot.inverse() * down_world) / t_scale;
            let down_local = rt.hips_parent_inv.transform_vector3(down_model);
            pose[hips].translation += down_local;
        }
        if goals.iter().all(|g| g[f].is_none()) {
            continue;
        }
        // One forward pass serves both legs: each leg's IK changes only its own subtree.
        world_fk(target, pose, t_rot, t_scale, &mut trot, &mut tpos, &mut tsc);
        for (k, leg) in legs.iter().enumerate() {
            if let Some(goal) = goals[k][f] {
                apply_ik(target, pose, leg, goal, t_rot, &trot, &tpos);
            }
        }
    }
}

/// Solves one leg toward `goal`; `rot` and `pos` are the pose's world rotations and positions.
fn apply_ik(target: &Skeleton, pose: &mut [Transform], leg: &Leg, goal: Vec3, t_rot: Quat, rot: &[Quat], pos: &[Vec3]) {
    let (hip, knee, ankle) = (leg.hip, leg.knee, leg.ankle);
    let (parent_rot, parent_pos) = match target.parent(hip) {
        Some(p) => (rot[p], pos[p]),
        None => (t_rot, Vec3::ZERO),
    };
    // Fold any joints between hip, knee and ankle (twist joints) into rigid offsets, in world units.
    let chain = TwoBoneChain {
        parent_rot,
        parent_pos,
        parent_scale: 1.0,
        translations: [
            parent_rot.inverse() * (pos[hip] - parent_pos),
            rot[hip].inverse() * (pos[knee] - pos[hip]),
            rot[knee].inverse() * (pos[ankle] - pos[knee]),
        ],
        scales: [1.0, 1.0],
    };
    let start = [(parent_rot.inverse() * rot[hip]).normalize(), (rot[hip].inverse() * rot[knee]).normalize()];
    let size = chain.translations[1].length() + chain.translations[2].length();
    let sol = ik::solve(&TwoBoneIk { chain, start, reference: start, goal, iterations: 16, tolerance: size * 1e-5 });
    let new_hip_world = (parent_rot * sol.rotations[0]).normalize();
    let new_knee_world = (new_hip_world * sol.rotations[1]).normalize();
    // Write back: joints between keep their locals (rigid relative to the hip / knee).
    pose[hip].rotation = sol.rotations[0];
    let knee_parent = target.parent(knee).unwrap_or(hip);
    let knee_parent_world = new_hip_world * (rot[hip].inverse() * rot[knee_parent]);
    pose[knee].rotation = (knee_parent_world.inverse() * new_knee_world).normalize();
    let ankle_parent = target.parent(ankle).unwrap_or(knee);
    let ankle_parent_world = new_knee_world * (rot[knee].inverse() * rot[ankle_parent]);
    // The foot keeps its world orientation.
    pose[ankle].rotation = (ankle_parent_world.inverse() * rot[ankle]).normalize();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contacts_low_and_slow_without_flicker() {
        // A foot that rests, swings for 10 frames, rests again; one noisy frame inside a rest.
        let mut pts = Vec::new();
        for f in 0..40 {
            let swing = (10..20).contains(&f);
            let x = if f < 10 {
                0.0
            } else if swing {
                (f - 10) as f32 * 0.05
            } else {
                0.5
            };
            let y = if swing {
                0.1
            } else if f == 30 {
                0.02
            } else {
                0.0
            };
            pts.push(Vec3::new(x, y, 0.0));
        }
        let c = detect_contacts(&pts, 0.9, 1.0 / 30.0);
        assert!(c[..9].iter().all(|&x| x));
        assert!(c[11..19].iter().all(|&x| !x));
        assert!(c[21..].iter().all(|&x| x), "{c:?}");
    }

    #[test]
    fn a_raised_heel_is_airborne_once_the_ball_has_lifted() {
        // Leg length 1, 60 fps. Frames 0-19 flat on the ground; 20-29 the heel peels up to 5.5 cm
        // (inside the 6 % band) about a still ball; from 30 the ball lifts and moves off while
        // the heel, still rotating up, is slow on frame 30.
        let (mut heel, mut ball) = (Vec::new(), Vec::new());
        for f in 0..60 {
            let peel = (f as f32 - 19.0).clamp(0.0, 11.0) * 0.005;
            let lift = (f as f32 - 29.0).max(0.0);
            heel.push(Vec3::new(-0.15 + lift * 0.002, 0.08 + peel + lift * lift * 0.002, 0.0));
            ball.push(Vec3::new(lift * 0.012, 0.01 + lift * lift * 0.002, 0.0));
        }
        // Ground contact later in the clip so the resting heights are the flat ones.
        for _ in 0..30 {
            heel.push(Vec3::new(1.0, 0.08, 0.0));
            ball.push(Vec3::new(1.15, 0.01, 0.0));
        }
        let [h, t] = foot_contacts(&heel, &ball, 1.0, 1.0 / 60.0);
        let plain = detect_contacts(&heel, 1.0, 1.0 / 60.0);
        assert!(t[..30].iter().all(|&x| x) && !t[30], "ball {t:?}");
        assert!(plain[30], "the height band alone keeps the raised heel down");
        assert!(h[..30].iter().all(|&x| x), "heel down while the ball is: {h:?}");
        assert!(!h[30], "heel 5.5 cm up with the ball lifted is in the air");
        assert!(h[70..].iter().all(|&x| x), "a flat foot later is down");
        // Without a toe joint (ankle passed twice) nothing changes.
        let [h2, _] = foot_contacts(&heel, &heel, 1.0, 1.0 / 60.0);
        assert_eq!(h2, plain);
    }
}
