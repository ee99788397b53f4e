//! Joint mapping to the canonical humanoid: the profile table, name evidence, the automatic
//! mapper and mapping files.

mod auto;
pub mod file;
pub mod names;
pub mod presets;
pub mod profile;

pub use auto::{AMBIGUOUS, BoneGuess, MapInput, MappingReport, auto_map, auto_map_with};
pub use file::{JointMap, MapFile, MapFileError};
pub use presets::NamedMap;
pub use profile::{Bone, BoneDef, Group, HUMANOID, Side, bone};

/// Maps an imported file's skeleton in its [`crate::io::Imported::reference_pose`], with the
/// detected up and forward axes. When the file has motion, a first pass finds the limbs and the
/// facing is then measured over the motion (knees bend forward, elbows backward) for a second
/// pass, so left and right do not hang on one pose.
#[must_use]
pub fn auto_map_imported(imported: &crate::io::Imported) -> MappingReport {
    let pose = imported.reference_pose();
    let mut input = MapInput {
        positions: &pose.positions,
        tips: &pose.tips,
        up: imported.frame.up.vector(),
        forward: Some(imported.frame.forward.vector()),
        motion_forward: None,
    };
    let first = auto_map_with(&imported.skeleton, &input);
    let mut report = if !first.humanoid {
        first
    } else {
        match motion_forward(imported, &first, input.up, pose.time) {
            Some(f) => {
                input.motion_forward = Some(f);
                auto_map_with(&imported.skeleton, &input)
            }
            None => first,
        }
    };
    compare_with_file_table(imported, &mut report);
    report
}

/// Sets the file's forward axis from its automatic map, when the map is a humanoid's: left =
/// up × forward, so the mapped legs' (else arms') sides in the rest pose say which way the
/// character faces, whatever a clip's first frame or a few leaf joints suggest. Returns whether
/// the axis changed.
pub fn settle_facing(imported: &mut crate::io::Imported) -> bool {
    let report = auto_map_imported(imported);
    if !report.humanoid {
        return false;
    }
    let map = JointMap::from_report(&report);
    let frame = crate::retarget::facing_from_map(&imported.skeleton, &imported.frame, &map);
    let changed = frame.forward != imported.frame.forward;
    imported.frame = frame;
    changed
}

/// The file's own humanoid table (VRM/VRMA) is the truth for that file: where the guess
/// disagrees, the table's joint is taken and a warning says what the geometry guessed. A file
/// whose table gives every required bone is a humanoid, whatever the geometry test found.
fn compare_with_file_table(imported: &crate::io::Imported, report: &mut MappingReport) {
    let Some(table) = &imported.humanoid else { return };
    let s = &imported.skeleton;
    for (bone_name, joint) in &table.bones {
        let Some(b) = bone(bone_name) else {
            report.warnings.push(format!("the file's {} table names an unknown bone {bone_name:?}", table.source));
            continue;
        };
        let guess = report.joint(b).map(|j| s.name(j));
        if guess == Some(joint.as_str()) {
            continue;
        }
        let guessed = guess.map_or_else(|| "nothing".to_string(), |g| format!("{g:?}"));
        let Some(j) = s.find(joint) else {
            report.warnings.push(format!(
                "the file's {} table maps {bone_name} to {joint:?}, which is not a joint; the guess ({guessed}) is kept",
                table.source
            ));
            continue;
        };
        report.warnings.push(format!(
            "the file's {} table maps {bone_name} to {joint:?}, the geometry guessed {guessed}; the table is followed",
            table.source
        ));
        for g in &mut report.bones {
            if g.joint == Some(j) {
                g.joint = None;
                g.confidence = 0.0;
                g.reason = format!("its joint {joint:?} is {bone_name} in the file's {} table", table.source);
            }
        }
        let previous = report.bones[b].joint;
        report.bones[b] = BoneGuess {
            bone: b,
            joint: Some(j),
            confidence: 1.0,
            runner_up: previous,
            reason: format!("the file's own {} humanoid table", table.source),
        };
    }
    if !report.humanoid && report.missing_required().is_empty() {
        report.warnings.push(format!(
            "the file's {} table gives every required bone: mapped as a humanoid although {}",
            table.source,
            report.reason.as_deref().unwrap_or("the geometry test failed")
        ));
        report.humanoid = true;
        report.reason = None;
    }
}

/// Facing measured over the first clip from the mapped limbs: knees lie ahead of the hip-ankle
/// line (elbows behind the shoulder-wrist line, when there are no legs). Each frame's evidence is taken into the hips'
/// frame and brought back into the reference pose (`ref_time`), so a character that turns
/// during the clip still votes consistently. `None` when the motion does not bend them.
fn motion_forward(
    im: &crate::io::Imported,
    r: &MappingReport,
    up: glam::Vec3,
    ref_time: Option<f32>,
) -> Option<glam::Vec3> {
    let clip = im.clips.first()?;
    let s = &im.skeleton;
    let j = |name: &str| bone(name).and_then(|b| r.joint(b));
    let hips = j("hips")?;
    let legs: Vec<[usize; 3]> = ["left", "right"]
        .iter()
        .filter_map(|side| {
            Some([j(&format!("{side}UpperLeg"))?, j(&format!("{side}LowerLeg"))?, j(&format!("{side}Foot"))?])
        })
        .collect();
    let arms: Vec<[usize; 3]> = ["left", "right"]
        .iter()
        .filter_map(|side| {
            Some([j(&format!("{side}UpperArm"))?, j(&format!("{side}LowerArm"))?, j(&format!("{side}Hand"))?])
        })
        .collect();
    let mut local = s.rest_local().to_vec();
    let mut model = vec![glam::Mat4::IDENTITY; s.len()];
    if let Some(t) = ref_time {
        clip.sample(s, t, &mut local);
    }
    crate::pose::local_to_model(s, &local, &mut model);
    let ref_hips = crate::math::Transform::from_mat4(&model[hips]).rotation;
    let frames = clip.frame_count().clamp(1, 40);
    let mut sum = glam::Vec3::ZERO;
    let flat = |v: glam::Vec3| v - up * v.dot(up);
    for k in 0..frames {
        let t = if frames > 1 { clip.duration() * k as f32 / (frames - 1) as f32 } else { 0.0 };
        clip.sample(s, t, &mut local);
        crate::pose::local_to_model(s, &local, &mut model);
        let p = |i: usize| model[i].w_axis.truncate();
        // Knees only (elbows are the fallback): a wrong first-pass arm chain must not decide.
        let mut v = glam::Vec3::ZERO;
        for [a, b, c] in &legs {
            v += p(*b) - (p(*a) + p(*c)) * 0.5;
        }
        if legs.is_empty() {
            for [a, b, c] in &arms {
                v -= p(*b) - (p(*a) + p(*c)) * 0.5;
            }
        }
        let hips_rot = crate::math::Transform::from_mat4(&model[hips]).rotation;
        sum += flat(ref_hips * (hips_rot.inverse() * v));
    }
    let mean = sum / frames as f32;
    (mean.length() > 0.01 * im.frame.height.max(1e-6)).then_some(mean)
}
