//! Independent pieces of one job. Core never starts a thread: where a job splits into pieces
//! that may run at once (frames of a transfer, runs of a file's rows), it hands them to a
//! [`Parallel`] the caller gives. [`Serial`] runs them one after another; the app's runs them on
//! its cores. Every piece's result is the same whichever runs it, so the output does not depend
//! on how many threads there were.

use std::{ops::Range, sync::Mutex};

/// Runs the pieces of a job.
pub trait Parallel: Sync {
    /// How many pieces are worth making at most (1: no gain from splitting).
    fn width(&self) -> usize;
    /// Calls `piece(i)` for every `i` in `0..n`, each exactly once, and returns when all have
    /// returned.
    fn run(&self, n: usize, piece: &(dyn Fn(usize) + Sync));
}

/// Every piece on the calling thread, in order.
#[derive(Clone, Copy, Debug, Default)]
pub struct Serial;

impl Parallel for Serial {
    fn width(&self) -> usize {
        1
    }

    fn run(&self, n: usize, piece: &(dyn Fn(usize) + Sync)) {
        for i in 0..n {
            piece(i);
        }
    }
}

/// `0..len` cut into at most `par.width()` ranges as even as can be, of at least `min` items
/// each (one range where splitting gains nothing, none for an empty length).
#[must_use]
pub fn ranges(par: &dyn Parallel, len: usize, min: usize) -> Vec<Range<usize>> {
    if len == 0 {
        return Vec::new();
    }
    let n = (len / min.max(1)).clamp(1, par.width().max(1));
    (0..n).map(|k| k * len / n..(k + 1) * len / n).collect()
}

/// `f` of each of [`ranges`]`(par, len, min)`, run as pieces of `par`, the results in order.
pub fn map_ranges<R: Send>(
    par: &dyn Parallel,
    len: usize,
    min: usize,
    f: &(dyn Fn(Range<usize>) -> R + Sync),
) -> Vec<R> {
    let ranges = ranges(par, len, min);
    if ranges.len() <= 1 {
        return ranges.into_iter().map(f).collect();
    }
    let out: Vec<Mutex<Option<R>>> = ranges.iter().map(|_| Mutex::new(None)).collect();
    par.run(ranges.len(), &|i| {
        if let (Some(r), Some(slot)) = (ranges.get(i), out.get(i)) {
            let v = f(r.clone());
            if let Ok(mut s) = slot.lock() {
                *s = Some(v);
            }
        }
    });
    // A piece the runner failed to run is run here, so no result is ever missing.
    out.into_iter().zip(ranges).map(|(slot, r)| slot.into_inner().ok().flatten().unwrap_or_else(|| f(r))).collect()
}

/// `f(first, run)` on `items` cut as [`ranges`] cuts them (`first` the run's first index), the
/// runs given to `par` as its pieces.
pub fn for_runs_mut<T: Send>(par: &dyn Parallel, items: &mut [T], min: usize, f: &(dyn Fn(usize, &mut [T]) + Sync)) {
    let ranges = ranges(par, items.len(), min);
    if ranges.len() <= 1 {
        f(0, items);
        return;
    }
    let mut runs: Vec<Mutex<(usize, &mut [T], bool)>> = Vec::with_capacity(ranges.len());
    let mut rest = items;
    for r in &ranges {
        let (run, more) = rest.split_at_mut(r.len());
        runs.push(Mutex::new((r.start, run, false)));
        rest = more;
    }
    par.run(runs.len(), &|i| {
        if let Some(Ok(mut run)) = runs.get(i).map(Mutex::lock) {
            let (first, items, done) = &mut *run;
            f(*first, items);
            *done = true;
        }
    });
    for run in runs {
        if let Ok((first, items, false)) = run.into_inner() {
            f(first, items);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs the pieces backwards, as a stand-in for threads that finish in any order.
    struct Backwards(usize);

    impl Parallel for Backwards {
        fn width(&self) -> usize {
            self.0
        }

        fn run(&self, n: usize, piece: &(dyn Fn(usize) + Sync)) {
            for i in (0..n).rev() {
                piece(i);
            }
        }
    }

    /// Runs nothing: the helpers must still give every result.
    struct Idle;

    impl Parallel for Idle {
        fn width(&self) -> usize {
            4
        }

        fn run(&self, _: usize, _: &(dyn Fn(usize) + Sync)) {}
    }

    #[test]
    fn ranges_cover_the_length_once_in_order() {
        for width in 1..6 {
            for len in [0, 1, 5, 63, 64, 65, 1000] {
                let r = ranges(&Backwards(width), len, 16);
                assert!(r.len() <= width.max(1));
                let flat: Vec<usize> = r.iter().flat_map(Clone::clone).collect();
                assert_eq!(flat, (0..len).collect::<Vec<_>>(), "width {width} len {len}");
                if len >= 32 && width > 1 {
                    assert!(r.len() > 1 && r.iter().all(|r| r.len() >= 16), "{r:?}");
                }
            }
        }
    }

    #[test]
    fn results_are_the_same_whoever_runs_the_pieces() {
        let f = |r: Range<usize>| r.map(|i| i * i).sum::<usize>();
        let serial = map_ranges(&Serial, 1000, 10, &f);
        let total: usize = serial.iter().sum();
        for par in [&Backwards(3) as &dyn Parallel, &Idle] {
            assert_eq!(map_ranges(par, 1000, 10, &f).iter().sum::<usize>(), total);
            let mut v = vec![0usize; 1000];
            for_runs_mut(par, &mut v, 10, &|first, run| {
                for (k, x) in run.iter_mut().enumerate() {
                    *x = first + k;
                }
            });
            assert_eq!(v, (0..1000).collect::<Vec<_>>());
        }
    }
}
