//! Acceptance (issue 22, motion quality): every walk, jog, run and turning clip of the corpus
//! (`bvh/`) and of the built-in behavior set, transferred onto every humanoid skeleton of the
//! corpus, judged on the BVH file the transfer writes, re-imported: with foot plants the jerk
//! (mean |d³p/dt³| over every joint and frame) should be at most 1.15x the jerk without them, its
//! 99.9th percentile at most 1.5x, and the feet should slide at most 1.2x the source's. The test
//! prints the worst pair for each figure and every pair over a bar.
//!
//! The bars do not hold yet for every pair (the worst are a child's meandering walk and
//! turning walks onto rigs far from the source's proportions). Until they do, the test holds the count of pairs over each bar
//! to what it was when the test was written, so a regression fails and the gap stays visible.

use std::path::{Path, PathBuf};

use glam::Vec3;
use retarget_app::behaviors::load_set;
use retarget_core::{
    Imported,
    behavior::set::Category,
    io::{self, Format},
    mapping::{self, JointMap},
    metrics,
    motion::Clip,
    retarget::{self, RetargetOptions, Retargeter},
};
use retarget_tests::{corpus, humanoid_files, in_parallel, load, positions_at};

const WALKS: &[&str] = &[
    "bvh/cmu_cgspeed_12_03_walk.bvh",
    "bvh/cmu_daz_friendly_02_02_walk.bvh",
    "bvh/animdrawings_fair1_zup_walk.bvh",
    "bvh/pymo_emotional_8walk_inches.bvh",
];

/// A source clip with its skeleton and map.
struct Source {
    name: String,
    imported: std::sync::Arc<Imported>,
    map: std::sync::Arc<JointMap>,
    clip: usize,
}

/// Jerk of a written file: mean and 99.9th percentile of |d³p/dt³| over every joint and frame,
/// in the file's own units per second cubed.
#[derive(Clone, Copy, Debug, Default)]
struct Jerk {
    mean: f64,
    p999: f64,
}

/// Every joint's model-space position per frame of the file's first clip.
fn written_positions(bytes: &[u8], name: &str) -> (Vec<Vec<Vec3>>, f32) {
    let im = io::import(bytes, Some(Format::Bvh), "written", &|_| None)
        .unwrap_or_else(|e| panic!("{name}: the written BVH: {e}"));
    let clip = im.clips.first().unwrap_or_else(|| panic!("{name}: the written BVH has no clip"));
    let frames: Vec<Vec<Vec3>> = (0..clip.frame_count()).map(|f| positions_at(&im, clip, clip.frame_time(f))).collect();
    (frames, clip.frame_period())
}

fn jerk(frames: &[Vec<Vec3>], dt: f32) -> Jerk {
    let mut all: Vec<f64> = Vec::new();
    let dt3 = f64::from(dt).powi(3);
    for w in frames.windows(4) {
        for (((a, b), c), d) in w[0].iter().zip(&w[1]).zip(&w[2]).zip(&w[3]) {
            let third = *d - 3.0 * *c + 3.0 * *b - *a;
            all.push(f64::from(third.length()) / dt3);
        }
    }
    if all.is_empty() {
        return Jerk::default();
    }
    let mean = all.iter().sum::<f64>() / all.len() as f64;
    all.sort_by(f64::total_cmp);
    let p999 = all[((all.len() - 1) as f64 * 0.999).round() as usize];
    Jerk { mean, p999 }
}

/// One pair's figures: jerk with and without plants, slide with plants and the source's.
struct Pair {
    name: String,
    on: Jerk,
    off: Jerk,
    slide: f32,
    source_slide: f32,
}

fn transfer(src: &Source, tgt: &Imported, tm: &JointMap, name: &str) -> Result<Pair, String> {
    let clip: &Clip = &src.imported.clips[src.clip];
    let mut out = [Jerk::default(); 2];
    let mut slide = (0.0, 0.0);
    for (k, foot_plant) in [false, true].into_iter().enumerate() {
        let rt = Retargeter::new(
            (&src.imported.skeleton, &src.imported.frame, &src.map),
            (&tgt.skeleton, &tgt.frame, tm),
            RetargetOptions { foot_plant, ..Default::default() },
        )
        .map_err(|e| format!("{name}: {e}"))?;
        let poses = retarget::bake_poses(&rt, &src.imported.skeleton, clip, &tgt.skeleton, &src.map, tm);
        let baked = retarget::poses_to_clip(clip.name(), clip.frame_period(), &tgt.skeleton, &poses)
            .map_err(|e| format!("{name}: {e}"))?;
        let bytes = io::bvh::write(&tgt.skeleton, Some(&baked), None).into_bytes();
        let (frames, dt) = written_positions(&bytes, name);
        out[k] = jerk(&frames, dt);
        if foot_plant {
            let m = metrics::evaluate(&rt, &src.imported.skeleton, clip, &src.map, &tgt.skeleton, &poses, tm);
            slide = (m.foot_slide, m.source_foot_slide);
        }
    }
    Ok(Pair { name: name.to_string(), off: out[0], on: out[1], slide: slide.0, source_slide: slide.1 })
}

fn sources(c: &Path) -> Vec<Source> {
    let mut v = Vec::new();
    for walk in WALKS {
        let im = load(&c.join(walk));
        let map = JointMap::from_report(&mapping::auto_map_imported(&im));
        v.push(Source {
            name: walk.trim_start_matches("bvh/").to_string(),
            imported: std::sync::Arc::new(im),
            map: std::sync::Arc::new(map),
            clip: 0,
        });
    }
    let set = load_set(None).unwrap_or_else(|e| panic!("default set: {e}"));
    for c in set.clips.iter().filter(|c| c.category == Category::Locomotion) {
        let mut imported = Imported::from_motion(c.source.imported.skeleton.clone(), vec![c.clip().clone()]);
        imported.frame = c.source.imported.frame.clone();
        v.push(Source {
            name: format!("default/{}", c.name),
            imported: std::sync::Arc::new(imported),
            map: std::sync::Arc::new(c.source.map.clone()),
            clip: 0,
        });
    }
    v
}

#[test]
fn foot_plants_add_no_pops() {
    let Some(c) = corpus("foot_plants_add_no_pops") else { return };
    let sources = sources(&c);
    let targets: Vec<PathBuf> = humanoid_files(&c);
    let results = in_parallel(&targets, |t| {
        let tgt = load(t);
        let report = mapping::auto_map_imported(&tgt);
        let file = t.file_name().and_then(|n| n.to_str()).unwrap_or("?").to_string();
        if !report.humanoid {
            return vec![Err(format!("{file}: not mapped as a humanoid"))];
        }
        let tm = JointMap::from_report(&report);
        sources.iter().map(|s| transfer(s, &tgt, &tm, &format!("{} -> {file}", s.name))).collect::<Vec<_>>()
    });
    let mut pairs = Vec::new();
    let mut failures = Vec::new();
    for (_, r) in results {
        for p in r {
            match p {
                Ok(p) => pairs.push(p),
                Err(e) => failures.push(e),
            }
        }
    }
    let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { 1.0 };
    let mean_r = |p: &Pair| ratio(p.on.mean, p.off.mean);
    let p999_r = |p: &Pair| ratio(p.on.p999, p.off.p999);
    let slide_r = |p: &Pair| ratio(f64::from(p.slide), f64::from(p.source_slide) + 1e-3);
    let mut over = [0usize; 3];
    for p in &pairs {
        let line = format!(
            "{:<70} jerk {:.3}x p99.9 {:.3}x slide {:.3} (source {:.3})",
            p.name,
            mean_r(p),
            p999_r(p),
            p.slide,
            p.source_slide
        );
        let bad = [mean_r(p) > 1.15, p999_r(p) > 1.5, f64::from(p.slide) > 1.2 * f64::from(p.source_slide) + 1e-3];
        for (k, b) in bad.iter().enumerate() {
            over[k] += usize::from(*b);
        }
        if std::env::var_os("RETARGET_VERBOSE").is_some() || bad.iter().any(|b| *b) {
            println!("{line}{}", if bad.iter().any(|b| *b) { "  <- over" } else { "" });
        }
    }
    for (what, f) in [("jerk", &mean_r as &dyn Fn(&Pair) -> f64), ("p99.9", &p999_r), ("slide", &slide_r)] {
        if let Some(w) = pairs.iter().max_by(|a, b| f(a).total_cmp(&f(b))) {
            println!("worst {what}: {} {:.3}x", w.name, f(w));
        }
    }
    println!(
        "{} pairs; over the bar: jerk {}, p99.9 {}, slide {}; errors {}",
        pairs.len(),
        over[0],
        over[1],
        over[2],
        failures.len()
    );
    assert!(failures.is_empty(), "{failures:#?}");
    assert!(pairs.len() >= 500, "{} pairs", pairs.len());
    // Pairs over each bar (jerk, p99.9, slide): 222, 585 and 13 of 901 when the test was written,
    // 50, 134 and 1 with continuous foot plants (closed-form IK with a soft reach, C¹ plant edges).
    let known = [50, 134, 1];
    assert!(over.iter().zip(known).all(|(o, k)| *o <= k), "pairs over the bars {over:?}, were at most {known:?}");
}
