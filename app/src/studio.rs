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
    Imported, Transform,
    mapping::{self, AMBIGUOUS, HUMANOID, JointMap, MappingReport},
    metrics::{self, Metrics},
    retarget::{self, RetargetOptions, Retargeter},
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
    /// The map in use.
    pub map: JointMap,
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
}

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
        self.current_clip().map_or(0.0, retarget_core::Clip::duration)
    }

    /// Opens the built-in content: the canonical character with the default behavior set as
    /// the source, the demo character as the target (what the studio shows with no file).
    pub fn open_builtin(&mut self) {
        match crate::behaviors::load_set(None) {
            Ok(set) => {
                let clips: Vec<retarget_core::Clip> = set.clips.iter().map(|c| c.clip().clone()).collect();
                let n = clips.len();
                let imported = Imported::from_motion(retarget_core::canonical::skeleton(), clips);
                self.set_doc(Slot::Source, PathBuf::from("Built-in: default behavior set"), imported);
                self.status = Some(Status {
                    text: format!("Built-in default behavior set: {n} clips on the canonical character"),
                    is_error: false,
                });
            }
            Err(e) => self.status = Some(Status { text: e, is_error: true }),
        }
        match retarget_core::demo::character() {
            Ok(imported) => {
                self.set_doc(Slot::Target, PathBuf::from("Built-in: demo character"), imported);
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

    fn set_doc(&mut self, slot: Slot, path: PathBuf, imported: Imported) {
        let report = mapping::auto_map_imported(&imported);
        let map = JointMap::from_report(&report);
        let doc = Document { path, imported, report, map };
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
    }

    /// Applies a command. A file that fails to load leaves the session untouched.
    pub fn apply(&mut self, cmd: Command) {
        match cmd {
            Command::Open(path) => {
                let slot = if self.source.is_none() { Slot::Source } else { Slot::Target };
                self.apply(Command::OpenInto(slot, path));
            }
            Command::OpenInto(slot, path) => match load::load_path(&path, &LoadOptions::default()) {
                Ok(imported) => {
                    let (joints, clips) = (imported.skeleton.len(), imported.clips.len());
                    let shown = path.display().to_string();
                    self.set_doc(slot, path, imported);
                    let human = match self.doc(slot) {
                        Some(d) if d.report.humanoid => format!("{} ambiguous bones", d.report.ambiguous().len()),
                        _ => "not a humanoid".to_string(),
                    };
                    self.status = Some(Status {
                        text: format!(
                            "Opened {shown} as {} — {joints} joints, {clips} clips, {human}",
                            slot.label().to_lowercase()
                        ),
                        is_error: false,
                    });
                }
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
            Command::SelectClip(i) => {
                if self.source.as_ref().is_some_and(|d| i < d.imported.clips.len()) && i != self.clip {
                    self.clip = i;
                    self.time = 0.0;
                    self.rebuild_preview();
                }
            }
        }
    }

    fn rebuild_preview(&mut self) {
        self.preview = None;
        let (Some(src), Some(tgt)) = (&self.source, &self.target) else { return };
        let Some(clip) = src.imported.clips.get(self.clip) else { return };
        if !(src.report.humanoid && tgt.report.humanoid) {
            return;
        }
        let rt = match Retargeter::new(
            (&src.imported.skeleton, &src.imported.frame, &src.map),
            (&tgt.imported.skeleton, &tgt.imported.frame, &tgt.map),
            RetargetOptions::default(),
        ) {
            Ok(r) => r,
            Err(e) => {
                self.status = Some(Status { text: format!("Cannot retarget: {e}"), is_error: true });
                return;
            }
        };
        let (s, t) = (&src.imported.skeleton, &tgt.imported.skeleton);
        let poses = retarget::bake_poses(&rt, s, clip, t, &src.map, &tgt.map);
        let m = metrics::evaluate(&rt, s, clip, &src.map, t, &poses, &tgt.map);
        let feet: Vec<usize> =
            ["leftFoot", "rightFoot"].iter().filter_map(|b| mapping::bone(b).and_then(|b| tgt.map.get(b))).collect();
        let world: Vec<Vec<Vec3>> = poses.iter().map(|p| world_positions(&tgt.imported, p)).collect();
        let foot_paths = feet.iter().map(|&f| world.iter().map(|p| p[f]).collect()).collect();
        self.preview = Some(Preview { poses, period: clip.frame_period(), metrics: m, foot_paths });
    }
}

/// Screenshot-and-quit mode for CI (`--smoke out.png`).
struct Smoke {
    path: PathBuf,
    frames: u32,
    requested: bool,
    done: Arc<AtomicBool>,
    ok: Arc<AtomicBool>,
}

/// The viewport texture and the renderer drawing into it.
struct GpuView {
    ctx: RenderContext,
    target: Option<(wgpu::Texture, wgpu::TextureView, egui::TextureId, [u32; 2])>,
}

/// The eframe application.
pub struct StudioApp {
    /// The user's work.
    pub session: Session,
    smoke: Option<Smoke>,
    camera: OrbitCamera,
    zoom: f32,
    gpu: Option<GpuView>,
}

const COL_JOINT: [f32; 4] = [0.86, 0.88, 0.92, 1.0];
const COL_MAPPED: [f32; 4] = [0.45, 0.75, 1.0, 1.0];
const COL_AMBIGUOUS: [f32; 4] = [1.0, 0.6, 0.2, 1.0];
const COL_SELECTED: [f32; 4] = [1.0, 0.85, 0.25, 1.0];
const COL_PATH: [f32; 4] = [0.35, 0.85, 0.5, 1.0];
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
            gpu: None,
        }
    }

    fn top_bar(&self, ui: &mut egui::Ui, cmds: &mut Vec<Command>) {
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
                    cmds.push(Command::OpenInto(slot, p));
                }
            }
            ui.separator();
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
    }

    fn side_panel(&self, ui: &mut egui::Ui, cmds: &mut Vec<Command>) {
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
        egui::Grid::new("file_facts").num_columns(2).striped(true).show(ui, |ui| {
            let rows = [
                ("Format", format!("{:?}", im.format)),
                ("Joints", im.skeleton.len().to_string()),
                ("Units", format!("{} ({:.2} m tall)", f.unit, f.height * f.metres_per_unit)),
                ("Up / forward", format!("{} / {}", f.up.label(), f.forward.label())),
                ("Rest pose", crate::cli::rest_pose_of(im).kind.label().to_string()),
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
        ui.separator();
        egui::ScrollArea::vertical().id_salt("side_scroll").auto_shrink([false, false]).show(ui, |ui| {
            egui::CollapsingHeader::new("Joint map").id_salt(("map", slot.label())).default_open(true).show(ui, |ui| {
                map_table_ui(ui, doc, slot, self.session.selected, cmds);
            });
            egui::CollapsingHeader::new("Joints").id_salt(("joints", slot.label())).default_open(false).show(
                ui,
                |ui| {
                    joint_tree_ui(ui, &im.skeleton, 0, slot, self.session.selected, cmds);
                },
            );
        });
    }

    fn timeline(&self, ui: &mut egui::Ui, cmds: &mut Vec<Command>) {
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
            let label = if self.session.playing { "Pause" } else { "Play" };
            if ui.add_enabled(duration > 0.0, egui::Button::new(label)).clicked() {
                cmds.push(Command::SetPlaying(!self.session.playing));
            }
            let mut t = self.session.time;
            let slider = egui::Slider::new(&mut t, 0.0..=duration.max(1e-3)).text("Time (s)").max_decimals(2);
            if ui.add_enabled(duration > 0.0, slider).changed() {
                cmds.push(Command::SetTime(t));
            }
            if let Some(p) = &self.session.preview {
                ui.separator();
                let m = &p.metrics;
                ui.label(format!(
                    "Foot slide {:.3} (source {:.3}) · arm error {:.1}° · below floor {:.1}%",
                    m.foot_slide,
                    m.source_foot_slide,
                    m.arm_direction_error_deg,
                    m.below_floor * 100.0
                ));
            }
        });
    }

    /// The scenes (one per filled slot) at the current time, with views fitted into `rect`.
    fn scenes(&self, rect: egui::Rect, ppp: f32) -> Vec<(Slot, Scene, View, Vec<Vec3>)> {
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
            let pose: Vec<Transform> = match (slot, &self.session.preview) {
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
                    match doc.report.bones.iter().find(|g| g.joint == Some(j)) {
                        Some(g) if g.confidence < AMBIGUOUS => COL_AMBIGUOUS,
                        Some(_) => COL_MAPPED,
                        None => COL_JOINT,
                    }
                })
                .collect();
            let floor = p.iter().map(|x| x.y).fold(f32::INFINITY, f32::min);
            let center = p.iter().copied().sum::<Vec3>() / p.len().max(1) as f32;
            let mut scene = Scene::default();
            scene.add_grid(Vec3::new(center.x, floor, center.z), 2.0, 0.25, floor, COL_GRID);
            if let (Slot::Target, Some(prev)) = (slot, &self.session.preview) {
                for path in &prev.foot_paths {
                    scene.add_polyline(path, 2.0, COL_PATH);
                }
            }
            let style = SkeletonStyle { joint_colors: Some(colors), ..Default::default() };
            scene.add_skeleton(&p, im.skeleton.parents(), &style);
            let mut camera = self.camera;
            camera.frame_all(&p);
            camera.distance *= self.zoom;
            let x0 = (w as f32 * i as f32 / n) as u32;
            let x1 = (w as f32 * (i + 1) as f32 / n) as u32;
            let view = View { camera, rect: [x0, 0, x1 - x0, h.max(1)] };
            out.push((slot, scene, view, p));
        }
        out
    }

    fn viewport(&mut self, ui: &mut egui::Ui, frame: &eframe::Frame, cmds: &mut Vec<Command>) {
        let (rect, response) = ui.allocate_exact_size(ui.available_size(), egui::Sense::click_and_drag());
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
        // Camera input: drag orbits, scroll zooms (both views together).
        if response.dragged() {
            let d = response.drag_delta();
            self.camera.orbit(glam::Vec2::new(d.x, d.y), 0.01);
        }
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if response.hovered() && scroll != 0.0 {
            self.zoom = (self.zoom * (-scroll * 0.002).exp()).clamp(0.2, 5.0);
        }
        let ppp = ui.ctx().pixels_per_point();
        let scenes = self.scenes(rect, ppp);
        // Click: pick the joint under the cursor in the view it lands in.
        if response.clicked()
            && let Some(pos) = response.interact_pointer_pos()
        {
            let px = glam::Vec2::new((pos.x - rect.left()) * ppp, (pos.y - rect.top()) * ppp);
            let hit = scenes.iter().find_map(|(slot, _, view, p)| {
                let [x, _, w, _] = view.rect;
                (px.x >= x as f32 && px.x < (x + w) as f32)
                    .then(|| retarget_renderer::pick(view, p, px, 8.0 * ppp).map(|j| (*slot, j)))
                    .flatten()
            });
            cmds.push(Command::Select(hit));
        }
        let drawn = self.draw_gpu(frame, &scenes, rect, ppp, &painter);
        if !drawn {
            draw_with_painter(&painter, rect, ppp, &scenes);
        }
        // Labels over the views.
        for (slot, _, view, p) in &scenes {
            let x = rect.left() + view.rect[0] as f32 / ppp + 10.0;
            painter.text(
                Pos2::new(x, rect.top() + 8.0),
                egui::Align2::LEFT_TOP,
                slot.label(),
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
        scenes: &[(Slot, Scene, View, Vec<Vec3>)],
        rect: egui::Rect,
        ppp: f32,
        painter: &egui::Painter,
    ) -> bool {
        let Some(rs) = frame.wgpu_render_state() else { return false };
        let gpu = self.gpu.get_or_insert_with(|| GpuView {
            ctx: RenderContext::new(
                rs.device.clone(),
                rs.queue.clone(),
                format!("{:?}", rs.adapter.get_info().backend),
            ),
            target: None,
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
        let Some((_, view, id, _)) = &gpu.target else { return false };
        let list: Vec<(&Scene, View)> = scenes.iter().map(|(_, s, v, _)| (s, *v)).collect();
        let mut encoder =
            rs.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("studio_viewport") });
        gpu.ctx.draw(&mut encoder, view, &list, Some(BACKGROUND));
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
                let saved = image::RgbaImage::from_raw(w as u32, h as u32, img.as_raw().to_vec())
                    .is_some_and(|buf| buf.save(&path).is_ok());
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
fn draw_with_painter(painter: &egui::Painter, rect: egui::Rect, ppp: f32, scenes: &[(Slot, Scene, View, Vec<Vec3>)]) {
    let to_screen =
        |v: &View, p: Vec3| v.project(p).map(|q| Pos2::new(rect.left() + q.x / ppp, rect.top() + q.y / ppp));
    for (_, scene, view, _) in scenes {
        let clip = egui::Rect::from_min_size(
            Pos2::new(rect.left() + view.rect[0] as f32 / ppp, rect.top()),
            Vec2::new(view.rect[2] as f32 / ppp, rect.height()),
        );
        let p = painter.with_clip_rect(clip);
        for s in &scene.segments {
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

fn map_table_ui(
    ui: &mut egui::Ui,
    doc: &Document,
    slot: Slot,
    selected: Option<(Slot, usize)>,
    cmds: &mut Vec<Command>,
) {
    let s = &doc.imported.skeleton;
    egui::Grid::new(("map_table", slot.label())).num_columns(3).striped(true).show(ui, |ui| {
        for g in &doc.report.bones {
            let def = &HUMANOID[g.bone];
            if g.joint.is_none() && !def.required {
                continue;
            }
            let (text, color) = match g.joint {
                None => ("missing".to_string(), Color32::from_rgb(255, 110, 100)),
                Some(j) if g.confidence < AMBIGUOUS => (s.name(j).to_string(), Color32::from_rgb(255, 170, 80)),
                Some(j) => (s.name(j).to_string(), ui.visuals().text_color()),
            };
            ui.label(egui::RichText::new(def.name).color(color)).on_hover_text(&g.reason);
            let is_sel = g.joint.is_some() && selected == g.joint.map(|j| (slot, j));
            if ui.selectable_label(is_sel, egui::RichText::new(&text).color(color)).on_hover_text(&g.reason).clicked() {
                cmds.push(Command::Select(g.joint.map(|j| (slot, j))));
            }
            let runner = g.runner_up.map_or(String::new(), |r| format!("runner-up: {}", s.name(r)));
            ui.add(
                egui::ProgressBar::new(g.confidence).desired_width(60.0).text(format!("{:.0}%", g.confidence * 100.0)),
            )
            .on_hover_text(runner);
            ui.end_row();
        }
    });
}

fn joint_tree_ui(
    ui: &mut egui::Ui,
    skel: &retarget_core::Skeleton,
    j: usize,
    slot: Slot,
    selected: Option<(Slot, usize)>,
    cmds: &mut Vec<Command>,
) {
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
                joint_tree_ui(ui, skel, c, slot, selected, cmds);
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
                cmds.push(Command::Open(p.to_path_buf()));
            }
        }
        if ctx.input(|i| i.key_pressed(egui::Key::Space)) && self.session.duration() > 0.0 {
            cmds.push(Command::SetPlaying(!self.session.playing));
        }
        if self.session.playing {
            let d = self.session.duration();
            if d > 0.0 {
                self.session.time = (self.session.time + ctx.input(|i| i.stable_dt).min(0.1)) % d;
            }
            ctx.request_repaint();
        }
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
        egui::CentralPanel::default().show(ui, |ui| self.viewport(ui, frame, &mut cmds));
        for c in cmds {
            self.session.apply(c);
        }
        self.handle_smoke(&ctx);
    }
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
        ..Default::default()
    };
    let files = files.to_vec();
    let smoke_path = smoke.map(Path::to_path_buf);
    let ok_flag: Arc<AtomicBool> = Arc::new(AtomicBool::new(smoke.is_none()));
    let ok2 = ok_flag.clone();
    let result = eframe::run_native(
        "Retarget Studio",
        options,
        Box::new(move |_cc| {
            let app = StudioApp::new(&files, smoke_path.as_deref());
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
