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
    /// The process the threads belong to, and the pool.
    inner: Mutex<(u32, Arc<rayon::ThreadPool>)>,
}

fn build(threads: usize) -> Result<rayon::ThreadPool, rayon::ThreadPoolBuildError> {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build()
}

impl Pool {
    /// A pool of `threads` worker threads (0 = all cores).
    pub fn new(threads: usize) -> Result<Pool, rayon::ThreadPoolBuildError> {
        Ok(Pool {
            threads,
            inner: Mutex::new((std::process::id(), Arc::new(build(threads)?))),
        })
    }

    /// The pool's threads in this process: the same pool as before, or, the first time
    /// in a forked child, a new one with the same thread count. The parent's pool is
    /// left untouched in the child (dropping it would signal threads that are not
    /// there); it is memory the child does not use.
    pub fn get(&self) -> Arc<rayon::ThreadPool> {
        let mut g = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        let pid = std::process::id();
        if g.0 != pid {
            // the same thread count built once in the parent: a refusal here means the
            // child cannot start threads at all, and a pass there could not run
            let fresh = Arc::new(build(self.threads).expect("worker threads in a forked process"));
            std::mem::forget(std::mem::replace(&mut g.1, fresh));
            g.0 = pid;
        }
        g.1.clone()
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

/// The process-wide pool (all cores) for parallel work outside an engine, such as
/// [`crate::text::format_rows`]: rayon's own global pool cannot be rebuilt after a
/// fork.
pub fn shared() -> &'static Pool {
    static SHARED: OnceLock<Pool> = OnceLock::new();
    SHARED.get_or_init(|| Pool::new(0).expect("the process-wide worker threads"))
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
        let pool = Pool::new(2).unwrap();
        let sum = |p: &Pool| p.install(|| (0..10_000u64).into_par_iter().sum::<u64>());
        assert_eq!(sum(&pool), 49_995_000);
        // SAFETY: the child calls only the pool (which builds threads) and `_exit`;
        // the parent only waits.
        unsafe {
            let child = libc::fork();
            assert!(child >= 0, "fork failed");
            if child == 0 {
                libc::alarm(20);
                let ok = sum(&pool) == 49_995_000 && sum(shared()) == 49_995_000;
                libc::_exit(if ok { 0 } else { 3 });
            }
            let mut status = 0;
            assert_eq!(libc::waitpid(child, &mut status, 0), child);
            assert!(
                libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
                "the child did not finish its pass (status {status:#x})"
            );
        }
        // the parent's pool is still the one it built
        assert_eq!(sum(&pool), 49_995_000);
    }
}
