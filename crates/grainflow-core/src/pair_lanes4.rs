//! The lane pass of [`crate::pair_lanes`] for CPUs with AVX2 and FMA but without
//! AVX-512 (most AMD Zen 1 to 3 and many Intel cores): four contacts per vector instead
//! of eight, for the same laws (Hertz with either damping term plus the Mindlin history
//! spring, the linear spring-dashpot plus the linear history spring; one material, no
//! reach, no rolling or fractional state).
//!
//! AVX2 has no compress and no masked gathers, so the scan here is scalar: each listed
//! pair is tested for contact and appended to the queue without a branch (its entries
//! are always written, the length grows by one where the pair touches). The kernel then
//! runs the contact law on four queued contacts at once, so four chains of long-latency
//! operations (`sqrt(r²)`, `1/r`, the history rotation's division and square root, the
//! spring's square root, the Coulomb cap) advance together; the scalar pass
//! ([`crate::sim`]'s `pair_chunk`) runs them one contact at a time, and on a core where
//! its mispredicted contact test flushes the chain in flight (the 80k bench bed touches
//! in about half of its listed pairs), that is most of its time.
//!
//! The lanes do the scalar code's operations in its order, without fused multiply-adds
//! and with the same IEEE square roots and divisions, so every lane's result is the
//! scalar result to the bit; the rare branches go to [`contact_scalar`], as in the
//! AVX-512 pass, and the results are retired in list order (history, the pair's slot
//! or, in the compact layout, its partner's sums, and the row sums), adding the same
//! numbers in the same order as the scalar pass.

use crate::neighbor::{reduced_pair, NeighborList, PairData, LOCAL};
use crate::pair_lanes::contact_scalar;
use crate::sim::PairCtx;
use crate::vec3::*;
use std::arch::x86_64::*;

/// Queue capacity (the scan flushes it when full): also how far ahead of the kernel the
/// scan's prefetches run. On the 80k bench bed (AMD EPYC, Zen 3) the pair pass took
/// 109-115 ns per particle-step with 512, 116-123 with 256, 112-131 with 128, 135-146
/// with 64 and 116-119 with 1024 (fresh processes alternated); the 1e3 and 1e6 scaling
/// beds were the same with 256 and 512.
const QCAP: usize = 512;

/// The touching pairs waiting for the kernel (structure of arrays), with four entries
/// of room past [`QCAP`] for the last batch's padding.
#[repr(C, align(32))]
struct Queue {
    k: [u32; QCAP + 4],
    i: [u32; QCAP + 4],
    j: [u32; QCAP + 4],
    dx: [f64; QCAP + 4],
    dy: [f64; QCAP + 4],
    dz: [f64; QCAP + 4],
    len: usize,
}

impl Queue {
    /// Entry `from` into entry `to`.
    #[inline(always)]
    fn copy_entry(&mut self, from: usize, to: usize) {
        self.k[to] = self.k[from];
        self.i[to] = self.i[from];
        self.j[to] = self.j[from];
        self.dx[to] = self.dx[from];
        self.dy[to] = self.dy[from];
        self.dz[to] = self.dz[from];
    }
}

thread_local! {
    /// Each worker thread's queue.
    static QUEUE: std::cell::RefCell<Box<Queue>> = std::cell::RefCell::new(Box::new(Queue {
        k: [0; QCAP + 4],
        i: [0; QCAP + 4],
        j: [0; QCAP + 4],
        dx: [0.0; QCAP + 4],
        dy: [0.0; QCAP + 4],
        dz: [0.0; QCAP + 4],
        len: 0,
    }));
}

/// What the retire step writes, and (compact layout) the running sums of the current
/// row.
struct Retire<'a> {
    base: usize,
    first: usize,
    hist: &'a mut [V3],
    fsums: &'a mut [V3],
    csums: &'a mut [V3],
    row: usize,
    f: V3,
    c: V3,
}

impl Retire<'_> {
    /// The compact layout's current row: its sums added to what the chunk's earlier
    /// rows added to it (the scalar pass's `acc + own`). (The full layout adds each
    /// contact to its row's sums in place, and never opens a row here.)
    #[inline(always)]
    fn close_row(&mut self) {
        if self.row == usize::MAX {
            return;
        }
        let r = self.row - self.first;
        self.fsums[r] = add(self.fsums[r], self.f);
        self.csums[r] = add(self.csums[r], self.c);
    }
}

/// The pair pass over the rows `first..last` (one chunk) in four lanes; the arguments
/// as for [`crate::pair_lanes::lanes_chunk`].
///
/// # Safety
/// The CPU has AVX2 and FMA; the chunk alone owns its rows, their pairs and their slots
/// in `pairs` (as in the scalar pass); every `j` and shift code of the list is valid.
#[target_feature(enable = "avx2,fma,bmi1,bmi2")]
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn lanes4_chunk<const LIN: bool, const LA: bool>(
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
    assert!(end <= c.jv.len() && end <= c.shift.len() && end <= c.rev_pos.len());
    assert!(fsums.len() >= last - first && csums.len() >= last - first);
    assert!(last <= c.n && c.pos.len() >= c.n && c.radius.len() >= c.n);
    assert!(c.shifts.len() == 27);
    // the row sums start here: rows without a contact keep these zeros, the full
    // layout's rows add their contacts in place, the compact layout's rows add their
    // own sums and their partners' in the chunk
    fsums[..last - first].fill([0.0; 3]);
    csums[..last - first].fill([0.0; 3]);
    QUEUE.with_borrow_mut(|q| {
        let mut out = Retire {
            base,
            first,
            hist,
            fsums,
            csums,
            row: usize::MAX,
            f: [0.0; 3],
            c: [0.0; 3],
        };
        scan::<LIN, LA>(c, first, last, q, &mut out, touched);
    });
}

/// The scan: each listed pair's contact test, in list order, appending the touching
/// pairs to the queue.
///
/// # Safety
/// As for [`lanes4_chunk`].
#[target_feature(enable = "avx2,fma,bmi1,bmi2")]
unsafe fn scan<const LIN: bool, const LA: bool>(
    c: &PairCtx<'_>,
    first: usize,
    last: usize,
    q: &mut Queue,
    out: &mut Retire<'_>,
    touched: &mut [bool],
) {
    // the queue's length, kept in a register while the scan runs (and in the queue
    // while the kernel runs)
    let mut qlen = 0usize;
    let base = out.base;
    let pos = c.pos;
    let radius = c.radius;
    let front = c.front;
    for i in first..last {
        let (s, e) = (c.row_start[i] as usize, c.row_start[i + 1] as usize);
        // the state that rows a little ahead first meet as a partner: on the 80k bench
        // bed the particles of the next layer, about 3,500 rows ahead, come from memory
        // at that first meeting (the per-entry prefetches below come too late for the
        // scan's own loads of x_j and R_j). Position, radius and 1/m; velocity and spin
        // are prefetched per entry. Pair pass 104.2 against 113.6 ns per particle-step
        // (medians of 12 alternated windows in one process, AMD EPYC Zen 3).
        if front > 0 && i + front < c.n {
            let f = i + front;
            _mm_prefetch::<_MM_HINT_T0>(pos.as_ptr().add(f) as *const i8);
            _mm_prefetch::<_MM_HINT_T0>(radius.as_ptr().add(f) as *const i8);
            _mm_prefetch::<_MM_HINT_T0>(c.inv_mass.as_ptr().add(f) as *const i8);
        }
        let xi = *pos.get_unchecked(i);
        let ri = *radius.get_unchecked(i);
        for k in s..e {
            // SAFETY: k < end (asserted), j < n and shift codes < 27 (list invariants)
            let j = *c.jv.get_unchecked(k) as usize;
            let sh = *c.shift.get_unchecked(k);
            let (xj, rj) = (*pos.get_unchecked(j), *radius.get_unchecked(j));
            let mut dx = sub(xi, xj);
            if sh != NeighborList::NO_SHIFT {
                dx = sub(dx, *c.shifts.get_unchecked(sh as usize));
            }
            let r2 = norm2(dx);
            let rs = ri + rj;
            // the scalar test is `r2 >= rs * rs` for apart, so NaN counts as touching
            let apart = r2 >= rs * rs;
            let t = !apart;
            // the pair's slot (`LOCAL`: none, in the compact layout)
            let sa = *c.rev_pos.get_unchecked(k);
            let tq = touched.get_unchecked_mut(k - base);
            // a contact that ended since the last step (it was touching, it is apart):
            // one branch, rarely taken. The two conditions are combined as bits and
            // the result passed through an empty `asm!`, so that the compiler cannot
            // split the test into a branch on each: the branch on `apart` alone would
            // be as random as the contacts (a fifth of the bench bed's listed pairs
            // are apart), and mispredicted about once per particle-step.
            let mut ended = (*tq as u8) & (apart as u8);
            // SAFETY: an empty instruction sequence that leaves the register as it is
            std::arch::asm!("/* {0} */", inout(reg_byte) ended, options(pure, nomem, nostack, preserves_flags));
            *tq = t;
            if ended != 0 {
                // clear what the contact left
                *out.hist.get_unchecked_mut(k - base) = [0.0; 3];
                if sa != LOCAL {
                    *c.pairs_ptr.0.add(sa as usize) = PairData::default();
                }
            }
            // what the kernel reads and writes for this pair, up to a queue's length
            // later: the partner's velocities and the pair's slot, the first and the
            // last byte of each record (a 24-byte record crosses a line boundary at 2
            // of its 8 offsets, a 48-byte slot at 2 of 4; a prefetch of an address
            // inside the arrays reads nothing). On the 80k bench bed, whose state does
            // not fit a 32 MB L3, the pair pass takes 116 instead of 167 ns per
            // particle-step with the first bytes, and 104-109 against 110-116 with the
            // last ones too; on beds in the cache it costs nothing measurable.
            let pv = c.vel.as_ptr().add(j) as *const i8;
            let pw = c.omega.as_ptr().add(j) as *const i8;
            _mm_prefetch::<_MM_HINT_T0>(pv);
            _mm_prefetch::<_MM_HINT_T0>(pv.add(23));
            _mm_prefetch::<_MM_HINT_T0>(pw);
            _mm_prefetch::<_MM_HINT_T0>(pw.add(23));
            if sa != LOCAL {
                let ps = c.pairs_ptr.0.add(sa as usize) as *const i8;
                _mm_prefetch::<_MM_HINT_T0>(ps);
                _mm_prefetch::<_MM_HINT_T0>(ps.add(47));
            }
            // the entry is written either way; it stays in the queue where it touches
            let n = qlen;
            *q.k.get_unchecked_mut(n) = k as u32;
            *q.i.get_unchecked_mut(n) = i as u32;
            *q.j.get_unchecked_mut(n) = j as u32;
            *q.dx.get_unchecked_mut(n) = dx[0];
            *q.dy.get_unchecked_mut(n) = dx[1];
            *q.dz.get_unchecked_mut(n) = dx[2];
            qlen = n + t as usize;
            if qlen == QCAP {
                q.len = qlen;
                flush_out_of_line::<LIN, LA>(c, q, out);
                qlen = q.len;
            }
        }
    }
    q.len = qlen;
    flush::<LIN, LA>(c, q, true, out);
    out.close_row();
}

/// The scan's flush of a full queue ([`flush`] without `all`), out of line: inlined, the
/// kernel's registers pushed the scan's pointers and counters onto the stack, to be
/// reloaded at every entry. The same bits; on the 80k bench bed (AMD EPYC Zen 3) the
/// pair pass took 3.9 ns per particle-step less on 1 thread and 1.3 less on 2 (the
/// means of 49 and 50 alternating windows of 30 steps in one 3000-step run; the same
/// comparison of one variant against itself differed by 0.1 and 0.2 ns).
#[inline(never)]
#[target_feature(enable = "avx2,fma,bmi1,bmi2")]
unsafe fn flush_out_of_line<const LIN: bool, const LA: bool>(
    c: &PairCtx<'_>,
    q: &mut Queue,
    out: &mut Retire<'_>,
) {
    flush::<LIN, LA>(c, q, false, out)
}

/// Run the kernel on the queue's full batches of four (with `all`, also on the last,
/// partial one, padded with copies of its first entry) and move what is left to the
/// front.
#[inline(always)]
unsafe fn flush<const LIN: bool, const LA: bool>(
    c: &PairCtx<'_>,
    q: &mut Queue,
    all: bool,
    out: &mut Retire<'_>,
) {
    let full = q.len / 4 * 4;
    let mut o = 0;
    while o < full {
        kernel::<LIN, LA>(c, q, o, 4, out);
        o += 4;
    }
    let rest = q.len - full;
    if all {
        if rest > 0 {
            // the padding lanes compute the first entry again and are not retired
            for l in full + rest..full + 4 {
                q.copy_entry(full, l);
            }
            kernel::<LIN, LA>(c, q, full, rest, out);
        }
        q.len = 0;
    } else {
        for l in 0..rest {
            q.copy_entry(full + l, l);
        }
        q.len = rest;
    }
}

/// Four lanes of `p[idx[l] + off]`.
#[inline(always)]
unsafe fn g4(p: *const f64, idx: [usize; 4], off: usize) -> __m256d {
    _mm256_setr_pd(
        *p.add(idx[0] + off),
        *p.add(idx[1] + off),
        *p.add(idx[2] + off),
        *p.add(idx[3] + off),
    )
}

/// The lanes of a comparison result as bits (lane `l` in bit `l`).
#[inline(always)]
unsafe fn bits(m: __m256d) -> u32 {
    _mm256_movemask_pd(m) as u32
}

/// The contact law on queue entries `o..o + 4` (the first `n` retired), then their
/// retire in order.
#[inline(always)]
unsafe fn kernel<const LIN: bool, const LA: bool>(
    c: &PairCtx<'_>,
    q: &Queue,
    o: usize,
    n: usize,
    out: &mut Retire<'_>,
) {
    let base = out.base;
    let law = &c.table[0];
    let zero = _mm256_setzero_pd();
    let ld = |a: &[f64; QCAP + 4]| _mm256_loadu_pd(a.as_ptr().add(o));
    let (dx, dy, dz) = (ld(&q.dx), ld(&q.dy), ld(&q.dz));
    let iv: [usize; 4] = std::array::from_fn(|l| q.i[o + l] as usize);
    let jv: [usize; 4] = std::array::from_fn(|l| q.j[o + l] as usize);
    let i3 = iv.map(|i| 3 * i);
    let j3 = jv.map(|j| 3 * j);
    let h3: [usize; 4] = std::array::from_fn(|l| 3 * (q.k[o + l] as usize - base));
    let vp = c.vel.as_ptr() as *const f64;
    let wp = c.omega.as_ptr() as *const f64;
    let rp = c.radius.as_ptr();
    let imp = c.inv_mass.as_ptr();
    let hp = out.hist.as_ptr() as *const f64;
    let (vjx, vjy, vjz) = (g4(vp, j3, 0), g4(vp, j3, 1), g4(vp, j3, 2));
    let (wjx, wjy, wjz) = (g4(wp, j3, 0), g4(wp, j3, 1), g4(wp, j3, 2));
    let (vix, viy, viz) = (g4(vp, i3, 0), g4(vp, i3, 1), g4(vp, i3, 2));
    let (wix, wiy, wiz) = (g4(wp, i3, 0), g4(wp, i3, 1), g4(wp, i3, 2));
    let (ri, rj) = (g4(rp, iv, 0), g4(rp, jv, 0));
    let (imi, imj) = (g4(imp, iv, 0), g4(imp, jv, 0));
    let (hx, hy, hz) = (g4(hp, h3, 0), g4(hp, h3, 1), g4(hp, h3, 2));

    use std::arch::x86_64::{_mm256_add_pd as ad, _mm256_mul_pd as mu, _mm256_sub_pd as sb};
    // r² and R_i + R_j again, as the scan computed them (the same operations)
    let r2 = ad(ad(mu(dx, dx), mu(dy, dy)), mu(dz, dz));
    let rs = ad(ri, rj);
    let one = _mm256_set1_pd(1.0);
    // [R*, m*] as `reduced_pair` (R_i + R_j is `rs`)
    let reff = _mm256_div_pd(mu(ri, rj), rs);
    let isum = ad(imi, imj);
    let meff = _mm256_div_pd(one, isum);
    // two frozen particles: the other formula, in the scalar code
    let frozen = bits(_mm256_cmp_pd::<_CMP_NGT_UQ>(isum, zero));
    // the normal
    let r = _mm256_sqrt_pd(r2);
    let u = _mm256_div_pd(one, r);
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
    let cc = _mm256_div_pd(hd, r2);
    let (x0, y0, z0) = (sb(hx, mu(dx, cc)), sb(hy, mu(dy, cc)), sb(hz, mu(dz, cc)));
    let aa = mu(h2, r2);
    let den = sb(aa, mu(hd, hd));
    let good = bits(_mm256_cmp_pd::<_CMP_GT_OQ>(
        den,
        mu(_mm256_set1_pd(1.0e-6), aa),
    ));
    let fac = _mm256_sqrt_pd(_mm256_div_pd(aa, den));
    let hd0m = _mm256_cmp_pd::<_CMP_EQ_OQ>(hd, zero);
    let hd0 = bits(hd0m);
    let xi_x = _mm256_blendv_pd(mu(x0, fac), hx, hd0m);
    let xi_y = _mm256_blendv_pd(mu(y0, fac), hy, hd0m);
    let xi_z = _mm256_blendv_pd(mu(z0, fac), hz, hd0m);
    // lanes for the scalar code: apart after rounding, or the rotation's rescale branch
    let apart = bits(_mm256_cmp_pd::<_CMP_LE_OQ>(delta, zero));
    let slow = apart | (!hd0 & !good & 0xf) | frozen;
    let (frep, kt, ct) = if LIN {
        // linear spring-dashpot (normal::linear::force: no cut at zero) and the linear
        // history spring (tangential::linear_history)
        let damp = ad(
            _mm256_set1_pd(law.cn_abs),
            mu(
                _mm256_set1_pd(law.cn_rel),
                _mm256_sqrt_pd(mu(meff, _mm256_set1_pd(law.kn))),
            ),
        );
        let frep = sb(mu(_mm256_set1_pd(law.kn), delta), mu(damp, vn));
        (frep, _mm256_set1_pd(law.kt), _mm256_set1_pd(law.ct))
    } else {
        // Hertz (normal::hertz::force) and Mindlin, as in the AVX-512 pass
        let sq = _mm256_sqrt_pd(mu(reff, delta));
        let kns = mu(_mm256_set1_pd(law.kn), sq);
        let mut damp = mu(mu(_mm256_set1_pd(law.cn_abs), meff), sq);
        if law.cn_rel != 0.0 {
            damp = ad(
                damp,
                mu(_mm256_set1_pd(law.cn_rel), _mm256_sqrt_pd(mu(meff, kns))),
            );
        }
        let frep = _mm256_max_pd(sb(mu(kns, delta), mu(damp, vn)), zero);
        let kt = mu(_mm256_set1_pd(law.kt), sq);
        let ct = mu(mu(_mm256_set1_pd(law.ct), meff), sq);
        (frep, kt, ct)
    };
    let fnm = sb(frep, _mm256_set1_pd(law.coh));
    let fcap = mu(_mm256_set1_pd(law.mu), _mm256_max_pd(frep, zero));
    // the history spring (tangential::spring::force)
    let dtv = _mm256_set1_pd(c.dt);
    let (ex, ey, ez) = (
        ad(xi_x, mu(tx, dtv)),
        ad(xi_y, mu(ty, dtv)),
        ad(xi_z, mu(tz, dtv)),
    );
    // -k_t, exact (a sign flip)
    let nkt = _mm256_xor_pd(kt, _mm256_set1_pd(-0.0));
    let (fx, fy, fz) = (
        sb(mu(nkt, ex), mu(ct, tx)),
        sb(mu(nkt, ey), mu(ct, ty)),
        sb(mu(nkt, ez), mu(ct, tz)),
    );
    let f2 = ad(ad(mu(fx, fx), mu(fy, fy)), mu(fz, fz));
    let slidem = _mm256_cmp_pd::<_CMP_GT_OQ>(f2, mu(fcap, fcap));
    let (mut fx, mut fy, mut fz) = (fx, fy, fz);
    let (mut ex, mut ey, mut ez) = (ex, ey, ez);
    if bits(slidem) != 0 {
        let s = _mm256_div_pd(fcap, _mm256_sqrt_pd(f2));
        let (gx, gy, gz) = (mu(fx, s), mu(fy, s), mu(fz, s));
        let ik = _mm256_div_pd(_mm256_set1_pd(-1.0), kt);
        let kpos = _mm256_cmp_pd::<_CMP_GT_OQ>(kt, zero);
        let bx = _mm256_and_pd(kpos, mu(ad(gx, mu(tx, ct)), ik));
        let by = _mm256_and_pd(kpos, mu(ad(gy, mu(ty, ct)), ik));
        let bz = _mm256_and_pd(kpos, mu(ad(gz, mu(tz, ct)), ik));
        fx = _mm256_blendv_pd(fx, gx, slidem);
        fy = _mm256_blendv_pd(fy, gy, slidem);
        fz = _mm256_blendv_pd(fz, gz, slidem);
        ex = _mm256_blendv_pd(ex, bx, slidem);
        ey = _mm256_blendv_pd(ey, by, slidem);
        ez = _mm256_blendv_pd(ez, bz, slidem);
    }
    // the pair data: F = n F_n + F_t and n x F_t
    let px = ad(mu(nx, fnm), fx);
    let py = ad(mu(ny, fnm), fy);
    let pz = ad(mu(nz, fnm), fz);
    let cx = sb(mu(ny, fz), mu(nz, fy));
    let cy = sb(mu(nz, fx), mu(nx, fz));
    let cz = sb(mu(nx, fy), mu(ny, fx));

    #[repr(C, align(32))]
    struct Lanes([[f64; 4]; 9]);
    let mut lanes = Lanes([[0.0; 4]; 9]);
    for (slot, v) in lanes.0.iter_mut().zip([px, py, pz, cx, cy, cz, ex, ey, ez]) {
        _mm256_store_pd(slot.as_mut_ptr(), v);
    }
    let ov = &lanes.0;
    for l in 0..n {
        let e = o + l;
        let k = q.k[e] as usize;
        let i = q.i[e] as usize;
        let j = q.j[e] as usize;
        let hq = k - base;
        let (fv, cv, adds_cross) = if slow & (1 << l) != 0 {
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
            (pd.force, pd.cross, adds)
        } else {
            *out.hist.get_unchecked_mut(hq) = [ov[6][l], ov[7][l], ov[8][l]];
            (
                [ov[0][l], ov[1][l], ov[2][l]],
                [ov[3][l], ov[4][l], ov[5][l]],
                true,
            )
        };
        let sa = *c.rev_pos.get_unchecked(k);
        if LA && sa == LOCAL {
            // compact layout, a pair within the chunk (j's row comes later): onto j's
            // sums (a pair apart with its zero n x F_t, as the scalar pass)
            let jl = j - out.first;
            let fj = out.fsums.get_unchecked_mut(jl);
            *fj = sub(*fj, fv);
            let cj = out.csums.get_unchecked_mut(jl);
            *cj = add(*cj, cv);
        } else {
            *c.pairs_ptr.0.add(sa as usize) = PairData {
                force: fv,
                cross: cv,
            };
        }
        if LA {
            // the row sums start from zero at each row, as in the scalar pass, and are
            // added to what the chunk's earlier rows added (`acc + own`)
            if i != out.row {
                out.close_row();
                out.row = i;
                out.f = [0.0; 3];
                out.c = [0.0; 3];
            }
            out.f = add(out.f, fv);
            if adds_cross {
                out.c = add(out.c, cv);
            }
        } else {
            // full layout: the row's sums, zeroed before the scan, take each of its
            // contacts in place (`(0 + f_1) + f_2 ...`, the scalar pass's running sum),
            // with no branch on the change of row
            let r = i - out.first;
            let fs = out.fsums.get_unchecked_mut(r);
            *fs = add(*fs, fv);
            if adds_cross {
                let cs = out.csums.get_unchecked_mut(r);
                *cs = add(*cs, cv);
            }
        }
    }
}
