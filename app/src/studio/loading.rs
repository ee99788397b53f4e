//! Files read in the background: the pending reads and handing what was read to the session.

use std::{path::PathBuf, sync::Arc};

use retarget_core::Imported;

use super::{Command, Loaded, Slot, StudioApp};
use crate::load::{self, LoadOptions};

/// A file being read in the background: the slot it goes to (`None`: by content), its path,
/// the reader, when it started and the file's size (shown while it loads).
pub(super) struct PendingLoad {
    /// The slot it goes to (`None`: by content).
    pub(super) slot: Option<Slot>,
    /// The file.
    pub(super) path: PathBuf,
    /// The reader thread.
    pub(super) handle: std::thread::JoinHandle<Result<Imported, String>>,
    /// When it started.
    pub(super) started: std::time::Instant,
    /// The file's size.
    pub(super) bytes: u64,
}

impl StudioApp {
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

    /// True while a file is being read.
    #[must_use]
    pub fn loading(&self) -> bool {
        !self.loading.is_empty()
    }

    /// Hands each file that has been read to the session (as a command), or says why it could not
    /// be read; a file read into no slot in particular goes by content.
    pub(super) fn poll_loads(&mut self, cmds: &mut Vec<Command>) {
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
}
