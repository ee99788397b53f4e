//! The studio window (eframe, wgpu backend).
//!
//! State changes only in [`Session::apply`]; panels emit [`Command`]s. This first shell shows the
//! joint tree and file facts of an opened file and a front view of its skeleton drawn with egui's
//! painter; the wgpu viewport replaces that view in the renderer issue.

use std::{
    path::{Path, PathBuf},
    sync::{
        Arc,
        atomic::{AtomicBool, Ordering},
    },
};

use egui::{Color32, Pos2, Stroke, Vec2};
use retarget_core::{Imported, math::Transform};

use crate::load::{self, LoadOptions};

/// A loaded file.
pub struct Document {
    /// Where it came from.
    pub path: PathBuf,
    /// What was read.
    pub imported: Imported,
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
    /// The open file, if any.
    pub document: Option<Document>,
    /// Selected joint of the open file.
    pub selected: Option<usize>,
    /// Last message.
    pub status: Option<Status>,
    /// Play the first clip in the view.
    pub playing: bool,
    /// Playback time, seconds.
    pub time: f32,
}

/// Something the UI asks for.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    /// Load a file (replacing the open one only if it loads).
    Open(PathBuf),
    /// Select a joint (or clear the selection).
    Select(Option<usize>),
    /// Start or stop playback.
    SetPlaying(bool),
}

impl Session {
    /// Applies a command. A file that fails to load leaves the current document untouched.
    pub fn apply(&mut self, cmd: Command) {
        match cmd {
            Command::Open(path) => match load::load_path(&path, &LoadOptions::default()) {
                Ok(imported) => {
                    let warnings = imported.warnings.len();
                    self.status = Some(Status {
                        text: format!(
                            "Opened {} — {} joints, {} clips{}",
                            path.display(),
                            imported.skeleton.len(),
                            imported.clips.len(),
                            if warnings > 0 { format!(", {warnings} warnings") } else { String::new() }
                        ),
                        is_error: false,
                    });
                    self.document = Some(Document { path, imported });
                    self.selected = None;
                    self.time = 0.0;
                    self.playing = self.document.as_ref().is_some_and(|d| !d.imported.clips.is_empty());
                }
                Err(e) => self.status = Some(Status { text: format!("Could not open {e}"), is_error: true }),
            },
            Command::Select(j) => self.selected = j,
            Command::SetPlaying(p) => self.playing = p,
        }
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

/// The eframe application.
pub struct StudioApp {
    /// The user's work.
    pub session: Session,
    smoke: Option<Smoke>,
    pose: Vec<Transform>,
    model: Vec<glam::Mat4>,
}

impl StudioApp {
    /// Creates the app and opens `files` (the first that loads).
    #[must_use]
    pub fn new(files: &[PathBuf], smoke: Option<&Path>) -> Self {
        let mut session = Session::default();
        for f in files {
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
            pose: Vec::new(),
            model: Vec::new(),
        }
    }

    fn top_bar(&self, ui: &mut egui::Ui, cmds: &mut Vec<Command>) {
        ui.horizontal(|ui| {
            ui.heading("Retarget Studio");
            ui.separator();
            if ui.button("Open…").on_hover_text("Open a BVH, glTF, GLB, VRM or VRMA file").clicked()
                && let Some(p) = rfd::FileDialog::new()
                    .add_filter("Characters and motion", &["bvh", "gltf", "glb", "vrm", "vrma"])
                    .pick_file()
            {
                cmds.push(Command::Open(p));
            }
            if let Some(d) = &self.session.document {
                ui.separator();
                ui.label(
                    d.path
                        .file_name()
                        .map_or_else(|| d.path.display().to_string(), |n| n.to_string_lossy().into_owned()),
                );
                if !d.imported.clips.is_empty() {
                    let label = if self.session.playing { "Pause" } else { "Play" };
                    if ui.button(label).clicked() {
                        cmds.push(Command::SetPlaying(!self.session.playing));
                    }
                }
            }
        });
    }

    fn side_panel(&self, ui: &mut egui::Ui, cmds: &mut Vec<Command>) {
        let Some(doc) = &self.session.document else {
            ui.add_space(8.0);
            ui.label("No file open.");
            ui.label("Drop a BVH, glTF, GLB, VRM or VRMA file here, use Open…, or pass a file on the command line.");
            return;
        };
        let im = &doc.imported;
        let f = &im.frame;
        egui::Grid::new("file_facts").num_columns(2).striped(true).show(ui, |ui| {
            let rows = [
                ("Format", format!("{:?}", im.format)),
                ("Joints", im.skeleton.len().to_string()),
                ("Units", format!("{} ({:.2} m tall)", f.unit, f.height * f.metres_per_unit)),
                ("Up / forward", format!("{} / {}", f.up.label(), f.forward.label())),
                ("Rest pose", crate::cli::rest_pose_of(im).kind.label().to_string()),
                ("Skins / meshes", format!("{} / {}", im.skins.len(), im.meshes.len())),
                ("Clips", im.clips.len().to_string()),
                ("Warnings", im.warnings.len().to_string()),
            ];
            for (k, v) in rows {
                ui.label(k);
                ui.label(v);
                ui.end_row();
            }
        });
        ui.separator();
        ui.strong("Joints");
        egui::ScrollArea::vertical().auto_shrink([false, false]).show(ui, |ui| {
            joint_tree_ui(ui, &im.skeleton, 0, self.session.selected, cmds);
        });
    }

    fn viewport(&mut self, ui: &mut egui::Ui, cmds: &mut Vec<Command>) {
        let (rect, response) = ui.allocate_exact_size(ui.available_size(), egui::Sense::click());
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 0.0, Color32::from_rgb(38, 40, 46));
        let Some(doc) = &self.session.document else {
            painter.text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "Open or drop a character or motion file",
                egui::FontId::proportional(18.0),
                Color32::from_gray(170),
            );
            return;
        };
        let im = &doc.imported;
        let skel = &im.skeleton;
        self.pose.clear();
        self.pose.extend_from_slice(skel.rest_local());
        if let Some(clip) = im.clips.first() {
            let t = if clip.duration() > 0.0 { self.session.time % clip.duration() } else { 0.0 };
            clip.sample(skel, t, &mut self.pose);
        }
        self.model.resize(skel.len(), glam::Mat4::IDENTITY);
        retarget_core::pose::local_to_model(skel, &self.pose, &mut self.model);
        // Front view: lateral axis to the right, up axis up.
        let up = im.frame.up.vector();
        let fwd = im.frame.forward.vector();
        let right = fwd.cross(up).normalize_or_zero();
        let right = if right == glam::Vec3::ZERO { up.any_orthonormal_vector() } else { right };
        let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
        let rest = skel.rest_positions();
        for p in &rest {
            let q = Vec2::new(p.dot(-right), p.dot(up));
            lo = lo.min(q);
            hi = hi.max(q);
        }
        let size = (hi - lo).max(Vec2::splat(1e-6));
        let scale = (rect.width() / size.x).min(rect.height() / size.y) * 0.8;
        let center = (lo + hi) * 0.5;
        let root_shift = {
            let r = self.model[0].w_axis.truncate() - rest[0];
            Vec2::new(r.dot(-right), 0.0)
        };
        let to_screen = |p: glam::Vec3| -> Pos2 {
            let q = Vec2::new(p.dot(-right), p.dot(up)) - root_shift;
            rect.center() + egui::vec2((q.x - center.x) * scale, -(q.y - center.y) * scale)
        };
        // Ground line.
        let ground = rect.center().y + (center.y - lo.y) * scale;
        painter.line_segment(
            [Pos2::new(rect.left() + 20.0, ground), Pos2::new(rect.right() - 20.0, ground)],
            Stroke::new(1.0, Color32::from_gray(80)),
        );
        let mut hovered = None;
        let pointer = response.hover_pos();
        for j in 0..skel.len() {
            let p = to_screen(self.model[j].w_axis.truncate());
            if let Some(par) = skel.parent(j) {
                let q = to_screen(self.model[par].w_axis.truncate());
                painter.line_segment([q, p], Stroke::new(3.0, Color32::from_rgb(120, 170, 230)));
            }
            if pointer.is_some_and(|m| m.distance(p) < 6.0) {
                hovered = Some(j);
            }
        }
        for j in 0..skel.len() {
            let p = to_screen(self.model[j].w_axis.truncate());
            let sel = self.session.selected == Some(j);
            let color = if sel { Color32::from_rgb(255, 200, 60) } else { Color32::from_rgb(220, 225, 235) };
            painter.circle_filled(p, if sel { 6.0 } else { 3.0 }, color);
        }
        if let Some(j) = self.session.selected {
            let p = to_screen(self.model[j].w_axis.truncate());
            painter.text(
                p + egui::vec2(8.0, -8.0),
                egui::Align2::LEFT_BOTTOM,
                skel.name(j),
                egui::FontId::proportional(14.0),
                Color32::WHITE,
            );
        }
        painter.text(
            rect.left_top() + egui::vec2(10.0, 10.0),
            egui::Align2::LEFT_TOP,
            "Front view (preview)",
            egui::FontId::proportional(13.0),
            Color32::from_gray(160),
        );
        if response.clicked() {
            cmds.push(Command::Select(hovered));
        }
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
            let path = s.path.clone();
            let done = s.done.clone();
            let ok = s.ok.clone();
            let ctx2 = ctx.clone();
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

fn joint_tree_ui(
    ui: &mut egui::Ui,
    skel: &retarget_core::Skeleton,
    j: usize,
    selected: Option<usize>,
    cmds: &mut Vec<Command>,
) {
    let children: Vec<usize> = skel.children(j).collect();
    if children.is_empty() {
        ui.horizontal(|ui| {
            ui.add_space(18.0);
            if ui.selectable_label(selected == Some(j), skel.name(j)).clicked() {
                cmds.push(Command::Select(Some(j)));
            }
        });
        return;
    }
    let id = ui.make_persistent_id(("joint", j));
    let mut clicked = false;
    egui::collapsing_header::CollapsingState::load_with_default_open(ui.ctx(), id, true)
        .show_header(ui, |ui| clicked = ui.selectable_label(selected == Some(j), skel.name(j)).clicked())
        .body(|ui| {
            for c in children {
                joint_tree_ui(ui, skel, c, selected, cmds);
            }
        });
    if clicked {
        cmds.push(Command::Select(Some(j)));
    }
}

impl eframe::App for StudioApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        let mut cmds = Vec::new();
        for f in ctx.input(|i| i.raw.dropped_files.clone()) {
            let p = f.path();
            if !p.as_os_str().is_empty() {
                cmds.push(Command::Open(p.to_path_buf()));
            }
        }
        if self.session.playing {
            self.session.time += ctx.input(|i| i.stable_dt).min(0.1);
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
        egui::Panel::left("skeleton_panel")
            .default_size(300.0)
            .resizable(true)
            .show(ui, |ui| self.side_panel(ui, &mut cmds));
        egui::CentralPanel::default().show(ui, |ui| self.viewport(ui, &mut cmds));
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
