//! Libraries: a plain folder of motion files read as a behavior set, without a manifest.
//!
//! Every motion file under the folder (BVH, FBX, GLB/glTF, VRMA; recursive, in name order) is
//! imported and mapped on its own, with its sidecar map (`<file>.map.json`) when it has one, so
//! one library may mix skeletons. Each clip that moves becomes an entry, its category and
//! parameters guessed from the motion ([`retarget_core::behavior::describe`]). A file that is
//! not humanoid motion is listed as skipped with the reason, never dropped. [`save_manifest`]
//! writes the set as a manifest that [`crate::behaviors::load_set`] reads back to the same set.

use std::{
    path::{Path, PathBuf},
    sync::Arc,
};

use retarget_core::{
    Imported,
    behavior::{
        describe,
        set::{Entry, Manifest},
    },
    mapping::{self, JointMap},
};

use crate::{
    behaviors::{BehaviorSet, Mapped, SetClip},
    load::{self, LoadOptions},
};

/// The file extensions read as motion (compared without case).
pub const MOTION_EXTENSIONS: &[&str] = &["bvh", "fbx", "glb", "gltf", "vrma"];

/// A file of the library that gives no clip, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Skipped {
    /// The file.
    pub path: PathBuf,
    /// Why it gives no clip.
    pub reason: String,
}

/// The motion files under `dir`, recursively, in name order (folders and files sorted by name
/// together, as a file browser lists them), and how many other files were passed over.
///
/// # Errors
/// `dir` cannot be listed (a sub-folder that cannot be listed is passed over).
pub fn motion_files(dir: &Path) -> Result<(Vec<PathBuf>, usize), String> {
    let mut files = Vec::new();
    let mut other = 0;
    let entries = std::fs::read_dir(dir).map_err(|e| format!("{}: cannot list the folder: {e}", dir.display()))?;
    walk(entries, &mut files, &mut other, 0);
    Ok((files, other))
}

/// Deepest folder nesting a library is read to (a link loop ends here).
const MAX_DEPTH: usize = 16;

fn walk(entries: std::fs::ReadDir, files: &mut Vec<PathBuf>, other: &mut usize, depth: usize) {
    let mut paths: Vec<PathBuf> = entries.filter_map(Result::ok).map(|e| e.path()).collect();
    paths.sort();
    for p in paths {
        let hidden = p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with('.'));
        if hidden {
            continue;
        }
        if p.is_dir() {
            if depth < MAX_DEPTH
                && let Ok(sub) = std::fs::read_dir(&p)
            {
                walk(sub, files, other, depth + 1);
            }
        } else if is_motion(&p) {
            files.push(p);
        } else if !p.to_string_lossy().ends_with(".map.json") {
            *other += 1;
        }
    }
}

/// Whether a path names a motion file by its extension.
#[must_use]
pub fn is_motion(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| MOTION_EXTENSIONS.iter().any(|m| e.eq_ignore_ascii_case(m)))
}

/// The sidecar mapping file of a character or motion: `<file>.map.json`.
#[must_use]
pub fn sidecar_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".map.json");
    PathBuf::from(s)
}

/// The map a file's sidecar holds: `None` without one, else the map or why it was left alone
/// (unreadable, or made for another skeleton).
#[must_use]
pub fn sidecar_map(path: &Path, imported: &Imported) -> Option<Result<JointMap, String>> {
    let sc = sidecar_path(path);
    if !sc.is_file() {
        return None;
    }
    Some(
        std::fs::read_to_string(&sc)
            .map_err(|e| e.to_string())
            .and_then(|t| mapping::MapFile::from_json(&t).map_err(|e| e.to_string()))
            .and_then(|f| {
                if f.matches(&imported.skeleton) {
                    f.apply(&imported.skeleton).map_err(|e| e.to_string())
                } else {
                    Err("it was made for another skeleton".to_string())
                }
            }),
    )
}

/// A motion file read and mapped (its sidecar's map when it has one), with the automatic map's
/// report. `Err` names the file: unreadable, no animation, or not a humanoid.
pub fn read_motion(path: &Path) -> Result<(Imported, mapping::MappingReport, JointMap), String> {
    let imported = load::load_path(path, &LoadOptions::default()).map_err(|e| e.to_string())?;
    let shown = path.display();
    if imported.clips.is_empty() {
        return Err(format!("{shown}: holds no animation"));
    }
    let report = mapping::auto_map_imported(&imported);
    let map = match sidecar_map(path, &imported) {
        Some(Ok(m)) => m,
        _ => JointMap::from_report(&report),
    };
    if !(report.humanoid || map.missing_required().is_empty()) {
        return Err(format!("{shown}: not a humanoid: {}", report.reason.clone().unwrap_or_default()));
    }
    Ok((imported, report, map))
}

/// One library file read: the mapped motion and, per clip that moves, its manifest entry and
/// index in the file.
pub struct ReadFile {
    /// The motion, mapped (its sidecar's map when it has one).
    pub mapped: Arc<Mapped>,
    /// The entries, with the index of their clip in the file.
    pub clips: Vec<(Entry, usize)>,
    /// Doubtful bones of the map: the automatic map's ambiguous ones not set by hand.
    pub doubtful: usize,
}

impl std::fmt::Debug for ReadFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReadFile").field("clips", &self.clips.len()).field("doubtful", &self.doubtful).finish()
    }
}

/// Reads one file of the library rooted at `root`: imported, mapped, and each clip that moves
/// described. `Err` is the reason it is skipped (it names the file).
pub fn read_file(root: &Path, path: &Path) -> Result<ReadFile, String> {
    let (imported, report, map) = read_motion(path)?;
    let shown = path.display();
    let rel = path.strip_prefix(root).unwrap_or(path);
    let (file, stem) = (slash_path(rel), slash_path(&rel.with_extension("")));
    let moving: Vec<usize> = (0..imported.clips.len()).filter(|&i| !imported.clips[i].is_still()).collect();
    if moving.is_empty() {
        return Err(format!("{shown}: its animation moves no joint"));
    }
    let several = imported.clips.len() > 1;
    let clips = moving
        .iter()
        .map(|&i| {
            let clip = &imported.clips[i];
            let d = describe::describe(&imported.skeleton, &imported.frame, &map, clip);
            let entry = Entry {
                name: if several { format!("{stem}: {}", clip.name()) } else { stem.clone() },
                category: d.category,
                params: d.params,
                synth: None,
                file: Some(file.clone()),
                clip: several.then(|| clip.name().to_string()),
            };
            (entry, i)
        })
        .collect();
    let doubtful = report.ambiguous().iter().filter(|&&b| !map.locked[b]).count();
    Ok(ReadFile { mapped: Arc::new(Mapped { imported: Arc::new(imported), map }), clips, doubtful })
}

/// The set a folder's files make, from what [`read_file`] gave for each (in name order).
#[must_use]
pub fn assemble(root: &Path, read: Vec<(PathBuf, Result<ReadFile, String>)>, ignored: usize) -> BehaviorSet {
    let mut clips = Vec::new();
    let mut entries = Vec::new();
    let mut skipped = Vec::new();
    for (path, r) in read {
        match r {
            Ok(f) => {
                for (entry, i) in f.clips {
                    clips.push(SetClip {
                        name: entry.name.clone(),
                        category: entry.category,
                        source: Arc::clone(&f.mapped),
                        clip: i,
                        file: Some(path.clone()),
                    });
                    entries.push(entry);
                }
            }
            Err(reason) => skipped.push(Skipped { path, reason }),
        }
    }
    let name = root.file_name().map_or_else(|| "library".to_string(), |n| n.to_string_lossy().into_owned());
    BehaviorSet {
        manifest: Manifest {
            name,
            description: format!("The motion files of {}", root.display()),
            frame_rate: 60.0,
            clips: entries,
        },
        path: None,
        root: Some(root.to_path_buf()),
        clips,
        skipped,
        ignored,
    }
}

/// A relative path as a manifest writes it: its parts joined by `/`.
#[must_use]
pub fn slash_path(rel: &Path) -> String {
    rel.components().map(|c| c.as_os_str().to_string_lossy().into_owned()).collect::<Vec<_>>().join("/")
}

/// Reads a plain folder as a set, its files in parallel.
///
/// # Errors
/// The folder cannot be listed, or holds no clip (the reasons each file was skipped are given).
pub fn load_folder(dir: &Path) -> Result<BehaviorSet, String> {
    use rayon::prelude::*;
    let (files, ignored) = motion_files(dir)?;
    let read: Vec<(PathBuf, Result<ReadFile, String>)> =
        files.into_par_iter().map(|p| (p.clone(), read_file(dir, &p))).collect();
    let set = assemble(dir, read, ignored);
    if set.clips.is_empty() {
        let why: Vec<String> = set.skipped.iter().map(|s| s.reason.clone()).collect();
        return Err(format!(
            "{}: no humanoid motion in the folder ({} motion files{}{})",
            dir.display(),
            set.skipped.len(),
            if why.is_empty() { "" } else { ": " },
            why.join("; ")
        ));
    }
    Ok(set)
}

/// Writes `manifest` at `path` (atomically), each entry's file (`files`, in entry order; `None`
/// for a synthesised clip, which keeps its spec) named relative to the manifest's folder.
///
/// # Errors
/// A file is not inside that folder (a manifest names files inside it only), or the manifest
/// cannot be written.
pub fn write_manifest(mut manifest: Manifest, files: &[Option<&Path>], path: &Path) -> Result<(), String> {
    let dir = path.parent().unwrap_or(Path::new(""));
    for (e, file) in manifest.clips.iter_mut().zip(files) {
        if let Some(file) = file {
            let rel = file.strip_prefix(dir).map_err(|_| {
                format!("{}: outside {}; a manifest names files inside its folder", file.display(), dir.display())
            })?;
            e.file = Some(slash_path(rel));
        }
    }
    let text = serde_json::to_string_pretty(&manifest).map_err(|e| e.to_string())?;
    crate::save::write_atomic(path, text.as_bytes()).map_err(|e| format!("{}: cannot write: {e}", path.display()))
}

/// Writes the set's manifest as `dir/manifest.json` ([`write_manifest`]).
///
/// # Errors
/// As [`write_manifest`].
pub fn save_manifest(set: &BehaviorSet, dir: &Path) -> Result<PathBuf, String> {
    let files: Vec<Option<&Path>> = set.clips.iter().map(|c| c.file.as_deref()).collect();
    let path = dir.join("manifest.json");
    write_manifest(set.manifest.clone(), &files, &path)?;
    Ok(path)
}

/// Most frames of a clip measured for its quality (a minute at 120 Hz, as the studio previews).
pub const MEASURED_FRAMES: usize = 7_200;

/// Clip `clip` of `source` moved onto `target`: its metrics with the options as given and
/// without foot plants, over at most [`MEASURED_FRAMES`] frames (a longer take is baked in
/// windows, as the preview is).
///
/// # Errors
/// The retargeter cannot be built for the pair (a required bone is unmapped).
pub fn measure(
    source: &Mapped,
    clip: usize,
    target: &Mapped,
    options: retarget_core::retarget::RetargetOptions,
) -> Result<(retarget_core::metrics::Metrics, retarget_core::metrics::Metrics), String> {
    use retarget_core::{metrics, retarget};
    let c = source.imported.clips.get(clip).ok_or_else(|| format!("no clip {clip}"))?;
    let (s, t) = (&source.imported.skeleton, &target.imported.skeleton);
    let frames = c.frame_count().min(MEASURED_FRAMES);
    let one = |options| -> Result<metrics::Metrics, String> {
        let rt = retarget::Retargeter::new(
            (s, &source.imported.frame, &source.map),
            (t, &target.imported.frame, &target.map),
            options,
        )
        .map_err(|e| e.to_string())?;
        let poses = if frames == c.frame_count() {
            retarget::bake_poses(&rt, s, c, t, &source.map, &target.map)
        } else {
            let per_second = (1.0 / c.frame_period()).round().max(1.0) as usize;
            let mut poses = Vec::with_capacity(frames);
            retarget::bake_windowed(&rt, s, c, t, &source.map, &target.map, frames, 2 * per_second, &mut |_, p| {
                poses.push(p.to_vec());
                poses.len() < frames
            });
            poses
        };
        Ok(metrics::evaluate(&rt, s, c, &source.map, t, &poses, &target.map))
    };
    let with = one(options)?;
    let without = one(retarget::RetargetOptions { foot_plant: false, ..options })?;
    Ok((with, without))
}

/// A loaded set as the files its clips come from, in set order: each file's motion with its
/// entries (a manifest's synthesised clips share the canonical skeleton, under `synth_path`).
#[must_use]
pub fn set_files(set: &BehaviorSet, synth_path: &Path) -> Vec<(PathBuf, ReadFile)> {
    let mut out: Vec<(PathBuf, ReadFile)> = Vec::new();
    for (c, e) in set.clips.iter().zip(&set.manifest.clips) {
        let path = c.file.clone().unwrap_or_else(|| synth_path.to_path_buf());
        match out.iter_mut().find(|(_, f)| Arc::ptr_eq(&f.mapped, &c.source)) {
            Some((_, f)) => f.clips.push((e.clone(), c.clip)),
            None => {
                let report = mapping::auto_map_imported(&c.source.imported);
                let doubtful = report.ambiguous().iter().filter(|&&b| !c.source.map.locked[b]).count();
                let clips = vec![(e.clone(), c.clip)];
                out.push((path, ReadFile { mapped: Arc::clone(&c.source), clips, doubtful }));
            }
        }
    }
    out
}
