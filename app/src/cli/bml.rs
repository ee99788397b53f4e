//! `retarget bml`: perform a BML script on a character and write it as BVH or GLB.

use std::{io::Write, path::PathBuf};

use clap::Args;

use super::{EXIT_OK, EXIT_OTHER, fail, fail_job, output_format};
use crate::bml::{self, BmlRequest};

/// `retarget bml`.
#[derive(Args, Debug)]
pub struct BmlArgs {
    /// The character (BVH, glTF, GLB, VRM, FBX).
    #[arg(long)]
    pub target: PathBuf,
    /// The script (BML 1.0 subset: gaze, head, animation, reach, pointing).
    #[arg(long)]
    pub script: PathBuf,
    /// Output file: `.bvh` or `.glb`.
    #[arg(long)]
    pub out: PathBuf,
    /// A named scene object for targets, `NAME=X,Y,Z` in metres (repeatable).
    #[arg(long = "object", value_name = "NAME=X,Y,Z", value_parser = parse_object)]
    pub objects: Vec<(String, glam::Vec3)>,
    /// Mapping file for the target: `.map.json`, a Unity `.ht`, a Godot `.tres`, or a VRM file whose
    /// own humanoid table names the joints (default: the automatic map).
    #[arg(long, value_name = "MAP")]
    pub target_map: Option<PathBuf>,
    /// The behavior set whose clips `animation` plays (default: the built-in one).
    #[arg(long, value_name = "DIR_OR_MANIFEST")]
    pub set: Option<PathBuf>,
    /// Frames per second of the output.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f32,
}

/// Parses `NAME=X,Y,Z`.
fn parse_object(s: &str) -> Result<(String, glam::Vec3), String> {
    let (name, xyz) = s.split_once('=').ok_or_else(|| format!("{s:?} is not NAME=X,Y,Z"))?;
    let v: Vec<f32> = xyz
        .split(',')
        .map(|x| x.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("{xyz:?} is not three numbers"))?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|c| c.is_finite()) && !name.trim().is_empty() => {
            Ok((name.trim().to_string(), glam::Vec3::new(*x, *y, *z)))
        }
        _ => Err(format!("{s:?} is not NAME=X,Y,Z")),
    }
}

/// `bml`: check the output's extension and the frame rate, perform, print what was written
/// and when each behavior's sync points fall.
pub(super) fn run(a: &BmlArgs, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let Some(format) = output_format(&a.out) else {
        return fail(err, EXIT_OTHER, format!("{}: the output must be .bvh, .glb or .vrma", a.out.display()));
    };
    if !(1.0..=240.0).contains(&a.fps) {
        return fail(err, EXIT_OTHER, format!("--fps {} is outside 1 to 240 frames per second", a.fps));
    }
    let req = BmlRequest {
        target: &a.target,
        script: &a.script,
        out: &a.out,
        format,
        objects: &a.objects,
        target_map: a.target_map.as_deref(),
        set: a.set.as_deref(),
        fps: a.fps,
    };
    let done = match bml::perform_script(&req) {
        Ok(d) => d,
        Err(e) => return fail_job(err, e),
    };
    let _ = writeln!(out, "wrote {} ({} frames at {} fps)", a.out.display(), done.frames, a.fps);
    for t in &done.timed {
        let [s0, r, st, re, e] = t.times;
        let _ =
            writeln!(out, "  {:12} start {s0:6.2}  ready {r:6.2}  stroke {st:6.2}  relax {re:6.2}  end {e:6.2}", t.id);
    }
    for (id, words) in &done.words {
        let said: Vec<String> = words.iter().map(|(w, t)| format!("{w} {t:.3}")).collect();
        let _ = writeln!(out, "  {id:12} words: {}", said.join(", "));
    }
    if let Some(voice) = &done.voice {
        let (morphs, jaw) = done.face.unwrap_or((0, false));
        let face = match (morphs, jaw) {
            (0, false) => "the character has no mouth shape or jaw to move".to_string(),
            (n, true) => format!("{n} morph targets and the jaw move"),
            (n, false) => format!("{n} morph targets move"),
        };
        let _ = writeln!(out, "speech: {face}; the voice is {}", voice.display());
    }
    EXIT_OK
}
