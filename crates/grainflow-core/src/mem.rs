//! Memory placement of the engine's large arrays.

/// Ask the kernel to back the 2 MiB-aligned interior of `v`'s memory with transparent
/// huge pages (Linux: `madvise(MADV_HUGEPAGE)`, then `MADV_COLLAPSE` for the pages
/// already touched, Linux 6.1 on). The passes read and write tens of MB in many streams
/// and scattered slots at once; with 4 KiB pages many of those accesses miss the TLB
/// (80k bench: 7 to 8 % off the step with the pair slots and histories on huge pages).
/// Best effort: arrays under 2 MiB, other systems, a kernel with huge pages off and
/// refusals are left as they are. The contents do not change. Off when [`HUGE_PAGES`]
/// is false.
pub fn advise_huge<T>(v: &[T]) {
    #[cfg(target_os = "linux")]
    {
        let bytes = std::mem::size_of_val(v);
        if bytes < PAGE || !HUGE_PAGES.load(std::sync::atomic::Ordering::Relaxed) {
            return;
        }
        let start = v.as_ptr() as usize;
        let lo = start.div_ceil(PAGE) * PAGE;
        let hi = (start + bytes) / PAGE * PAGE;
        if hi <= lo {
            return;
        }
        // SAFETY: the range lies inside the allocation of `v`; these advices change
        // how the kernel backs the pages, never their contents.
        unsafe {
            let p = lo as *mut libc::c_void;
            libc::madvise(p, hi - lo, libc::MADV_HUGEPAGE);
            libc::madvise(p, hi - lo, libc::MADV_COLLAPSE);
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = v;
}

/// Whether [`advise_huge`] acts (process-wide; for comparisons).
pub static HUGE_PAGES: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(true);

/// A global allocator for programs built on the engine: allocations of 1 MiB or more are
/// rounded up to a size class of whole 2 MiB pages (`size_class`), aligned to 2 MiB and
/// advised onto huge pages before first use (so also arrays of 1 to 4 MiB, such as the
/// particles' state of an 80k bed, get whole huge pages); everything else goes to the
/// system allocator unchanged. The choice depends on the size alone, so `dealloc` and
/// `realloc` see the same layout.
///
/// Freed large blocks are kept for reuse by a later request of the same class
/// (`Reuse`): a neighbour-list build allocates the new list and the permuted particle
/// arrays (about 550 MB on a bed of 1e6 particles) and then frees the old ones, and
/// memory fresh from the system has to be faulted in and zeroed page by page (on this
/// project's virtual machine the first build after the set-up cost 1200 ns per particle
/// at 1e6 particles, later ones 350 to 420 ns). While kept, a block is advised as free
/// to reclaim (`MADV_FREE`, see `advise_lazy_free`), so the kernel can take it back
/// when short of memory.
pub struct HugeAlloc;

/// Allocations from this size on go to whole huge pages.
const LARGE: usize = 1 << 20;
/// A transparent huge page on x86-64 Linux (2 MiB).
const PAGE: usize = 2 << 20;

/// The block size of a large request of `size` bytes: whole pages, and above 32 pages a
/// multiple of 1/16 of the power of two at or below the size (at most 1/16 more), so
/// that arrays whose length changes a little from one list build to the next (the
/// list's pairs) still fall into the same class and reuse the same block.
fn size_class(size: usize) -> usize {
    let pages = size.div_ceil(PAGE);
    // the power of two at or below the page count, over 16
    let grain = ((1usize << (usize::BITS - 1 - pages.leading_zeros())) / 16).max(1);
    pages.div_ceil(grain) * grain * PAGE
}

/// Freed large blocks kept for reuse, newest last. The cache holds at most [`SLOTS`]
/// blocks and never more bytes than the large blocks in use (so at most twice the
/// process's large memory is reserved, as during a list build); the oldest blocks go
/// back to the system first.
struct Reuse {
    /// (block size, address) of the kept blocks.
    blocks: [(usize, usize); SLOTS],
    len: usize,
    /// Bytes in `blocks`.
    kept: usize,
    /// Bytes of large blocks handed out and not yet freed.
    live: usize,
}

/// Blocks the reuse cache holds at most.
const SLOTS: usize = 48;

static REUSE: std::sync::Mutex<Reuse> = std::sync::Mutex::new(Reuse {
    blocks: [(0, 0); SLOTS],
    len: 0,
    kept: 0,
    live: 0,
});

impl Reuse {
    fn lock() -> std::sync::MutexGuard<'static, Reuse> {
        #[cfg(target_os = "linux")]
        fork_guard::register();
        REUSE.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// A kept block of `size` bytes (the newest), if any.
    fn take(&mut self, size: usize) -> Option<*mut u8> {
        let k = (0..self.len).rev().find(|&k| self.blocks[k].0 == size)?;
        let (_, addr) = self.blocks[k];
        self.blocks.copy_within(k + 1..self.len, k);
        self.len -= 1;
        self.kept -= size;
        Some(addr as *mut u8)
    }

    /// Keep a freed block (the oldest kept ones make room), then give back the oldest
    /// until the cache holds no more than is in use; returns the blocks to be freed.
    fn keep(&mut self, size: usize, addr: usize, out: &mut [(usize, usize); SLOTS + 1]) -> usize {
        let mut n = 0;
        if size <= self.live {
            if self.len == SLOTS {
                out[n] = self.evict_oldest();
                n += 1;
            }
            self.blocks[self.len] = (size, addr);
            self.len += 1;
            self.kept += size;
        } else {
            out[n] = (size, addr);
            n += 1;
        }
        while self.kept > self.live {
            out[n] = self.evict_oldest();
            n += 1;
        }
        n
    }

    fn evict_oldest(&mut self) -> (usize, usize) {
        let b = self.blocks[0];
        self.blocks.copy_within(1..self.len, 0);
        self.len -= 1;
        self.kept -= b.0;
        b
    }
}

/// The reuse cache across `fork`: a child copies only the forking thread, so a lock
/// that another thread held at that moment would stay held in the child, and its first
/// large allocation would wait forever. The forking thread takes the lock before the
/// fork (`pthread_atfork`) and parent and child release it after, so the child starts
/// with the cache consistent and unlocked.
#[cfg(target_os = "linux")]
mod fork_guard {
    use super::{Reuse, REUSE};
    use std::cell::RefCell;
    use std::sync::MutexGuard;

    thread_local! {
        static HELD: RefCell<Option<MutexGuard<'static, Reuse>>> = const { RefCell::new(None) };
    }

    extern "C" fn prepare() {
        let g = REUSE.lock().unwrap_or_else(|e| e.into_inner());
        HELD.with(|h| *h.borrow_mut() = Some(g));
    }

    extern "C" fn release() {
        HELD.with(|h| drop(h.borrow_mut().take()));
    }

    /// Install the handlers (once per process; a child inherits them).
    pub(super) fn register() {
        static ONCE: std::sync::Once = std::sync::Once::new();
        // SAFETY: the handlers only lock and unlock the cache's mutex, on the thread
        // that forks (and in the child, its copy of it).
        ONCE.call_once(|| unsafe {
            libc::pthread_atfork(Some(prepare), Some(release), Some(release));
        });
    }
}

impl HugeAlloc {
    fn big(layout: std::alloc::Layout) -> Option<std::alloc::Layout> {
        (layout.size() >= LARGE && layout.align() <= PAGE)
            .then(|| std::alloc::Layout::from_size_align(size_class(layout.size()), PAGE).ok())
            .flatten()
    }

    /// Bytes of freed large blocks kept for reuse, and of large blocks in use.
    pub fn reuse_bytes() -> (usize, usize) {
        let r = Reuse::lock();
        (r.kept, r.live)
    }
}

// SAFETY: every call is passed to `System` with a valid layout; a large layout is
// replaced by the same class-sized, page-aligned layout in `alloc`, `alloc_zeroed` and
// `dealloc` alike (it depends only on the requested size; requests aligned to more than
// a page go to the system as they are), and a kept block is only handed out again for a
// request of the same class, so it is freed with the layout it was allocated with.
unsafe impl std::alloc::GlobalAlloc for HugeAlloc {
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        match Self::big(layout) {
            Some(l) => {
                let kept = {
                    let mut r = Reuse::lock();
                    r.live += l.size();
                    r.take(l.size())
                };
                if let Some(p) = kept {
                    return p;
                }
                let p = std::alloc::System.alloc(l);
                if p.is_null() {
                    let mut r = Reuse::lock();
                    r.live = r.live.saturating_sub(l.size());
                } else {
                    advise_fresh(p, l.size());
                }
                p
            }
            None => std::alloc::System.alloc(layout),
        }
    }
    unsafe fn alloc_zeroed(&self, layout: std::alloc::Layout) -> *mut u8 {
        if Self::big(layout).is_none() {
            return std::alloc::System.alloc_zeroed(layout);
        }
        // after the advice, so the zeroing faults a fresh block in as huge pages
        let p = self.alloc(layout);
        if !p.is_null() {
            std::ptr::write_bytes(p, 0, layout.size());
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
        match Self::big(layout) {
            Some(l) => {
                // before the block can be handed out again (under the lock below)
                advise_lazy_free(ptr, l.size());
                let mut out = [(0usize, 0usize); SLOTS + 1];
                let n = {
                    let mut r = Reuse::lock();
                    r.live = r.live.saturating_sub(l.size());
                    r.keep(l.size(), ptr as usize, &mut out)
                };
                for &(size, addr) in &out[..n] {
                    let lo = std::alloc::Layout::from_size_align_unchecked(size, PAGE);
                    std::alloc::System.dealloc(addr as *mut u8, lo);
                }
            }
            None => std::alloc::System.dealloc(ptr, layout),
        }
    }
}

/// `madvise(MADV_FREE)` on a freed large block (2 MiB-aligned, whole pages): the kernel
/// may take its pages back whenever it is short of memory, and until then they stay in
/// place, so a block reused soon after (the next list build's) is not faulted in again.
/// The reuse cache holds up to as many bytes as are in use (the previous build's
/// arrays): without this advice they would stay resident between builds, about half of
/// the process's memory on a large bed. The contents of a freed block are dead; a
/// reused block is zeroed by `alloc_zeroed` where zeros are asked for, and a page the
/// kernel took back reads as zeros. Off with [`LAZY_FREE`] false (for comparisons).
unsafe fn advise_lazy_free(p: *mut u8, bytes: usize) {
    #[cfg(target_os = "linux")]
    advise_block(p, bytes, libc::MADV_FREE, &LAZY_FREE);
    #[cfg(not(target_os = "linux"))]
    let _ = (p, bytes);
}

/// `madvise(advice)` on a whole block, where `on` is set.
#[cfg(target_os = "linux")]
unsafe fn advise_block(
    p: *mut u8,
    bytes: usize,
    advice: libc::c_int,
    on: &std::sync::atomic::AtomicBool,
) {
    if on.load(std::sync::atomic::Ordering::Relaxed) {
        libc::madvise(p as *mut libc::c_void, bytes, advice);
    }
}

/// Whether freed large blocks are advised as free to reclaim (see [`HugeAlloc`]):
/// process-wide, for comparisons.
pub static LAZY_FREE: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(true);

/// `madvise(MADV_HUGEPAGE)` on a fresh 2 MiB-aligned block (no collapse: the pages are
/// backed by huge pages as they are first touched).
unsafe fn advise_fresh(p: *mut u8, bytes: usize) {
    #[cfg(target_os = "linux")]
    advise_block(p, bytes, libc::MADV_HUGEPAGE, &HUGE_PAGES);
    #[cfg(not(target_os = "linux"))]
    let _ = (p, bytes);
}

/// Tests: run `f` in a forked child (killed by an alarm after `secs`) and assert that it
/// returned true; `what` names the check in the failure message.
///
/// # Safety
/// As `fork` in a process with other threads: `f` may only do what is safe in such a
/// child (this crate's tests allocate and start threads there, as a Python
/// `multiprocessing` worker does).
#[cfg(all(test, target_os = "linux"))]
pub(crate) unsafe fn assert_in_forked_child(secs: u32, what: &str, f: impl FnOnce() -> bool) {
    let child = libc::fork();
    assert!(child >= 0, "fork failed");
    if child == 0 {
        libc::alarm(secs);
        let ok = f();
        libc::_exit(if ok { 0 } else { 3 });
    }
    let mut status = 0;
    assert_eq!(libc::waitpid(child, &mut status, 0), child);
    assert!(
        libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
        "{what} (child status {status:#x})"
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The advice keeps the contents of large, small and unaligned slices.
    #[test]
    fn advice_keeps_the_contents() {
        let v: Vec<u64> = (0..(3 << 20)).map(|k| k * 2654435761).collect();
        for (a, b) in [(0, v.len()), (7, v.len() - 3), (5, 1000), (0, 0)] {
            advise_huge(&v[a..b]);
        }
        assert!(v
            .iter()
            .enumerate()
            .all(|(k, &x)| x == k as u64 * 2654435761));
    }

    /// The allocator hands out large blocks 2 MiB-aligned, zeroed where asked, and
    /// small ones as the system does; a block can be written, grown and freed.
    #[test]
    fn huge_alloc_aligns_large_blocks() {
        use std::alloc::{GlobalAlloc, Layout};
        let a = HugeAlloc;
        unsafe {
            let l = Layout::from_size_align(3 << 20, 8).unwrap();
            let p = a.alloc_zeroed(l);
            assert!(!p.is_null() && (p as usize).is_multiple_of(PAGE));
            assert!((0..l.size()).step_by(4096).all(|k| *p.add(k) == 0));
            p.add(l.size() - 1).write(7);
            let q = a.realloc(p, l, 5 << 20);
            assert!(!q.is_null() && (q as usize).is_multiple_of(PAGE) && *q.add(l.size() - 1) == 7);
            a.dealloc(q, Layout::from_size_align(5 << 20, 8).unwrap());
            let s = Layout::from_size_align(100, 8).unwrap();
            let r = a.alloc(s);
            assert!(!r.is_null());
            a.dealloc(r, s);
        }
    }

    /// A fork while another thread holds the reuse cache's lock leaves the child a
    /// working allocator: the fork waits for the lock, and the child's large
    /// allocations go through (an alarm kills the child if they wait forever, as
    /// they did before the fork handlers).
    #[cfg(target_os = "linux")]
    #[test]
    fn a_fork_during_a_large_allocation_leaves_the_child_a_working_cache() {
        use std::alloc::{GlobalAlloc, Layout};
        let _ = HugeAlloc::reuse_bytes(); // the handlers are in place from here on
        let (tx, rx) = std::sync::mpsc::channel();
        let holder = std::thread::spawn(move || {
            let g = Reuse::lock();
            tx.send(()).unwrap();
            std::thread::sleep(std::time::Duration::from_millis(300));
            drop(g);
        });
        rx.recv().unwrap();
        // SAFETY: the child only allocates and frees a large block.
        unsafe {
            assert_in_forked_child(
                10,
                "the child's large allocation did not go through",
                || {
                    let l = Layout::from_size_align(8 << 20, 8).unwrap();
                    let p = HugeAlloc.alloc(l);
                    let ok = !p.is_null();
                    HugeAlloc.dealloc(p, l);
                    ok
                },
            );
        }
        holder.join().unwrap();
    }

    /// A freed large block that the cache keeps is left to the kernel to take back
    /// (`LazyFree` in `/proc/self/smaps_rollup` grows by its size) until it is handed
    /// out again; its reuse then works as before (zeroed where asked).
    #[cfg(target_os = "linux")]
    #[test]
    fn kept_blocks_are_free_to_reclaim() {
        use std::alloc::{GlobalAlloc, Layout};
        let lazy = || -> Option<usize> {
            let s = std::fs::read_to_string("/proc/self/smaps_rollup").ok()?;
            let l = s.lines().find(|l| l.starts_with("LazyFree:"))?;
            l.split_whitespace()
                .nth(1)?
                .parse::<usize>()
                .ok()
                .map(|kb| kb << 10)
        };
        let Some(before) = lazy() else {
            return; // a kernel without the figure: nothing to read
        };
        let a = HugeAlloc;
        unsafe {
            // a class no other test uses, and a block in use so that it is kept
            let hold = Layout::from_size_align(200 << 20, 8).unwrap();
            let h = a.alloc(hold);
            let l = Layout::from_size_align(77 << 20, 8).unwrap();
            let p = a.alloc(l);
            for k in (0..l.size()).step_by(4096) {
                p.add(k).write(1);
            }
            a.dealloc(p, l);
            let after = lazy().unwrap();
            assert!(
                after >= before + (70 << 20),
                "LazyFree {before} -> {after} B after freeing a 77 MiB block"
            );
            let q = a.alloc_zeroed(l);
            assert_eq!(q, p);
            assert!((0..l.size()).step_by(4096).all(|k| *q.add(k) == 0));
            a.dealloc(q, l);
            a.dealloc(h, hold);
        }
    }

    /// Size classes: whole pages, at most 1/16 above the request from 32 pages on, and
    /// one class for sizes that differ by less than that.
    #[test]
    fn size_classes_round_up_a_little() {
        assert_eq!(size_class(1 << 20), PAGE);
        assert_eq!(size_class(5 << 20), 3 * PAGE);
        for size in [(70 << 20) + 1, 139_000_000, 555_555_555, 3 << 30] {
            let c = size_class(size);
            assert!(
                c >= size
                    && c.is_multiple_of(PAGE)
                    && (c - size) as f64 <= size as f64 / 16.0 + PAGE as f64
            );
        }
        assert_eq!(size_class(139_000_000), size_class(139_700_000));
    }

    /// A freed large block is handed out again for a request of the same class (and
    /// zeroed where asked), not for another class; the cache never keeps more than is in
    /// use.
    #[test]
    fn freed_large_blocks_are_reused() {
        use std::alloc::{GlobalAlloc, Layout};
        let a = HugeAlloc;
        unsafe {
            // a block in use, so that the freed one is kept (the cache holds at most as
            // many bytes as are in use)
            let hold = Layout::from_size_align(300 << 20, 8).unwrap();
            let h = a.alloc(hold);
            let l = Layout::from_size_align(100 << 20, 8).unwrap();
            let p = a.alloc(l);
            p.write(9);
            a.dealloc(p, l);
            assert!(HugeAlloc::reuse_bytes().0 >= size_class(l.size()));
            // a slightly different length of the same class gets the same block, zeroed
            let l2 = Layout::from_size_align((100 << 20) - 4096, 8).unwrap();
            let q = a.alloc_zeroed(l2);
            assert_eq!(q, p);
            assert_eq!(*q, 0);
            a.dealloc(q, l2);
            a.dealloc(h, hold);
            // nothing in use: nothing kept
            let (kept, live) = HugeAlloc::reuse_bytes();
            assert!(kept <= live, "kept {kept} live {live}");
        }
    }
}
