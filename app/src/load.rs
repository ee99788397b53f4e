//! Reading files from disk into core's importer (the only place that touches paths).

use std::path::{Path, PathBuf};

use retarget_core::{Axis, Format, Imported, frame};

/// User overrides for detected units and axes.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// Up axis (`--up z`).
    pub up: Option<Axis>,
    /// Unit name and metres per unit (`--unit cm`).
    pub unit: Option<(String, f32)>,
}

/// Why a file could not be loaded. Always names the file.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The file could not be read from disk.
    #[error("{path}: cannot read the file: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The importer rejected the content.
    #[error("{path}: {error}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong, and where.
        error: retarget_core::ImportError,
    },
}

/// Parses a `--unit` value: a unit name (`cm`, `inch`) or a number of metres per unit.
pub fn parse_unit(s: &str) -> Result<(String, f32), String> {
    if let Some(v) = frame::unit_scale(s) {
        return Ok((s.trim().to_ascii_lowercase(), v));
    }
    match s.trim().parse::<f32>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok((format!("{v} m"), v)),
        _ => Err(format!("unknown unit {s:?} (use m, dm, cm, mm, in, ft, asf or metres per unit)")),
    }
}

/// Parses an `--up` value (`x`, `y`, `z`, `-y`, ...).
pub fn parse_axis(s: &str) -> Result<Axis, String> {
    Axis::parse(s).ok_or_else(|| format!("unknown axis {s:?} (use x, y, z, -x, -y or -z)"))
}

/// Reads and imports a file. External glTF resources are resolved next to the file.
pub fn load_path(path: &Path, options: &LoadOptions) -> Result<Imported, LoadError> {
    let bytes = std::fs::read(path).map_err(|source| LoadError::Read { path: path.to_path_buf(), source })?;
    let hint = path.extension().and_then(|e| e.to_str()).and_then(Format::from_extension);
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("clip");
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let resolve = move |uri: &str| -> Option<Vec<u8>> {
        // Only plain relative paths next to the file; no absolute paths or parent escapes.
        let rel = Path::new(uri);
        if rel.is_absolute() || rel.components().any(|c| matches!(c, std::path::Component::ParentDir)) {
            return None;
        }
        std::fs::read(dir.join(rel)).ok()
    };
    let mut imported = retarget_core::import(&bytes, hint, stem, &resolve)
        .map_err(|error| LoadError::Malformed { path: path.to_path_buf(), error })?;
    if let Some(up) = options.up {
        imported.set_up(up);
    }
    if let Some((name, s)) = &options.unit {
        imported.set_unit(name, *s);
    }
    retarget_core::mapping::settle_facing(&mut imported);
    Ok(imported)
}
