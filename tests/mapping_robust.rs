//! Acceptance (issue 2, mapping): names cannot carry the core bones; topology and geometry must.
//! Every humanoid corpus file is mapped with its names replaced by `j0..jN`, with sibling order
//! shuffled, and with left/right names swapped; the core bones must land on the same joints as
//! with the original file in at least 95 % of cases. Confidence must mean something: wrong core
//! guesses (against the labels) are flagged ambiguous far more often than right ones.

use retarget_core::{Imported, mapping};
use retarget_tests::{CORE_BONES, accepted, corpus, humanoid_files, labels, load, renamed, shuffled, sides_swapped};

/// Core-bone answers as joint indices of the original skeleton (via names for reordered ones).
fn core_answers(im: &Imported, r: &mapping::MappingReport) -> Vec<Option<String>> {
    CORE_BONES
        .iter()
        .map(|b| mapping::bone(b).and_then(|b| r.joint(b)).map(|j| im.skeleton.name(j).to_string()))
        .collect()
}

#[test]
fn core_bones_survive_renaming_shuffling_and_swapped_sides() {
    let Some(c) = corpus("core_bones_survive_renaming_shuffling_and_swapped_sides") else { return };
    let mut same = [0usize; 3];
    let mut total = 0usize;
    let (mut wrong_conf, mut right_conf) = (Vec::new(), Vec::new());
    let mut report = String::new();
    for f in humanoid_files(&c) {
        let im = load(&f);
        let l = labels(&f);
        let base = mapping::auto_map_imported(&im);
        let base_names = core_answers(&im, &base);
        let variants = [renamed(&im), shuffled(&im, 7), sides_swapped(&im)];
        let mut line = Vec::new();
        for (v, var) in variants.iter().enumerate() {
            let r = mapping::auto_map_imported(var);
            // Translate the variant's answers back to original names: renamed and swapped keep
            // joint order; shuffled keeps names.
            let answers: Vec<Option<String>> = CORE_BONES
                .iter()
                .map(|b| {
                    let j = mapping::bone(b).and_then(|b| r.joint(b))?;
                    Some(if v == 1 { var.skeleton.name(j).to_string() } else { im.skeleton.name(j).to_string() })
                })
                .collect();
            let agree = answers.iter().zip(&base_names).filter(|(a, b)| a == b).count();
            same[v] += agree;
            if agree < CORE_BONES.len() {
                let diffs: Vec<String> = CORE_BONES
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| answers[*k] != base_names[*k])
                    .map(|(k, b)| {
                        let conf = mapping::bone(b).map_or(0.0, |bb| r.bones[bb].confidence);
                        format!("{b}={} ({conf:.2})", answers[k].as_deref().unwrap_or("-"))
                    })
                    .collect();
                line.push(format!(
                    "{}: {agree}/{} [{}]",
                    ["renamed", "shuffled", "swapped"][v],
                    CORE_BONES.len(),
                    diffs.join(" ")
                ));
            }
            for (k, bone) in CORE_BONES.iter().enumerate() {
                let conf = mapping::bone(bone).map_or(0.0, |b| r.bones[b].confidence);
                if accepted(&l, bone, answers[k].as_deref()) {
                    if answers[k].is_some() {
                        right_conf.push(conf);
                    }
                } else {
                    wrong_conf.push(conf);
                }
            }
        }
        total += CORE_BONES.len();
        if !line.is_empty() {
            report.push_str(&format!(
                "{}: {}\n",
                f.file_name().and_then(|n| n.to_str()).unwrap_or("?"),
                line.join(", ")
            ));
        }
    }
    println!("{report}");
    let share: Vec<f32> = same.iter().map(|&s| s as f32 / total as f32).collect();
    println!(
        "same joints as the original: renamed {:.1}%, shuffled {:.1}%, swapped {:.1}%",
        share[0] * 100.0,
        share[1] * 100.0,
        share[2] * 100.0
    );
    let flagged = wrong_conf.iter().filter(|&&c| c < mapping::AMBIGUOUS).count();
    let false_alarms = right_conf.iter().filter(|&&c| c < mapping::AMBIGUOUS).count();
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len().max(1) as f32;
    println!(
        "confidence over all variants: right {:.2} (n={}, {false_alarms} flagged), wrong {:.2} (n={}, {flagged} flagged = {:.0}%)",
        mean(&right_conf),
        right_conf.len(),
        mean(&wrong_conf),
        wrong_conf.len(),
        100.0 * flagged as f32 / wrong_conf.len().max(1) as f32
    );
    for (v, s) in share.iter().enumerate() {
        assert!(*s >= 0.95, "{}: {:.1}% < 95%", ["renamed", "shuffled", "swapped"][v], s * 100.0);
    }
    if !wrong_conf.is_empty() {
        assert!(mean(&wrong_conf) < mean(&right_conf), "wrong guesses must have lower confidence");
        assert!(
            flagged as f32 / wrong_conf.len() as f32 >= 0.8,
            "only {flagged}/{} wrong guesses flagged ambiguous",
            wrong_conf.len()
        );
    }
}
