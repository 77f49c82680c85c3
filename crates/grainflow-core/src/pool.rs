//! Thread pools that keep working in a process forked from the one that built them.
//!
//! `fork` copies only the calling thread: a rayon pool built before the fork has no
//! worker threads in the child, and the first parallel pass there waits for them
//! forever. Python's `multiprocessing` forks by default on Linux, so a parameter sweep
//! that hands a prepared [`crate::Engine`] to its workers met exactly this. A [`Pool`]
//! remembers the process that built its threads and builds new ones, with the same
//! count, the first time it is used in another process. Results do not depend on the
//! thread count, so a child computes the same bits as its parent would.

use std::sync::{Arc, Mutex, OnceLock};

/// A rayon thread pool of a fixed number of threads (0 = all cores), rebuilt in a
/// forked child on first use (see the module documentation).
pub struct Pool {
    threads: usize,
    /// The process the threads belong to, the pool, and the helpers of the step
    /// loop's passes once asked for ([`Pool::passes`]; a pool that only serves
    /// [`Pool::install`], such as [`shared`], starts none). `None` only while dropped.
    inner: Mutex<Option<Threads>>,
}

type Threads = (u32, Arc<rayon::ThreadPool>, Option<Arc<Passes>>);

fn build(threads: usize) -> Result<Threads, rayon::ThreadPoolBuildError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    Ok((std::process::id(), Arc::new(pool), None))
}

impl Pool {
    /// A pool of `threads` worker threads (0 = all cores).
    pub fn new(threads: usize) -> Result<Pool, rayon::ThreadPoolBuildError> {
        Ok(Pool {
            threads,
            inner: Mutex::new(Some(build(threads)?)),
        })
    }

    /// The pool's threads in this process: the same pool as before, or, the first time
    /// in a forked child, a new one with the same thread count. The parent's pool is
    /// left untouched in the child (dropping it would signal threads that are not
    /// there); it is memory the child does not use.
    pub fn get(&self) -> Arc<rayon::ThreadPool> {
        self.threads_here(|t| t.1.clone())
    }

    /// The helpers of the step loop's passes in this process, one fewer than the
    /// pool's threads: started on the first call (and again in a forked child, as
    /// [`Pool::get`]).
    pub fn passes(&self) -> Arc<Passes> {
        self.threads_here(|t| {
            let helpers = t.1.current_num_threads().saturating_sub(1);
            t.2.get_or_insert_with(|| {
                Arc::new(Passes::new(helpers).expect("helper threads for the passes"))
            })
            .clone()
        })
    }

    /// `f` of this process's threads (the parent's replaced in a forked child).
    fn threads_here<R>(&self, f: impl FnOnce(&mut Threads) -> R) -> R {
        let mut g = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        let t = g.as_mut().expect("a pool in use is not being dropped");
        if t.0 != std::process::id() {
            // the same thread count built once in the parent: a refusal here means the
            // child cannot start threads at all, and a pass there could not run
            let fresh = build(self.threads).expect("worker threads in a forked process");
            // the parent's threads are not in this process: dropping their handles would
            // wait for them (the helpers) or signal them (rayon)
            std::mem::forget(std::mem::replace(t, fresh));
        }
        f(t)
    }

    /// Run `f` on the pool's threads (see [`Pool::get`]).
    pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        self.get().install(f)
    }

    /// The number of worker threads.
    pub fn current_num_threads(&self) -> usize {
        self.get().current_num_threads()
    }
}

impl Drop for Pool {
    fn drop(&mut self) {
        let g = self.inner.get_mut().unwrap_or_else(|e| e.into_inner());
        if g.as_ref().is_some_and(|t| t.0 != std::process::id()) {
            // a pool built before a fork and dropped in the child: its threads are not
            // in this process, so they are neither joined nor signalled
            std::mem::forget(g.take());
        }
    }
}

/// Helper threads for the step loop's passes (see [`Passes::run`]), one fewer than the
/// pool's threads: the caller works too.
///
/// A rayon fork-join hands each pass to a worker that has gone to sleep since the last
/// pass when it ran out of work first; on this project's virtual machine waking it takes
/// tens of microseconds, twice per step. These helpers spin between passes instead (for
/// at most `SPIN`, yielding the core every 64 spins so that a thread with work can run
/// where there are more threads than cores; then they park until the next pass, as
/// between runs), as MPI ranks poll. Each thread works on a contiguous part of the
/// chunks and then takes the others' remaining chunks from the back, so a slower core
/// does fewer of them; a chunk's results do not depend on which thread runs it.
pub struct Passes {
    inner: Arc<PassInner>,
    helpers: Vec<std::thread::JoinHandle<()>>,
}

/// How long a helper spins for the next pass before it parks.
const SPIN: std::time::Duration = std::time::Duration::from_micros(500);

struct PassInner {
    /// Incremented by each pass (and by the drop, with `stop`).
    epoch: std::sync::atomic::AtomicU64,
    /// The pass: a `&Job` on the caller's stack, valid while the pass runs.
    job: std::sync::atomic::AtomicPtr<Job<'static>>,
    /// Per thread (the caller first): the chunks `lo..hi` not yet claimed of its part,
    /// packed `lo << 32 | hi`. A thread claims its own part from the front and, once it
    /// is empty, the others' from the back, so each thread works on a contiguous run of
    /// chunks (neighbouring chunks share partners and pair slots) and a slower core
    /// still does fewer.
    parts: Vec<std::sync::atomic::AtomicU64>,
    /// Helpers done with the current pass.
    done: std::sync::atomic::AtomicUsize,
    stop: std::sync::atomic::AtomicBool,
    /// A chunk panicked on a helper (the caller panics after the pass).
    panicked: std::sync::atomic::AtomicBool,
    /// Helpers parked on `wake`.
    parked: Mutex<usize>,
    wake: std::sync::Condvar,
}

struct Job<'a> {
    chunks: usize,
    f: &'a (dyn Fn(usize) + Sync),
}

impl Passes {
    /// `helpers` helper threads (the caller of [`Passes::run`] is the other one).
    pub fn new(helpers: usize) -> std::io::Result<Passes> {
        use std::sync::atomic::*;
        let inner = Arc::new(PassInner {
            epoch: AtomicU64::new(0),
            job: AtomicPtr::new(std::ptr::null_mut()),
            parts: (0..=helpers).map(|_| AtomicU64::new(0)).collect(),
            done: AtomicUsize::new(0),
            stop: AtomicBool::new(false),
            panicked: AtomicBool::new(false),
            parked: Mutex::new(0),
            wake: std::sync::Condvar::new(),
        });
        let mut hs = Vec::with_capacity(helpers);
        for k in 0..helpers {
            let inner = inner.clone();
            hs.push(
                std::thread::Builder::new()
                    .name(format!("grainflow-pass-{}", k + 1))
                    .spawn(move || helper(&inner, k + 1))?,
            );
        }
        Ok(Passes { inner, helpers: hs })
    }

    /// Run `f(c)` for every chunk `c` in `0..chunks`, on the calling thread and the
    /// helpers; returns when every call has returned (and its writes are visible).
    pub fn run(&self, chunks: usize, f: &(dyn Fn(usize) + Sync)) {
        use std::sync::atomic::Ordering::*;
        let i = &*self.inner;
        if self.helpers.is_empty() {
            (0..chunks).for_each(f);
            return;
        }
        assert!(
            chunks <= u32::MAX as usize,
            "{chunks} chunks: at most 2^32 - 1"
        );
        let job = Job { chunks, f };
        let nt = i.parts.len();
        for (t, part) in i.parts.iter().enumerate() {
            let (lo, hi) = (chunks * t / nt, chunks * (t + 1) / nt);
            part.store((lo as u64) << 32 | hi as u64, Relaxed);
        }
        i.done.store(0, Relaxed);
        // the helpers only read the job between the epoch below and their `done`
        i.job
            .store(&job as *const Job<'_> as *mut Job<'static>, Relaxed);
        i.epoch.fetch_add(1, Release);
        if *i.parked.lock().unwrap_or_else(|e| e.into_inner()) > 0 {
            i.wake.notify_all();
        }
        // the job lives on this stack: wait for the helpers even if a chunk panics here
        let mine = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| claim(i, &job, 0)));
        let mut spins = 0u32;
        while i.done.load(Acquire) < self.helpers.len() {
            spins += 1;
            if !spins.is_multiple_of(64) {
                std::hint::spin_loop();
            } else {
                // a helper still at work may be waiting for this core
                std::thread::yield_now();
            }
        }
        if let Err(e) = mine {
            std::panic::resume_unwind(e);
        }
        if i.panicked.swap(false, Relaxed) {
            panic!("a chunk of a pass panicked on a helper thread");
        }
    }
}

/// Run chunks for thread `t` until every part is empty: its own from the front, then
/// the others' from the back.
fn claim(i: &PassInner, job: &Job<'_>, t: usize) {
    use std::sync::atomic::Ordering::Relaxed;
    let take = |part: &std::sync::atomic::AtomicU64, front: bool| -> Option<usize> {
        let mut cur = part.load(Relaxed);
        loop {
            let (lo, hi) = (cur >> 32, cur & 0xffff_ffff);
            if lo >= hi {
                return None;
            }
            let (next, c) = if front {
                ((lo + 1) << 32 | hi, lo)
            } else {
                (lo << 32 | (hi - 1), hi - 1)
            };
            match part.compare_exchange_weak(cur, next, Relaxed, Relaxed) {
                Ok(_) => return Some(c as usize),
                Err(now) => cur = now,
            }
        }
    };
    let nt = i.parts.len();
    while let Some(c) = take(&i.parts[t], true) {
        (job.f)(c);
    }
    for k in 1..nt {
        let part = &i.parts[(t + k) % nt];
        while let Some(c) = take(part, false) {
            debug_assert!(c < job.chunks);
            (job.f)(c);
        }
    }
}

fn helper(i: &PassInner, t: usize) {
    use std::sync::atomic::Ordering::*;
    let mut seen = 0u64;
    loop {
        // wait for the next pass: spin for a while, then park
        let since = std::time::Instant::now();
        let mut e = i.epoch.load(Acquire);
        while e == seen {
            if since.elapsed() < SPIN {
                for _ in 0..64 {
                    std::hint::spin_loop();
                }
                // let a thread with work have the core (more threads than cores)
                std::thread::yield_now();
            } else {
                let mut parked = i.parked.lock().unwrap_or_else(|e| e.into_inner());
                *parked += 1;
                // the epoch is read again under the lock, which `run` takes before it
                // notifies: a pass published after this read is not missed
                while i.epoch.load(Acquire) == seen {
                    parked = i.wake.wait(parked).unwrap_or_else(|e| e.into_inner());
                }
                *parked -= 1;
            }
            e = i.epoch.load(Acquire);
        }
        seen = e;
        if i.stop.load(Acquire) {
            return;
        }
        // SAFETY: `run` stored a job valid until every helper has counted itself done
        // below, and published it with the epoch just read (acquire)
        let job = unsafe { &*i.job.load(Relaxed) };
        if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| claim(i, job, t))).is_err() {
            i.panicked.store(true, Relaxed);
        }
        i.done.fetch_add(1, Release);
    }
}

impl Drop for Passes {
    fn drop(&mut self) {
        use std::sync::atomic::Ordering::*;
        self.inner.stop.store(true, Release);
        self.inner.epoch.fetch_add(1, Release);
        drop(self.inner.parked.lock().unwrap_or_else(|e| e.into_inner()));
        self.inner.wake.notify_all();
        for h in self.helpers.drain(..) {
            let _ = h.join();
        }
    }
}

/// The process-wide pool (all cores) for parallel work outside an engine, such as
/// [`crate::text::format_rows`]: rayon's own global pool cannot be rebuilt after a
/// fork.
pub fn shared() -> &'static Pool {
    static SHARED: OnceLock<Pool> = OnceLock::new();
    SHARED.get_or_init(|| Pool::new(0).expect("the process-wide worker threads"))
}

#[cfg(test)]
mod pass_tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

    /// Every chunk runs exactly once, for chunk counts below, at and above the thread
    /// count (and none), pass after pass, with 0 to 3 helpers; the writes of every
    /// chunk are visible when `run` returns.
    #[test]
    fn every_chunk_runs_once_per_pass() {
        for helpers in 0..4 {
            let ps = Passes::new(helpers).unwrap();
            for chunks in [0, 1, 2, 3, 7, 157, 1000] {
                let hits: Vec<AtomicUsize> = (0..chunks).map(|_| AtomicUsize::new(0)).collect();
                for pass in 1..=20 {
                    ps.run(chunks, &|c| {
                        hits[c].fetch_add(1, Relaxed);
                    });
                    assert!(
                        hits.iter().all(|h| h.load(Relaxed) == pass),
                        "{helpers} helpers, {chunks} chunks, pass {pass}"
                    );
                }
            }
        }
    }

    /// Helpers that have parked (no pass for longer than they spin) still take the
    /// next pass.
    #[test]
    fn parked_helpers_wake_for_the_next_pass() {
        let ps = Passes::new(2).unwrap();
        let sum = AtomicUsize::new(0);
        for _ in 0..3 {
            std::thread::sleep(SPIN * 4);
            ps.run(64, &|c| {
                sum.fetch_add(c, Relaxed);
            });
        }
        assert_eq!(sum.load(Relaxed), 3 * (63 * 64 / 2));
    }

    /// A chunk that panics on a helper or on the caller makes `run` panic after every
    /// other chunk has finished, and the helpers take the next pass.
    #[test]
    fn a_panicking_chunk_panics_the_pass() {
        let ps = Passes::new(1).unwrap();
        for bad in [0, 63] {
            let done = AtomicUsize::new(0);
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                ps.run(64, &|c| {
                    if c == bad {
                        panic!("chunk {c}");
                    }
                    done.fetch_add(1, Relaxed);
                })
            }));
            assert!(r.is_err());
            assert_eq!(done.load(Relaxed), 63);
        }
        let n = AtomicUsize::new(0);
        ps.run(10, &|_| {
            n.fetch_add(1, Relaxed);
        });
        assert_eq!(n.load(Relaxed), 10);
    }
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;
    use rayon::prelude::*;

    /// A pool used before a fork still runs parallel work in the child: the child sums
    /// on its pool and exits with the code of the result, the parent waits for it. The
    /// child is killed by an alarm if the pass hangs (which it did before the pool
    /// remembered its process).
    #[test]
    fn a_pool_runs_in_a_forked_child() {
        // the process-wide pool made before the fork: another test thread may be making
        // it at the moment of the fork otherwise, and the child would find it half made
        // (a lazily made static is not safe across fork while it is being made)
        let _ = shared().current_num_threads();
        let pool = Pool::new(2).unwrap();
        let stale = Pool::new(2).unwrap();
        stale.passes().run(4, &|_| {});
        let sum = |p: &Pool| p.install(|| (0..10_000u64).into_par_iter().sum::<u64>());
        assert_eq!(sum(&pool), 49_995_000);
        pool.passes().run(4, &|_| {});
        // SAFETY: the child only uses and drops pools (which start threads).
        unsafe {
            crate::mem::assert_in_forked_child(20, "the child did not finish its pass", || {
                // a pool never used in the child is dropped without waiting for the
                // parent's threads
                drop(stale);
                let hits = std::sync::atomic::AtomicUsize::new(0);
                pool.passes().run(100, &|_| {
                    hits.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                });
                sum(&pool) == 49_995_000 && sum(shared()) == 49_995_000 && hits.into_inner() == 100
            });
        }
        // the parent's pool is still the one it built
        assert_eq!(sum(&pool), 49_995_000);
    }
}
