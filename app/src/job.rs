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
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| JobError::Input(format!("{}: cannot read the mapping file: {e}", p.display())))?;
            let f = mapping::MapFile::from_json(&text).map_err(|e| JobError::Input(format!("{}: {e}", p.display())))?;
            f.apply(&im.skeleton)
                .map_err(|e| JobError::Input(format!("{}: does not fit {}: {e}", p.display(), file.display())))
        }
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
