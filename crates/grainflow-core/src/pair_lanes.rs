//! The pair pass in AVX-512 lanes for the most common laws: Hertz (with either damping
//! term) plus the Mindlin history spring (the LAMMPS `gran/hertz/history` model), and
//! the linear spring-dashpot plus the linear history spring (Cundall and Strack); one
//! material, no reach, no rolling or fractional state.
//!
//! The scalar pass ([`crate::sim`]'s `pair_chunk`) evaluates one contact at a time, and
//! each contact is a chain of long-latency operations (`sqrt(r²)`, `1/r`, the history
//! rotation's division and square root, the spring's square root, the Coulomb cap) that
//! the out-of-order window overlaps only with the next contact or two. Here a chunk's part
//! of the list is scanned eight entries at a time across rows (each lane's row from its
//! step's first row and a per-entry delta, `NeighborList::step_row` and `row_delta`; the
//! rows' positions from a window of particles); the touching pairs are compressed into a
//! queue, and the contact law runs on eight queued contacts at once, so eight chains
//! advance together.
//!
//! The lanes do the scalar code's operations in its order, without fused multiply-adds
//! and with the same IEEE square roots and divisions, so every lane's result is the
//! scalar result to the bit. `[R*, m*]` is computed from the particles as in the scalar
//! pass ([`reduced_pair`]). The few contacts whose scalar code takes a rare branch (a pair
//! whose `r` rounds to `R_i + R_j`, a history almost along the normal, two frozen
//! particles) are handed to the scalar code ([`contact_scalar`]). The results are then
//! retired in list order: history, the pair's slot in `pairs`, and the row sums, which
//! add the same numbers in the same order as the scalar pass.
//!
//! The gain is smaller than the lane count suggests (about 20 % of the pair pass on the
//! 80k bench on the Intel Xeon it was measured on, see
//! `docs/decisions/deterministic-forces.md`): the pass moves about 600 B per particle
//! and step, and that traffic, not the arithmetic, sets most of its time. (On CPUs
//! without AVX-512, `pair_lanes4` takes its place.) Its stores matter most (each waits in the store
//! buffer for its line), so every record is written with one masked vector store.

use crate::contact::{self, PairLaw, NK_HERTZ, NK_LINEAR, TK_LINEAR, TK_MINDLIN};
use crate::neighbor::{reduced_pair, NeighborList, PairData, LOCAL, PAIR_BLOCK};
use crate::sim::PairCtx;
use crate::vec3::*;
use std::arch::x86_64::*;

/// Queue capacity: the scan fills it row by row and the kernel empties it once it holds
/// [`FLUSH`] or more contacts (a branch that is almost never taken, so it is predicted),
/// eight at a time.
const QCAP: usize = 256;
/// The fill level at which the queue is emptied (a row adds at most eight per scan step,
/// so a row of any length fits: the check runs after every step of eight).
const FLUSH: usize = QCAP - 8;

/// The touching pairs waiting for the contact kernel (structure of arrays).
#[repr(C, align(64))]
struct Queue {
    k: [u32; QCAP],
    i: [u32; QCAP],
    j: [u32; QCAP],
    dx: [f64; QCAP],
    dy: [f64; QCAP],
    dz: [f64; QCAP],
    len: usize,
}

// the kernel loads the queue with aligned vector loads at multiples of eight entries
const _: () = {
    use std::mem::offset_of;
    assert!(offset_of!(Queue, k) % 32 == 0 && offset_of!(Queue, i) % 32 == 0);
    assert!(offset_of!(Queue, j) % 32 == 0 && offset_of!(Queue, dx) % 64 == 0);
    assert!(offset_of!(Queue, dy) % 64 == 0 && offset_of!(Queue, dz) % 64 == 0);
};

/// One contact the scalar way (the scalar pass's code for this law, to the bit): the
/// pair data, the new tangential history in `ph`, and whether the pair adds its `cross`
/// to the row's torque sum (a pair in reach but apart does not).
#[inline(never)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn contact_scalar<const LIN: bool>(
    law: &PairLaw,
    dt: f64,
    dx: V3,
    r2: f64,
    rs: f64,
    vel: (V3, V3, V3, V3),
    radii: (f64, f64),
    [reff, meff]: [f64; 2],
    ph: &mut V3,
) -> (PairData, bool) {
    let r = r2.sqrt();
    let u = 1.0 / r;
    let nrm = scale(dx, u);
    let delta = rs - r;
    if delta <= 0.0 {
        let (fa, _) = contact::apart(law, delta, reff, false);
        *ph = [0.0; 3];
        let pd = PairData {
            force: scale(nrm, -fa),
            cross: [0.0; 3],
        };
        return (pd, false);
    }
    let (vn, vt) = crate::sim::contact_velocity(vel, radii, dx, u, nrm);
    let mut h = [ph[0], ph[1], ph[2], 0.0];
    let xi = contact::tangential::spring::rotate_dx(hist_t(&h), dx, r2);
    let args = (law, delta, xi, (vn, vt), meff, reff);
    let cf = if LIN {
        let (law, delta, xi, v, meff, reff) = args;
        contact::evaluate_k::<NK_LINEAR, TK_LINEAR>(law, delta, xi, v, meff, reff, &mut h, dt, 0.0)
    } else {
        let (law, delta, xi, v, meff, reff) = args;
        contact::evaluate_k::<NK_HERTZ, TK_MINDLIN>(law, delta, xi, v, meff, reff, &mut h, dt, 0.0)
    };
    *ph = [h[0], h[1], h[2]];
    let pd = PairData {
        force: add(scale(nrm, cf.fn_mag), cf.ft),
        cross: cross(nrm, cf.ft),
    };
    (pd, true)
}

/// The rows' state for the lanes of a scan step or a kernel batch. Their rows are `i0`
/// and the few after it (the list and the queue are in row order), so a lane fewer than
/// five rows after `i0` reads its row's state from the window of particles `i0..i0 + 8`
/// by a permute; the other lanes (`far`), and every lane at the bed's last rows, are
/// gathered.
struct RowWindow {
    i0: usize,
    /// The lanes' rows, and three times them (gather offsets of `[f64; 3]` arrays).
    iv: __m256i,
    i3: __m256i,
    /// Window offsets: the row (`d1`) and its x, y, z in a `[f64; 3]` window.
    d1: __m512i,
    ix: __m512i,
    iy: __m512i,
    iz: __m512i,
    /// Whether the window lies within the bed.
    inside: bool,
    far: __mmask8,
}

impl RowWindow {
    /// The window of rows `iv` (lanes in `m`) from `i0`, in a bed of `n` particles.
    #[inline(always)]
    unsafe fn new(i0: usize, iv: __m256i, m: __mmask8, n: usize) -> RowWindow {
        let three = _mm256_set1_epi32(3);
        let dv = _mm256_sub_epi32(iv, _mm256_set1_epi32(i0 as i32));
        let ix = _mm512_cvtepu32_epi64(_mm256_mullo_epi32(dv, three));
        let one64 = _mm512_set1_epi64(1);
        let iy = _mm512_add_epi64(ix, one64);
        let inside = i0 + 8 <= n;
        RowWindow {
            i0,
            iv,
            i3: _mm256_mullo_epi32(iv, three),
            d1: _mm512_cvtepu32_epi64(dv),
            ix,
            iy,
            iz: _mm512_add_epi64(iy, one64),
            inside,
            far: if inside {
                m & _mm256_cmpgt_epu32_mask(dv, _mm256_set1_epi32(4))
            } else {
                m
            },
        }
    }

    /// The lanes' rows of an array of `[f64; 3]` (as `f64`), as x, y, z.
    #[inline(always)]
    unsafe fn vec3(&self, p: *const f64) -> (__m512d, __m512d, __m512d) {
        let zero = _mm512_setzero_pd();
        let (mut x, mut y, mut z) = if self.inside {
            let a = _mm512_loadu_pd(p.add(3 * self.i0));
            let b = _mm512_loadu_pd(p.add(3 * self.i0 + 8));
            (
                _mm512_permutex2var_pd(a, self.ix, b),
                _mm512_permutex2var_pd(a, self.iy, b),
                _mm512_permutex2var_pd(a, self.iz, b),
            )
        } else {
            (zero, zero, zero)
        };
        if self.far != 0 {
            x = _mm512_mask_i32gather_pd::<8>(x, self.far, self.i3, p);
            y = _mm512_mask_i32gather_pd::<8>(y, self.far, self.i3, p.add(1));
            z = _mm512_mask_i32gather_pd::<8>(z, self.far, self.i3, p.add(2));
        }
        (x, y, z)
    }

    /// The lanes' rows of an array of `f64`.
    #[inline(always)]
    unsafe fn scalar(&self, p: *const f64) -> __m512d {
        let mut v = if self.inside {
            _mm512_permutexvar_pd(self.d1, _mm512_loadu_pd(p.add(self.i0)))
        } else {
            _mm512_setzero_pd()
        };
        if self.far != 0 {
            v = _mm512_mask_i32gather_pd::<8>(v, self.far, self.iv, p);
        }
        v
    }
}

/// What the retire step writes: the chunk's history slice (index `k - base`) and row
/// sums (index `i - first`; in the compact layout the rows' own sums go to
/// [`Local::own`] instead and reach the row sums at the chunk's end), and the running
/// sums of the current row (lanes x, y, z; the fourth stays +0).
struct Retire<'a> {
    base: usize,
    first: usize,
    hist: &'a mut [V3],
    fsums: &'a mut [V3],
    csums: &'a mut [V3],
    /// The adds of the pairs within the chunk (compact layout only).
    local: &'a mut Local,
    row: usize,
    f: __m256d,
    c: __m256d,
}

/// The compact layout's adds (`NeighborList::local_adds`): per row of the chunk, as
/// `[F x, y, z, +0, n x F_t x, y, z, +0]`, what the chunk's earlier rows add to it
/// through their pairs within the chunk (F negated), added to the row's own sums when
/// the chunk is done (the scalar pass's `acc + own`). Rows `CHUNK..CHUNK + 8` take the
/// adds of the pairs between chunks, never read: every contact adds somewhere, without
/// a branch. One 64-byte entry per row, so that a contact stores as many times as in
/// the full layout and a load takes the value of the store before it.
#[repr(C, align(64))]
struct Local {
    acc: [[f64; 8]; PAIR_BLOCK + 8],
    /// The rows' own sums in the compact layout, `[F, +0, n x F_t, +0]` (what the
    /// full layout writes straight into the row sums), zero between chunks.
    own: [[f64; 8]; PAIR_BLOCK],
}

/// The pair pass over the rows `first..last` (one chunk) in lanes.
///
/// `touched` and `hist` are the chunk's slices of the per-pair arrays (index `k - base`,
/// `base = row_start[first]`); `fsums`/`csums` its rows' sums (index `i - first`).
///
/// # Safety
/// The CPU has AVX-512 F, VL, BW and DQ; the arrays fit 32-bit lane offsets
/// (`sim::lanes_fit`); the chunk alone owns its rows,
/// their pairs and their slots in `pairs` (as in the scalar pass); every `j` and shift
/// code of the list is valid.
#[target_feature(enable = "avx2,fma,bmi1,bmi2,avx512f,avx512vl,avx512bw,avx512dq")]
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn lanes_chunk<const LIN: bool, const LA: bool>(
    c: &PairCtx<'_>,
    first: usize,
    last: usize,
    touched: &mut [bool],
    hist: &mut [V3],
    fsums: &mut [V3],
    csums: &mut [V3],
) {
    let base = c.row_start[first] as usize;
    let end = c.row_start[last] as usize;
    assert!(end - base <= touched.len() && end - base <= hist.len());
    assert!(end <= c.jv.len() && end <= c.shift.len());
    assert!(fsums.len() >= last - first && csums.len() >= last - first);
    assert!(c.shifts.len() == 27);
    if !LA {
        // rows without a contact keep these zeros; the others are written by the retire
        fsums[..last - first].fill([0.0; 3]);
        csums[..last - first].fill([0.0; 3]);
    }
    QUEUE.with_borrow_mut(|q| {
        LOCAL_SUMS.with_borrow_mut(|a| {
            lanes_rows::<LIN, LA>(c, first, last, base, q, a, hist, fsums, csums, touched)
        })
    });
}

thread_local! {
    /// Each worker thread's adds of the compact layout, zero between chunks.
    static LOCAL_SUMS: std::cell::RefCell<Box<Local>> =
        std::cell::RefCell::new(Box::new(Local {
            acc: [[0.0; 8]; PAIR_BLOCK + 8],
            own: [[0.0; 8]; PAIR_BLOCK],
        }));
    /// Each worker thread's queue, zeroed once (not per chunk: 9 KB).
    static QUEUE: std::cell::RefCell<Box<Queue>> = std::cell::RefCell::new(Box::new(Queue {
        k: [0; QCAP],
        i: [0; QCAP],
        j: [0; QCAP],
        dx: [0.0; QCAP],
        dy: [0.0; QCAP],
        dz: [0.0; QCAP],
        len: 0,
    }));
}

/// The scan of [`lanes_chunk`] with this thread's queue (entries from an earlier chunk
/// are stale but initialised: the kernel's lanes past the queue's length read them and
/// mask them off).
///
/// # Safety
/// As for [`lanes_chunk`].
#[target_feature(enable = "avx2,fma,bmi1,bmi2,avx512f,avx512vl,avx512bw,avx512dq")]
#[allow(clippy::too_many_arguments)]
unsafe fn lanes_rows<const LIN: bool, const LA: bool>(
    c: &PairCtx<'_>,
    first: usize,
    last: usize,
    base: usize,
    q: &mut Queue,
    local: &mut Local,
    hist: &mut [V3],
    fsums: &mut [V3],
    csums: &mut [V3],
    touched: &mut [bool],
) {
    q.len = 0;
    let mut out = Retire {
        base,
        first,
        hist,
        fsums,
        csums,
        local,
        row: usize::MAX,
        f: _mm256_setzero_pd(),
        c: _mm256_setzero_pd(),
    };
    let posp = c.pos.as_ptr() as *const f64;
    let radp = c.radius.as_ptr();
    let shp = c.shifts.as_ptr() as *const f64;
    let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let three = _mm256_set1_epi32(3);
    let no_shift = _mm256_set1_epi32(NeighborList::NO_SHIFT as i32);
    let zero = _mm512_setzero_pd();
    let end = c.row_start[last] as usize;
    assert!(c.step_row.len() == c.jv.len().div_ceil(8) && c.row_delta.len() == c.jv.len());
    // the list eight entries at a time, across rows: steps on the grid of eight entries
    // (the chunk's first and last steps masked to its entries)
    let mut k0 = base & !7;
    while k0 < end {
        let lo = base.saturating_sub(k0);
        let hi = (end - k0).min(8);
        let m = (((1u32 << hi) - 1) & !((1u32 << lo) - 1)) as __mmask8;
        // each lane's row: the step's first row plus the entry's delta
        let i0 = *c.step_row.get_unchecked(k0 / 8) as usize;
        let dv = _mm256_cvtepu8_epi32(_mm_maskz_loadu_epi8(
            m as __mmask16,
            c.row_delta.as_ptr().add(k0) as *const i8,
        ));
        let mut iv = _mm256_add_epi32(_mm256_set1_epi32(i0 as i32), dv);
        if _mm256_mask_cmpeq_epi32_mask(m, dv, _mm256_set1_epi32(255)) != 0 {
            // many empty rows within the step: each lane's row by a search (rare)
            let mut rows = [0i32; 8];
            for (l, r) in rows.iter_mut().enumerate() {
                if m >> l & 1 != 0 {
                    let k = (k0 + l) as u32;
                    *r = (c.row_start[..c.n + 1].partition_point(|&x| x <= k) - 1) as i32;
                }
            }
            iv = _mm256_loadu_si256(rows.as_ptr() as *const __m256i);
        }
        // the rows' position and radius (see `RowWindow`)
        let win = RowWindow::new(i0, iv, m, c.n);
        let (xx, xy, xz) = win.vec3(posp);
        let ri = win.scalar(radp);
        // the history of these eight entries, which the kernel reads once the queue
        // is full (a prefetch never faults; past the chunk's ends it reads nothing)
        let hp =
            (out.hist.as_ptr() as *const i8).wrapping_add(k0.wrapping_sub(base).wrapping_mul(24));
        _mm_prefetch::<_MM_HINT_T0>(hp);
        _mm_prefetch::<_MM_HINT_T0>(hp.wrapping_add(64));
        _mm_prefetch::<_MM_HINT_T0>(hp.wrapping_add(128));
        let jj = _mm256_maskz_loadu_epi32(m, c.jv.as_ptr().add(k0) as *const i32);
        let j3 = _mm256_mullo_epi32(jj, three);
        let gx = _mm512_mask_i32gather_pd::<8>(zero, m, j3, posp);
        let gy = _mm512_mask_i32gather_pd::<8>(zero, m, j3, posp.add(1));
        let gz = _mm512_mask_i32gather_pd::<8>(zero, m, j3, posp.add(2));
        let rj = _mm512_mask_i32gather_pd::<8>(zero, m, jj, radp);
        let mut dx = _mm512_sub_pd(xx, gx);
        let mut dy = _mm512_sub_pd(xy, gy);
        let mut dz = _mm512_sub_pd(xz, gz);
        let sh = _mm256_cvtepu8_epi32(_mm_maskz_loadu_epi8(
            m as __mmask16,
            c.shift.as_ptr().add(k0) as *const i8,
        ));
        let ms = _mm256_mask_cmpneq_epi32_mask(m, sh, no_shift);
        if ms != 0 {
            let s3 = _mm256_mullo_epi32(sh, three);
            let sx = _mm512_mask_i32gather_pd::<8>(zero, ms, s3, shp);
            let sy = _mm512_mask_i32gather_pd::<8>(zero, ms, s3, shp.add(1));
            let sz = _mm512_mask_i32gather_pd::<8>(zero, ms, s3, shp.add(2));
            dx = _mm512_mask_sub_pd(dx, ms, dx, sx);
            dy = _mm512_mask_sub_pd(dy, ms, dy, sy);
            dz = _mm512_mask_sub_pd(dz, ms, dz, sz);
        }
        let r2 = _mm512_add_pd(
            _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
            _mm512_mul_pd(dz, dz),
        );
        let rs = _mm512_add_pd(ri, rj);
        // the scalar test is `r2 >= rs * rs` for apart, so NaN counts as touching
        let t = _mm512_mask_cmp_pd_mask::<_CMP_NGE_UQ>(m, r2, _mm512_mul_pd(rs, rs));
        let tp = (touched.as_mut_ptr() as *mut i8).wrapping_add(k0.wrapping_sub(base));
        let was = _mm_mask_test_epi8_mask(
            m as __mmask16,
            _mm_maskz_loadu_epi8(m as __mmask16, tp),
            _mm_set1_epi8(-1),
        ) as __mmask8;
        let ended = was & !t;
        if ended != 0 {
            // contacts that ended since the last step: clear what they left
            let mut b = ended;
            while b != 0 {
                let l = b.trailing_zeros() as usize;
                b &= b - 1;
                let k = k0 + l;
                touched[k - base] = false;
                out.hist[k - base] = [0.0; 3];
                let sa = *c.rev_pos.get_unchecked(k);
                if sa != LOCAL {
                    *c.pairs_ptr.0.add(sa as usize) = PairData::default();
                }
            }
        }
        let formed = t & !was;
        if formed != 0 {
            _mm_mask_storeu_epi8(tp, formed as __mmask16, _mm_set1_epi8(1));
        }
        if t != 0 {
            let n = q.len;
            let kv = _mm256_add_epi32(_mm256_set1_epi32(k0 as i32), lane);
            _mm256_storeu_si256(
                q.k.as_mut_ptr().add(n) as *mut __m256i,
                _mm256_maskz_compress_epi32(t, kv),
            );
            _mm256_storeu_si256(
                q.i.as_mut_ptr().add(n) as *mut __m256i,
                _mm256_maskz_compress_epi32(t, iv),
            );
            _mm256_storeu_si256(
                q.j.as_mut_ptr().add(n) as *mut __m256i,
                _mm256_maskz_compress_epi32(t, jj),
            );
            _mm512_storeu_pd(q.dx.as_mut_ptr().add(n), _mm512_maskz_compress_pd(t, dx));
            _mm512_storeu_pd(q.dy.as_mut_ptr().add(n), _mm512_maskz_compress_pd(t, dy));
            _mm512_storeu_pd(q.dz.as_mut_ptr().add(n), _mm512_maskz_compress_pd(t, dz));
            q.len = n + t.count_ones() as usize;
            if q.len >= FLUSH {
                flush::<LIN, LA>(c, q, false, &mut out);
            }
        }
        k0 += 8;
    }
    flush::<LIN, LA>(c, q, true, &mut out);
    if LA {
        // every row: what the chunk's earlier rows added to it plus its own sums (the
        // scalar pass's `acc + own`), and the adds back to zero for the next chunk
        let len = last - first;
        let loc = &mut *out.local;
        // (lanes 3 and 7 are +0 in both)
        for (a, o) in loc.acc[..len].iter_mut().zip(&mut loc.own[..len]) {
            *o = std::array::from_fn(|l| a[l] + o[l]);
            *a = [0.0; 8];
        }
        let own = &mut loc.own[..len];
        write_sums(out.fsums, own, 0, c.stream_sums);
        write_sums(out.csums, own, 4, c.stream_sums);
        own.fill([0.0; 8]);
        if c.stream_sums {
            // the streaming stores are ordered before the pass's end is signalled
            _mm_sfence();
        }
    }
}

/// Write lanes `lane..lane + 3` of each row of `own` into `dst` (a block's row sums).
/// With `stream`, the rows that fill whole 64-byte lines of `dst` (eight rows, three
/// lines, from the first row that starts a line) go out with streaming stores, which
/// do not read the lines first; the rows before and after with plain stores.
///
/// # Safety
/// The CPU has AVX-512 F; `dst` holds at least `own.len()` rows.
#[target_feature(enable = "avx2,fma,bmi1,bmi2,avx512f,avx512vl,avx512bw,avx512dq")]
unsafe fn write_sums(dst: &mut [V3], own: &[[f64; 8]], lane: usize, stream: bool) {
    let len = own.len();
    let p = dst.as_mut_ptr() as *mut f64;
    let (lo, hi) = if stream {
        let r0 = (0..8)
            .find(|&r| (p as usize + 24 * r).is_multiple_of(64))
            .unwrap_or(len)
            .min(len);
        (r0, r0 + (len - r0) / 8 * 8)
    } else {
        (len, len)
    };
    for r in (0..lo).chain(hi..len) {
        dst[r] = [own[r][lane], own[r][lane + 1], own[r][lane + 2]];
    }
    #[repr(C, align(64))]
    struct Lines([f64; 24]);
    let mut buf = Lines([0.0; 24]);
    let mut r = lo;
    while r < hi {
        for k in 0..8 {
            buf.0[3 * k..3 * k + 3].copy_from_slice(&own[r + k][lane..lane + 3]);
        }
        for w in 0..3 {
            _mm512_stream_pd(
                p.add(3 * r + 8 * w),
                _mm512_load_pd(buf.0.as_ptr().add(8 * w)),
            );
        }
        r += 8;
    }
}

/// Run the kernel on the queue's full batches of eight (with `all`, also on the last,
/// partial one) and move what is left to the front.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn flush<const LIN: bool, const LA: bool>(
    c: &PairCtx<'_>,
    q: &mut Queue,
    all: bool,
    out: &mut Retire<'_>,
) {
    let full = q.len / 8 * 8;
    let mut o = 0;
    while o < full {
        kernel::<LIN, LA>(c, q, o, 0xff, out);
        o += 8;
    }
    let rest = q.len - full;
    if all {
        if rest > 0 {
            let m = ((1u16 << rest) - 1) as __mmask8;
            kernel::<LIN, LA>(c, q, full, m, out);
        }
        q.len = 0;
    } else {
        for l in 0..rest {
            q.k[l] = q.k[full + l];
            q.i[l] = q.i[full + l];
            q.j[l] = q.j[full + l];
            q.dx[l] = q.dx[full + l];
            q.dy[l] = q.dy[full + l];
            q.dz[l] = q.dz[full + l];
        }
        q.len = rest;
    }
}

/// The contact law on queue entries 0..8 (lanes in `m`), then their retire in order.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn kernel<const LIN: bool, const LA: bool>(
    c: &PairCtx<'_>,
    q: &Queue,
    o: usize,
    m: __mmask8,
    out: &mut Retire<'_>,
) {
    let base = out.base;
    let law = &c.table[0];
    let zero = _mm512_setzero_pd();
    let three = _mm256_set1_epi32(3);
    let ld = |a: &[f64; QCAP]| _mm512_load_pd(a.as_ptr().add(o));
    let (dx, dy, dz) = (ld(&q.dx), ld(&q.dy), ld(&q.dz));
    let kv = _mm256_load_si256(q.k.as_ptr().add(o) as *const __m256i);
    let iv = _mm256_load_si256(q.i.as_ptr().add(o) as *const __m256i);
    let jv = _mm256_load_si256(q.j.as_ptr().add(o) as *const __m256i);
    let j3 = _mm256_mullo_epi32(jv, three);
    let q3 = _mm256_mullo_epi32(_mm256_sub_epi32(kv, _mm256_set1_epi32(base as i32)), three);
    let vp = c.vel.as_ptr() as *const f64;
    let wp = c.omega.as_ptr() as *const f64;
    let rp = c.radius.as_ptr();
    let imp = c.inv_mass.as_ptr();
    let hp = out.hist.as_ptr() as *const f64;
    macro_rules! g {
        ($idx:expr, $p:expr) => {
            _mm512_mask_i32gather_pd::<8>(zero, m, $idx, $p)
        };
    }
    let (vjx, vjy, vjz) = (g!(j3, vp), g!(j3, vp.add(1)), g!(j3, vp.add(2)));
    let (wjx, wjy, wjz) = (g!(j3, wp), g!(j3, wp.add(1)), g!(j3, wp.add(2)));
    // the row side: the queue is in list order, so the lanes' rows are i0 and the few
    // rows after it (see `RowWindow`)
    let win = RowWindow::new(q.i[o] as usize, iv, m, c.n);
    let (vix, viy, viz) = win.vec3(vp);
    let (wix, wiy, wiz) = win.vec3(wp);
    let ri = win.scalar(rp);
    let imi = win.scalar(imp);
    let rj = g!(jv, rp);
    // r² and R_i + R_j again, as the scan computed them (the same operations, so the
    // same bits), instead of two more queue arrays to store and load
    let r2 = _mm512_add_pd(
        _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
        _mm512_mul_pd(dz, dz),
    );
    let rs = _mm512_add_pd(ri, rj);
    let imj = g!(jv, imp);
    let (hx, hy, hz) = (g!(q3, hp), g!(q3, hp.add(1)), g!(q3, hp.add(2)));

    use std::arch::x86_64::{_mm512_add_pd as ad, _mm512_mul_pd as mu, _mm512_sub_pd as sb};
    let one = _mm512_set1_pd(1.0);
    // [R*, m*] as the list build computes them (`NeighborList::rebuild`): read from the
    // particles instead of the 16 B per pair, which the pass then does not stream
    let reff = _mm512_div_pd(mu(ri, rj), ad(ri, rj));
    let isum = ad(imi, imj);
    let meff = _mm512_div_pd(one, isum);
    // two frozen particles: the build's other formula, in the scalar code
    let frozen = _mm512_cmp_pd_mask::<_CMP_NGT_UQ>(isum, zero);
    // the normal
    let r = _mm512_sqrt_pd(r2);
    let u = _mm512_div_pd(one, r);
    let (nx, ny, nz) = (mu(dx, u), mu(dy, u), mu(dz, u));
    let delta = sb(rs, r);
    // relative velocity of the contact points
    let (vx, vy, vz) = (sb(vix, vjx), sb(viy, vjy), sb(viz, vjz));
    let (sx, sy, sz) = (
        ad(mu(wix, ri), mu(wjx, rj)),
        ad(mu(wiy, ri), mu(wjy, rj)),
        ad(mu(wiz, ri), mu(wjz, rj)),
    );
    let cwx = sb(mu(sy, dz), mu(sz, dy));
    let cwy = sb(mu(sz, dx), mu(sx, dz));
    let cwz = sb(mu(sx, dy), mu(sy, dx));
    let a = ad(ad(mu(vx, dx), mu(vy, dy)), mu(vz, dz));
    let vn = mu(a, u);
    let (rx, ry, rz) = (sb(vx, mu(cwx, u)), sb(vy, mu(cwy, u)), sb(vz, mu(cwz, u)));
    let (tx, ty, tz) = (sb(rx, mu(nx, vn)), sb(ry, mu(ny, vn)), sb(rz, mu(nz, vn)));
    // the history rotated into the tangent plane (spring::rotate_dx)
    let hd = ad(ad(mu(hx, dx), mu(hy, dy)), mu(hz, dz));
    let h2 = ad(ad(mu(hx, hx), mu(hy, hy)), mu(hz, hz));
    let cc = _mm512_div_pd(hd, r2);
    let (x0, y0, z0) = (sb(hx, mu(dx, cc)), sb(hy, mu(dy, cc)), sb(hz, mu(dz, cc)));
    let aa = mu(h2, r2);
    let den = sb(aa, mu(hd, hd));
    let good = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(den, mu(_mm512_set1_pd(1.0e-6), aa));
    let fac = _mm512_sqrt_pd(_mm512_div_pd(aa, den));
    let hd0 = _mm512_cmp_pd_mask::<_CMP_EQ_OQ>(hd, zero);
    let xi_x = _mm512_mask_blend_pd(hd0, mu(x0, fac), hx);
    let xi_y = _mm512_mask_blend_pd(hd0, mu(y0, fac), hy);
    let xi_z = _mm512_mask_blend_pd(hd0, mu(z0, fac), hz);
    // lanes for the scalar code: apart after rounding, or the rotation's rescale branch
    let apart = _mm512_cmp_pd_mask::<_CMP_LE_OQ>(delta, zero);
    let slow = m & (apart | (!hd0 & !good) | frozen);
    let (frep, kt, ct) = if LIN {
        // linear spring-dashpot (normal::linear::force: no cut at zero) and the linear
        // history spring (tangential::linear_history)
        let damp = ad(
            _mm512_set1_pd(law.cn_abs),
            mu(
                _mm512_set1_pd(law.cn_rel),
                _mm512_sqrt_pd(mu(meff, _mm512_set1_pd(law.kn))),
            ),
        );
        let frep = sb(mu(_mm512_set1_pd(law.kn), delta), mu(damp, vn));
        (frep, _mm512_set1_pd(law.kt), _mm512_set1_pd(law.ct))
    } else {
        // Hertz (normal::hertz::force): elastic k_h sqrt(R* delta) delta, damping
        // gamma_n m* sqrt(R* delta) plus, where the law has it, the relative term
        // c_rel sqrt(m* k_h sqrt(R* delta)) (the same operations as `hertz::damping`),
        // and Mindlin (k_t and c_t scaled by sqrt(R* delta))
        let sq = _mm512_sqrt_pd(mu(reff, delta));
        let kns = mu(_mm512_set1_pd(law.kn), sq);
        let mut damp = mu(mu(_mm512_set1_pd(law.cn_abs), meff), sq);
        if law.cn_rel != 0.0 {
            damp = ad(
                damp,
                mu(_mm512_set1_pd(law.cn_rel), _mm512_sqrt_pd(mu(meff, kns))),
            );
        }
        let frep = _mm512_max_pd(sb(mu(kns, delta), mu(damp, vn)), zero);
        let kt = mu(_mm512_set1_pd(law.kt), sq);
        let ct = mu(mu(_mm512_set1_pd(law.ct), meff), sq);
        (frep, kt, ct)
    };
    let fnm = sb(frep, _mm512_set1_pd(law.coh));
    let fcap = mu(_mm512_set1_pd(law.mu), _mm512_max_pd(frep, zero));
    // the history spring (tangential::spring::force)
    let dtv = _mm512_set1_pd(c.dt);
    let (ex, ey, ez) = (
        ad(xi_x, mu(tx, dtv)),
        ad(xi_y, mu(ty, dtv)),
        ad(xi_z, mu(tz, dtv)),
    );
    // -k_t, exact (a sign flip)
    let nkt = _mm512_xor_pd(kt, _mm512_set1_pd(-0.0));
    let (fx, fy, fz) = (
        sb(mu(nkt, ex), mu(ct, tx)),
        sb(mu(nkt, ey), mu(ct, ty)),
        sb(mu(nkt, ez), mu(ct, tz)),
    );
    let f2 = ad(ad(mu(fx, fx), mu(fy, fy)), mu(fz, fz));
    let slide = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(f2, mu(fcap, fcap));
    let (mut fx, mut fy, mut fz) = (fx, fy, fz);
    let (mut ex, mut ey, mut ez) = (ex, ey, ez);
    if slide & m != 0 {
        let s = _mm512_div_pd(fcap, _mm512_sqrt_pd(f2));
        let (gx, gy, gz) = (mu(fx, s), mu(fy, s), mu(fz, s));
        let ik = _mm512_div_pd(_mm512_set1_pd(-1.0), kt);
        let kpos = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(kt, zero);
        let bx = _mm512_maskz_mov_pd(kpos, mu(ad(gx, mu(tx, ct)), ik));
        let by = _mm512_maskz_mov_pd(kpos, mu(ad(gy, mu(ty, ct)), ik));
        let bz = _mm512_maskz_mov_pd(kpos, mu(ad(gz, mu(tz, ct)), ik));
        fx = _mm512_mask_blend_pd(slide, fx, gx);
        fy = _mm512_mask_blend_pd(slide, fy, gy);
        fz = _mm512_mask_blend_pd(slide, fz, gz);
        ex = _mm512_mask_blend_pd(slide, ex, bx);
        ey = _mm512_mask_blend_pd(slide, ey, by);
        ez = _mm512_mask_blend_pd(slide, ez, bz);
    }
    // the pair data: F = n F_n + F_t and n x F_t
    let px = ad(mu(nx, fnm), fx);
    let py = ad(mu(ny, fnm), fy);
    let pz = ad(mu(nz, fnm), fz);
    let cx = sb(mu(ny, fz), mu(nz, fy));
    let cy = sb(mu(nz, fx), mu(nx, fz));
    let cz = sb(mu(nx, fy), mu(ny, fx));

    #[repr(C, align(64))]
    struct Lanes([[f64; 8]; 9]);
    let mut lanes = Lanes([[0.0; 8]; 9]);
    for (slot, v) in lanes.0.iter_mut().zip([px, py, pz, cx, cy, cz, ex, ey, ez]) {
        _mm512_store_pd(slot.as_mut_ptr(), v);
    }
    let ov = &lanes.0;
    let n = m.count_ones() as usize;
    // each record is written with one masked vector store: the pair slot (six lanes),
    // the history and each row sum (three lanes), instead of 15 scalar stores per
    // contact (fewer entries in the store buffer while the slots' lines are fetched)
    const XYZ: __mmask8 = 0b0111;
    let v3 = |a: V3| _mm256_setr_pd(a[0], a[1], a[2], 0.0);
    for l in 0..n {
        let e = o + l;
        let k = q.k[e] as usize;
        let i = q.i[e] as usize;
        let hq = k - base;
        let hp = out.hist.as_mut_ptr().add(hq) as *mut f64;
        let (fv, cv, adds_cross) = if slow & (1 << l) != 0 {
            let j = q.j[e] as usize;
            let d = [q.dx[e], q.dy[e], q.dz[e]];
            let (ri, rj) = (c.radius[i], c.radius[j]);
            let (pd, adds) = contact_scalar::<LIN>(
                law,
                c.dt,
                d,
                norm2(d),
                ri + rj,
                (c.vel[i], c.vel[j], c.omega[i], c.omega[j]),
                (ri, rj),
                reduced_pair(
                    ri,
                    rj,
                    (c.inv_mass[i], c.inv_mass[j]),
                    (c.mass[i], c.mass[j]),
                ),
                out.hist.get_unchecked_mut(hq),
            );
            (v3(pd.force), v3(pd.cross), adds)
        } else {
            _mm256_mask_storeu_pd(hp, XYZ, v3([ov[6][l], ov[7][l], ov[8][l]]));
            (
                v3([ov[0][l], ov[1][l], ov[2][l]]),
                v3([ov[3][l], ov[4][l], ov[5][l]]),
                true,
            )
        };
        // [F, n x F_t] in one store of six lanes
        let rec = _mm512_permutex2var_pd(
            _mm512_castpd256_pd512(fv),
            _mm512_setr_epi64(0, 1, 2, 8, 9, 10, 0, 0),
            _mm512_castpd256_pd512(cv),
        );
        if LA {
            // compact layout: a pair between chunks to its slot, a pair within the chunk
            // (j's row comes later) onto j's adds (a pair apart with its zero n x F_t, as
            // the scalar pass), the other adds and stores to spares; no branch (whether a
            // pair is local follows no pattern the predictor learns)
            let sa = *c.rev_pos.get_unchecked(k);
            let local = sa == LOCAL;
            // (an empty mask at an address outside the arrays would cost a microcode
            // assist: that store goes to the spare rows instead)
            let spare = out.local.acc.as_mut_ptr().add(PAIR_BLOCK) as *mut f64;
            let slot = std::hint::select_unpredictable(
                local,
                spare,
                c.pairs_ptr.0.wrapping_add(sa as usize) as *mut f64,
            );
            _mm512_mask_storeu_pd(slot, if local { 0 } else { 0b0011_1111 }, rec);
            let jl =
                std::hint::select_unpredictable(local, q.j[e] as usize - out.first, PAIR_BLOCK + l);
            let la = out.local.acc.as_mut_ptr().add(jl) as *mut f64;
            // acc - F is acc + (-F) to the bit: the sign flip of F's lanes is exact
            let add = _mm512_xor_pd(
                _mm512_insertf64x4::<1>(_mm512_castpd256_pd512(fv), cv),
                _mm512_setr_pd(-0.0, -0.0, -0.0, -0.0, 0.0, 0.0, 0.0, 0.0),
            );
            _mm512_store_pd(la, _mm512_add_pd(_mm512_load_pd(la), add));
        } else {
            let slot = c.pairs_ptr.0.add(*c.rev_pos.get_unchecked(k) as usize) as *mut f64;
            _mm512_mask_storeu_pd(slot, 0b0011_1111, rec);
        }
        // the row sums start from zero (+0.0) at each row, as in the scalar pass: the
        // running sums are masked to zero where the row changes (no branch)
        let keep = _mm256_castsi256_pd(_mm256_set1_epi64x(((i == out.row) as i64).wrapping_neg()));
        out.row = i;
        out.f = _mm256_add_pd(_mm256_and_pd(out.f, keep), fv);
        let cz = _mm256_and_pd(out.c, keep);
        out.c = if adds_cross {
            _mm256_add_pd(cz, cv)
        } else {
            cz
        };
        if LA {
            // the row's own sums to the block's thread-local rows (written out with the
            // adds at the block's end)
            _mm512_store_pd(
                out.local.own.as_mut_ptr().add(i - out.first) as *mut f64,
                _mm512_insertf64x4::<1>(_mm512_castpd256_pd512(out.f), out.c),
            );
        } else {
            _mm256_mask_storeu_pd(
                out.fsums.as_mut_ptr().add(i - out.first) as *mut f64,
                XYZ,
                out.f,
            );
            _mm256_mask_storeu_pd(
                out.csums.as_mut_ptr().add(i - out.first) as *mut f64,
                XYZ,
                out.c,
            );
        }
    }
}
