//! A documented subset of BML 1.0 (the Behavior Markup Language), parsed and scheduled.
//!
//! ```xml
//! <bml id="greet">
//!   <gaze id="g1" target="0.5 1.6 2" influence="NECK" start="0"/>
//!   <head id="h1" lexeme="NOD" repeats="2" amount="0.5" start="g1:ready"/>
//!   <animation id="a1" name="wave" start="h1:end+0.2"/>
//!   <reach id="r1" target="cup" hand="RIGHT" start="a1:end"/>
//!   <pointing id="p1" target="-1 1.4 2" start="r1:relax"/>
//!   <locomotion id="l1" target="2 0 3" speed="1.2" start="p1:end"/>
//! </bml>
//! ```
//!
//! Elements: `gaze` (`target`, `influence` EYES|HEAD|NECK|CHEST|SPINE (default NECK),
//! `speed` scale), `head` (`lexeme` NOD|SHAKE|TILT, `repeats`, `amount` 0..1 of 30°),
//! `animation` (`name`: a clip of the behavior set), `reach` and `pointing` (`target`, `hand`
//! LEFT|RIGHT, default the nearer), `locomotion` (`target`, `speed` m/s; performed by the
//! stage's [`crate::behavior::locomotion::Walker`]). Every element has
//! an `id` and may set its `start`, `ready`, `stroke`, `relax` or `end` sync point to seconds
//! (`1.5`) or to another behavior's sync point with an offset (`g1:ready`, `h1:end+0.2`,
//! `a1:start-0.5`). A behavior with neither starts at 0. Targets are `x y z` points (world
//! metres) or names of scene objects the caller knows. Unknown elements or attributes, bad
//! values, unknown or circular references are errors with their line and column; nothing of a
//! script runs unless all of it schedules.

use glam::Vec3;

use crate::{
    behavior::controllers::{Body, Gaze, GazeRange, HeadKind, HeadMotion, Reach, arm_reach},
    math::Transform,
    skeleton::Skeleton,
};

/// The sync points of a behavior, in order.
pub const SYNC_POINTS: [&str; 5] = ["start", "ready", "stroke", "relax", "end"];

/// A parse or scheduling error, at a place in the script.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("line {line}, column {column}: {message}")]
pub struct BmlError {
    /// 1-based line.
    pub line: u32,
    /// 1-based column.
    pub column: u32,
    /// What is wrong.
    pub message: String,
}

/// Where a behavior is aimed.
#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    /// A world point, metres.
    Point(Vec3),
    /// A named scene object.
    Object(String),
}

/// What a behavior does.
#[derive(Clone, Debug, PartialEq)]
pub enum Kind {
    /// Look at a target.
    Gaze {
        /// The target.
        target: Target,
        /// Joints that take part.
        range: GazeRange,
        /// Speed scale.
        speed: f32,
    },
    /// Nod, shake or tilt.
    Head {
        /// Which.
        kind: HeadKind,
        /// Swings.
        repeats: f32,
        /// Peak angle, degrees.
        amount_deg: f32,
    },
    /// Play a clip of the behavior set.
    Animation {
        /// Clip name.
        name: String,
    },
    /// Put a hand on a target (`pointing`: toward it, arm extended).
    Reach {
        /// The target.
        target: Target,
        /// 0 left, 1 right, `None` the nearer hand.
        hand: Option<usize>,
        /// Pointing rather than touching.
        pointing: bool,
    },
    /// Walk to a target.
    Locomotion {
        /// Where to stop.
        target: Target,
        /// Metres per second.
        speed: f32,
    },
}

/// A sync constraint.
#[derive(Clone, Debug, PartialEq)]
pub enum Sync {
    /// Seconds from the start of the script.
    At(f32),
    /// Another behavior's sync point plus an offset in seconds.
    Ref {
        /// Its id.
        id: String,
        /// Index into [`SYNC_POINTS`].
        point: usize,
        /// Seconds added.
        offset: f32,
    },
}

/// One parsed behavior.
#[derive(Clone, Debug, PartialEq)]
pub struct Behavior {
    /// Its `id`.
    pub id: String,
    /// What it does.
    pub kind: Kind,
    /// Constraints per sync point.
    pub sync: [Option<Sync>; 5],
    /// Where it is in the script.
    pub line: u32,
    /// Where it is in the script.
    pub column: u32,
}

/// A parsed script.
#[derive(Clone, Debug, PartialEq)]
pub struct Script {
    /// The `bml` element's id.
    pub id: String,
    /// Its behaviors in document order.
    pub behaviors: Vec<Behavior>,
}

/// Largest script accepted, bytes.
pub const MAX_SCRIPT_BYTES: usize = 1 << 20;

/// Parses a script.
///
/// # Errors
/// Malformed XML, an unknown element or attribute, a bad value, a duplicate id, or a reference
/// to an id that does not exist — each with its line and column.
pub fn parse(text: &str) -> Result<Script, BmlError> {
    if text.len() > MAX_SCRIPT_BYTES {
        return Err(BmlError { line: 1, column: 1, message: format!("the script is over {MAX_SCRIPT_BYTES} bytes") });
    }
    let doc = roxmltree::Document::parse(text).map_err(|e| {
        let p = e.pos();
        BmlError { line: p.row, column: p.col, message: e.to_string() }
    })?;
    let at = |n: roxmltree::Node, message: String| {
        let p = doc.text_pos_at(n.range().start);
        BmlError { line: p.row, column: p.col, message }
    };
    let root = doc.root_element();
    if root.tag_name().name() != "bml" {
        return Err(at(
            root,
            format!("the root element is <{}>; a script is one <bml> element", root.tag_name().name()),
        ));
    }
    for a in root.attributes() {
        if !matches!(a.name(), "id" | "characterId" | "composition") {
            return Err(at(root, format!("<bml> has no attribute {:?}", a.name())));
        }
    }
    let mut behaviors: Vec<Behavior> = Vec::new();
    for n in root.children().filter(roxmltree::Node::is_element) {
        let tag = n.tag_name().name();
        let allowed: &[&str] = match tag {
            "gaze" => &["target", "influence", "speed"],
            "head" => &["lexeme", "repeats", "amount"],
            "animation" => &["name"],
            "reach" | "pointing" => &["target", "hand", "mode"],
            "locomotion" => &["target", "speed"],
            other => {
                return Err(at(
                    n,
                    format!("unknown behavior <{other}> (known: gaze, head, animation, reach, pointing, locomotion)"),
                ));
            }
        };
        for a in n.attributes() {
            let name = a.name();
            if name != "id" && !SYNC_POINTS.contains(&name) && !allowed.contains(&name) {
                return Err(at(n, format!("<{tag}> has no attribute {name:?}")));
            }
        }
        let id = n.attribute("id").ok_or_else(|| at(n, format!("<{tag}> needs an id")))?.to_string();
        if behaviors.iter().any(|b| b.id == id) {
            return Err(at(n, format!("the id {id:?} is used twice")));
        }
        let need = |name: &str| n.attribute(name).ok_or_else(|| at(n, format!("<{tag} id={id:?}> needs {name}")));
        let number = |name: &str, default: f32, range: std::ops::RangeInclusive<f32>| -> Result<f32, BmlError> {
            match n.attribute(name) {
                None => Ok(default),
                Some(v) => match v.trim().parse::<f32>() {
                    Ok(x) if x.is_finite() && range.contains(&x) => Ok(x),
                    _ => Err(at(
                        n,
                        format!(
                            "{name}={v:?} on <{tag} id={id:?}> is not a number in {}..={}",
                            range.start(),
                            range.end()
                        ),
                    )),
                },
            }
        };
        let target = |t: &str| -> Result<Target, BmlError> {
            let parts: Vec<&str> = t.split_whitespace().collect();
            if parts.len() == 3 {
                let v: Vec<f32> =
                    parts.iter().filter_map(|p| p.parse::<f32>().ok()).filter(|x| x.is_finite()).collect();
                if v.len() == 3 {
                    return Ok(Target::Point(Vec3::new(v[0], v[1], v[2])));
                }
                return Err(at(n, format!("target {t:?} on <{tag} id={id:?}> is not three numbers")));
            }
            if parts.len() == 1 {
                return Ok(Target::Object(parts[0].to_string()));
            }
            Err(at(n, format!("target {t:?} on <{tag} id={id:?}> is neither \"x y z\" nor an object name")))
        };
        let hand = |v: Option<&str>| -> Result<Option<usize>, BmlError> {
            match v.map(str::to_ascii_uppercase).as_deref() {
                None => Ok(None),
                Some("LEFT" | "LEFT_HAND") => Ok(Some(0)),
                Some("RIGHT" | "RIGHT_HAND") => Ok(Some(1)),
                Some(other) => Err(at(n, format!("hand {other:?} on <{tag} id={id:?}> is not LEFT or RIGHT"))),
            }
        };
        let kind = match tag {
            "gaze" => {
                let range = match n.attribute("influence").map(str::to_ascii_uppercase).as_deref() {
                    None | Some("NECK") => GazeRange::Neck,
                    Some("EYES") => GazeRange::Eyes,
                    Some("HEAD") => GazeRange::Head,
                    Some("CHEST" | "SHOULDER") => GazeRange::Chest,
                    Some("SPINE" | "WAIST" | "WHOLE") => GazeRange::Spine,
                    Some(other) => {
                        return Err(at(
                            n,
                            format!("influence {other:?} on <gaze id={id:?}> is not EYES, HEAD, NECK, CHEST or SPINE"),
                        ));
                    }
                };
                Kind::Gaze { target: target(need("target")?)?, range, speed: number("speed", 1.0, 0.1..=5.0)? }
            }
            "head" => {
                let kind = match need("lexeme")?.to_ascii_uppercase().as_str() {
                    "NOD" => HeadKind::Nod,
                    "SHAKE" => HeadKind::Shake,
                    "TILT" => HeadKind::Tilt,
                    other => {
                        return Err(at(n, format!("lexeme {other:?} on <head id={id:?}> is not NOD, SHAKE or TILT")));
                    }
                };
                Kind::Head {
                    kind,
                    repeats: number("repeats", 1.0, 0.5..=10.0)?,
                    amount_deg: number("amount", 0.5, 0.0..=1.0)? * 30.0,
                }
            }
            "animation" => Kind::Animation { name: need("name")?.to_string() },
            "reach" | "pointing" => Kind::Reach {
                target: target(need("target")?)?,
                hand: hand(n.attribute("hand").or(n.attribute("mode")))?,
                pointing: tag == "pointing",
            },
            _ => Kind::Locomotion { target: target(need("target")?)?, speed: number("speed", 1.3, 0.3..=4.0)? },
        };
        let mut sync: [Option<Sync>; 5] = Default::default();
        for (k, point) in SYNC_POINTS.iter().enumerate() {
            let Some(v) = n.attribute(*point) else { continue };
            sync[k] = Some(parse_sync(v).ok_or_else(|| {
                at(n, format!("{point}={v:?} on <{tag} id={id:?}> is neither seconds nor \"id:syncpoint[+/-seconds]\""))
            })?);
        }
        let p = doc.text_pos_at(n.range().start);
        behaviors.push(Behavior { id, kind, sync, line: p.row, column: p.col });
    }
    // References must name behaviors of the script.
    for b in &behaviors {
        for s in b.sync.iter().flatten() {
            if let Sync::Ref { id, .. } = s
                && !behaviors.iter().any(|x| &x.id == id)
            {
                return Err(BmlError {
                    line: b.line,
                    column: b.column,
                    message: format!("{:?} refers to {id:?}, which is not a behavior of this script", b.id),
                });
            }
        }
    }
    Ok(Script { id: root.attribute("id").unwrap_or("bml").to_string(), behaviors })
}

/// `1.5`, `g1:ready`, `h1:end+0.2`, `a1:start - 0.5`.
fn parse_sync(v: &str) -> Option<Sync> {
    let v = v.trim();
    if let Ok(t) = v.parse::<f32>() {
        return (t.is_finite() && t >= 0.0).then_some(Sync::At(t));
    }
    let (id, rest) = v.split_once(':')?;
    let split = rest.find(['+', '-']);
    let (point, offset) = match split {
        Some(i) => {
            let off: f32 = rest[i..].replace(' ', "").parse().ok()?;
            (rest[..i].trim(), off)
        }
        None => (rest.trim(), 0.0),
    };
    let point = SYNC_POINTS.iter().position(|p| *p == point)?;
    (!id.trim().is_empty() && offset.is_finite()).then(|| Sync::Ref { id: id.trim().to_string(), point, offset })
}

/// A behavior with its sync points in seconds.
#[derive(Clone, Debug, PartialEq)]
pub struct Timed {
    /// Its id.
    pub id: String,
    /// What it does.
    pub kind: Kind,
    /// start, ready, stroke, relax, end (seconds).
    pub times: [f32; 5],
    /// Where it is in the script.
    pub line: u32,
    /// Where it is in the script.
    pub column: u32,
}

/// Where the sync points fall within a behavior of `d` seconds (fractions of d, or fixed
/// blend times for gaze and reach).
fn template(kind: &Kind, d: f32) -> [f32; 5] {
    match kind {
        Kind::Gaze { .. } => {
            let r = 0.5f32.min(d * 0.5);
            [0.0, r, r, (d - 0.3).max(r), d]
        }
        Kind::Reach { .. } => {
            let b = (d * 0.27).min(0.6);
            [0.0, b, b, d - b, d]
        }
        Kind::Head { .. } => [0.0, 0.2 * d, 0.25 * d, 0.8 * d, d],
        Kind::Animation { .. } | Kind::Locomotion { .. } => [0.0, 0.1 * d, 0.5 * d, 0.9 * d, d],
    }
}

/// Natural length of a behavior in seconds (before `start`/`end` constraints stretch it):
/// gaze 2 s (held), head 0.6 s per swing, reach 2.2 s; `length` gives animations (the clip)
/// and locomotion (distance over speed), or `None` when it cannot (an unknown clip).
fn natural(kind: &Kind, length: &dyn Fn(&Kind) -> Option<f32>) -> Option<f32> {
    match kind {
        Kind::Gaze { .. } => Some(2.0),
        Kind::Head { repeats, .. } => Some(0.6 * repeats),
        Kind::Reach { .. } => Some(2.2),
        _ => length(kind),
    }
}

/// Resolves every sync point to seconds. `length` gives the length of animations (their clip)
/// and locomotion (their walk), `None` if it has none (an unknown clip name).
///
/// # Errors
/// An unknown clip, more than start and end (or one other point) constrained, an end before
/// its start, or references that go round in a circle — at the behavior's line and column.
pub fn schedule(script: &Script, length: &dyn Fn(&Kind) -> Option<f32>) -> Result<Vec<Timed>, BmlError> {
    let n = script.behaviors.len();
    let mut times: Vec<Option<[f32; 5]>> = vec![None; n];
    let err = |b: &Behavior, message: String| BmlError { line: b.line, column: b.column, message };
    let index = |id: &str| script.behaviors.iter().position(|b| b.id == id);
    let mut progress = true;
    while progress {
        progress = false;
        for (i, b) in script.behaviors.iter().enumerate() {
            if times[i].is_some() {
                continue;
            }
            // Resolve this behavior's constraints, if what they refer to is known.
            let mut fixed: Vec<(usize, f32)> = Vec::new();
            let mut waiting = false;
            for (k, s) in b.sync.iter().enumerate() {
                match s {
                    None => {}
                    Some(Sync::At(t)) => fixed.push((k, *t)),
                    Some(Sync::Ref { id, point, offset }) => match index(id).and_then(|j| times[j]) {
                        Some(t) => fixed.push((k, t[*point] + offset)),
                        None => waiting = true,
                    },
                }
            }
            if waiting {
                continue;
            }
            let d = natural(&b.kind, length).ok_or_else(|| match &b.kind {
                Kind::Animation { name } => {
                    err(b, format!("<animation id={:?}>: the behavior set has no clip {name:?}", b.id))
                }
                _ => err(b, format!("{:?}: its length is not known", b.id)),
            })?;
            let t = match fixed.as_slice() {
                [] => shift(template(&b.kind, d), 0.0),
                [(k, t)] => shift(template(&b.kind, d), t - template(&b.kind, d)[*k]),
                [(0, s), (4, e)] => {
                    if e <= s {
                        return Err(err(b, format!("{:?} ends ({e:.2} s) before it starts ({s:.2} s)", b.id)));
                    }
                    shift(template(&b.kind, e - s), *s)
                }
                _ => {
                    return Err(err(
                        b,
                        format!("{:?}: set start and end, or one sync point, not {}", b.id, fixed.len()),
                    ));
                }
            };
            if t[0] < -1e-4 {
                return Err(err(b, format!("{:?} would start {:.2} s before the script does", b.id, -t[0])));
            }
            times[i] = Some(t);
            progress = true;
        }
    }
    if let Some(i) = times.iter().position(Option::is_none) {
        let b = &script.behaviors[i];
        return Err(err(b, format!("{:?} waits on behaviors that wait on it (a circle of references)", b.id)));
    }
    Ok(script
        .behaviors
        .iter()
        .zip(times)
        .map(|(b, t)| Timed {
            id: b.id.clone(),
            kind: b.kind.clone(),
            times: t.unwrap_or([0.0; 5]),
            line: b.line,
            column: b.column,
        })
        .collect())
}

fn shift(t: [f32; 5], by: f32) -> [f32; 5] {
    t.map(|x| x + by)
}

/// What a performance plays on: the character and where its poses come from.
pub struct Stage<'a> {
    /// The character, prepared for the controllers.
    pub body: &'a Body,
    /// Its skeleton.
    pub skeleton: &'a Skeleton,
    /// The pose before any behavior at `t` seconds (an idle clip, or the rest pose).
    pub base: &'a dyn Fn(f32, &mut [Transform]),
    /// The pose of a named clip at `t` seconds into it; false if there is no such clip.
    pub animation: &'a dyn Fn(&str, f32, &mut [Transform]) -> bool,
    /// Scene objects by name (world metres).
    pub objects: &'a dyn Fn(&str) -> Option<Vec3>,
    /// The character's walking, for `locomotion` (none: scripts that walk are refused).
    pub walker: Option<&'a crate::behavior::locomotion::Walker>,
}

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
    let err = |b: &Timed, message: String| BmlError { line: b.line, column: b.column, message };
    let point = |b: &Timed, t: &Target| -> Result<Vec3, BmlError> {
        match t {
            Target::Point(p) => Ok(*p),
            Target::Object(name) => {
                (stage.objects)(name).ok_or_else(|| err(b, format!("{:?}: there is no scene object {name:?}", b.id)))
            }
        }
    };
    // Resolve everything first: nothing half-runs.
    let mut targets: Vec<Option<Vec3>> = Vec::with_capacity(timed.len());
    for b in timed {
        targets.push(match &b.kind {
            Kind::Gaze { target, .. } | Kind::Reach { target, .. } => Some(point(b, target)?),
            Kind::Locomotion { target, .. } => {
                if stage.walker.is_none_or(|w| w.gaits.is_empty()) {
                    return Err(err(b, format!("{:?}: the behavior set has no walking clip for this character", b.id)));
                }
                Some(point(b, target)?)
            }
            Kind::Animation { name } => {
                let mut probe = stage.skeleton.rest_local().to_vec();
                if !(stage.animation)(name, 0.0, &mut probe) {
                    return Err(err(b, format!("{:?}: the behavior set has no clip {name:?}", b.id)));
                }
                None
            }
            Kind::Head { .. } => None,
        });
    }
    let fps = if fps.is_finite() && fps > 0.0 { fps } else { 30.0 };
    let (body, skel) = (stage.body, stage.skeleton);
    // Walks, in start order, each from where the one before left the character; after a walk
    // everything plays where it ended (moved and turned there).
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
            let start = ((b.times[0] * fps).round() as usize).max(walks.last().map_or(0, |(s, r)| s + r.poses.len()));
            (stage.base)(start as f32 / fps, &mut standing);
            w.rig.relocate(skel, &mut standing, home, at, turn);
            let r = w.walk_to(skel, &standing, target, speed, fps).map_err(|e| err(b, format!("{:?}: {e}", b.id)))?;
            at = r.end;
            turn = r.end_heading - home_heading;
            places.push((start + r.poses.len(), home, at, turn));
            walks.push((start, r));
        }
    }
    let walked = walks.last().map_or(0, |(s, r)| s + r.poses.len());
    let end = timed.iter().map(|b| b.times[4]).fold(0.0f32, f32::max).max(walked as f32 / fps) + 0.5;
    let frames = (end * fps).ceil() as usize + 1;
    let mut scratch = body.scratch();
    let mut gazes: Vec<(usize, Gaze)> = timed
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
        .collect();
    let mut pose = skel.rest_local().to_vec();
    let mut layer = pose.clone();
    let mut out = Vec::with_capacity(frames);
    let dt = 1.0 / fps;
    for f in 0..frames {
        let t = f as f32 * dt;
        (stage.base)(t, &mut pose);
        // Animations, cross-faded.
        for b in timed {
            let Kind::Animation { name } = &b.kind else { continue };
            let [s, .., e] = b.times;
            if t < s || t > e {
                continue;
            }
            let w = ((t - s) / 0.2).min((e - t) / 0.2).clamp(0.0, 1.0);
            if (stage.animation)(name, t - s, &mut layer) {
                for (p, l) in pose.iter_mut().zip(&layer) {
                    p.rotation = p.rotation.slerp(l.rotation, w).normalize();
                    p.translation = p.translation.lerp(l.translation, w);
                }
            }
        }
        // Walking, or standing where the last walk ended.
        if let Some(w) = stage.walker {
            if let Some((s, r)) = walks.iter().find(|(s, r)| f >= *s && f < s + r.poses.len()) {
                pose.copy_from_slice(&r.poses[f - s]);
            } else if let Some(&(_, home, at, turn)) = places.iter().rev().find(|p| f >= p.0) {
                w.rig.relocate(skel, &mut pose, home, at, turn);
            }
        }
        // Gazes: the latest started one that is on holds; the others let go.
        let active = timed
            .iter()
            .enumerate()
            .filter(|(_, b)| matches!(b.kind, Kind::Gaze { .. }) && t >= b.times[0] && t <= b.times[4])
            .max_by(|a, b| a.1.times[0].total_cmp(&b.1.times[0]))
            .map(|(i, _)| i);
        for (i, g) in &mut gazes {
            match (Some(*i) == active, targets[*i]) {
                (true, Some(target)) => g.apply(body, skel, target, dt, &mut pose, &mut scratch),
                _ if t > timed[*i].times[0] && !g.settled_back() => g.release(body, skel, dt, &mut pose, &mut scratch),
                _ => {}
            }
        }
        // Reaches and pointing.
        for (b, target) in timed.iter().zip(&targets) {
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
            r.apply(body, skel, t - s, &mut pose, &mut scratch);
        }
        // Head movements over their span.
        for b in timed {
            let Kind::Head { kind, repeats, amount_deg } = &b.kind else { continue };
            let [s, .., e] = b.times;
            if t >= s && t <= e {
                let m = HeadMotion { kind: *kind, amount: *amount_deg, repeats: *repeats, duration: e - s };
                m.apply(body, skel, t - s, &mut pose, &mut scratch);
            }
        }
        out.push(pose.clone());
    }
    Ok(out)
}
