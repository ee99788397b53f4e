//! Acceptance (issue 25): the mapper maps bodies, not names or file layouts. Every labelled file
//! of the corpus (bvh/, models/, characters/) is mapped as it is and as metamorphic variants
//! (joint names replaced by `j0..jN`, siblings reversed, turned to Z-up, turned to face the
//! other way, scaled ×0.01 and ×100, mirrored with its side names exchanged, twist joints
//! inserted mid-limb, an armature node above the root): every variant must give the original's
//! answer for every bone (the mirrored one with left and right exchanged), and a non-humanoid
//! stays refused. The geometry is what is tested: the files' own humanoid tables are left out on
//! both sides. Files run in parallel (the sweep is a few thousand mappings).

use retarget_core::mapping::{self, HUMANOID, JointMap};
use retarget_tests::{CORE_BONES, character_files, corpus, files_with, in_parallel, labels, load, variants};
use serde_json::Value;

/// Whether every variant must agree on `bone`, names or not: the acceptance's core bones with the
/// spine and chest, without the toes (a leaf after the ankle may be a toe or an end marker).
fn core(bone: &str) -> bool {
    (CORE_BONES.contains(&bone) && !bone.ends_with("Toes")) || bone == "spine" || bone == "chest"
}

/// What one file's variants gave.
#[derive(Default)]
struct Outcome {
    /// Variants (other than the renamed one) that agree on every bone, and how many ran.
    same: usize,
    total: usize,
    /// Core bones the renamed variant got as the original did, of how many.
    renamed_core: (usize, usize),
    /// One line per variant that differs.
    lines: Vec<String>,
}

/// One file's variants against the original.
fn check(path: &std::path::Path) -> Outcome {
    let im = variants::bare(&load(path));
    let base = mapping::auto_map_imported(&im);
    let map = JointMap::from_report(&base);
    let mut out = Outcome::default();
    for v in variants::all(&im, &map) {
        let r = mapping::auto_map_imported(&v.imported);
        let core_only = v.name.starts_with("renamed");
        let mut diffs = Vec::new();
        if r.humanoid != base.humanoid {
            diffs.push(format!("humanoid {} -> {} ({:?})", base.humanoid, r.humanoid, r.reason));
        } else if base.humanoid {
            // Without names, which finger, eye or jaw a symmetric chain is stays open: the
            // renamed variant answers for the core bones (counted on their own).
            for (b, def) in HUMANOID.iter().enumerate() {
                if core_only && !core(def.name) {
                    continue;
                }
                let vb = if v.mirrored { mapping::profile::mirror(b) } else { b };
                let want = base.joint(b);
                let got = r.joint(vb).and_then(|j| v.origin[j]);
                let added = r.joint(vb).is_some_and(|j| v.origin[j].is_none());
                if want != got || added {
                    let name = |j: Option<usize>| j.map_or("-".to_string(), |j| im.skeleton.name(j).to_string());
                    let got_name = if added { "an added joint".to_string() } else { name(got) };
                    diffs.push(format!("{}: {} -> {got_name}", def.name, name(want)));
                }
            }
        }
        if core_only {
            if base.humanoid {
                let n = HUMANOID.iter().filter(|d| core(d.name)).count();
                out.renamed_core.0 += n - diffs.len();
                out.renamed_core.1 += n;
            }
        } else {
            out.total += 1;
            out.same += usize::from(diffs.is_empty());
        }
        if !diffs.is_empty() {
            out.lines.push(format!("  {}: {}", v.name, diffs.join(", ")));
        }
    }
    out
}

#[test]
fn variants_map_like_their_originals() {
    let Some(c) = corpus("variants_map_like_their_originals") else { return };
    let mut files = files_with(&c.join("bvh"), &["bvh"]);
    files.extend(character_files(&c));
    files.retain(|f| labels(f).get("humanoid").and_then(Value::as_bool).is_some());
    let results = in_parallel(&files, check);
    let (mut same, mut total, mut core_same, mut core_total) = (0, 0, 0, 0);
    for (i, o) in &results {
        same += o.same;
        total += o.total;
        core_same += o.renamed_core.0;
        core_total += o.renamed_core.1;
        if !o.lines.is_empty() {
            let name = files[*i].file_name().and_then(|n| n.to_str()).unwrap_or("?");
            println!("{name}:\n{}", o.lines.join("\n"));
        }
    }
    let core_rate = core_same as f32 / core_total.max(1) as f32;
    println!(
        "over {} files: {same}/{total} variants agree with their originals on every bone; renamed j0..jN: {core_same}/{core_total} core bones ({:.1}%) as the original",
        files.len(),
        core_rate * 100.0
    );
    assert_eq!(same, total, "variants that map differently are listed above");
    // Names are evidence: without them a Biped pelvis beside its spine, a lone neck-or-head
    // joint, a helper beside a clavicle and a robot's arm proportions stay open (listed above);
    // the bar keeps that from growing.
    assert!(core_rate >= 0.97, "renamed variants keep only {:.1}% of the core bones", core_rate * 100.0);
}

/// Limbs cut off for the partial-map test: the bone whose subtree goes (the clavicle where the
/// original has one, else the upper arm; the thigh), and the bones that go with it.
const LIMBS: [(&str, &[&str]); 4] = [
    ("left arm", &["leftShoulder", "leftUpperArm", "leftLowerArm", "leftHand"]),
    ("right arm", &["rightShoulder", "rightUpperArm", "rightLowerArm", "rightHand"]),
    ("left leg", &["leftUpperLeg", "leftLowerLeg", "leftFoot", "leftToes"]),
    ("right leg", &["rightUpperLeg", "rightLowerLeg", "rightFoot", "rightToes"]),
];

/// One file with each limb cut off: (variants that give the right partial map, how many ran,
/// a line per one that does not).
fn check_partial(path: &std::path::Path) -> (usize, usize, Vec<String>) {
    let im = variants::bare(&load(path));
    let base = mapping::auto_map_imported(&im);
    let mut out = (0, 0, Vec::new());
    if !base.humanoid {
        return out;
    }
    let name = |j: Option<usize>| j.map_or("-".to_string(), |j| im.skeleton.name(j).to_string());
    for (limb, bones) in LIMBS {
        let Some(root) = bones.iter().find_map(|b| mapping::bone(b).and_then(|b| base.joint(b))) else { continue };
        let v = variants::without(&im, root, "limb removed");
        let r = mapping::auto_map_imported(&v.imported);
        let mut diffs = Vec::new();
        if r.humanoid || !r.reason.as_deref().is_some_and(|w| w.contains("partial map")) {
            diffs.push(format!("humanoid {} ({:?})", r.humanoid, r.reason));
        }
        for (b, def) in HUMANOID.iter().enumerate() {
            if !core(def.name) {
                continue;
            }
            let want = if bones.contains(&def.name) { None } else { base.joint(b) };
            let got = r.joint(b).and_then(|j| v.origin[j]);
            if want != got {
                diffs.push(format!("{}: {} -> {}", def.name, name(want), name(got)));
            }
        }
        out.1 += 1;
        if diffs.is_empty() {
            out.0 += 1;
        } else {
            out.2.push(format!("  without the {limb}: {}", diffs.join(", ")));
        }
    }
    out
}

/// Acceptance 7 (issue 25): a humanoid with one arm or one leg cut off is refused as a full
/// humanoid, yet gets its best partial map (every remaining core bone as the whole body's map
/// has it, nothing for the missing limb) and the reason.
#[test]
fn a_body_missing_a_limb_gets_a_partial_map() {
    let Some(c) = corpus("a_body_missing_a_limb_gets_a_partial_map") else { return };
    let mut files = files_with(&c.join("bvh"), &["bvh"]);
    files.extend(character_files(&c));
    files.retain(|f| labels(f).get("humanoid").and_then(Value::as_bool) == Some(true));
    let results = in_parallel(&files, check_partial);
    let (mut right, mut total) = (0, 0);
    for (i, (r, t, lines)) in &results {
        right += r;
        total += t;
        if !lines.is_empty() {
            let name = files[*i].file_name().and_then(|n| n.to_str()).unwrap_or("?");
            println!("{name}:\n{}", lines.join("\n"));
        }
    }
    println!("over {} files: {right}/{total} bodies without a limb get the right partial map", files.len());
    assert!(total >= 4 * 50, "expected the labelled humanoids, ran {total}");
    assert_eq!(right, total, "partial maps that differ are listed above");
}
