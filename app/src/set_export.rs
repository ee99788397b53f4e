//! `retarget behaviors` as a job: a whole behavior set (or every N-th clip of it) moved onto one
//! character and written to a folder, one BVH, GLB or VRMA per clip (or one GLB for them all), with `summary.json` (or
//! `summary-I-of-N.json` for a shard) listing each clip's quality.

use std::path::{Path, PathBuf};

use retarget_core::{metrics::Metrics, retarget::RetargetOptions};
use serde_json::json;

use crate::{
    behaviors::{self, ExportFormat, Mapped},
    job::{self, JobError},
};

/// Which set goes onto which character, and where.
#[derive(Clone, Copy, Debug)]
pub struct SetExportRequest<'a> {
    /// The set: a folder holding `manifest.json`, or a manifest (`None`: the built-in set).
    pub set: Option<&'a Path>,
    /// The character that receives the set.
    pub target: &'a Path,
    /// Mapping file for the target (`None`: the automatic map).
    pub target_map: Option<&'a Path>,
    /// Output folder (created if missing); with `single`, the one GLB file.
    pub out: &'a Path,
    /// What each clip is written as.
    pub format: ExportFormat,
    /// Write the character once, every clip a named animation, into the GLB `out` (the summary
    /// goes beside it as `<stem>.summary.json`).
    pub single: bool,
    /// Every N-th clip starting at I, as `(I, N)` (`None`: all).
    pub shard: Option<(usize, usize)>,
    /// Enforce foot plants.
    pub foot_plant: bool,
}

/// One clip written.
#[derive(Clone, Debug)]
pub struct ClipRow {
    /// Clip name in the manifest.
    pub name: String,
    /// Frames written.
    pub frames: usize,
    /// Quality of the transfer.
    pub metrics: Metrics,
    /// Where it was written.
    pub path: PathBuf,
}

/// What an export of a set did.
#[derive(Debug)]
pub struct SetExport {
    /// Each clip in set order: written, or why not.
    pub clips: Vec<Result<ClipRow, String>>,
    /// Writing the summary, or why it failed.
    pub summary: Result<(), String>,
}

/// Loads the set and the character (mapped), moves the clips onto it in parallel and writes
/// each to `req.out`, then the summary. A clip that fails is reported in its row and the
/// others are still written.
///
/// # Errors
/// [`JobError::Input`] when the set or the character cannot be read or is malformed;
/// [`JobError::Other`] when the character is not a humanoid or the folder cannot be created.
pub fn export_set(req: &SetExportRequest<'_>) -> Result<SetExport, JobError> {
    let set = behaviors::load_set(req.set).map_err(JobError::Input)?;
    let (tgt, map) = job::load_mapped(req.target, req.target_map)?;
    let target = Mapped { imported: std::sync::Arc::new(tgt), map };
    let (first, step) = req.shard.unwrap_or((0, 1));
    let which: Vec<usize> = (first..set.clips.len()).step_by(step).collect();
    let folder = if req.single { req.out.parent().unwrap_or(Path::new("")) } else { req.out };
    if !folder.as_os_str().is_empty() {
        std::fs::create_dir_all(folder)
            .map_err(|e| JobError::Other(format!("{}: cannot create the folder: {e}", folder.display())))?;
    }
    let options = RetargetOptions { foot_plant: req.foot_plant, ..RetargetOptions::default() };
    let results = behaviors::transfer_set(&set, &which, &target, options);
    let clips: Vec<Result<ClipRow, String>> = if req.single {
        write_single(req, &target, &set, &which, results)
    } else {
        which.iter().zip(results).map(|(&i, r)| write_clip(req, &target, &set.clips[i].name, r)).collect()
    };
    let mut rows = Vec::new();
    for (&i, row) in which.iter().zip(&clips) {
        if let Ok(row) = row {
            rows.push(json!({
                "clip": set.clips[i].name,
                "category": set.clips[i].category,
                "file": row.path.display().to_string(),
                "frames": row.frames,
                "metrics": row.metrics,
            }));
        }
    }
    let report = json!({
        "set": set.shown(),
        "skipped": set.skipped.iter().map(|s| json!({ "file": s.path.display().to_string(), "reason": s.reason })).collect::<Vec<_>>(),
        "target": req.target.display().to_string(),
        "shard": req.shard.map(|(i, n)| format!("{i}/{n}")),
        "footPlant": req.foot_plant,
        "clips": rows,
    });
    let report_name = req.shard.map_or_else(|| "summary.json".to_string(), |(i, n)| format!("summary-{i}-of-{n}.json"));
    let report_path = if req.single {
        let stem = req.out.file_stem().and_then(|s| s.to_str()).unwrap_or("set");
        folder.join(format!("{stem}.{report_name}"))
    } else {
        req.out.join(&report_name)
    };
    let summary = job::write_report(&report_path, &report)
        .map_err(|e| format!("{}: cannot write the report: {e}", report_path.display()));
    Ok(SetExport { clips, summary })
}

/// Writes every clip that moved into the one GLB `req.out`, each animation's `extras` holding
/// its category and source file; a clip that did not move keeps its error.
fn write_single(
    req: &SetExportRequest<'_>,
    target: &Mapped,
    set: &behaviors::BehaviorSet,
    which: &[usize],
    results: Vec<Result<behaviors::Transferred, String>>,
) -> Vec<Result<ClipRow, String>> {
    let extras = |i: usize| {
        let c = &set.clips[i];
        let mut x = json!({ "category": c.category });
        if let Some(f) = &c.file {
            x["source"] = json!(f.display().to_string());
        }
        x
    };
    let clips: Vec<(&retarget_core::Clip, serde_json::Value)> =
        which.iter().zip(&results).filter_map(|(&i, r)| r.as_ref().ok().map(|t| (&t.clip, extras(i)))).collect();
    let written = behaviors::write_one_glb(&target.imported, &clips, req.out);
    which
        .iter()
        .zip(results)
        .map(|(&i, r)| {
            let t = r.map_err(|msg| format!("cannot retarget clip {:?}: {msg}", set.clips[i].name))?;
            written.clone()?;
            Ok(ClipRow { name: t.name, frames: t.clip.frame_count(), metrics: t.metrics, path: req.out.to_path_buf() })
        })
        .collect()
}

/// Writes one transferred clip to `<out>/<name>.<ext>`.
fn write_clip(
    req: &SetExportRequest<'_>,
    target: &Mapped,
    name: &str,
    moved: Result<behaviors::Transferred, String>,
) -> Result<ClipRow, String> {
    let t = moved.map_err(|msg| format!("cannot retarget clip {name:?}: {msg}"))?;
    let bytes = behaviors::encode(&target.imported, &target.map, &t.clip, req.format)
        .map_err(|e| format!("clip {name:?}: cannot write the {}: {e}", req.format.extension()))?;
    let path = req.out.join(format!("{}.{}", behaviors::file_stem(name), req.format.extension()));
    crate::save::write_atomic(&path, &bytes).map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
    Ok(ClipRow { name: name.to_string(), frames: t.clip.frame_count(), metrics: t.metrics, path })
}
