//! Neighbour search: a cell grid, a half Verlet list with a skin, spatial sorting.
//!
//! The list holds every pair (i < j by slot) whose surfaces are closer than the skin.
//! It is rebuilt when a particle has moved more than half the skin since the last
//! build. At a rebuild the particles are first sorted by cell (cache locality), and the
//! tangential history of surviving pairs is carried over, flipped when i and j swap.
use crate::domain::Domain;
use crate::state::ParticleSet;
use crate::vec3::*;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Per-pair forces of the last evaluation, stored beside the list. `repr(C)`: the lane
/// pass writes a slot as six consecutive `f64`.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq)]
#[repr(C)]
pub struct PairData {
    /// Force on i from j of the last evaluation (N); zero when not touching.
    pub force: V3,
    /// n x F_t of the last evaluation; torque on i is -R_i times it, on j -R_j times it.
    pub cross: V3,
}

/// Rows per block of the gather, and of the pair pass in the full layout (a block is one
/// task of a pass; see [`PAIR_BLOCK`] for the compact layout).
pub const CHUNK: usize = 512;

/// A build prunes its list only if the pruned list keeps at most this share of the
/// candidates: on beds whose listed pairs nearly all touch (the dense scaling stacks),
/// pruning saves nothing and costs its sweeps.
pub const PRUNE_KEEP_MAX: f64 = 0.85;

/// Prunes stop until the next build where the steps between two prunes times the
/// candidates a prune drops per particle fall below this: a prune costs about 140 ns
/// per particle (AMD EPYC Zen 3, 80k bench bed), each dropped pair saves the pair pass
/// about 10 ns per step, so prunes pay from about 14; twice that leaves a margin.
pub const PRUNE_PAYBACK: f64 = 28.0;

/// [`NeighborList::rev_pos`] of a pair within one block of rows ([`is_local`]): it has
/// no slot in [`NeighborList::pairs`].
pub const LOCAL: u32 = u32::MAX;

/// Beds of this many particles or more take the compact pair layout unless the
/// configuration says otherwise ([`NeighborList::local_adds`], [`compact_by_default`]).
/// A fixed count, not a cache size: the layout sets the order of the force sums, and so
/// the bits, which must not depend on the machine.
pub const COMPACT_FROM: usize = 200_000;

/// Whether a bed of `n` particles takes the compact pair layout by default.
pub fn compact_by_default(n: usize) -> bool {
    n >= COMPACT_FROM
}

/// Rows per task of the pair pass with local adds ([`NeighborList::local_adds`]): four
/// gather chunks, so that the pairs to the next rows of cells are mostly within one
/// block on large beds. (The gather keeps its chunks of [`CHUNK`]: they set the order of
/// the wall sums.)
pub const PAIR_BLOCK: usize = 4 * CHUNK;

/// Rows per task of the pair pass: [`PAIR_BLOCK`] with local adds, else [`CHUNK`].
#[inline(always)]
pub fn pass_block(local_adds: bool) -> usize {
    if local_adds {
        PAIR_BLOCK
    } else {
        CHUNK
    }
}

/// Whether the pair (i, j), `i < j`, lies within one block of [`PAIR_BLOCK`] rows. With
/// [`NeighborList::local_adds`] the pair pass then adds the pair's force and `n x F_t` to
/// j's sums itself (the block's rows run in order on one thread, so j's sums receive
/// them in row order for any thread count), and the pair has no reverse slot: only
/// pairs between blocks go through [`NeighborList::pairs`] to the gather.
#[inline(always)]
pub fn is_local(i: usize, j: usize) -> bool {
    i / PAIR_BLOCK == j / PAIR_BLOCK
}

/// `[R*, m*]` of the pair (i, j): the effective radius `R_i R_j / (R_i + R_j)` and the
/// reduced mass `1 / (1/m_i + 1/m_j)` (a frozen particle has `1/m = 0`, so it counts as
/// infinite mass; for two frozen particles `m_i m_j / (m_i + m_j)`). Computed per contact
/// in the pair pass from the particle arrays, not stored per pair (16 B per listed pair
/// that the pass would otherwise stream).
#[inline(always)]
pub fn reduced_pair(ri: f64, rj: f64, (imi, imj): (f64, f64), (mi, mj): (f64, f64)) -> [f64; 2] {
    let isum = imi + imj;
    let meff = if isum > 0.0 {
        1.0 / isum
    } else {
        mi * mj / (mi + mj)
    };
    [ri * rj / (ri + rj), meff]
}

/// The half Verlet list in compressed rows, with a reverse index.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct NeighborList {
    /// Skin (m).
    pub skin: f64,
    /// Extra reach (m): the largest separation at which a law still acts (capillary
    /// rupture distance, van der Waals cut-off); pairs are listed out to
    /// R_i + R_j + reach + skin.
    #[serde(default)]
    pub reach: f64,
    /// Row starts, length N + 1.
    pub row_start: Vec<u32>,
    /// Neighbour slot of each pair (j > i).
    pub j: Vec<u32>,
    /// Forces of the pairs between blocks of rows ([`is_local`] false), stored in
    /// **reverse-index order** (slot `rev_pos[k]` for list pair k), so that the gather
    /// pass reads each particle's j-side pairs in sequence.
    pub pairs: Vec<PairData>,
    /// Position in the reverse index of list pair k; [`LOCAL`] for a pair within a
    /// block (no slot).
    #[serde(default)]
    pub rev_pos: Vec<u32>,
    /// Per list pair: whether it was touching (or pulled) at the last evaluation: its
    /// force is then to be cleared when it ends.
    #[serde(default)]
    pub touched: Vec<bool>,
    /// Per pair tangential history: displacement of i relative to j in the tangent
    /// plane (m); zero when not touching. Slots 0-2 of the law's [`Hist`]; slot 3 is
    /// in `hist_s`.
    pub hist: Vec<V3>,
    /// True when the laws use slot 3 of the history (the hysteretic `delta_max`, the
    /// JKR neck or the bridge flag): then `hist_s` is kept per pair.
    #[serde(default)]
    pub with_scalar: bool,
    /// Per pair slot 3 of the history (empty unless `with_scalar`).
    #[serde(default)]
    pub hist_s: Vec<f64>,
    /// True when the law has rolling or twisting couples: then `roll_hist` and
    /// `couples` are kept per pair.
    pub with_couples: bool,
    /// True when the normal law is fractional: `frac_hist` is kept per pair.
    #[serde(default)]
    pub with_frac: bool,
    /// Per pair overlap history of the fractional law (oldest first, 0 at onset).
    #[serde(default)]
    pub frac_hist: Vec<Vec<f64>>,
    /// Per pair rolling angle vector `[0..3]` (flips with i and j) and twist angle `[3]`.
    pub roll_hist: Vec<Hist>,
    /// Per pair rolling + twisting couple on i of the last evaluation (on j: minus it).
    pub couples: Vec<V3>,
    /// Per pair periodic image code (see [`NeighborList::shifts`]); positions are wrapped
    /// only at rebuilds, so the image of a pair is fixed between rebuilds.
    pub shift: Vec<u8>,
    /// Shift vectors by code: the displacement of a pair is `x_i - x_j - shifts[code]`;
    /// code 13 is no shift.
    pub shifts: Vec<V3>,
    /// Reverse index starts, length N + 1: pairs between blocks where the particle is
    /// the j.
    pub rev_start: Vec<u32>,
    /// Pair indices of the reverse index; kept only with rolling/twisting couples
    /// (empty otherwise: `rev_pos` is all the pair pass needs).
    pub rev_pair: Vec<u32>,
    /// Positions at the last build.
    pub ref_pos: Vec<V3>,
    /// Number of builds so far.
    pub builds: u64,
    /// Local adds, the compact pair layout (`EngineConfig::compact_pairs`, by default
    /// from [`COMPACT_FROM`] particles; set by the engine before each build): the pairs
    /// within a block of rows ([`is_local`]) are added to their j's sums by the pair
    /// pass and have no slot in `pairs`, which then holds the pairs between blocks only.
    /// The 1e6 scaling bed holds 359 instead of 458 B per particle and, with fewer slots
    /// to stream, the lane pass pays there (78 to 81 against 94 to 97 ns per
    /// particle-step); on beds that fit the cache the adds cost a little (62 against 60
    /// ns at 1e3). The same forces up to the order of their sums: the same bits for any
    /// thread count, not the same bits as the full layout.
    #[serde(default)]
    pub local_adds: bool,
    /// Per step of eight list entries (entries `8 s..8 s + 8`): the row of its first
    /// entry. With [`NeighborList::row_delta`], the lane pass scans the list eight
    /// entries at a time across rows. Not stored in checkpoints (see
    /// [`NeighborList::sync_derived`]).
    #[serde(skip)]
    pub step_row: Vec<u32>,
    /// Per list entry: its row minus its step's [`NeighborList::step_row`], or 255 where
    /// that is 255 or more (many empty rows between). Not stored in checkpoints.
    #[serde(skip)]
    pub row_delta: Vec<u8>,
    /// Mean over the rows with pairs of the distance in slots from the row to its
    /// farthest partner (`max j - i`), at the last build: how far the pair pass reaches
    /// ahead in the particle arrays. Not stored in checkpoints (see
    /// [`NeighborList::sync_derived`]).
    #[serde(skip)]
    pub mean_reach_ahead: f64,
    /// How many rows ahead of the current one the four-lane pair pass prefetches the
    /// position, radius and `1/m` of a particle, so that they are in the cache when a
    /// row first meets it as a partner: the 99th percentile over the rows with pairs of
    /// their reach ahead (`max j - i`) plus [`FRONT_MARGIN`]; 0 without pairs. Not
    /// stored in checkpoints (see [`NeighborList::sync_derived`]).
    #[serde(skip)]
    pub front: usize,
    /// Inner skin (m) of the pruned list; 0: the list is not pruned. Set by the engine
    /// before each build (see [`NeighborList::prune`]).
    #[serde(default)]
    pub inner_skin: f64,
    /// The candidate list of the last build with the full skin (row starts, partners,
    /// image codes, in the build's order), from which [`NeighborList::prune`] draws the
    /// pairs of the list; empty when the list is not pruned.
    #[serde(default)]
    pub outer_start: Vec<u32>,
    /// Partners of the candidate list (see [`NeighborList::outer_start`]).
    #[serde(default)]
    pub outer_j: Vec<u32>,
    /// Image codes of the candidate list (see [`NeighborList::outer_start`]).
    #[serde(default)]
    pub outer_shift: Vec<u8>,
    /// Positions at the last prune (the reference of the inner skin's test).
    #[serde(default)]
    pub prune_pos: Vec<V3>,
    /// The largest distance between a particle's position at the last prune and at the
    /// last build ([`NeighborList::ref_pos`]): with the displacement since the prune, it
    /// bounds the displacement since the build.
    #[serde(default)]
    pub prune_drift: f64,
    /// Number of prunes so far.
    #[serde(default)]
    pub prunes: u64,
    /// The step of the last build or prune (set by the engine): with the pairs a prune
    /// drops, how often prunes come tells whether they pay ([`PRUNE_PAYBACK`]).
    #[serde(default)]
    pub prune_step: u64,
    /// A build prunes its list only if that keeps at most this share of the candidates
    /// (set by the engine before each build; see [`PRUNE_KEEP_MAX`]).
    #[serde(default)]
    pub prune_keep_max: f64,
}

/// Cell grid geometry for one build.
struct Grid {
    n: [usize; 3],
    lo: V3,
    inv: V3,
    periodic: [bool; 3],
    /// Box lengths (for the image shifts of wrapped neighbour cells).
    len: V3,
}

impl Grid {
    fn new(domain: &Domain, p: &ParticleSet, cutoff: f64, dimension: u32) -> Grid {
        let axes = if dimension == 2 { 2 } else { 3 };
        let mut lo = [0.0; 3];
        let mut ext = [0.0; 3];
        for a in 0..axes {
            let (l, h) = if domain.periodic[a] {
                (domain.lo[a], domain.hi[a])
            } else {
                let mut mn = f64::INFINITY;
                let mut mx = f64::NEG_INFINITY;
                for x in &p.pos {
                    mn = mn.min(x[a]);
                    mx = mx.max(x[a]);
                }
                (mn, mx.max(mn + cutoff))
            };
            lo[a] = l;
            ext[a] = h - l;
        }
        // at most ~2 cells per particle: grow the cell if needed
        let limit = (2 * p.len().max(1) + 64) as f64;
        let mut size = cutoff;
        let mut n = [1usize; 3];
        loop {
            for a in 0..axes {
                n[a] = ((ext[a] / size).floor().max(1.0) as usize).min(1 << 20);
            }
            if (n[0] * n[1] * n[2]) as f64 <= limit {
                break;
            }
            size *= 1.5;
        }
        let mut inv = [0.0; 3];
        for a in 0..axes {
            inv[a] = n[a] as f64 / ext[a];
        }
        Grid {
            n,
            lo,
            inv,
            periodic: domain.periodic,
            len: domain.len,
        }
    }

    #[inline]
    fn coord(&self, x: V3) -> [usize; 3] {
        let mut c = [0usize; 3];
        for a in 0..3 {
            let f = ((x[a] - self.lo[a]) * self.inv[a]).floor();
            let k = if f < 0.0 { 0 } else { f as usize };
            c[a] = k.min(self.n[a] - 1);
        }
        c
    }

    #[inline]
    fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.n[1] + c[1]) * self.n[0] + c[0]
    }

    /// True when every periodic axis has at least 3 cells: then each neighbour cell
    /// is one image of one cell, and the shift of a run of cells is the minimum image
    /// of every pair within the cutoff (see [`Grid::neighbour_runs`]).
    fn shifts_exact(&self) -> bool {
        (0..3).all(|a| !self.periodic[a] || self.n[a] >= 3)
    }

    /// The unique neighbouring cells (including itself) of cell c, as runs of cells
    /// consecutive in storage, `(first, last, shift)` with `first..=last` cell indices,
    /// in `out`; returns how many runs. Cells are stored x fastest, so the (up to) three
    /// cells along x of each of the (up to) nine (y, z) rows usually make one run: 9
    /// ranges of particles to scan instead of 27. `shift` is the image offset of the
    /// run's cells (`±L` on an axis where the neighbour cell wrapped, else 0): with
    /// [`Grid::shifts_exact`], `x_i - x_j - shift` is the minimum-image displacement of
    /// every pair closer than a cell.
    fn neighbour_runs(&self, c: [usize; 3], out: &mut [(usize, usize, V3); 27]) -> usize {
        // per axis: the unique neighbour coordinates and the image offset of each
        let mut r = [[(0usize, 0.0f64); 3]; 3];
        let mut m = [0usize; 3];
        for a in 0..3 {
            let n = self.n[a] as i64;
            for d in -1i64..=1 {
                let k = c[a] as i64 + d;
                let (k, off) = if self.periodic[a] {
                    let w = k.rem_euclid(n);
                    let off = if k < 0 {
                        -self.len[a]
                    } else if k >= n {
                        self.len[a]
                    } else {
                        0.0
                    };
                    (w as usize, off)
                } else if k < 0 || k >= n {
                    continue;
                } else {
                    (k as usize, 0.0)
                };
                if !r[a][..m[a]].iter().any(|&(q, _)| q == k) {
                    r[a][m[a]] = (k, off);
                    m[a] += 1;
                }
            }
        }
        // x cells in ascending order, merged into runs of consecutive cells with the
        // same offset
        let xs = &mut r[0][..m[0]];
        xs.sort_unstable_by_key(|&(k, _)| k);
        let mut runs = [(0usize, 0usize, 0.0f64); 3];
        let mut nr = 0;
        for &(x, off) in xs.iter() {
            if nr > 0 && runs[nr - 1].1 + 1 == x && runs[nr - 1].2 == off {
                runs[nr - 1].1 = x;
            } else {
                runs[nr] = (x, x, off);
                nr += 1;
            }
        }
        let mut cnt = 0;
        for &(z, oz) in &r[2][..m[2]] {
            for &(y, oy) in &r[1][..m[1]] {
                for &(x0, x1, ox) in &runs[..nr] {
                    out[cnt] = (self.index([x0, y, z]), self.index([x1, y, z]), [ox, oy, oz]);
                    cnt += 1;
                }
            }
        }
        cnt
    }
}

/// Rows added to the reach ahead for [`NeighborList::front`]: the prefetch then comes a
/// little before the row that first meets the particle, not in the same row.
pub const FRONT_MARGIN: usize = 64;

/// List entries ahead of the current one whose partner data and reverse slot the pair
/// pass prefetches (when [`NeighborList::prefetch_pays`]).
pub const PREFETCH_AHEAD: usize = 24;

/// Particles ahead of the current one whose reverse slots and state the gather pass
/// prefetches (when [`NeighborList::stream_prefetch_pays`]).
pub const GATHER_AHEAD: usize = 16;

/// The gather's streamed bytes (all particles), in units of the L2 cache, above which it
/// prefetches. Measured on a core with 2 MiB of L2 (`bench/scaling.py` beds, 1 thread):
/// the prefetches cost 6 % of the gather at 1e3 particles (0.3 MB) and saved 17 % at 1e6
/// (340 MB, from memory). At the 80k benchmark bed (34 MB) they first measured between
/// nothing and 3 % in separate runs; switched on and off in one process (seventh
/// session) they save 6 to 8 % of the gather there. The threshold (16 MiB here) leaves
/// them off up to about 4e4 particles.
pub const STREAM_PREFETCH_L2: f64 = 8.0;

/// Bytes per particle of the compact layout's state and list, for
/// [`NeighborList::stream_sums_pay`].
pub const STREAM_SUMS_BYTES: f64 = 360.0;

/// The compact layout's bytes, in units of the L2 cache, above which the lane pass
/// streams the row sums ([`NeighborList::stream_sums_pay`]). Measured on a core with
/// 2 MiB of L2 (`bench/scaling.py` beds, 1 thread, on and off alternated in one
/// process): the pair pass 46.1 against 49.7 ns per particle-step (least of 40 windows)
/// at 1e6 particles, 43.0 against 45.7 at 3e5, the same at 2e5. With 30 the compact
/// layout's default beds (from 200,000 particles, 72 MB) stream; a smaller bed forced
/// into the compact layout keeps its sums in the cache for the gather.
pub const STREAM_SUMS_L2: f64 = 30.0;

/// The reach-ahead window, in units of the core's L2 cache, above which the pair pass
/// prefetches. Measured on a core with 2 MiB of L2 (the `bench/scaling.py` beds, 1
/// thread): prefetching cost 5 % of the pair pass at 1e5 particles (window 1.8 MB) and
/// 3 to 6 % on the 80k benchmark bed (0.7 MB), and saved 4 to 9 % at 3e5 (5.3 MB) and
/// 15 % at 1e6 (17.6 MB).
pub const PREFETCH_WINDOW_L2: f64 = 1.5;

/// Size of this machine's L2 (data or unified) cache in bytes, as Linux reports it for
/// CPU 0 (2 MiB where it cannot be read).
pub fn l2_bytes() -> f64 {
    static L2: std::sync::OnceLock<f64> = std::sync::OnceLock::new();
    *L2.get_or_init(|| {
        let dir = "/sys/devices/system/cpu/cpu0/cache";
        let read = |idx: usize, f: &str| std::fs::read_to_string(format!("{dir}/index{idx}/{f}"));
        for idx in 0..8 {
            let (Ok(level), Ok(kind), Ok(size)) =
                (read(idx, "level"), read(idx, "type"), read(idx, "size"))
            else {
                continue;
            };
            if level.trim() == "2" && kind.trim() != "Instruction" {
                let t = size.trim();
                let (num, mul) = match t.strip_suffix('K') {
                    Some(v) => (v, 1024.0),
                    None => match t.strip_suffix('M') {
                        Some(v) => (v, 1024.0 * 1024.0),
                        None => (t, 1.0),
                    },
                };
                if let Ok(v) = num.parse::<f64>() {
                    return v * mul;
                }
            }
        }
        2.0 * 1024.0 * 1024.0
    })
}

impl NeighborList {
    /// The code of no shift.
    pub const NO_SHIFT: u8 = 13;

    /// Recompute what is derived from the list and not stored in checkpoints
    /// ([`NeighborList::mean_reach_ahead`]).
    pub fn sync_derived(&mut self) {
        let n = self.row_start.len().saturating_sub(1);
        let total = self.j.len();
        let mut step_row = vec![0u32; total.div_ceil(8)];
        let mut row_delta = vec![0u8; total];
        let mut reaches: Vec<u32> = Vec::with_capacity(n);
        for i in 0..n {
            let (s, e) = (self.row_start[i] as usize, self.row_start[i + 1] as usize);
            for k in s..e {
                if k % 8 == 0 {
                    step_row[k / 8] = i as u32;
                }
                row_delta[k] = (i - step_row[k / 8] as usize).min(255) as u8;
            }
            // each row's reach ahead (j > i in every row)
            if let Some(&jmax) = self.j[s..e].iter().max() {
                reaches.push(jmax.saturating_sub(i as u32));
            }
        }
        self.mean_reach_ahead = if reaches.is_empty() {
            0.0
        } else {
            reaches.iter().map(|&r| r as u64).sum::<u64>() as f64 / reaches.len() as f64
        };
        // the 99th percentile of the reach ahead, and a little more
        self.front = if reaches.is_empty() {
            0
        } else {
            let q = (reaches.len() - 1) * 99 / 100;
            *reaches.select_nth_unstable(q).1 as usize + FRONT_MARGIN
        };
        self.step_row = step_row;
        self.row_delta = row_delta;
    }

    /// Whether the pair pass should prefetch each pair's partner and reverse slot a
    /// few entries ahead ([`PREFETCH_AHEAD`]): when the part of the particle arrays and
    /// of the reverse-ordered pair forces that the rows reach ahead is larger than
    /// [`PREFETCH_WINDOW_L2`] times the L2 cache ([`l2_bytes`]), so that it no longer
    /// stays there.
    pub fn prefetch_pays(&self) -> bool {
        let n = self.row_start.len().saturating_sub(1);
        if n == 0 {
            return false;
        }
        let pairs_per = self.j.len() as f64 / n as f64;
        // x, v, omega, R of a partner and its reverse slots (PairData)
        let state = 3 * std::mem::size_of::<V3>() + std::mem::size_of::<f64>();
        let per_particle = state as f64 + pairs_per * std::mem::size_of::<PairData>() as f64;
        self.mean_reach_ahead * per_particle > PREFETCH_WINDOW_L2 * l2_bytes()
    }

    /// Whether the gather pass should prefetch the reverse slots and the state
    /// [`GATHER_AHEAD`] particles ahead: when the bytes it streams per step (about 200 per
    /// particle and 48 per reverse slot) exceed [`STREAM_PREFETCH_L2`] times the L2
    /// cache ([`l2_bytes`]).
    pub fn stream_prefetch_pays(&self) -> bool {
        let n = self.row_start.len().saturating_sub(1) as f64;
        let bytes = 200.0 * n + self.j.len() as f64 * std::mem::size_of::<PairData>() as f64;
        bytes > STREAM_PREFETCH_L2 * l2_bytes()
    }

    /// Whether the lane pass of the compact layout should write the row sums (force and
    /// torque, 48 bytes per particle) with streaming stores, which skip reading the old
    /// lines first: when the particles' state and the list's arrays (about
    /// [`STREAM_SUMS_BYTES`] per particle) are larger than [`STREAM_SUMS_L2`] times the
    /// L2 cache ([`l2_bytes`]), so that the gather reads the sums back from memory
    /// either way.
    pub fn stream_sums_pay(&self) -> bool {
        let n = self.row_start.len().saturating_sub(1) as f64;
        self.local_adds && n * STREAM_SUMS_BYTES > STREAM_SUMS_L2 * l2_bytes()
    }

    /// Put the large per-pair arrays of the list and the particles' state on huge pages
    /// ([`crate::mem::advise_huge`]; called after each build and after a restore).
    pub fn place_on_huge_pages(&self, p: &ParticleSet) {
        use crate::mem::advise_huge;
        advise_huge(&self.j);
        advise_huge(&self.pairs);
        advise_huge(&self.hist);
        advise_huge(&self.hist_s);
        advise_huge(&self.rev_pos);
        advise_huge(&self.rev_pair);
        advise_huge(&self.touched);
        advise_huge(&self.shift);
        advise_huge(&self.row_delta);
        advise_huge(&self.roll_hist);
        advise_huge(&self.couples);
        advise_huge(&self.ref_pos);
        advise_huge(&self.outer_j);
        advise_huge(&self.outer_shift);
        advise_huge(&self.prune_pos);
        advise_huge(&p.pos);
        advise_huge(&p.vel);
        advise_huge(&p.omega);
        advise_huge(&p.force);
        advise_huge(&p.torque);
        advise_huge(&p.radius);
        advise_huge(&p.mass);
        advise_huge(&p.inv_mass);
    }

    /// Rows per task of the pair pass: [`PAIR_BLOCK`] with local adds (the blocks whose
    /// pairs need no slot), else [`CHUNK`].
    pub fn pass_block(&self) -> usize {
        pass_block(self.local_adds)
    }

    /// The law's whole history of list pair `k` (slot 3 from `hist_s`, else zero).
    pub fn hist_at(&self, k: usize) -> Hist {
        let h = self.hist[k];
        [h[0], h[1], h[2], self.hist_s.get(k).copied().unwrap_or(0.0)]
    }

    /// Sort the particles by cell and rebuild the list, carrying history over.
    ///
    /// Returns the permutation applied to the particles (`perm[new] = old`), for the
    /// per-particle data kept outside the list (the wall contacts).
    pub fn rebuild(&mut self, domain: &Domain, p: &mut ParticleSet, dimension: u32) -> Vec<usize> {
        let n = p.len();
        // the arrays that the new list replaces and the history's carry-over does not
        // read are freed first: the new ones then reuse their blocks (through
        // `mem::HugeAlloc`'s reuse) instead of memory fresh from the system, and the
        // build holds two generations of the history and the partners only
        self.rev_pos = Vec::new();
        self.rev_pair = Vec::new();
        self.rev_start = Vec::new();
        self.pairs = Vec::new();
        self.touched = Vec::new();
        self.shift = Vec::new();
        self.row_delta = Vec::new();
        self.step_row = Vec::new();
        self.couples = Vec::new();
        self.ref_pos = Vec::new();
        // wrap into the box (positions are only wrapped here, between rebuilds they may
        // leave the box by up to half the skin)
        p.pos
            .par_iter_mut()
            .zip(p.image.par_iter_mut())
            .for_each(|(x, img)| domain.wrap(x, img));
        self.shifts = (0..27)
            .map(|c| {
                let s = [c % 3, (c / 3) % 3, c / 9];
                [0, 1, 2].map(|a| (s[a] as f64 - 1.0) * domain.len[a])
            })
            .collect();
        let rmax = p.radius.iter().cloned().fold(0.0, f64::max);
        let cutoff = 2.0 * rmax + self.skin + self.reach;
        let grid = Grid::new(domain, p, cutoff, dimension);
        let ncell = grid.n[0] * grid.n[1] * grid.n[2];
        // spatial sort: stable counting sort by cell index
        let cell_of: Vec<usize> = p
            .pos
            .par_iter()
            .map(|x| grid.index(grid.coord(*x)))
            .collect();
        let mut count = vec![0u32; ncell + 1];
        for &c in &cell_of {
            count[c + 1] += 1;
        }
        for c in 0..ncell {
            count[c + 1] += count[c];
        }
        let cell_start = count.clone();
        let mut perm = vec![0usize; n];
        {
            let mut fill = count;
            for (k, &c) in cell_of.iter().enumerate() {
                perm[fill[c] as usize] = k;
                fill[c] += 1;
            }
        }
        p.permute(&perm);
        // candidate pairs per row (slots are now in cell order)
        let pos = &p.pos;
        let rad = &p.radius;
        let skin = self.skin + self.reach;
        // rows are built per block of particles into one flat buffer each (no
        // allocation per particle), then joined in order
        const BUILD_BLOCK: usize = 2048;
        let blocks: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(BUILD_BLOCK))
            .into_par_iter()
            .map(|b| {
                let (first, last) = (b * BUILD_BLOCK, ((b + 1) * BUILD_BLOCK).min(n));
                let mut flat = Vec::with_capacity(8 * (last - first));
                let mut lens = Vec::with_capacity(last - first);
                let mut nb = [(0usize, 0usize, [0.0; 3]); 27];
                let exact = grid.shifts_exact();
                let mut row: Vec<u64> = Vec::with_capacity(64);
                for i in first..last {
                    let xi = pos[i];
                    let runs = grid.neighbour_runs(grid.coord(xi), &mut nb);
                    row.clear();
                    for &(c0, c1, shift) in &nb[..runs] {
                        let (s, e) = (cell_start[c0] as usize, cell_start[c1 + 1] as usize);
                        for jj in s.max(i + 1)..e {
                            // the run's image shift, or the minimum image per pair on
                            // an axis of fewer than 3 cells (the same numbers: x - 0 is
                            // x, and the shift is the +-L that delta subtracts)
                            let d = if exact {
                                sub(sub(xi, pos[jj]), shift)
                            } else {
                                domain.delta(xi, pos[jj])
                            };
                            let rs = rad[i] + rad[jj];
                            let rc = rs + skin;
                            let d2 = norm2(d);
                            if d2 < rc * rc {
                                // touching pairs first (key bit 32), each group by slot
                                let apart = if d2 < rs * rs { 0 } else { 1u64 << 32 };
                                row.push(apart | jj as u64);
                            }
                        }
                    }
                    // pairs that touch now come first in the row: the pair pass then
                    // meets a run of contacts and a run of misses (its branch is
                    // predictable) instead of a random mix
                    row.sort_unstable();
                    flat.extend(row.iter().map(|&k| k as u32));
                    lens.push(row.len() as u32);
                }
                (flat, lens)
            })
            .collect();
        let mut row_start = Vec::with_capacity(n + 1);
        row_start.push(0u32);
        let mut total = 0u32;
        for (_, lens) in &blocks {
            for &l in lens {
                total += l;
                row_start.push(total);
            }
        }
        let mut jv = Vec::with_capacity(total as usize);
        for (flat, _) in &blocks {
            jv.extend_from_slice(flat);
        }
        drop(blocks);
        // carry the history over
        let old_start = std::mem::take(&mut self.row_start);
        let old_j = std::mem::take(&mut self.j);
        let old_hist = std::mem::take(&mut self.hist);
        let old_s = std::mem::take(&mut self.hist_s);
        // slots of particles added since the last build are >= n_old: no history
        let n_old = old_start.len().saturating_sub(1);
        let have_old = n_old > 0;
        let mut hist = vec![[0.0; 3]; total as usize];
        let mut hist_s = vec![0.0; if self.with_scalar { total as usize } else { 0 }];
        let old_roll = std::mem::take(&mut self.roll_hist);
        let mut roll_hist = vec![[0.0; 4]; if self.with_couples { total as usize } else { 0 }];
        if have_old && !old_hist.is_empty() {
            let rs = &row_start;
            let jv_ref = &jv;
            let permr = &perm;
            // where pair k sat in the old list, and whether i and j swapped
            // the row of every pair (a binary search per pair costs more)
            let mut pair_row = vec![0u32; total as usize];
            for i in 0..n {
                pair_row[rs[i] as usize..rs[i + 1] as usize].fill(i as u32);
            }
            let pair_row = &pair_row;
            let locate = |k: usize| -> Option<(usize, bool)> {
                let a = pair_row[k] as usize;
                let b = jv_ref[k] as usize;
                let (oa, ob) = (permr[a], permr[b]);
                let (lo_, hi_, flip) = if oa < ob {
                    (oa, ob, false)
                } else {
                    (ob, oa, true)
                };
                if hi_ >= n_old {
                    return None;
                }
                let (s, e) = (old_start[lo_] as usize, old_start[lo_ + 1] as usize);
                // rows are short and not sorted by slot (touching pairs come first)
                old_j[s..e]
                    .iter()
                    .position(|&j| j == hi_ as u32)
                    .map(|q| (s + q, flip))
            };
            // slots 0-2 (negated when i and j swapped) and slot 3 (a scalar of the
            // pair: it does not flip) from one lookup; returns the old index
            let carry = |k: usize, pd: &mut V3| {
                locate(k).map(|(q, flip)| {
                    let h = old_hist[q];
                    *pd = if flip { [-h[0], -h[1], -h[2]] } else { h };
                    q
                })
            };
            if !old_s.is_empty() && !hist_s.is_empty() {
                hist.par_iter_mut()
                    .zip(hist_s.par_iter_mut())
                    .enumerate()
                    .for_each(|(k, (pd, ps))| {
                        if let Some(q) = carry(k, pd) {
                            *ps = old_s[q];
                        }
                    });
            } else {
                hist.par_iter_mut().enumerate().for_each(|(k, pd)| {
                    carry(k, pd);
                });
            }
            if self.with_frac {
                let mut old_frac = std::mem::take(&mut self.frac_hist);
                let mut frac = vec![Vec::new(); total as usize];
                for (k, slot) in frac.iter_mut().enumerate() {
                    if let Some((q, _)) = locate(k) {
                        if q < old_frac.len() {
                            *slot = std::mem::take(&mut old_frac[q]);
                        }
                    }
                }
                self.frac_hist = frac;
            }
            if !old_roll.is_empty() && !roll_hist.is_empty() {
                roll_hist.par_iter_mut().enumerate().for_each(|(k, pd)| {
                    if let Some((q, flip)) = locate(k) {
                        let h = old_roll[q];
                        *pd = if flip { [-h[0], -h[1], -h[2], h[3]] } else { h };
                    }
                });
            }
        }
        let (rev_start, rev_pos, rev_pair) =
            reverse_index(&row_start, &jv, self.local_adds, self.with_couples);
        let slots = rev_start[n] as usize;
        let pairs = vec![PairData::default(); slots];
        let half = domain.len.map(|l| 0.5 * l);
        let periodic = domain.periodic;
        let shift: Vec<u8> = (0..n)
            .into_par_iter()
            .flat_map_iter(|i| {
                let (s, e) = (row_start[i] as usize, row_start[i + 1] as usize);
                let jv = &jv;
                let pos = &p.pos;
                (s..e).map(move |k| {
                    let j = jv[k] as usize;
                    let mut code = 0usize;
                    let mut w = 1usize;
                    for a in 0..3 {
                        let d = pos[i][a] - pos[j][a];
                        let s = if periodic[a] && d > half[a] {
                            2
                        } else if periodic[a] && d < -half[a] {
                            0
                        } else {
                            1
                        };
                        code += s * w;
                        w *= 3;
                    }
                    code as u8
                })
            })
            .collect();
        self.row_start = row_start;
        self.j = jv;
        self.rev_pos = rev_pos;
        // pairs that carried a history over must be cleared when they turn out apart:
        // mark every pair as touched once, the first evaluation sets the true flags
        self.touched = vec![true; total as usize];
        self.pairs = pairs;
        self.hist = hist;
        self.hist_s = hist_s;
        if self.with_frac && self.frac_hist.len() != total as usize {
            self.frac_hist = vec![Vec::new(); total as usize];
        }
        self.couples = vec![[0.0; 3]; roll_hist.len()];
        self.roll_hist = roll_hist;
        self.shift = shift;
        self.rev_start = rev_start;
        self.rev_pair = rev_pair;
        self.ref_pos = p.pos.clone();
        self.builds += 1;
        self.drop_candidates();
        let mut pruned = false;
        if self.prune_applies() && self.prune_keeps(p, 16) <= self.prune_keep_max {
            self.outer_start = self.row_start.clone();
            self.outer_j = self.j.clone();
            self.outer_shift = self.shift.clone();
            pruned = self.prune_with(p, self.inner_skin, self.prune_keep_max);
            if pruned {
                self.prunes += 1;
            } else {
                self.drop_candidates();
            }
        }
        if !pruned {
            self.place_on_huge_pages(p);
            self.sync_derived();
        }
        perm
    }

    /// The share of the list's pairs that a prune would keep, from every `every`-th row
    /// (an estimate for the build's choice whether to prune, at a fraction of a prune's
    /// cost; 1 without pairs).
    fn prune_keeps(&self, p: &ParticleSet, every: usize) -> f64 {
        let n = p.len();
        let s_in = self.inner_skin;
        let (mut all, mut kept) = (0usize, 0usize);
        for i in (0..n).step_by(every.max(1)) {
            let (xi, ri) = (p.pos[i], p.radius[i]);
            for k in self.row_start[i] as usize..self.row_start[i + 1] as usize {
                let j = self.j[k] as usize;
                let rc = ri + p.radius[j] + s_in;
                all += 1;
                kept += gap_below(xi, p.pos[j], &self.shifts, self.shift[k], rc) as usize;
            }
        }
        if all == 0 {
            1.0
        } else {
            kept as f64 / all as f64
        }
    }

    /// Whether builds keep a candidate list and prune the list to the inner skin: an
    /// inner skin below the skin, and laws whose pair state is zero for a pair apart
    /// (no reach beyond contact, no slot 3, rolling, twisting or fractional state).
    pub fn prune_applies(&self) -> bool {
        self.inner_skin > 0.0
            && self.inner_skin < self.skin
            && self.reach == 0.0
            && !self.with_scalar
            && !self.with_couples
            && !self.with_frac
    }

    /// Whether the list is a pruned one (drawn from [`NeighborList::outer_start`]'s
    /// candidates, with [`NeighborList::prune_pos`] as its reference) for `n` particles.
    pub fn pruned(&self, n: usize) -> bool {
        self.outer_start.len() == n + 1 && self.prune_pos.len() == n
    }

    /// The positions the displacement test measures from: those of the last prune for
    /// a pruned list, else those of the last build.
    pub fn test_pos(&self, n: usize) -> &[V3] {
        if self.pruned(n) {
            &self.prune_pos
        } else {
            &self.ref_pos
        }
    }

    /// Draw the list from the candidates of the last build: the pairs `(i, j)` whose gap
    /// `|x_i - x_j| - R_i - R_j` is below the inner skin now, in the candidates' order
    /// (so each row keeps its order, and each particle's slots theirs). Such a list holds
    /// every pair that can touch until some particle has moved half the inner skin
    /// since this prune (and, as the candidates, until half the skin since the build).
    /// A pair kept keeps its history and touched flag (its slot starts at zero: the pass
    /// of the step that follows writes it, or zeroes it where the pair has just
    /// separated, before anything reads it); a pair dropped is apart by
    /// more than the inner skin, so its history is zero and its slot holds no force by
    /// the next evaluation, and a pair added was not touching. Every contact's force is
    /// the same as from the candidate list, and so is every sum of them (a pair apart
    /// adds `+0` to a force and to a torque sum, which leaves them as they were), so a
    /// pruned list gives the same bits as the full one.
    pub fn prune(&mut self, p: &ParticleSet) {
        self.prune_with(p, self.inner_skin, 1.0);
        self.prunes += 1;
    }

    /// Give the list all of the build's candidates again and stop pruning until the next
    /// build (the same bits: as [`NeighborList::prune`], with an unbounded inner skin).
    pub fn unprune(&mut self, p: &ParticleSet) {
        self.prune_with(p, f64::INFINITY, 1.0);
        self.drop_candidates();
    }

    /// Forget the build's candidates and the prune positions: the list is then an
    /// unpruned one ([`NeighborList::pruned`] is false).
    fn drop_candidates(&mut self) {
        self.outer_start = Vec::new();
        self.outer_j = Vec::new();
        self.outer_shift = Vec::new();
        self.prune_pos = Vec::new();
    }

    /// The list drawn from the candidates with inner skin `s_in` (the work of
    /// [`NeighborList::prune`], which counts it), unless it would keep more than
    /// `keep_max` of the candidates: then the list is left as it is and false returned.
    fn prune_with(&mut self, p: &ParticleSet, s_in: f64, keep_max: f64) -> bool {
        let n = p.len();
        assert!(self.outer_start.len() == n + 1);
        let (pos, rad) = (&p.pos, &p.radius);
        let (os, oj, osh) = (&self.outer_start, &self.outer_j, &self.outer_shift);
        let (old_start, old_j) = (&self.row_start, &self.j);
        let have_old = old_start.len() == n + 1;
        let shifts = &self.shifts;
        const PRUNE_BLOCK: usize = 2048;
        let (old_hist, old_touched) = (&self.hist, &self.touched);
        // per block of rows: the kept pairs (partner, code, history, touched flag) and
        // the row lengths
        struct Kept {
            j: Vec<u32>,
            sh: Vec<u8>,
            hist: Vec<V3>,
            touched: Vec<bool>,
            lens: Vec<u32>,
        }
        let blocks: Vec<Kept> =
            (0..n.div_ceil(PRUNE_BLOCK))
                .into_par_iter()
                .map(|b| {
                    let (first, last) = (b * PRUNE_BLOCK, ((b + 1) * PRUNE_BLOCK).min(n));
                    let m = os[last] as usize - os[first] as usize;
                    let mut kept = Kept {
                        j: Vec::with_capacity(m),
                        sh: Vec::with_capacity(m),
                        hist: Vec::with_capacity(m),
                        touched: Vec::with_capacity(m),
                        lens: Vec::with_capacity(last - first),
                    };
                    for i in first..last {
                        let xi = pos[i];
                        let ri = rad[i];
                        let before = kept.j.len();
                        // the old row is a subsequence of the candidates' row, in its order:
                        // one cursor finds each candidate's old index
                        let (mut q, qe) = if have_old {
                            (old_start[i] as usize, old_start[i + 1] as usize)
                        } else {
                            (0, 0)
                        };
                        for k in os[i] as usize..os[i + 1] as usize {
                            let j = oj[k];
                            let sh = osh[k];
                            // the partners' positions are scattered over the rows ahead:
                            // ask for the one 32 candidates on (a hint, no effect on results)
                            #[cfg(target_arch = "x86_64")]
                            if let Some(&f) = oj.get(k + 32) {
                                // SAFETY: a prefetch reads nothing; `f < n` (list invariant)
                                unsafe {
                                    std::arch::x86_64::_mm_prefetch::<
                                        { std::arch::x86_64::_MM_HINT_T0 },
                                    >(
                                        pos.as_ptr().add(f as usize) as *const i8
                                    )
                                };
                            }
                            let old = if q < qe && old_j[q] == j {
                                q += 1;
                                Some(q - 1)
                            } else {
                                None
                            };
                            let rc = ri + rad[j as usize] + s_in;
                            if gap_below(xi, pos[j as usize], shifts, sh, rc) {
                                let (h, t) = old
                                    .map_or(([0.0; 3], false), |q| (old_hist[q], old_touched[q]));
                                kept.j.push(j);
                                kept.sh.push(sh);
                                kept.hist.push(h);
                                kept.touched.push(t);
                            }
                        }
                        kept.lens.push((kept.j.len() - before) as u32);
                    }
                    kept
                })
                .collect();
        let kept: usize = blocks.iter().map(|b| b.j.len()).sum();
        if kept as f64 > keep_max * self.outer_j.len() as f64 {
            return false;
        }
        let mut row_start = Vec::with_capacity(n + 1);
        row_start.push(0u32);
        let mut total = 0u32;
        for b in &blocks {
            for &l in &b.lens {
                total += l;
                row_start.push(total);
            }
        }
        let total = total as usize;
        let mut jv = Vec::with_capacity(total);
        let mut shift = Vec::with_capacity(total);
        let mut hist = Vec::with_capacity(total);
        let mut touched = Vec::with_capacity(total);
        for kept in blocks {
            jv.extend_from_slice(&kept.j);
            shift.extend_from_slice(&kept.sh);
            hist.extend_from_slice(&kept.hist);
            touched.extend_from_slice(&kept.touched);
        }
        let (rev_start, rev_pos, rev_pair) =
            reverse_index(&row_start, &jv, self.local_adds, self.with_couples);
        let slots = rev_start[n] as usize;
        // every slot starts at zero: the pair pass of the step the prune opens writes
        // each touching pair's slot and zeroes the slot of each pair that has just
        // separated (its touched flag is kept), so no slot needs carrying
        let pairs = vec![PairData::default(); slots];
        let mut drift: f64 = 0.0;
        if self.ref_pos.len() == n {
            for (x, r) in pos.iter().zip(&self.ref_pos) {
                drift = drift.max(norm2(sub(*x, *r)));
            }
        }
        self.row_start = row_start;
        self.j = jv;
        self.shift = shift;
        self.hist = hist;
        self.touched = touched;
        self.pairs = pairs;
        self.rev_start = rev_start;
        self.rev_pos = rev_pos;
        self.rev_pair = rev_pair;
        self.prune_pos = pos.clone();
        self.prune_drift = drift.sqrt();
        // (no `place_on_huge_pages`: its collapse of the particles' pages costs more
        // than the prune itself, and the arrays made here take the blocks of the last
        // prune's, already on huge pages where the allocator is `mem::HugeAlloc`)
        self.sync_derived();
        true
    }
}

/// Whether the pair of `xi` and `xj` (image code `sh` of `shifts`) lies closer than `rc`,
/// with the displacement as the pair pass computes it (`x_i - x_j - shift`).
#[inline]
fn gap_below(xi: V3, xj: V3, shifts: &[V3], sh: u8, rc: f64) -> bool {
    let mut d = sub(xi, xj);
    if sh != NeighborList::NO_SHIFT {
        d = sub(d, shifts[sh as usize]);
    }
    norm2(d) < rc * rc
}

/// The reverse index of a list (rows `row_start`, partners `jv`): per particle the
/// start of its slots as the j of a pair (`rev_start`, length N + 1), per pair its slot
/// (`rev_pos`; [`LOCAL`] for a pair within a block of rows when `local_adds`), and,
/// with `with_couples`, each slot's pair (`rev_pair`). A particle's slots are in list
/// order.
fn reverse_index(
    row_start: &[u32],
    jv: &[u32],
    local_adds: bool,
    with_couples: bool,
) -> (Vec<u32>, Vec<u32>, Vec<u32>) {
    let n = row_start.len() - 1;
    let total = jv.len();
    let slotless = |i: usize, j: usize| local_adds && is_local(i, j);
    let mut rev_count = vec![0u32; n + 1];
    for i in 0..n {
        for &j in &jv[row_start[i] as usize..row_start[i + 1] as usize] {
            if !slotless(i, j as usize) {
                rev_count[j as usize + 1] += 1;
            }
        }
    }
    for i in 0..n {
        rev_count[i + 1] += rev_count[i];
    }
    let rev_start = rev_count.clone();
    let slots = rev_start[n] as usize;
    let mut rev_pos = vec![LOCAL; total];
    let mut rev_pair = vec![0u32; if with_couples { slots } else { 0 }];
    let mut fill = rev_count;
    for i in 0..n {
        for k in row_start[i]..row_start[i + 1] {
            let j = jv[k as usize] as usize;
            if slotless(i, j) {
                continue;
            }
            rev_pos[k as usize] = fill[j];
            if with_couples {
                rev_pair[fill[j] as usize] = k;
            }
            fill[j] += 1;
        }
    }
    (rev_start, rev_pos, rev_pair)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The neighbouring cells along one axis, brute force: c - 1, c, c + 1, wrapped
    /// (periodic) or clipped (open), each once.
    fn axis_cells(g: &Grid, c: usize, a: usize) -> Vec<usize> {
        let n = g.n[a] as i64;
        let mut v: Vec<usize> = (-1i64..=1)
            .map(|o| c as i64 + o)
            .filter_map(|k| {
                if g.periodic[a] {
                    Some(k.rem_euclid(n) as usize)
                } else {
                    (0..n).contains(&k).then_some(k as usize)
                }
            })
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// [`NeighborList::front`]: the 99th percentile of the rows' reach ahead (rows
    /// without pairs left out) plus the margin; 0 for a list without pairs.
    #[test]
    fn front_is_the_reach_percentile() {
        // 201 rows: row i (even) reaches i + 10 for i <= 190, one row reaches far, the
        // odd rows are empty
        let n = 201;
        let mut row_start = vec![0u32];
        let mut j = Vec::new();
        for i in 0..n {
            if i % 2 == 0 && i + 10 < n {
                j.extend([i as u32 + 1, (i + 10) as u32]);
            }
            row_start.push(j.len() as u32);
        }
        // row 0 reaches far instead: 1 of 96 rows, above the 99th percentile (the
        // mean would be 11.5, the largest 150)
        j[1] = 150;
        let mut nl = NeighborList {
            row_start,
            j,
            ..Default::default()
        };
        nl.sync_derived();
        assert_eq!(nl.front, 10 + FRONT_MARGIN);
        let mut empty = NeighborList {
            row_start: vec![0; 5],
            ..Default::default()
        };
        empty.sync_derived();
        assert_eq!(empty.front, 0);
    }

    /// The runs cover exactly the 3 x 3 x 3 neighbourhood (wrapped or clipped), each
    /// cell once, for grids of 1 to 5 cells per axis, periodic or not.
    #[test]
    fn neighbour_runs_cover_the_neighbourhood_once() {
        for nx in 1..=5usize {
            for ny in [1usize, 2, 4] {
                for periodic in [[true, false, true], [false, true, false]] {
                    let g = Grid {
                        n: [nx, ny, 3],
                        lo: [0.0; 3],
                        inv: [1.0; 3],
                        periodic,
                        len: [10.0, 20.0, 30.0],
                    };
                    for c in (0..nx * ny * 3).map(|k| [k % nx, (k / nx) % ny, k / (nx * ny)]) {
                        let mut out = [(0, 0, [0.0; 3]); 27];
                        let k = g.neighbour_runs(c, &mut out);
                        let mut got: Vec<usize> =
                            out[..k].iter().flat_map(|&(a, b, _)| a..=b).collect();
                        if g.shifts_exact() {
                            // each cell's shift is its image: the unwrapped neighbour
                            // coordinate c + d lies at cell + shift / L
                            for &(a, b, sh) in &out[..k] {
                                for cell in a..=b {
                                    let q = [cell % nx, (cell / nx) % ny, cell / (nx * ny)];
                                    for ax in 0..3 {
                                        let un = q[ax] as f64 + sh[ax] / g.len[ax] * g.n[ax] as f64;
                                        assert!(
                                            (un - c[ax] as f64).abs() <= 1.0,
                                            "grid {:?} cell {c:?} run cell {q:?} shift {sh:?}",
                                            g.n
                                        );
                                    }
                                }
                            }
                        }
                        got.sort_unstable();
                        let mut want = Vec::new();
                        for z in axis_cells(&g, c[2], 2) {
                            for y in axis_cells(&g, c[1], 1) {
                                for x in axis_cells(&g, c[0], 0) {
                                    want.push(g.index([x, y, z]));
                                }
                            }
                        }
                        want.sort_unstable();
                        assert_eq!(got, want, "grid {:?} cell {c:?}", g.n);
                    }
                }
            }
        }
    }
}
