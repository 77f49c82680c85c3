//! The gather pass in AVX-512 lanes for the common block: every wall out of reach (see
//! `sim::walls_out_of_reach`), no rolling or twisting couples, and the closing kick of a
//! step. Each particle's pair sums take a fixed number of masked vector steps (a
//! particle has a varying number of slots, see [`sums`]); the rest (torque from
//! `n x F_t`, gravity, background damping, the closing half kick, the next step's
//! opening kick and drift, the displacement since the list build) runs on eight
//! particles at once.
//!
//! The particle arrays are arrays of `[f64; 3]`, so eight particles are 24 consecutive
//! numbers: three vectors, worked on as they lie (component-wise operations need no
//! reordering); the per-particle scalars (`R`, `m`, `1/m`, ...) are spread to the three
//! components by one permute per vector. Every lane does the scalar pass's operations in
//! its order (no fused multiply-adds), so the results are the scalar results to the bit.
//! The one test done differently is the check for non-finite state: each number is
//! tested instead of a sum of nine (the same slots, except a sum that overflows).

use crate::neighbor::{PairData, GATHER_AHEAD};
use crate::vec3::*;
use std::arch::x86_64::*;

/// What the lane tail reads and writes for one gather block (particles `o..o + len`;
/// the slices are the block's, index `k`).
pub(crate) struct Tail<'a> {
    pub(crate) fo: &'a mut [V3],
    pub(crate) to: &'a mut [V3],
    pub(crate) vc: &'a mut [V3],
    pub(crate) wc: &'a mut [V3],
    pub(crate) pc: &'a mut [V3],
    pub(crate) radius: &'a [f64],
    pub(crate) mass: &'a [f64],
    /// `c` of the moments of inertia `c m R^2` (computed per particle, as
    /// `state::inertia_of`).
    pub(crate) inertia_factor: f64,
    pub(crate) inv_mass: &'a [f64],
    /// The block's positions at the list build (empty: no displacement wanted).
    pub(crate) refp: &'a [V3],
    /// The block's reverse starts (`len + 1` entries) into `pairs`.
    pub(crate) rev_start: &'a [u32],
    pub(crate) pairs: &'a [PairData],
    /// Walls (all out of reach: each adds +0 to the force).
    pub(crate) walls: usize,
    pub(crate) g: V3,
    pub(crate) gb: f64,
    pub(crate) half: f64,
    pub(crate) open: bool,
    pub(crate) dt_full: f64,
    /// Prefetch each group's streams [`GATHER_AHEAD`] particles ahead.
    pub(crate) stream_prefetch: bool,
}

/// Spread eight per-particle numbers to the 24 components of eight `[f64; 3]`.
#[inline(always)]
unsafe fn spread(s: __m512d) -> [__m512d; 3] {
    let i0 = _mm512_setr_epi64(0, 0, 0, 1, 1, 1, 2, 2);
    let i1 = _mm512_setr_epi64(2, 3, 3, 3, 4, 4, 4, 5);
    let i2 = _mm512_setr_epi64(5, 5, 6, 6, 6, 7, 7, 7);
    [
        _mm512_permutexvar_pd(i0, s),
        _mm512_permutexvar_pd(i1, s),
        _mm512_permutexvar_pd(i2, s),
    ]
}

#[inline(always)]
unsafe fn load3(p: *const V3) -> [__m512d; 3] {
    let p = p as *const f64;
    [
        _mm512_loadu_pd(p),
        _mm512_loadu_pd(p.add(8)),
        _mm512_loadu_pd(p.add(16)),
    ]
}

#[inline(always)]
unsafe fn store3(p: *mut V3, v: [__m512d; 3]) {
    let p = p as *mut f64;
    _mm512_storeu_pd(p, v[0]);
    _mm512_storeu_pd(p.add(8), v[1]);
    _mm512_storeu_pd(p.add(16), v[2]);
}

#[inline(always)]
unsafe fn map2(
    a: [__m512d; 3],
    b: [__m512d; 3],
    f: impl Fn(__m512d, __m512d) -> __m512d,
) -> [__m512d; 3] {
    [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2])]
}

/// The x, y and z components of eight `[f64; 3]` (three vectors as they lie).
#[inline(always)]
unsafe fn components(v: [__m512d; 3]) -> [__m512d; 3] {
    let pick = |a: [i64; 6], b: [i64; 2]| {
        let t = _mm512_permutex2var_pd(
            v[0],
            _mm512_setr_epi64(a[0], a[1], a[2], a[3], a[4], a[5], 0, 0),
            v[1],
        );
        _mm512_permutex2var_pd(
            t,
            _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 8 + b[0], 8 + b[1]),
            v[2],
        )
    };
    // component c of particle l sits at 3 l + c of the 24: vector (3 l + c) / 8
    let x = {
        // x: 0 3 6 | 9 12 15 | 18 21 -> v0[0,3,6] v1[1,4,7] v2[2,5]
        pick([0, 3, 6, 9, 12, 15], [2, 5])
    };
    let y = {
        // y: 1 4 7 | 10 13 | 16 19 22 -> v0[1,4,7] v1[2,5] v2[0,3,6]
        let t = _mm512_permutex2var_pd(v[0], _mm512_setr_epi64(1, 4, 7, 10, 13, 0, 0, 0), v[1]);
        _mm512_permutex2var_pd(t, _mm512_setr_epi64(0, 1, 2, 3, 4, 8, 11, 14), v[2])
    };
    let z = {
        // z: 2 5 | 8 11 14 | 17 20 23 -> v0[2,5] v1[0,3,6] v2[1,4,7]
        let t = _mm512_permutex2var_pd(v[0], _mm512_setr_epi64(2, 5, 8, 11, 14, 0, 0, 0), v[1]);
        _mm512_permutex2var_pd(t, _mm512_setr_epi64(0, 1, 2, 3, 4, 9, 12, 15), v[2])
    };
    [x, y, z]
}

/// The numbers (by their place among the 24) that are a NaN or an infinity.
#[inline(always)]
unsafe fn non_finite(v: [__m512d; 3]) -> u32 {
    // QNaN, SNaN, +inf, -inf
    const CLASS: i32 = 0x01 | 0x80 | 0x08 | 0x10;
    (_mm512_fpclass_pd_mask::<CLASS>(v[0]) as u32)
        | (_mm512_fpclass_pd_mask::<CLASS>(v[1]) as u32) << 8
        | (_mm512_fpclass_pd_mask::<CLASS>(v[2]) as u32) << 16
}

/// The pair sums of particles `k0..k0 + 8`, per particle, as the scalar pass: the row
/// sum minus the reverse slots in order, then +0 for each wall (all out of reach).
///
/// A particle's force and torque sum are worked on as one vector `[F, n x F_t sum]`, and
/// each slot `[F, n x F_t]` is one load with its force negated (`x - y` is `x + (-y)`,
/// to the bit). Every particle takes [`SLOTS`] masked steps, whatever its number of
/// slots (98 % of the bench's particles have at most eight): a loop of its own length
/// would end with a mispredicted branch for most particles. The results go to `out`
/// (forces, then torque sums, each as eight `[f64; 3]`), not back to the particle
/// arrays, so that the vector code can read them as whole vectors.
#[inline(always)]
unsafe fn sums(t: &Tail<'_>, k0: usize, out: &mut Group) {
    const F: __mmask8 = 0b0000_0111;
    const C: __mmask8 = 0b0011_1000;
    let zero = _mm512_setzero_pd();
    let neg = _mm512_castsi512_pd(_mm512_setr_epi64(
        i64::MIN,
        i64::MIN,
        i64::MIN,
        0,
        0,
        0,
        0,
        0,
    ));
    let fo = t.fo.as_ptr() as *const f64;
    let to = t.to.as_ptr() as *const f64;
    let pairs = t.pairs.as_ptr() as *const f64;
    let (bf, bc) = (out.f.as_mut_ptr(), out.c.as_mut_ptr());
    for k in k0..k0 + 8 {
        // lanes 0-2 the force, 3-5 the torque sum (read from three numbers before its
        // particle: the masked lanes are not read)
        let f = _mm512_maskz_loadu_pd(F, fo.add(3 * k));
        let mut acc = _mm512_mask_loadu_pd(f, C, to.wrapping_add(3 * k).wrapping_sub(3));
        let (s, e) = (t.rev_start[k] as usize, t.rev_start[k + 1] as usize);
        let p = pairs.wrapping_add(6 * s);
        for q in 0..SLOTS {
            let m: __mmask8 = if s + q < e { F | C } else { 0 };
            let pd = _mm512_xor_pd(_mm512_maskz_loadu_pd(m, p.wrapping_add(6 * q)), neg);
            acc = _mm512_mask_add_pd(acc, m, acc, pd);
        }
        for q in s + SLOTS..e {
            let pd = _mm512_xor_pd(_mm512_maskz_loadu_pd(F | C, pairs.add(6 * q)), neg);
            acc = _mm512_add_pd(acc, pd);
        }
        for _ in 0..t.walls {
            acc = _mm512_mask_add_pd(acc, F, acc, zero);
        }
        let l = k - k0;
        _mm512_mask_storeu_pd(bf.add(3 * l), F, acc);
        _mm512_mask_storeu_pd(bc.wrapping_add(3 * l).wrapping_sub(3), C, acc);
    }
}

/// Masked slot steps per particle in [`sums`] (the rest, if any, in a loop).
const SLOTS: usize = 8;

/// The pair sums of one group of eight (see [`sums`]).
#[repr(C, align(64))]
struct Group {
    f: [f64; 24],
    c: [f64; 24],
}

/// Prefetch what the group of eight particles from `ka` reads: their reverse slots
/// (the first 192 B of each particle's), the 24 numbers of each state array and the
/// 8 of each per-particle scalar (a prefetch never faults).
#[inline(always)]
unsafe fn prefetch_group(t: &Tail<'_>, ka: usize) {
    let line = |p: *const f64| _mm_prefetch::<_MM_HINT_T0>(p as *const i8);
    let three = |p: *const V3| {
        let p = p.wrapping_add(ka) as *const f64;
        line(p);
        line(p.wrapping_add(8));
        line(p.wrapping_add(16));
    };
    for k in ka..(ka + 8).min(t.fo.len()) {
        let sp = t.pairs.as_ptr().wrapping_add(t.rev_start[k] as usize) as *const f64;
        for off in [0, 8, 16] {
            line(sp.wrapping_add(off));
        }
    }
    three(t.fo.as_ptr());
    three(t.to.as_ptr());
    three(t.vc.as_ptr());
    three(t.wc.as_ptr());
    three(t.pc.as_ptr());
    if !t.refp.is_empty() {
        three(t.refp.as_ptr());
    }
    for a in [t.radius, t.mass, t.inv_mass] {
        line(a.as_ptr().wrapping_add(ka));
    }
}

/// The gather of particles `0..len / 8 * 8` of a block (see the module note); returns
/// the first non-finite index in the block (or `usize::MAX`), the largest squared
/// displacement since the list build, and how many particles it did (the rest take
/// the scalar code).
///
/// # Safety
/// The CPU has AVX-512 F, VL and DQ; every slice has the block's length (`rev_start`
/// one more), and the reverse starts lie within `pairs`.
#[target_feature(enable = "avx2,fma,bmi1,bmi2,avx512f,avx512vl,avx512dq")]
pub(crate) unsafe fn tail(t: Tail<'_>) -> (usize, f64, usize) {
    let len = t.fo.len();
    let done = len / 8 * 8;
    assert!(t.to.len() == len && t.vc.len() == len && t.wc.len() == len && t.pc.len() == len);
    assert!(t.radius.len() == len && t.mass.len() == len && t.inv_mass.len() == len);
    assert!(t.refp.is_empty() || t.refp.len() == len);
    assert!(t.rev_start.len() == len + 1);
    assert!(t.rev_start[len] as usize <= t.pairs.len());
    let have_ref = !t.refp.is_empty();
    // gravity by component, in the layout of eight [f64; 3]
    let gl = |c0: usize| {
        let c = |l: usize| t.g[(c0 + l) % 3];
        _mm512_setr_pd(c(0), c(1), c(2), c(3), c(4), c(5), c(6), c(7))
    };
    let g3 = [gl(0), gl(8), gl(16)];
    let half = _mm512_set1_pd(t.half);
    let dtv = _mm512_set1_pd(t.dt_full);
    let gbv = _mm512_set1_pd(t.gb);
    let cv = _mm512_set1_pd(t.inertia_factor);
    let mut m2v = _mm512_setzero_pd();
    let mut bad = usize::MAX;
    // the pair sums are done one group ahead (into the other of two buffers), so that
    // their stores have left the store buffer when the vector code reads them back as
    // whole vectors
    let mut groups = [
        Group {
            f: [0.0; 24],
            c: [0.0; 24],
        },
        Group {
            f: [0.0; 24],
            c: [0.0; 24],
        },
    ];
    if done > 0 {
        sums(&t, 0, &mut groups[0]);
    }
    let mut k0 = 0;
    while k0 < done {
        if t.stream_prefetch {
            prefetch_group(&t, (k0 + GATHER_AHEAD).min(len - 1));
        }
        let g = (k0 / 8) & 1;
        if k0 + 8 < done {
            sums(&t, k0 + 8, &mut groups[g ^ 1]);
        }
        let ld1 = |a: &[f64]| _mm512_loadu_pd(a.as_ptr().add(k0));
        let fo = t.fo.as_mut_ptr().add(k0);
        let to = t.to.as_mut_ptr().add(k0);
        let mut f = load3(groups[g].f.as_ptr() as *const V3);
        let cs = load3(groups[g].c.as_ptr() as *const V3);
        // t = n x F_t sum times -R
        let rv = ld1(t.radius);
        let nr = spread(_mm512_xor_pd(rv, _mm512_set1_pd(-0.0)));
        let mut tq = map2(cs, nr, |a, b| _mm512_mul_pd(a, b));
        let mv = ld1(t.mass);
        // the moments of inertia ((c m) R) R, as `state::inertia_of`
        let iv = _mm512_mul_pd(_mm512_mul_pd(_mm512_mul_pd(cv, mv), rv), rv);
        let m = spread(mv);
        f = map2(f, map2(g3, m, |a, b| _mm512_mul_pd(a, b)), |a, b| {
            _mm512_add_pd(a, b)
        });
        let vp = t.vc.as_mut_ptr().add(k0);
        let wp = t.wc.as_mut_ptr().add(k0);
        let xp = t.pc.as_mut_ptr().add(k0);
        let mut v = load3(vp);
        let mut w = load3(wp);
        let mut x = load3(xp);
        if t.gb > 0.0 {
            let gm = spread(_mm512_mul_pd(gbv, mv));
            let gi = spread(_mm512_mul_pd(gbv, iv));
            f = map2(f, map2(v, gm, |a, b| _mm512_mul_pd(a, b)), |a, b| {
                _mm512_sub_pd(a, b)
            });
            tq = map2(tq, map2(w, gi, |a, b| _mm512_mul_pd(a, b)), |a, b| {
                _mm512_sub_pd(a, b)
            });
        }
        store3(fo, f);
        store3(to, tq);
        let imv = ld1(t.inv_mass);
        let im = spread(imv);
        // 1 / I, 0 where 1/m is 0 (frozen), as `state::inv_inertia_of` (a NaN 1/m is
        // not 0 there either)
        let live = _mm512_cmp_pd_mask::<_CMP_NEQ_UQ>(imv, _mm512_setzero_pd());
        let ii = spread(_mm512_maskz_div_pd(live, _mm512_set1_pd(1.0), iv));
        // v += half F / m and w += half T / I, as (half * F) * (1/m)
        let kick = |v: [__m512d; 3], f: [__m512d; 3], s: [__m512d; 3]| {
            map2(
                v,
                map2(map2([half; 3], f, |a, b| _mm512_mul_pd(a, b)), s, |a, b| {
                    _mm512_mul_pd(a, b)
                }),
                |a, b| _mm512_add_pd(a, b),
            )
        };
        v = kick(v, f, im);
        w = kick(w, tq, ii);
        if bad == usize::MAX {
            let nf = non_finite(v) | non_finite(w) | non_finite(x);
            if nf != 0 {
                // the first number's particle
                bad = k0 + nf.trailing_zeros() as usize / 3;
            }
        }
        if t.open {
            v = kick(v, f, im);
            w = kick(w, tq, ii);
            x = map2(x, map2([dtv; 3], v, |a, b| _mm512_mul_pd(a, b)), |a, b| {
                _mm512_add_pd(a, b)
            });
            if have_ref {
                let d = map2(x, load3(t.refp.as_ptr().add(k0)), |a, b| {
                    _mm512_sub_pd(a, b)
                });
                let [dx, dy, dz] = components(d);
                let d2 = _mm512_add_pd(
                    _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
                    _mm512_mul_pd(dz, dz),
                );
                // `d2 > m2` skips NaN, as the scalar pass
                let gt = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(d2, m2v);
                m2v = _mm512_mask_blend_pd(gt, m2v, d2);
            }
        }
        store3(vp, v);
        store3(wp, w);
        store3(xp, x);
        k0 += 8;
    }
    let mut lanes = [0.0f64; 8];
    _mm512_storeu_pd(lanes.as_mut_ptr(), m2v);
    let m2 = lanes.iter().fold(0.0f64, |a, &b| if b > a { b } else { a });
    (bad, m2, done)
}
