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
/// rounded up to whole 2 MiB pages, aligned to 2 MiB and advised onto huge pages before
/// first use (so also arrays of 1 to 4 MiB, such as the particles' state of an 80k bed,
/// get whole huge pages); everything else goes to the system allocator unchanged. The
/// choice depends on the size alone, so `dealloc` and `realloc` see the same layout.
pub struct HugeAlloc;

/// Allocations from this size on go to whole huge pages.
const LARGE: usize = 1 << 20;
/// A transparent huge page on x86-64 Linux (2 MiB).
const PAGE: usize = 2 << 20;

impl HugeAlloc {
    fn big(layout: std::alloc::Layout) -> Option<std::alloc::Layout> {
        (layout.size() >= LARGE)
            .then(|| {
                std::alloc::Layout::from_size_align(
                    layout.size().div_ceil(PAGE) * PAGE,
                    layout.align().max(PAGE),
                )
                .ok()
            })
            .flatten()
    }
}

// SAFETY: every call is passed to `System` with a valid layout; a large layout is
// replaced by the same rounded and aligned layout in `alloc`, `alloc_zeroed` and
// `dealloc` alike (it depends only on the requested size and alignment).
unsafe impl std::alloc::GlobalAlloc for HugeAlloc {
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        match Self::big(layout) {
            Some(l) => {
                let p = std::alloc::System.alloc(l);
                if !p.is_null() {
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
        // after the advice, so the zeroing faults the block in as huge pages
        let p = self.alloc(layout);
        if !p.is_null() {
            std::ptr::write_bytes(p, 0, layout.size());
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
        match Self::big(layout) {
            Some(l) => std::alloc::System.dealloc(ptr, l),
            None => std::alloc::System.dealloc(ptr, layout),
        }
    }
}

/// `madvise(MADV_HUGEPAGE)` on a fresh 2 MiB-aligned block (no collapse: the pages are
/// backed by huge pages as they are first touched).
unsafe fn advise_fresh(p: *mut u8, bytes: usize) {
    #[cfg(target_os = "linux")]
    if HUGE_PAGES.load(std::sync::atomic::Ordering::Relaxed) {
        libc::madvise(p as *mut libc::c_void, bytes, libc::MADV_HUGEPAGE);
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (p, bytes);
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
}
