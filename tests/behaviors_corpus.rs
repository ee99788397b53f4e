//! Acceptance (issue [6/6], built-in content): the default behavior set onto every humanoid
//! character of `corpus/models` (glTF, GLB, VRM and FBX; not the VRMA motion file). Every clip
//! transfers, bone lengths stay exact, no foot goes below the floor on more than a few frames
//! of the standing clips (whose feet stay put), and foot-plant enforcement lowers the sliding of
//! every moving clip.
//!
//! The foot slide is at most 1.2x the source's for every locomotion transfer (the source's
//! contacts and the target's are found the same way, per foot: heel and ball, a raised heel
//! counting as airborne once its ball has lifted).

use retarget_app::behaviors::{Mapped, load_set, transfer_set};
use retarget_core::{
    behavior::set::Category,
    mapping::{self, JointMap},
    retarget::RetargetOptions,
};
use retarget_tests::{corpus, files_with, labels, load};

#[test]
fn default_set_onto_every_corpus_character() {
    let Some(c) = corpus("default_set_onto_every_corpus_character") else { return };
    let set = load_set(None).unwrap_or_else(|e| panic!("default set: {e}"));
    let mut characters = files_with(&c.join("models"), &["gltf", "glb", "vrm", "fbx"]);
    characters.retain(|f| labels(f).get("humanoid").and_then(serde_json::Value::as_bool) == Some(true));
    assert!(characters.len() >= 8, "{} characters", characters.len());
    let which: Vec<usize> = (0..set.clips.len()).collect();
    let (mut met, mut total, mut failures) = (0usize, 0usize, Vec::new());
    for file in &characters {
        let name = file.file_name().and_then(|n| n.to_str()).unwrap_or("?").to_string();
        let imported = load(file);
        let report = mapping::auto_map_imported(&imported);
        if !report.humanoid {
            // A mapping gap, tested (and reported) by the mapping and FBX tests, not here.
            println!("{name:<60} not mapped as a humanoid ({}); skipped", report.reason.unwrap_or_default());
            continue;
        }
        let target = Mapped { map: JointMap::from_report(&report), imported: std::sync::Arc::new(imported) };
        let on = transfer_set(&set, &which, &target, RetargetOptions::default());
        let off = transfer_set(&set, &which, &target, RetargetOptions { foot_plant: false, ..Default::default() });
        let mut line = format!("{name:<60}");
        for ((i, a), b) in which.iter().zip(on).zip(off) {
            let clip = &set.clips[*i];
            let (a, b) = match (a, b) {
                (Ok(a), Ok(b)) => (a.metrics, b.metrics),
                (Err(e), _) | (_, Err(e)) => {
                    failures.push(format!("{name}: {e}"));
                    continue;
                }
            };
            if a.bone_length_change > 1e-3 {
                failures.push(format!("{name} {}: bones change by {:.1e}", clip.name, a.bone_length_change));
            }
            if clip.category != Category::Locomotion {
                // Standing clips: the feet stay put on both (a thousandth of a leg length per
                // second, under a millimetre per second, of IK tolerance allowed, as elsewhere).
                if a.foot_slide > 1.2 * a.source_foot_slide + 1e-3 {
                    failures.push(format!(
                        "{name} {}: foot slide {:.5} > 1.2x the source's {:.5}",
                        clip.name, a.foot_slide, a.source_foot_slide
                    ));
                }
                if a.below_floor > 0.05 {
                    failures.push(format!(
                        "{name} {}: below the floor on {:.0}% of frames",
                        clip.name,
                        a.below_floor * 100.0
                    ));
                }
                continue;
            }
            total += 1;
            let ratio = a.foot_slide / a.source_foot_slide.max(1e-6);
            if ratio <= 1.2 {
                met += 1;
            }
            if a.foot_slide >= b.foot_slide && b.foot_slide > 1e-4 {
                failures.push(format!(
                    "{name} {}: foot plants do not reduce sliding ({:.4} on, {:.4} off)",
                    clip.name, a.foot_slide, b.foot_slide
                ));
            }
            line.push_str(&format!(" {}:{ratio:.2}", clip.name));
        }
        println!("{line}");
    }
    println!("{met} of {total} locomotion transfers slide at most 1.2x the source's");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // RobotExpressive's feet hang from the root beside its legs: the foot-plant IK takes their
    // shin from the rest pose (lowering the hips must not stretch it), so its turning walks too
    // slide no more than the source's.
    assert!(total >= 100 && met == total, "only {met} of {total} locomotion transfers meet 1.2x");
}
