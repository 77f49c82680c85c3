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
        const HUGE: usize = 2 << 20;
        let bytes = std::mem::size_of_val(v);
        if bytes < HUGE || !HUGE_PAGES.load(std::sync::atomic::Ordering::Relaxed) {
            return;
        }
        let start = v.as_ptr() as usize;
        let lo = start.div_ceil(HUGE) * HUGE;
        let hi = (start + bytes) / HUGE * HUGE;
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
}
