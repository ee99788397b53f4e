//! Acceptance (issue 25, point 5 of the list): `retarget transfer` of a CMU walk onto every
//! labelled humanoid character of models/ and characters/ writes a GLB that the Khronos validator
//! passes (no error, even where the character's own file has some), that holds the character's
//! meshes (as many triangles as the character has), and in which, re-imported and read at the
//! labelled joints, both feet travel (no frozen or collapsed legs) and, with foot plants, slide
//! at most 1.2x the source's (without them at least a tenth of it). The slide is measured on the
//! written file, re-imported: each foot's heel or toe speed (the slower where both are down) on
//! the frames where the source foot is down, in each character's own leg lengths per second.

use glam::Vec3;
use retarget_tests::{
    Validation, character_files, corpus, in_parallel, labels, load, positions_at, run_cli, validate_gltf,
};
use serde_json::Value;

const WALK: &str = "bvh/cmu_cgspeed_12_03_walk.bvh";

/// IK tolerance allowed above 1.2x the source's slide, leg lengths per second (as in every slide
/// bar of the project).
const SLIDE_ALLOWANCE: f32 = 0.005;

/// Model-space positions of `im`'s joints at every `period` of `clip` (`frames` of them).
fn frames_of(im: &retarget_core::Imported, clip: &retarget_core::Clip, frames: usize, period: f32) -> Vec<Vec<Vec3>> {
    (0..frames).map(|f| positions_at(im, clip, (f as f32 * period).min(clip.duration()))).collect()
}

/// A character's feet, read at its labelled joints: (heel, toes) per side and the leg length.
struct Feet {
    joints: [(usize, usize); 2],
    leg: f32,
}

fn feet(im: &retarget_core::Imported, file: &std::path::Path) -> Option<Feet> {
    let l = labels(file);
    let joint =
        |bone: &str| l.pointer(&format!("/map/{bone}")).and_then(Value::as_str).and_then(|n| im.skeleton.find(n));
    let side = |s: &str| {
        let heel = joint(&format!("{s}Foot"))?;
        Some((heel, joint(&format!("{s}Toes")).unwrap_or(heel)))
    };
    let rest = im.skeleton.rest_positions();
    let leg = rest[joint("leftUpperLeg")?].distance(rest[joint("leftFoot")?]).max(1e-6);
    Some(Feet { joints: [side("left")?, side("right")?], leg })
}

/// Mean slide of the target's feet on the frames where the source's are down, and the
/// source's own, each in its leg lengths per second.
fn slide(src: (&[Vec<Vec3>], &Feet, Vec3), tgt: (&[Vec<Vec3>], &Feet, Vec3), period: f32) -> (f32, f32) {
    let speed = |pts: &[Vec<Vec3>], j: usize, f: usize, up: Vec3, leg: f32| {
        let d = pts[f][j] - pts[f - 1][j];
        (d - up * d.dot(up)).length() / period / leg
    };
    let (mut sum_t, mut sum_s, mut n) = (0.0, 0.0, 0usize);
    for side in 0..2 {
        let (sh, st) = src.1.joints[side];
        let (th, tt) = tgt.1.joints[side];
        let column = |pts: &[Vec<Vec3>], j: usize| pts.iter().map(|p| p[j]).collect::<Vec<_>>();
        let down = retarget_core::retarget::footplant::foot_contacts(
            &column(src.0, sh),
            &column(src.0, st),
            src.1.leg,
            period,
        );
        for f in 1..src.0.len().min(tgt.0.len()) {
            let mut best: Option<(f32, f32)> = None;
            for (k, (sj, tj)) in [(sh, th), (st, tt)].into_iter().enumerate() {
                if down[k][f] && down[k][f - 1] {
                    let v = (speed(tgt.0, tj, f, tgt.2, tgt.1.leg), speed(src.0, sj, f, src.2, src.1.leg));
                    best = Some(best.map_or(v, |(t, s)| (t.min(v.0), s.min(v.1))));
                }
            }
            if let Some((t, s)) = best {
                sum_t += t;
                sum_s += s;
                n += 1;
            }
        }
    }
    let n = n.max(1) as f32;
    (sum_t / n, sum_s / n)
}

/// Runs `retarget transfer` of the walk onto `target` (`extra` arguments after it).
fn transfer(
    c: &std::path::Path,
    target: &std::path::Path,
    out: &std::path::Path,
    extra: &[&str],
) -> Result<(), String> {
    let mut args: Vec<&std::ffi::OsStr> = vec![
        "transfer".as_ref(),
        "--source".as_ref(),
        c.join(WALK).into_os_string().leak(),
        "--target".as_ref(),
        target.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ];
    args.extend(extra.iter().map(|a| std::ffi::OsStr::new(*a)));
    let (code, _, err) = run_cli(&args);
    if code == 0 { Ok(()) } else { Err(format!("transfer exit {code}: {err}")) }
}

/// What is wrong with one target's transfer (empty: nothing).
fn check(c: &std::path::Path, target: &std::path::Path, dir: &std::path::Path) -> Vec<String> {
    let name = target.file_name().and_then(|n| n.to_str()).unwrap_or("?").to_string();
    let out = dir.join(format!("{name}.glb"));
    let free = dir.join(format!("{name}.free.glb"));
    if let Err(e) = transfer(c, target, &out, &[]).and_then(|()| transfer(c, target, &free, &["--no-footplant"])) {
        return vec![format!("{name}: {e}")];
    }
    let mut problems = Vec::new();
    let errors = |f: &std::path::Path| match validate_gltf(f) {
        Validation::Report(n, _) => n,
        Validation::Unavailable(_) => 0,
    };
    let written_errors = errors(&out);
    if written_errors > 0 {
        problems.push(format!("{name}: {written_errors} validator errors in the written GLB"));
    }
    let original = load(target);
    let written = load(&out);
    let tris = |im: &retarget_core::Imported| im.meshes.iter().map(|m| m.triangle_count()).sum::<usize>();
    if tris(&written) != tris(&original) {
        problems.push(format!("{name}: {} triangles written, the character has {}", tris(&written), tris(&original)));
    }
    // The walk, read at the labelled joints of the re-imported file.
    let (Some(tf), Some(clip)) = (feet(&written, target), written.clips.last()) else {
        problems.push(format!("{name}: the written file lacks a labelled leg joint or its clip"));
        return problems;
    };
    let src_file = c.join(WALK);
    let src = load(&src_file);
    let (Some(sf), Some(src_clip)) = (feet(&src, &src_file), src.clips.first()) else {
        return vec![format!("{name}: the walk lacks its labelled feet")];
    };
    let (frames, period) = (src_clip.frame_count(), src_clip.frame_period());
    let sp = frames_of(&src, src_clip, frames, period);
    let tp = frames_of(&written, clip, frames, period);
    let (up, src_up) = (written.frame.up.vector(), src.frame.up.vector());
    let (t, s) = slide((&sp, &sf, src_up), (&tp, &tf, up), period);
    if t > 1.2 * s + SLIDE_ALLOWANCE {
        problems.push(format!("{name}: with foot plants the feet slide {t:.4} leg lengths/s, the source {s:.4}"));
    }
    let free_im = load(&free);
    if let Some(free_clip) = free_im.clips.last() {
        let fp = frames_of(&free_im, free_clip, frames, period);
        let (t0, _) = slide((&sp, &sf, src_up), (&fp, &tf, up), period);
        if t0 < 0.1 * s {
            problems.push(format!("{name}: without foot plants the feet slide only {t0:.4} (source {s:.4}): frozen?"));
        }
    }
    let moved = |foot: usize| -> f32 {
        tp.windows(2)
            .map(|w| {
                let d = w[1][foot] - w[0][foot];
                (d - up * d.dot(up)).length()
            })
            .sum()
    };
    for (side, (foot, _)) in ["left", "right"].into_iter().zip(tf.joints) {
        if moved(foot) < tf.leg {
            problems.push(format!("{name}: the {side} foot travels only {:.2} leg lengths", moved(foot) / tf.leg));
        }
    }
    println!("{name}: slide {t:.4} leg lengths/s with foot plants, source {s:.4} ({:.2}x)", t / s.max(1e-6));
    problems
}

#[test]
fn a_walk_onto_every_humanoid_character_writes_a_valid_walking_glb() {
    let Some(c) = corpus("a_walk_onto_every_humanoid_character_writes_a_valid_walking_glb") else { return };
    let mut targets = character_files(&c);
    targets.retain(|f| labels(f).get("humanoid").and_then(Value::as_bool) == Some(true));
    let dir = tempfile::tempdir().expect("tempdir");
    let problems: Vec<String> =
        in_parallel(&targets, |t| check(&c, t, dir.path())).into_iter().flat_map(|(_, p)| p).collect();
    println!("{} humanoid characters, {} problems", targets.len(), problems.len());
    assert!(targets.len() >= 25, "expected the character corpus, found {}", targets.len());
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
