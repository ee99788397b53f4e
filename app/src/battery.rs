//! `retarget test-behaviors` as a job: the battery of core's controllers (gaze, nod, shake,
//! reaches) on a character standing in its rest pose, then walking to a point and back with the
//! built-in set's walking clips; optionally each measured pose rendered to a PNG.

use std::path::Path;

use retarget_core::{
    Imported,
    behavior::controllers::{self, TestResult, Trial},
    retarget::RetargetOptions,
};
use serde_json::json;

use crate::{
    behaviors::{self, Mapped},
    job::{self, JobError},
    render::{self, RenderRequest, ViewPreset},
};

/// Loads the character (mapped from `target_map`, else automatically) and runs the battery;
/// with `frames`, renders each test's measured pose, with its target, to a PNG in that folder.
/// Returns every measure, in order.
///
/// # Errors
/// [`JobError::Input`] when the character cannot be read or is malformed;
/// [`JobError::Other`] when it is not a humanoid, the controllers cannot be set up on it, or
/// the frames cannot be rendered.
pub fn run_battery(
    target: &Path,
    target_map: Option<&Path>,
    frames: Option<&Path>,
) -> Result<Vec<TestResult>, JobError> {
    let (tgt, map) = job::load_mapped(target, target_map)?;
    let body = controllers::Body::new(&tgt.skeleton, &tgt.frame, &map)
        .map_err(|e| JobError::Other(format!("{}: cannot run the behaviors: {e}", target.display())))?;
    let trials = controllers::battery_trials(&body, &tgt.skeleton, tgt.skeleton.rest_local());
    if let Some(dir) = frames {
        render_trials(dir, &tgt, &trials)?;
    }
    let mut results: Vec<TestResult> = trials.into_iter().map(|t| t.result).collect();
    // Walking, with the default set's walking clips moved onto the character.
    let target = Mapped { imported: std::sync::Arc::new(tgt), map };
    let set = behaviors::load_set(None).ok();
    let walker = set.as_ref().and_then(|set| behaviors::walker(set, &target));
    // It stands as in the set's idle (a T-pose rest is not how anyone stands).
    let skel = &target.imported.skeleton;
    let mut standing = skel.rest_local().to_vec();
    if let Some(set) = &set {
        let idle: Vec<usize> = (0..set.clips.len()).filter(|&i| set.clips[i].name == "idle").collect();
        if let Some(Ok(t)) = behaviors::transfer_set(set, &idle, &target, RetargetOptions::default()).into_iter().next()
        {
            t.clip.sample(skel, 0.0, &mut standing);
        }
    }
    match &walker {
        Some(w) => results.extend(behaviors::walk_tests(w, skel, &standing)),
        None => results.push(TestResult {
            name: "walk to a point and back: no walking clip makes a step cycle on this character".into(),
            value: f32::NAN,
            unit: "",
            bar: "walks".into(),
            pass: false,
        }),
    }
    Ok(results)
}

/// Renders each trial's measured pose to `<dir>/<test name>.png` (the folder is created).
/// Gazes from the front, with the line of sight to the target drawn 60 cm long; nods from the
/// side; reaches from the front left.
fn render_trials(dir: &Path, tgt: &Imported, trials: &[Trial]) -> Result<(), JobError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| JobError::Other(format!("{}: cannot create the folder: {e}", dir.display())))?;
    let ctx = retarget_renderer::RenderContext::headless().map_err(|e| JobError::Other(e.to_string()))?;
    for t in trials {
        let path = dir.join(format!("{}.png", behaviors::file_stem(&t.result.name.replace(' ', "_"))));
        let (view, markers, rays) = match (t.gaze_origin, t.target) {
            (Some(o), Some(target)) => {
                let end = o + (target - o).normalize_or_zero() * 0.6;
                (ViewPreset::Front, vec![end], vec![(o, end)])
            }
            (None, Some(target)) => (ViewPreset::ThreeQuarter, vec![target], Vec::new()),
            _ => (ViewPreset::Side, Vec::new(), Vec::new()),
        };
        let req = RenderRequest { out: &path, size: (640, 480), view, frame: 0, skeleton_only: false, face: &[] };
        render::render_pose(&ctx, tgt, &t.pose, &markers, &rays, &req).map_err(JobError::Other)?;
    }
    Ok(())
}

/// The `--report` object: the character, how many tests pass, every measure.
#[must_use]
pub fn report_json(target: &Path, passed: usize, results: &[TestResult]) -> serde_json::Value {
    json!({ "target": target.display().to_string(), "passed": passed, "tests": results })
}
