//! The studio window (eframe, wgpu backend).
//!
//! Two slots, a source (the motion) and a target (the character that receives it), each mapped
//! to the canonical humanoid when opened. With both, the retarget is baked (foot plants on) and
//! plays beside the source, with the target's foot paths overlaid. The viewport is drawn by the
//! wgpu renderer into a texture that egui shows; without a wgpu device (UI tests) the same scene
//! is drawn with egui's painter. State changes only in [`Session::apply`]; panels emit
//! [`Command`]s.

use std::{
    path::{Path, PathBuf},
    sync::{
        Arc,
        atomic::{AtomicBool, Ordering},
    },
};

use egui::{Color32, Pos2, Stroke, Vec2};
use glam::Vec3;
use retarget_core::{
    Clip, Imported, Transform,
    mapping::{self, AMBIGUOUS, Group, HUMANOID, JointMap, MappingReport},
    metrics::{self, Metrics},
    retarget::{self, RetargetOptions, Retargeter, RootScale},
};
use retarget_renderer::{OrbitCamera, RenderContext, Scene, SkeletonStyle, View};

use crate::load::{self, LoadOptions};
use crate::render::world_positions;

/// Which slot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    /// The motion to transfer.
    Source,
    /// The character that receives it.
    Target,
}

impl Slot {
    fn label(self) -> &'static str {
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
    /// What was read.
    pub imported: Imported,
    /// The automatic map.
    pub report: MappingReport,
    /// The map in use (the automatic guess, then the artist's edits).
    pub map: JointMap,
    /// Where edits are saved (`<file>.map.json`); `None` for built-in content, or when a sidecar
    /// made for another skeleton is there (it is left alone).
    pub sidecar: Option<PathBuf>,
    /// Unique per load (keys the viewport's GPU mesh cache).
    pub id: u64,
}

/// One change to a slot's joint map, as kept for undo and redo.
#[derive(Clone, Debug, PartialEq)]
pub struct MapEdit {
    /// Which slot.
    pub slot: Slot,
    /// What it does, for the status line (`assign leftToes = Bip01 L Toe1`).
    pub label: String,
    /// The map before.
    pub before: JointMap,
    /// The map after.
    pub after: JointMap,
}

/// The sidecar mapping file of a character: `<file>.map.json`.
#[must_use]
pub fn sidecar_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".map.json");
    PathBuf::from(s)
}

/// The baked retarget of the source's first clip onto the target.
pub struct Preview {
    /// One target pose per source frame.
    pub poses: Vec<Vec<Transform>>,
    /// Seconds per frame.
    pub period: f32,
    /// Quality metrics (with foot-plant enforcement).
    pub metrics: Metrics,
    /// World paths of the target's feet (final).
    pub foot_paths: Vec<Vec<Vec3>>,
    /// The same paths without foot-plant enforcement (empty when enforcement is off).
    pub raw_foot_paths: Vec<Vec<Vec3>>,
    /// Metrics without foot-plant enforcement (when it is on).
    pub raw_metrics: Option<Metrics>,
    /// World paths of the source's feet (left, right where mapped).
    pub source_paths: Vec<Vec<Vec3>>,
    /// The source's foot paths as the target should follow them: scaled by the root scale
    /// about the world origin and set on the target's floor.
    pub scaled_source_paths: Vec<Vec<Vec3>>,
    /// Per source foot and frame: the foot is planted (as the foot-plant pass detects it).
    pub contacts: Vec<Vec<bool>>,
    /// Only the first [`PREVIEW_FRAMES`] of a longer take were baked (export moves all of it).
    pub truncated: bool,
}

/// Most frames the studio bakes for the preview (a minute at 120 Hz): a longer take
/// previews its start, baked in windows so memory stays bounded, and exports whole.
pub const PREVIEW_FRAMES: usize = 7_200;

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
}

/// A BML script performed on the target.
pub struct Performance {
    /// One target pose per frame.
    pub poses: Vec<Vec<Transform>>,
    /// Seconds per frame.
    pub period: f32,
    /// The behaviors with their sync points.
    pub schedule: Vec<retarget_core::behavior::bml::Timed>,
    /// The scene objects it may look at or reach for (name, world point).
    pub objects: Vec<(String, Vec3)>,
}

/// The script the BML box starts with.
pub const DEFAULT_BML: &str = r#"<bml id="hello">
  <gaze id="look" target="visitor" start="0" end="5"/>
  <head id="yes" lexeme="NOD" repeats="2" start="look:ready+0.3"/>
  <animation id="hi" name="wave" start="yes:end"/>
  <reach id="take" target="cup" start="hi:end"/>
</bml>"#;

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
    /// Run the automatic map again, keeping hand-set bones.
    Rerun(Slot),
    /// Set each right-side bone to the mirror image of its left-side bone.
    MirrorLeftToRight(Slot),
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
}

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
                let _ = self.set_doc(Slot::Source, PathBuf::from("Built-in: default behavior set"), imported);
                self.status = Some(Status {
                    text: format!("Built-in default behavior set: {n} clips on the canonical character"),
                    is_error: false,
                });
            }
            Err(e) => self.status = Some(Status { text: e, is_error: true }),
        }
        match retarget_core::behavior::demo::character() {
            Ok(imported) => {
                let _ = self.set_doc(Slot::Target, PathBuf::from("Built-in: demo character"), imported);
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
    fn adopt(&mut self, slot: Slot, path: PathBuf, imported: Imported) {
        let shown = path.display().to_string();
        let (joints, clips) = (imported.skeleton.len(), imported.clips.len());
        self.status = None;
        let restored = self.set_doc(slot, path, imported);
        // A retarget problem found while opening (set by the preview) is kept too.
        let notes: Vec<Status> = restored.into_iter().chain(self.status.take()).collect();
        let human = match self.doc(slot) {
            Some(d) if d.report.humanoid => format!("{} ambiguous bones", d.report.ambiguous().len()),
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
    fn set_doc(&mut self, slot: Slot, path: PathBuf, imported: Imported) -> Option<Status> {
        let report = mapping::auto_map_imported(&imported);
        let mut map = JointMap::from_report(&report);
        // Restore the artist's edits from the sidecar, if it was made for this skeleton.
        let mut sidecar = path.is_file().then(|| sidecar_path(&path));
        if let Some(sc) = &sidecar {
            crate::save::remove_stale_temps(sc);
        }
        let mut note = None;
        if let Some(sc) = sidecar.clone()
            && sc.is_file()
        {
            let restored = std::fs::read_to_string(&sc)
                .map_err(|e| e.to_string())
                .and_then(|t| mapping::MapFile::from_json(&t).map_err(|e| e.to_string()))
                .and_then(|f| {
                    if f.matches(&imported.skeleton) {
                        f.apply(&imported.skeleton).map_err(|e| e.to_string())
                    } else {
                        Err("it was made for another skeleton".to_string())
                    }
                });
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
        let doc = Document { path, imported, report, map, sidecar, id };
        let note = note.map(|(text, is_error)| Status { text, is_error });
        match slot {
            Slot::Source => {
                self.source = Some(doc);
                self.clip = 0;
            }
            Slot::Target => self.target = Some(doc),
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
                Ok(imported) => self.adopt(slot, path, imported),
                Err(e) => self.status = Some(Status { text: format!("Could not open {e}"), is_error: true }),
            },
            Command::Show(slot) => self.active = Some(slot),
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
            Command::Assign { slot, bone, joint } => {
                let Some(doc) = self.doc(slot) else { return };
                if joint.is_some_and(|j| j >= doc.imported.skeleton.len()) {
                    return;
                }
                let mut m = doc.map.clone();
                // A joint stands for one bone: taking it from another bone clears that one.
                if let Some(j) = joint {
                    for (b, slot_j) in m.joints.iter_mut().enumerate() {
                        if *slot_j == Some(j) && b != bone {
                            *slot_j = None;
                        }
                    }
                }
                m.joints[bone] = joint;
                m.locked[bone] = true;
                let name = HUMANOID[bone].name;
                let label = match joint {
                    Some(j) => format!("{name} = {}", doc.imported.skeleton.name(j)),
                    None => format!("cleared {name}"),
                };
                self.pick_mode = false;
                self.selected = joint.map(|j| (slot, j));
                self.change_map(slot, label, m);
            }
            Command::Rerun(slot) => {
                let Some(doc) = self.doc(slot) else { return };
                let auto = JointMap::from_report(&mapping::auto_map_imported(&doc.imported));
                let mut m = doc.map.clone();
                let kept: Vec<usize> =
                    (0..m.joints.len()).filter(|&b| m.locked[b]).filter_map(|b| m.joints[b]).collect();
                for b in 0..m.joints.len() {
                    if !m.locked[b] {
                        m.joints[b] = auto.joints[b].filter(|j| !kept.contains(j));
                    }
                }
                self.change_map(slot, "re-ran the automatic map, keeping hand-set bones".into(), m);
            }
            Command::MirrorLeftToRight(slot) => {
                let Some(doc) = self.doc(slot) else { return };
                let m = mirrored(doc);
                self.change_map(slot, "mirrored the left side to the right".into(), m);
            }
            Command::Undo => {
                if let Some(e) = self.undo.pop() {
                    let label = format!("Undid: {}", e.label);
                    self.set_map(e.slot, e.before.clone());
                    self.redo.push(e);
                    self.status = Some(Status { text: label, is_error: false });
                }
            }
            Command::Redo => {
                if let Some(e) = self.redo.pop() {
                    let label = format!("Redid: {}", e.label);
                    self.set_map(e.slot, e.after.clone());
                    self.undo.push(e);
                    self.status = Some(Status { text: label, is_error: false });
                }
            }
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
                let imported = Arc::try_unwrap(imported.0).unwrap_or_else(|a| (*a).clone());
                self.adopt(slot, path, imported);
            }
            Command::LoadFailed(msg) => {
                self.status = Some(Status { text: format!("Could not open {msg}"), is_error: true })
            }
            Command::SetOptions(o) => {
                if o != self.options {
                    self.options = o;
                    self.rebuild_preview();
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

    /// The target's body for the controllers, or why there is none.
    fn target_body(&self) -> Result<(&Document, retarget_core::behavior::controllers::Body), String> {
        let tgt = self.target.as_ref().ok_or("Open a target character first")?;
        if !tgt.report.humanoid {
            return Err(format!("{} is not a humanoid", tgt.path.display()));
        }
        let body =
            retarget_core::behavior::controllers::Body::new(&tgt.imported.skeleton, &tgt.imported.frame, &tgt.map)
                .map_err(|e| format!("Cannot run behaviors on the target: {e}"))?;
        Ok((tgt, body))
    }

    /// The target's walker: the source's walking clips moved onto it and cut to step cycles.
    fn walker(&self, tgt: &Document) -> Option<retarget_core::behavior::locomotion::Walker> {
        let t = &tgt.imported.skeleton;
        let src = self.source.as_ref().filter(|src| src.report.humanoid)?;
        let rt = Retargeter::new(
            (&src.imported.skeleton, &src.imported.frame, &src.map),
            (t, &tgt.imported.frame, &tgt.map),
            self.options,
        )
        .ok()?;
        let moved: Vec<(String, Clip)> = src
            .imported
            .clips
            .iter()
            .filter_map(|c| {
                Some((
                    c.name().to_string(),
                    retarget::bake(&rt, &src.imported.skeleton, c, t, &src.map, &tgt.map).ok()?,
                ))
            })
            .collect();
        retarget_core::behavior::locomotion::Walker::from_clips(
            t,
            &tgt.imported.frame,
            &tgt.map,
            moved.iter().map(|(n, c)| (n.as_str(), c)),
        )
    }

    fn run_behavior_tests(&mut self) {
        match self.target_body() {
            Ok((tgt, body)) => {
                let s = &tgt.imported.skeleton;
                let mut trials = retarget_core::behavior::controllers::battery_trials(&body, s, s.rest_local());
                // Walking to a point and back, with the source's walking clips, if it has any.
                if let Some(w) = self.walker(tgt) {
                    let (home, _) = w.rig.placement(s, s.rest_local());
                    for result in crate::behaviors::walk_tests(&w, s, s.rest_local()) {
                        trials.push(retarget_core::behavior::controllers::Trial {
                            result,
                            pose: s.rest_local().to_vec(),
                            target: Some(home),
                            gaze_origin: None,
                        });
                    }
                }
                let passed = trials.iter().filter(|t| t.result.pass).count();
                self.status = Some(Status {
                    text: format!("Behavior tests: {passed} of {} pass on the target", trials.len()),
                    is_error: passed < trials.len(),
                });
                self.behavior_tests = Some(trials);
                self.shown_trial = None;
            }
            Err(e) => self.status = Some(Status { text: e, is_error: true }),
        }
    }

    /// Parses, schedules and performs a BML script on the target, with the source's clips
    /// (retargeted) for `animation` and its `idle` clip, if any, as the base.
    fn perform(&mut self, text: &str) {
        use retarget_core::behavior::bml;
        let result = (|| -> Result<Performance, String> {
            let script = bml::parse(text).map_err(|e| format!("BML: {e}"))?;
            let (tgt, body) = self.target_body()?;
            let t = &tgt.imported.skeleton;
            // The source clips the script names, and its idle, moved onto the target.
            let mut names: Vec<String> = script
                .behaviors
                .iter()
                .filter_map(|b| match &b.kind {
                    bml::Kind::Animation { name } => Some(name.clone()),
                    _ => None,
                })
                .collect();
            names.push("idle".into());
            let mut clips: Vec<(String, Vec<Vec<Transform>>, f32)> = Vec::new();
            if let Some(src) = &self.source
                && src.report.humanoid
            {
                for c in src.imported.clips.iter().filter(|c| names.iter().any(|n| n == c.name())) {
                    let rt = Retargeter::new(
                        (&src.imported.skeleton, &src.imported.frame, &src.map),
                        (t, &tgt.imported.frame, &tgt.map),
                        self.options,
                    )
                    .map_err(|e| format!("Cannot retarget {}: {e}", c.name()))?;
                    let poses = retarget::bake_poses(&rt, &src.imported.skeleton, c, t, &src.map, &tgt.map);
                    clips.push((c.name().to_string(), poses, c.frame_period()));
                }
            }
            // A script that walks: the source's walking clips, moved onto the target, cut to
            // step cycles.
            let walker = if script.behaviors.iter().any(|b| matches!(b.kind, bml::Kind::Locomotion { .. })) {
                self.walker(tgt)
            } else {
                None
            };
            let clip = |name: &str| clips.iter().find(|c| c.0 == name);
            let timed = bml::schedule(&script, &|k| match k {
                bml::Kind::Animation { name } => clip(name).map(|c| c.1.len().saturating_sub(1) as f32 * c.2),
                bml::Kind::Locomotion { target: bml::Target::Point(p), speed } => Some(match &walker {
                    Some(w) => {
                        let (at, heading) = w.rig.placement(t, t.rest_local());
                        let walk =
                            retarget_core::behavior::locomotion::Walk { waypoints: vec![*p], speed: *speed, fps: 30.0 };
                        retarget_core::behavior::locomotion::duration(&w.gaits, at, heading, &walk)
                    }
                    None => 4.0,
                }),
                bml::Kind::Locomotion { .. } => Some(4.0),
                _ => None,
            })
            .map_err(|e| format!("BML: {e}"))?;
            let sample = |c: &(String, Vec<Vec<Transform>>, f32), t: f32, looped: bool, out: &mut [Transform]| {
                let n = c.1.len().max(1);
                let f = (t / c.2.max(1e-6)).round() as usize;
                let f = if looped { f % n } else { f.min(n - 1) };
                if let Some(p) = c.1.get(f) {
                    out.copy_from_slice(p);
                }
            };
            let base = |time: f32, out: &mut [Transform]| match clip("idle") {
                Some(c) => sample(c, time, true, out),
                None => out.copy_from_slice(t.rest_local()),
            };
            let animation = |name: &str, time: f32, out: &mut [Transform]| match clip(name) {
                Some(c) => {
                    sample(c, time, false, out);
                    true
                }
                None => false,
            };
            let objects = if self.objects.is_empty() { scene_objects(&body) } else { self.objects.clone() };
            let find = |name: &str| objects.iter().find(|(n, _)| n == name).map(|(_, p)| *p);
            let stage = bml::Stage {
                body: &body,
                skeleton: t,
                base: &base,
                animation: &animation,
                objects: &find,
                walker: walker.as_ref(),
            };
            let poses = bml::perform(&stage, &timed, 30.0).map_err(|e| format!("BML: {e}"))?;
            Ok(Performance { poses, period: 1.0 / 30.0, schedule: timed, objects })
        })();
        match result {
            Ok(p) => {
                self.objects.clone_from(&p.objects);
                self.last_script = Some(text.to_string());
                self.status = Some(Status {
                    text: format!(
                        "Performing {} behaviors over {:.1} s on the target",
                        p.schedule.len(),
                        p.poses.len() as f32 * p.period
                    ),
                    is_error: false,
                });
                self.performance = Some(p);
                self.shown_trial = None;
                self.time = 0.0;
                self.playing = true;
            }
            Err(e) => self.status = Some(Status { text: e, is_error: true }),
        }
    }

    /// Records an edit (for undo) and applies it.
    fn change_map(&mut self, slot: Slot, label: String, after: JointMap) {
        let Some(doc) = self.doc(slot) else { return };
        if doc.map == after {
            return;
        }
        let before = doc.map.clone();
        self.undo.push(MapEdit { slot, label: label.clone(), before, after: after.clone() });
        self.redo.clear();
        self.set_map(slot, after);
        if !self.status.as_ref().is_some_and(|s| s.is_error) {
            self.status = Some(Status { text: format!("Map: {label}"), is_error: false });
        }
    }

    /// Puts a map in use: retargets again and saves the sidecar (atomically).
    fn set_map(&mut self, slot: Slot, map: JointMap) {
        let doc = match slot {
            Slot::Source => self.source.as_mut(),
            Slot::Target => self.target.as_mut(),
        };
        let Some(doc) = doc else { return };
        doc.map = map;
        if let Some(sc) = &doc.sidecar {
            let text = mapping::MapFile::new(&doc.imported.skeleton, &doc.map).to_json();
            if let Err(e) = crate::save::write_atomic(sc, text.as_bytes()) {
                self.status =
                    Some(Status { text: format!("{}: cannot save the map: {e}", sc.display()), is_error: true });
            }
        }
        self.rebuild_preview();
    }

    fn rebuild_preview(&mut self) {
        self.preview = None;
        // Tests and performances were made for the old target or map.
        self.behavior_tests = None;
        self.shown_trial = None;
        self.performance = None;
        self.objects.clear();
        let (Some(src), Some(tgt)) = (&self.source, &self.target) else { return };
        let Some(clip) = src.imported.clips.get(self.clip) else { return };
        if !(src.report.humanoid && tgt.report.humanoid) {
            return;
        }
        let missing: Vec<String> = [(&src.map, "source"), (&tgt.map, "target")]
            .iter()
            .flat_map(|(m, which)| {
                HUMANOID
                    .iter()
                    .enumerate()
                    .filter(|(b, d)| d.required && m.get(*b).is_none())
                    .map(move |(_, d)| format!("{which} {}", d.name))
            })
            .collect();
        if !missing.is_empty() {
            self.status = Some(Status {
                text: format!("Cannot retarget until these bones are mapped: {}", missing.join(", ")),
                is_error: true,
            });
            return;
        }
        let build = |options: RetargetOptions| {
            Retargeter::new(
                (&src.imported.skeleton, &src.imported.frame, &src.map),
                (&tgt.imported.skeleton, &tgt.imported.frame, &tgt.map),
                options,
            )
        };
        let rt = match build(self.options) {
            Ok(r) => r,
            Err(e) => {
                self.status = Some(Status { text: format!("Cannot retarget: {e}"), is_error: true });
                return;
            }
        };
        let (s, t) = (&src.imported.skeleton, &tgt.imported.skeleton);
        let frames = clip.frame_count().min(PREVIEW_FRAMES);
        let truncated = clip.frame_count() > frames;
        let bake = |rt: &Retargeter| -> Vec<Vec<Transform>> {
            if !truncated {
                return retarget::bake_poses(rt, s, clip, t, &src.map, &tgt.map);
            }
            let per_second = (1.0 / clip.frame_period()).round().max(1.0) as usize;
            let mut poses = Vec::with_capacity(frames);
            retarget::bake_windowed(rt, s, clip, t, &src.map, &tgt.map, frames, 2 * per_second, &mut |_, p| {
                poses.push(p.to_vec());
                poses.len() < frames
            });
            poses
        };
        let poses = bake(&rt);
        let m = metrics::evaluate(&rt, s, clip, &src.map, t, &poses, &tgt.map);
        let feet: Vec<usize> =
            ["leftFoot", "rightFoot"].iter().filter_map(|b| mapping::bone(b).and_then(|b| tgt.map.get(b))).collect();
        let paths = |poses: &[Vec<Transform>]| -> Vec<Vec<Vec3>> {
            let world: Vec<Vec<Vec3>> = poses.iter().map(|p| world_positions(&tgt.imported, p)).collect();
            feet.iter().map(|&f| world.iter().map(|p| p[f]).collect()).collect()
        };
        let foot_paths = paths(&poses);
        // The same transfer without foot plants, for the overlay and the plot.
        let (raw_foot_paths, raw_metrics) = match self.options.foot_plant {
            true => match build(RetargetOptions { foot_plant: false, ..self.options }) {
                Ok(rt0) => {
                    let raw = bake(&rt0);
                    let m0 = metrics::evaluate(&rt0, s, clip, &src.map, t, &raw, &tgt.map);
                    (paths(&raw), Some(m0))
                }
                Err(_) => (Vec::new(), None),
            },
            false => (Vec::new(), None),
        };
        // The source's feet, as drawn in its view and as the target should follow them.
        let grounded = rt.with_source_floor_from(s, clip, &src.map);
        let (src_floor, ..) = grounded.source_world();
        let (tgt_floor, ..) = grounded.target_world();

        let src_feet: Vec<usize> =
            ["leftFoot", "rightFoot"].iter().filter_map(|b| mapping::bone(b).and_then(|b| src.map.get(b))).collect();
        let mut local = s.rest_local().to_vec();
        let src_world: Vec<Vec<Vec3>> = (0..frames)
            .map(|f| {
                clip.sample(s, clip.frame_time(f), &mut local);
                world_positions(&src.imported, &local)
            })
            .collect();
        let source_paths: Vec<Vec<Vec3>> = src_feet.iter().map(|&f| src_world.iter().map(|p| p[f]).collect()).collect();
        let scaled_source_paths = source_paths
            .iter()
            .map(|path| {
                path.iter()
                    .map(|q| grounded.scale_travel(Vec3::new(q.x, q.y - src_floor, q.z)) + Vec3::Y * tgt_floor)
                    .collect()
            })
            .collect();
        let (src_leg, _) = grounded.leg_lengths();
        let contacts = source_paths
            .iter()
            .map(|path| retarget::footplant::detect_contacts(path, src_leg, clip.frame_period()))
            .collect();
        self.preview = Some(Preview {
            poses,
            period: clip.frame_period(),
            metrics: m,
            foot_paths,
            raw_foot_paths,
            raw_metrics,
            source_paths,
            scaled_source_paths,
            contacts,
            truncated,
        });
        if truncated {
            let minutes = |f: usize| {
                let s = (f as f32 * clip.frame_period()).round() as usize;
                format!("{}:{:02}", s / 60, s % 60)
            };
            self.status = Some(Status {
                text: format!(
                    "{} is {} long: the preview shows its first {}; export transfers the whole take",
                    clip.name(),
                    minutes(clip.frame_count()),
                    minutes(frames)
                ),
                is_error: false,
            });
        }
    }
}

/// The map with every right-side bone set to the mirror image (across the character's mid
/// plane, in the rest pose) of its left-side bone's joint.
fn mirrored(doc: &Document) -> JointMap {
    let s = &doc.imported.skeleton;
    let p = s.rest_positions();
    let mut m = doc.map.clone();
    // The mid plane: through the hips, across the character's left-right axis.
    let (Some(l), Some(r)) =
        (mapping::bone("leftUpperLeg").and_then(|b| m.get(b)), mapping::bone("rightUpperLeg").and_then(|b| m.get(b)))
    else {
        return m;
    };
    let axis = (p[l] - p[r]).normalize_or_zero();
    let mid = (p[l] + p[r]) * 0.5;
    for (b, def) in HUMANOID.iter().enumerate() {
        let Some(rest) = def.name.strip_prefix("left") else { continue };
        let Some(rb) = mapping::bone(&format!("right{rest}")) else { continue };
        let Some(j) = m.get(b) else { continue };
        let q = p[j] - axis * (2.0 * (p[j] - mid).dot(axis));
        let best = (0..s.len())
            .filter(|&k| k != j)
            .min_by(|&a, &c| p[a].distance_squared(q).total_cmp(&p[c].distance_squared(q)));
        if let Some(k) = best {
            m.joints[rb] = Some(k);
            m.locked[rb] = true;
        }
    }
    m
}

/// One view of the viewport: the slot, its scene, camera, world joint positions and local pose.
type SlotScene = (Slot, Scene, View, Vec<Vec3>, Vec<Transform>);

/// Identity of a loaded document, for caches keyed by it (GPU meshes).
static NEXT_DOC_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

/// A file being read in the background: the slot it goes to (`None`: by content), its path,
/// the reader, when it started and the file's size (shown while it loads).
struct PendingLoad {
    slot: Option<Slot>,
    path: PathBuf,
    handle: std::thread::JoinHandle<Result<Imported, String>>,
    started: std::time::Instant,
    bytes: u64,
}

/// An export running in the background.
struct ExportJob {
    total: usize,
    done: Arc<std::sync::atomic::AtomicUsize>,
    cancel: Arc<AtomicBool>,
    handle: Option<std::thread::JoinHandle<Vec<Result<crate::behaviors::Exported, String>>>>,
}

/// Screenshot-and-quit mode for CI (`--smoke out.png`).
struct Smoke {
    path: PathBuf,
    frames: u32,
    requested: bool,
    done: Arc<AtomicBool>,
    ok: Arc<AtomicBool>,
}

/// What the studio remembers between runs besides the recent files (`studio.json` in the
/// settings folder): retarget options, overlays and playback.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, rename_all = "camelCase")]
pub struct Prefs {
    /// Root translation scaling.
    pub root_scale: RootScale,
    /// Foot-plant enforcement.
    pub foot_plant: bool,
    /// Overlays.
    pub show_mesh: bool,
    /// Skeleton over meshes.
    pub show_skeleton: bool,
    /// The source's foot paths.
    pub show_source_paths: bool,
    /// The target's paths without foot plants.
    pub show_raw_paths: bool,
    /// Contact markers.
    pub show_contacts: bool,
    /// The foot plot.
    pub show_plot: bool,
    /// Playback speed.
    pub speed: f32,
    /// Playback loops.
    pub looping: bool,
}

impl Default for Prefs {
    fn default() -> Self {
        let o = RetargetOptions::default();
        Self {
            root_scale: o.root_scale,
            foot_plant: o.foot_plant,
            show_mesh: true,
            show_skeleton: true,
            show_source_paths: true,
            show_raw_paths: true,
            show_contacts: true,
            show_plot: true,
            speed: 1.0,
            looping: true,
        }
    }
}

/// The settings file's contents.
#[derive(Debug, Default, serde::Serialize, serde::Deserialize)]
#[serde(default)]
struct SettingsFile {
    recent: Vec<PathBuf>,
    prefs: Prefs,
}

/// The viewport texture and the renderer drawing into it.
struct GpuView {
    ctx: RenderContext,
    /// Uploaded skinned meshes per document id.
    meshes: Vec<(u64, Vec<crate::render::UploadedMesh>)>,
    target: Option<(wgpu::Texture, wgpu::TextureView, egui::TextureId, [u32; 2])>,
}

/// The eframe application.
pub struct StudioApp {
    /// The user's work.
    pub session: Session,
    smoke: Option<Smoke>,
    camera: OrbitCamera,
    zoom: f32,
    /// World offset of both views' cameras from the framed characters (right-drag pans).
    pan: Vec3,
    gpu: Option<GpuView>,
    map_view: MapView,
    /// Draw skinned meshes (with the skeleton over them).
    pub show_mesh: bool,
    /// Frames the viewport was drawn by the wgpu renderer (not the painter fallback).
    pub gpu_frames: u64,
    /// Draw the target's foot paths without foot-plant enforcement too.
    pub show_raw_paths: bool,
    /// Draw the skeleton over a character that has a mesh (without one it is always drawn).
    pub show_skeleton: bool,
    /// Draw the source's foot paths (in the target's view: scaled onto its floor).
    pub show_source_paths: bool,
    /// Mark the frames where the source's feet are planted.
    pub show_contacts: bool,
    /// Show the foot plot under the viewport.
    pub show_plot: bool,
    export: Option<ExportJob>,
    /// Files being read in the background.
    loading: Vec<PendingLoad>,
    /// Recently opened files, newest first (persisted when `config` is set).
    pub recent: Vec<PathBuf>,
    /// Where the studio keeps its settings (`None` in tests: nothing is written).
    config: Option<PathBuf>,
    /// The preferences as last written to the settings folder.
    saved_prefs: Prefs,
    show_help: bool,
    /// The behavior tests and BML window is open.
    pub show_behaviors: bool,
    /// The BML box's text.
    pub bml_text: String,
    /// The scene object being dragged in the view (index into the session's objects).
    dragging_object: Option<usize>,
    /// The views drawn last frame (slot, camera and rect, joint positions, viewport rect,
    /// pixels per point), for [`Self::joint_screen_pos`].
    last_views: Vec<(Slot, View, Vec<Vec3>, egui::Rect, f32)>,
    /// The last export's results, shown until closed.
    pub export_summary: Option<Vec<Result<crate::behaviors::Exported, String>>>,
}

const COL_JOINT: [f32; 4] = [0.86, 0.88, 0.92, 1.0];
const COL_MAPPED: [f32; 4] = [0.45, 0.75, 1.0, 1.0];
const COL_AMBIGUOUS: [f32; 4] = [1.0, 0.6, 0.2, 1.0];
const COL_SELECTED: [f32; 4] = [1.0, 0.85, 0.25, 1.0];
const COL_PATH: [f32; 4] = [0.35, 0.85, 0.5, 1.0];
const COL_RAW_PATH: [f32; 4] = [0.95, 0.45, 0.35, 1.0];
const COL_SOURCE_PATH: [f32; 4] = [0.62, 0.62, 0.68, 1.0];
const COL_CONTACT: [f32; 4] = [0.85, 0.5, 1.0, 1.0];
const COL_TARGET: [f32; 4] = [1.0, 0.3, 0.55, 1.0];
const COL_GRID: [f32; 4] = [0.27, 0.28, 0.31, 1.0];
const BACKGROUND: [f32; 4] = [0.149, 0.157, 0.18, 1.0];

impl StudioApp {
    /// Creates the app and opens `files` (source, then target).
    #[must_use]
    pub fn new(files: &[PathBuf], smoke: Option<&Path>) -> Self {
        let mut session = Session::default();
        if files.is_empty() {
            session.open_builtin();
        }
        for f in files.iter().take(2) {
            session.apply(Command::Open(f.clone()));
        }
        Self {
            session,
            smoke: smoke.map(|p| Smoke {
                path: p.to_path_buf(),
                frames: 0,
                requested: false,
                done: Arc::new(AtomicBool::new(false)),
                ok: Arc::new(AtomicBool::new(false)),
            }),
            camera: OrbitCamera { yaw: 0.5, pitch: 0.25, ..Default::default() },
            zoom: 1.35,
            pan: Vec3::ZERO,
            gpu: None,
            map_view: MapView::default(),
            show_mesh: true,
            gpu_frames: 0,
            show_raw_paths: true,
            show_skeleton: true,
            show_source_paths: true,
            show_contacts: true,
            show_plot: true,
            export: None,
            loading: Vec::new(),
            recent: Vec::new(),
            config: None,
            saved_prefs: Prefs::default(),
            show_help: false,
            show_behaviors: false,
            bml_text: DEFAULT_BML.to_string(),
            dragging_object: None,
            last_views: Vec::new(),
            export_summary: None,
        }
    }

    fn top_bar(&mut self, ui: &mut egui::Ui, cmds: &mut Vec<Command>) {
        let mut export_request = None;
        let mut open_request: Option<(Slot, PathBuf)> = None;
        ui.horizontal(|ui| {
            ui.heading("Retarget Studio");
            ui.separator();
            for slot in [Slot::Source, Slot::Target] {
                let label = format!("Open {}…", slot.label().to_lowercase());
                if ui.button(label).on_hover_text("BVH, glTF, GLB, VRM or VRMA").clicked()
                    && let Some(p) = rfd::FileDialog::new()
                        .add_filter("Characters and motion", &["bvh", "gltf", "glb", "vrm", "vrma"])
                        .pick_file()
                {
                    open_request = Some((slot, p));
                }
            }
            if !self.recent.is_empty() {
                ui.menu_button("Recent", |ui| {
                    for p in &self.recent {
                        let name =
                            p.file_name().map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into_owned());
                        ui.horizontal(|ui| {
                            ui.label(name).on_hover_text(p.display().to_string());
                            for slot in [Slot::Source, Slot::Target] {
                                if ui.small_button(format!("as {}", slot.label().to_lowercase())).clicked() {
                                    open_request = Some((slot, p.clone()));
                                    ui.close();
                                }
                            }
                        });
                    }
                });
            }
            if !self.loading.is_empty() {
                ui.spinner();
                let names: Vec<String> = self
                    .loading
                    .iter()
                    .map(|l| {
                        let name = l.path.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
                        let mb = l.bytes as f64 / 1_048_576.0;
                        let secs = l.started.elapsed().as_secs();
                        if mb >= 10.0 { format!("{name} ({mb:.0} MB, {secs} s)") } else { name }
                    })
                    .collect();
                ui.label(format!("Loading {}…", names.join(", ")));
                ui.ctx().request_repaint_after(std::time::Duration::from_millis(250));
            }
            ui.separator();
            let can_export = self.session.preview.is_some() && self.export.is_none();
            if ui
                .add_enabled(can_export, egui::Button::new("Export clip…"))
                .on_hover_text("The current clip on the target, as BVH or GLB")
                .clicked()
                && let Some(p) = rfd::FileDialog::new()
                    .add_filter("BVH", &["bvh"])
                    .add_filter("GLB", &["glb"])
                    .set_file_name(format!(
                        "{}.bvh",
                        crate::behaviors::file_stem(self.session.current_clip().map_or("clip", |c| c.name()))
                    ))
                    .save_file()
            {
                let format = if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb")) {
                    crate::behaviors::ExportFormat::Glb
                } else {
                    crate::behaviors::ExportFormat::Bvh
                };
                export_request = Some((vec![self.session.clip], format, p));
            }
            let clips = self.session.source.as_ref().map_or(0, |d| d.imported.clips.len());
            if ui
                .add_enabled(can_export && clips > 1, egui::Button::new("Export all…"))
                .on_hover_text("Every clip of the source onto the target, one BVH per clip, into a folder")
                .clicked()
                && let Some(dir) = rfd::FileDialog::new().pick_folder()
            {
                export_request = Some(((0..clips).collect(), crate::behaviors::ExportFormat::Bvh, dir));
            }
            ui.separator();
            if ui
                .add(egui::Button::selectable(self.show_behaviors, "Behaviors…"))
                .on_hover_text("Behavior tests (gaze, nod, reach) and BML scripts on the target")
                .clicked()
            {
                self.show_behaviors = !self.show_behaviors;
            }
            if ui.button("?").on_hover_text("Keyboard and mouse").clicked() {
                self.show_help = !self.show_help;
            }
            for slot in [Slot::Source, Slot::Target] {
                if let Some(d) = self.session.doc(slot) {
                    let name = d
                        .path
                        .file_name()
                        .map_or_else(|| d.path.display().to_string(), |n| n.to_string_lossy().into_owned());
                    ui.label(format!("{}: {name}", slot.label()));
                }
            }
        });
        if let Some((which, format, out)) = export_request {
            self.start_export(which, format, out);
        }
        if let Some((slot, p)) = open_request {
            self.start_load(Some(slot), p);
        }
        let _ = cmds;
    }

    /// Reads a file in the background; it goes into `slot` when read (the studio stays responsive
    /// while a long mocap file loads).
    /// `None` picks the slot from the content: motion without a mesh is a source, anything
    /// else a target.
    pub fn start_load(&mut self, slot: Option<Slot>, path: PathBuf) {
        let p = path.clone();
        let bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
        let handle =
            std::thread::spawn(move || load::load_path(&p, &LoadOptions::default()).map_err(|e| e.to_string()));
        self.loading.push(PendingLoad { slot, path, handle, started: std::time::Instant::now(), bytes });
    }

    /// The scene object drawn within 12 points of `pos` in the target's view, if any.
    fn object_under(&self, pos: Pos2) -> Option<usize> {
        let (_, view, _, rect, ppp) = self.last_views.iter().find(|v| v.0 == Slot::Target)?;
        self.session
            .objects
            .iter()
            .enumerate()
            .filter_map(|(i, (_, p))| {
                let q = view.project(*p)?;
                let at = Pos2::new(rect.left() + q.x / ppp, rect.top() + q.y / ppp);
                Some((i, at.distance(pos)))
            })
            .filter(|(_, d)| *d < 12.0)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }

    /// Where a scene object was drawn last frame, in egui points.
    #[must_use]
    pub fn object_screen_pos(&self, i: usize) -> Option<Pos2> {
        let (_, view, _, rect, ppp) = self.last_views.iter().find(|v| v.0 == Slot::Target)?;
        let q = view.project(self.session.objects.get(i)?.1)?;
        Some(Pos2::new(rect.left() + q.x / ppp, rect.top() + q.y / ppp))
    }

    /// Where a joint was drawn last frame, in egui points (for tests and tools that click it).
    #[must_use]
    pub fn joint_screen_pos(&self, slot: Slot, joint: usize) -> Option<egui::Pos2> {
        let (_, view, p, rect, ppp) = self.last_views.iter().find(|v| v.0 == slot)?;
        let q = view.project(*p.get(joint)?)?;
        Some(Pos2::new(rect.left() + q.x / ppp, rect.top() + q.y / ppp))
    }

    /// True while a file is being read.
    #[must_use]
    pub fn loading(&self) -> bool {
        !self.loading.is_empty()
    }

    fn poll_loads(&mut self, cmds: &mut Vec<Command>) {
        let mut i = 0;
        while i < self.loading.len() {
            if self.loading[i].handle.is_finished() {
                let PendingLoad { slot, path, handle, .. } = self.loading.remove(i);
                match handle.join() {
                    Ok(Ok(imported)) => {
                        self.remember(&path);
                        let slot = slot.unwrap_or(if !imported.clips.is_empty() && imported.meshes.is_empty() {
                            Slot::Source
                        } else {
                            Slot::Target
                        });
                        cmds.push(Command::Adopt(slot, path, Loaded(Arc::new(imported))));
                    }
                    Ok(Err(msg)) => cmds.push(Command::LoadFailed(msg)),
                    Err(_) => {
                        cmds.push(Command::LoadFailed(format!("{}: the reader stopped unexpectedly", path.display())))
                    }
                }
            } else {
                i += 1;
            }
        }
    }

    /// Adds a file to the recent list (and saves the list when the studio has a config folder).
    fn remember(&mut self, path: &Path) {
        let p = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        self.recent.retain(|r| r != &p);
        self.recent.insert(0, p);
        self.recent.truncate(10);
        self.save_settings();
    }

    /// The preferences as they are now.
    #[must_use]
    pub fn prefs(&self) -> Prefs {
        let s = &self.session;
        Prefs {
            root_scale: s.options.root_scale,
            foot_plant: s.options.foot_plant,
            show_mesh: self.show_mesh,
            show_skeleton: self.show_skeleton,
            show_source_paths: self.show_source_paths,
            show_raw_paths: self.show_raw_paths,
            show_contacts: self.show_contacts,
            show_plot: self.show_plot,
            speed: if s.speed > 0.0 { s.speed } else { 1.0 },
            looping: !s.no_loop,
        }
    }

    /// Applies preferences (the retarget options through the session's commands).
    pub fn set_prefs(&mut self, p: Prefs) {
        self.show_mesh = p.show_mesh;
        self.show_skeleton = p.show_skeleton;
        self.show_source_paths = p.show_source_paths;
        self.show_raw_paths = p.show_raw_paths;
        self.show_contacts = p.show_contacts;
        self.show_plot = p.show_plot;
        let options = RetargetOptions { root_scale: p.root_scale, foot_plant: p.foot_plant };
        if options != self.session.options {
            self.session.apply(Command::SetOptions(options));
        }
        self.session.apply(Command::SetSpeed(p.speed));
        self.session.apply(Command::SetLoop(p.looping));
    }

    /// Writes the recent files and preferences to the settings folder (when there is one).
    fn save_settings(&mut self) {
        let Some(dir) = &self.config else { return };
        let prefs = self.prefs();
        let file = SettingsFile { recent: self.recent.clone(), prefs };
        let Ok(text) = serde_json::to_string_pretty(&file) else { return };
        let _ = std::fs::create_dir_all(dir);
        if crate::save::write_atomic(&dir.join("studio.json"), text.as_bytes()).is_ok() {
            self.saved_prefs = prefs;
        }
    }

    /// Uses `dir` for settings and reads the recent files and preferences from it (a missing
    /// or unreadable file leaves the defaults).
    pub fn set_config_dir(&mut self, dir: PathBuf) {
        if let Ok(text) = std::fs::read_to_string(dir.join("studio.json"))
            && let Ok(file) = serde_json::from_str::<SettingsFile>(&text)
        {
            self.recent = file.recent.into_iter().take(10).collect();
            self.set_prefs(file.prefs);
        }
        self.saved_prefs = self.prefs();
        self.config = Some(dir);
    }

    /// Starts exporting clips of the source onto the target in the background.
    pub fn start_export(&mut self, which: Vec<usize>, format: crate::behaviors::ExportFormat, out: PathBuf) {
        let (Some(src), Some(tgt)) = (&self.session.source, &self.session.target) else { return };
        let source = crate::behaviors::Mapped { imported: src.imported.clone(), map: src.map.clone() };
        let target = crate::behaviors::Mapped { imported: tgt.imported.clone(), map: tgt.map.clone() };
        let options = self.session.options;
        let done = Arc::new(std::sync::atomic::AtomicUsize::new(0));
        let cancel = Arc::new(AtomicBool::new(false));
        let (d2, c2, total) = (done.clone(), cancel.clone(), which.len());
        let handle = std::thread::spawn(move || {
            crate::behaviors::export_clips(&source, &which, &target, options, format, &out, &d2, &c2)
        });
        self.export = Some(ExportJob { total, done, cancel, handle: Some(handle) });
        self.export_summary = None;
    }

    /// True while an export runs.
    #[must_use]
    pub fn exporting(&self) -> bool {
        self.export.is_some()
    }

    fn help_window(&mut self, ctx: &egui::Context) {
        let mut open = self.show_help;
        egui::Window::new("Keyboard and mouse").open(&mut open).collapsible(false).resizable(false).show(ctx, |ui| {
            egui::Grid::new("help").num_columns(2).striped(true).show(ui, |ui| {
                for (k, v) in [
                    ("Space", "play / pause"),
                    ("Left / Right", "previous / next frame"),
                    ("Ctrl+Z", "undo a joint-map edit"),
                    ("Ctrl+Shift+Z, Ctrl+Y", "redo"),
                    ("Drag in the view", "orbit"),
                    ("Right-drag, Shift+drag", "pan"),
                    ("Scroll in the view", "zoom"),
                    ("F (over the view)", "frame the characters again"),
                    ("Click a joint", "select it (and its row in the joint map)"),
                    ("Click a bone name", "edit its joint; Pick in view, then click a joint"),
                    ("Drop files on the window", "open them (motion as source, characters as target)"),
                ] {
                    ui.strong(k);
                    ui.label(v);
                    ui.end_row();
                }
            });
        });
        self.show_help = open;
    }

    /// Behavior tests on the target (each measure against its bar; a row shows its pose) and
    /// the BML box (perform a typed script live).
    fn behaviors_window(&mut self, ctx: &egui::Context, cmds: &mut Vec<Command>) {
        let mut open = self.show_behaviors;
        // Over the source's half of the view: the target, which the behaviors act on, stays in sight.
        let left = self.last_views.first().map_or(400.0, |v| v.3.left() + 10.0);
        egui::Window::new("Behaviors")
            .open(&mut open)
            .default_width(420.0)
            .default_pos([left, 40.0])
            .constrain(true)
            .show(ctx, |ui| {
            ui.horizontal(|ui| {
                if ui.button("Run behavior tests").on_hover_text("Gaze, nod, shake and reaches on the target").clicked()
                {
                    cmds.push(Command::RunBehaviorTests);
                }
                if self.session.shown_trial.is_some() && ui.button("Back to the clip").clicked() {
                    cmds.push(Command::ShowTrial(None));
                }
            });
            if let Some(trials) = &self.session.behavior_tests {
                egui::ScrollArea::vertical().id_salt("tests_scroll").max_height(220.0).show(ui, |ui| {
                egui::Grid::new("behavior_tests").num_columns(4).striped(true).show(ui, |ui| {
                    for h in ["Test", "Measure", "Bar", "Result"] {
                        ui.strong(h);
                    }
                    ui.end_row();
                    for (i, t) in trials.iter().enumerate() {
                        let r = &t.result;
                        let shown = self.session.shown_trial == Some(i);
                        if ui.selectable_label(shown, &r.name).on_hover_text("Show this test's pose").clicked() {
                            cmds.push(Command::ShowTrial(if shown { None } else { Some(i) }));
                        }
                        ui.label(format!("{:.*} {}", crate::behaviors::measure_decimals(r.unit), r.value, r.unit));
                        ui.label(&r.bar);
                        if r.pass {
                            ui.colored_label(Color32::from_rgb(110, 210, 130), "pass");
                        } else {
                            ui.colored_label(Color32::from_rgb(255, 110, 100), "FAIL");
                        }
                        ui.end_row();
                    }
                });
                });
            }
            ui.separator();
            ui.strong("BML script");
            ui.label(
                egui::RichText::new(
                    "gaze, head (NOD/SHAKE/TILT), animation (a source clip), reach, pointing, locomotion; targets \"x y z\" or visitor, cup, ball, door",
                )
                .small(),
            );
            ui.add(
                egui::TextEdit::multiline(&mut self.bml_text)
                    .code_editor()
                    .desired_rows(6)
                    .desired_width(f32::INFINITY),
            );
            ui.horizontal(|ui| {
                if ui.button("Perform").clicked() {
                    cmds.push(Command::Perform(self.bml_text.clone()));
                }
                if self.session.performance.is_some() && ui.button("Stop").clicked() {
                    cmds.push(Command::StopPerformance);
                }
            });
            if let Some(p) = &self.session.performance {
                egui::ScrollArea::vertical().id_salt("schedule_scroll").max_height(90.0).show(ui, |ui| {
                egui::Grid::new("bml_schedule").num_columns(3).show(ui, |ui| {
                    for t in &p.schedule {
                        ui.label(&t.id);
                        ui.label(format!("{:.2} s", t.times[0]));
                        ui.label(format!("to {:.2} s", t.times[4]));
                        ui.end_row();
                    }
                });
                });
            }
        });
        self.show_behaviors = open;
    }

    /// The export progress window, and the summary when it is done.
    fn export_windows(&mut self, ctx: &egui::Context) {
        if let Some(job) = &mut self.export {
            let n = job.done.load(Ordering::SeqCst);
            let finished = job.handle.as_ref().is_none_or(std::thread::JoinHandle::is_finished);
            if finished {
                let results = job.handle.take().and_then(|h| h.join().ok()).unwrap_or_default();
                let ok = results.iter().filter(|r| r.is_ok()).count();
                let cancelled = job.cancel.load(Ordering::SeqCst);
                self.session.status = Some(Status {
                    text: format!(
                        "Exported {ok} of {} clips{}",
                        job.total,
                        if cancelled { " (cancelled)" } else { "" }
                    ),
                    is_error: ok < results.len(),
                });
                self.export_summary = Some(results);
                self.export = None;
            } else {
                egui::Window::new("Exporting").collapsible(false).resizable(false).show(ctx, |ui| {
                    ui.label(format!("{n} of {} clips", job.total));
                    ui.add(egui::ProgressBar::new(n as f32 / job.total.max(1) as f32).desired_width(260.0));
                    if ui.button("Cancel").clicked() {
                        job.cancel.store(true, Ordering::SeqCst);
                    }
                });
                ctx.request_repaint();
            }
        }
        let mut close = false;
        if let Some(results) = &self.export_summary {
            egui::Window::new("Export summary").collapsible(false).default_width(520.0).show(ctx, |ui| {
                egui::ScrollArea::vertical().max_height(320.0).show(ui, |ui| {
                    egui::Grid::new("export_summary").striped(true).num_columns(4).show(ui, |ui| {
                        for h in ["Clip", "Frames", "Foot slide", "File"] {
                            ui.strong(h);
                        }
                        ui.end_row();
                        for r in results {
                            match r {
                                Ok(e) => {
                                    ui.label(&e.name);
                                    ui.label(e.frames.to_string());
                                    ui.label(e.metrics.map_or_else(
                                        || "not measured (long take)".to_string(),
                                        |m| format!("{:.3} (source {:.3})", m.foot_slide, m.source_foot_slide),
                                    ));
                                    ui.label(e.path.display().to_string());
                                }
                                Err(msg) => {
                                    ui.colored_label(Color32::from_rgb(255, 110, 100), "failed");
                                    ui.label("");
                                    ui.label("");
                                    ui.label(msg);
                                }
                            }
                            ui.end_row();
                        }
                    });
                });
                close = ui.button("Close").clicked();
            });
        }
        if close {
            self.export_summary = None;
        }
    }

    fn side_panel(&mut self, ui: &mut egui::Ui, cmds: &mut Vec<Command>) {
        if self.session.source.is_none() && self.session.target.is_none() {
            ui.add_space(8.0);
            ui.label("No file open.");
            ui.label(
                "Open a motion (source) and a character (target), drop files here, or pass them on the command line.",
            );
            return;
        }
        ui.horizontal(|ui| {
            for slot in [Slot::Source, Slot::Target] {
                let on = self.session.active == Some(slot);
                if ui
                    .add_enabled(self.session.doc(slot).is_some(), egui::Button::selectable(on, slot.label()))
                    .clicked()
                {
                    cmds.push(Command::Show(slot));
                }
            }
        });
        ui.separator();
        let Some(slot) = self.session.active else { return };
        let Some(doc) = self.session.doc(slot) else { return };
        let im = &doc.imported;
        let f = &im.frame;
        egui::ScrollArea::vertical().id_salt("side_scroll").auto_shrink([false, false]).show(ui, |ui| {
            egui::CollapsingHeader::new("File").id_salt(("file", slot.label())).default_open(true).show(ui, |ui| {
                egui::Grid::new("file_facts").num_columns(2).striped(true).show(ui, |ui| {
                    let rows = [
                        ("Format", format!("{:?}", im.format)),
                        ("Joints", im.skeleton.len().to_string()),
                        ("Units", format!("{} ({:.2} m tall)", f.unit, f.height * f.metres_per_unit)),
                        ("Up / forward", format!("{} / {}", f.up.label(), f.forward.label())),
                        ("Rest pose", im.rest_pose().kind.label().to_string()),
                        ("Clips", im.clips.len().to_string()),
                        (
                            "Humanoid",
                            if doc.report.humanoid {
                                format!("yes, {} ambiguous", doc.report.ambiguous().len())
                            } else {
                                doc.report.reason.clone().unwrap_or_else(|| "no".into())
                            },
                        ),
                    ];
                    for (k, v) in rows {
                        ui.label(k);
                        ui.label(v);
                        ui.end_row();
                    }
                });
            });
            if doc.report.humanoid {
                egui::CollapsingHeader::new("Body").id_salt(("body", slot.label())).default_open(true).show(ui, |ui| {
                    silhouette_ui(ui, &self.session, doc, slot, cmds);
                });
            }
            egui::CollapsingHeader::new("Joint map").id_salt(("map", slot.label())).default_open(true).show(ui, |ui| {
                map_table_ui(ui, &self.session, doc, slot, &mut self.map_view, cmds);
            });
            egui::CollapsingHeader::new("Joints").id_salt(("joints", slot.label())).default_open(false).show(
                ui,
                |ui| {
                    joint_tree_ui(ui, &im.skeleton, 0, 0, slot, self.session.selected, cmds);
                },
            );
        });
    }

    fn timeline(&mut self, ui: &mut egui::Ui, cmds: &mut Vec<Command>) {
        let duration = self.session.duration();
        ui.horizontal(|ui| {
            if let Some(src) = &self.session.source
                && src.imported.clips.len() > 1
            {
                let current = src.imported.clips.get(self.session.clip).map_or("", |c| c.name());
                egui::ComboBox::from_id_salt("clip_choice")
                    .selected_text(format!("Clip: {current}"))
                    .height(480.0)
                    .show_ui(ui, |ui| {
                        for (i, c) in src.imported.clips.iter().enumerate() {
                            if ui.selectable_label(i == self.session.clip, c.name()).clicked() {
                                cmds.push(Command::SelectClip(i));
                            }
                        }
                    });
                ui.separator();
            }
            ui.checkbox(&mut self.show_mesh, "Mesh").on_hover_text("Draw skinned meshes");
            ui.checkbox(&mut self.show_skeleton, "Skeleton")
                .on_hover_text("Draw the skeleton over the mesh (always drawn for characters without one)");
            let label = if self.session.playing { "Pause" } else { "Play" };
            if ui.add_enabled(duration > 0.0, egui::Button::new(label)).clicked() {
                cmds.push(Command::SetPlaying(!self.session.playing));
            }
            if ui.add_enabled(duration > 0.0, egui::Button::new("<")).on_hover_text("Previous frame (Left)").clicked() {
                cmds.push(Command::Step(-1));
            }
            if ui.add_enabled(duration > 0.0, egui::Button::new(">")).on_hover_text("Next frame (Right)").clicked() {
                cmds.push(Command::Step(1));
            }
            let mut t = self.session.time;
            ui.spacing_mut().slider_width = (ui.available_width() - 200.0).max(120.0);
            let slider = egui::Slider::new(&mut t, 0.0..=duration.max(1e-3)).text("s").max_decimals(2);
            if ui.add_enabled(duration > 0.0, slider).changed() {
                cmds.push(Command::SetTime(t));
            }
            let mut looping = !self.session.no_loop;
            if ui.checkbox(&mut looping, "Loop").changed() {
                cmds.push(Command::SetLoop(looping));
            }
            let mut speed = if self.session.speed > 0.0 { self.session.speed } else { 1.0 };
            egui::ComboBox::from_id_salt("speed").selected_text(format!("{speed}x")).width(60.0).show_ui(ui, |ui| {
                for v in [0.25f32, 0.5, 1.0, 1.5, 2.0] {
                    if ui.selectable_value(&mut speed, v, format!("{v}x")).clicked() {
                        cmds.push(Command::SetSpeed(v));
                    }
                }
            });
        });
    }

    /// Retarget options, overlay toggles, the metrics, and the foot plot (height and horizontal
    /// speed over the clip, with and without foot plants, the current time marked).
    fn insight(&mut self, ui: &mut egui::Ui, cmds: &mut Vec<Command>) {
        ui.horizontal_top(|ui| {
            ui.vertical(|ui| {
                ui.set_width(190.0);
                ui.strong("Retarget");
                let mut o = self.session.options;
                egui::ComboBox::from_id_salt("root_scale")
                    .selected_text(match o.root_scale {
                        RootScale::HipHeight => "Root scale: hip height",
                        RootScale::LegLength => "Root scale: leg length",
                    })
                    .show_ui(ui, |ui| {
                        ui.selectable_value(&mut o.root_scale, RootScale::HipHeight, "Hip height")
                            .on_hover_text("Ratio of rest hip heights above the floor");
                        ui.selectable_value(&mut o.root_scale, RootScale::LegLength, "Leg length")
                            .on_hover_text("Ratio of thigh + shin lengths");
                    });
                ui.checkbox(&mut o.foot_plant, "Foot plants").on_hover_text("Pin planted feet and solve leg IK");
                if o != self.session.options {
                    cmds.push(Command::SetOptions(o));
                }
                ui.checkbox(&mut self.show_source_paths, "Source foot paths")
                    .on_hover_text("Grey: the source's feet; in the target's view scaled onto its floor");
                ui.checkbox(&mut self.show_raw_paths, "Paths without foot plants")
                    .on_hover_text("Red: the target's feet before foot-plant enforcement");
                ui.checkbox(&mut self.show_contacts, "Contacts")
                    .on_hover_text("Violet marks: frames where the source's feet are planted");
                ui.checkbox(&mut self.show_plot, "Foot plot");
            });
            ui.separator();
            ui.vertical(|ui| {
                ui.set_width(170.0);
                ui.strong("Metrics");
                if let Some(p) = &self.session.preview {
                    let m = &p.metrics;
                    egui::Grid::new("metrics").num_columns(2).show(ui, |ui| {
                        let off = p.raw_metrics.map_or(String::new(), |r| format!(" (off {:.3})", r.foot_slide));
                        let rows = [
                            (
                                "Foot slide",
                                format!("{:.3}{off}", m.foot_slide),
                                "The target's planted feet, leg lengths per second (off: without foot plants)",
                            ),
                            ("Source slide", format!("{:.3}", m.source_foot_slide), "The source's, for comparison"),
                            (
                                "Arm error",
                                format!("{:.1}°", m.arm_direction_error_deg),
                                "Mean angle between source and target arm bone directions",
                            ),
                            (
                                "Below floor",
                                format!("{:.1}%", m.below_floor * 100.0),
                                "Frames with a foot joint under the floor",
                            ),
                            (
                                "Jerk ratio",
                                format!("{:.2}", m.jerk_ratio),
                                "Target joint jerk over the source's (1 = as smooth)",
                            ),
                            (
                                "Contact F1",
                                format!("{:.2}", m.contact_f1),
                                "Agreement of the target's foot contacts with the source's (1 = all)",
                            ),
                        ];
                        for (k, v, hint) in rows {
                            ui.label(k).on_hover_text(hint);
                            ui.label(v);
                            ui.end_row();
                        }
                    });
                }
            });
            ui.separator();
            let Some(p) = self.session.preview.as_ref().filter(|_| self.show_plot) else {
                ui.label("Open a source and a target to see the foot plot.");
                return;
            };
            let dt = f64::from(p.period.max(1e-6));
            let floor =
                p.foot_paths.iter().chain(&p.raw_foot_paths).flatten().map(|q| q.y).fold(f32::INFINITY, f32::min);
            let height = |path: &[Vec3]| -> Vec<[f64; 2]> {
                path.iter().enumerate().map(|(f, q)| [f as f64 * dt, f64::from(q.y - floor)]).collect()
            };
            let speed = |path: &[Vec3]| -> Vec<[f64; 2]> {
                path.windows(2)
                    .enumerate()
                    .map(|(f, w)| {
                        let d = w[1] - w[0];
                        [(f + 1) as f64 * dt, f64::from(Vec3::new(d.x, 0.0, d.z).length()) / dt]
                    })
                    .collect()
            };
            let now = f64::from(self.session.time);
            let w = ((ui.available_width() - 12.0) / 2.0).max(120.0);
            let h = ui.available_height().max(80.0);
            let names = ["left", "right"];
            let colors = [Color32::from_rgb(90, 200, 120), Color32::from_rgb(90, 160, 230)];
            for (title, f) in
                [("Foot height (m)", &height as &dyn Fn(&[Vec3]) -> Vec<[f64; 2]>), ("Foot speed (m/s)", &speed)]
            {
                let plot = egui_plot::Plot::new(title).width(w).height(h);
                // One legend for both plots (they draw the same series).
                let plot = match title.starts_with("Foot height") {
                    true => plot
                        .legend(egui_plot::Legend::default().text_style(egui::TextStyle::Small).background_alpha(0.6)),
                    false => plot,
                };
                plot.y_axis_label(title).allow_scroll(false).show(ui, |plot| {
                    for (k, path) in p.foot_paths.iter().enumerate() {
                        let c = colors[k % 2];
                        plot.line(egui_plot::Line::new(format!("{} final", names[k % 2]), f(path)).color(c));
                        if let Some(raw) = p.raw_foot_paths.get(k) {
                            plot.line(
                                egui_plot::Line::new(format!("{} no plants", names[k % 2]), f(raw))
                                    .color(c.gamma_multiply(0.6))
                                    .style(egui_plot::LineStyle::dashed_loose()),
                            );
                        }
                    }
                    plot.vline(egui_plot::VLine::new("now", now).color(Color32::from_rgb(255, 215, 80)));
                });
            }
        });
    }

    /// The scenes (one per filled slot) at the current time, with views fitted into `rect`.
    fn scenes(&self, rect: egui::Rect, ppp: f32) -> Vec<SlotScene> {
        let mut slots: Vec<Slot> = Vec::new();
        if self.session.source.is_some() {
            slots.push(Slot::Source);
        }
        if self.session.target.is_some() {
            slots.push(Slot::Target);
        }
        let n = slots.len().max(1) as f32;
        let (w, h) = ((rect.width() * ppp) as u32, (rect.height() * ppp) as u32);
        let mut out = Vec::new();
        for (i, slot) in slots.into_iter().enumerate() {
            let Some(doc) = self.session.doc(slot) else { continue };
            let im = &doc.imported;
            let trial = self.session.shown_trial.and_then(|i| self.session.behavior_tests.as_ref()?.get(i));
            let performing = self.session.performance.as_ref().filter(|p| !p.poses.is_empty());
            let pose: Vec<Transform> = match (slot, &self.session.preview) {
                (Slot::Target, _) if trial.is_some() => trial.map(|t| t.pose.clone()).unwrap_or_default(),
                (Slot::Target, _) if performing.is_some() => performing
                    .map(|p| {
                        let f = ((self.session.time / p.period).round() as usize).min(p.poses.len() - 1);
                        p.poses[f].clone()
                    })
                    .unwrap_or_default(),
                (Slot::Target, Some(p)) if !p.poses.is_empty() => {
                    let f = ((self.session.time / p.period).round() as usize).min(p.poses.len() - 1);
                    p.poses[f].clone()
                }
                _ => {
                    let mut l = im.skeleton.rest_local().to_vec();
                    if let (Slot::Source, Some(c)) = (slot, self.session.current_clip()) {
                        c.sample(&im.skeleton, self.session.time.min(c.duration()), &mut l);
                    }
                    l
                }
            };
            let p = world_positions(im, &pose);
            let colors: Vec<[f32; 4]> = (0..p.len())
                .map(|j| {
                    if self.session.selected == Some((slot, j)) {
                        return COL_SELECTED;
                    }
                    match doc.map.joints.iter().position(|&x| x == Some(j)) {
                        Some(b) if doc.map.locked[b] => COL_MAPPED,
                        Some(b) if doc.report.bones.iter().any(|g| g.bone == b && g.confidence < AMBIGUOUS) => {
                            COL_AMBIGUOUS
                        }
                        Some(_) => COL_MAPPED,
                        None => COL_JOINT,
                    }
                })
                .collect();
            let floor = p.iter().map(|x| x.y).fold(f32::INFINITY, f32::min);
            let center = p.iter().copied().sum::<Vec3>() / p.len().max(1) as f32;
            let mut scene = Scene::default();
            scene.add_grid(Vec3::new(center.x, floor, center.z), 2.0, 0.25, floor, COL_GRID);
            if let Some(prev) = self.session.preview.as_ref().filter(|_| trial.is_none() && performing.is_none()) {
                // Contact markers about every 0.1 s of a plant.
                let every = ((0.1 / prev.period.max(1e-4)).round() as usize).max(1);
                let (source, marked) = match slot {
                    Slot::Source => (&prev.source_paths, &prev.source_paths),
                    Slot::Target => (&prev.scaled_source_paths, &prev.foot_paths),
                };
                if self.show_source_paths {
                    for path in source {
                        scene.add_polyline(path, 1.5, COL_SOURCE_PATH);
                    }
                }
                if slot == Slot::Target {
                    if self.show_raw_paths {
                        for path in &prev.raw_foot_paths {
                            scene.add_polyline(path, 1.5, COL_RAW_PATH);
                        }
                    }
                    for path in &prev.foot_paths {
                        scene.add_polyline(path, 2.0, COL_PATH);
                    }
                }
                if self.show_contacts {
                    for (path, planted) in marked.iter().zip(&prev.contacts) {
                        for (f, q) in path.iter().enumerate().step_by(every) {
                            if planted.get(f).copied().unwrap_or(false) {
                                scene.add_disc(*q, 2.5, COL_CONTACT);
                            }
                        }
                    }
                }
            }
            if slot == Slot::Target {
                // Behavior targets: the shown test's, or the performance's scene objects.
                if let Some(t) = trial.and_then(|t| t.target) {
                    scene.add_disc(t, 7.0, COL_TARGET);
                }
                if performing.is_some() {
                    for (_, q) in &self.session.objects {
                        scene.add_disc(*q, 6.0, COL_TARGET);
                    }
                }
            }
            crate::render::add_foot_shadows(&mut scene, &p, &doc.map, floor);
            if self.show_skeleton || !self.show_mesh || im.meshes.is_empty() {
                let style = SkeletonStyle { joint_colors: Some(colors), ..Default::default() };
                scene.add_skeleton(&p, im.skeleton.parents(), &style);
            } else if let Some((_, j)) = self.session.selected.filter(|(s, _)| *s == slot)
                && let Some(q) = p.get(j)
            {
                scene.add_disc(*q, 5.0, COL_SELECTED);
            }
            let mut camera = self.camera;
            camera.frame_all(&p);
            camera.distance *= self.zoom;
            camera.target += self.pan;
            let x0 = (w as f32 * i as f32 / n) as u32;
            let x1 = (w as f32 * (i + 1) as f32 / n) as u32;
            let view = View { camera, rect: [x0, 0, x1 - x0, h.max(1)] };
            out.push((slot, scene, view, p, pose));
        }
        out
    }

    fn viewport(&mut self, ui: &mut egui::Ui, frame: &eframe::Frame, cmds: &mut Vec<Command>) {
        let (rect, response) = ui.allocate_exact_size(ui.available_size(), egui::Sense::click_and_drag());
        let ppp_now = ui.ctx().pixels_per_point();
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 0.0, color32(BACKGROUND));
        if self.session.source.is_none() && self.session.target.is_none() {
            painter.text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "Open or drop a motion and a character",
                egui::FontId::proportional(18.0),
                Color32::from_gray(170),
            );
            return;
        }
        // Camera input: drag orbits, right- or shift-drag pans, scroll zooms (both views
        // together), F frames the characters again.
        // Dragging a scene object (while a script performs) moves it in the view's plane; the
        // script performs again when it is let go.
        if response.drag_started_by(egui::PointerButton::Primary)
            && self.session.performance.is_some()
            && let Some(pos) = response.interact_pointer_pos()
        {
            self.dragging_object = self.object_under(pos);
        }
        if let Some(i) = self.dragging_object {
            if response.dragged() {
                let d = response.drag_delta();
                if let (Some((_, view, _, _, ppp)), Some((_, p))) =
                    (self.last_views.iter().find(|v| v.0 == Slot::Target), self.session.objects.get(i))
                {
                    let cam = view.camera;
                    let along = (*p - cam.eye()).dot((cam.target - cam.eye()).normalize_or_zero());
                    let scale = along / cam.distance.max(1e-6);
                    let offset = -cam.pan_offset(glam::Vec2::new(d.x, d.y) * *ppp, view.rect[3] as f32) * scale;
                    cmds.push(Command::MoveObject(i, *p + offset));
                }
            }
            if response.drag_stopped() {
                self.dragging_object = None;
                cmds.push(Command::Reperform);
            }
        } else if response.dragged() {
            let d = response.drag_delta();
            let shift = ui.input(|i| i.modifiers.shift);
            if response.dragged_by(egui::PointerButton::Secondary)
                || response.dragged_by(egui::PointerButton::Middle)
                || shift
            {
                if let Some((_, view, ..)) = self.last_views.first() {
                    self.pan += view.camera.pan_offset(glam::Vec2::new(d.x, d.y) * ppp_now, view.rect[3] as f32);
                }
            } else {
                self.camera.orbit(glam::Vec2::new(d.x, d.y), 0.01);
            }
        }
        if response.hovered() && ui.input(|i| i.key_pressed(egui::Key::F)) && ui.memory(|m| m.focused().is_none()) {
            self.pan = Vec3::ZERO;
            self.zoom = 1.35;
        }
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if response.hovered() && scroll != 0.0 {
            self.zoom = (self.zoom * (-scroll * 0.002).exp()).clamp(0.2, 5.0);
        }
        let ppp = ui.ctx().pixels_per_point();
        let scenes = self.scenes(rect, ppp);
        self.last_views = scenes.iter().map(|(slot, _, view, p, _)| (*slot, *view, p.clone(), rect, ppp)).collect();
        // Click: pick the joint under the cursor in the view it lands in.
        if response.clicked()
            && let Some(pos) = response.interact_pointer_pos()
        {
            let px = glam::Vec2::new((pos.x - rect.left()) * ppp, (pos.y - rect.top()) * ppp);
            let hit = scenes.iter().find_map(|(slot, _, view, p, _)| {
                let [x, _, w, _] = view.rect;
                (px.x >= x as f32 && px.x < (x + w) as f32)
                    .then(|| retarget_renderer::pick(view, p, px, 8.0 * ppp).map(|j| (*slot, j)))
                    .flatten()
            });
            match (self.session.pick_mode, self.session.selected_bone, hit) {
                (true, Some((bslot, bone)), Some((slot, j))) if bslot == slot => {
                    cmds.push(Command::Assign { slot, bone, joint: Some(j) });
                }
                _ => cmds.push(Command::Select(hit)),
            }
        }
        let drawn = self.draw_gpu(frame, &scenes, rect, ppp, &painter);
        self.gpu_frames += u64::from(drawn);
        if !drawn {
            draw_with_painter(&painter, rect, ppp, &scenes);
        }
        // Scene objects' names while a script performs.
        if self.session.performance.is_some() {
            for i in 0..self.session.objects.len() {
                if let Some(at) = self.object_screen_pos(i) {
                    painter.text(
                        at + Vec2::new(8.0, -8.0),
                        egui::Align2::LEFT_BOTTOM,
                        &self.session.objects[i].0,
                        egui::FontId::proportional(12.0),
                        color32(COL_TARGET),
                    );
                }
            }
        }
        // Labels over the views.
        for (slot, _, view, p, _) in &scenes {
            let x = rect.left() + view.rect[0] as f32 / ppp + 10.0;
            let mut title = slot.label().to_string();
            if let (true, Some((bs, bone))) = (self.session.pick_mode, self.session.selected_bone)
                && bs == *slot
            {
                title = format!("{title} — click the joint for {}", HUMANOID[bone].name);
            }
            painter.text(
                Pos2::new(x, rect.top() + 8.0),
                egui::Align2::LEFT_TOP,
                title,
                egui::FontId::proportional(14.0),
                Color32::from_gray(200),
            );
            if let Some((s, j)) = self.session.selected
                && s == *slot
                && let (Some(q), Some(doc)) = (p.get(j).and_then(|q| view.project(*q)), self.session.doc(s))
            {
                let at = Pos2::new(rect.left() + q.x / ppp + 8.0, rect.top() + q.y / ppp - 8.0);
                painter.text(
                    at,
                    egui::Align2::LEFT_BOTTOM,
                    doc.imported.skeleton.name(j),
                    egui::FontId::proportional(13.0),
                    Color32::WHITE,
                );
            }
        }
    }

    /// Renders the scenes with wgpu into a texture shown in `rect`. False without a device.
    fn draw_gpu(
        &mut self,
        frame: &eframe::Frame,
        scenes: &[SlotScene],
        rect: egui::Rect,
        ppp: f32,
        painter: &egui::Painter,
    ) -> bool {
        let Some(rs) = frame.wgpu_render_state() else { return false };
        let gpu = self.gpu.get_or_insert_with(|| GpuView {
            ctx: RenderContext::with_samples(
                rs.device.clone(),
                rs.queue.clone(),
                format!("{:?}", rs.adapter.get_info().backend),
                // 4x MSAA on graphics hardware; a software rasteriser (lavapipe) draws single-sampled
                // to stay interactive (`cargo bench -p retarget-renderer`).
                if retarget_renderer::context::msaa_supported(&rs.adapter)
                    && rs.adapter.get_info().device_type != wgpu::DeviceType::Cpu
                {
                    4
                } else {
                    1
                },
            ),
            target: None,
            meshes: Vec::new(),
        });
        let size = [((rect.width() * ppp) as u32).max(1), ((rect.height() * ppp) as u32).max(1)];
        if gpu.target.as_ref().is_none_or(|t| t.3 != size) {
            let texture = rs.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("studio_viewport"),
                size: wgpu::Extent3d { width: size[0], height: size[1], depth_or_array_layers: 1 },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: retarget_renderer::FORMAT,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            });
            let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
            let mut renderer = rs.renderer.write();
            let id = match gpu.target.take() {
                Some((_, _, id, _)) => {
                    renderer.update_egui_texture_from_wgpu_texture(&rs.device, &view, wgpu::FilterMode::Linear, id);
                    id
                }
                None => renderer.register_native_texture(&rs.device, &view, wgpu::FilterMode::Linear),
            };
            gpu.target = Some((texture, view, id, size));
        }
        // Meshes: uploaded once per document, posed every frame.
        gpu.meshes.retain(|(id, _)| {
            [&self.session.source, &self.session.target].iter().any(|d| d.as_ref().is_some_and(|d| d.id == *id))
        });
        let mut with_meshes: Vec<Scene> = Vec::with_capacity(scenes.len());
        for (slot, scene, _, _, pose) in scenes {
            let mut scene = scene.clone();
            if self.show_mesh
                && let Some(doc) = self.session.doc(*slot)
            {
                if !gpu.meshes.iter().any(|(id, _)| *id == doc.id) {
                    let up = crate::render::skinned_meshes(&doc.imported)
                        .into_iter()
                        .map(|(data, ibm)| (gpu.ctx.upload_mesh(&data), ibm))
                        .collect();
                    gpu.meshes.push((doc.id, up));
                }
                if let Some((_, up)) = gpu.meshes.iter().find(|(id, _)| *id == doc.id) {
                    crate::render::add_meshes(&mut scene, &doc.imported, pose, up);
                }
            }
            with_meshes.push(scene);
        }
        let list: Vec<(&Scene, View)> = with_meshes.iter().zip(scenes).map(|(s, (_, _, v, _, _))| (s, *v)).collect();
        let Some((_, view, id, _)) = &gpu.target else { return false };

        let mut encoder =
            rs.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("studio_viewport") });
        gpu.ctx.draw(&mut encoder, view, size, &list, Some(BACKGROUND));
        rs.queue.submit(std::iter::once(encoder.finish()));
        painter.image(*id, rect, egui::Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)), Color32::WHITE);
        true
    }

    fn handle_smoke(&mut self, ctx: &egui::Context) {
        let Some(s) = &mut self.smoke else { return };
        s.frames += 1;
        if s.done.load(Ordering::SeqCst) {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        if s.frames >= 5 && !s.requested {
            s.requested = true;
            let (path, done, ok, ctx2) = (s.path.clone(), s.done.clone(), s.ok.clone(), ctx.clone());
            ctx.request_screenshot(move |img| {
                let [w, h] = img.size;
                // Encoded in memory, then written atomically like every file the studio writes.
                let saved = image::RgbaImage::from_raw(w as u32, h as u32, img.as_raw().to_vec()).is_some_and(|buf| {
                    let mut png = std::io::Cursor::new(Vec::new());
                    buf.write_to(&mut png, image::ImageFormat::Png).is_ok()
                        && crate::save::write_atomic(&path, png.get_ref()).is_ok()
                });
                ok.store(saved, Ordering::SeqCst);
                done.store(true, Ordering::SeqCst);
                ctx2.request_repaint();
            });
        }
        ctx.request_repaint();
    }
}

fn color32(c: [f32; 4]) -> Color32 {
    let b = c.map(|x| (x.clamp(0.0, 1.0) * 255.0).round() as u8);
    Color32::from_rgba_unmultiplied(b[0], b[1], b[2], b[3])
}

/// The same scenes drawn with egui's painter (no wgpu device: UI tests, software fallbacks).
fn draw_with_painter(painter: &egui::Painter, rect: egui::Rect, ppp: f32, scenes: &[SlotScene]) {
    let to_screen =
        |v: &View, p: Vec3| v.project(p).map(|q| Pos2::new(rect.left() + q.x / ppp, rect.top() + q.y / ppp));
    for (_, scene, view, _, _) in scenes {
        let clip = egui::Rect::from_min_size(
            Pos2::new(rect.left() + view.rect[0] as f32 / ppp, rect.top()),
            Vec2::new(view.rect[2] as f32 / ppp, rect.height()),
        );
        let p = painter.with_clip_rect(clip);
        for s in scene.ground.iter().chain(&scene.segments) {
            if let (Some(a), Some(b)) = (to_screen(view, Vec3::from(s.a)), to_screen(view, Vec3::from(s.b))) {
                p.line_segment([a, b], Stroke::new(s.width_px / ppp, color32(s.color)));
            }
        }
        for d in &scene.discs {
            if let Some(c) = to_screen(view, Vec3::from(d.center)) {
                p.circle_filled(c, d.radius_px / ppp, color32(d.color));
            }
        }
    }
}

/// View state of the mapping editor (not part of the session: it changes nothing).
#[derive(Default)]
struct MapView {
    only_doubtful: bool,
    search: String,
}

/// The mapping editor: toolbar (undo, redo, re-run, mirror, filter), the selected bone's editor
/// (searchable joint list, clear, pick in view), and the table of canonical bones by group.
fn map_table_ui(
    ui: &mut egui::Ui,
    session: &Session,
    doc: &Document,
    slot: Slot,
    view: &mut MapView,
    cmds: &mut Vec<Command>,
) {
    let s = &doc.imported.skeleton;
    ui.horizontal_wrapped(|ui| {
        let undo = session.undo.last().map(|e| e.label.clone());
        let redo = session.redo.last().map(|e| e.label.clone());
        if ui
            .add_enabled(undo.is_some(), egui::Button::new("Undo"))
            .on_hover_text(undo.map_or("Nothing to undo".into(), |l| format!("Undo {l} (Ctrl+Z)")))
            .clicked()
        {
            cmds.push(Command::Undo);
        }
        if ui
            .add_enabled(redo.is_some(), egui::Button::new("Redo"))
            .on_hover_text(redo.map_or("Nothing to redo".into(), |l| format!("Redo {l} (Ctrl+Shift+Z)")))
            .clicked()
        {
            cmds.push(Command::Redo);
        }
        if ui.button("Re-run auto map").on_hover_text("Guess again, keeping the bones you set by hand").clicked() {
            cmds.push(Command::Rerun(slot));
        }
        if ui
            .button("Mirror left to right")
            .on_hover_text("Set each right bone to the mirror image of the left one")
            .clicked()
        {
            cmds.push(Command::MirrorLeftToRight(slot));
        }
        ui.checkbox(&mut view.only_doubtful, "Only doubtful");
    });
    // The selected bone's editor.
    if let Some((sl, bone)) = session.selected_bone
        && sl == slot
    {
        let name = HUMANOID[bone].name;
        let current = doc.map.get(bone).map_or("(none)".to_string(), |j| s.name(j).to_string());
        ui.group(|ui| {
            ui.horizontal(|ui| {
                ui.strong(name);
                ui.label("=");
                egui::ComboBox::from_id_salt(("assign", slot.label())).selected_text(current).height(360.0).show_ui(
                    ui,
                    |ui| {
                        // Typing goes straight into the search as soon as the list opens.
                        let search = ui.add(egui::TextEdit::singleline(&mut view.search).hint_text("search joints"));
                        if !search.has_focus() {
                            search.request_focus();
                        }
                        let needle = view.search.to_lowercase();
                        for j in 0..s.len() {
                            if !needle.is_empty() && !s.name(j).to_lowercase().contains(&needle) {
                                continue;
                            }
                            if ui.selectable_label(doc.map.get(bone) == Some(j), s.name(j)).clicked() {
                                cmds.push(Command::Assign { slot, bone, joint: Some(j) });
                            }
                        }
                    },
                );
            });
            ui.horizontal(|ui| {
                if ui.button("Clear").clicked() {
                    cmds.push(Command::Assign { slot, bone, joint: None });
                }
                let picking = session.pick_mode;
                if ui
                    .add(egui::Button::selectable(picking, "Pick in view"))
                    .on_hover_text("Then click a joint in the viewport")
                    .clicked()
                {
                    cmds.push(Command::SetPickMode(!picking));
                }
                if ui.button("Done").clicked() {
                    cmds.push(Command::SelectBone(None));
                }
            });
        });
    }
    let groups = [
        (Group::Torso, "Torso"),
        (Group::Head, "Head"),
        (Group::Arm, "Arms"),
        (Group::Hand, "Hands"),
        (Group::Leg, "Legs"),
    ];
    // One grid for all groups, so the columns line up; each group starts with a heading row.
    egui::Grid::new(("map_table", slot.label())).num_columns(3).striped(true).show(ui, |ui| {
        for (group, title) in groups {
            let rows: Vec<usize> = (0..HUMANOID.len())
                .filter(|&b| HUMANOID[b].group == group)
                .filter(|&b| {
                    let guess = doc.report.bones.iter().find(|g| g.bone == b);
                    let mapped = doc.map.get(b);
                    let doubtful = !doc.map.locked[b]
                        && (guess.is_some_and(|g| g.joint.is_some() && g.confidence < AMBIGUOUS)
                            || (mapped.is_none() && HUMANOID[b].required));
                    if view.only_doubtful {
                        doubtful
                    } else {
                        mapped.is_some() || HUMANOID[b].required || doc.map.locked[b]
                    }
                })
                .collect();
            if rows.is_empty() {
                continue;
            }
            ui.label(egui::RichText::new(title).small().strong());
            ui.end_row();
            for b in rows {
                map_row(ui, session, doc, slot, b, cmds);
            }
        }
    });
}

/// One bone of the mapping table: the bone (click to edit), its joint (click to select), the
/// confidence (100 % when set by hand), with the reason and runner-up on hover.
fn map_row(ui: &mut egui::Ui, session: &Session, doc: &Document, slot: Slot, b: usize, cmds: &mut Vec<Command>) {
    let s = &doc.imported.skeleton;
    let def = &HUMANOID[b];
    let guess = doc.report.bones.iter().find(|g| g.bone == b);
    let mapped = doc.map.get(b);
    let hand = doc.map.locked[b];
    let confidence = if hand { 1.0 } else { guess.map_or(0.0, |g| g.confidence) };
    let (text, color) = match mapped {
        None => ("missing".to_string(), Color32::from_rgb(255, 110, 100)),
        Some(j) if !hand && confidence < AMBIGUOUS => (s.name(j).to_string(), Color32::from_rgb(255, 170, 80)),
        Some(j) => (s.name(j).to_string(), ui.visuals().text_color()),
    };
    let reason = if hand {
        "set by hand".to_string()
    } else {
        guess.map_or(String::new(), |g| {
            let runner = g.runner_up.map_or(String::new(), |r| format!("\nrunner-up: {}", s.name(r)));
            format!("{}{runner}", g.reason)
        })
    };
    let editing = session.selected_bone == Some((slot, b));
    let label = if hand { format!("{} (hand)", def.name) } else { def.name.to_string() };
    if ui
        .selectable_label(editing, egui::RichText::new(label).color(color))
        .on_hover_text(format!("{reason}\nClick to change"))
        .clicked()
    {
        cmds.push(Command::SelectBone(if editing { None } else { Some((slot, b)) }));
    }
    let is_sel = mapped.is_some() && session.selected == mapped.map(|j| (slot, j));
    if ui.selectable_label(is_sel, egui::RichText::new(&text).color(color)).on_hover_text(&reason).clicked() {
        cmds.push(Command::Select(mapped.map(|j| (slot, j))));
    }
    ui.add(egui::ProgressBar::new(confidence).desired_width(60.0).text(format!("{:.0}%", confidence * 100.0)))
        .on_hover_text(reason);
    ui.end_row();
}

/// The scene objects a BML script in the studio may name: `visitor` (a face 2 m in front, a
/// little to the target's left), `cup` (within reach of the right hand), `ball` (up to the
/// right), `door` (far to the left).
#[must_use]
pub fn scene_objects(body: &retarget_core::behavior::controllers::Body) -> Vec<(String, Vec3)> {
    let (right_shoulder, len) = retarget_core::behavior::controllers::arm_reach(body, 1);
    let eye = body.rest_world.iter().map(|p| p.y).fold(0.0f32, f32::max) * 0.93;
    let at = |fwd: f32, left: f32, up: f32| body.forward * fwd + body.left * left + Vec3::Y * up;
    vec![
        ("visitor".into(), at(2.0, 0.4, eye)),
        ("cup".into(), right_shoulder + (body.forward - body.left * 0.2 - Vec3::Y * 0.5).normalize() * 0.8 * len),
        ("ball".into(), at(1.5, -1.0, eye + 0.6)),
        ("door".into(), at(1.0, 3.0, eye)),
    ]
}

/// Where each canonical bone sits in the body silhouette, in metres on a front view of the
/// canonical character (its left on the right of the picture); fingers are drawn from above,
/// three times larger around their hand, so each has room.
fn silhouette_layout() -> &'static [(mapping::Bone, egui::Vec2)] {
    static LAYOUT: std::sync::OnceLock<Vec<(mapping::Bone, egui::Vec2)>> = std::sync::OnceLock::new();
    LAYOUT.get_or_init(|| {
        let s = retarget_core::canonical::skeleton();
        let p = s.rest_positions();
        let at = |name: &str| s.find(name).map(|j| p[j]);
        HUMANOID
            .iter()
            .enumerate()
            .filter_map(|(b, def)| {
                let q = at(def.name)?;
                let v = if def.group == Group::Hand {
                    let hand = at(if def.side == mapping::Side::Left { "leftHand" } else { "rightHand" })?;
                    let d = (q - hand) * 3.0;
                    egui::Vec2::new(hand.x + d.x, hand.y + d.z)
                } else {
                    egui::Vec2::new(q.x, q.y)
                };
                Some((b, v))
            })
            .collect()
    })
}

/// The state of a canonical bone in a slot's map, as the silhouette and the table show it.
fn bone_state(doc: &Document, b: mapping::Bone) -> (Color32, &'static str) {
    let guess = doc.report.bones.iter().find(|g| g.bone == b);
    match doc.map.get(b) {
        None if HUMANOID[b].required => (Color32::from_rgb(255, 110, 100), "missing (required)"),
        None => (Color32::from_gray(95), "not mapped"),
        Some(_) if doc.map.locked[b] => (Color32::from_rgb(235, 235, 245), "set by hand"),
        Some(_) if guess.is_some_and(|g| g.confidence < AMBIGUOUS) => (Color32::from_rgb(255, 170, 80), "ambiguous"),
        Some(_) => (color32(COL_MAPPED), "mapped"),
    }
}

/// The canonical body with a marker per bone coloured by its state (mapped, ambiguous,
/// missing, set by hand); clicking a marker edits that bone.
fn silhouette_ui(ui: &mut egui::Ui, session: &Session, doc: &Document, slot: Slot, cmds: &mut Vec<Command>) {
    let layout = silhouette_layout();
    let (min, max) = layout
        .iter()
        .fold((egui::Vec2::splat(f32::INFINITY), egui::Vec2::splat(f32::NEG_INFINITY)), |(a, b), (_, v)| {
            (a.min(*v), b.max(*v))
        });
    let width = ui.available_width().clamp(160.0, 360.0);
    let height = width * 0.62;
    let (rect, _) = ui.allocate_exact_size(egui::Vec2::new(width, height), egui::Sense::hover());
    let span = (max - min).max(egui::Vec2::splat(1e-3));
    let k = ((rect.width() - 16.0) / span.x).min((rect.height() - 16.0) / span.y);
    let centre = (min + max) * 0.5;
    let to_screen = |v: egui::Vec2| rect.center() + egui::Vec2::new((v.x - centre.x) * k, -(v.y - centre.y) * k);
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 4.0, ui.visuals().extreme_bg_color);
    let pos_of = |b: mapping::Bone| layout.iter().find(|(x, _)| *x == b).map(|(_, v)| to_screen(*v));
    for &(b, v) in layout {
        let mut parent = HUMANOID[b].parent.and_then(mapping::bone);
        // Skip optional parents the silhouette does not place (none today), up to the hips.
        while let Some(pb) = parent.filter(|pb| pos_of(*pb).is_none()) {
            parent = HUMANOID[pb].parent.and_then(mapping::bone);
        }
        if let Some(pp) = parent.and_then(pos_of) {
            painter.line_segment([pp, to_screen(v)], Stroke::new(1.5, Color32::from_gray(80)));
        }
    }
    let s = &doc.imported.skeleton;
    for &(b, v) in layout {
        let at = to_screen(v);
        let def = &HUMANOID[b];
        let r = if def.group == Group::Hand { 2.6 } else { 4.0 };
        let (color, state) = bone_state(doc, b);
        let id = ui.scope_id().with(("silhouette", slot.label(), b));
        let resp =
            ui.interact(egui::Rect::from_center_size(at, egui::Vec2::splat(2.0 * r + 3.0)), id, egui::Sense::click());
        let editing = session.selected_bone == Some((slot, b));
        if editing {
            painter.circle_stroke(at, r + 3.0, Stroke::new(2.0, color32(COL_SELECTED)));
        }
        if resp.hovered() {
            painter.circle_stroke(at, r + 2.0, Stroke::new(1.0, Color32::WHITE));
        }
        painter.circle_filled(at, r, color);
        let joint = doc.map.get(b).map_or("(none)".to_string(), |j| s.name(j).to_string());
        let label = def.name;
        resp.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Button, true, format!("body {label}")));
        let resp = resp.on_hover_text(format!("{label} = {joint}\n{state}"));
        if resp.clicked() {
            cmds.push(Command::SelectBone(if editing { None } else { Some((slot, b)) }));
        }
    }
}

/// Deepest nesting of the joint tree; below it a subtree is listed flat with its depths, so a
/// hostile chain of thousands of joints neither recurses without bound nor nests without end.
const MAX_TREE_DEPTH: usize = 24;

#[allow(clippy::too_many_arguments)]
fn joint_tree_ui(
    ui: &mut egui::Ui,
    skel: &retarget_core::Skeleton,
    j: usize,
    depth: usize,
    slot: Slot,
    selected: Option<(Slot, usize)>,
    cmds: &mut Vec<Command>,
) {
    if depth >= MAX_TREE_DEPTH {
        let mut stack = vec![(j, depth)];
        while let Some((k, d)) = stack.pop() {
            let is_sel = selected == Some((slot, k));
            if ui.selectable_label(is_sel, format!("[depth {d}] {}", skel.name(k))).clicked() {
                cmds.push(Command::Select(Some((slot, k))));
            }
            let kids: Vec<usize> = skel.children(k).collect();
            stack.extend(kids.into_iter().rev().map(|c| (c, d + 1)));
        }
        return;
    }
    let children: Vec<usize> = skel.children(j).collect();
    let is_sel = selected == Some((slot, j));
    if children.is_empty() {
        ui.horizontal(|ui| {
            ui.add_space(18.0);
            if ui.selectable_label(is_sel, skel.name(j)).clicked() {
                cmds.push(Command::Select(Some((slot, j))));
            }
        });
        return;
    }
    let id = ui.make_persistent_id(("joint", slot.label(), j));
    let mut clicked = false;
    egui::collapsing_header::CollapsingState::load_with_default_open(ui.ctx(), id, true)
        .show_header(ui, |ui| clicked = ui.selectable_label(is_sel, skel.name(j)).clicked())
        .body(|ui| {
            for c in children {
                joint_tree_ui(ui, skel, c, depth + 1, slot, selected, cmds);
            }
        });
    if clicked {
        cmds.push(Command::Select(Some((slot, j))));
    }
}

impl eframe::App for StudioApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        let mut cmds = Vec::new();
        for f in ctx.input(|i| i.raw.dropped_files.clone()) {
            let p = f.path();
            if !p.as_os_str().is_empty() {
                self.start_load(None, p.to_path_buf());
            }
        }
        let typing = ctx.memory(|m| m.focused().is_some());
        let (undo, redo) = ctx.input(|i| {
            let z = i.modifiers.command && i.key_pressed(egui::Key::Z);
            (z && !i.modifiers.shift, (z && i.modifiers.shift) || (i.modifiers.command && i.key_pressed(egui::Key::Y)))
        });
        if !typing && undo {
            cmds.push(Command::Undo);
        }
        if !typing && redo {
            cmds.push(Command::Redo);
        }
        if ctx.input(|i| i.key_pressed(egui::Key::Space)) && !typing && self.session.duration() > 0.0 {
            cmds.push(Command::SetPlaying(!self.session.playing));
        }
        if !typing {
            let (left, right) =
                ctx.input(|i| (i.key_pressed(egui::Key::ArrowLeft), i.key_pressed(egui::Key::ArrowRight)));
            if left {
                cmds.push(Command::Step(-1));
            }
            if right {
                cmds.push(Command::Step(1));
            }
        }
        if self.session.playing {
            let d = self.session.duration();
            let speed = if self.session.speed > 0.0 { self.session.speed } else { 1.0 };
            if d > 0.0 {
                let t = self.session.time + ctx.input(|i| i.stable_dt).min(0.1) * speed;
                if self.session.no_loop && t >= d {
                    self.session.time = d;
                    self.session.playing = false;
                } else {
                    self.session.time = t % d;
                }
            }
            ctx.request_repaint();
        }
        self.poll_loads(&mut cmds);
        egui::Panel::top("top_bar").show(ui, |ui| self.top_bar(ui, &mut cmds));
        egui::Panel::bottom("status_bar").show(ui, |ui| match &self.session.status {
            Some(s) if s.is_error => {
                ui.colored_label(Color32::from_rgb(255, 110, 100), &s.text);
            }
            Some(s) => {
                ui.label(&s.text);
            }
            None => {
                ui.label("Ready");
            }
        });
        egui::Panel::bottom("timeline").show(ui, |ui| self.timeline(ui, &mut cmds));
        egui::Panel::left("side_panel")
            .default_size(340.0)
            .resizable(true)
            .show(ui, |ui| self.side_panel(ui, &mut cmds));
        egui::Panel::bottom("insight")
            .resizable(true)
            .default_size(190.0)
            .min_size(120.0)
            .show(ui, |ui| self.insight(ui, &mut cmds));
        egui::CentralPanel::default().show(ui, |ui| self.viewport(ui, frame, &mut cmds));
        self.behaviors_window(&ctx, &mut cmds);
        for c in cmds {
            self.session.apply(c);
        }
        if self.config.is_some() && self.prefs() != self.saved_prefs {
            self.save_settings();
        }
        self.export_windows(&ctx);
        self.help_window(&ctx);
        self.handle_smoke(&ctx);
    }

    fn persist_egui_memory(&self) -> bool {
        // Panel sizes and open sections persist (eframe's storage); not in screenshot runs.
        self.smoke.is_none()
    }
}

/// The studio's settings folder: `$XDG_CONFIG_HOME/retarget-studio`, else
/// `~/.config/retarget-studio`.
fn config_dir() -> Option<PathBuf> {
    let base = std::env::var_os("XDG_CONFIG_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config")))?;
    Some(base.join("retarget-studio"))
}

/// Opens the studio window; returns the process exit code.
#[must_use]
pub fn run(files: &[PathBuf], smoke: Option<&Path>) -> i32 {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("Retarget Studio")
            .with_inner_size([1280.0, 720.0])
            .with_min_inner_size([800.0, 500.0])
            .with_drag_and_drop(true),
        // Window size and position persist, except in screenshot runs, which read no layout
        // either (an empty folder of their own, removed afterwards).
        persist_window: smoke.is_none(),
        persistence_path: smoke.map(|_| std::env::temp_dir().join(format!("retarget-smoke-{}", std::process::id()))),
        ..Default::default()
    };
    let smoke_dir = options.persistence_path.clone();
    let files = files.to_vec();
    let smoke_path = smoke.map(Path::to_path_buf);
    let ok_flag: Arc<AtomicBool> = Arc::new(AtomicBool::new(smoke.is_none()));
    let ok2 = ok_flag.clone();
    let result = eframe::run_native(
        "Retarget Studio",
        options,
        Box::new(move |_cc| {
            let mut app = StudioApp::new(&files, smoke_path.as_deref());
            if smoke_path.is_none()
                && let Some(dir) = config_dir()
            {
                app.set_config_dir(dir);
            }
            if let Some(s) = &app.smoke {
                let ok = s.ok.clone();
                let ok2 = ok2.clone();
                // Mirror the smoke result into the outer flag when the screenshot completes.
                std::thread::spawn(move || {
                    for _ in 0..600 {
                        if ok.load(Ordering::SeqCst) {
                            ok2.store(true, Ordering::SeqCst);
                            return;
                        }
                        std::thread::sleep(std::time::Duration::from_millis(100));
                    }
                });
            }
            Ok(Box::new(app))
        }),
    );
    if let Some(d) = smoke_dir {
        let _ = std::fs::remove_dir_all(d);
    }
    match result {
        Ok(()) if ok_flag.load(Ordering::SeqCst) => 0,
        Ok(()) => {
            eprintln!("error: the smoke screenshot was not written");
            1
        }
        Err(e) => {
            eprintln!("error: cannot open the studio window: {e}");
            1
        }
    }
}
