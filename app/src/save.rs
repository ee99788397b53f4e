//! Crash-safe file writes: write a temporary file next to the target, flush it to disk, then
//! rename it over the target, so a reader sees the old file or the new one, never half of one.

use std::{io::Write as _, path::Path};

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Writes `path` atomically from what `fill` streams into it (for output too large to build in
/// memory first): a temporary file is filled, synced and renamed over `path`; on any error the
/// temporary is removed and `path` is untouched.
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut std::io::BufWriter<&mut std::fs::File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        {
            let mut w = std::io::BufWriter::with_capacity(1 << 20, &mut f);
            fill(&mut w)?;
            w.flush()?;
        }
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes `parts`, one after another, to `path` for output that can be made again from its
/// inputs (a transfer, an export, a render): through a temporary file renamed over `path`, so a
/// reader never sees half a file, but without waiting for the disk (`sync_all`), which a file
/// of the artist's own work (a map, a manifest) gets from [`write_atomic`].
pub fn write_output(path: &Path, parts: &[&[u8]]) -> std::io::Result<()> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        for p in parts {
            f.write_all(p)?;
        }
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Removes temporary files that [`write_atomic`] left for `path` when a process died mid-write
/// (the final file is never partial; only these leftovers can remain).
pub fn remove_stale_temps(path: &Path) {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let Some(name) = path.file_name().map(|n| n.to_string_lossy().into_owned()) else { return };
    let prefix = format!(".{name}.");
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        if n.starts_with(&prefix) && n.ends_with(".tmp") {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_the_file_and_leaves_no_temp() {
        let d = tempfile::tempdir().expect("tempdir");
        let p = d.path().join("a.map.json");
        write_atomic(&p, b"one").expect("write");
        write_atomic(&p, b"two").expect("write");
        assert_eq!(std::fs::read(&p).expect("read"), b"two");
        let names: Vec<_> = std::fs::read_dir(d.path()).expect("dir").filter_map(Result::ok).collect();
        assert_eq!(names.len(), 1);
        assert!(write_atomic(&d.path().join("missing/dir/x"), b"x").is_err());
        write_output(&p, &[b"thr", b"ee"]).expect("write");
        assert_eq!(std::fs::read(&p).expect("read"), b"three");
        assert_eq!(std::fs::read_dir(d.path()).expect("dir").count(), 1);
        assert!(write_output(&d.path().join("missing/dir/x"), &[b"x"]).is_err());
    }
}
