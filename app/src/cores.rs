//! The machine's cores for core's split jobs ([`retarget_core::par::Parallel`]): a job's pieces
//! are shared out between the calling thread and a pool of helper threads, one per other core,
//! started once (a rayon pool), each helper taking the next piece not yet taken.
//!
//! Linux starts a new thread on its parent's CPU, and an idle CPU takes it over only at the
//! next balancing tick (milliseconds later, measured on the 2-core VM): for a job of a
//! millisecond or two a new thread would wait for its parent to finish (threads started per job
//! made a transfer no faster). So the helpers are started once, and where one has not started at
//! once the starting thread steps onto the next CPU it may use (see [`placement`]), leaving the
//! helper the one it was on; a helper woken for later jobs wakes where it last ran.

use std::sync::atomic::{AtomicUsize, Ordering};

use retarget_core::par::Parallel;

/// Runs pieces on up to `width` threads (the caller's included).
#[derive(Clone, Copy, Debug)]
pub struct Cores {
    width: usize,
}

impl Cores {
    /// One thread per core, at most eight.
    #[must_use]
    pub fn detect() -> Self {
        Self::new(std::thread::available_parallelism().map_or(1, std::num::NonZero::get).min(8))
    }

    /// Up to `width` threads (at least one).
    #[must_use]
    pub fn new(width: usize) -> Self {
        Self { width: width.max(1) }
    }
}

impl Cores {
    /// `a()` and `b()`, run at once where there are two cores.
    pub fn join<A: Send, B: Send>(&self, a: impl FnOnce() -> A + Send, b: impl FnOnce() -> B + Send) -> (A, B) {
        let jobs = (std::sync::Mutex::new(Some(a)), std::sync::Mutex::new(Some(b)));
        let out = (std::sync::Mutex::new(None), std::sync::Mutex::new(None));
        fn take<T>(m: &std::sync::Mutex<Option<T>>) -> Option<T> {
            m.lock().ok().and_then(|mut j| j.take())
        }
        self.run(2, &|i| {
            if i == 0 {
                if let (Some(a), Ok(mut o)) = (take(&jobs.0), out.0.lock()) {
                    *o = Some(a());
                }
            } else if let (Some(b), Ok(mut o)) = (take(&jobs.1), out.1.lock()) {
                *o = Some(b());
            }
        });
        // A job the runner did not run runs here.
        let a = out.0.into_inner().ok().flatten().or_else(|| take(&jobs.0).map(|a| a()));
        let b = out.1.into_inner().ok().flatten().or_else(|| take(&jobs.1).map(|b| b()));
        match (a, b) {
            (Some(a), Some(b)) => (a, b),
            _ => unreachable!("each job is taken once and run, here if not before"),
        }
    }
}

impl Parallel for Cores {
    fn width(&self) -> usize {
        self.width
    }

    fn run(&self, n: usize, piece: &(dyn Fn(usize) + Sync)) {
        let next = AtomicUsize::new(0);
        // Each thread takes the next piece not yet taken until none is left, so every piece
        // runs once, even where a thread could not be started.
        let work = || {
            loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= n {
                    break;
                }
                piece(i);
            }
        };
        let loops = self.width.min(n);
        match pool() {
            Some(pool) if loops > 1 => pool.in_place_scope(|s| {
                for _ in 1..loops {
                    s.spawn(|_| work());
                }
                work();
            }),
            _ => work(),
        }
    }
}

/// The threads that help a caller: one per core but the caller's, started once, each placed on
/// a CPU of its own (see the module's note).
fn pool() -> Option<&'static rayon::ThreadPool> {
    static POOL: std::sync::OnceLock<Option<rayon::ThreadPool>> = std::sync::OnceLock::new();
    POOL.get_or_init(|| {
        let helpers = Cores::detect().width.saturating_sub(1);
        if helpers == 0 {
            return None;
        }
        let cpus = placement::Cpus::current();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(helpers)
            .thread_name(|i| format!("retarget-core-{i}"))
            .spawn_handler(|thread| {
                let started = std::sync::Arc::new(AtomicUsize::new(0));
                let flag = std::sync::Arc::clone(&started);
                std::thread::Builder::new().name(thread.name().unwrap_or("retarget-core").to_string()).spawn(
                    move || {
                        flag.store(placement::cpu().map_or(usize::MAX, |c| c + 1), Ordering::Release);
                        thread.run();
                    },
                )?;
                // A thread placed on an idle CPU starts within tens of microseconds; one that
                // has not, or started here, shares this CPU, and this thread steps aside.
                let wait = std::time::Instant::now();
                while started.load(Ordering::Acquire) == 0 && wait.elapsed() < START_WAIT {
                    std::hint::spin_loop();
                }
                let there = started.load(Ordering::Acquire);
                if let Some(c) = &cpus
                    && (there == 0 || placement::cpu().map(|c| c + 1) == Some(there))
                {
                    c.step();
                }
                Ok(())
            })
            .build()
            .ok();
        if let Some(c) = &cpus {
            c.restore();
        }
        pool
    })
    .as_ref()
}

/// How long a new thread may take to start before its parent takes it as queued behind itself.
const START_WAIT: std::time::Duration = std::time::Duration::from_micros(60);

/// Moving the calling thread from CPU to CPU within the set it may run on.
#[cfg(target_os = "linux")]
#[allow(unsafe_code)]
mod placement {
    /// The CPU the calling thread is running on.
    pub fn cpu() -> Option<usize> {
        // SAFETY: `sched_getcpu` takes no arguments and only returns a number.
        usize::try_from(unsafe { libc::sched_getcpu() }).ok()
    }

    /// The CPUs the calling thread may run on, as it found them.
    pub struct Cpus {
        allowed: libc::cpu_set_t,
    }

    impl Cpus {
        /// The calling thread's CPU set (`None` where it cannot be read).
        pub fn current() -> Option<Self> {
            // SAFETY: `cpu_set_t` is plain bits, valid when zeroed; `sched_getaffinity` writes at
            // most `size_of::<cpu_set_t>()` bytes into it.
            unsafe {
                let mut allowed: libc::cpu_set_t = std::mem::zeroed();
                (libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &raw mut allowed) == 0)
                    .then_some(Self { allowed })
            }
        }

        /// Moves the calling thread to the next allowed CPU after the one it is on (wrapping).
        pub fn step(&self) {
            let bits = 8 * std::mem::size_of::<libc::cpu_set_t>();
            let Some(here) = cpu() else { return };
            // SAFETY: `CPU_ISSET`/`CPU_SET` are given indices below the set's size;
            // `sched_setaffinity` reads one whole `cpu_set_t`.
            unsafe {
                let Some(next) = (1..bits).map(|k| (here + k) % bits).find(|&c| libc::CPU_ISSET(c, &self.allowed))
                else {
                    return;
                };
                let mut one: libc::cpu_set_t = std::mem::zeroed();
                libc::CPU_SET(next, &mut one);
                libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &raw const one);
            }
        }

        /// The CPUs in the set.
        #[cfg(test)]
        pub fn list(&self) -> Vec<usize> {
            (0..8 * std::mem::size_of::<libc::cpu_set_t>())
                // SAFETY: the index is below the set's size.
                .filter(|&c| unsafe { libc::CPU_ISSET(c, &self.allowed) })
                .collect()
        }

        /// Gives the calling thread back every CPU it had (it stays where it is for now).
        pub fn restore(&self) {
            // SAFETY: reads one whole `cpu_set_t`.
            unsafe {
                libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &raw const self.allowed);
            }
        }
    }
}

/// Elsewhere threads are left where the system puts them.
#[cfg(not(target_os = "linux"))]
mod placement {
    pub struct Cpus;

    pub fn cpu() -> Option<usize> {
        None
    }

    impl Cpus {
        pub fn current() -> Option<Self> {
            None
        }

        pub fn step(&self) {}

        pub fn restore(&self) {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_piece_runs_once_on_any_width() {
        for width in [1, 2, 5] {
            let counts: Vec<AtomicUsize> = (0..37).map(|_| AtomicUsize::new(0)).collect();
            Cores::new(width).run(counts.len(), &|i| {
                counts[i].fetch_add(1, Ordering::Relaxed);
            });
            assert!(counts.iter().all(|c| c.load(Ordering::Relaxed) == 1), "width {width}");
        }
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn the_caller_keeps_every_cpu_it_had() {
        let before = placement::Cpus::current().map(|c| c.list());
        assert!(before.as_ref().is_some_and(|l| !l.is_empty()));
        Cores::new(3).run(3, &|_| {});
        assert_eq!(placement::Cpus::current().map(|c| c.list()), before);
    }
}
