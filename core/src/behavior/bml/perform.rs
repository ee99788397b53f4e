//! Performing a scheduled script on a [`Stage`]: targets resolved and walks made first, then per
//! frame the base pose, animations, walking, gazes, reaches and head movements.

use glam::Vec3;

use super::{BmlError, Kind, Stage, Target, Timed};
use crate::{
    behavior::controllers::{Body, Gaze, HeadMotion, Reach, Scratch, arm_reach},
    math::Transform,
};

/// Plays a scheduled script at `fps` frames per second: the base pose, animations cross-faded
/// in and out over 0.2 s, gazes (eased on, held to `end`, then let go), reaches and pointing
/// (blending in to `ready`, holding to `relax`, out by `end`; solved after the gaze has turned
/// the torso), head nods, shakes and tilts over their span, and walks (`locomotion`: the stage's
/// walker goes to the target from where the character stands; everything after plays where it
/// stopped). Returns one local pose per frame, to half a second after the last
/// behavior ends.
///
/// # Errors
/// A target names no scene object, or the script walks and the stage has no walker (or the
/// walker has no walking clip) — checked before anything runs.
pub fn perform(stage: &Stage, timed: &[Timed], fps: f32) -> Result<Vec<Vec<Transform>>, BmlError> {
    // Resolve everything first: nothing half-runs.
    let targets = resolve_targets(stage, timed)?;
    let fps = if fps.is_finite() && fps > 0.0 { fps } else { 30.0 };
    let (body, skel) = (stage.body, stage.skeleton);
    let walks = Walks::plan(stage, timed, &targets, fps)?;
    let walked = walks.end();
    let end = timed.iter().map(|b| b.times[4]).fold(0.0f32, f32::max).max(walked as f32 / fps) + 0.5;
    let frames = (end * fps).ceil() as usize + 1;
    let mut scratch = body.scratch();
    let mut gazes = gazes_of(body, timed);
    let mut pose = skel.rest_local().to_vec();
    let mut layer = pose.clone();
    let mut out = Vec::with_capacity(frames);
    let dt = 1.0 / fps;
    for f in 0..frames {
        let t = f as f32 * dt;
        (stage.base)(t, &mut pose);
        layer_animations(stage, timed, t, &mut pose, &mut layer);
        // Walking, or standing where the last walk ended.
        walks.place(stage, f, &mut pose);
        apply_gazes(stage, timed, &targets, &mut gazes, (t, dt), &mut pose, &mut scratch);
        apply_reaches(stage, timed, &targets, t, &mut pose, &mut scratch);
        apply_heads(stage, timed, t, &mut pose, &mut scratch);
        out.push(pose.clone());
    }
    Ok(out)
}

/// An error at a behavior's place in the script.
fn error_at(b: &Timed, message: String) -> BmlError {
    BmlError { line: b.line, column: b.column, message }
}

/// Every behavior's target point (gazes, reaches, walks; `None` for the others), checking that
/// named objects exist, that a script that walks has a walker, and that animations name clips.
fn resolve_targets(stage: &Stage, timed: &[Timed]) -> Result<Vec<Option<Vec3>>, BmlError> {
    let point = |b: &Timed, t: &Target| -> Result<Vec3, BmlError> {
        match t {
            Target::Point(p) => Ok(*p),
            Target::Object(name) => (stage.objects)(name)
                .ok_or_else(|| error_at(b, format!("{:?}: there is no scene object {name:?}", b.id))),
        }
    };
    let mut targets: Vec<Option<Vec3>> = Vec::with_capacity(timed.len());
    for b in timed {
        targets.push(match &b.kind {
            Kind::Gaze { target, .. } | Kind::Reach { target, .. } => Some(point(b, target)?),
            Kind::Locomotion { target, .. } => {
                if stage.walker.is_none_or(|w| w.gaits.is_empty()) {
                    return Err(error_at(
                        b,
                        format!("{:?}: the behavior set has no walking clip for this character", b.id),
                    ));
                }
                Some(point(b, target)?)
            }
            Kind::Animation { name } => {
                let mut probe = stage.skeleton.rest_local().to_vec();
                if !(stage.animation)(name, 0.0, &mut probe) {
                    return Err(error_at(b, format!("{:?}: the behavior set has no clip {name:?}", b.id)));
                }
                None
            }
            Kind::Head { .. } | Kind::Speech { .. } | Kind::Face { .. } => None,
        });
    }
    Ok(targets)
}

/// The walks of a performance, in start order, each from where the one before left the
/// character; after a walk everything plays where it ended (moved and turned there).
struct Walks {
    /// First frame and result of each walk.
    walks: Vec<(usize, crate::behavior::locomotion::WalkResult)>,
    /// From each walk's last frame on: the home placement and where and how turned it left the
    /// character (frame, home, at, turn).
    places: Vec<(usize, Vec3, Vec3, f32)>,
}

impl Walks {
    /// Performs every `locomotion` behavior with the stage's walker (none without one).
    fn plan(stage: &Stage, timed: &[Timed], targets: &[Option<Vec3>], fps: f32) -> Result<Self, BmlError> {
        let skel = stage.skeleton;
        let mut walks: Vec<(usize, crate::behavior::locomotion::WalkResult)> = Vec::new();
        let mut places: Vec<(usize, Vec3, Vec3, f32)> = Vec::new();
        if let Some(w) = stage.walker {
            let mut order: Vec<usize> =
                (0..timed.len()).filter(|&i| matches!(timed[i].kind, Kind::Locomotion { .. })).collect();
            order.sort_by(|&a, &b| timed[a].times[0].total_cmp(&timed[b].times[0]));
            let mut standing = skel.rest_local().to_vec();
            (stage.base)(0.0, &mut standing);
            let (home, home_heading) = w.rig.placement(skel, &standing);
            let (mut at, mut turn) = (home, 0.0f32);
            for i in order {
                let (b, Some(target)) = (&timed[i], targets[i]) else { continue };
                let Kind::Locomotion { speed, .. } = b.kind else { continue };
                let start =
                    ((b.times[0] * fps).round() as usize).max(walks.last().map_or(0, |(s, r)| s + r.poses.len()));
                (stage.base)(start as f32 / fps, &mut standing);
                w.rig.relocate(skel, &mut standing, home, at, turn);
                let r = w
                    .walk_to(skel, &standing, target, speed, fps)
                    .map_err(|e| error_at(b, format!("{:?}: {e}", b.id)))?;
                at = r.end;
                turn = r.end_heading - home_heading;
                places.push((start + r.poses.len(), home, at, turn));
                walks.push((start, r));
            }
        }
        Ok(Self { walks, places })
    }

    /// The frame after the last walk (0 without walks).
    fn end(&self) -> usize {
        self.walks.last().map_or(0, |(s, r)| s + r.poses.len())
    }

    /// Frame `f` of a walk, or the pose moved to where the last walk before `f` ended.
    fn place(&self, stage: &Stage, f: usize, pose: &mut [Transform]) {
        if let Some(w) = stage.walker {
            if let Some((s, r)) = self.walks.iter().find(|(s, r)| f >= *s && f < s + r.poses.len()) {
                pose.copy_from_slice(&r.poses[f - s]);
            } else if let Some(&(_, home, at, turn)) = self.places.iter().rev().find(|p| f >= p.0) {
                w.rig.relocate(stage.skeleton, pose, home, at, turn);
            }
        }
    }
}

/// A gaze controller per `gaze` behavior (by index into `timed`).
fn gazes_of(body: &Body, timed: &[Timed]) -> Vec<(usize, Gaze)> {
    timed
        .iter()
        .enumerate()
        .filter_map(|(i, b)| match &b.kind {
            Kind::Gaze { range, speed, .. } => {
                let mut g = Gaze::new(body, *range);
                g.speed = *speed;
                g.saccade_deg = 0.3;
                Some((i, g))
            }
            _ => None,
        })
        .collect()
}

/// Animations on at `t`, cross-faded over 0.2 s at either end (`layer` is scratch).
fn layer_animations(stage: &Stage, timed: &[Timed], t: f32, pose: &mut [Transform], layer: &mut [Transform]) {
    for b in timed {
        let Kind::Animation { name } = &b.kind else { continue };
        let [s, .., e] = b.times;
        if t < s || t > e {
            continue;
        }
        let w = ((t - s) / 0.2).min((e - t) / 0.2).clamp(0.0, 1.0);
        if (stage.animation)(name, t - s, layer) {
            for (p, l) in pose.iter_mut().zip(layer.iter()) {
                p.rotation = p.rotation.slerp(l.rotation, w).normalize();
                p.translation = p.translation.lerp(l.translation, w);
            }
        }
    }
}

/// Gazes at `t` (frames `dt` apart): the latest started one that is on holds; the others let
/// go.
fn apply_gazes(
    stage: &Stage,
    timed: &[Timed],
    targets: &[Option<Vec3>],
    gazes: &mut [(usize, Gaze)],
    (t, dt): (f32, f32),
    pose: &mut [Transform],
    scratch: &mut Scratch,
) {
    let (body, skel) = (stage.body, stage.skeleton);
    let active = timed
        .iter()
        .enumerate()
        .filter(|(_, b)| matches!(b.kind, Kind::Gaze { .. }) && t >= b.times[0] && t <= b.times[4])
        .max_by(|a, b| a.1.times[0].total_cmp(&b.1.times[0]))
        .map(|(i, _)| i);
    for (i, g) in gazes {
        match (Some(*i) == active, targets[*i]) {
            (true, Some(target)) => g.apply(body, skel, target, dt, pose, scratch),
            _ if t > timed[*i].times[0] && !g.settled_back() => g.release(body, skel, dt, pose, scratch),
            _ => {}
        }
    }
}

/// Reaches and pointing on at `t`: the nearer hand unless one is named, a pointing arm
/// extended toward the target.
fn apply_reaches(
    stage: &Stage,
    timed: &[Timed],
    targets: &[Option<Vec3>],
    t: f32,
    pose: &mut [Transform],
    scratch: &mut Scratch,
) {
    let (body, skel) = (stage.body, stage.skeleton);
    for (b, target) in timed.iter().zip(targets) {
        let (Kind::Reach { hand, pointing, .. }, Some(target)) = (&b.kind, target) else { continue };
        let [s, ready, _, relax, e] = b.times;
        if t < s || t > e {
            continue;
        }
        let arm = hand.unwrap_or_else(|| {
            let (l, _) = arm_reach(body, 0);
            let (r, _) = arm_reach(body, 1);
            usize::from(r.distance(*target) < l.distance(*target))
        });
        let goal = if *pointing {
            let (shoulder, len) = arm_reach(body, arm);
            shoulder + (*target - shoulder).normalize_or(body.forward) * 0.95 * len
        } else {
            *target
        };
        let r = Reach {
            arm,
            target: goal,
            blend_in: ready - s,
            hold: relax - ready,
            blend_out: e - relax,
            grasp_deg: if *pointing { 0.0 } else { 45.0 },
        };
        r.apply(body, skel, t - s, pose, scratch);
    }
}

/// Head movements over their span.
fn apply_heads(stage: &Stage, timed: &[Timed], t: f32, pose: &mut [Transform], scratch: &mut Scratch) {
    for b in timed {
        let Kind::Head { kind, repeats, amount_deg } = &b.kind else { continue };
        let [s, .., e] = b.times;
        if t >= s && t <= e {
            let m = HeadMotion { kind: *kind, amount: *amount_deg, repeats: *repeats, duration: e - s };
            m.apply(stage.body, stage.skeleton, t - s, pose, scratch);
        }
    }
}
