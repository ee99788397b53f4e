//! The library panel: the folder's clips grouped by category, searched and sorted, each as a
//! compact row with its quality on the target (a pass, warn or fail mark against the project's
//! bars, foot slide, jerk and arm error; every measure on hover); the files skipped and why;
//! loading progress with Cancel; saving the library as a manifest and exporting all of it.

use egui::{Color32, RichText};
use retarget_core::metrics::Grade;

use super::{CATEGORIES, Command, LibraryRow, LibrarySort, StudioApp, category_label};

/// The colour of a grade's mark.
fn grade_colour(g: Grade) -> Color32 {
    match g {
        Grade::Pass => Color32::from_rgb(110, 210, 130),
        Grade::Warn => Color32::from_rgb(240, 190, 80),
        Grade::Fail => Color32::from_rgb(255, 110, 100),
    }
}

/// A grade as the mark's hover text and accessibility label say it.
fn grade_word(g: Grade) -> &'static str {
    match g {
        Grade::Pass => "pass",
        Grade::Warn => "warn",
        Grade::Fail => "fail",
    }
}

impl StudioApp {
    /// The library panel (in the side panel, under its Library tab).
    pub(super) fn library_panel(&mut self, ui: &mut egui::Ui, cmds: &mut Vec<Command>) {
        let Some(lib) = &self.session.library else { return };
        let name =
            lib.root.file_name().map_or_else(|| lib.root.display().to_string(), |n| n.to_string_lossy().into_owned());
        ui.horizontal(|ui| {
            ui.strong(format!("Library {name}"));
            ui.label(format!("— {} clips, {} skipped", lib.rows.len(), lib.skipped.len()))
                .on_hover_text(lib.root.display().to_string());
        });
        let mut cancel = false;
        if lib.loading || self.library_load.is_some() {
            let (done, total) = lib.progress;
            ui.horizontal(|ui| {
                ui.label(format!("Loading library: {done} of {total} files"));
                cancel = ui.button("Cancel").clicked();
            });
            ui.add(egui::ProgressBar::new(done as f32 / total.max(1) as f32).desired_width(ui.available_width()));
        }
        let measured = lib.rows.iter().filter(|r| r.quality.is_some() || r.problem.is_some()).count();
        if measured < lib.rows.len() && self.session.target.as_ref().is_some_and(super::Document::is_humanoid) {
            ui.label(RichText::new(format!("Measuring on the target: {measured} of {} clips", lib.rows.len())).small());
        } else if self.session.target.is_none() {
            ui.label(RichText::new("Open a character as the target to measure every clip on it.").small());
        }
        let mut search = lib.search.clone();
        let (mut sort, mut grouped) = (lib.sort, lib.grouped);
        ui.horizontal(|ui| {
            ui.add(egui::TextEdit::singleline(&mut search).hint_text("Search clips").desired_width(120.0));
            egui::ComboBox::from_id_salt("library_sort")
                .selected_text(sort.label())
                .show_ui(ui, |ui| {
                    for s in LibrarySort::ALL {
                        ui.selectable_value(&mut sort, s, s.label());
                    }
                })
                .response
                .on_hover_text("Order of the clips")
                .widget_info(|| egui::WidgetInfo::labeled(egui::Role::ComboBox, true, "Sort clips"));
            ui.checkbox(&mut grouped, "By category");
        });
        let mut save = false;
        let mut export = None;
        ui.horizontal(|ui| {
            save = ui.button("Save manifest…").on_hover_text("The library as manifest.json, for the CLI").clicked();
            ui.add_enabled_ui(self.session.target.is_some() && self.export.is_none(), |ui| {
                ui.menu_button("Export all…", |ui| {
                    for (label, kind) in EXPORT_CHOICES {
                        if ui.button(label).clicked() {
                            export = Some(kind);
                            ui.close();
                        }
                    }
                })
                .response
                .on_hover_text("Every clip of the library onto the target");
            });
            if ui.button("Close").on_hover_text("Close the library (the source stays)").clicked() {
                cmds.push(Command::CloseLibrary);
            }
        });
        if search != lib.search {
            cmds.push(Command::SearchLibrary(search));
        }
        if sort != lib.sort {
            cmds.push(Command::SortLibrary(sort));
        }
        if grouped != lib.grouped {
            cmds.push(Command::GroupLibrary(grouped));
        }
        ui.separator();
        let order = self.session.library_order();
        let current = lib.current;
        egui::ScrollArea::vertical().id_salt("library_scroll").auto_shrink([false, false]).show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.label(RichText::new("clip (click to preview; Up/Down steps)").small().weak());
                let w = (ui.available_width() - FIGURES_WIDTH - ui.spacing().item_spacing.x).max(0.0);
                ui.add_space(w);
                ui.add_sized([FIGURES_WIDTH, 12.0], egui::Label::new(RichText::new("slide  jerk  arm°").small().weak().monospace()).truncate())
                    .on_hover_text("Foot slide over the source's, jerk with foot plants over jerk without, arm-direction error (degrees)");
            });
            let rows: Vec<&LibraryRow> = order.iter().filter_map(|&id| self.session.library_row(id)).collect();
            if lib.grouped {
                for c in CATEGORIES {
                    let group: Vec<&LibraryRow> = rows.iter().copied().filter(|r| r.entry.category == c).collect();
                    if group.is_empty() {
                        continue;
                    }
                    egui::CollapsingHeader::new(format!("{} ({})", category_label(c), group.len()))
                        .id_salt(("library_group", category_label(c)))
                        .default_open(true)
                        .show(ui, |ui| {
                            for r in group {
                                row_ui(ui, r, current == Some(r.id), cmds);
                            }
                        });
                }
            } else {
                for r in rows {
                    row_ui(ui, r, current == Some(r.id), cmds);
                }
            }
            if !lib.skipped.is_empty() {
                egui::CollapsingHeader::new(format!("Skipped ({})", lib.skipped.len()))
                    .id_salt("library_skipped")
                    .default_open(true)
                    .show(ui, |ui| {
                        for s in &lib.skipped {
                            let file = s.path.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
                            let why = s.reason.strip_prefix(&format!("{}: ", s.path.display())).unwrap_or(&s.reason);
                            ui.add(egui::Label::new(RichText::new(format!("{file}: {why}")).small()).wrap());
                        }
                    });
            }
            if lib.ignored > 0 {
                ui.label(RichText::new(format!("{} other files (not motion) passed over", lib.ignored)).small().weak());
            }
        });
        let root = lib.root.clone();
        if cancel {
            self.cancel_library();
        }
        if save
            && let Some(p) = rfd::FileDialog::new()
                .set_directory(&root)
                .set_file_name("manifest.json")
                .add_filter("Manifest", &["json"])
                .save_file()
        {
            cmds.push(Command::SaveLibrary(p));
        }
        match export.and_then(LibraryExport::ask) {
            Some((LibraryExport::Files(format), dir)) => self.start_library_export(format, dir),
            Some((LibraryExport::OneGlb, p)) => self.start_library_one_glb(p),
            None => {}
        }
    }
}

/// What an *Export all…* writes (of the library, or of the source's clips).
#[derive(Clone, Copy)]
pub(super) enum LibraryExport {
    /// One file per clip into a folder.
    Files(crate::behaviors::ExportFormat),
    /// One GLB with every clip.
    OneGlb,
}

/// The *Export all…* menu's entries.
pub(super) const EXPORT_CHOICES: [(&str, LibraryExport); 4] = [
    ("Into a folder, one BVH per clip…", LibraryExport::Files(crate::behaviors::ExportFormat::Bvh)),
    ("Into a folder, one GLB per clip…", LibraryExport::Files(crate::behaviors::ExportFormat::Glb)),
    ("Into a folder, one VRMA per clip…", LibraryExport::Files(crate::behaviors::ExportFormat::Vrma)),
    ("As one GLB, every clip an animation…", LibraryExport::OneGlb),
];

impl LibraryExport {
    /// Asks where to write: a folder for files, a `.glb` for one GLB. `None` when cancelled.
    pub(super) fn ask(self) -> Option<(Self, std::path::PathBuf)> {
        let path = match self {
            Self::Files(_) => rfd::FileDialog::new().pick_folder(),
            Self::OneGlb => rfd::FileDialog::new().set_file_name("library.glb").add_filter("GLB", &["glb"]).save_file(),
        };
        path.map(|p| (self, p))
    }
}

/// One clip's row: its mark, name (click to preview; a doubtful map is flagged) and measures.
fn row_ui(ui: &mut egui::Ui, r: &LibraryRow, current: bool, cmds: &mut Vec<Command>) {
    ui.horizontal(|ui| {
        let (colour, hover) =
            match (&r.quality, &r.problem) {
                (Some(q), _) => {
                    let mut lines = vec![format!("{}: {}", r.entry.name, grade_word(q.grade))];
                    lines.extend(q.checks.iter().map(|c| {
                        format!("{} {}: {:.2} {} (bar {})", grade_word(c.grade), c.name, c.value, c.unit, c.bar)
                    }));
                    (Some(grade_colour(q.grade)), lines.join("\n"))
                }
                (None, Some(why)) => (None, format!("not measured: {why}")),
                (None, None) => (None, "being measured".to_string()),
            };
        let (rect, mark) = ui.allocate_exact_size(egui::vec2(10.0, 10.0), egui::Sense::hover());
        match colour {
            Some(c) => {
                ui.painter().circle_filled(rect.center(), 4.5, c);
            }
            None => {
                ui.painter().circle_stroke(rect.center(), 4.0, egui::Stroke::new(1.0, Color32::GRAY));
            }
        }
        mark.on_hover_text(&hover);
        let figures = r.quality.as_ref().map_or_else(
            || format!("{:>5} {:>5} {:>5}", "–", "–", "–"),
            |q| {
                format!(
                    "{:>5.2} {:>5.2} {:>5.1}",
                    q.slide_ratio().min(99.0),
                    q.jerk_ratio().min(99.0),
                    q.with.arm_direction_error_deg.min(999.0)
                )
            },
        );
        let figures = RichText::new(figures).small().monospace();
        let sp = ui.spacing().item_spacing.x;
        let map_w = if r.doubtful > 0 { 52.0 + sp } else { 0.0 };
        // Exactly what is left, so the row never widens the panel.
        let name_w = (ui.available_width() - FIGURES_WIDTH - map_w - sp).max(40.0);
        let b = ui.add_sized(
            [name_w, 18.0],
            egui::Button::selectable(current, (r.entry.name.as_str(), egui::Atom::grow()))
                .truncate()
                .min_size(egui::vec2(name_w, 0.0)),
        );
        if b.on_hover_text(format!("{}\n{hover}", r.file.display())).clicked() {
            cmds.push(Command::PreviewRow(r.id));
        }
        if r.doubtful > 0
            && ui
                .small_button(format!("map ?{}", r.doubtful))
                .on_hover_text(format!("{} doubtful bones in this clip's map: open it in the joint map", r.doubtful))
                .clicked()
        {
            cmds.push(Command::PreviewRow(r.id));
            cmds.push(Command::Show(super::Slot::Source));
        }
        ui.add_sized([FIGURES_WIDTH, 14.0], egui::Label::new(figures).truncate());
    });
}

/// Width of a row's figures (three small monospace numbers).
const FIGURES_WIDTH: f32 = 150.0;
