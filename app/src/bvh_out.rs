//! A BVH file written from target poses on every core: runs of frames are formatted on every
//! thread (`io::bvh::StreamWriter` clones write the same channels, so runs join in order) and
//! written to the file in order as each is ready, by one thread at a time, so writing overlaps
//! formatting.

use std::{io::Write as _, path::Path, sync::Mutex};

use retarget_core::{Skeleton, Transform, io::bvh::StreamWriter, par::Parallel as _};

use crate::cores::Cores;

/// Frames formatted as one piece: small enough that writing starts early, large enough that
/// handing pieces over costs nothing.
const FRAMES_PER_RUN: usize = 96;

/// Writes `poses` (`period` seconds apart) as BVH to `path`, atomically (see
/// [`crate::save::write_output_with`]). With `keep`, returns the file's bytes in pieces (the
/// header, then runs of frames), as written; otherwise an empty list, each piece dropped once
/// written.
///
/// # Errors
/// The file cannot be created, written or renamed into place.
pub fn write(
    path: &Path,
    skeleton: &Skeleton,
    poses: &[Vec<Transform>],
    period: f32,
    keep: bool,
    cores: &Cores,
) -> std::io::Result<Vec<Vec<u8>>> {
    if poses.is_empty() {
        // No frame: the rest pose as the one frame, as `write_poses` writes it.
        let bytes = retarget_core::io::bvh::write_poses(skeleton, poses, period).into_bytes();
        crate::save::write_output(path, &[&bytes])?;
        return Ok(if keep { vec![bytes] } else { Vec::new() });
    }
    let (writer, header) = StreamWriter::for_poses(skeleton, poses, period);
    let runs: Vec<&[Vec<Transform>]> = poses.chunks(FRAMES_PER_RUN).collect();
    let format = |frames: &[Vec<Transform>]| {
        let mut w = writer.clone();
        let mut out = String::with_capacity(frames.len() * w.line_bytes());
        for p in frames {
            w.frame(skeleton, p, &mut out);
        }
        out.into_bytes()
    };
    let board = Board { state: Mutex::new(State::new(runs.len())) };
    crate::save::write_output_with(path, |file| {
        file.write_all(header.as_bytes())?;
        let out = Mutex::new(Output { file, kept: Vec::new(), keep });
        if keep {
            lock(&out).kept.push(header.clone().into_bytes());
        }
        // Every thread formats the next run not yet taken, then, if no other is writing,
        // writes every formatted run that is next in the file.
        let threads = cores.width().min(runs.len()).max(1);
        cores.run(threads, &|_| {
            while let Some(i) = board.take() {
                board.done(i, format(runs[i]), &out);
            }
        });
        // Runs a failed runner left are formatted and written here.
        while let Some(i) = board.take() {
            board.done(i, format(runs[i]), &out);
        }
        board.result()?;
        Ok(std::mem::take(&mut lock(&out).kept))
    })
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The file being written, and what it was given (with `keep`).
struct Output<'a> {
    file: &'a mut std::fs::File,
    kept: Vec<Vec<u8>>,
    keep: bool,
}

/// The runs' progress, shared by the threads.
struct Board {
    state: Mutex<State>,
}

struct State {
    /// The next run no one has taken.
    next: usize,
    /// Formatted runs not yet written.
    done: Vec<Option<Vec<u8>>>,
    /// The next run the file needs.
    next_write: usize,
    /// Whether a thread is writing.
    writing: bool,
    /// The first write that failed.
    error: Option<std::io::Error>,
}

impl State {
    fn new(runs: usize) -> Self {
        Self { next: 0, done: vec![None; runs], next_write: 0, writing: false, error: None }
    }
}

impl Board {
    /// Takes the next run to format, if any is left.
    fn take(&self) -> Option<usize> {
        let mut s = lock(&self.state);
        (s.next < s.done.len()).then(|| {
            s.next += 1;
            s.next - 1
        })
    }

    /// Hands in run `i`, then writes what is ready in order unless another thread is writing.
    fn done(&self, i: usize, bytes: Vec<u8>, out: &Mutex<Output<'_>>) {
        let mut s = lock(&self.state);
        if let Some(slot) = s.done.get_mut(i) {
            *slot = Some(bytes);
        }
        if s.writing {
            return;
        }
        s.writing = true;
        loop {
            let w = s.next_write;
            let Some(bytes) = s.done.get_mut(w).and_then(Option::take) else { break };
            s.next_write += 1;
            drop(s);
            let mut o = lock(out);
            let result = o.file.write_all(&bytes);
            if o.keep {
                o.kept.push(bytes);
            }
            drop(o);
            s = lock(&self.state);
            if let Err(e) = result {
                // Nothing more is taken; the error is reported once every thread has stopped.
                s.error.get_or_insert(e);
                s.next = s.done.len();
                break;
            }
        }
        s.writing = false;
    }

    /// Whether every run was written.
    fn result(&self) -> std::io::Result<()> {
        let mut s = lock(&self.state);
        match s.error.take() {
            Some(e) => Err(e),
            None if s.next_write < s.done.len() => Err(std::io::Error::other("a run of frames was not written")),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_file_is_the_one_write_poses_makes_whatever_the_threads() {
        let skeleton = retarget_core::canonical::skeleton();
        let rest = skeleton.rest_local();
        // 1000 frames of every joint turning a little, the root travelling.
        let poses: Vec<Vec<Transform>> = (0..1000)
            .map(|f| {
                rest.iter()
                    .enumerate()
                    .map(|(j, r)| {
                        let a = (f as f32 * 0.01 + j as f32).sin() * 0.3;
                        let mut t = *r;
                        t.rotation = r.rotation * glam::Quat::from_euler(glam::EulerRot::ZXY, a, -a * 0.5, a * 0.2);
                        if j == 0 {
                            t.translation += glam::Vec3::new(f as f32 * 0.01, 0.0, 0.0);
                        }
                        t
                    })
                    .collect()
            })
            .collect();
        let expected = retarget_core::io::bvh::write_poses(&skeleton, &poses, 1.0 / 60.0).into_bytes();
        let d = tempfile::tempdir().expect("tempdir");
        for width in [1, 2, 5] {
            let path = d.path().join("out.bvh");
            let kept = write(&path, &skeleton, &poses, 1.0 / 60.0, true, &Cores::new(width)).expect("write");
            assert_eq!(std::fs::read(&path).expect("read"), expected, "width {width}");
            assert_eq!(kept.concat(), expected, "width {width}: what it kept is what it wrote");
            assert!(write(&path, &skeleton, &poses, 1.0 / 60.0, false, &Cores::new(width)).expect("again").is_empty());
            assert_eq!(std::fs::read(&path).expect("read"), expected);
        }
        assert!(write(&d.path().join("no/dir/out.bvh"), &skeleton, &poses, 0.1, false, &Cores::new(2)).is_err());
        let none = d.path().join("none.bvh");
        write(&none, &skeleton, &[], 0.1, false, &Cores::new(2)).expect("no frames");
        assert_eq!(
            std::fs::read(&none).expect("read"),
            retarget_core::io::bvh::write_poses(&skeleton, &[], 0.1).into_bytes()
        );
    }
}
