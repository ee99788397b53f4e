//! `retarget bml` as a job: read and schedule a BML script, move the behavior set's clips it
//! names (and the idle, as the base) onto the character, perform it with core's controllers,
//! bake the poses into a clip and write it as BVH or GLB.

use std::path::Path;

use glam::Vec3;
use retarget_core::{
    Clip, Transform,
    behavior::{
        bml::{self, Kind, Script, Timed},
        controllers::Body,
        locomotion::{self, Walker},
    },
    retarget::{self, RetargetOptions},
};

use crate::{
    behaviors::{self, BehaviorSet, ExportFormat, Mapped, Transferred},
    job::{self, JobError},
};

/// What to perform, on what, and where to write it.
#[derive(Clone, Copy, Debug)]
pub struct BmlRequest<'a> {
    /// The character.
    pub target: &'a Path,
    /// The script.
    pub script: &'a Path,
    /// The output file.
    pub out: &'a Path,
    /// What the output file is.
    pub format: ExportFormat,
    /// Named scene objects for targets (world metres).
    pub objects: &'a [(String, Vec3)],
    /// Mapping file for the target (`None`: the automatic map).
    pub target_map: Option<&'a Path>,
    /// The behavior set whose clips `animation` plays (`None`: the built-in one).
    pub set: Option<&'a Path>,
    /// Frames per second of the output.
    pub fps: f32,
}

/// What a performance wrote.
#[derive(Clone, Debug)]
pub struct Performance {
    /// Frames written.
    pub frames: usize,
    /// The script's behaviors with their sync points in seconds.
    pub timed: Vec<Timed>,
}

/// Reads, schedules and performs the script on the character and writes the result to
/// `req.out` (atomically).
///
/// # Errors
/// [`JobError::Input`] when the script, the set or the character cannot be read or is
/// malformed, or the script cannot be scheduled or performed (a target names no object, ...);
/// [`JobError::Other`] when the character is not a humanoid, cannot perform behaviors, or the
/// output cannot be built or written.
pub fn perform_script(req: &BmlRequest<'_>) -> Result<Performance, JobError> {
    let text = std::fs::read(req.script)
        .map(|b| String::from_utf8_lossy(&b).into_owned())
        .map_err(|e| JobError::Input(format!("{}: cannot read the script: {e}", req.script.display())))?;
    let script = bml::parse(&text).map_err(|e| JobError::Input(format!("{}: {e}", req.script.display())))?;
    let set = behaviors::load_set(req.set).map_err(JobError::Input)?;
    let (tgt, map) = job::load_mapped(req.target, req.target_map)?;
    let body = Body::new(&tgt.skeleton, &tgt.frame, &map)
        .map_err(|e| JobError::Other(format!("{}: cannot perform behaviors: {e}", req.target.display())))?;
    let target = Mapped { imported: std::sync::Arc::new(tgt), map };
    let moved = moved_clips(&set, &script, &target);
    let walks = script.behaviors.iter().any(|b| matches!(b.kind, Kind::Locomotion { .. }));
    let walker = if walks { behaviors::walker(&set, &target) } else { None };
    let (timed, poses) = perform(req, &script, &body, &target, &moved, walker.as_ref())?;
    let skel = &target.imported.skeleton;
    let name = req.script.file_stem().and_then(|s| s.to_str()).unwrap_or("bml");
    let baked = retarget::poses_to_clip(name, 1.0 / req.fps.max(1.0), skel, &poses)
        .map_err(|e| JobError::Other(format!("cannot build the clip: {e}")))?;
    let bytes = behaviors::encode(&target.imported, &target.map, &baked, req.format)
        .map_err(|e| JobError::Other(format!("cannot write the output: {e}")))?;
    crate::save::write_atomic(req.out, &bytes)
        .map_err(|e| JobError::Other(format!("{}: cannot write: {e}", req.out.display())))?;
    Ok(Performance { frames: poses.len(), timed })
}

/// The clips the script names, and the idle, moved onto the character (those that fail to
/// move are left out).
fn moved_clips(set: &BehaviorSet, script: &Script, target: &Mapped) -> Vec<Transferred> {
    let wanted: Vec<usize> = (0..set.clips.len())
        .filter(|&i| {
            let n = &set.clips[i].name;
            n == "idle" || script.behaviors.iter().any(|b| matches!(&b.kind, Kind::Animation { name } if name == n))
        })
        .collect();
    behaviors::transfer_set(set, &wanted, target, RetargetOptions::default())
        .into_iter()
        .filter_map(Result::ok)
        .collect()
}

/// Schedules the script (animations as long as their clips, walks as long as the walker takes
/// from where the character stands) and plays it at `req.fps`: the sync points and one local
/// pose per frame.
fn perform(
    req: &BmlRequest<'_>,
    script: &Script,
    body: &Body,
    target: &Mapped,
    moved: &[Transferred],
    walker: Option<&Walker>,
) -> Result<(Vec<Timed>, Vec<Vec<Transform>>), JobError> {
    let clip = |name: &str| moved.iter().find(|t| t.name == name).map(|t| &t.clip);
    let objects = |name: &str| req.objects.iter().find(|(n, _)| n == name).map(|(_, p)| *p);
    let skel = &target.imported.skeleton;
    let base = |t: f32, p: &mut [Transform]| match clip("idle") {
        Some(c) if c.duration() > 0.0 => c.sample(skel, t % c.duration(), p),
        _ => p.copy_from_slice(skel.rest_local()),
    };
    let timed = bml::schedule(script, &|k| match k {
        Kind::Animation { name } => clip(name).map(Clip::duration),
        Kind::Locomotion { target, speed } => {
            let to = match target {
                bml::Target::Point(p) => Some(*p),
                bml::Target::Object(name) => objects(name),
            };
            // How long the walk from where the character stands takes.
            Some(match (walker, to) {
                (Some(w), Some(to)) => {
                    let mut standing = skel.rest_local().to_vec();
                    base(0.0, &mut standing);
                    let (at, heading) = w.rig.placement(skel, &standing);
                    let walk = locomotion::Walk { waypoints: vec![to], speed: *speed, fps: req.fps };
                    locomotion::duration(&w.gaits, at, heading, &walk)
                }
                _ => 4.0,
            })
        }
        _ => None,
    })
    .map_err(|e| JobError::Input(format!("{}: {e}", req.script.display())))?;
    let animation = |name: &str, t: f32, p: &mut [Transform]| match clip(name) {
        Some(c) => {
            c.sample(skel, t.min(c.duration()), p);
            true
        }
        None => false,
    };
    let stage = bml::Stage { body, skeleton: skel, base: &base, animation: &animation, objects: &objects, walker };
    let poses =
        bml::perform(&stage, &timed, req.fps).map_err(|e| JobError::Input(format!("{}: {e}", req.script.display())))?;
    Ok((timed, poses))
}
