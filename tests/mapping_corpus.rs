//! Acceptance (issues 2 and 25, mapping): the automatic map against the corpus labels. Over the
//! character folders (models/, characters/) every core bone (hips, spine, chest, neck, head,
//! clavicles, arms, legs, feet, toes) is right and at least 95 % of the fingers; over the BVH
//! folder 98 % of the core bones and 90 % of the fingers; no twist or helper joint is mapped; and
//! every non-humanoid is refused, by `retarget map` with exit code 3.

use retarget_core::mapping::{self, HUMANOID, MappingReport};
use retarget_tests::{CORE_BONES, accepted, corpus, humanoid_files, labels, load, non_humanoid_files, run_cli};
use serde_json::Value;

fn name_of(im: &retarget_core::Imported, r: &MappingReport, bone: &str) -> Option<String> {
    let b = mapping::bone(bone)?;
    r.joint(b).map(|j| im.skeleton.name(j).to_string())
}

#[test]
fn auto_map_matches_the_labels() {
    let Some(c) = corpus("auto_map_matches_the_labels") else { return };
    // Counts per folder kind: [BVH, characters].
    let (mut core_ok, mut core_n, mut fing_ok, mut fing_n) = ([0; 2], [0; 2], [0; 2], [0; 2]);
    let mut wrong_conf = Vec::new();
    let mut right_conf = Vec::new();
    let mut spine_failures = Vec::new();
    let mut twist_failures = Vec::new();
    let mut table = String::new();
    for f in humanoid_files(&c) {
        let im = load(&f);
        let l = labels(&f);
        let r = mapping::auto_map_imported(&im);
        let file = f.file_name().and_then(|n| n.to_str()).unwrap_or("?").to_string();
        let k = usize::from(im.format != retarget_core::Format::Bvh);
        let mut misses = Vec::new();
        for bone in CORE_BONES.iter().chain(&["spine", "chest"]) {
            let pred = name_of(&im, &r, bone);
            let ok = accepted(&l, bone, pred.as_deref());
            core_n[k] += 1;
            let conf = mapping::bone(bone).map_or(0.0, |b| r.bones[b].confidence);
            if ok {
                core_ok[k] += 1;
                if pred.is_some() {
                    right_conf.push(conf);
                }
            } else {
                wrong_conf.push(conf);
                let exp = l.pointer(&format!("/map/{bone}")).and_then(Value::as_str).unwrap_or("-");
                misses.push(format!("{bone}: {} (want {exp}, conf {conf:.2})", pred.as_deref().unwrap_or("-")));
            }
        }
        for b in HUMANOID.iter().filter(|b| matches!(b.group, mapping::Group::Hand)) {
            let pred = name_of(&im, &r, b.name);
            let expected = l.pointer(&format!("/map/{}", b.name)).is_some();
            if !expected && pred.is_none() {
                continue;
            }
            fing_n[k] += 1;
            if accepted(&l, b.name, pred.as_deref()) {
                fing_ok[k] += 1;
            } else {
                misses.push(format!("{}: {}", b.name, pred.as_deref().unwrap_or("-")));
            }
        }
        // Spine bones on the labelled chain, in order.
        let chain: Vec<String> = l
            .get("spineChain")
            .and_then(Value::as_array)
            .map(|a| a.iter().filter_map(|v| v.as_str().map(str::to_string)).collect())
            .unwrap_or_default();
        let mut last = None;
        for bone in ["spine", "chest", "upperChest"] {
            if let Some(p) = name_of(&im, &r, bone) {
                match chain.iter().position(|x| *x == p) {
                    Some(i) if last.is_none_or(|l| i > l) => last = Some(i),
                    _ => spine_failures.push(format!("{file}: {bone} = {p} not on {chain:?} in order")),
                }
            }
        }
        let twist: Vec<&str> = l
            .get("twist")
            .and_then(Value::as_array)
            .map(|a| a.iter().filter_map(Value::as_str).collect())
            .unwrap_or_default();
        for g in &r.bones {
            if let Some(j) = g.joint
                && twist.contains(&im.skeleton.name(j))
            {
                twist_failures.push(format!(
                    "{file}: twist/helper {} mapped to {}",
                    im.skeleton.name(j),
                    HUMANOID[g.bone].name
                ));
            }
        }
        table.push_str(&format!(
            "{file:<58} {}\n",
            if misses.is_empty() { "ok".to_string() } else { misses.join("; ") }
        ));
    }
    let rate = |ok: usize, n: usize| ok as f32 / n.max(1) as f32;
    println!("{table}");
    for (k, what) in ["BVH files", "character files (models/, characters/)"].iter().enumerate() {
        println!(
            "{what}: core bones {}/{} = {:.1}%   fingers {}/{} = {:.1}%",
            core_ok[k],
            core_n[k],
            rate(core_ok[k], core_n[k]) * 100.0,
            fing_ok[k],
            fing_n[k],
            rate(fing_ok[k], fing_n[k]) * 100.0
        );
    }
    let core = rate(core_ok[0], core_n[0]);
    let fingers = rate(fing_ok[0], fing_n[0]);
    let flagged = wrong_conf.iter().filter(|&&c| c < mapping::AMBIGUOUS).count();
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len().max(1) as f32;
    println!(
        "confidence: right guesses mean {:.2}, wrong guesses mean {:.2}; {flagged}/{} wrong core guesses flagged ambiguous",
        mean(&right_conf),
        mean(&wrong_conf),
        wrong_conf.len()
    );
    for s in spine_failures.iter().chain(&twist_failures) {
        println!("{s}");
    }
    assert!(core >= 0.98, "BVH core bones {:.1}% < 98%", core * 100.0);
    assert!(fingers >= 0.90, "BVH fingers {:.1}% < 90%", fingers * 100.0);
    assert_eq!(core_ok[1], core_n[1], "every core bone of every character file");
    let char_fingers = rate(fing_ok[1], fing_n[1]);
    assert!(char_fingers >= 0.95, "character fingers {:.1}% < 95%", char_fingers * 100.0);
    assert!(spine_failures.is_empty(), "spine chain: {spine_failures:?}");
    assert!(twist_failures.is_empty(), "twist joints mapped: {twist_failures:?}");
    if !wrong_conf.is_empty() {
        assert!(
            flagged as f32 / wrong_conf.len() as f32 >= 0.8,
            "only {flagged}/{} wrong guesses flagged",
            wrong_conf.len()
        );
        assert!(mean(&wrong_conf) < mean(&right_conf));
    }
}

#[test]
fn non_humanoids_are_reported() {
    let Some(c) = corpus("non_humanoids_are_reported") else { return };
    let files = non_humanoid_files(&c);
    assert!(files.len() >= 5, "{files:?}");
    for f in files {
        let im = load(&f);
        let r = mapping::auto_map_imported(&im);
        println!("{}: {:?}", f.display(), r.reason);
        assert!(!r.humanoid, "{} reported humanoid", f.display());
        assert!(r.reason.is_some());
        let (code, _, err) = run_cli(&["map".as_ref(), f.as_os_str()]);
        assert_eq!(code, retarget_app::cli::EXIT_NOT_HUMANOID, "{}: {err}", f.display());
    }
}

/// `map` reads a BVH's skeleton alone (the hierarchy and the few frames the axis detection
/// samples, streamed): for every BVH of the corpus it finds the same units, axes and map as
/// the whole file read.
#[test]
fn map_reads_the_skeleton_alone_and_finds_what_the_whole_file_gives() {
    let Some(c) = corpus("map_reads_the_skeleton_alone") else { return };
    let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(c.join("bvh"))
        .expect("bvh folder")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "bvh"))
        .collect();
    files.sort();
    assert!(files.len() >= 20);
    let opts = retarget_app::load::LoadOptions::default();
    for f in &files {
        let whole = retarget_app::load::load_path(f, &opts).expect("loads");
        let alone = retarget_app::load::load_skeleton(f, &opts).expect("loads");
        let shown = f.display();
        let sampled = alone.clips.first().map_or(0, |c| {
            c.tracks().iter().filter_map(|t| t.rotation.as_ref()).map(|t| t.times().len()).max().unwrap_or(0)
        });
        assert!(sampled <= 180, "{shown}: {sampled} frames read");
        assert_eq!(alone.skeleton.names(), whole.skeleton.names(), "{shown}");
        let frame = |im: &retarget_core::Imported| {
            let fr = &im.frame;
            (fr.up, fr.forward, fr.unit.clone(), fr.metres_per_unit, (fr.height * 1e3).round())
        };
        assert_eq!(frame(&alone), frame(&whole), "{shown}: units and axes");
        let map = |im: &retarget_core::Imported| mapping::JointMap::from_report(&mapping::auto_map_imported(im));
        assert!(map(&alone) == map(&whole), "{shown}: the map differs");
    }
    println!("{} BVH files: the same skeleton, axes and map from the skeleton alone", files.len());
}
