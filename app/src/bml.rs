//! `retarget bml` as a job: read and schedule a BML script, move the behavior set's clips it
//! names (and the idle, as the base) onto the character, speak its speeches (espeak-ng, whose
//! word times place the speech marks), perform it with core's controllers, put the speech on
//! the character's face (its morph targets and jaw, through its face map), bake the poses into a
//! clip and write it as BVH or GLB, the voice as a WAV beside it.

use std::path::Path;

use glam::Vec3;
use retarget_core::{
    Clip, Transform,
    behavior::{
        bml::{self, Kind, Script, Timed},
        controllers::{Body, HeadKind, HeadMotion},
        locomotion::{self, Walker},
    },
    face::{self, animate, speech},
    io::gltf::MorphWeights,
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
    /// The voice, where the script speaks: the WAV written beside the output.
    pub voice: Option<std::path::PathBuf>,
    /// Where the script speaks: how many of the character's morph targets its face moves and
    /// whether the jaw does.
    pub face: Option<(usize, bool)>,
    /// Each speech's words with the times (seconds into the performance) they were said.
    pub words: Vec<(String, Vec<(String, f32)>)>,
}

/// Each speech of the script (by behavior index), spoken.
pub type Spoken = Vec<(usize, crate::espeak::Speech)>;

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
    let spoken = speak(&script).map_err(JobError::Other)?;
    let (timed, mut poses) = perform(req, &script, &body, &target, &moved, walker.as_ref(), &spoken)?;
    let faces = timed.iter().any(|b| matches!(b.kind, Kind::Face { .. }));
    let (morphs, face) = if spoken.is_empty() && !faces {
        (MorphWeights::default(), None)
    } else {
        face_track((&target.imported, &target.map, &body), &timed, &spoken, req.fps, &mut poses)
    };
    let skel = &target.imported.skeleton;
    let name = req.script.file_stem().and_then(|s| s.to_str()).unwrap_or("bml");
    let baked = retarget::poses_to_clip(name, 1.0 / req.fps.max(1.0), skel, &poses)
        .map_err(|e| JobError::Other(format!("cannot build the clip: {e}")))?;
    let bytes = if morphs.meshes.is_empty() || req.format != ExportFormat::Glb {
        behaviors::encode(&target.imported, &target.map, &baked, req.format)
    } else {
        retarget_core::io::gltf::export_glb_with_morphs(&target.imported, &baked, &morphs).map_err(|e| e.to_string())
    }
    .map_err(|e| JobError::Other(format!("cannot write the output: {e}")))?;
    crate::save::write_atomic(req.out, &bytes)
        .map_err(|e| JobError::Other(format!("{}: cannot write: {e}", req.out.display())))?;
    let voice = if spoken.is_empty() {
        None
    } else {
        let path = req.out.with_extension("wav");
        let (rate, samples) = mix(&timed, &spoken, poses.len() as f32 / req.fps.max(1.0));
        crate::save::write_atomic(&path, &crate::espeak::wav(&samples, rate))
            .map_err(|e| JobError::Other(format!("{}: cannot write: {e}", path.display())))?;
        Some(path)
    };
    let words = spoken
        .iter()
        .map(|(i, sp)| {
            let at = timed[*i].times[0];
            (timed[*i].id.clone(), sp.utterance.words.iter().map(|w| (w.text.clone(), at + w.start)).collect())
        })
        .collect();
    Ok(Performance { frames: poses.len(), timed, voice, face, words })
}

/// Speaks every `<speech>` of the script (espeak-ng, English).
///
/// # Errors
/// Where espeak-ng is missing or fails: which speech, and why.
pub fn speak(script: &Script) -> Result<Spoken, String> {
    let mut out = Vec::new();
    for (i, b) in script.behaviors.iter().enumerate() {
        if let Kind::Speech { text, .. } = &b.kind {
            let s = crate::espeak::speak(text, "en").map_err(|e| format!("<speech id={:?}>: {e}", b.id))?;
            out.push((i, s));
        }
    }
    Ok(out)
}

/// The speech of behavior `kind` (its text's first speaking), where the script said it.
#[must_use]
pub fn said<'s>(script: &Script, spoken: &'s Spoken, kind: &Kind) -> Option<&'s crate::espeak::Speech> {
    let Kind::Speech { text, .. } = kind else { return None };
    spoken
        .iter()
        .find(|(i, _)| matches!(&script.behaviors[*i].kind, Kind::Speech { text: t, .. } if t == text))
        .map(|(_, s)| s)
}

/// How far the head nods at the start of a spoken phrase, degrees, and how long the nod takes.
const SPEECH_NOD: (f32, f32) = (4.0, 0.5);

/// The head controller's small nod at each phrase of `u` ([`speech::nod_times`]), on `poses`
/// (`fps` apart); returns how many nods.
pub fn speech_nods(
    body: &Body,
    skeleton: &retarget_core::Skeleton,
    u: &speech::Utterance,
    fps: f32,
    poses: &mut [Vec<Transform>],
) -> usize {
    let times = speech::nod_times(u);
    let mut scratch = body.scratch();
    let nod = HeadMotion { kind: HeadKind::Nod, amount: SPEECH_NOD.0, repeats: 1.0, duration: SPEECH_NOD.1 };
    for &t in &times {
        let first = (t * fps).ceil() as usize;
        for (f, pose) in poses.iter_mut().enumerate().skip(first).take((SPEECH_NOD.1 * fps) as usize + 1) {
            nod.apply(body, skeleton, f as f32 / fps - t, pose, &mut scratch);
        }
    }
    times.len()
}

/// The script's face: the speeches' phonemes on one timeline (each at its scheduled start),
/// coarticulated, its `faceLexeme`s eased in and out, and blinks, onto the character's own morph
/// targets (returned) and its jaw (turned in `poses`); a small nod of the head at each spoken
/// phrase. Also what moved: the targets and whether the jaw did.
pub fn face_track(
    (im, map, body): (&retarget_core::Imported, &retarget_core::mapping::JointMap, &Body),
    timed: &[Timed],
    spoken: &Spoken,
    fps: f32,
    poses: &mut [Vec<Transform>],
) -> (MorphWeights, Option<(usize, bool)>) {
    let fps = fps.max(1.0);
    let duration = poses.len() as f32 / fps;
    let parts: Vec<(f32, &speech::Utterance)> =
        spoken.iter().map(|(i, s)| (timed[*i].times[0], &s.utterance)).collect();
    let u = speech::merge(&parts, duration);
    let mut curves = speech::viseme_curves_over(&u, fps, poses.len());
    add_expressions(&mut curves, timed);
    speech::add_blinks(&mut curves, &speech::blink_times(duration, poses.len() as u64));
    speech_nods(body, &im.skeleton, &u, fps, poses);
    let (sources, face_map) = face::face_map_of(im, map);
    let anim = animate::animate(&curves, &face_map, &sources);
    let jaw = match (sources.jaw, anim.jaw.as_deref()) {
        (Some(j), Some(opening)) => {
            animate::open_jaw(&im.skeleton, &im.frame, j, opening, poses);
            true
        }
        _ => false,
    };
    let moved =
        anim.morphs.meshes.iter().map(|(_, n, w)| (0..*n).filter(|t| w.chunks(*n).any(|c| c[*t] > 1e-4)).count()).sum();
    (anim.morphs, Some((moved, jaw)))
}

/// Adds each `faceLexeme` of the script to `curves`: its amount, eased in from its start to its
/// ready point and out from its relax point to its end.
fn add_expressions(curves: &mut speech::FaceCurves, timed: &[Timed]) {
    let ease = retarget_core::math::smoothstep;
    for b in timed {
        let Kind::Face { shape, amount, .. } = b.kind else { continue };
        let [s, ready, _, relax, e] = b.times;
        let env = |t: f32| {
            if t <= s || t >= e {
                0.0
            } else if t < ready {
                ease((t - s) / (ready - s).max(1e-6))
            } else if t > relax {
                ease((e - t) / (e - relax).max(1e-6))
            } else {
                1.0
            }
        };
        let frames = curves.frames;
        let at = match curves.curves.iter().position(|(n, _)| *n == shape) {
            Some(i) => i,
            None => {
                curves.curves.push((shape, vec![0.0; frames]));
                curves.curves.len() - 1
            }
        };
        let fps = curves.fps;
        for (f, w) in curves.curves[at].1.iter_mut().enumerate() {
            *w += amount * env(f as f32 / fps);
        }
    }
}

/// The voices of the speeches, each at its scheduled start, mixed into one mono track `duration`
/// seconds long (at the first speech's sample rate).
#[must_use]
pub fn mix(timed: &[Timed], spoken: &Spoken, duration: f32) -> (u32, Vec<i16>) {
    let rate = spoken.first().map_or(22_050, |(_, s)| s.sample_rate);
    let mut out = vec![0i32; (duration * rate as f32).ceil() as usize];
    for (i, s) in spoken {
        let at = (timed[*i].times[0] * rate as f32).round() as usize;
        for (k, v) in s.samples.iter().enumerate() {
            if let Some(o) = out.get_mut(at + k) {
                *o += i32::from(*v);
            }
        }
    }
    (rate, out.into_iter().map(|v| v.clamp(i32::from(i16::MIN), i32::from(i16::MAX)) as i16).collect())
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
    spoken: &Spoken,
) -> Result<(Vec<Timed>, Vec<Vec<Transform>>), JobError> {
    let said = |k: &Kind| said(script, spoken, k);
    let clip = |name: &str| moved.iter().find(|t| t.name == name).map(|t| &t.clip);
    let objects = |name: &str| req.objects.iter().find(|(n, _)| n == name).map(|(_, p)| *p);
    let skel = &target.imported.skeleton;
    let base = |t: f32, p: &mut [Transform]| match clip("idle") {
        Some(c) if c.duration() > 0.0 => c.sample(skel, t % c.duration(), p),
        _ => p.copy_from_slice(skel.rest_local()),
    };
    let word_start = |k: &Kind, at: usize| said(k).and_then(|s| s.utterance.time_at_char(at));
    let timed = bml::schedule_with(
        script,
        &|k| match k {
            Kind::Speech { .. } => said(k).map(|s| s.utterance.duration),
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
        },
        &word_start,
    )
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
