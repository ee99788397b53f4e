//! `retarget speak`: a character says a text. espeak-ng speaks it and reports its phonemes with
//! their times; those become the character's own mouth shapes through its automatic face map
//! (coarticulated, see `core::face::speech`), with blinks; the result is a GLB of the character
//! with one animation of its morph weights (and its jaw, where the jaw drives the mouth), and the
//! voice as a WAV beside it.

use std::{io::Write, path::PathBuf};

use clap::Args;
use retarget_core::{
    behavior::controllers::Body,
    face::{self, animate, speech},
    io::gltf,
    mapping::{self, JointMap},
    retarget,
};
use serde_json::json;

use super::{EXIT_INPUT, EXIT_OK, EXIT_OTHER, FrameArgs, fail, report_load_error, write_json};
use crate::{espeak, load, save};

/// `retarget speak`.
#[derive(Args, Debug)]
pub struct SpeakArgs {
    /// The character (GLB, glTF or VRM with morph targets or VRM expressions; any format with a
    /// jaw joint).
    #[arg(long)]
    pub target: PathBuf,
    /// What the character says.
    #[arg(long)]
    pub text: String,
    /// The espeak-ng voice (`en`, `en-us`, `de`, …; see `espeak-ng --voices`).
    #[arg(long, default_value = "en")]
    pub voice: String,
    /// The GLB to write; the voice is written beside it as a WAV of the same name.
    #[arg(long, value_name = "OUT.glb")]
    pub out: PathBuf,
    /// Animation samples per second.
    #[arg(long, default_value_t = 60.0)]
    pub fps: f32,
    /// Print one JSON object (phonemes, words, the morph targets driven, the files written).
    #[arg(long)]
    pub json: bool,
    /// Mapping file for the target: `.map.json` (its `face` section sets face shapes by hand, as
    /// the studio saves them), a Unity `.ht`, a Godot `.tres` (default: the automatic map).
    #[arg(long, value_name = "MAP")]
    pub target_map: Option<PathBuf>,
    /// Unit and axis overrides.
    #[command(flatten)]
    pub frame: FrameArgs,
}

/// `speak`: load, map the face, synthesise, animate, write the GLB and the WAV.
pub(super) fn run(a: &SpeakArgs, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    if !a.out.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("glb")) {
        return fail(err, EXIT_OTHER, format!("{}: speak writes a GLB (--out NAME.glb)", a.out.display()));
    }
    if !(1.0..=1000.0).contains(&a.fps) {
        return fail(err, EXIT_OTHER, format!("--fps {} is not between 1 and 1000", a.fps));
    }
    let imported = match load::load_path(&a.target, &a.frame.options()) {
        Ok(i) => i,
        Err(e) => return report_load_error(&e, err),
    };
    let map = match a.target_map.as_deref() {
        Some(_) => match crate::job::joint_map(&imported, &a.target, a.target_map.as_deref()) {
            Ok(m) => m,
            Err(e) => return super::fail_job(err, e),
        },
        None => JointMap::from_report(&mapping::auto_map_imported(&imported)),
    };
    let (sources, face_map) = face::face_map_of(&imported, &map);
    let visemes = face_map.entries.iter().filter(|e| e.group == face::FaceGroup::Viseme && !e.binds.is_empty()).count();
    if face_map.is_empty() || (visemes == 0 && sources.jaw.is_none()) {
        return fail(
            err,
            EXIT_INPUT,
            format!("{}: {}; it has no mouth shape or jaw to speak with", a.target.display(), face_map.summary),
        );
    }
    let spoken = match espeak::speak(&a.text, &a.voice) {
        Ok(s) => s,
        Err(e) => return fail(err, EXIT_OTHER, e),
    };
    let u = &spoken.utterance;
    let mut curves = speech::viseme_curves(u, a.fps);
    let seed = a.text.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3));
    speech::add_blinks(&mut curves, &speech::blink_times(u.duration, seed));
    let anim = animate::animate(&curves, &face_map, &sources);
    let mut poses =
        animate::jaw_poses(&imported.skeleton, &imported.frame, sources.jaw, anim.jaw.as_deref(), curves.frames);
    // A humanoid nods at each phrase (the head controller's nod, small).
    let nods = match Body::new(&imported.skeleton, &imported.frame, &map) {
        Ok(body) => crate::bml::speech_nods(&body, &imported.skeleton, u, a.fps, &mut poses),
        Err(_) => 0,
    };
    let clip = match retarget::poses_to_clip("speak", 1.0 / a.fps, &imported.skeleton, &poses) {
        Ok(c) => c,
        Err(e) => return fail(err, EXIT_OTHER, format!("cannot build the animation: {e}")),
    };
    let glb = match gltf::export_glb_with_morphs(&imported, &clip, &anim.morphs) {
        Ok(b) => b,
        Err(e) => return fail(err, EXIT_OTHER, format!("{}: cannot write the GLB: {e}", a.out.display())),
    };
    let wav_path = a.out.with_extension("wav");
    if let Err(e) = save::write_output(&a.out, &[&glb]) {
        return fail(err, EXIT_OTHER, format!("{}: cannot write: {e}", a.out.display()));
    }
    if let Err(e) = save::write_output(&wav_path, &[&espeak::wav(&spoken.samples, spoken.sample_rate)]) {
        return fail(err, EXIT_OTHER, format!("{}: cannot write: {e}", wav_path.display()));
    }
    let driven: Vec<String> = anim
        .morphs
        .meshes
        .iter()
        .flat_map(|(m, n, w)| {
            let moving: Vec<usize> = (0..*n).filter(|t| w.chunks(*n).any(|c| c[*t] > 1e-4)).collect();
            moving.into_iter().map(move |t| (*m, t))
        })
        .map(|(m, t)| {
            sources.targets.iter().find(|x| x.mesh == m && x.index == t).map_or_else(
                || format!("meshes[{m}] target {t}"),
                |x| format!("{}/{}", x.mesh_name, x.name.as_deref().unwrap_or("?")),
            )
        })
        .collect();
    let r = if a.json {
        let phones: Vec<_> = u
            .phones
            .iter()
            .map(|p| json!({"phoneme": p.symbol, "start": p.start, "end": p.end, "viseme": speech::viseme_of(&p.symbol)}))
            .collect();
        let words: Vec<_> = u.words.iter().map(|w| json!({"word": w.text, "start": w.start, "end": w.end})).collect();
        write_json(
            out,
            &json!({
                "target": a.target.display().to_string(),
                "duration": u.duration,
                "fps": a.fps,
                "phonemes": phones,
                "words": words,
                "morphTargets": driven,
                "jaw": sources.jaw_name,
                "nods": nods,
                "face": face_map.summary,
                "glb": a.out.display().to_string(),
                "wav": wav_path.display().to_string(),
            }),
        )
    } else {
        writeln!(
            out,
            "{}: {:.2} s, {} phonemes, {} words; face: {}\nMoves {} morph targets{}; the head nods {} times\nWrote {} and {}",
            a.target.display(),
            u.duration,
            u.phones.len(),
            u.words.len(),
            face_map.summary,
            driven.len(),
            anim.jaw
                .as_ref()
                .map_or(String::new(), |_| format!(" and the jaw ({})", sources.jaw_name.as_deref().unwrap_or("?"))),
            nods,
            a.out.display(),
            wav_path.display()
        )
    };
    if let Err(e) = r {
        return fail(err, EXIT_OTHER, format!("cannot write the output: {e}"));
    }
    EXIT_OK
}
