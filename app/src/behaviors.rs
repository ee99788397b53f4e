//! Behavior sets on disk or built in: the manifest read from a folder (or the default one compiled
//! into the binary), synthesised clips made on the canonical skeleton, file clips loaded next to
//! the manifest; and the batch transfer of a whole set onto one character.

use std::{
    path::{Path, PathBuf},
    sync::Arc,
};

use rayon::prelude::*;
use retarget_core::{
    Clip, Imported,
    behavior::set::{self, Category, Manifest, Source},
    behavior::synth,
    canonical,
    mapping::{self, JointMap},
    metrics::{self, Metrics},
    retarget::{self, RetargetOptions, Retargeter},
};

/// The default set's manifest (also in `assets/behaviors/default/manifest.json`).
pub const DEFAULT_MANIFEST: &str = include_str!("../../assets/behaviors/default/manifest.json");

/// A character or motion and its joint map.
pub struct Mapped {
    /// What was read (or made), shared with the studio's documents.
    pub imported: Arc<Imported>,
    /// Its map to the canonical humanoid.
    pub map: JointMap,
}

/// One clip of a loaded set.
pub struct SetClip {
    /// Name in the manifest.
    pub name: String,
    /// Category.
    pub category: Category,
    /// The skeleton the clip plays on (shared by all synthesised clips).
    pub source: Arc<Mapped>,
    /// Index into `source.imported.clips`.
    pub clip: usize,
    /// The motion file it comes from (`None`: synthesised).
    pub file: Option<PathBuf>,
}

impl SetClip {
    /// The motion.
    #[must_use]
    pub fn clip(&self) -> &Clip {
        &self.source.imported.clips[self.clip]
    }
}

/// A loaded behavior set.
pub struct BehaviorSet {
    /// The manifest (for a plain folder, made from its files).
    pub manifest: Manifest,
    /// The manifest file it came from (`None`: built in, or a plain folder).
    pub path: Option<PathBuf>,
    /// The folder its files are in (`None`: built in).
    pub root: Option<PathBuf>,
    /// The clips, in manifest order.
    pub clips: Vec<SetClip>,
    /// Files of a plain folder that give no clip, and why.
    pub skipped: Vec<crate::library::Skipped>,
    /// Other files of a plain folder, not motion files, passed over.
    pub ignored: usize,
}

impl BehaviorSet {
    /// What the set is called where it is reported: its manifest, its folder, or built in.
    #[must_use]
    pub fn shown(&self) -> String {
        match (&self.path, &self.root) {
            (Some(p), _) | (None, Some(p)) => p.display().to_string(),
            (None, None) => "built-in default".to_string(),
        }
    }
}

/// The canonical skeleton with the given clips, mapped.
fn canonical_with(clips: Vec<Clip>) -> Mapped {
    let imported = Imported::from_motion(canonical::skeleton(), clips);
    let report = mapping::auto_map_imported(&imported);
    Mapped { map: JointMap::from_report(&report), imported: Arc::new(imported) }
}

/// Loads a set: `None` is the built-in default; a folder means its `manifest.json`, or, when
/// it has none, its motion files as a library ([`crate::library::load_folder`]).
pub fn load_set(path: Option<&Path>) -> Result<BehaviorSet, String> {
    if let Some(p) = path
        && p.is_dir()
        && !p.join("manifest.json").is_file()
    {
        return crate::library::load_folder(p);
    }
    let (manifest_path, text) = match path {
        None => (None, DEFAULT_MANIFEST.as_bytes().to_vec()),
        Some(p) => {
            let file = if p.is_dir() { p.join("manifest.json") } else { p.to_path_buf() };
            let bytes =
                std::fs::read(&file).map_err(|e| format!("{}: cannot read the manifest: {e}", file.display()))?;
            (Some(file), bytes)
        }
    };
    let shown = manifest_path.as_ref().map_or_else(|| "built-in default set".to_string(), |p| p.display().to_string());
    let manifest = set::parse(&text).map_err(|e| format!("{shown}: {e}"))?;
    // Synthesised clips, in parallel, all on one canonical skeleton.
    let synth: Vec<(usize, Result<Clip, String>)> = manifest
        .clips
        .par_iter()
        .enumerate()
        .filter_map(|(i, e)| match e.source() {
            Source::Synth(spec) => Some((
                i,
                synth::synthesize(spec, manifest.frame_rate)
                    .map_err(|err| err.to_string())
                    .and_then(|s| s.to_clip(&e.name).map_err(|err| err.to_string()))
                    .map_err(|err| format!("{shown}: clip {:?}: {err}", e.name)),
            )),
            Source::File(_) => None,
        })
        .collect();
    let mut synth_clips = Vec::with_capacity(synth.len());
    let mut synth_index = vec![None; manifest.clips.len()];
    for (i, c) in synth {
        synth_index[i] = Some(synth_clips.len());
        synth_clips.push(c?);
    }
    let canonical = Arc::new(canonical_with(synth_clips));
    let dir = manifest_path.as_ref().and_then(|p| p.parent()).map(Path::to_path_buf).unwrap_or_default();
    let mut clips = Vec::with_capacity(manifest.clips.len());
    for (i, e) in manifest.clips.iter().enumerate() {
        let (source, clip) = match e.source() {
            Source::Synth(_) => (Arc::clone(&canonical), synth_index[i].unwrap_or(0)),
            Source::File(rel) => {
                let file = dir.join(rel);
                // A file several entries name (one per animation) is read once.
                let known = clips.iter().find(|c: &&SetClip| c.file.as_deref() == Some(file.as_path()));
                let mapped = match known {
                    Some(c) => Arc::clone(&c.source),
                    None => {
                        let (imported, _, map) = crate::library::read_motion(&file)
                            .map_err(|why| format!("{shown}: clip {:?}: {why}", e.name))?;
                        Arc::new(Mapped { map, imported: Arc::new(imported) })
                    }
                };
                let index = match &e.clip {
                    None => 0,
                    Some(name) => mapped.imported.clips.iter().position(|c| c.name() == name).ok_or_else(|| {
                        format!("{shown}: clip {:?}: {} has no animation named {name:?}", e.name, file.display())
                    })?,
                };
                clips.push(SetClip {
                    name: e.name.clone(),
                    category: e.category,
                    source: mapped,
                    clip: index,
                    file: Some(file),
                });
                continue;
            }
        };
        clips.push(SetClip { name: e.name.clone(), category: e.category, source, clip, file: None });
    }
    let root = manifest_path.as_ref().map(|_| dir.clone());
    Ok(BehaviorSet { manifest, path: manifest_path, root, clips, skipped: Vec::new(), ignored: 0 })
}

/// One clip moved onto the target.
pub struct Transferred {
    /// Clip name.
    pub name: String,
    /// The baked clip on the target skeleton.
    pub clip: Clip,
    /// Quality with foot-plant enforcement (or without, if it was off).
    pub metrics: Metrics,
}

/// The retargeter from `source` onto `target`; errors are labelled `label`.
fn retargeter(source: &Mapped, target: &Mapped, options: RetargetOptions, label: &str) -> Result<Retargeter, String> {
    Retargeter::new(
        (&source.imported.skeleton, &source.imported.frame, &source.map),
        (&target.imported.skeleton, &target.imported.frame, &target.map),
        options,
    )
    .map_err(|e| format!("{label}: {e}"))
}

/// `clip` of `source` baked onto `target` by `rt`, named `name`, and measured; errors are
/// labelled `label`.
fn bake_with(
    rt: &Retargeter,
    source: &Mapped,
    clip: &Clip,
    name: &str,
    target: &Mapped,
    label: &str,
) -> Result<Transferred, String> {
    let (s, t) = (&source.imported.skeleton, &target.imported.skeleton);
    let poses = retarget::bake_poses(rt, s, clip, t, &source.map, &target.map);
    let metrics = metrics::evaluate(rt, s, clip, &source.map, t, &poses, &target.map);
    let baked = retarget::poses_to_clip(name, clip.frame_period(), t, &poses).map_err(|e| format!("{label}: {e}"))?;
    Ok(Transferred { name: name.to_string(), clip: baked, metrics })
}

/// Moves the clips `which` of a set onto `target`, in parallel over all cores.
pub fn transfer_set(
    set: &BehaviorSet,
    which: &[usize],
    target: &Mapped,
    options: RetargetOptions,
) -> Vec<Result<Transferred, String>> {
    which
        .par_iter()
        .map(|&i| {
            let c = &set.clips[i];
            let rt = retargeter(&c.source, target, options, &c.name)?;
            bake_with(&rt, &c.source, c.clip(), &c.name, target, &c.name)
        })
        .collect()
}

/// The character's walker: the set's locomotion clips moved onto it and cut to step cycles
/// (those that are not forward, repeating walks are left out). `None` when the character cannot
/// walk (legs or feet unmapped) or no clip makes a step cycle.
#[must_use]
pub fn walker(set: &BehaviorSet, target: &Mapped) -> Option<retarget_core::behavior::locomotion::Walker> {
    let which: Vec<usize> = (0..set.clips.len()).filter(|&i| set.clips[i].category == Category::Locomotion).collect();
    let moved: Vec<Transferred> =
        transfer_set(set, &which, target, RetargetOptions::default()).into_iter().filter_map(Result::ok).collect();
    let im = &target.imported;
    retarget_core::behavior::locomotion::Walker::from_clips(
        &im.skeleton,
        &im.frame,
        &target.map,
        moved.iter().map(|t| (t.name.as_str(), &t.clip)),
    )
}

/// Decimals a measure is shown with: foot slide (leg lengths per second) is small.
#[must_use]
pub fn measure_decimals(unit: &str) -> usize {
    if unit == "leg/s" { 4 } else { 2 }
}

/// The walking tests of the battery: 2 m ahead and 1 m aside (for an adult; in proportion to
/// the character's size), then back to the start. Measures
/// how far from the last point the walker stopped (bar 5 cm) and its foot slide against that of
/// the clips it blended (bar 1.2x, plus the thousandth of a leg length per second, under a
/// millimetre per second, that every slide bar of the project allows for IK tolerance).
#[must_use]
pub fn walk_tests(
    walker: &retarget_core::behavior::locomotion::Walker,
    skeleton: &retarget_core::Skeleton,
    standing: &[retarget_core::Transform],
) -> Vec<retarget_core::behavior::controllers::TestResult> {
    use retarget_core::{behavior::controllers::TestResult, behavior::locomotion};
    let (at, heading) = walker.rig.placement(skeleton, standing);
    let f = glam::Vec3::new(heading.sin(), 0.0, heading.cos());
    let side = glam::Vec3::new(f.z, 0.0, -f.x);
    // 2 m ahead and 1 m aside for an adult, in proportion for a smaller or larger character.
    let k = walker.rig.size();
    let walk = locomotion::Walk { waypoints: vec![at + (f * 2.0 + side) * k, at], speed: 1.0 * k, fps: 60.0 };
    match locomotion::walk(&walker.rig, skeleton, &walker.map, &walker.gaits, standing, &walk) {
        Ok(r) => {
            let bar = 1.2 * r.clips_foot_slide + 1e-3;
            vec![
                TestResult {
                    name: "walk to a point and back: stop".into(),
                    value: r.stop_error * 100.0,
                    unit: "cm",
                    bar: "< 5 cm".into(),
                    pass: r.stop_error < 0.05,
                },
                TestResult {
                    name: "walk to a point and back: foot slide".into(),
                    value: r.foot_slide,
                    unit: "leg/s",
                    bar: format!("<= {bar:.4} (clips {:.4})", r.clips_foot_slide),
                    pass: r.foot_slide <= bar,
                },
            ]
        }
        Err(e) => vec![TestResult {
            name: format!("walk to a point and back: {e}"),
            value: f32::NAN,
            unit: "",
            bar: "walks".into(),
            pass: false,
        }],
    }
}

/// Output format of an export.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExportFormat {
    /// One BVH per clip with the target's joints.
    Bvh,
    /// One GLB per clip: the target character with the clip as its animation.
    Glb,
    /// One VRM Animation per clip: the target's humanoid and the clip, for any VRM avatar.
    Vrma,
}

impl ExportFormat {
    /// File extension.
    #[must_use]
    pub fn extension(self) -> &'static str {
        match self {
            Self::Bvh => "bvh",
            Self::Glb => "glb",
            Self::Vrma => "vrma",
        }
    }
}

/// One exported clip.
#[derive(Clone, Debug)]
pub struct Exported {
    /// Clip name.
    pub name: String,
    /// Where it was written.
    pub path: PathBuf,
    /// Frames written.
    pub frames: usize,
    /// Quality of the transfer (not computed for clips over [`LONG_CLIP_FRAMES`]).
    pub metrics: Option<Metrics>,
}

/// Clips longer than this (5 minutes at 120 Hz) are transferred to BVH in windows, streaming
/// to the file, so memory stays bounded however long the take.
pub const LONG_CLIP_FRAMES: usize = 36_000;

/// Writes the transfer of `clip` onto `target` as BVH at `path` (atomically), baked in
/// one-minute windows with two-second margins for foot plants and streamed to the file: memory
/// stays bounded for takes of any length.
///
/// # Errors
/// Writing the file.
pub fn write_bvh_windowed(
    rt: &Retargeter,
    source: &retarget_core::Skeleton,
    src_map: &JointMap,
    clip: &Clip,
    target: &retarget_core::Skeleton,
    tgt_map: &JointMap,
    path: &Path,
) -> std::io::Result<()> {
    let frames = clip.frame_count();
    let per_second = (1.0 / clip.frame_period()).round().max(1.0) as usize;
    let mut translating = vec![false; target.len()];
    if let Some(h) = mapping::bone("hips").and_then(|b| tgt_map.get(b))
        && let Some(t) = translating.get_mut(h)
    {
        *t = true;
    }
    let (mut writer, header) =
        retarget_core::io::bvh::StreamWriter::new(target, &translating, frames, clip.frame_period());
    crate::save::write_atomic_with(path, |w| {
        use std::io::Write as _;
        w.write_all(header.as_bytes())?;
        let mut line = String::new();
        let mut failed = None;
        retarget::bake_windowed(
            rt,
            source,
            clip,
            target,
            src_map,
            tgt_map,
            60 * per_second,
            2 * per_second,
            &mut |_, pose| {
                line.clear();
                writer.frame(target, pose, &mut line);
                if failed.is_none()
                    && let Err(e) = w.write_all(line.as_bytes())
                {
                    failed = Some(e);
                }
                true
            },
        );
        failed.map_or(Ok(()), Err)
    })
}

/// The bytes of a baked clip on `target` (mapped by `map`) in `format`.
pub fn encode(target: &Imported, map: &JointMap, clip: &Clip, format: ExportFormat) -> Result<Vec<u8>, String> {
    match format {
        ExportFormat::Bvh => Ok(retarget_core::io::bvh::write(&target.skeleton, Some(clip), None).into_bytes()),
        ExportFormat::Glb => retarget_core::io::gltf::export_glb(target, &[clip]).map_err(|e| e.to_string()),
        ExportFormat::Vrma => retarget_core::avatar::export_vrma(target, map, &[clip]).map_err(|e| e.to_string()),
    }
}

/// A clip name as a file name: letters, digits, `-` and `_` kept, anything else `_`.
#[must_use]
pub fn file_stem(name: &str) -> String {
    let s: String = name.chars().map(|c| if c.is_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
    if s.is_empty() { "clip".into() } else { s }
}

/// Retargets clips `which` of `source` onto `target` and writes each to `out` (a file for one
/// clip, else a folder of `<clip>.<ext>`), in parallel. `done` counts finished clips; setting
/// `cancel` stops before the next clip (files already written stay, each complete).
#[allow(clippy::too_many_arguments)]
pub fn export_clips(
    source: &Mapped,
    which: &[usize],
    target: &Mapped,
    options: RetargetOptions,
    format: ExportFormat,
    out: &Path,
    done: &std::sync::atomic::AtomicUsize,
    cancel: &std::sync::atomic::AtomicBool,
) -> Vec<Result<Exported, String>> {
    let named: Vec<(usize, String)> = which
        .iter()
        .map(|&i| (i, source.imported.clips.get(i).map_or_else(String::new, |c| c.name().to_string())))
        .collect();
    export_named(source, &named, target, options, format, out, done, cancel)
}

/// [`export_clips`] with each clip's name given (a library's clips are named by their files;
/// the name is the file's stem and the clip's name in it).
#[allow(clippy::too_many_arguments)]
pub fn export_named(
    source: &Mapped,
    which: &[(usize, String)],
    target: &Mapped,
    options: RetargetOptions,
    format: ExportFormat,
    out: &Path,
    done: &std::sync::atomic::AtomicUsize,
    cancel: &std::sync::atomic::AtomicBool,
) -> Vec<Result<Exported, String>> {
    use std::sync::atomic::Ordering;
    let single = which.len() == 1 && out.extension().is_some();
    which
        .par_iter()
        .filter_map(|(i, name)| {
            let (i, name) = (*i, name.as_str());
            if cancel.load(Ordering::SeqCst) {
                return None;
            }
            let clip = source.imported.clips.get(i)?;
            let result = (|| {
                let rt = retargeter(source, target, options, clip.name())?;
                let (s, t) = (&source.imported.skeleton, &target.imported.skeleton);
                let path = if single {
                    out.to_path_buf()
                } else {
                    out.join(format!("{}.{}", file_stem(name), format.extension()))
                };
                if format == ExportFormat::Bvh && clip.frame_count() > LONG_CLIP_FRAMES {
                    write_bvh_windowed(&rt, s, &source.map, clip, t, &target.map, &path)
                        .map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
                    return Ok(Exported { name: name.to_string(), path, frames: clip.frame_count(), metrics: None });
                }
                let t = bake_with(&rt, source, clip, name, target, clip.name())?;
                let bytes = encode(&target.imported, &target.map, &t.clip, format)
                    .map_err(|e| format!("{}: {e}", clip.name()))?;
                crate::save::write_atomic(&path, &bytes)
                    .map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
                Ok(Exported { name: name.to_string(), path, frames: t.clip.frame_count(), metrics: Some(t.metrics) })
            })();
            done.fetch_add(1, Ordering::SeqCst);
            Some(result)
        })
        .collect()
}

/// Bakes clips `which` of `source` onto `target`, in parallel, each named as given: one result
/// per entry of `which` unless cancelled. `done` counts finished clips; setting `cancel` stops
/// before the next clip.
pub fn bake_named(
    source: &Mapped,
    which: &[(usize, String)],
    target: &Mapped,
    options: RetargetOptions,
    done: &std::sync::atomic::AtomicUsize,
    cancel: &std::sync::atomic::AtomicBool,
) -> Vec<Result<Transferred, String>> {
    use std::sync::atomic::Ordering;
    which
        .par_iter()
        .filter_map(|(i, name)| {
            if cancel.load(Ordering::SeqCst) {
                return None;
            }
            let result = match source.imported.clips.get(*i) {
                Some(clip) => retargeter(source, target, options, name)
                    .and_then(|rt| bake_with(&rt, source, clip, name, target, name)),
                None => Err(format!("{name}: the motion has no clip #{i}")),
            };
            done.fetch_add(1, Ordering::SeqCst);
            Some(result)
        })
        .collect()
}

/// Writes `target` once with every clip as a named animation, as engines take a character's
/// animation library (Godot, Unity's glTF importers, Blender, three.js). Each animation's
/// `extras` holds what is given with it (its category, where it came from).
///
/// # Errors
/// Encoding or writing the file.
pub fn write_one_glb(target: &Imported, clips: &[(&Clip, serde_json::Value)], path: &Path) -> Result<(), String> {
    let bytes =
        retarget_core::io::gltf::export_glb_library(target, clips).map_err(|e| format!("{}: {e}", path.display()))?;
    crate::save::write_atomic(path, &bytes).map_err(|e| format!("{}: cannot write: {e}", path.display()))
}

/// Clips of one motion, each with its name.
pub type ClipGroup = (Arc<Mapped>, Vec<(usize, String)>);

/// Bakes every clip of each group (a motion and its clips, each named) onto `target` and writes
/// them into one GLB at `out` ([`write_one_glb`]); `extras[g][k]` goes with clip `k` of group
/// `g` (none where missing). A cancelled export writes nothing.
pub fn export_one_glb(
    groups: &[ClipGroup],
    target: &Mapped,
    options: RetargetOptions,
    out: &Path,
    extras: &[Vec<serde_json::Value>],
    done: &std::sync::atomic::AtomicUsize,
    cancel: &std::sync::atomic::AtomicBool,
) -> Vec<Result<Exported, String>> {
    let mut baked = Vec::new();
    for (g, (source, which)) in groups.iter().enumerate() {
        let moved = bake_named(source, which, target, options, done, cancel);
        let x = |k: usize| extras.get(g).and_then(|e| e.get(k)).cloned().unwrap_or(serde_json::Value::Null);
        baked.extend(moved.into_iter().enumerate().map(|(k, r)| (r, x(k))));
    }
    if cancel.load(std::sync::atomic::Ordering::SeqCst) {
        return Vec::new();
    }
    let clips: Vec<(&Clip, serde_json::Value)> =
        baked.iter().filter_map(|(r, x)| r.as_ref().ok().map(|t| (&t.clip, x.clone()))).collect();
    let written = write_one_glb(&target.imported, &clips, out);
    baked
        .into_iter()
        .map(|(r, _)| {
            let t = r?;
            written.clone()?;
            Ok(Exported {
                name: t.name,
                path: out.to_path_buf(),
                frames: t.clip.frame_count(),
                metrics: Some(t.metrics),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_set_loads_and_moves_onto_the_demo() {
        let set = load_set(None).expect("default set");
        assert_eq!(set.clips.len(), set.manifest.clips.len());
        assert!(set.clips.iter().all(|c| c.clip().frame_count() > 60));
        // Export two clips to a folder, then one to a file; a cancelled export writes nothing.
        let d = tempfile::tempdir().expect("tempdir");
        let canonical = &set.clips[0].source;
        let demo_im = retarget_core::behavior::demo::character().expect("demo");
        let demo_map = JointMap::from_report(&mapping::auto_map_imported(&demo_im));
        let demo = Mapped { imported: Arc::new(demo_im), map: demo_map };
        let (done, cancel) = (std::sync::atomic::AtomicUsize::new(0), std::sync::atomic::AtomicBool::new(false));
        let out = export_clips(
            canonical,
            &[0, 1],
            &demo,
            RetargetOptions::default(),
            ExportFormat::Bvh,
            d.path(),
            &done,
            &cancel,
        );
        assert_eq!(out.len(), 2);
        for r in &out {
            let e = r.as_ref().expect("exported");
            assert!(e.path.is_file() && e.path.extension().is_some_and(|x| x == "bvh"), "{}", e.path.display());
        }
        assert_eq!(done.load(std::sync::atomic::Ordering::SeqCst), 2);
        let one = d.path().join("one.glb");
        let out =
            export_clips(canonical, &[3], &demo, RetargetOptions::default(), ExportFormat::Glb, &one, &done, &cancel);
        assert!(out[0].is_ok() && one.is_file());
        cancel.store(true, std::sync::atomic::Ordering::SeqCst);
        let none = d.path().join("none");
        let out = export_clips(
            canonical,
            &[0, 1, 2],
            &demo,
            RetargetOptions::default(),
            ExportFormat::Bvh,
            &none,
            &done,
            &cancel,
        );
        assert!(out.is_empty() && !none.exists());
        let demo = retarget_core::behavior::demo::character().expect("demo");
        let report = mapping::auto_map_imported(&demo);
        let target = Mapped { map: JointMap::from_report(&report), imported: Arc::new(demo) };
        let which: Vec<usize> = (0..set.clips.len()).collect();
        let out = transfer_set(&set, &which, &target, RetargetOptions::default());
        for r in out {
            let t = r.expect("transfer");
            assert_eq!(
                t.clip.frame_count(),
                set.clips.iter().find(|c| c.name == t.name).map_or(0, |c| c.clip().frame_count())
            );
            assert!(t.metrics.bone_length_change < 1e-3, "{}: bones stretch", t.name);
            // The demo's arms have twist joints in the chain: they take only twist, so the
            // arm bones point exactly where the source's do.
            assert!(
                t.metrics.arm_direction_error_deg < 0.5,
                "{}: arm error {}°",
                t.name,
                t.metrics.arm_direction_error_deg
            );
            assert!(t.metrics.below_floor < 0.01, "{}: below floor {}", t.name, t.metrics.below_floor);
        }
    }
}
