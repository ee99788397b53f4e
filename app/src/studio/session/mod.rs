//! The session model: the two slots and their documents, the [`Command`]s the UI sends, and
//! [`Session::apply`], the only place session state changes. It uses no window, widget or GPU
//! types: it is driven and tested without a window (`tests`). Map edits and undo live in
//! `edit`, the retarget preview in `preview`, behavior tests and BML in `perform`.

use std::{
    path::PathBuf,
    sync::{
        Arc,
        atomic::{AtomicU64, Ordering},
    },
};

use glam::Vec3;
use retarget_core::{
    Imported,
    mapping::{self, HUMANOID, JointMap, MappingReport},
    retarget::RetargetOptions,
};

use crate::load::{self, LoadOptions};

mod edit;
mod library;
mod perform;
mod preview;
#[cfg(test)]
mod tests;

pub use edit::MapEdit;
pub use library::{CATEGORIES, Library, LibraryFile, LibraryRow, LibrarySort, Quality, category_label};
pub use perform::{DEFAULT_BML, Performance, scene_objects};
pub use preview::{PREVIEW_FRAMES, Preview};

/// Which slot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    /// The motion to transfer.
    Source,
    /// The character that receives it.
    Target,
}

impl Slot {
    /// The slot's name as the UI shows it.
    pub(super) fn label(self) -> &'static str {
        match self {
            Self::Source => "Source",
            Self::Target => "Target",
        }
    }
}

/// A loaded file and its joint map.
pub struct Document {
    /// Where it came from.
    pub path: PathBuf,
    /// What was read (shared with a library's clips).
    pub imported: Arc<Imported>,
    /// The automatic map.
    pub report: MappingReport,
    /// The map in use (the automatic guess, then the artist's edits).
    pub map: JointMap,
    /// Where edits are saved (`<file>.map.json`); `None` for built-in content, or when a sidecar
    /// made for another skeleton is there (it is left alone).
    pub sidecar: Option<PathBuf>,
    /// Unique per load (keys the viewport's GPU mesh cache).
    pub id: u64,
    /// The mesh's extent around each joint, so views frame the whole mesh.
    pub mesh_boxes: crate::framing::MeshBoxes,
    /// What the file offers a face, and its face map (the automatic one with the map's
    /// hand-set entries over it), kept up to date with the map.
    pub face: (retarget_core::face::FaceSources, retarget_core::face::FaceMap),
}

impl Document {
    /// Whether it can take part in a transfer: the automatic map found a humanoid, or the
    /// artist has since mapped every required bone of a partial guess.
    #[must_use]
    pub fn is_humanoid(&self) -> bool {
        self.report.humanoid || self.map.missing_required().is_empty()
    }
}

pub use crate::library::sidecar_path;

/// One line in the status bar.
#[derive(Clone, Debug, PartialEq)]
pub struct Status {
    /// The message.
    pub text: String,
    /// Shown in the error colour.
    pub is_error: bool,
}

/// Everything the user works on. Changed only through [`Session::apply`].
#[derive(Default)]
pub struct Session {
    /// The motion.
    pub source: Option<Document>,
    /// The character.
    pub target: Option<Document>,
    /// The slot the side panel shows.
    pub active: Option<Slot>,
    /// Selected joint.
    pub selected: Option<(Slot, usize)>,
    /// Last message.
    pub status: Option<Status>,
    /// Playing.
    pub playing: bool,
    /// Playback time, seconds.
    pub time: f32,
    /// The retarget, when both slots hold humanoids.
    pub preview: Option<Preview>,
    /// The source clip that plays (index into the source's clips).
    pub clip: usize,
    /// The canonical bone being edited in the mapping table.
    pub selected_bone: Option<(Slot, mapping::Bone)>,
    /// Clicking a joint in the view assigns it to the selected bone.
    pub pick_mode: bool,
    /// Map edits that can be undone, oldest first.
    pub undo: Vec<MapEdit>,
    /// Undone edits that can be redone, most recent last.
    pub redo: Vec<MapEdit>,
    /// Retarget options (root scaling, foot plants), applied live.
    pub options: RetargetOptions,
    /// Playback speed (1 = real time).
    pub speed: f32,
    /// Playback stops at the end instead of starting over.
    pub no_loop: bool,
    /// The behavior battery's results on the target, each with its pose, once run.
    pub behavior_tests: Option<Vec<retarget_core::behavior::controllers::Trial>>,
    /// The test whose pose the target view shows instead of the clip.
    pub shown_trial: Option<usize>,
    /// A performed BML script, playing on the target instead of the clip.
    pub performance: Option<Performance>,
    /// Scene objects BML scripts may name (set for the target when first needed; dragged in
    /// the view).
    pub objects: Vec<(String, Vec3)>,
    /// The last script performed, to perform again when an object moves.
    pub last_script: Option<String>,
    /// A library of clips (a folder), when one is open.
    pub library: Option<Library>,
    /// The side panel shows the library.
    pub library_shown: bool,
    /// Id of the next library row.
    next_row: u64,
}

/// A file read in the background, handed to the session.
#[derive(Clone, Debug)]
pub struct Loaded(pub Arc<Imported>);

impl PartialEq for Loaded {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

/// Something the UI asks for.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    /// Load a file into the first empty slot (source first), else the target.
    Open(PathBuf),
    /// Load a file into a slot (replacing it only if it loads).
    OpenInto(Slot, PathBuf),
    /// Show a slot in the side panel.
    Show(Slot),
    /// Select a joint (or clear the selection).
    Select(Option<(Slot, usize)>),
    /// Start or stop playback.
    SetPlaying(bool),
    /// Jump to a time, seconds.
    SetTime(f32),
    /// Play another clip of the source (index into its clips).
    SelectClip(usize),
    /// Choose the canonical bone to edit (or none).
    SelectBone(Option<(Slot, mapping::Bone)>),
    /// Map a canonical bone to a joint, or clear it (`None`); the bone becomes hand-set.
    Assign {
        /// Which slot's map.
        slot: Slot,
        /// The canonical bone.
        bone: mapping::Bone,
        /// The joint, or `None` to clear.
        joint: Option<usize>,
    },
    /// Set which morph target makes a canonical face shape (`Some("")`: none), or give it back
    /// to the automatic face map (`None`); one edit of the map, undone like the others.
    SetFace {
        /// Which slot's map.
        slot: Slot,
        /// The canonical face shape.
        shape: &'static str,
        /// The morph target's name.
        target: Option<String>,
    },
    /// Run the automatic map again, keeping hand-set bones.
    Rerun(Slot),
    /// Set each right-side bone to the mirror image of its left-side bone.
    MirrorLeftToRight(Slot),
    /// Exchange every left-side bone's joint with its right-side twin's (a map whose sides came
    /// out swapped is fixed in one edit).
    SwapSides(Slot),
    /// Put a map read from a file in use (our `.map.json`, a Unity `.ht`, a Godot `.tres`, or a
    /// VRM's own humanoid table), as one edit; its bones become hand-set, and the status says
    /// where it disagrees with the automatic guess.
    ImportMap(Slot, PathBuf),
    /// Write the map in use to a file, in the format its name says (`.ht`, `.tres`, else our
    /// `.map.json`).
    ExportMap(Slot, PathBuf),
    /// Turn viewport pick mode on or off.
    SetPickMode(bool),
    /// Undo the last map edit.
    Undo,
    /// Redo the last undone map edit.
    Redo,
    /// Change the retarget options (retargets again).
    SetOptions(RetargetOptions),
    /// Step by whole frames of the source clip (pauses).
    Step(i32),
    /// Playback speed (clamped to 0.1..=4).
    SetSpeed(f32),
    /// Loop playback or stop at the end.
    SetLoop(bool),
    /// Put a file that was read in the background into a slot (replacing it).
    Adopt(Slot, PathBuf, Loaded),
    /// A file could not be read (the message names it).
    LoadFailed(String),
    /// Run the behavior battery on the target.
    RunBehaviorTests,
    /// Show a behavior test's pose on the target (or the clip again).
    ShowTrial(Option<usize>),
    /// Perform a BML script on the target.
    Perform(String),
    /// Stop the performance and play the clip again.
    StopPerformance,
    /// Move a scene object (index into the objects) to a world point.
    MoveObject(usize, Vec3),
    /// Perform the last script again (after an object moved), keeping the playback time.
    Reperform,
    /// Advance playback (when playing) by this many seconds of real time, times the speed;
    /// at the end it starts over, or stops when not looping.
    Advance(f32),
    /// A library's files are being read (`total` motion files, `ignored` other files).
    LibraryStarted {
        /// The folder.
        root: PathBuf,
        /// Motion files to read.
        total: usize,
        /// Other files passed over.
        ignored: usize,
    },
    /// A library file was read.
    LibraryFile(LibraryFile),
    /// Reading the library stopped before its end (cancelled).
    LibraryStopped,
    /// A library clip's quality on the target, measured in the background.
    LibraryQuality {
        /// The row.
        row: u64,
        /// The row's version it was measured for (a stale one is dropped).
        version: u64,
        /// The measures.
        quality: Quality,
    },
    /// A library clip's quality could not be measured on the target.
    LibraryUnmeasured {
        /// The row.
        row: u64,
        /// The row's version.
        version: u64,
        /// Why.
        why: String,
    },
    /// Preview a library row (its file becomes the source).
    PreviewRow(u64),
    /// Preview the row this many places down (up when negative) the shown order.
    StepRow(i32),
    /// Show the library in the side panel.
    ShowLibrary,
    /// Order the library's rows.
    SortLibrary(LibrarySort),
    /// Group the library's rows by category or not.
    GroupLibrary(bool),
    /// Show only the rows whose name or category contains this.
    SearchLibrary(String),
    /// Save the library as a manifest at this path.
    SaveLibrary(PathBuf),
    /// Close the library (the source stays).
    CloseLibrary,
    /// An export finished: say how it went in the status line.
    ExportFinished {
        /// Clips written.
        ok: usize,
        /// Clips asked for.
        total: usize,
        /// Some clip could not be written.
        failed: bool,
        /// It was cancelled before the end.
        cancelled: bool,
    },
}

/// Identity of a loaded document, for caches keyed by it (GPU meshes).
static NEXT_DOC_ID: AtomicU64 = AtomicU64::new(1);
impl Session {
    /// The document in a slot.
    #[must_use]
    pub fn doc(&self, slot: Slot) -> Option<&Document> {
        match slot {
            Slot::Source => self.source.as_ref(),
            Slot::Target => self.target.as_ref(),
        }
    }

    /// The source clip that plays.
    #[must_use]
    pub fn current_clip(&self) -> Option<&retarget_core::Clip> {
        self.source.as_ref().and_then(|d| d.imported.clips.get(self.clip))
    }

    /// Length of what plays, seconds.
    #[must_use]
    pub fn duration(&self) -> f32 {
        if let Some(p) = &self.performance {
            return p.poses.len().saturating_sub(1) as f32 * p.period;
        }
        let full = self.current_clip().map_or(0.0, retarget_core::Clip::duration);
        match &self.preview {
            // A long take plays (source and target together) only as far as it was baked.
            Some(p) if p.truncated => full.min(p.poses.len().saturating_sub(1) as f32 * p.period),
            _ => full,
        }
    }

    /// Opens the built-in content: the canonical character with the default behavior set as
    /// the source, the demo character as the target (what the studio shows with no file).
    pub fn open_builtin(&mut self) {
        match crate::behaviors::load_set(None) {
            Ok(set) => {
                let clips: Vec<retarget_core::Clip> = set.clips.iter().map(|c| c.clip().clone()).collect();
                let n = clips.len();
                let imported = Imported::from_motion(retarget_core::canonical::skeleton(), clips);
                let _ = self.set_doc(Slot::Source, PathBuf::from("Built-in: default behavior set"), Arc::new(imported));
                self.status = Some(Status {
                    text: format!("Built-in default behavior set: {n} clips on the canonical character"),
                    is_error: false,
                });
            }
            Err(e) => self.status = Some(Status { text: e, is_error: true }),
        }
        match retarget_core::behavior::demo::character() {
            Ok(imported) => {
                let _ = self.set_doc(Slot::Target, PathBuf::from("Built-in: demo character"), Arc::new(imported));
                if let Some(d) = &self.target {
                    let amb: Vec<&str> = d.report.ambiguous().iter().map(|&b| HUMANOID[b].name).collect();
                    self.status = Some(Status {
                        text: format!(
                            "Built-in default set retargeted onto the demo character — {} ambiguous bones to check: {}",
                            amb.len(),
                            amb.join(", ")
                        ),
                        is_error: false,
                    });
                }
            }
            Err(e) => self.status = Some(Status { text: format!("demo character: {e}"), is_error: true }),
        }
        self.active = Some(Slot::Target);
    }

    /// Puts a file that was read into a slot and says so in the status line, with what the
    /// sidecar restore and the retarget had to say.
    fn adopt(&mut self, slot: Slot, path: PathBuf, imported: Arc<Imported>) {
        let shown = path.display().to_string();
        let (joints, clips) = (imported.skeleton.len(), imported.clips.len());
        self.status = None;
        let restored = self.set_doc(slot, path, imported);
        // A retarget problem found while opening (set by the preview) is kept too.
        let notes: Vec<Status> = restored.into_iter().chain(self.status.take()).collect();
        let human = match self.doc(slot) {
            Some(d) if d.report.humanoid => format!("{} ambiguous bones", d.report.ambiguous().len()),
            Some(d) if d.report.bones.iter().any(|g| g.joint.is_some()) => {
                "not a humanoid: a partial map is shown, the missing bones in red".to_string()
            }
            _ => "not a humanoid".to_string(),
        };
        let mut text =
            format!("Opened {shown} as {} — {joints} joints, {clips} clips, {human}", slot.label().to_lowercase());
        for n in &notes {
            text = format!("{text}; {}", n.text);
        }
        self.status = Some(Status { text, is_error: notes.iter().any(|n| n.is_error) });
    }

    /// Puts a document in a slot; returns a note about its sidecar (restored, or left alone).
    fn set_doc(&mut self, slot: Slot, path: PathBuf, imported: Arc<Imported>) -> Option<Status> {
        self.set_doc_at(slot, path, imported, 0)
    }

    /// [`Self::set_doc`], a source playing its clip `clip` (the preview is baked once, for it).
    fn set_doc_at(&mut self, slot: Slot, path: PathBuf, imported: Arc<Imported>, clip: usize) -> Option<Status> {
        let report = mapping::auto_map_imported(&imported);
        let mut map = JointMap::from_report(&report);
        // Restore the artist's edits from the sidecar, if it was made for this skeleton.
        let mut sidecar = path.is_file().then(|| sidecar_path(&path));
        if let Some(sc) = &sidecar {
            crate::save::remove_stale_temps(sc);
        }
        let mut note = None;
        if let Some(sc) = sidecar.clone()
            && let Some(restored) = crate::library::sidecar_map(&path, &imported)
        {
            match restored {
                Ok(m) => {
                    let hand = m.locked.iter().filter(|&&l| l).count();
                    note =
                        Some((format!("restored the joint map from {} ({hand} hand-set bones)", sc.display()), false));
                    map = m;
                }
                Err(e) => {
                    note = Some((format!("left {} alone: {e}; edits are not saved", sc.display()), true));
                    sidecar = None;
                }
            }
        }
        self.undo.retain(|e| e.slot != slot);
        self.redo.retain(|e| e.slot != slot);
        self.selected_bone = None;
        self.pick_mode = false;
        let id = NEXT_DOC_ID.fetch_add(1, Ordering::Relaxed);
        let mesh_boxes = crate::framing::MeshBoxes::of(&imported);
        let face = retarget_core::face::face_map_of(&imported, &map);
        let doc = Document { path, imported, report, map, sidecar, id, mesh_boxes, face };
        let note = note.map(|(text, is_error)| Status { text, is_error });
        // A source from outside the library leaves no row previewed.
        if slot == Slot::Source
            && let Some(lib) = &mut self.library
            && !lib.rows.iter().any(|r| Arc::ptr_eq(&r.source.imported, &doc.imported))
        {
            lib.current = None;
        }
        match slot {
            Slot::Source => {
                self.clip = if clip < doc.imported.clips.len() { clip } else { 0 };
                self.source = Some(doc);
            }
            Slot::Target => self.target = Some(doc),
        }
        if slot == Slot::Target {
            self.library_target_changed();
        }
        self.active = Some(slot);
        self.selected = None;
        self.time = 0.0;
        self.playing = self.source.as_ref().is_some_and(|d| !d.imported.clips.is_empty());
        self.rebuild_preview();
        note
    }

    /// Applies a command. A file that fails to load leaves the session untouched.
    pub fn apply(&mut self, cmd: Command) {
        match cmd {
            Command::Open(path) => {
                let slot = if self.source.is_none() { Slot::Source } else { Slot::Target };
                self.apply(Command::OpenInto(slot, path));
            }
            Command::OpenInto(slot, path) => match load::load_path(&path, &LoadOptions::default()) {
                Ok(imported) => self.adopt(slot, path, Arc::new(imported)),
                Err(e) => self.status = Some(Status { text: format!("Could not open {e}"), is_error: true }),
            },
            Command::Show(slot) => {
                self.active = Some(slot);
                self.library_shown = false;
            }
            Command::Select(sel) => {
                self.selected = sel;
                if let Some((slot, _)) = sel {
                    self.active = Some(slot);
                }
            }
            Command::SetPlaying(p) => self.playing = p,
            Command::SetTime(t) => self.time = t.clamp(0.0, self.duration()),
            Command::SelectBone(b) => {
                self.selected_bone = b;
                if let Some((slot, bone)) = b {
                    self.active = Some(slot);
                    self.selected = self.doc(slot).and_then(|d| d.map.get(bone)).map(|j| (slot, j));
                } else {
                    self.pick_mode = false;
                }
            }
            Command::SetPickMode(on) => self.pick_mode = on && self.selected_bone.is_some(),
            Command::Assign { slot, bone, joint } => self.assign(slot, bone, joint),
            Command::SetFace { slot, shape, target } => self.set_face(slot, shape, target),
            Command::Rerun(slot) => self.rerun(slot),
            Command::MirrorLeftToRight(slot) => self.mirror_left_to_right(slot),
            Command::SwapSides(slot) => self.swap_sides(slot),
            Command::ImportMap(slot, path) => self.import_map(slot, &path),
            Command::ExportMap(slot, path) => self.export_map(slot, &path),
            Command::Undo => self.undo(),
            Command::Redo => self.redo(),
            Command::Step(n) => {
                if let Some(c) = self.current_clip() {
                    let period = c.frame_period();
                    let f = (self.time / period).round() as i64 + i64::from(n);
                    let last = c.frame_count().saturating_sub(1) as i64;
                    self.time = (f.clamp(0, last) as f32 * period).min(c.duration());
                    self.playing = false;
                }
            }
            Command::SetSpeed(v) => self.speed = if v.is_finite() { v.clamp(0.1, 4.0) } else { 1.0 },
            Command::SetLoop(on) => self.no_loop = !on,
            Command::Adopt(slot, path, imported) => {
                self.adopt(slot, path, imported.0);
            }
            Command::LoadFailed(msg) => {
                self.status = Some(Status { text: format!("Could not open {msg}"), is_error: true })
            }
            Command::SetOptions(o) => {
                if o != self.options {
                    self.options = o;
                    self.rebuild_preview();
                    self.library_target_changed();
                }
            }
            Command::SelectClip(i) => {
                if self.source.as_ref().is_some_and(|d| i < d.imported.clips.len()) && i != self.clip {
                    self.clip = i;
                    self.time = 0.0;
                    self.rebuild_preview();
                }
            }
            Command::RunBehaviorTests => self.run_behavior_tests(),
            Command::ShowTrial(i) => {
                self.shown_trial = i.filter(|&i| self.behavior_tests.as_ref().is_some_and(|t| i < t.len()));
                if self.shown_trial.is_some() {
                    self.playing = false;
                }
            }
            Command::Perform(text) => self.perform(&text),
            Command::StopPerformance => {
                self.performance = None;
                self.time = 0.0;
            }
            Command::MoveObject(i, p) => {
                if let Some(o) = self.objects.get_mut(i)
                    && p.is_finite()
                {
                    o.1 = p;
                    if let Some(perf) = &mut self.performance {
                        perf.objects.clone_from(&self.objects);
                    }
                }
            }
            Command::Advance(dt) => self.advance(dt),
            Command::LibraryStarted { root, total, ignored } => self.start_library(root, total, ignored),
            Command::LibraryFile(f) => self.library_file(f),
            Command::LibraryStopped => {
                if let Some(lib) = &mut self.library {
                    lib.loading = false;
                    let (done, total) = lib.progress;
                    self.status = Some(Status {
                        text: format!("Library: stopped after {done} of {total} files"),
                        is_error: false,
                    });
                }
            }
            Command::LibraryQuality { row, version, quality } => {
                if let Some(lib) = &mut self.library
                    && let Some(r) = lib.rows.iter_mut().find(|r| r.id == row && r.version == version)
                {
                    r.quality = Some(quality);
                }
            }
            Command::LibraryUnmeasured { row, version, why } => {
                if let Some(lib) = &mut self.library
                    && let Some(r) = lib.rows.iter_mut().find(|r| r.id == row && r.version == version)
                {
                    r.problem = Some(why);
                }
            }
            Command::PreviewRow(id) => self.preview_row(id),
            Command::StepRow(by) => self.step_row(by),
            Command::ShowLibrary => self.library_shown = self.library.is_some(),
            Command::SortLibrary(sort) => {
                if let Some(lib) = &mut self.library {
                    lib.sort = sort;
                }
            }
            Command::GroupLibrary(on) => {
                if let Some(lib) = &mut self.library {
                    lib.grouped = on;
                }
            }
            Command::SearchLibrary(text) => {
                if let Some(lib) = &mut self.library {
                    lib.search = text;
                }
            }
            Command::SaveLibrary(path) => self.save_library(&path),
            Command::CloseLibrary => {
                self.library = None;
                self.library_shown = false;
            }
            Command::ExportFinished { ok, total, failed, cancelled } => {
                self.status = Some(Status {
                    text: format!("Exported {ok} of {total} clips{}", if cancelled { " (cancelled)" } else { "" }),
                    is_error: failed,
                });
            }
            Command::Reperform => {
                if let Some(text) = self.last_script.clone()
                    && self.performance.is_some()
                {
                    let (time, playing) = (self.time, self.playing);
                    self.perform(&text);
                    self.time = time;
                    self.playing = playing;
                }
            }
        }
    }

    /// Moves playback on by `dt` seconds of real time (times the speed), when playing: at the
    /// end it starts over, or stops there when not looping.
    fn advance(&mut self, dt: f32) {
        if !self.playing {
            return;
        }
        let d = self.duration();
        let speed = if self.speed > 0.0 { self.speed } else { 1.0 };
        if d > 0.0 {
            let t = self.time + dt * speed;
            if self.no_loop && t >= d {
                self.time = d;
                self.playing = false;
            } else {
                self.time = t % d;
            }
        }
    }
}
