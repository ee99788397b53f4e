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
    /// Read files through a memory map rather than copying them in: for a process that ends with
    /// its job (a CLI transfer), never the studio, since a file cut short by another program
    /// while mapped ends the process. A map that cannot be made falls back to reading.
    pub mapped: bool,
    /// Threads an import may use (0 or 1: the calling thread alone).
    pub threads: usize,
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
    let bytes = read(path, options.mapped).map_err(|source| LoadError::Read { path: path.to_path_buf(), source })?;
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
    let cores = crate::cores::Cores::new(options.threads);
    let imported = retarget_core::import_on(&cores, &bytes, hint, stem, &resolve)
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

/// A file's bytes, mapped or read.
enum Bytes {
    Mapped(memmap2::Mmap),
    Read(Vec<u8>),
}

impl std::ops::Deref for Bytes {
    type Target = [u8];

    fn deref(&self) -> &[u8] {
        match self {
            Self::Mapped(m) => m,
            Self::Read(v) => v,
        }
    }
}

/// The file's bytes: mapped where `mapped` asks for it and the file is not empty, else read.
fn read(path: &Path, mapped: bool) -> std::io::Result<Bytes> {
    if mapped {
        let file = std::fs::File::open(path)?;
        if file.metadata()?.len() > 0 {
            #[allow(unsafe_code)]
            // SAFETY: the map is read-only and private to this process; it stays valid while
            // another program changes the file, except that pages cut off by truncation fault,
            // which is why only a one-job process asks for it (`LoadOptions::mapped`).
            if let Ok(map) = unsafe { memmap2::Mmap::map(&file) } {
                return Ok(Bytes::Mapped(map));
            }
        }
    }
    std::fs::read(path).map(Bytes::Read)
}

/// A file's lines (each with its `\n`), from a reader or from bytes in memory.
enum Lines<'a> {
    Reader { reader: std::io::BufReader<std::fs::File>, line: Vec<u8> },
    Bytes(&'a [u8]),
}

impl Lines<'_> {
    /// The next line (`None` at the end).
    fn next_line(&mut self) -> std::io::Result<Option<&[u8]>> {
        use std::io::BufRead as _;
        match self {
            Self::Reader { reader, line } => {
                line.clear();
                Ok((reader.read_until(b'\n', line)? > 0).then_some(&line[..]))
            }
            Self::Bytes(rest) => {
                if rest.is_empty() {
                    return Ok(None);
                }
                let end = memchr::memchr(b'\n', rest).map_or(rest.len(), |i| i + 1);
                let (line, more) = rest.split_at(end);
                *rest = more;
                Ok(Some(line))
            }
        }
    }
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
    let is_bvh = path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("bvh"));
    if !is_bvh {
        return load_path(path, options);
    }
    let read_err = |source| LoadError::Read { path: path.to_path_buf(), source };
    // Mapped, the file is scanned in place; else streamed through a buffer.
    let mapped = if options.mapped { Some(read(path, true).map_err(read_err)?) } else { None };
    let mut lines = match &mapped {
        Some(bytes) => Lines::Bytes(bytes),
        None => Lines::Reader {
            reader: std::io::BufReader::with_capacity(1 << 20, std::fs::File::open(path).map_err(read_err)?),
            line: Vec::new(),
        },
    };
    // The header: lines up to and including `Frame Time:` (after MOTION).
    let mut header = Vec::new();
    let mut motion = false;
    while let Some(line) = lines.next_line().map_err(read_err)? {
        header.extend_from_slice(line);
        let text = String::from_utf8_lossy(line).trim().to_ascii_lowercase();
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
            let line = match lines.next_line() {
                Ok(None) => return Err(RowError::Ended { frames: index, line: line_no }),
                Ok(Some(line)) => line,
                Err(e) => return Err(RowError::Read(format!("cannot read the frames: {e}"))),
            };
            line_no += 1;
            if line.iter().all(u8::is_ascii_whitespace) {
                continue;
            }
            if index == want {
                out.push(String::from_utf8_lossy(line).into_owned());
                next.next();
            }
            index += 1;
        }
        Ok(out)
    };
    let imported = retarget_core::io::import_bvh_skeleton(&header, stem, &mut rows)
        .map_err(|error| LoadError::Malformed { path: path.to_path_buf(), error })?;
    let r = with_options(imported, options);
    Ok(r)
}
