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
    behaviors::{self, Category, Manifest, Source},
    canonical,
    mapping::{self, JointMap},
    metrics::{self, Metrics},
    retarget::{self, RetargetOptions, Retargeter},
    synth,
};

use crate::load::{self, LoadOptions};

/// The default set's manifest (also in `assets/behaviors/default/manifest.json`).
pub const DEFAULT_MANIFEST: &str = include_str!("../../assets/behaviors/default/manifest.json");

/// A character or motion and its joint map.
pub struct Mapped {
    /// What was read (or made).
    pub imported: Imported,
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
    /// The manifest.
    pub manifest: Manifest,
    /// Where it came from (`None`: built in).
    pub path: Option<PathBuf>,
    /// The clips, in manifest order.
    pub clips: Vec<SetClip>,
}

/// The canonical skeleton with the given clips, mapped.
fn canonical_with(clips: Vec<Clip>) -> Mapped {
    let imported = Imported::from_motion(canonical::skeleton(), clips);
    let report = mapping::auto_map_imported(&imported);
    Mapped { map: JointMap::from_report(&report), imported }
}

/// Loads a set: `None` is the built-in default; a folder means its `manifest.json`.
pub fn load_set(path: Option<&Path>) -> Result<BehaviorSet, String> {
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
    let manifest = behaviors::parse(&text).map_err(|e| format!("{shown}: {e}"))?;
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
                let imported = load::load_path(&file, &LoadOptions::default()).map_err(|err| err.to_string())?;
                if imported.clips.is_empty() {
                    return Err(format!("{shown}: clip {:?}: {} has no animation", e.name, file.display()));
                }
                let report = mapping::auto_map_imported(&imported);
                if !report.humanoid {
                    return Err(format!(
                        "{shown}: clip {:?}: {} is not a humanoid: {}",
                        e.name,
                        file.display(),
                        report.reason.unwrap_or_default()
                    ));
                }
                (Arc::new(Mapped { map: JointMap::from_report(&report), imported }), 0)
            }
        };
        clips.push(SetClip { name: e.name.clone(), category: e.category, source, clip });
    }
    Ok(BehaviorSet { manifest, path: manifest_path, clips })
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
            let src = &c.source;
            let rt = Retargeter::new(
                (&src.imported.skeleton, &src.imported.frame, &src.map),
                (&target.imported.skeleton, &target.imported.frame, &target.map),
                options,
            )
            .map_err(|e| format!("{}: {e}", c.name))?;
            let (s, t) = (&src.imported.skeleton, &target.imported.skeleton);
            let poses = retarget::bake_poses(&rt, s, c.clip(), t, &src.map, &target.map);
            let m = metrics::evaluate(&rt, s, c.clip(), &src.map, t, &poses, &target.map);
            let clip = retarget::poses_to_clip(&c.name, c.clip().frame_period(), t, &poses)
                .map_err(|e| format!("{}: {e}", c.name))?;
            Ok(Transferred { name: c.name.clone(), clip, metrics: m })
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
        let demo = retarget_core::demo::character().expect("demo");
        let report = mapping::auto_map_imported(&demo);
        let target = Mapped { map: JointMap::from_report(&report), imported: demo };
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
