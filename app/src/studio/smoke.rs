//! Screenshot-and-quit mode for CI (`--smoke out.png`): a few frames, a screenshot written
//! atomically, then the window closes.

use std::{
    path::PathBuf,
    sync::{
        Arc,
        atomic::{AtomicBool, Ordering},
    },
};

use super::StudioApp;

/// Screenshot-and-quit mode for CI (`--smoke out.png`).
pub(super) struct Smoke {
    /// Where the screenshot goes.
    pub(super) path: PathBuf,
    /// Frames drawn so far.
    pub(super) frames: u32,
    /// The screenshot was asked for.
    pub(super) requested: bool,
    /// The screenshot arrived (written or not): close the window.
    pub(super) done: Arc<AtomicBool>,
    /// The screenshot was written.
    pub(super) ok: Arc<AtomicBool>,
}

impl StudioApp {
    /// Counts frames, asks for the screenshot after a few, and closes the window once it is written.
    pub(super) fn handle_smoke(&mut self, ctx: &egui::Context) {
        let Some(s) = &mut self.smoke else { return };
        s.frames += 1;
        if s.done.load(Ordering::SeqCst) {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        // A library is read and measured first (the screenshot shows it whole), for a minute at most.
        let busy = self.library_load.is_some()
            || self.quality_job.is_some()
            || self.session.library.as_ref().is_some_and(|l| l.loading);
        let Some(s) = &mut self.smoke else { return };
        if s.frames >= 5 && !s.requested && (!busy || s.frames > 3_600) {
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
