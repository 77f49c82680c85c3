//! Observables (energies, contacts, stress) and contact snapshots.
use crate::contact;
use crate::sim::Engine;
use crate::vec3::*;
use serde::{Deserialize, Serialize};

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

impl Engine {
    /// Compute the observables at the current state (fixed summation order).
    pub fn observables(&self) -> Observables {
        let p = &self.particles;
        let n = p.len();
        let mut ke = 0.0;
        let mut re = 0.0;
        let mut mtot = 0.0;
        let mut mom = [0.0; 3];
        for i in 0..n {
            ke += 0.5 * p.mass[i] * norm2(p.vel[i]);
            re += 0.5 * p.inertia[i] * norm2(p.omega[i]);
            if !p.frozen[i] {
                mtot += p.mass[i];
                mom = add(mom, scale(p.vel[i], p.mass[i]));
            }
        }
        let vmean = if mtot > 0.0 {
            scale(mom, 1.0 / mtot)
        } else {
            [0.0; 3]
        };
        let mut s = [[0.0; 3]; 3];
        for i in 0..n {
            if p.frozen[i] {
                continue;
            }
            let v = sub(p.vel[i], vmean);
            for a in 0..3 {
                for b in 0..3 {
                    s[a][b] += p.mass[i] * v[a] * v[b];
                }
            }
        }
        let mut ee = 0.0;
        let mut cc = 0u64;
        let mut wc = 0u64;
        let nl = &self.nlist;
        for i in 0..n {
            for k in nl.row_start[i] as usize..nl.row_start[i + 1] as usize {
                let j = nl.j[k] as usize;
                let l = self.domain.delta(p.pos[i], p.pos[j]);
                let r = norm(l);
                let delta = p.radius[i] + p.radius[j] - r;
                // the stored force of the last evaluation: a contact's, or the pull of a
                // capillary bridge or van der Waals on a pair apart (zero otherwise),
                // which counts in the stress, not as a contact
                add_dyad(&mut s, l, nl.pairs[nl.rev_pos[k] as usize].force);
                if delta <= 0.0 {
                    continue;
                }
                cc += 1;
                let reff = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
                let law = &self.table[p.material[i] as usize * self.n_mat + p.material[j] as usize];
                ee += contact::elastic_energy(law, delta, reff, nl.hist_at(k));
            }
            for (w, wall) in self.walls.iter().enumerate() {
                let dist = wall.distance(p.pos[i]);
                let delta = p.radius[i] - dist;
                let f = self.wall_contacts.force(i, w);
                if delta <= 0.0 {
                    // apart but pulled (bridge, van der Waals; zero otherwise): branch to
                    // the wall point
                    add_dyad(&mut s, scale(wall.normal, dist), f);
                    continue;
                }
                wc += 1;
                let law = &self.table[p.material[i] as usize * self.n_mat + wall.material as usize];
                ee +=
                    contact::elastic_energy(law, delta, p.radius[i], self.wall_contacts.hist(i, w));
                add_dyad(&mut s, scale(wall.normal, p.radius[i]), f);
            }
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

    /// Every touching pair and wall contact with its geometry and forces.
    pub fn contacts(&self) -> ContactSnapshot {
        let p = &self.particles;
        let nl = &self.nlist;
        let mut c = ContactSnapshot::default();
        for i in 0..p.len() {
            for k in nl.row_start[i] as usize..nl.row_start[i + 1] as usize {
                let j = nl.j[k] as usize;
                let l = self.domain.delta(p.pos[i], p.pos[j]);
                let r = norm(l);
                let delta = p.radius[i] + p.radius[j] - r;
                if delta <= 0.0 {
                    continue;
                }
                let nrm = scale(l, 1.0 / r);
                let f = nl.pairs[nl.rev_pos[k] as usize].force;
                let fnv = scale(nrm, dot(f, nrm));
                c.i.push(p.id[i]);
                c.j.push(p.id[j] as i64);
                // point on the plane of overlap, midway in the overlap zone
                c.point
                    .push(sub(p.pos[i], scale(nrm, p.radius[i] - 0.5 * delta)));
                c.normal.push(nrm);
                c.overlap.push(delta);
                c.force_normal.push(fnv);
                c.force_tangential.push(sub(f, fnv));
                c.branch.push(l);
            }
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
