//! Helpers the studio tests share.

use std::path::{Path, PathBuf};

/// A file of the corpus (`RETARGET_CORPUS`, relative to the repository root as CI sets it);
/// `None`, with a note, where the corpus is not set.
#[must_use]
pub fn corpus_file(rel: &str) -> Option<PathBuf> {
    let Some(dir) = std::env::var_os("RETARGET_CORPUS") else {
        eprintln!("skipped: RETARGET_CORPUS is not set");
        return None;
    };
    let dir = PathBuf::from(dir);
    // Relative to the repository root (CI sets ../shared/corpus), as the end-to-end tests read it.
    let dir = if dir.is_absolute() { dir } else { Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(dir) };
    let f = dir.join(rel);
    assert!(f.is_file(), "{} is in the corpus", f.display());
    Some(f)
}
