//! The top bar (open, recent files, loading state, export, the behaviors and help toggles) and
//! the keyboard-and-mouse help window it opens.

use std::path::PathBuf;

use super::{Command, Slot, StudioApp};

impl StudioApp {
    /// The top bar: open (by dialog or from the recent files), the loading state, export, the
    /// behaviors and help toggles, and the names of the open files.
    pub(super) fn top_bar(&mut self, ui: &mut egui::Ui, cmds: &mut Vec<Command>) {
        let mut export_request = None;
        let mut open_request: Option<(Slot, PathBuf)> = None;
        let mut library_request: Option<PathBuf> = None;
        ui.horizontal(|ui| {
            ui.heading("Retarget Studio");
            ui.separator();
            for slot in [Slot::Source, Slot::Target] {
                let label = format!("Open {}…", slot.label().to_lowercase());
                if ui.button(label).on_hover_text("BVH, glTF, GLB, VRM, VRMA or FBX").clicked()
                    && let Some(p) = rfd::FileDialog::new()
                        .add_filter("Characters and motion", &["bvh", "gltf", "glb", "vrm", "vrma", "fbx"])
                        .pick_file()
                {
                    open_request = Some((slot, p));
                }
            }
            if ui
                .button("Open library…")
                .on_hover_text(
                    "A folder of motion files (BVH, FBX, GLB, glTF, VRMA): every clip measured on the target",
                )
                .clicked()
                && let Some(dir) = rfd::FileDialog::new().pick_folder()
            {
                library_request = Some(dir);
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
                .on_hover_text("The current clip on the target, as BVH, GLB or VRM Animation (.vrma)")
                .clicked()
                && let Some(p) = rfd::FileDialog::new()
                    .add_filter("BVH", &["bvh"])
                    .add_filter("GLB", &["glb"])
                    .add_filter("VRM Animation", &["vrma"])
                    .set_file_name(format!(
                        "{}.bvh",
                        crate::behaviors::file_stem(self.session.current_clip().map_or("clip", |c| c.name()))
                    ))
                    .save_file()
            {
                let ext = p.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
                let format = match ext.as_deref() {
                    Some("glb") => crate::behaviors::ExportFormat::Glb,
                    Some("vrma") => crate::behaviors::ExportFormat::Vrma,
                    _ => crate::behaviors::ExportFormat::Bvh,
                };
                export_request = Some((vec![self.session.clip], format, p));
            }
            let clips = self.session.source.as_ref().map_or(0, |d| d.imported.clips.len());
            let mut chosen = None;
            ui.add_enabled_ui(can_export && clips > 1, |ui| {
                ui.menu_button("Export all…", |ui| {
                    for (label, kind) in super::library_panel::EXPORT_CHOICES {
                        if ui.button(label).clicked() {
                            chosen = Some(kind);
                            ui.close();
                        }
                    }
                })
                .response
                .on_hover_text("Every clip of the source onto the target");
            });
            match chosen.and_then(super::library_panel::LibraryExport::ask) {
                Some((super::library_panel::LibraryExport::Files(format), dir)) => {
                    export_request = Some(((0..clips).collect(), format, dir));
                }
                Some((super::library_panel::LibraryExport::OneGlb, p)) => {
                    self.start_one_glb_export((0..clips).collect(), p);
                }
                None => {}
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
        if let Some(dir) = library_request {
            self.open_library(dir);
        }
        if let Some((slot, p)) = open_request {
            self.start_load(Some(slot), p);
        }
        let _ = cmds;
    }

    /// The keyboard-and-mouse help window.
    pub(super) fn help_window(&mut self, ctx: &egui::Context) {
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
}
