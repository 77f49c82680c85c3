//! Observables (energies, contacts, stress) and contact snapshots.
use crate::contact;
use crate::sim::Engine;
use crate::vec3::*;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::mem::MaybeUninit;

/// Global observables at one instant.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Observables {
    /// Step.
    pub step: u64,
    /// Time (s).
    pub time: f64,
    /// Translational kinetic energy sum m v^2 / 2 (J).
    pub kinetic_energy: f64,
    /// Rotational kinetic energy sum I w^2 / 2 (J).
    pub rotational_energy: f64,
    /// Elastic energy stored in contacts, walls included (J).
    pub elastic_energy: f64,
    /// (translational + rotational) / elastic; infinite without contacts.
    pub energy_ratio: f64,
    /// Particle-particle contacts M.
    pub contact_count: u64,
    /// Particle-wall contacts.
    pub wall_contact_count: u64,
    /// C = 2 M / N.
    pub coordination_number: f64,
    /// Stress tensor, compressive positive (Pa): kinetic part plus the virial sum of
    /// l (x) f over contacts and over pairs apart but still pulled (bridges, van der
    /// Waals) and wall contacts.
    pub stress: [[f64; 3]; 3],
    /// tr(stress) / d (Pa).
    pub pressure: f64,
    /// Force of the particles on each wall (N).
    pub wall_forces: Vec<V3>,
}

/// Contact snapshot as parallel arrays (particle-particle first, then walls).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct ContactSnapshot {
    /// Stable id of particle i.
    pub i: Vec<u64>,
    /// Stable id of particle j, or -1-k for wall k.
    pub j: Vec<i64>,
    /// Contact point (m).
    pub point: Vec<V3>,
    /// Unit normal from j to i.
    pub normal: Vec<V3>,
    /// Overlap (m).
    pub overlap: Vec<f64>,
    /// Normal force on i (N).
    pub force_normal: Vec<V3>,
    /// Tangential force on i (N).
    pub force_tangential: Vec<V3>,
    /// Branch vector x_i - x_j (minimum image), or centre minus contact point for walls (m).
    pub branch: Vec<V3>,
}

/// Rows (particles) per block of the observables' passes: each block's partial sums are
/// added in block order, so the results do not depend on the thread count.
const OBS_BLOCK: usize = 4096;

/// A pair whose squared distance exceeds `APART (R_i + R_j)^2` is apart whatever the
/// rounding of the square root (the exact test `R_i + R_j - r <= 0` decides the rest).
const APART: f64 = 1.0 + 1e-12;

/// Partial sums of one block for [`Engine::observables`]: the stress (kinetic part and
/// virial), the elastic energy and the contact counts.
#[derive(Default)]
struct BlockSums {
    s: [[f64; 3]; 3],
    ee: f64,
    cc: u64,
    wc: u64,
}

impl ContactSnapshot {
    /// An empty snapshot with room for `n` contacts in every array.
    fn with_capacity(n: usize) -> ContactSnapshot {
        ContactSnapshot {
            i: Vec::with_capacity(n),
            j: Vec::with_capacity(n),
            point: Vec::with_capacity(n),
            normal: Vec::with_capacity(n),
            overlap: Vec::with_capacity(n),
            force_normal: Vec::with_capacity(n),
            force_tangential: Vec::with_capacity(n),
            branch: Vec::with_capacity(n),
        }
    }
}

/// One block's part of every array of a [`ContactSnapshot`] being filled.
struct BlockOut<'a> {
    i: &'a mut [MaybeUninit<u64>],
    j: &'a mut [MaybeUninit<i64>],
    point: &'a mut [MaybeUninit<V3>],
    normal: &'a mut [MaybeUninit<V3>],
    overlap: &'a mut [MaybeUninit<f64>],
    force_normal: &'a mut [MaybeUninit<V3>],
    force_tangential: &'a mut [MaybeUninit<V3>],
    branch: &'a mut [MaybeUninit<V3>],
}

impl<'a> BlockOut<'a> {
    /// The first `m` contacts, and the rest.
    fn split_at(self, m: usize) -> (BlockOut<'a>, BlockOut<'a>) {
        let (i, i2) = self.i.split_at_mut(m);
        let (j, j2) = self.j.split_at_mut(m);
        let (point, point2) = self.point.split_at_mut(m);
        let (normal, normal2) = self.normal.split_at_mut(m);
        let (overlap, overlap2) = self.overlap.split_at_mut(m);
        let (force_normal, fn2) = self.force_normal.split_at_mut(m);
        let (force_tangential, ft2) = self.force_tangential.split_at_mut(m);
        let (branch, branch2) = self.branch.split_at_mut(m);
        (
            BlockOut {
                i,
                j,
                point,
                normal,
                overlap,
                force_normal,
                force_tangential,
                branch,
            },
            BlockOut {
                i: i2,
                j: j2,
                point: point2,
                normal: normal2,
                overlap: overlap2,
                force_normal: fn2,
                force_tangential: ft2,
                branch: branch2,
            },
        )
    }
}

impl Engine {
    /// The force on i from j of list pair `k` (row i) of the last evaluation: its slot
    /// where the pair has one, else (a pair within a block under
    /// [`crate::neighbor::NeighborList::local_adds`], whose force went straight into
    /// j's sums) the pair pass's code evaluated again at the current state, with the
    /// stored history and no increment (as the set-up evaluation): the positions are
    /// those of the last evaluation, the velocities and spins those at the end of its
    /// step rather than at its half kick.
    pub(crate) fn pair_force(&self, i: usize, k: usize) -> V3 {
        let nl = &self.nlist;
        let sa = nl.rev_pos[k];
        if sa != crate::neighbor::LOCAL {
            return nl.pairs[sa as usize].force;
        }
        let p = &self.particles;
        let j = nl.j[k] as usize;
        let mut dx = sub(p.pos[i], p.pos[j]);
        let sh = nl.shift[k];
        if sh != crate::neighbor::NeighborList::NO_SHIFT {
            dx = sub(dx, nl.shifts[sh as usize]);
        }
        let r2 = norm2(dx);
        let (ri, rj) = (p.radius[i], p.radius[j]);
        let rs = ri + rj;
        let rr = rs + nl.reach;
        if r2 >= rr * rr {
            return [0.0; 3];
        }
        let [reff, meff] = crate::neighbor::reduced_pair(
            ri,
            rj,
            (p.inv_mass[i], p.inv_mass[j]),
            (p.mass[i], p.mass[j]),
        );
        let law = self.law(p.material[i], p.material[j]);
        let r = r2.sqrt();
        let u = 1.0 / r;
        let nrm = scale(dx, u);
        let delta = rs - r;
        let mut h = nl.hist_at(k);
        if delta <= 0.0 {
            let held = nl.with_scalar && h[3] > 0.0;
            let (fa, _) = contact::apart(law, delta, reff, held);
            return scale(nrm, -fa);
        }
        let v = crate::sim::contact_velocity(
            (p.vel[i], p.vel[j], p.omega[i], p.omega[j]),
            (ri, rj),
            dx,
            u,
            nrm,
        );
        let frac_d = if nl.with_frac {
            contact::fractional_derivative(&self.frac_b, self.frac_scale, &nl.frac_hist[k], delta)
        } else {
            0.0
        };
        let xi = match law.tangential {
            crate::config::TangentialKind::LinearHistory
            | crate::config::TangentialKind::Mindlin => {
                contact::tangential::spring::rotate_dx(hist_t(&h), dx, r2)
            }
            _ => [0.0; 3],
        };
        let mut cf = contact::evaluate_kinds(law, delta, xi, v, meff, reff, &mut h, 0.0, frac_d);
        if nl.reach > 0.0 {
            cf.fn_mag -= contact::attraction(law, 0.0, reff, true).0;
        }
        add(scale(nrm, cf.fn_mag), cf.ft)
    }

    /// Run `f` in the engine's thread pool (or on this thread without one).
    fn in_pool<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        match &self.pool {
            Some(pool) => pool.install(f),
            None => f(),
        }
    }

    /// Compute the observables at the current state. The particles are summed in blocks
    /// of `OBS_BLOCK` (in parallel), and the blocks' sums in block order: the same
    /// bits for any thread count.
    pub fn observables(&self) -> Observables {
        let p = &self.particles;
        let n = p.len();
        let blocks = n.div_ceil(OBS_BLOCK);
        let range = |b: usize| b * OBS_BLOCK..((b + 1) * OBS_BLOCK).min(n);
        // kinetic energies, mass and momentum of the free particles
        let parts: Vec<(f64, f64, f64, V3)> = self.in_pool(|| {
            (0..blocks)
                .into_par_iter()
                .map(|b| {
                    let (mut ke, mut re, mut mtot, mut mom) = (0.0, 0.0, 0.0, [0.0; 3]);
                    for i in range(b) {
                        ke += 0.5 * p.mass[i] * norm2(p.vel[i]);
                        re += 0.5 * p.inertia(i) * norm2(p.omega[i]);
                        if !p.frozen[i] {
                            mtot += p.mass[i];
                            mom = add(mom, scale(p.vel[i], p.mass[i]));
                        }
                    }
                    (ke, re, mtot, mom)
                })
                .collect()
        });
        let (mut ke, mut re, mut mtot, mut mom) = (0.0, 0.0, 0.0, [0.0; 3]);
        for &(k, r, m, q) in &parts {
            ke += k;
            re += r;
            mtot += m;
            mom = add(mom, q);
        }
        let vmean = if mtot > 0.0 {
            scale(mom, 1.0 / mtot)
        } else {
            [0.0; 3]
        };
        let nl = &self.nlist;
        let sums: Vec<BlockSums> = self.in_pool(|| {
            (0..blocks)
                .into_par_iter()
                .map(|b| {
                    let mut o = BlockSums::default();
                    for i in range(b) {
                        if !p.frozen[i] {
                            let v = sub(p.vel[i], vmean);
                            for a in 0..3 {
                                for c in 0..3 {
                                    o.s[a][c] += p.mass[i] * v[a] * v[c];
                                }
                            }
                        }
                        for k in nl.row_start[i] as usize..nl.row_start[i + 1] as usize {
                            let j = nl.j[k] as usize;
                            // the stored force of the last evaluation: a contact's, or
                            // the pull of a capillary bridge or van der Waals on a pair
                            // apart, which counts in the stress, not as a contact; a pair
                            // apart and free has none (and adds nothing)
                            let f = self.pair_force(i, k);
                            let (ri, rj) = (p.radius[i], p.radius[j]);
                            let l = self.domain.delta(p.pos[i], p.pos[j]);
                            if f != [0.0; 3] {
                                add_dyad(&mut o.s, l, f);
                            }
                            // apart beyond doubt: the exact test below needs the root
                            let r2 = norm2(l);
                            if r2 > APART * (ri + rj) * (ri + rj) {
                                continue;
                            }
                            let delta = ri + rj - r2.sqrt();
                            if delta <= 0.0 {
                                continue;
                            }
                            o.cc += 1;
                            let reff = ri * rj / (ri + rj);
                            let law = &self.table
                                [p.material[i] as usize * self.n_mat + p.material[j] as usize];
                            o.ee += contact::elastic_energy(law, delta, reff, nl.hist_at(k));
                        }
                        for (w, wall) in self.walls.iter().enumerate() {
                            let dist = wall.distance(p.pos[i]);
                            let delta = p.radius[i] - dist;
                            let f = self.wall_contacts.force(i, w);
                            if delta <= 0.0 {
                                // apart but pulled (bridge, van der Waals; zero otherwise):
                                // branch to the wall point
                                add_dyad(&mut o.s, scale(wall.normal, dist), f);
                                continue;
                            }
                            o.wc += 1;
                            let law = &self.table
                                [p.material[i] as usize * self.n_mat + wall.material as usize];
                            o.ee += contact::elastic_energy(
                                law,
                                delta,
                                p.radius[i],
                                self.wall_contacts.hist(i, w),
                            );
                            add_dyad(&mut o.s, scale(wall.normal, p.radius[i]), f);
                        }
                    }
                    o
                })
                .collect()
        });
        let mut s = [[0.0; 3]; 3];
        let (mut ee, mut cc, mut wc) = (0.0, 0u64, 0u64);
        for o in &sums {
            for a in 0..3 {
                for c in 0..3 {
                    s[a][c] += o.s[a][c];
                }
            }
            ee += o.ee;
            cc += o.cc;
            wc += o.wc;
        }
        let vol = self.domain.volume(self.dimension);
        for row in s.iter_mut() {
            for x in row.iter_mut() {
                *x /= vol;
            }
        }
        let d = self.dimension as usize;
        let pressure = (0..d).map(|a| s[a][a]).sum::<f64>() / d as f64;
        Observables {
            step: self.step,
            time: self.time,
            kinetic_energy: ke,
            rotational_energy: re,
            elastic_energy: ee,
            energy_ratio: if ee > 0.0 {
                (ke + re) / ee
            } else {
                f64::INFINITY
            },
            contact_count: cc,
            wall_contact_count: wc,
            coordination_number: if n > 0 {
                2.0 * cc as f64 / n as f64
            } else {
                0.0
            },
            stress: s,
            pressure,
            wall_forces: self.walls.iter().map(|w| w.force).collect(),
        }
    }

    /// Every touching pair and wall contact with its geometry and forces: the pairs in
    /// slot order of i, then each wall's contacts. The pairs are counted per block of
    /// rows, then written in place per block (both in parallel): the arrays are
    /// allocated once, at their final size.
    pub fn contacts(&self) -> ContactSnapshot {
        let p = &self.particles;
        let nl = &self.nlist;
        let n = p.len();
        let blocks = n.div_ceil(OBS_BLOCK);
        // the touching pairs of row i as (k, j, branch l, distance r, overlap)
        let touching = |i: usize, visit: &mut dyn FnMut(usize, usize, V3, f64, f64)| {
            for k in nl.row_start[i] as usize..nl.row_start[i + 1] as usize {
                let j = nl.j[k] as usize;
                let (ri, rj) = (p.radius[i], p.radius[j]);
                let l = self.domain.delta(p.pos[i], p.pos[j]);
                // apart beyond doubt: the exact test below needs the root
                if norm2(l) > APART * (ri + rj) * (ri + rj) {
                    continue;
                }
                let r = norm(l);
                let delta = ri + rj - r;
                if delta > 0.0 {
                    visit(k, j, l, r, delta);
                }
            }
        };
        let rows = |b: usize| b * OBS_BLOCK..((b + 1) * OBS_BLOCK).min(n);
        let counts: Vec<usize> = self.in_pool(|| {
            (0..blocks)
                .into_par_iter()
                .map(|b| {
                    let mut m = 0;
                    for i in rows(b) {
                        touching(i, &mut |_, _, _, _, _| m += 1);
                    }
                    m
                })
                .collect()
        });
        let pairs: usize = counts.iter().sum();
        let walls: usize = (0..self.walls.len())
            .map(|w| {
                let wall = &self.walls[w];
                (0..n)
                    .filter(|&i| p.radius[i] - wall.distance(p.pos[i]) > 0.0)
                    .count()
            })
            .sum();
        let mut c = ContactSnapshot::with_capacity(pairs + walls);
        {
            // the pairs are written straight into the arrays' spare room (no zero fill
            // first: the memory is touched once, by the threads that fill it)
            let mut parts: Vec<BlockOut<'_>> = Vec::with_capacity(blocks);
            let mut rest = BlockOut {
                i: &mut c.i.spare_capacity_mut()[..pairs],
                j: &mut c.j.spare_capacity_mut()[..pairs],
                point: &mut c.point.spare_capacity_mut()[..pairs],
                normal: &mut c.normal.spare_capacity_mut()[..pairs],
                overlap: &mut c.overlap.spare_capacity_mut()[..pairs],
                force_normal: &mut c.force_normal.spare_capacity_mut()[..pairs],
                force_tangential: &mut c.force_tangential.spare_capacity_mut()[..pairs],
                branch: &mut c.branch.spare_capacity_mut()[..pairs],
            };
            for &m in &counts {
                let (head, tail) = rest.split_at(m);
                parts.push(head);
                rest = tail;
            }
            self.in_pool(|| {
                parts.into_par_iter().enumerate().for_each(|(b, o)| {
                    let mut q = 0;
                    for i in rows(b) {
                        touching(i, &mut |k, j, l, r, delta| {
                            let nrm = scale(l, 1.0 / r);
                            let f = self.pair_force(i, k);
                            let fnv = scale(nrm, dot(f, nrm));
                            o.i[q].write(p.id[i]);
                            o.j[q].write(p.id[j] as i64);
                            // point on the plane of overlap, midway in the overlap zone
                            o.point[q].write(sub(p.pos[i], scale(nrm, p.radius[i] - 0.5 * delta)));
                            o.normal[q].write(nrm);
                            o.overlap[q].write(delta);
                            o.force_normal[q].write(fnv);
                            o.force_tangential[q].write(sub(f, fnv));
                            o.branch[q].write(l);
                            q += 1;
                        });
                    }
                    // the same test as the count: every entry of the block written
                    assert_eq!(q, o.i.len(), "contact count changed between passes");
                });
            });
        }
        // SAFETY: entries 0..pairs of every array were written above (each block wrote
        // exactly its counted entries, asserted), and pairs <= capacity.
        unsafe {
            c.i.set_len(pairs);
            c.j.set_len(pairs);
            c.point.set_len(pairs);
            c.normal.set_len(pairs);
            c.overlap.set_len(pairs);
            c.force_normal.set_len(pairs);
            c.force_tangential.set_len(pairs);
            c.branch.set_len(pairs);
        }
        for (w, wall) in self.walls.iter().enumerate() {
            for i in 0..p.len() {
                let delta = p.radius[i] - wall.distance(p.pos[i]);
                if delta <= 0.0 {
                    continue;
                }
                let nrm = wall.normal;
                let f = self.wall_contacts.force(i, w);
                let fnv = scale(nrm, dot(f, nrm));
                let point = sub(p.pos[i], scale(nrm, p.radius[i] - delta));
                c.i.push(p.id[i]);
                c.j.push(-1 - w as i64);
                c.point.push(point);
                c.normal.push(nrm);
                c.overlap.push(delta);
                c.force_normal.push(fnv);
                c.force_tangential.push(sub(f, fnv));
                c.branch.push(sub(p.pos[i], point));
            }
        }
        c
    }
}

/// `s += l (x) f`: the virial term of one contact force `f` with branch vector `l`.
fn add_dyad(s: &mut [[f64; 3]; 3], l: V3, f: V3) {
    for a in 0..3 {
        for b in 0..3 {
            s[a][b] += l[a] * f[b];
        }
    }
}
