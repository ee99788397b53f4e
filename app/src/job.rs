//! What every headless job shares: the error it fails with (bad input, or anything else; the
//! CLI turns the first into exit code 2 and the second into 1), and loading a character with
//! its joint map (from a mapping file, or guessed).

use std::path::Path;

use retarget_core::{Imported, mapping};

use crate::load::{self, LoadError, LoadOptions};

/// Why a headless job failed. The message names the file when there is one.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// An input cannot be read or is malformed.
    #[error("{0}")]
    Input(String),
    /// Anything else: the input is well formed but unusable, or an output cannot be written.
    #[error("{0}")]
    Other(String),
}

impl From<LoadError> for JobError {
    fn from(e: LoadError) -> Self {
        Self::Input(e.to_string())
    }
}

/// The joint map of a file: from a mapping file, or guessed.
///
/// # Errors
/// [`JobError::Input`] when the mapping file cannot be read, parsed or applied;
/// [`JobError::Other`] when no mapping file is given and the skeleton is not a humanoid.
pub fn joint_map(im: &Imported, file: &Path, map_file: Option<&Path>) -> Result<mapping::JointMap, JobError> {
    match map_file {
        Some(p) => read_map_file(p, im).map_err(|e| match e {
            MapRead::Unreadable(msg) => JobError::Input(msg),
            MapRead::Unfit(msg) => JobError::Input(format!("{}: does not fit {}: {msg}", p.display(), file.display())),
        }),
        None => {
            let r = mapping::auto_map_imported(im);
            if !r.humanoid {
                return Err(JobError::Other(format!(
                    "{}: not a humanoid: {}",
                    file.display(),
                    r.reason.unwrap_or_default()
                )));
            }
            Ok(mapping::JointMap::from_report(&r))
        }
    }
}

/// Why a mapping file could not be used.
#[derive(Debug)]
pub enum MapRead {
    /// It cannot be read or is not a map in its format (the message names the file).
    Unreadable(String),
    /// It is a map, but not one of this skeleton.
    Unfit(String),
}

/// Reads a joint map for `im`'s skeleton from `path`, in the format its name says: our
/// `.map.json`, Unity's `.ht`, Godot's `.tres`, or a VRM/VRMA/glTF file's own humanoid table.
///
/// # Errors
/// [`MapRead::Unreadable`] when the file cannot be read or parsed, [`MapRead::Unfit`] when it
/// names joints the skeleton lacks.
pub fn read_map_file(path: &Path, im: &Imported) -> Result<mapping::JointMap, MapRead> {
    let unreadable = |e: &dyn std::fmt::Display| MapRead::Unreadable(format!("{}: {e}", path.display()));
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default();
    let lower = name.to_ascii_lowercase();
    if [".vrm", ".vrma", ".glb", ".gltf"].iter().any(|e| lower.ends_with(e)) {
        let other = load::load_path(path, &LoadOptions::default()).map_err(|e| MapRead::Unreadable(e.to_string()))?;
        let table = other.humanoid.as_ref().ok_or_else(|| unreadable(&"the file has no VRM humanoid table"))?;
        let named = mapping::presets::from_table(table).map_err(|e| unreadable(&e))?;
        return named.apply(&im.skeleton).map_err(|e| MapRead::Unfit(e.to_string()));
    }
    let text = std::fs::read_to_string(path).map_err(|e| unreadable(&format!("cannot read the mapping file: {e}")))?;
    let format = mapping::presets::PresetFormat::from_file_name(name);
    let parsed = match format {
        mapping::presets::PresetFormat::MapJson => mapping::MapFile::from_json(&text).map(|f| f.apply(&im.skeleton)),
        mapping::presets::PresetFormat::UnityHt => {
            mapping::presets::read_unity_ht(&text).map(|n| n.apply(&im.skeleton))
        }
        mapping::presets::PresetFormat::GodotTres => {
            mapping::presets::read_godot_tres(&text).map(|n| n.apply(&im.skeleton))
        }
    };
    parsed.map_err(|e| unreadable(&e))?.map_err(|e| MapRead::Unfit(e.to_string()))
}

/// Loads a character (detected units and axes) and maps it (from `map_file`, else
/// automatically).
///
/// # Errors
/// The file cannot be loaded, or [`joint_map`] fails.
pub fn load_mapped(path: &Path, map_file: Option<&Path>) -> Result<(Imported, mapping::JointMap), JobError> {
    let im = load::load_path(path, &LoadOptions::default())?;
    let map = joint_map(&im, path, map_file)?;
    Ok((im, map))
}

/// Writes a JSON report (pretty-printed) to `path`, atomically.
///
/// # Errors
/// Writing the file.
pub fn write_report(path: &Path, report: &serde_json::Value) -> std::io::Result<()> {
    let text = serde_json::to_string_pretty(report).unwrap_or_default();
    crate::save::write_atomic(path, text.as_bytes())
}
