//! The studio window (eframe, wgpu backend).
//!
//! Two slots, a source (the motion) and a target (the character that receives it), each mapped
//! to the canonical humanoid when opened. With both, the retarget is baked (foot plants on) and
//! plays beside the source, with the target's foot paths overlaid. The viewport is drawn by the
//! wgpu renderer into a texture that egui shows; without a wgpu device (UI tests) the same scene
//! is drawn with egui's painter. State changes only in [`Session::apply`]; panels emit
//! [`Command`]s.
//!
//! Where things live: `session` holds the model and its commands (no egui); `viewport` turns
//! scenes into draw data and handles the camera and picking; one file per panel (`top_bar`,
//! `side_panel`, `map_table`, `body`, `insight`, `timeline`, `behaviors`, `export`,
//! `library_panel`); `loading` reads files in the background, `library_jobs` a library folder
//! and its clips' qualities; `prefs` keeps the settings; `smoke` takes the CI screenshot.
//! This file holds the eframe app that lays them out.

use std::{
    path::{Path, PathBuf},
    sync::{
        Arc,
        atomic::{AtomicBool, Ordering},
    },
};

use egui::Color32;
use glam::Vec3;
use retarget_renderer::{OrbitCamera, View};

mod behaviors;
mod body;
mod export;
mod face_table;
mod insight;
mod library_jobs;
mod library_panel;
mod loading;
mod map_table;
mod prefs;
mod session;
mod side_panel;
mod smoke;
mod timeline;
mod top_bar;
mod viewport;
mod voice;

pub use prefs::Prefs;
pub use session::{
    CATEGORIES, Command, DEFAULT_BML, Document, Library, LibraryFile, LibraryRow, LibrarySort, Loaded, MapEdit,
    PREVIEW_FRAMES, Performance, Preview, Quality, Session, Slot, Status, category_label, scene_objects, sidecar_path,
};

use export::ExportJob;
use loading::PendingLoad;
use map_table::MapView;
use prefs::config_dir;
use smoke::Smoke;
use viewport::GpuView;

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
    /// A library folder being read in the background.
    library_load: Option<library_jobs::LibraryLoad>,
    /// Library qualities being measured in the background.
    quality_job: Option<library_jobs::QualityJob>,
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
    /// The studio's own time per frame on the CPU (building the UI and the draw data), ms,
    /// smoothed over about 30 frames; shown in the status bar.
    pub frame_ms: f32,
    /// The GPU's time per frame for the viewport, ms (smoothed), where the device can time it.
    pub gpu_ms: Option<f32>,
    /// A performance's voice on the sound device.
    pub voice: voice::VoiceOut,
}

impl StudioApp {
    /// Creates the app and opens `files` (source, then target).
    #[must_use]
    pub fn new(files: &[PathBuf], smoke: Option<&Path>) -> Self {
        let mut session = Session::default();
        if files.is_empty() {
            session.open_builtin();
        }
        // A folder is a library (its clips are sources); a file after it is the target.
        let mut library = None;
        for f in files.iter().take(2) {
            if f.is_dir() {
                library = Some(f.clone());
            } else if library.is_some() {
                session.apply(Command::OpenInto(Slot::Target, f.clone()));
            } else {
                session.apply(Command::Open(f.clone()));
            }
        }
        let mut app = Self {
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
            library_load: None,
            quality_job: None,
            recent: Vec::new(),
            config: None,
            saved_prefs: Prefs::default(),
            show_help: false,
            show_behaviors: false,
            bml_text: DEFAULT_BML.to_string(),
            dragging_object: None,
            last_views: Vec::new(),
            export_summary: None,
            frame_ms: 0.0,
            gpu_ms: None,
            voice: voice::VoiceOut::default(),
        };
        if let Some(dir) = library {
            app.open_library(dir);
        }
        app
    }
}

impl eframe::App for StudioApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let started = std::time::Instant::now();
        let ctx = ui.ctx().clone();
        let mut cmds = Vec::new();
        for f in ctx.input(|i| i.raw.dropped_files.clone()) {
            let p = f.path();
            if p.is_dir() {
                self.open_library(p.to_path_buf());
            } else if !p.as_os_str().is_empty() {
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
        if !typing && self.session.library_shown {
            let (up, down) = ctx.input(|i| (i.key_pressed(egui::Key::ArrowUp), i.key_pressed(egui::Key::ArrowDown)));
            if up {
                cmds.push(Command::StepRow(-1));
            }
            if down {
                cmds.push(Command::StepRow(1));
            }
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
            self.session.apply(Command::Advance(ctx.input(|i| i.stable_dt).min(0.1)));
            ctx.request_repaint();
        }
        self.poll_loads(&mut cmds);
        self.poll_library(&mut cmds);
        if self.library_loading() || self.measuring() {
            ctx.request_repaint_after(std::time::Duration::from_millis(50));
        }
        egui::Panel::top("top_bar").show(ui, |ui| self.top_bar(ui, &mut cmds));
        let (frame_ms, gpu_ms) = (self.frame_ms, self.gpu_ms);
        egui::Panel::bottom("status_bar").show(ui, |ui| {
            ui.horizontal(|ui| {
                // The frame times on the right, the message in what is left.
                ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                    let gpu = gpu_ms.map_or_else(|| "GPU –".to_string(), |g| format!("GPU {g:.1} ms"));
                    ui.label(egui::RichText::new(format!("CPU {frame_ms:.1} ms · {gpu}")).small().weak().monospace())
                        .on_hover_text(
                            "Time per frame, smoothed: the studio's CPU time (UI and draw data) and the GPU's time drawing the viewport (timestamp queries; – where the device has none)",
                        );
                    ui.with_layout(egui::Layout::left_to_right(egui::Align::Center), |ui| match &self.session.status {
                        Some(s) if s.is_error => {
                            ui.add(
                                egui::Label::new(egui::RichText::new(&s.text).color(Color32::from_rgb(255, 110, 100)))
                                    .truncate(),
                            );
                        }
                        Some(s) => {
                            ui.add(egui::Label::new(&s.text).truncate());
                        }
                        None => {
                            ui.label("Ready");
                        }
                    });
                });
            });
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
        self.sync_voice();
        if self.config.is_some() && self.prefs() != self.saved_prefs {
            self.save_settings();
        }
        self.export_windows(&ctx);
        self.help_window(&ctx);
        self.handle_smoke(&ctx);
        let ms = started.elapsed().as_secs_f32() * 1000.0;
        self.frame_ms = if self.frame_ms > 0.0 { self.frame_ms + (ms - self.frame_ms) / 30.0 } else { ms };
    }

    fn persist_egui_memory(&self) -> bool {
        // Panel sizes and open sections persist (eframe's storage); not in screenshot runs.
        self.smoke.is_none()
    }
}

/// `setup` with the device asking for timestamp queries where the adapter has them, so the
/// status bar can show the GPU's time per frame.
#[must_use]
pub fn with_gpu_timing(setup: egui_wgpu::WgpuSetup) -> egui_wgpu::WgpuSetup {
    match setup {
        egui_wgpu::WgpuSetup::CreateNew(mut create) => {
            let base = Arc::clone(&create.device_descriptor);
            create.device_descriptor = Arc::new(move |adapter| {
                let mut d = base(adapter);
                d.required_features |= adapter.features() & retarget_renderer::TIMER_FEATURES;
                d
            });
            egui_wgpu::WgpuSetup::CreateNew(create)
        }
        other => other,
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
        // Window size and position persist, except in screenshot runs, which read no layout
        // either (an empty folder of their own, removed afterwards).
        persist_window: smoke.is_none(),
        persistence_path: smoke.map(|_| std::env::temp_dir().join(format!("retarget-smoke-{}", std::process::id()))),
        ..Default::default()
    };
    let mut options = options;
    options.wgpu_options.wgpu_setup = with_gpu_timing(options.wgpu_options.wgpu_setup.clone());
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
