//! Export jobs: clips of the source moved onto the target and written in the background, the
//! progress window and the summary.

use std::{
    path::PathBuf,
    sync::{
        Arc,
        atomic::{AtomicBool, AtomicUsize, Ordering},
    },
};

use egui::Color32;

use super::{Command, StudioApp};

/// Clips of one motion, each with the name its file takes.
type ExportGroup = crate::behaviors::ClipGroup;

/// An export running in the background.
pub(super) struct ExportJob {
    total: usize,
    done: Arc<AtomicUsize>,
    cancel: Arc<AtomicBool>,
    handle: Option<std::thread::JoinHandle<Vec<Result<crate::behaviors::Exported, String>>>>,
}

impl StudioApp {
    /// Starts exporting clips of the source onto the target in the background.
    pub fn start_export(&mut self, which: Vec<usize>, format: crate::behaviors::ExportFormat, out: PathBuf) {
        let (Some(src), Some(tgt)) = (&self.session.source, &self.session.target) else { return };
        let source = crate::behaviors::Mapped { imported: Arc::clone(&src.imported), map: src.map.clone() };
        let target = crate::behaviors::Mapped { imported: Arc::clone(&tgt.imported), map: tgt.map.clone() };
        let options = self.session.options;
        self.spawn_export(which.len(), move |done, cancel| {
            crate::behaviors::export_clips(&source, &which, &target, options, format, &out, done, cancel)
        });
    }

    /// Starts exporting every clip of the library onto the target in the background, one
    /// file per clip named as its row.
    pub fn start_library_export(&mut self, format: crate::behaviors::ExportFormat, out: PathBuf) {
        let (Some(lib), Some(tgt)) = (&self.session.library, &self.session.target) else { return };
        let target = crate::behaviors::Mapped { imported: Arc::clone(&tgt.imported), map: tgt.map.clone() };
        // One group per file's motion (clips of one file share it).
        let mut groups: Vec<ExportGroup> = Vec::new();
        let mut rows: Vec<&super::LibraryRow> = lib.rows.iter().collect();
        rows.sort_by_key(|r| (r.order, r.clip));
        for r in rows {
            match groups.iter_mut().find(|g| Arc::ptr_eq(&g.0, &r.source)) {
                Some(g) => g.1.push((r.clip, r.entry.name.replace('/', "_"))),
                None => groups.push((Arc::clone(&r.source), vec![(r.clip, r.entry.name.replace('/', "_"))])),
            }
        }
        let total = groups.iter().map(|g| g.1.len()).sum();
        let options = self.session.options;
        self.spawn_export(total, move |done, cancel| {
            if let Err(e) = std::fs::create_dir_all(&out) {
                return vec![Err(format!("{}: cannot create the folder: {e}", out.display()))];
            }
            groups
                .iter()
                .flat_map(|(source, which)| {
                    crate::behaviors::export_named(source, which, &target, options, format, &out, done, cancel)
                })
                .collect()
        });
    }

    /// Starts writing clips `which` of the source onto the target into one GLB at `out`, the
    /// character once with every clip a named animation.
    pub fn start_one_glb_export(&mut self, which: Vec<usize>, out: PathBuf) {
        let Some(src) = &self.session.source else { return };
        let source = Arc::new(crate::behaviors::Mapped { imported: Arc::clone(&src.imported), map: src.map.clone() });
        let file = src.path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let named = which
            .iter()
            .map(|&i| (i, src.imported.clips.get(i).map_or_else(String::new, |c| c.name().to_string())))
            .collect();
        let extras = vec![vec![serde_json::json!({ "source": file }); which.len()]];
        self.spawn_one_glb(vec![(source, named)], extras, out);
    }

    /// Starts writing every clip of the library onto the target into one GLB at `out`, each
    /// animation named as its row, its category and file in the animation's `extras`.
    pub fn start_library_one_glb(&mut self, out: PathBuf) {
        let Some(lib) = &self.session.library else { return };
        let mut groups: Vec<ExportGroup> = Vec::new();
        let mut extras: Vec<Vec<serde_json::Value>> = Vec::new();
        let mut rows: Vec<&super::LibraryRow> = lib.rows.iter().collect();
        rows.sort_by_key(|r| (r.order, r.clip));
        for r in rows {
            let x = serde_json::json!({ "category": r.entry.category, "source": r.entry.file });
            match groups.iter().position(|g| Arc::ptr_eq(&g.0, &r.source)) {
                Some(k) => {
                    groups[k].1.push((r.clip, r.entry.name.clone()));
                    extras[k].push(x);
                }
                None => {
                    groups.push((Arc::clone(&r.source), vec![(r.clip, r.entry.name.clone())]));
                    extras.push(vec![x]);
                }
            }
        }
        self.spawn_one_glb(groups, extras, out);
    }

    /// Runs [`crate::behaviors::export_one_glb`] in the background; `extras[g][k]` goes with
    /// clip `k` of group `g`.
    fn spawn_one_glb(&mut self, groups: Vec<ExportGroup>, extras: Vec<Vec<serde_json::Value>>, out: PathBuf) {
        let Some(tgt) = &self.session.target else { return };
        let target = crate::behaviors::Mapped { imported: Arc::clone(&tgt.imported), map: tgt.map.clone() };
        let total = groups.iter().map(|g| g.1.len()).sum();
        let options = self.session.options;
        self.spawn_export(total, move |done, cancel| {
            crate::behaviors::export_one_glb(&groups, &target, options, &out, &extras, done, cancel)
        });
    }

    /// Runs an export of `total` clips on a thread of its own, with the counter it advances and
    /// the flag that cancels it; the progress window follows it.
    fn spawn_export(
        &mut self,
        total: usize,
        job: impl FnOnce(&AtomicUsize, &AtomicBool) -> Vec<Result<crate::behaviors::Exported, String>> + Send + 'static,
    ) {
        let done = Arc::new(AtomicUsize::new(0));
        let cancel = Arc::new(AtomicBool::new(false));
        let (d2, c2) = (Arc::clone(&done), Arc::clone(&cancel));
        let handle = std::thread::spawn(move || job(&d2, &c2));
        self.export = Some(ExportJob { total, done, cancel, handle: Some(handle) });
        self.export_summary = None;
    }

    /// True while an export runs.
    #[must_use]
    pub fn exporting(&self) -> bool {
        self.export.is_some()
    }

    /// The export progress window, and the summary when it is done.
    pub(super) fn export_windows(&mut self, ctx: &egui::Context) {
        if let Some(job) = &mut self.export {
            let n = job.done.load(Ordering::SeqCst);
            let finished = job.handle.as_ref().is_none_or(std::thread::JoinHandle::is_finished);
            if finished {
                let results = job.handle.take().and_then(|h| h.join().ok()).unwrap_or_default();
                let ok = results.iter().filter(|r| r.is_ok()).count();
                let cancelled = job.cancel.load(Ordering::SeqCst);
                self.session.apply(Command::ExportFinished {
                    ok,
                    total: job.total,
                    failed: ok < results.len(),
                    cancelled,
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
}
