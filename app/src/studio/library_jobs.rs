//! Libraries read and measured in the background: the folder's files are read and mapped in
//! parallel and handed to the session one by one (the first clip plays as soon as it is read);
//! then each clip's quality on the current target is measured, again in parallel, and handed in
//! row by row. The studio keeps drawing frames throughout; a load can be cancelled.

use std::{
    path::PathBuf,
    sync::{
        Arc,
        atomic::{AtomicBool, Ordering},
        mpsc,
    },
};

use super::{Command, LibraryFile, Quality, StudioApp};
use crate::{behaviors::Mapped, library};

/// A library folder being read.
pub(super) struct LibraryLoad {
    rx: mpsc::Receiver<Command>,
    cancel: Arc<AtomicBool>,
}

/// Qualities being measured for one target.
pub(super) struct QualityJob {
    rx: mpsc::Receiver<Command>,
    cancel: Arc<AtomicBool>,
    /// The target document measured on.
    target: u64,
    done: Arc<AtomicBool>,
}

impl StudioApp {
    /// Opens a folder of motion files as a library, read in the background.
    pub fn open_library(&mut self, root: PathBuf) {
        if let Some(l) = self.library_load.take() {
            l.cancel.store(true, Ordering::SeqCst);
        }
        let (tx, rx) = mpsc::channel();
        let cancel = Arc::new(AtomicBool::new(false));
        let stop = Arc::clone(&cancel);
        std::thread::spawn(move || {
            // A folder with a manifest is read through it (its categories, names and clips).
            if root.join("manifest.json").is_file() {
                match crate::behaviors::load_set(Some(&root)) {
                    Ok(set) => {
                        let synth = PathBuf::from(format!("Synthesised clips of {}", set.shown()));
                        let files = library::set_files(&set, &synth);
                        let _ = tx.send(Command::LibraryStarted { root: root.clone(), total: files.len(), ignored: 0 });
                        for (order, (path, f)) in files.into_iter().enumerate() {
                            let read = Arc::new(Ok(f));
                            let _ = tx.send(Command::LibraryFile(LibraryFile { order, path, read }));
                        }
                    }
                    Err(e) => {
                        let _ = tx.send(Command::LoadFailed(e));
                    }
                }
                return;
            }
            let (files, ignored) = match library::motion_files(&root) {
                Ok(f) => f,
                Err(e) => {
                    let _ = tx.send(Command::LoadFailed(e));
                    return;
                }
            };
            let _ = tx.send(Command::LibraryStarted { root: root.clone(), total: files.len(), ignored });
            use rayon::prelude::*;
            files.par_iter().enumerate().for_each_with(tx.clone(), |tx, (order, path)| {
                if stop.load(Ordering::SeqCst) {
                    return;
                }
                let read = Arc::new(library::read_file(&root, path));
                let _ = tx.send(Command::LibraryFile(LibraryFile { order, path: path.clone(), read }));
            });
            if stop.load(Ordering::SeqCst) {
                let _ = tx.send(Command::LibraryStopped);
            }
        });
        self.library_load = Some(LibraryLoad { rx, cancel });
    }

    /// True while a library's files are being read.
    #[must_use]
    pub fn library_loading(&self) -> bool {
        self.library_load.is_some() || self.session.library.as_ref().is_some_and(|l| l.loading)
    }

    /// Stops reading the library (the files read so far stay).
    pub fn cancel_library(&mut self) {
        if let Some(l) = &self.library_load {
            l.cancel.store(true, Ordering::SeqCst);
        }
    }

    /// True while qualities are being measured.
    #[must_use]
    pub fn measuring(&self) -> bool {
        self.quality_job.is_some()
    }

    /// Hands what the background jobs have done to the session, and starts measuring the rows
    /// that have no quality on the current target yet.
    pub(super) fn poll_library(&mut self, cmds: &mut Vec<Command>) {
        if let Some(load) = &self.library_load {
            loop {
                match load.rx.try_recv() {
                    Ok(c) => cmds.push(c),
                    Err(mpsc::TryRecvError::Empty) => break,
                    Err(mpsc::TryRecvError::Disconnected) => {
                        self.library_load = None;
                        break;
                    }
                }
            }
        }
        let target = self.session.target.as_ref().map(|d| d.id);
        if let Some(job) = &self.quality_job {
            while let Ok(c) = job.rx.try_recv() {
                cmds.push(c);
            }
            if target != Some(job.target) {
                job.cancel.store(true, Ordering::SeqCst);
            }
            if job.done.load(Ordering::SeqCst) {
                // What is left in the channel came before `done`.
                while let Ok(c) = job.rx.try_recv() {
                    cmds.push(c);
                }
                self.quality_job = None;
            }
        }
        if self.quality_job.is_none() {
            self.start_quality_job();
        }
    }

    /// Measures, in the background, the library rows that have no quality on the target.
    fn start_quality_job(&mut self) {
        let (Some(lib), Some(tgt)) = (&self.session.library, &self.session.target) else { return };
        if !tgt.is_humanoid() {
            return;
        }
        let todo: Vec<(u64, u64, Arc<Mapped>, usize)> = lib
            .rows
            .iter()
            .filter(|r| r.quality.is_none() && r.problem.is_none())
            .map(|r| (r.id, r.version, Arc::clone(&r.source), r.clip))
            .collect();
        if todo.is_empty() {
            return;
        }
        let target = Arc::new(Mapped { imported: Arc::clone(&tgt.imported), map: tgt.map.clone() });
        let options = self.session.options;
        let (tx, rx) = mpsc::channel();
        let cancel = Arc::new(AtomicBool::new(false));
        let done = Arc::new(AtomicBool::new(false));
        let (stop, finished) = (Arc::clone(&cancel), Arc::clone(&done));
        std::thread::spawn(move || {
            use rayon::prelude::*;
            todo.par_iter().for_each_with(tx, |tx, (row, version, source, clip)| {
                if stop.load(Ordering::SeqCst) {
                    return;
                }
                let cmd = match library::measure(source, *clip, &target, options) {
                    Ok((with, without)) => {
                        Command::LibraryQuality { row: *row, version: *version, quality: Quality::new(with, without) }
                    }
                    Err(e) => Command::LibraryUnmeasured { row: *row, version: *version, why: e },
                };
                let _ = tx.send(cmd);
            });
            finished.store(true, Ordering::SeqCst);
        });
        self.quality_job = Some(QualityJob { rx, cancel, target: tgt.id, done });
    }
}
