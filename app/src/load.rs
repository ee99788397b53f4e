//! Reading files from disk into core's importer (the only place that touches paths).

use std::path::{Path, PathBuf};

use retarget_core::{Axis, Format, Imported, frame, io::RowError};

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
    let imported = retarget_core::import(&bytes, hint, stem, &resolve)
        .map_err(|error| LoadError::Malformed { path: path.to_path_buf(), error })?;
    Ok(with_options(imported, options))
}

/// The user's overrides of up and unit applied, then the facing settled from the map.
fn with_options(mut imported: Imported, options: &LoadOptions) -> Imported {
    if let Some(up) = options.up {
        imported.set_up(up);
    }
    if let Some((name, s)) = &options.unit {
        imported.set_unit(name, *s);
    }
    retarget_core::mapping::settle_facing(&mut imported);
    imported
}

/// Longest BVH header (hierarchy and motion header) read for a skeleton-only load; a real one
/// is a few kilobytes.
const MAX_HEADER_BYTES: usize = 64 << 20;

/// Reads a file for what needs its skeleton alone (`map`): a BVH is streamed, its hierarchy and
/// the few frames the axis detection samples kept and the rest of the motion read past, so memory
/// stays a few megabytes however long the take; the result is what [`load_path`] gives, except
/// that its clip holds only the sampled frames (see `retarget_core::io::import_bvh_skeleton`).
/// Other formats are read whole.
pub fn load_skeleton(path: &Path, options: &LoadOptions) -> Result<Imported, LoadError> {
    use std::io::BufRead as _;
    let is_bvh = path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("bvh"));
    if !is_bvh {
        return load_path(path, options);
    }
    let read_err = |source| LoadError::Read { path: path.to_path_buf(), source };
    let file = std::fs::File::open(path).map_err(read_err)?;
    let mut reader = std::io::BufReader::with_capacity(1 << 20, file);
    // The header: lines up to and including `Frame Time:` (after MOTION).
    let mut header = Vec::new();
    let mut line = Vec::new();
    let mut motion = false;
    loop {
        line.clear();
        if reader.read_until(b'\n', &mut line).map_err(read_err)? == 0 {
            break;
        }
        header.extend_from_slice(&line);
        let text = String::from_utf8_lossy(&line).trim().to_ascii_lowercase();
        motion |= text == "motion";
        if (motion && text.starts_with("frame time")) || header.len() > MAX_HEADER_BYTES {
            break;
        }
    }
    // Not BVH after all (a renamed file): the importer decides from the bytes.
    let first = header.iter().position(|c| !c.is_ascii_whitespace()).map_or(&header[..0], |i| &header[i..]);
    let first = first.strip_prefix(b"\xef\xbb\xbf").unwrap_or(first);
    if !first.get(..9).is_some_and(|h| h.eq_ignore_ascii_case(b"HIERARCHY")) {
        return load_path(path, options);
    }
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("clip");
    let mut line_no = header.iter().filter(|&&c| c == b'\n').count();
    let mut rows = |wanted: &[usize]| -> Result<Vec<String>, RowError> {
        let mut out = Vec::with_capacity(wanted.len());
        let mut next = wanted.iter().copied().peekable();
        let mut index = 0usize;
        while let Some(&want) = next.peek() {
            line.clear();
            match reader.read_until(b'\n', &mut line) {
                Ok(0) => return Err(RowError::Ended { frames: index, line: line_no }),
                Ok(_) => line_no += 1,
                Err(e) => return Err(RowError::Read(format!("cannot read the frames: {e}"))),
            }
            if line.iter().all(u8::is_ascii_whitespace) {
                continue;
            }
            if index == want {
                out.push(String::from_utf8_lossy(&line).into_owned());
                next.next();
            }
            index += 1;
        }
        Ok(out)
    };
    let imported = retarget_core::io::import_bvh_skeleton(&header, stem, &mut rows)
        .map_err(|error| LoadError::Malformed { path: path.to_path_buf(), error })?;
    Ok(with_options(imported, options))
}
