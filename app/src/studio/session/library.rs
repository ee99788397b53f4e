//! A library of clips in the session: the rows (one per clip of a folder's motion files, each
//! file mapped on its own), the files skipped and why, the quality of each clip on the current
//! target (computed in the background by the app and handed in), the search, sort and grouping
//! the panel shows, and previewing a row (its file becomes the source, so its map is edited
//! and saved as any source's is, and the row follows).

use std::{path::PathBuf, sync::Arc};

use retarget_core::{
    behavior::set::{Category, Entry, Manifest},
    metrics::{self, Grade, Metrics},
};

use super::{Session, Slot, Status};
use crate::{behaviors::Mapped, library::Skipped};

/// The quality of one clip on the target.
#[derive(Clone, Debug, PartialEq)]
pub struct Quality {
    /// With foot plants (or as the options say).
    pub with: Metrics,
    /// Without foot plants.
    pub without: Metrics,
    /// Each check against the project's bars.
    pub checks: Vec<metrics::Check>,
    /// The worst of them.
    pub grade: Grade,
}

impl Quality {
    /// Grades the two transfers of a clip.
    #[must_use]
    pub fn new(with: Metrics, without: Metrics) -> Self {
        let checks = metrics::checks(&with, &without);
        let grade = metrics::worst(&checks);
        Self { with, without, checks, grade }
    }

    /// Foot slide over the source's ([`metrics::slide_ratio`]).
    #[must_use]
    pub fn slide_ratio(&self) -> f32 {
        metrics::slide_ratio(&self.with)
    }

    /// Jerk with foot plants over jerk without.
    #[must_use]
    pub fn jerk_ratio(&self) -> f32 {
        metrics::jerk_over_without(&self.with, &self.without)
    }
}

/// One clip of the library.
pub struct LibraryRow {
    /// Unique in the session (rows are inserted as their files are read).
    pub id: u64,
    /// Its manifest entry (name, category, params, file relative to the library).
    pub entry: Entry,
    /// The motion file.
    pub file: PathBuf,
    /// Order of the file in the library (name order).
    pub order: usize,
    /// The file's motion and map (shared by the clips of one file).
    pub source: Arc<Mapped>,
    /// Index of the clip in the file.
    pub clip: usize,
    /// Doubtful bones of the file's map (the automatic map's ambiguous ones not set by hand).
    pub doubtful: usize,
    /// Quality on the current target, once computed.
    pub quality: Option<Quality>,
    /// Why the quality could not be measured on the target (a required bone unmapped).
    pub problem: Option<String>,
    /// Bumped when the row's map or the target changes: a quality measured before is stale.
    pub version: u64,
}

/// How the rows are ordered.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LibrarySort {
    /// By name (the library's file order).
    #[default]
    Name,
    /// Worst grade first, then worst foot slide.
    Worst,
    /// Worst foot slide (against the source's) first.
    Slide,
    /// Worst jerk (with foot plants against without) first.
    Jerk,
    /// Worst arm-direction error first.
    Arm,
}

impl LibrarySort {
    /// Every order, as the panel offers them.
    pub const ALL: [Self; 5] = [Self::Name, Self::Worst, Self::Slide, Self::Jerk, Self::Arm];

    /// As shown.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            Self::Name => "Name",
            Self::Worst => "Worst first",
            Self::Slide => "Foot slide",
            Self::Jerk => "Jerk",
            Self::Arm => "Arm error",
        }
    }
}

/// A folder of clips, as it loads and once loaded.
#[derive(Default)]
pub struct Library {
    /// The folder.
    pub root: PathBuf,
    /// The clips, in no particular order (see [`Session::library_order`]).
    pub rows: Vec<LibraryRow>,
    /// Files that gave no clip, and why.
    pub skipped: Vec<Skipped>,
    /// Other files, not motion, passed over.
    pub ignored: usize,
    /// Files read so far, and in all.
    pub progress: (usize, usize),
    /// Still reading files.
    pub loading: bool,
    /// The row previewed.
    pub current: Option<u64>,
    /// Row order.
    pub sort: LibrarySort,
    /// Rows grouped by category.
    pub grouped: bool,
    /// Only rows whose name or category contains this (any case).
    pub search: String,
    /// The target the qualities were computed on (its document id).
    pub quality_target: u64,
}

/// One file of a library read in the background, handed to the session.
#[derive(Clone, Debug)]
pub struct LibraryFile {
    /// Order of the file in the library.
    pub order: usize,
    /// The file.
    pub path: PathBuf,
    /// Its clips, or why it was skipped.
    pub read: Arc<Result<crate::library::ReadFile, String>>,
}

impl PartialEq for LibraryFile {
    fn eq(&self, other: &Self) -> bool {
        self.order == other.order && Arc::ptr_eq(&self.read, &other.read)
    }
}

/// Category order in the panel.
pub const CATEGORIES: [Category; 6] =
    [Category::Locomotion, Category::Idle, Category::Gesture, Category::Head, Category::Reach, Category::Other];

impl Session {
    /// Starts a library (its files are read by the app and handed in as [`LibraryFile`]s).
    pub(super) fn start_library(&mut self, root: PathBuf, total: usize, ignored: usize) {
        self.library = Some(Library {
            root,
            progress: (0, total),
            loading: total > 0,
            ignored,
            grouped: true,
            ..Library::default()
        });
        self.library_shown = true;
    }

    /// Takes in one file of the library: its rows, or its skip reason. The first clip read plays.
    pub(super) fn library_file(&mut self, f: LibraryFile) {
        let Some(lib) = &mut self.library else { return };
        lib.progress.0 += 1;
        lib.loading = lib.progress.0 < lib.progress.1;
        match f.read.as_ref() {
            Ok(read) => {
                let doubtful = read.doubtful;
                for (entry, clip) in &read.clips {
                    let id = self.next_row;
                    self.next_row += 1;
                    lib.rows.push(LibraryRow {
                        id,
                        entry: entry.clone(),
                        file: f.path.clone(),
                        order: f.order,
                        source: Arc::clone(&read.mapped),
                        clip: *clip,
                        doubtful,
                        quality: None,
                        problem: None,
                        version: 0,
                    });
                }
            }
            Err(reason) => lib.skipped.push(Skipped { path: f.path.clone(), reason: reason.clone() }),
        }
        lib.skipped.sort_by(|a, b| a.path.cmp(&b.path));
        if !lib.loading {
            let (n, s) = (lib.rows.len(), lib.skipped.len());
            self.status = Some(Status {
                text: format!("Library {}: {n} clips, {s} files skipped", lib.root.display()),
                is_error: false,
            });
        }
        if lib.current.is_none()
            && let Some(first) = self.library_order().first().copied()
        {
            self.preview_row(first);
        }
    }

    /// The rows shown, in order: searched, sorted, and grouped by category when asked.
    #[must_use]
    pub fn library_order(&self) -> Vec<u64> {
        let Some(lib) = &self.library else { return Vec::new() };
        let needle = lib.search.trim().to_lowercase();
        let mut rows: Vec<&LibraryRow> = lib
            .rows
            .iter()
            .filter(|r| {
                needle.is_empty()
                    || r.entry.name.to_lowercase().contains(&needle)
                    || category_label(r.entry.category).to_lowercase().contains(&needle)
            })
            .collect();
        let key = |r: &LibraryRow| -> f32 {
            let Some(q) = &r.quality else { return f32::NEG_INFINITY };
            match lib.sort {
                LibrarySort::Name => 0.0,
                LibrarySort::Worst => q.grade as u8 as f32 * 1e6 + q.slide_ratio().min(1e5),
                LibrarySort::Slide => q.slide_ratio(),
                LibrarySort::Jerk => q.jerk_ratio(),
                LibrarySort::Arm => q.with.arm_direction_error_deg,
            }
        };
        rows.sort_by(|a, b| {
            let group = |r: &LibraryRow| {
                if lib.grouped { CATEGORIES.iter().position(|c| *c == r.entry.category).unwrap_or(9) } else { 0 }
            };
            group(a)
                .cmp(&group(b))
                .then_with(|| key(b).total_cmp(&key(a)))
                .then_with(|| (a.order, a.clip).cmp(&(b.order, b.clip)))
        });
        rows.iter().map(|r| r.id).collect()
    }

    /// A row by id.
    #[must_use]
    pub fn library_row(&self, id: u64) -> Option<&LibraryRow> {
        self.library.as_ref().and_then(|l| l.rows.iter().find(|r| r.id == id))
    }

    /// Previews a row: its file becomes the source (unless it already is) and its clip plays.
    pub(super) fn preview_row(&mut self, id: u64) {
        let Some(row) = self.library_row(id) else { return };
        let (file, clip, source) = (row.file.clone(), row.clip, Arc::clone(&row.source));
        let same = self.source.as_ref().is_some_and(|d| Arc::ptr_eq(&d.imported, &source.imported));
        if let Some(lib) = &mut self.library {
            lib.current = Some(id);
        }
        if same {
            if clip != self.clip {
                self.clip = clip;
                self.time = 0.0;
                self.rebuild_preview();
            }
        } else {
            if let Some(n) = self.set_doc_at(Slot::Source, file, Arc::clone(&source.imported), clip) {
                self.status = Some(n);
            }
        }
        self.playing = true;
        self.library_shown = true;
    }

    /// Moves the preview `by` rows up or down the shown order.
    pub(super) fn step_row(&mut self, by: i32) {
        let order = self.library_order();
        if order.is_empty() {
            return;
        }
        let at = self.library.as_ref().and_then(|l| l.current).and_then(|c| order.iter().position(|&r| r == c));
        let next = match at {
            Some(i) => (i as i64 + i64::from(by)).clamp(0, order.len() as i64 - 1) as usize,
            None => 0,
        };
        self.preview_row(order[next]);
    }

    /// The source's map changed: the rows of its file take it (their quality is measured again).
    pub(super) fn library_source_changed(&mut self) {
        let (Some(doc), Some(lib)) = (&self.source, &mut self.library) else { return };
        let mapped = Arc::new(Mapped { imported: Arc::clone(&doc.imported), map: doc.map.clone() });
        let doubtful = doc.report.ambiguous().iter().filter(|&&b| !doc.map.locked[b]).count();
        for r in &mut lib.rows {
            if Arc::ptr_eq(&r.source.imported, &doc.imported) {
                r.source = Arc::clone(&mapped);
                r.doubtful = doubtful;
                r.quality = None;
                r.problem = None;
                r.version += 1;
            }
        }
    }

    /// The target changed (or the options did): every quality is measured again.
    pub(super) fn library_target_changed(&mut self) {
        if let Some(lib) = &mut self.library {
            for r in &mut lib.rows {
                r.quality = None;
                r.problem = None;
                r.version += 1;
            }
            lib.quality_target = self.target.as_ref().map_or(0, |d| d.id);
        }
    }

    /// The manifest of the library as loaded, or as the artist has since fixed it.
    #[must_use]
    pub fn library_manifest(&self) -> Option<Manifest> {
        let lib = self.library.as_ref()?;
        let rows = sorted_rows(lib);
        let name = lib.root.file_name().map_or_else(|| "library".to_string(), |n| n.to_string_lossy().into_owned());
        Some(Manifest {
            name,
            description: format!("Saved by Retarget Studio from {}", lib.root.display()),
            frame_rate: 60.0,
            clips: rows.iter().map(|r| r.entry.clone()).collect(),
        })
    }
}

/// A category as the panel names it.
#[must_use]
pub fn category_label(c: Category) -> &'static str {
    match c {
        Category::Locomotion => "Locomotion",
        Category::Idle => "Idle",
        Category::Gesture => "Gesture",
        Category::Head => "Head",
        Category::Reach => "Reach",
        Category::Other => "Other",
    }
}

impl Session {
    /// Writes the library's manifest at `path` (its files named relative to the manifest's
    /// folder, which must hold them all).
    pub(super) fn save_library(&mut self, path: &std::path::Path) {
        let (Some(m), Some(lib)) = (self.library_manifest(), &self.library) else { return };
        let clips = m.clips.len();
        let files: Vec<Option<&std::path::Path>> = sorted_rows(lib).iter().map(|r| Some(r.file.as_path())).collect();
        self.status = Some(match crate::library::write_manifest(m, &files, path) {
            Ok(()) => {
                Status { text: format!("Saved the library as {} ({clips} clips)", path.display()), is_error: false }
            }
            Err(e) => Status { text: e, is_error: true },
        });
    }
}

/// The rows in file order (the manifest's order).
fn sorted_rows(lib: &Library) -> Vec<&LibraryRow> {
    let mut rows: Vec<&LibraryRow> = lib.rows.iter().collect();
    rows.sort_by_key(|r| (r.order, r.clip));
    rows
}
