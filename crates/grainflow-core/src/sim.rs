//! The soft-sphere engine and its step loop (velocity Verlet with rotation).
use crate::config::{EngineConfig, NormalKind, RollingKind, TangentialKind, TwistingKind};
use crate::contact::{self, PairLaw};
use crate::domain::Domain;
use crate::error::{check_finite, check_nonneg, check_positive, Error, Result};
use crate::neighbor::{reduced_pair, NeighborList, PairData, GATHER_AHEAD, PREFETCH_AHEAD};
use crate::state::{inertia_of, inv_inertia_of, mass_inertia, ParticleSet};
use crate::vec3::*;
use crate::wall::{Motion, PlaneWall};
use crate::wall_contacts::{WallContact, WallContacts};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Automatic time step: this fraction of the shortest contact time.
pub const DT_AUTO_FRACTION: f64 = 1.0 / 50.0;

/// The inner skin of a pruned neighbour list as a fraction of the skin
/// (`Engine::prune_lists`, `NeighborList::prune`).
pub const INNER_SKIN: f64 = 0.1;
/// A given time step above this fraction of the shortest contact time is refused.
pub const DT_MAX_FRACTION: f64 = 1.0 / 10.0;
/// Automatic time step: at most this fraction of the shortest half period of the
/// tangential, rolling and twisting springs (20 steps per half period: velocity Verlet
/// then shifts the spring's frequency by 0.1 %).
pub const DT_SPRING_AUTO_FRACTION: f64 = 1.0 / 20.0;
/// A given time step above this fraction of the spring half period is refused (4 steps
/// per half period, 2.5 times below the stability limit of velocity Verlet, 2/omega).
pub const DT_SPRING_MAX_FRACTION: f64 = 1.0 / 4.0;
// Rows per parallel work item: fixed (`neighbor::CHUNK`, `neighbor::PAIR_BLOCK`), so
// results do not depend on the thread count.
use crate::neighbor::{CHUNK, LOCAL};

/// Particles to add, as parallel arrays.
#[derive(Debug, Clone, Default)]
pub struct NewParticles {
    /// Radii (m).
    pub radius: Vec<f64>,
    /// Positions (m).
    pub position: Vec<V3>,
    /// Velocities (m/s).
    pub velocity: Vec<V3>,
    /// Angular velocities (rad/s).
    pub angular_velocity: Vec<V3>,
    /// Material index per particle.
    pub material: Vec<u32>,
    /// Frozen flags.
    pub frozen: Vec<bool>,
    /// Optional explicit ids (else consecutive from the next free id, starting at 1).
    pub id: Option<Vec<u64>>,
}

/// The soft-sphere DEM engine.
#[derive(Serialize, Deserialize)]
pub struct Engine {
    /// The configuration it was built from (stored as JSON text in checkpoints).
    #[serde(with = "config_as_json")]
    pub config: EngineConfig,
    /// 2 or 3.
    pub dimension: u32,
    /// The box.
    pub domain: Domain,
    /// Contact laws per material pair, `n_mat * n_mat`.
    pub table: Vec<PairLaw>,
    /// Number of materials.
    pub n_mat: usize,
    /// Walls.
    pub walls: Vec<PlaneWall>,
    /// Gravity.
    pub gravity: V3,
    /// Background damping rate (1/s).
    pub gamma_b: f64,
    /// Time step (s); 0 until prepared.
    pub dt: f64,
    /// Shortest contact time estimate (s); 0 until prepared.
    pub contact_time: f64,
    /// Steps done.
    pub step: u64,
    /// Simulated time (s).
    pub time: f64,
    /// The particles.
    pub particles: ParticleSet,
    /// Verlet list and pair data.
    pub nlist: NeighborList,
    /// Contact memory (histories, last force) of the particles that touch a wall or
    /// are held by a bridge to one, sparse: no record for a particle apart.
    pub wall_contacts: WallContacts,
    /// Fractional law: L1 weights b_k and scale dt^-alpha / Gamma(2 - alpha).
    pub frac_b: Vec<f64>,
    /// See `frac_b`.
    pub frac_scale: f64,
    /// True once dt, lists and forces are set up.
    pub prepared: bool,
    next_id: u64,
    /// The slot order by id of the last [`Engine::order_by_id`] (slots are permuted
    /// only by a list build or an addition).
    #[serde(skip)]
    id_order: std::sync::Mutex<std::sync::Arc<Vec<usize>>>,
    #[serde(skip)]
    pub(crate) pool: Option<crate::pool::Pool>,
    /// The helpers of the pair pass and the gather while `run_steps` runs (see
    /// [`crate::pool::Passes`]); elsewhere the passes run on the rayon pool.
    #[serde(skip)]
    passes: Option<std::sync::Arc<crate::pool::Passes>>,
    /// Per gather chunk: its first non-finite slot and largest squared displacement
    /// (scratch, reduced in chunk order).
    #[serde(skip)]
    chunk_out: Vec<(usize, f64)>,
    /// Wall-clock seconds spent per phase since construction or restore (not part of
    /// the state): [kick+drift, rebuild check, rebuild, pair forces, gather+walls, kick].
    #[serde(skip)]
    pub timers: [f64; 6],
    /// Per particle: sum of the rolling/twisting couples over its own row (scratch).
    #[serde(skip)]
    row_couple: Vec<V3>,
    /// Per gather chunk and wall: minus the sum of the wall forces on the chunk's
    /// particles, added up in chunk order into the wall's force (scratch).
    #[serde(skip)]
    wall_partial: Vec<V3>,
    /// Per gather chunk: the box of its particles' positions at the last list build and
    /// their largest radius, for the list build it was made at (scratch; see
    /// [`Engine::chunk_boxes`]).
    #[serde(skip)]
    chunk_box: (u64, Vec<([V3; 2], f64)>),
    /// Use only the baseline pair and gather passes (not the AVX-512 or AVX2 variants,
    /// nor the lane passes), for comparisons; not part of the state (the variants give
    /// the same bits).
    #[serde(skip)]
    pub baseline_only: bool,
    /// Use a lane pass (AVX-512, or AVX2 on CPUs without it) for Hertz + Mindlin and
    /// linear + linear history where it applies (see [`Engine::lanes_apply`]); off for
    /// comparisons. Not part of the state (the same
    /// bits either way).
    #[serde(skip, default = "yes")]
    pub lanes: bool,
    /// Skip, per gather chunk, the walls that none of its particles can reach in the
    /// step (see `Engine::chunk_boxes`); off for comparisons. Not part of the state
    /// (the same bits either way).
    #[serde(skip, default = "yes")]
    pub wall_cull: bool,
    /// Prefetch in the pair pass and the gather: `None` where
    /// [`NeighborList::prefetch_pays`] and [`NeighborList::stream_prefetch_pays`], or
    /// forced on or off, for comparisons; not part of the state (the same bits either
    /// way).
    #[serde(skip)]
    pub prefetch: Option<bool>,
    /// Streaming stores of the row sums in the lane pass of the compact layout: `None`
    /// where [`NeighborList::stream_sums_pay`], or forced on or off, for comparisons; not
    /// part of the state (the same bits either way).
    #[serde(skip)]
    pub stream_sums: Option<bool>,
    /// Take the four-lane AVX2 pass (`pair_lanes4`) even where the CPU has the AVX-512
    /// of the eight-lane one, so that the bit tests cover it on such CPUs too; for
    /// comparisons, not part of the state (the same bits either way).
    #[serde(skip)]
    pub lanes4_only: bool,
    /// Prefetch, in the four-lane pair pass, the state of the particle
    /// [`NeighborList::front`] rows ahead (its position, radius and `1/m`, which the
    /// scan and the kernel first read when a row meets it as a partner); off for
    /// comparisons. Not part of the state (the same bits either way).
    #[serde(skip, default = "yes")]
    pub front_prefetch: bool,
    /// Prune the neighbour list between builds to the pairs within an inner skin
    /// ([`INNER_SKIN`] times the skin) of each other (`NeighborList::prune`). The same
    /// bits either way. Read at each list build; set from `EngineConfig::prune_lists`
    /// at construction and at a restore.
    #[serde(skip, default = "yes")]
    pub prune_lists: bool,
    /// A build prunes its list only if that keeps at most this share of its candidates
    /// (default [`crate::neighbor::PRUNE_KEEP_MAX`]; 1: always). Speed only, never bits.
    #[serde(skip, default = "prune_keep_max")]
    pub prune_keep_max: f64,
    /// Prunes stop until the next build when the steps since the last prune times the
    /// pairs per particle it dropped fall below this (default
    /// [`crate::neighbor::PRUNE_PAYBACK`]; 0: never). Speed only, never bits.
    #[serde(skip, default = "prune_payback")]
    pub prune_payback: f64,
    /// Run the gather's chunks whose walls are all out of reach and which have no
    /// rolling or twisting couples in a loop without the wall and couple code
    /// (`gather_plain`: the same operations, in the same order); off for comparisons.
    /// Not part of the state (the same bits either way).
    #[serde(skip, default = "yes")]
    pub plain_gather: bool,
}

/// Serde adapter: the configuration travels as JSON text inside binary checkpoints
/// (its tagged enums need a self-describing format).
mod config_as_json {
    use crate::config::EngineConfig;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(c: &EngineConfig, s: S) -> Result<S::Ok, S::Error> {
        let t = serde_json::to_string(c).map_err(serde::ser::Error::custom)?;
        s.serialize_str(&t)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<EngineConfig, D::Error> {
        let t = String::deserialize(d)?;
        serde_json::from_str(&t).map_err(serde::de::Error::custom)
    }
}

/// The default of [`Engine::prune_keep_max`] when a checkpoint is read back.
fn prune_keep_max() -> f64 {
    crate::neighbor::PRUNE_KEEP_MAX
}

/// The default of [`Engine::prune_payback`] when a checkpoint is read back.
fn prune_payback() -> f64 {
    crate::neighbor::PRUNE_PAYBACK
}

/// `true`, the default of [`Engine::lanes`] when a checkpoint is read back.
fn yes() -> bool {
    true
}

fn check_vec(key: &str, v: V3) -> Result<V3> {
    for (k, x) in v.iter().enumerate() {
        check_finite(&format!("{key}[{k}]"), *x)?;
    }
    Ok(v)
}

impl Engine {
    /// Build an engine (no particles yet) from a configuration, checking every value.
    pub fn new(config: EngineConfig) -> Result<Engine> {
        let c = &config;
        if c.dimension != 2 && c.dimension != 3 {
            return Err(Error::invalid("dimension", c.dimension, "must be 2 or 3"));
        }
        check_vec("domain.lo", c.domain.lo)?;
        check_vec("domain.hi", c.domain.hi)?;
        let axes = c.dimension as usize;
        for a in 0..axes {
            if c.domain.hi[a] <= c.domain.lo[a] {
                return Err(Error::invalid(
                    format!("domain.hi[{a}]"),
                    c.domain.hi[a],
                    format!("must be above domain.lo[{a}] = {}", c.domain.lo[a]),
                ));
            }
        }
        let mut periodic = c.domain.periodic;
        if c.dimension == 2 {
            periodic[2] = false;
        }
        check_vec("gravity.acceleration", c.gravity)?;
        if c.dimension == 2 && c.gravity[2] != 0.0 {
            return Err(Error::invalid(
                "gravity.acceleration[2]",
                c.gravity[2],
                "must be 0 in 2D",
            ));
        }
        check_nonneg("background_damping", c.background_damping)?;
        if c.materials.is_empty() {
            return Err(Error::invalid(
                "materials",
                "[]",
                "at least one material is needed",
            ));
        }
        for (k, m) in c.materials.iter().enumerate() {
            check_positive(&format!("materials[{k}].density"), m.density)?;
            check_positive(&format!("materials[{k}].youngs_modulus"), m.youngs_modulus)?;
            check_finite(&format!("materials[{k}].poisson_ratio"), m.poisson_ratio)?;
            if !(m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5) {
                return Err(Error::invalid(
                    format!("materials[{k}].poisson_ratio"),
                    m.poisson_ratio,
                    "must lie in (-1, 0.5)",
                ));
            }
            if c.materials[..k].iter().any(|o| o.name == m.name) {
                return Err(Error::invalid(
                    format!("materials[{k}].name"),
                    &m.name,
                    "duplicate name",
                ));
            }
        }
        let table = contact::build_table(&c.contact, &c.materials)?;
        let mat_index = |name: &str, key: String| -> Result<u32> {
            c.materials
                .iter()
                .position(|m| m.name == name)
                .map(|i| i as u32)
                .ok_or_else(|| Error::invalid(key, name, "no material of that name"))
        };
        let mut walls = Vec::new();
        for (k, w) in c.walls.iter().enumerate() {
            check_vec(&format!("walls[{k}].point"), w.point)?;
            check_vec(&format!("walls[{k}].normal"), w.normal)?;
            if norm(w.normal) == 0.0 {
                return Err(Error::invalid(
                    format!("walls[{k}].normal"),
                    "[0, 0, 0]",
                    "must be non-zero",
                ));
            }
            if c.dimension == 2 && w.normal[2] != 0.0 {
                return Err(Error::invalid(
                    format!("walls[{k}].normal[2]"),
                    w.normal[2],
                    "must be 0 in 2D",
                ));
            }
            let m = mat_index(&w.material, format!("walls[{k}].material"))?;
            let motion = Motion::from(&w.motion);
            match motion {
                Motion::Velocity(v) => {
                    check_vec(&format!("walls[{k}].motion.velocity"), v)?;
                }
                Motion::Oscillation {
                    amplitude,
                    frequency,
                } => {
                    check_vec(&format!("walls[{k}].motion.amplitude"), amplitude)?;
                    check_positive(&format!("walls[{k}].motion.frequency"), frequency)?;
                }
                Motion::Fixed => {}
            }
            walls.push(PlaneWall::new(w.point, w.normal, m, motion));
        }
        if let Some(dt) = c.dt {
            check_positive("dt", dt)?;
        }
        if let Some(s) = c.skin {
            check_positive("neighbor.skin", s)?;
        }
        check_positive("max_initial_overlap", c.max_initial_overlap)?;
        let domain = Domain::new(c.domain.lo, c.domain.hi, periodic);
        let mut e = Engine {
            dimension: c.dimension,
            domain,
            n_mat: c.materials.len(),
            table,
            walls,
            gravity: c.gravity,
            gamma_b: c.background_damping,
            dt: 0.0,
            contact_time: 0.0,
            step: 0,
            time: 0.0,
            particles: ParticleSet {
                inertia_factor: crate::state::inertia_factor(c.dimension),
                ..Default::default()
            },
            nlist: NeighborList::default(),
            wall_contacts: WallContacts::new(CHUNK),
            frac_b: Vec::new(),
            frac_scale: 0.0,
            prepared: false,
            next_id: 1, // ids start at 1, as in LAMMPS data files
            id_order: Default::default(),
            pool: None,
            passes: None,
            chunk_out: Vec::new(),
            timers: [0.0; 6],
            row_couple: Vec::new(),
            wall_partial: Vec::new(),
            chunk_box: (0, Vec::new()),
            baseline_only: false,
            lanes: true,
            wall_cull: true,
            prefetch: None,
            stream_sums: None,
            lanes4_only: false,
            front_prefetch: true,
            prune_lists: config.prune_lists.unwrap_or(true),
            prune_keep_max: crate::neighbor::PRUNE_KEEP_MAX,
            prune_payback: crate::neighbor::PRUNE_PAYBACK,
            plain_gather: true,
            config,
        };
        e.set_threads(e.config.threads)?;
        Ok(e)
    }

    /// Set the number of worker threads (0 = all cores). Results do not depend on it.
    pub fn set_threads(&mut self, threads: usize) -> Result<()> {
        let pool = crate::pool::Pool::new(threads)
            .map_err(|e| Error::invalid("threads", threads, e.to_string()))?;
        self.config.threads = threads;
        self.pool = Some(pool);
        Ok(())
    }

    /// Number of worker threads in use.
    pub fn threads(&self) -> usize {
        self.pool
            .as_ref()
            .map(|p| p.current_num_threads())
            .unwrap_or(1)
    }

    /// Index of a material by name.
    pub fn material_index(&self, name: &str) -> Option<u32> {
        self.config
            .materials
            .iter()
            .position(|m| m.name == name)
            .map(|i| i as u32)
    }

    /// Add particles; every value is checked (key `particles`, index in the batch).
    pub fn add_particles(&mut self, np: NewParticles) -> Result<Vec<u64>> {
        let n = np.radius.len();
        let lens = [
            ("position", np.position.len()),
            ("velocity", np.velocity.len()),
            ("angular_velocity", np.angular_velocity.len()),
            ("material", np.material.len()),
            ("frozen", np.frozen.len()),
        ];
        for (k, l) in lens {
            if l != n {
                return Err(Error::invalid(
                    format!("particles.{k}"),
                    format!("{l} entries"),
                    format!("expected {n}, one per radius"),
                ));
            }
        }
        if let Some(ids) = &np.id {
            if ids.len() != n {
                return Err(Error::invalid(
                    "particles.id",
                    format!("{} entries", ids.len()),
                    format!("expected {n}"),
                ));
            }
        }
        let d = &self.domain;
        for i in 0..n {
            let r = np.radius[i];
            let finite = |v: &V3| v.iter().all(|x| x.is_finite());
            let fine = r.is_finite()
                && r > 0.0
                && finite(&np.position[i])
                && finite(&np.velocity[i])
                && finite(&np.angular_velocity[i]);
            if !fine {
                // the keys are formatted only for a particle that fails (formatting them
                // for every particle took 0.7 to 1.9 s per million particles)
                check_positive(&format!("particles.radius[{i}]"), r)?;
                check_vec(&format!("particles.position[{i}]"), np.position[i])?;
                check_vec(&format!("particles.velocity[{i}]"), np.velocity[i])?;
                check_vec(
                    &format!("particles.angular_velocity[{i}]"),
                    np.angular_velocity[i],
                )?;
            }
            for a in 0..self.dimension as usize {
                let x = np.position[i][a];
                if !d.periodic[a] && (x < d.lo[a] || x > d.hi[a]) {
                    return Err(Error::invalid(
                        format!("particles.position[{i}][{a}]"),
                        x,
                        format!("outside the non-periodic box [{}, {}]", d.lo[a], d.hi[a]),
                    ));
                }
            }
            if self.dimension == 2 {
                let p = np.position[i];
                let v = np.velocity[i];
                let w = np.angular_velocity[i];
                if p[2] != 0.0 || v[2] != 0.0 || w[0] != 0.0 || w[1] != 0.0 {
                    return Err(Error::invalid(
                        format!("particles[{i}]"),
                        format!("z = {}, vz = {}, wx = {}, wy = {}", p[2], v[2], w[0], w[1]),
                        "2D discs move in the xy plane and rotate about z",
                    ));
                }
            }
            if np.material[i] as usize >= self.n_mat {
                return Err(Error::invalid(
                    format!("particles.material[{i}]"),
                    np.material[i],
                    "no such material",
                ));
            }
        }
        let mut ids = Vec::with_capacity(n);
        for i in 0..n {
            let id = match &np.id {
                Some(v) => v[i],
                None => self.next_id + i as u64,
            };
            ids.push(id);
        }
        {
            let mut all: Vec<u64> = self
                .particles
                .id
                .iter()
                .cloned()
                .chain(ids.iter().cloned())
                .collect();
            all.sort_unstable();
            if let Some(w) = all.windows(2).find(|w| w[0] == w[1]) {
                return Err(Error::invalid(
                    "particles.id",
                    w[0],
                    "duplicate particle id",
                ));
            }
        }
        let p = &mut self.particles;
        for i in 0..n {
            let mat = &self.config.materials[np.material[i] as usize];
            let (m, _) = mass_inertia(self.dimension, mat.density, np.radius[i]);
            let fz = np.frozen[i];
            let mut x = np.position[i];
            let mut img = [0; 3];
            d.wrap(&mut x, &mut img);
            p.id.push(ids[i]);
            p.pos.push(x);
            p.vel.push(np.velocity[i]);
            p.omega.push(np.angular_velocity[i]);
            p.force.push([0.0; 3]);
            p.torque.push([0.0; 3]);
            p.radius.push(np.radius[i]);
            p.mass.push(m);
            p.inv_mass.push(if fz { 0.0 } else { 1.0 / m });
            p.material.push(np.material[i]);
            p.frozen.push(fz);
            p.image.push(img);
        }
        if self.config.contact.normal == NormalKind::Fractional {
            self.nlist.with_frac = true;
        }
        if self.table.iter().any(|l| l.has_couples()) {
            self.nlist.with_couples = true;
        }
        self.next_id = self
            .next_id
            .max(ids.iter().cloned().max().map(|m| m + 1).unwrap_or(0));
        self.prepared = false;
        // force a rebuild: the new particles take the next slots, existing pairs keep
        // their history (NeighborList::rebuild carries it over by old slot)
        self.nlist.ref_pos.clear();
        Ok(ids)
    }

    /// Positions wrapped into the box and their image counters, of the slots in
    /// `order` (for the arrays shown to users, [`Engine::order_by_id`]). (The state
    /// wraps only at list rebuilds; between them a particle may sit up to half the skin
    /// outside the box.)
    pub fn wrapped_positions(&self, order: &[usize]) -> (Vec<V3>, Vec<[i32; 3]>) {
        let p = &self.particles;
        order
            .iter()
            .map(|&k| {
                let (mut a, mut b) = (p.pos[k], p.image[k]);
                self.domain.wrap(&mut a, &mut b);
                (a, b)
            })
            .unzip()
    }

    /// Bytes held by the engine's arrays (particles, neighbour list with contact
    /// history, wall histories, scratch), by capacity: the sum of
    /// [`Engine::memory_breakdown`].
    pub fn memory_bytes(&self) -> usize {
        self.memory_breakdown().iter().map(|(_, b)| b).sum()
    }

    /// Bytes held by each of the engine's arrays, by capacity, named as the fields
    /// (`pos`, `nlist.hist`, `wall_contacts`, ...). Arrays a run does not use hold none.
    pub fn memory_breakdown(&self) -> Vec<(&'static str, usize)> {
        fn b<T>(v: &Vec<T>) -> usize {
            v.capacity() * std::mem::size_of::<T>()
        }
        let p = &self.particles;
        let nl = &self.nlist;
        let frac = |v: &Vec<Vec<f64>>| b(v) + v.iter().map(b).sum::<usize>();
        vec![
            ("id", b(&p.id)),
            ("pos", b(&p.pos)),
            ("vel", b(&p.vel)),
            ("omega", b(&p.omega)),
            ("force", b(&p.force)),
            ("torque", b(&p.torque)),
            ("radius", b(&p.radius)),
            ("mass", b(&p.mass)),
            ("inv_mass", b(&p.inv_mass)),
            ("material", b(&p.material)),
            ("frozen", b(&p.frozen)),
            ("image", b(&p.image)),
            ("nlist.row_start", b(&nl.row_start)),
            ("nlist.j", b(&nl.j)),
            ("nlist.pairs", b(&nl.pairs)),
            ("nlist.hist", b(&nl.hist)),
            ("nlist.hist_s", b(&nl.hist_s)),
            ("nlist.shift", b(&nl.shift)),
            ("nlist.step_row", b(&nl.step_row)),
            ("nlist.row_delta", b(&nl.row_delta)),
            ("nlist.rev_start", b(&nl.rev_start)),
            ("nlist.rev_pair", b(&nl.rev_pair)),
            ("nlist.rev_pos", b(&nl.rev_pos)),
            ("nlist.touched", b(&nl.touched)),
            ("nlist.ref_pos", b(&nl.ref_pos)),
            ("nlist.outer_start", b(&nl.outer_start)),
            ("nlist.outer_j", b(&nl.outer_j)),
            ("nlist.outer_shift", b(&nl.outer_shift)),
            ("nlist.prune_pos", b(&nl.prune_pos)),
            ("nlist.roll_hist", b(&nl.roll_hist)),
            ("nlist.couples", b(&nl.couples)),
            ("nlist.frac_hist", frac(&nl.frac_hist)),
            ("row_couple", b(&self.row_couple)),
            ("wall_contacts", self.wall_contacts.bytes()),
            ("wall_partial", b(&self.wall_partial)),
        ]
    }

    /// Slot indices ordered by particle id (the order arrays are shown to users).
    ///
    /// Kept between calls while the slots stay where they are (no list build, no
    /// particle added), so the arrays of one output frame share one sort. A kept order
    /// is used again only if it still has one entry per slot and reads the ids in
    /// ascending order: ids are unique, so that makes it the order by id (an O(N) check
    /// against the sort's O(N log N)).
    pub fn order_by_id(&self) -> std::sync::Arc<Vec<usize>> {
        let id = &self.particles.id;
        let mut kept = self.id_order.lock().unwrap_or_else(|e| e.into_inner());
        if kept.len() != id.len() || !kept.windows(2).all(|w| id[w[0]] < id[w[1]]) {
            let mut o: Vec<usize> = (0..id.len()).collect();
            o.sort_unstable_by_key(|&k| id[k]);
            *kept = std::sync::Arc::new(o);
        }
        kept.clone()
    }

    pub(crate) fn law(&self, a: u32, b: u32) -> &PairLaw {
        &self.table[a as usize * self.n_mat + b as usize]
    }

    /// The shortest contact time over the material pairs present (s), with the
    /// reference impact speed used for Hertz laws.
    pub fn estimate_contact_time(&self) -> f64 {
        self.time_scales().0
    }

    /// The shortest normal contact duration ([`Engine::estimate_contact_time`]) and the
    /// shortest half period of the contact springs: tangential (`pi sqrt(m_t / k_t)`,
    /// with `1/m_t = (1 + R^2 m/I)/m*`, the rotation of both bodies included; Mindlin
    /// `k_t` at the largest overlap of the reference impact), rolling and twisting
    /// (`pi sqrt(I* / k)`, `1/I* = 1/I_i + 1/I_j`). The time step must resolve both.
    fn time_scales(&self) -> (f64, f64) {
        let p = &self.particles;
        if p.is_empty() {
            return (f64::INFINITY, f64::INFINITY);
        }
        // smallest particle per material
        let mut rmin = vec![f64::INFINITY; self.n_mat];
        let mut vmax: f64 = 0.0;
        for i in 0..p.len() {
            let m = p.material[i] as usize;
            rmin[m] = rmin[m].min(p.radius[i]);
            vmax = vmax.max(norm(p.vel[i]) + norm(p.omega[i]) * p.radius[i]);
        }
        let mut lmax: f64 = 0.0;
        for a in 0..self.dimension as usize {
            lmax = lmax.max(self.domain.len[a]);
        }
        let g = norm(self.gravity);
        let wmax = self.walls.iter().map(|w| w.max_speed()).fold(0.0, f64::max);
        let mut vref = (2.0 * vmax).max((2.0 * g * lmax).sqrt()).max(2.0 * wmax);
        let mut tc = f64::INFINITY;
        let mut ts = f64::INFINITY;
        // R^2 m / I: 5/2 for spheres, 2 for discs
        let kappa = if self.dimension == 2 { 2.0 } else { 2.5 };
        let rho = |m: usize| self.config.materials[m].density;
        let min_r = rmin.iter().cloned().fold(f64::INFINITY, f64::min);
        if vref == 0.0 {
            // nothing moves yet: a speed at which overlaps reach 1% of the radius
            vref = f64::NAN;
        }
        for a in 0..self.n_mat {
            if !rmin[a].is_finite() {
                continue;
            }
            let (ma, ia) = mass_inertia(self.dimension, rho(a), rmin[a]);
            // (m*, R*, I*, partner material)
            let mut partners: Vec<(f64, f64, f64, u32)> = Vec::new();
            for b in 0..self.n_mat {
                if rmin[b].is_finite() {
                    let (mb, ib) = mass_inertia(self.dimension, rho(b), rmin[b]);
                    partners.push((
                        ma * mb / (ma + mb),
                        rmin[a] * rmin[b] / (rmin[a] + rmin[b]),
                        ia * ib / (ia + ib),
                        b as u32,
                    ));
                }
            }
            for w in &self.walls {
                partners.push((ma, rmin[a], ia, w.material));
            }
            for (meff, reff, ieff, b) in partners {
                let law = *self.law(a as u32, b);
                let v = if vref.is_nan() {
                    // Hertz: v such that delta_max = 0.01 min radius
                    if law.normal.hertzian() {
                        let k = law.kn * reff.sqrt();
                        let d: f64 = 0.01 * min_r;
                        (0.8 * k * d.powf(2.5) / meff).sqrt()
                    } else {
                        1.0
                    }
                } else {
                    vref
                };
                tc = tc.min(contact::contact_time(&law, meff, reff, v));
                let half_period = |inertia: f64, k: f64| {
                    if k > 0.0 {
                        std::f64::consts::PI * (inertia / k).sqrt()
                    } else {
                        f64::INFINITY
                    }
                };
                let kt = match law.tangential {
                    TangentialKind::LinearHistory => law.kt,
                    TangentialKind::Mindlin => {
                        // k_t = k_t0 sqrt(R* delta_max)
                        let dmax = if law.normal.hertzian() {
                            (1.25 * meff * v * v / (law.kn * reff.sqrt())).powf(0.4)
                        } else {
                            v * (meff / law.kn.max(law.k2)).sqrt()
                        };
                        law.kt * (reff * dmax).sqrt()
                    }
                    _ => 0.0,
                };
                ts = ts.min(half_period(meff / (1.0 + kappa), kt));
                if law.rolling == RollingKind::Spring {
                    ts = ts.min(half_period(ieff, law.k_r));
                }
                if law.twisting == TwistingKind::Spring {
                    ts = ts.min(half_period(ieff, law.k_tw));
                }
            }
        }
        (tc, ts)
    }

    /// Set up dt, the neighbour list and the initial forces. Called by the first run.
    pub fn prepare(&mut self) -> Result<()> {
        if self.prepared {
            return Ok(());
        }
        let (tc, ts) = self.time_scales();
        self.contact_time = tc;
        if self.step > 0 && self.dt > 0.0 {
            // particles added after a run: keep the time step (time = step * dt)
        } else {
            self.choose_dt(tc, ts)?;
        }
        if let (Some(a), true) = (self.config.contact.fractional_order, self.nlist.with_frac) {
            let mem = self.config.contact.fractional_memory.unwrap_or(4000);
            let (b, sc) = contact::l1_weights(a, self.dt, mem);
            self.frac_b = b;
            self.frac_scale = sc;
        }
        self.setup_lists()
    }

    /// dt from the normal contact duration `tc` and the spring half period `ts`: the
    /// collision is resolved by `DT_*_FRACTION` of `tc`, the springs by
    /// `DT_SPRING_*_FRACTION` of `ts`, whichever is shorter.
    fn choose_dt(&mut self, tc: f64, ts: f64) -> Result<()> {
        let auto = (DT_AUTO_FRACTION * tc).min(DT_SPRING_AUTO_FRACTION * ts);
        let (limit_c, limit_s) = (DT_MAX_FRACTION * tc, DT_SPRING_MAX_FRACTION * ts);
        let limit = limit_c.min(limit_s);
        match self.config.dt {
            Some(dt) => {
                if limit.is_finite() && dt > limit {
                    let what = if limit_s < limit_c {
                        format!(
                            "the tangential/rolling spring half period is t_s = {ts:.4e} s \
                             (normal contact time {tc:.4e} s), the safe limit is t_s/{:.0}",
                            1.0 / DT_SPRING_MAX_FRACTION
                        )
                    } else {
                        format!(
                            "the shortest contact time is {tc:.4e} s, the safe limit is t_c/{:.0}",
                            1.0 / DT_MAX_FRACTION
                        )
                    };
                    return Err(Error::invalid(
                        "dt",
                        dt,
                        format!("too large: {what} = {limit:.4e} s (automatic: {auto:.4e} s)"),
                    ));
                }
                self.dt = dt;
            }
            None => {
                if !auto.is_finite() {
                    return Err(Error::invalid(
                        "dt",
                        "auto",
                        "no particles: cannot choose a time step",
                    ));
                }
                self.dt = auto;
            }
        }
        Ok(())
    }

    fn setup_lists(&mut self) -> Result<()> {
        let p = &self.particles;
        let rmin = p.radius.iter().cloned().fold(f64::INFINITY, f64::min);
        let rmax = p.radius.iter().cloned().fold(0.0, f64::max);
        let skin = self.config.skin.unwrap_or(0.2 * rmin.min(rmax));
        self.nlist.skin = skin;
        self.nlist.local_adds = self
            .config
            .compact_pairs
            .unwrap_or_else(|| crate::neighbor::compact_by_default(p.len()));
        let reach = self
            .table
            .iter()
            .map(|l| l.range_for(rmax))
            .fold(0.0, f64::max);
        self.nlist.reach = reach;
        self.nlist.with_scalar = self.table.iter().any(PairLaw::has_scalar_history);
        for a in 0..self.dimension as usize {
            if self.domain.periodic[a] && self.domain.len[a] < 2.0 * (2.0 * rmax + skin + reach) {
                return Err(Error::invalid(
                    format!("domain.hi[{a}]"),
                    self.domain.hi[a],
                    format!(
                        "periodic length {} is shorter than twice the neighbour cutoff {}",
                        self.domain.len[a],
                        2.0 * rmax + skin + reach
                    ),
                ));
            }
        }
        for w in self.walls.iter_mut() {
            w.set_time(self.time);
        }
        self.rebuild();
        // initial overlaps
        let (worst, i, j) = self.max_overlap_fraction();
        if worst > self.config.max_initial_overlap {
            let other = if j > u64::MAX - self.walls.len() as u64 {
                format!("wall {}", u64::MAX - j)
            } else {
                format!("id {j}")
            };
            return Err(Error::invalid(
                "particles",
                format!("overlap of id {i} and {other} = {worst:.3} of the smaller radius"),
                format!(
                    "initial overlaps above max_initial_overlap = {} are refused",
                    self.config.max_initial_overlap
                ),
            ));
        }
        let pool = self.pool.take().expect("thread pool");
        pool.install(|| self.compute_forces(false));
        self.pool = Some(pool);
        self.prepared = true;
        Ok(())
    }

    fn max_overlap_fraction(&self) -> (f64, u64, u64) {
        let p = &self.particles;
        let mut worst = (0.0, 0, 0);
        for i in 0..p.len() {
            for k in self.nlist.row_start[i]..self.nlist.row_start[i + 1] {
                let j = self.nlist.j[k as usize] as usize;
                let d = norm(self.domain.delta(p.pos[i], p.pos[j]));
                let delta = p.radius[i] + p.radius[j] - d;
                let f = delta / p.radius[i].min(p.radius[j]);
                if f > worst.0 {
                    worst = (f, p.id[i], p.id[j]);
                }
            }
            for (k, w) in self.walls.iter().enumerate() {
                let f = (p.radius[i] - w.distance(p.pos[i])) / p.radius[i];
                if f > worst.0 {
                    worst = (f, p.id[i], u64::MAX - k as u64);
                }
            }
        }
        worst
    }

    /// The largest squared displacement of a particle since the last list build, as the
    /// gather measures it when the list is not pruned.
    fn disp2_since_build(&self) -> f64 {
        let p = &self.particles;
        p.pos
            .par_iter()
            .zip(self.nlist.ref_pos.par_iter())
            .map(|(x, r)| norm2(sub(*x, *r)))
            .reduce(|| 0.0, f64::max)
    }

    /// Sort the particles and rebuild the list (carrying every history over); must run
    /// inside the engine's thread pool.
    fn rebuild_lists(&mut self) {
        // the switch takes effect at a build, which starts a list of either kind
        self.nlist.inner_skin = if self.prune_lists {
            INNER_SKIN * self.nlist.skin
        } else {
            0.0
        };
        self.nlist.prune_keep_max = self.prune_keep_max;
        let perm = self
            .nlist
            .rebuild(&self.domain, &mut self.particles, self.dimension);
        self.nlist.prune_step = self.step;
        self.wall_contacts.permute(&perm);
    }

    /// Rebuild the neighbour list now, as a step does once a particle has moved more
    /// than half the skin (spatial sort, candidate search, history carried over); the
    /// state and the results of later steps are those of a build at this point. A
    /// diagnostic for timing the build: as inside a step, the new list's pair forces are
    /// filled by the next evaluation, so the contact snapshot and the contact stress
    /// read between this call and the next step show the pair contacts without force.
    pub fn rebuild_now(&mut self) -> Result<()> {
        self.prepare()?;
        let t = std::time::Instant::now();
        self.rebuild();
        self.timers[2] += t.elapsed().as_secs_f64();
        Ok(())
    }

    fn rebuild(&mut self) {
        let pool = self.pool.take().expect("thread pool");
        pool.install(|| self.rebuild_lists());
        self.pool = Some(pool);
    }

    /// Advance `n` steps.
    pub fn run_steps(&mut self, n: u64) -> Result<()> {
        self.prepare()?;
        let pool = self.pool.take().expect("thread pool");
        self.passes = Some(pool.passes());
        // one hand-over to the pool for the whole run, not one per step (each costs a
        // wake-up of the worker threads: tens of microseconds, which on a bed of 1000
        // particles is as much as the step itself)
        let r = pool.install(|| {
            // the kick + drift that opens a step is fused into the pass that closes the
            // step before it (same operations in the same order, one pass less)
            let mut disp2 = None;
            for k in 0..n {
                disp2 = self.step_once(disp2, k + 1 < n)?;
            }
            Ok(())
        });
        self.passes = None;
        self.pool = Some(pool);
        r
    }

    /// One velocity-Verlet step. `disp2`: the opening kick + drift was already done by
    /// the previous step (with this largest squared displacement since the list
    /// build); `open_next`: also do the next step's opening kick + drift, whose
    /// displacement is returned.
    fn step_once(&mut self, disp2: Option<f64>, open_next: bool) -> Result<Option<f64>> {
        let mut clock = std::time::Instant::now();
        let mut lap = |k: usize, timers: &mut [f64; 6]| {
            let now = std::time::Instant::now();
            timers[k] += (now - clock).as_secs_f64();
            clock = now;
        };
        let dt = self.dt;
        let half = 0.5 * dt;
        // first half kick and drift; the largest displacement since the last list
        // build comes out of the same pass (max is exact in any order)
        let disp2 = if let Some(d) = disp2 {
            d
        } else {
            let p = &mut self.particles;
            let refp = self.nlist.test_pos(p.len());
            let have_ref = refp.len() == p.pos.len();
            p.pos
                .par_chunks_mut(CHUNK)
                .zip(p.vel.par_chunks_mut(CHUNK))
                .zip(p.omega.par_chunks_mut(CHUNK))
                .enumerate()
                .map(|(c, ((x, v), w))| {
                    let o = c * CHUNK;
                    let mut m2: f64 = 0.0;
                    for k in 0..x.len() {
                        let i = o + k;
                        let im = p.inv_mass[i];
                        let inertia = inertia_of(p.inertia_factor, p.mass[i], p.radius[i]);
                        let ii = inv_inertia_of(im, inertia);
                        open_step(
                            &mut x[k],
                            &mut v[k],
                            &mut w[k],
                            p.force[i],
                            p.torque[i],
                            im,
                            ii,
                            half,
                            dt,
                        );
                        if have_ref {
                            m2 = m2.max(norm2(sub(x[k], refp[i])));
                        }
                    }
                    m2
                })
                .reduce(|| 0.0, f64::max)
        };
        lap(0, &mut self.timers);
        self.step += 1;
        self.time = self.step as f64 * dt;
        let t = self.time;
        for w in self.walls.iter_mut() {
            w.set_time(t);
        }
        let h = 0.5 * self.nlist.skin;
        let n = self.particles.len();
        let pruned = self.nlist.pruned(n);
        let rebuild = self.nlist.ref_pos.len() != n
            || if pruned {
                // `disp2` is since the last prune: with the drift from the build to the
                // prune it bounds the displacement since the build, which is measured
                // (as the gather would) only where the bound reaches half the skin
                let bound = (disp2.sqrt() + self.nlist.prune_drift) * (1.0 + 1e-9);
                bound > h && self.disp2_since_build() > h * h
            } else {
                disp2 > h * h
            };
        let hi = 0.5 * self.nlist.inner_skin;
        let prune = !rebuild && pruned && hi > 0.0 && disp2 > hi * hi;
        lap(1, &mut self.timers);
        if rebuild {
            self.rebuild_lists();
            lap(2, &mut self.timers);
        } else if prune {
            let p = &self.particles;
            let nl = &mut self.nlist;
            // the pairs the last prune dropped per particle, and the steps since it
            let dropped = (nl.outer_j.len() - nl.j.len()) as f64 / n.max(1) as f64;
            let steps = self.step.saturating_sub(nl.prune_step) as f64;
            if steps * dropped < self.prune_payback {
                nl.unprune(p);
            } else {
                nl.prune(p);
            }
            nl.prune_step = self.step;
            lap(2, &mut self.timers);
        }
        self.compute_pair_forces(true);
        lap(3, &mut self.timers);
        let (bad, next) = self.gather_forces(true, Some((half, open_next)));
        lap(4, &mut self.timers);
        let p = &self.particles;
        lap(5, &mut self.timers);
        if bad != usize::MAX {
            return Err(Error::NonFinite {
                step: self.step,
                id: p.id[bad],
                what: "position or velocity".into(),
            });
        }
        Ok(open_next.then_some(next))
    }

    /// Whether the pair pass takes a lane pass: [`Engine::lanes`] is on, the CPU has the
    /// instructions (AVX-512 for `pair_lanes`, [`lanes_isa`]; else AVX2 and FMA for the
    /// four-lane `pair_lanes4`, [`lanes4_isa`]), and the law is the one they implement:
    /// Hertz (either damping term) with Mindlin, or the linear spring-dashpot with the
    /// linear history spring; one material, no reach, no rolling, twisting or fractional
    /// state. The AVX-512 pass also requires that the pass does not prefetch (the bed's
    /// list window fits the cache, [`NeighborList::prefetch_pays`], or the list has the
    /// compact layout, [`NeighborList::local_adds`], which leaves the lanes fewer slots to
    /// stream); the four-lane pass prefetches for itself and takes every bed unless
    /// [`Engine::prefetch`] is forced on. The set-up evaluation, which does not advance
    /// the history, always takes the scalar pass.
    pub fn lanes_apply(&self) -> bool {
        let isa = lanes_isa() || lanes4_isa();
        if !self.lanes || self.baseline_only || !isa || self.table.is_empty() {
            return false;
        }
        let nl = &self.nlist;
        let (nk, tk) = contact::kind_codes(&self.table[0]);
        ((nk == contact::NK_HERTZ && tk == contact::TK_MINDLIN)
            || (nk == contact::NK_LINEAR && tk == contact::TK_LINEAR))
            && self.n_mat == 1
            && nl.reach == 0.0
            && !nl.with_couples
            && !nl.with_frac
            && !nl.with_scalar
            && lanes_fit(self.particles.len(), nl.j.len())
            && if self.eight_lanes() {
                // beds beyond the cache: the scalar pass with its prefetch is faster (1e6
                // scaling bed: 56 against 69 to 79 ns per particle-step for the pair
                // pass), unless the compact layout leaves the lanes fewer slots to stream
                !self
                    .prefetch
                    .unwrap_or_else(|| nl.prefetch_pays() && !nl.local_adds)
            } else {
                // the four-lane scan prefetches what its kernel reads, on every bed
                // (`pair_lanes4`); a prefetch forced on takes the scalar pass
                self.prefetch != Some(true)
            }
    }

    /// Whether a lane pass takes eight AVX-512 lanes (`pair_lanes`, [`lanes_isa`])
    /// rather than four AVX2 lanes (`pair_lanes4`, [`lanes4_isa`], or
    /// [`Engine::lanes4_only`]).
    fn eight_lanes(&self) -> bool {
        lanes_isa() && !(self.lanes4_only && lanes4_isa())
    }

    /// Evaluate every force and torque at the current state.
    ///
    /// `update_history`: false for the set-up evaluation (no history increment).
    pub fn compute_forces(&mut self, update_history: bool) {
        self.compute_pair_forces(update_history);
        self.gather_forces(update_history, None);
    }

    /// Pass 1: particle-particle forces of every listed pair, stored per pair.
    fn compute_pair_forces(&mut self, update_history: bool) {
        let dt = if update_history { self.dt } else { 0.0 };
        let lanes_apply = self.lanes_apply();
        let eight = self.eight_lanes();
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (lanes_apply, eight);
        let n = self.particles.len();
        let passes = self.passes.clone();
        let p = &mut self.particles;
        let nl = &mut self.nlist;
        let table = &self.table;
        let nm = self.n_mat;
        // pass 1: pair forces, parallel over rows in fixed chunks (blocks of
        // PAIR_BLOCK rows with local adds, whose pairs within a block need no slot)
        let block = nl.pass_block();
        {
            let row_start = &nl.row_start;
            let jv = &nl.j;
            let pairs_ptr = Shared(nl.pairs.as_mut_ptr());
            let rev_pos = &nl.rev_pos[..];
            // each chunk of CHUNK rows gets its own slices of the per-pair arrays (its
            // pairs are a contiguous range, as rows are) and of the per-row sums; built
            // inside the task from raw pointers, so the pass allocates nothing
            let with_couples = nl.with_couples;
            self.row_couple
                .resize(if with_couples { n } else { 0 }, [0.0; 3]);
            let parts = ChunkParts {
                touched: Shared(nl.touched.as_mut_ptr()),
                hist: Shared(nl.hist.as_mut_ptr()),
                hist_s: Shared(nl.hist_s.as_mut_ptr()),
                roll_hist: Shared(nl.roll_hist.as_mut_ptr()),
                couples: Shared(nl.couples.as_mut_ptr()),
                row_couple: Shared(self.row_couple.as_mut_ptr()),
                frac: Shared(nl.frac_hist.as_mut_ptr()),
                force: Shared(p.force.as_mut_ptr()),
                torque: Shared(p.torque.as_mut_ptr()),
            };
            // the slices below must not overrun the arrays
            let total = row_start[n] as usize;
            assert!(nl.touched.len() == total && nl.hist.len() == total);
            let with_scalar = nl.with_scalar;
            assert!(!with_scalar || nl.hist_s.len() == total);
            // pairs within reach keep their bridge flag in slot 3
            assert!(nl.reach == 0.0 || with_scalar);
            assert!(!with_couples || (nl.roll_hist.len() == total && nl.couples.len() == total));
            assert!(!nl.with_frac || nl.frac_hist.len() == total);
            assert!(p.force.len() == n && p.torque.len() == n);
            assert!(p.mass.len() == n && p.inv_mass.len() == n);
            let with_frac = nl.with_frac;
            let shift = &nl.shift;
            let shifts = &nl.shifts;
            let (pos, vel, omega, radius) = (&p.pos[..], &p.vel[..], &p.omega[..], &p.radius[..]);
            let material = &p.material[..];
            let (nk, tk) = contact::kind_codes(&table[0]);
            let ctx = PairCtx {
                n,
                dt,
                update_history,
                nm,
                table,
                pos,
                vel,
                omega,
                radius,
                material,
                mass: &p.mass,
                inv_mass: &p.inv_mass,
                row_start,
                jv,
                step_row: &nl.step_row,
                row_delta: &nl.row_delta,
                shift,
                shifts,
                reach: nl.reach,
                front: if self.front_prefetch { nl.front } else { 0 },
                prefetch: self.prefetch.unwrap_or_else(|| nl.prefetch_pays()),
                local_adds: nl.local_adds,
                stream_sums: self.stream_sums.unwrap_or_else(|| nl.stream_sums_pay()),
                rev_pos,
                pairs_ptr,
                frac_b: &self.frac_b,
                frac_scale: self.frac_scale,
            };
            let wide = !self.baseline_only && wide_isa();
            let v3 = !self.baseline_only && lanes4_isa();
            macro_rules! pick {
                ($nk:expr, $tk:expr) => {{
                    #[cfg(target_arch = "x86_64")]
                    let f = if wide {
                        pair_chunk_wide::<{ $nk }, { $tk }> as PairChunkFn
                    } else if v3 {
                        pair_chunk_v3::<{ $nk }, { $tk }> as PairChunkFn
                    } else {
                        pair_chunk_base::<{ $nk }, { $tk }> as PairChunkFn
                    };
                    #[cfg(not(target_arch = "x86_64"))]
                    let f = pair_chunk_base::<{ $nk }, { $tk }> as PairChunkFn;
                    f
                }};
            }
            use contact::{NK_DMT, NK_FRAC, NK_HERTZ, NK_HERTZ_ABS, NK_HYST, NK_JKR};
            use contact::{NK_KK, NK_LINEAR};
            // Hertz without relative damping anywhere in the table: the variant that
            // skips that term (same numbers, a square root less per contact)
            let nk = if nk == NK_HERTZ && table.iter().all(|l| l.cn_rel == 0.0) {
                NK_HERTZ_ABS
            } else {
                nk
            };
            use contact::{TK_KINETIC, TK_LINEAR, TK_MINDLIN, TK_NONE};
            macro_rules! by_tk {
                ($nk:expr) => {
                    match tk {
                        TK_NONE => pick!($nk, TK_NONE),
                        TK_KINETIC => pick!($nk, TK_KINETIC),
                        TK_LINEAR => pick!($nk, TK_LINEAR),
                        _ => pick!($nk, TK_MINDLIN),
                    }
                };
            }
            let f: PairChunkFn = match nk {
                NK_LINEAR => by_tk!(NK_LINEAR),
                NK_HERTZ => by_tk!(NK_HERTZ),
                NK_HERTZ_ABS => by_tk!(NK_HERTZ_ABS),
                NK_KK => by_tk!(NK_KK),
                NK_HYST => by_tk!(NK_HYST),
                NK_DMT => by_tk!(NK_DMT),
                NK_JKR => by_tk!(NK_JKR),
                _ => by_tk!(NK_FRAC),
            };
            let parts = &parts;
            #[cfg(target_arch = "x86_64")]
            if update_history && lanes_apply {
                debug_assert!(nk == NK_HERTZ || nk == NK_HERTZ_ABS || nk == NK_LINEAR);
                let lc = &ctx;
                // the linear spring-dashpot + linear history, or Hertz + Mindlin
                let f = match (nk == NK_LINEAR, nl.local_adds, eight) {
                    (true, false, true) => crate::pair_lanes::lanes_chunk::<true, false>,
                    (false, false, true) => crate::pair_lanes::lanes_chunk::<false, false>,
                    (true, true, true) => crate::pair_lanes::lanes_chunk::<true, true>,
                    (false, true, true) => crate::pair_lanes::lanes_chunk::<false, true>,
                    // AVX2 and FMA only (`lanes4_isa`): four lanes
                    (true, false, false) => crate::pair_lanes4::lanes4_chunk::<true, false>,
                    (false, false, false) => crate::pair_lanes4::lanes4_chunk::<false, false>,
                    (true, true, false) => crate::pair_lanes4::lanes4_chunk::<true, true>,
                    (false, true, false) => crate::pair_lanes4::lanes4_chunk::<false, true>,
                };
                let chunk = |c: usize| {
                    let (first, last) = (c * block, ((c + 1) * block).min(n));
                    let (a, b) = (row_start[first] as usize, row_start[last] as usize);
                    // SAFETY: as for the scalar pass below; `lanes_isa` found AVX-512
                    // F, VL, BW and DQ (else `lanes4_isa` AVX2 and FMA for the
                    // four-lane pass), `lanes_fit` the 32-bit lane offsets.
                    unsafe {
                        f(
                            lc,
                            first,
                            last,
                            parts.touched.range(a, b),
                            parts.hist.range(a, b),
                            parts.force.range(first, last),
                            parts.torque.range(first, last),
                        )
                    }
                };
                over_chunks(passes.as_deref(), n.div_ceil(block), &chunk);
                return;
            }
            let chunk = |c: usize| {
                let (first, last) = (c * block, ((c + 1) * block).min(n));
                let (a, b) = (row_start[first] as usize, row_start[last] as usize);
                // SAFETY: chunk c alone owns rows first..last and their pairs a..b (rows
                // are contiguous and in order), all within the arrays (asserted above);
                // `f` is the wide variant only where `wide_isa` found the CPU has it.
                unsafe {
                    let cpl = with_couples.then(|| {
                        (
                            parts.roll_hist.range(a, b),
                            parts.couples.range(a, b),
                            parts.row_couple.range(first, last),
                        )
                    });
                    f(
                        &ctx,
                        first,
                        parts.touched.range(a, b),
                        (
                            parts.hist.range(a, b),
                            with_scalar.then(|| parts.hist_s.range(a, b)),
                        ),
                        (
                            parts.force.range(first, last),
                            parts.torque.range(first, last),
                        ),
                        cpl,
                        with_frac.then(|| parts.frac.range(a, b)),
                    )
                }
            };
            over_chunks(passes.as_deref(), n.div_ceil(block), &chunk);
        }
    }

    /// Bring [`Engine::chunk_box`] up to date after a list build: per gather chunk, the
    /// box of its particles' positions at the build and their largest radius (empty
    /// before the first build). The gather uses it to skip walls out of reach.
    fn chunk_boxes(&mut self) {
        let nl = &self.nlist;
        let p = &self.particles;
        let n = p.len();
        let nc = n.div_ceil(CHUNK);
        if !self.wall_cull || nl.ref_pos.len() != n || self.walls.is_empty() {
            self.chunk_box.1.clear();
            return;
        }
        if self.chunk_box.0 == nl.builds && self.chunk_box.1.len() == nc {
            return;
        }
        self.chunk_box = (
            nl.builds,
            (0..nc)
                .into_par_iter()
                .map(|c| {
                    let (o, e) = (c * CHUNK, ((c + 1) * CHUNK).min(n));
                    let mut lo = [f64::INFINITY; 3];
                    let mut hi = [f64::NEG_INFINITY; 3];
                    let mut rmax: f64 = 0.0;
                    for k in o..e {
                        let x = nl.ref_pos[k];
                        for a in 0..3 {
                            lo[a] = lo[a].min(x[a]);
                            hi[a] = hi[a].max(x[a]);
                        }
                        rmax = rmax.max(p.radius[k]);
                    }
                    ([lo, hi], rmax)
                })
                .collect(),
        );
    }

    /// Per gather chunk, the walls the next evaluation skips as out of reach
    /// ([`walls_out_of_reach`]), at the current state.
    fn chunk_culls(&mut self) -> Vec<u64> {
        self.chunk_boxes();
        let (reach, half_skin) = (self.nlist.reach, 0.5 * self.nlist.skin);
        self.chunk_box
            .1
            .iter()
            .zip(&self.wall_contacts.chunks)
            .map(|(b, recs)| walls_out_of_reach(&self.walls, *b, reach, half_skin, recs))
            .collect()
    }

    /// How many (gather chunk, wall) pairs the next evaluation skips as out of reach
    /// (see [`Engine::wall_cull`]), at the current state: a diagnostic.
    pub fn walls_skipped(&mut self) -> usize {
        self.chunk_culls()
            .iter()
            .map(|c| c.count_ones() as usize)
            .sum()
    }

    /// Whether the gather may run blocks in lanes (`gather_lanes`): [`Engine::lanes`] is
    /// on, not [`Engine::baseline_only`], and the CPU has AVX-512 F, VL and DQ
    /// ([`lanes_isa`]).
    fn gather_lanes_on(&self) -> bool {
        self.lanes && !self.baseline_only && lanes_isa()
    }

    /// How many gather chunks are [`free_of_walls`] at the current state.
    fn chunks_free_of_walls(&mut self) -> usize {
        let (couples, nw) = (self.nlist.with_couples, self.walls.len());
        self.chunk_culls()
            .into_iter()
            .filter(|&cull| free_of_walls(couples, nw, cull))
            .count()
    }

    /// How many gather blocks the next evaluation runs in lanes (see
    /// `tail_in_lanes`), at the current state: a diagnostic.
    pub fn gather_lane_blocks(&mut self) -> usize {
        if self.gather_lanes_on() {
            self.chunks_free_of_walls()
        } else {
            0
        }
    }

    /// How many gather chunks the next evaluation runs in the plain loop (see
    /// [`Engine::plain_gather`]; in lanes first where [`Engine::gather_lane_blocks`]
    /// counts them), at the current state: a diagnostic.
    pub fn gather_plain_blocks(&mut self) -> usize {
        if self.plain_gather {
            self.chunks_free_of_walls()
        } else {
            0
        }
    }

    /// Pass 2: per particle, sum its pair forces in a fixed order, add walls and body
    /// forces.
    ///
    /// With `kick = Some((dt/2, open))` the closing half kick of velocity Verlet is
    /// applied in the same pass, and with `open` also the next step's opening half kick
    /// and drift. Returns the first slot found non-finite (or `usize::MAX`) and the
    /// largest squared displacement since the list build after that drift.
    fn gather_forces(&mut self, update_history: bool, kick: Option<(f64, bool)>) -> (usize, f64) {
        let dt = if update_history { self.dt } else { 0.0 };
        let n = self.particles.len();
        let nw = self.walls.len();
        let wstride = nw.max(1);
        let nl = &self.nlist;
        let with_couples = nl.with_couples;
        let with_frac = nl.with_frac;
        self.wall_partial
            .resize(n.div_ceil(CHUNK) * wstride, [0.0; 3]);
        self.wall_contacts.resize(n);
        self.chunk_boxes();
        let lanes = self.gather_lanes_on();
        let nl = &self.nlist;
        let p = &mut self.particles;
        let refp = nl.test_pos(p.pos.len());
        let have_ref = refp.len() == p.pos.len();
        let ctx = GatherCtx {
            dt,
            dt_full: self.dt,
            update_history,
            kick,
            table: &self.table,
            nm: self.n_mat,
            walls: &self.walls,
            g: self.gravity,
            gb: self.gamma_b,
            radius: &p.radius,
            mass: &p.mass,
            inertia_factor: p.inertia_factor,
            material: &p.material,
            inv_mass: &p.inv_mass,
            refp: if have_ref { refp } else { &refp[..0] },
            with_couples,
            with_frac,
            reach: nl.reach,
            chunk_box: &self.chunk_box.1,
            half_skin: 0.5 * nl.skin,
            row_couple: &self.row_couple,
            frac_b: &self.frac_b,
            frac_scale: self.frac_scale,
            stream_prefetch: self.prefetch.unwrap_or_else(|| nl.stream_prefetch_pays()),
            lanes,
            plain: self.plain_gather,
            pairs: &nl.pairs,
            rev_start: &nl.rev_start,
            rev_pair: &nl.rev_pair,
            couples: &nl.couples,
        };
        let wc = &mut self.wall_contacts;
        assert!(wc.chunk == CHUNK && wc.chunks.len() >= n.div_ceil(CHUNK));
        assert!(wc.spare.len() == wc.chunks.len());
        assert!(p.force.len() == n && p.torque.len() == n && p.vel.len() == n);
        assert!(p.pos.len() == n && p.omega.len() == n && nl.rev_start.len() == n + 1);
        let parts = GatherParts {
            force: Shared(p.force.as_mut_ptr()),
            torque: Shared(p.torque.as_mut_ptr()),
            pos: Shared(p.pos.as_mut_ptr()),
            vel: Shared(p.vel.as_mut_ptr()),
            omega: Shared(p.omega.as_mut_ptr()),
            wall_recs: Shared(wc.chunks.as_mut_ptr()),
            wall_added: Shared(wc.spare.as_mut_ptr()),
            wall_partial: Shared(self.wall_partial.as_mut_ptr()),
        };
        let wide = !self.baseline_only && wide_isa();
        #[cfg(target_arch = "x86_64")]
        let f: GatherChunkFn = if wide {
            gather_chunk_wide
        } else if !self.baseline_only && lanes4_isa() {
            gather_chunk_v3
        } else {
            gather_chunk_base
        };
        #[cfg(not(target_arch = "x86_64"))]
        let f: GatherChunkFn = {
            let _ = wide;
            gather_chunk_base
        };
        let (ctx, parts) = (&ctx, &parts);
        let nc = n.div_ceil(CHUNK);
        self.chunk_out.resize(nc, (usize::MAX, 0.0));
        let out = Shared(self.chunk_out.as_mut_ptr());
        let chunk = |c: usize| {
            let (o, e) = (c * CHUNK, ((c + 1) * CHUNK).min(n));
            // SAFETY: chunk c alone owns particles o..e and its wall records, all
            // within the arrays (asserted above); `f` is the wide variant only where
            // `wide_isa` found the CPU has it.
            unsafe {
                let ch = GatherChunk {
                    io: GatherIo {
                        fo: parts.force.range(o, e),
                        to: parts.torque.range(o, e),
                        pc: parts.pos.range(o, e),
                        vc: parts.vel.range(o, e),
                        wc: parts.omega.range(o, e),
                    },
                    recs: &mut parts.wall_recs.range(c, c + 1)[0],
                    added: &mut parts.wall_added.range(c, c + 1)[0],
                    wp: parts.wall_partial.range(c * wstride, (c + 1) * wstride),
                };
                out.range(c, c + 1)[0] = f(ctx, c, ch);
            }
        };
        over_chunks(self.passes.as_deref(), nc, &chunk);
        // min and max: the same in any order
        let (bad, disp2) = self
            .chunk_out
            .iter()
            .fold((usize::MAX, 0.0f64), |a, b| (a.0.min(b.0), a.1.max(b.1)));
        // force on each wall: the chunks' partial sums in chunk order (the chunking is
        // fixed, so the sum does not depend on the thread count)
        for (w, wall) in self.walls.iter_mut().enumerate() {
            let mut s = [0.0; 3];
            for part in self.wall_partial.chunks(wstride) {
                s = add(s, part[w]);
            }
            wall.force = s;
        }
        (bad, disp2)
    }
}

/// Run `f(c)` for the chunks `0..chunks`: on the pass helpers where given (the step
/// loop), else on the rayon pool. Each chunk writes only its own part of the arrays, so
/// the results do not depend on which thread runs it.
fn over_chunks(passes: Option<&crate::pool::Passes>, chunks: usize, f: &(dyn Fn(usize) + Sync)) {
    match passes {
        Some(ps) => ps.run(chunks, f),
        None => (0..chunks).into_par_iter().for_each(f),
    }
}

/// The opening half kick and drift of velocity Verlet for one particle:
/// `v += dt/2 F/m`, `w += dt/2 T/I`, `x += dt v`. The stand-alone pass and the pass
/// that fuses it into the previous step both call this, so their bits agree.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn open_step(
    x: &mut V3,
    v: &mut V3,
    w: &mut V3,
    f: V3,
    t: V3,
    im: f64,
    ii: f64,
    half: f64,
    dt: f64,
) {
    for a in 0..3 {
        v[a] += half * f[a] * im;
        w[a] += half * t[a] * ii;
        x[a] += dt * v[a];
    }
}

/// A raw pointer into an array whose disjoint parts (ranges, or single slots as for the
/// pair forces, see the safety note in [`pair_chunk`]) the work items of a parallel
/// pass own.
pub(crate) struct Shared<T>(pub(crate) *mut T);

impl<T> Clone for Shared<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for Shared<T> {}

// SAFETY: only used to hand out disjoint parts, one per work item.
unsafe impl<T: Send> Send for Shared<T> {}
// SAFETY: as above.
unsafe impl<T: Send> Sync for Shared<T> {}

impl<T> Shared<T> {
    /// The entries `a..b`.
    ///
    /// # Safety
    /// `a..b` lies within the array, and no other live slice overlaps it.
    #[allow(clippy::mut_from_ref)]
    unsafe fn range<'a>(&self, a: usize, b: usize) -> &'a mut [T] {
        std::slice::from_raw_parts_mut(self.0.add(a), b - a)
    }
}

/// The arrays the pair pass splits by chunk: per pair (list order) and per row.
struct ChunkParts {
    touched: Shared<bool>,
    hist: Shared<V3>,
    hist_s: Shared<f64>,
    roll_hist: Shared<Hist>,
    couples: Shared<V3>,
    row_couple: Shared<V3>,
    frac: Shared<Vec<f64>>,
    force: Shared<V3>,
    torque: Shared<V3>,
}

/// Read-only inputs of the pair pass (the scalar pass and the lane pass, `pair_lanes`).
pub(crate) struct PairCtx<'a> {
    pub(crate) n: usize,
    pub(crate) dt: f64,
    pub(crate) update_history: bool,
    pub(crate) nm: usize,
    pub(crate) table: &'a [PairLaw],
    pub(crate) pos: &'a [V3],
    pub(crate) vel: &'a [V3],
    pub(crate) omega: &'a [V3],
    pub(crate) radius: &'a [f64],
    pub(crate) material: &'a [u32],
    pub(crate) row_start: &'a [u32],
    pub(crate) jv: &'a [u32],
    /// [`NeighborList::step_row`].
    pub(crate) step_row: &'a [u32],
    /// [`NeighborList::row_delta`].
    pub(crate) row_delta: &'a [u8],
    pub(crate) shift: &'a [u8],
    pub(crate) shifts: &'a [V3],
    pub(crate) mass: &'a [f64],
    pub(crate) inv_mass: &'a [f64],
    pub(crate) reach: f64,
    /// Rows ahead at which the four-lane pass prefetches the particles' state
    /// ([`NeighborList::front`]; 0: not).
    pub(crate) front: usize,
    /// Prefetch partners and reverse slots [`PREFETCH_AHEAD`] entries ahead.
    pub(crate) prefetch: bool,
    /// The list's [`NeighborList::local_adds`] (the pass's blocks are then
    /// [`NeighborList::pass_block`] rows).
    pub(crate) local_adds: bool,
    /// The lane pass in the compact layout writes each block's row sums with streaming
    /// stores (see [`NeighborList::stream_sums_pay`]).
    pub(crate) stream_sums: bool,
    pub(crate) rev_pos: &'a [u32],
    pub(crate) pairs_ptr: Shared<PairData>,
    pub(crate) frac_b: &'a [f64],
    pub(crate) frac_scale: f64,
}

/// History slices of one chunk: slots 0-2 per pair, and slot 3 where the laws use it.
type HistSlices<'a> = (&'a mut [V3], Option<&'a mut [f64]>);

/// Per row sums of one chunk, written into the particles' force and torque arrays (read
/// back and completed by the gather pass): the force on i and the sum of n x F_t.
type RowSums<'a> = (&'a mut [V3], &'a mut [V3]);

/// Rolling/twisting slices of one chunk: per pair history and couple, per row sum.
type Couples<'a> = Option<(&'a mut [Hist], &'a mut [V3], &'a mut [V3])>;

/// A compiled variant of [`pair_chunk`]; `unsafe` because the variant built for wider
/// instruction sets may only be called where the CPU has them ([`wide_isa`]).
type PairChunkFn = unsafe fn(
    &PairCtx<'_>,
    usize,
    &mut [bool],
    HistSlices<'_>,
    RowSums<'_>,
    Couples<'_>,
    Option<&mut [Vec<f64>]>,
);

/// Whether this CPU runs the variants of the pair pass compiled for AVX-512 (x86-64-v4
/// without its vector use: the scalar code is the same, but with 32 registers instead
/// of 16 it spills less). The results are bit-identical: Rust never contracts `a*b + c`
/// into an FMA, so enabling the instruction sets changes no arithmetic.
pub fn wide_isa() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx512f")
            && std::is_x86_feature_detected!("avx512vl")
            && std::is_x86_feature_detected!("avx2")
            && std::is_x86_feature_detected!("fma")
            && std::is_x86_feature_detected!("bmi2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether this CPU runs the lane pass (`pair_lanes`): [`wide_isa`] plus AVX-512 BW
/// and DQ.
pub fn lanes_isa() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        wide_isa()
            && std::is_x86_feature_detected!("avx512bw")
            && std::is_x86_feature_detected!("avx512dq")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether this CPU runs the four-lane pass (`pair_lanes4`) where it lacks the AVX-512
/// of [`lanes_isa`]: AVX2, FMA, BMI1 and BMI2 (x86-64-v3).
pub fn lanes4_isa() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2")
            && std::is_x86_feature_detected!("fma")
            && std::is_x86_feature_detected!("bmi1")
            && std::is_x86_feature_detected!("bmi2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether the lane pass can index the arrays with 32-bit lane offsets (three per
/// particle or per pair).
fn lanes_fit(n: usize, pairs: usize) -> bool {
    3 * n.max(pairs) < i32::MAX as usize
}

/// [`pair_chunk`] for the baseline instruction set.
fn pair_chunk_base<const NK: u8, const TK: u8>(
    ctx: &PairCtx<'_>,
    first: usize,
    chunk: &mut [bool],
    hchunk: HistSlices<'_>,
    sums: RowSums<'_>,
    cpl: Couples<'_>,
    frac: Option<&mut [Vec<f64>]>,
) {
    pair_chunk::<NK, TK>(ctx, first, chunk, hchunk, sums, cpl, frac)
}

/// [`pair_chunk`] compiled for AVX2 and FMA (x86-64-v3, see [`lanes4_isa`]) where the
/// CPU lacks AVX-512: the same code in three-operand instructions, bit-identical.
///
/// # Safety
/// Only where [`lanes4_isa`] is true.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,bmi1,bmi2")]
unsafe fn pair_chunk_v3<const NK: u8, const TK: u8>(
    ctx: &PairCtx<'_>,
    first: usize,
    chunk: &mut [bool],
    hchunk: HistSlices<'_>,
    sums: RowSums<'_>,
    cpl: Couples<'_>,
    frac: Option<&mut [Vec<f64>]>,
) {
    pair_chunk::<NK, TK>(ctx, first, chunk, hchunk, sums, cpl, frac)
}

/// [`pair_chunk`] compiled for AVX-512 (see [`wide_isa`]).
///
/// # Safety
/// Only where [`wide_isa`] is true.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,bmi1,bmi2,avx512f,avx512vl")]
unsafe fn pair_chunk_wide<const NK: u8, const TK: u8>(
    ctx: &PairCtx<'_>,
    first: usize,
    chunk: &mut [bool],
    hchunk: HistSlices<'_>,
    sums: RowSums<'_>,
    cpl: Couples<'_>,
    frac: Option<&mut [Vec<f64>]>,
) {
    pair_chunk::<NK, TK>(ctx, first, chunk, hchunk, sums, cpl, frac)
}

/// The pair pass over the rows `first..first + CHUNK`, for one combination of law kinds
/// fixed at compile time (no dispatch per pair). Inlined into each instruction-set
/// variant.
#[inline(always)]
fn pair_chunk<const NK: u8, const TK: u8>(
    ctx: &PairCtx<'_>,
    first: usize,
    chunk: &mut [bool],
    (hchunk, mut hs): HistSlices<'_>,
    (fsums, csums): RowSums<'_>,
    mut cpl: Couples<'_>,
    mut frac: Option<&mut [Vec<f64>]>,
) {
    let PairCtx {
        n,
        dt,
        update_history,
        nm,
        table,
        pos,
        vel,
        omega,
        radius,
        material,
        mass,
        inv_mass,
        row_start,
        jv,
        shift,
        shifts,
        reach,
        prefetch,
        local_adds,
        rev_pos,
        pairs_ptr,
        frac_b,
        frac_scale,
        ..
    } = *ctx;
    // SAFETY (all writes through `pairs_ptr` below): `rev_pos` maps the list pairs
    // between blocks one to one onto reverse slots, and each list pair belongs to
    // exactly one chunk, so no two threads write the same slot; nothing reads `pairs`
    // during this pass.
    let write = |k: usize, pd: PairData| unsafe {
        *pairs_ptr.0.add(*rev_pos.get_unchecked(k) as usize) = pd;
    };
    let last = (first + crate::neighbor::pass_block(local_adds)).min(n);
    let base = row_start[first] as usize;
    // with local adds the rows' sums start at zero: a pair within the chunk (`LOCAL`)
    // adds its force and `n x F_t` to j's sums here, before j's own row adds its pairs
    let mut spare = [([0.0; 3], [0.0; 3]); 8];
    let mut spare_slot = PairData::default();
    if local_adds {
        fsums[..last - first].fill([0.0; 3]);
        csums[..last - first].fill([0.0; 3]);
        if let Some((_, _, rc)) = cpl.as_mut() {
            rc[..last - first].fill([0.0; 3]);
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = prefetch;
    for i in first..last {
        let mut fsum = [0.0; 3];
        let mut csum = [0.0; 3];
        let xi = pos[i];
        let vi = vel[i];
        let wi = omega[i];
        let ri = radius[i];
        let (imi, mi) = (inv_mass[i], mass[i]);
        let laws = &table[material[i] as usize * nm..(material[i] as usize + 1) * nm];
        let (s, e) = (row_start[i] as usize, row_start[i + 1] as usize);
        let mut msum = [0.0; 3];
        // plain index loop: the list arrays share one index k (chunk-local q = k - base)
        assert!(e <= jv.len() && e <= shift.len());
        assert!(e - base <= chunk.len() && e - base <= hchunk.len());
        assert!(hs.as_ref().is_none_or(|s| e - base <= s.len()));
        for k in s..e {
            let q = k - base;
            #[cfg(target_arch = "x86_64")]
            if prefetch {
                use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
                let ka = (k + PREFETCH_AHEAD).min(jv.len() - 1);
                // SAFETY: ka < jv.len() = rev_pos.len(); a prefetch of an address inside
                // the arrays (a slot of pairs, a particle of the state) reads nothing.
                unsafe {
                    let (sa, ja) = (*rev_pos.get_unchecked(ka), *jv.get_unchecked(ka));
                    if sa != LOCAL {
                        _mm_prefetch::<_MM_HINT_T0>(pairs_ptr.0.add(sa as usize) as *const i8);
                    }
                    _mm_prefetch::<_MM_HINT_T0>(vel.as_ptr().add(ja as usize) as *const i8);
                    _mm_prefetch::<_MM_HINT_T0>(omega.as_ptr().add(ja as usize) as *const i8);
                    _mm_prefetch::<_MM_HINT_T0>(pos.as_ptr().add(ja as usize) as *const i8);
                    _mm_prefetch::<_MM_HINT_T0>(radius.as_ptr().add(ja as usize) as *const i8);
                }
            }
            // SAFETY: bounds asserted above for the whole row.
            let (j, sh, tch, ph) = unsafe {
                (
                    *jv.get_unchecked(k) as usize,
                    *shift.get_unchecked(k),
                    &mut *(chunk.get_unchecked_mut(q) as *mut bool),
                    &mut *(hchunk.get_unchecked_mut(q) as *mut V3),
                )
            };
            debug_assert!(j < n);
            // SAFETY: as above (rev_pos has the list's length); read only with local
            // adds, where a pair within the block has no slot
            let local = local_adds && unsafe { *rev_pos.get_unchecked(k) } == LOCAL;
            debug_assert!(local == (local_adds && crate::neighbor::is_local(i, j)));
            // SAFETY: list entries are slots of existing particles (< n),
            // an invariant of NeighborList::rebuild.
            let (xj, rj) = unsafe { (*pos.get_unchecked(j), *radius.get_unchecked(j)) };
            let mut dx = sub(xi, xj);
            if sh != NeighborList::NO_SHIFT {
                dx = sub(dx, shifts[sh as usize]);
            }
            let r2 = norm2(dx);
            let rs = ri + rj;
            let rr = rs + reach;
            if r2 >= rr * rr {
                // out of reach: clear what the last contact left (an untouched pair has
                // zero force and zero history already)
                if *tch {
                    *tch = false;
                    *ph = [0.0; 3];
                    if let Some(s) = hs.as_mut() {
                        s[q] = 0.0;
                    }
                    if !local {
                        write(k, PairData::default());
                    }
                }
                if let Some((rh, cp, _)) = cpl.as_mut() {
                    rh[q] = [0.0; 4];
                    cp[q] = [0.0; 3];
                }
                if let Some(fr) = frac.as_mut() {
                    fr[q].clear();
                }
                continue;
            }
            // SAFETY: as above.
            let (vj, wj) = unsafe { (*vel.get_unchecked(j), *omega.get_unchecked(j)) };
            // SAFETY: as above; `mass` and `inv_mass` have n entries, as `pos`.
            let [reff, meff] = unsafe {
                reduced_pair(
                    ri,
                    rj,
                    (imi, *inv_mass.get_unchecked(j)),
                    (mi, *mass.get_unchecked(j)),
                )
            };
            // one material (the usual case): no per-pair material lookup
            let matj = if nm == 1 {
                0
            } else {
                unsafe { *material.get_unchecked(j) as usize }
            };
            let r = r2.sqrt();
            let u = 1.0 / r;
            let nrm = scale(dx, u);
            let delta = rs - r;
            let law = &laws[matj];
            if delta <= 0.0 {
                // apart but within reach: capillary bridge (if formed), van der Waals,
                // a JKR neck (if the contact formed and delta > delta_c)
                let held = hs.as_ref().is_some_and(|s| s[q] > 0.0);
                let (fa, holds) = contact::apart(law, delta, reff, held);
                *ph = [0.0; 3];
                if let Some(s) = hs.as_mut() {
                    s[q] = if holds { 1.0 } else { 0.0 };
                }
                if let Some(fr) = frac.as_mut() {
                    fr[q].clear();
                }
                let pd = PairData {
                    force: scale(nrm, -fa),
                    cross: [0.0; 3],
                };
                *tch = true;
                if local {
                    // the zero n x F_t too, as the lane pass
                    fsums[j - first] = sub(fsums[j - first], pd.force);
                    csums[j - first] = add(csums[j - first], pd.cross);
                } else {
                    write(k, pd);
                }
                fsum = add(fsum, pd.force);
                if let Some((rh, cp, _)) = cpl.as_mut() {
                    rh[q] = [0.0; 4];
                    cp[q] = [0.0; 3];
                }
                continue;
            }
            let (vn, vt) = contact_velocity((vi, vj, wi, wj), (ri, rj), dx, u, nrm);
            let mut h = [ph[0], ph[1], ph[2], hs.as_ref().map_or(0.0, |s| s[q])];
            let mut frac_d = 0.0;
            if NK == contact::NK_FRAC {
                if let Some(fr) = frac.as_mut() {
                    frac_d = contact::fractional_derivative(frac_b, frac_scale, &fr[q], delta);
                    if update_history {
                        contact::fractional_push(&mut fr[q], delta, frac_b.len());
                    }
                }
            }
            // the tangential history rotated from dx and r2 (not from the normal): the
            // division and square root of the rotation start without waiting for r
            let xi = if TK == contact::TK_LINEAR || TK == contact::TK_MINDLIN {
                contact::tangential::spring::rotate_dx(hist_t(&h), dx, r2)
            } else {
                [0.0; 3]
            };
            let mut cf = contact::evaluate_k::<NK, TK>(
                law,
                delta,
                xi,
                (vn, vt),
                meff,
                reff,
                &mut h,
                dt,
                frac_d,
            );
            if reach > 0.0 {
                // in contact: the bridge forms (or holds), van der Waals at s_min
                let (fa, holds) = contact::attraction(law, 0.0, reff, true);
                cf.fn_mag -= fa;
                if holds {
                    h[3] = 1.0;
                }
            }
            if update_history {
                *ph = [h[0], h[1], h[2]];
                if let Some(s) = hs.as_mut() {
                    s[q] = h[3];
                }
            }
            let pd = PairData {
                force: add(scale(nrm, cf.fn_mag), cf.ft),
                cross: cross(nrm, cf.ft),
            };
            *tch = true;
            if local_adds {
                // without a branch (whether a pair is local follows no pattern the
                // predictor learns): a local pair adds onto j's sums and writes its slot
                // to a spare one, a pair between chunks adds onto a spare row
                use std::hint::select_unpredictable as pick;
                let jl = pick(local, j - first, usize::MAX);
                // SAFETY: j - first < last - first for a local pair (is_local); the
                // slot as in `write`, and the spares are this call's own
                unsafe {
                    let fj = pick(
                        local,
                        fsums.as_mut_ptr().wrapping_add(jl),
                        &raw mut spare[k & 7].0,
                    );
                    let cj = pick(
                        local,
                        csums.as_mut_ptr().wrapping_add(jl),
                        &raw mut spare[k & 7].1,
                    );
                    *fj = sub(*fj, pd.force);
                    *cj = add(*cj, pd.cross);
                    let sa = *rev_pos.get_unchecked(k) as usize;
                    *pick(local, &raw mut spare_slot, pairs_ptr.0.wrapping_add(sa)) = pd;
                }
            } else {
                write(k, pd);
            }
            fsum = add(fsum, pd.force);
            csum = add(csum, pd.cross);
            if let Some((rh, cp, rc)) = cpl.as_mut() {
                let mut hr = rh[q];
                let m = contact::couple(law, nrm, sub(wi, wj), reff, cf.f_rep, &mut hr, dt);
                if update_history {
                    rh[q] = hr;
                }
                cp[q] = m;
                msum = add(msum, m);
                if local {
                    rc[j - first] = sub(rc[j - first], m);
                }
            }
        }
        if local_adds {
            // what the chunk's earlier rows added, plus the row's own pairs
            fsums[i - first] = add(fsums[i - first], fsum);
            csums[i - first] = add(csums[i - first], csum);
            if let Some((_, _, rc)) = cpl.as_mut() {
                rc[i - first] = add(rc[i - first], msum);
            }
        } else {
            fsums[i - first] = fsum;
            csums[i - first] = csum;
            if let Some((_, _, rc)) = cpl.as_mut() {
                rc[i - first] = msum;
            }
        }
    }
}

/// Whether a gather chunk needs none of the wall and couple code: there are no rolling
/// or twisting couples, and `cull` (from [`walls_out_of_reach`], which sets only bits
/// below the wall count) holds every one of the `nw` walls (true without walls). Such a
/// chunk runs in lanes ([`tail_in_lanes`]) or in the plain loop ([`takes_plain`]).
fn free_of_walls(with_couples: bool, nw: usize, cull: u64) -> bool {
    !with_couples && cull.count_ones() as usize == nw
}

/// Whether a gather block runs in lanes (`gather_lanes`): the lanes are on
/// ([`Engine::gather_lanes_on`]) and the block is [`free_of_walls`].
fn tail_in_lanes(lanes: bool, with_couples: bool, nw: usize, cull: u64) -> bool {
    lanes && free_of_walls(with_couples, nw, cull)
}

/// Whether a gather chunk takes the plain loop ([`gather_plain`]):
/// [`Engine::plain_gather`] is on and the chunk is [`free_of_walls`].
fn takes_plain(plain: bool, with_couples: bool, nw: usize, cull: u64) -> bool {
    plain && free_of_walls(with_couples, nw, cull)
}

/// The walls (bit w for wall w; none beyond 64 walls) that no particle of a gather chunk
/// can reach in this step: the chunk's box of positions at the list build lies farther
/// from the plane than half the skin (the rebuild test keeps every particle that close
/// to its position at the build) plus the chunk's largest radius plus the reach, with a
/// margin of 1e-9 of the coordinates for rounding, and the chunk holds no record of the
/// wall (a contact or a bridge of the last step, which the gather must end). For those
/// walls every particle of the chunk would take the apart-and-free path, which only
/// adds +0 to its force.
fn walls_out_of_reach(
    walls: &[PlaneWall],
    ([lo, hi], rmax): ([V3; 2], f64),
    reach: f64,
    half_skin: f64,
    recs: &[WallContact],
) -> u64 {
    if walls.len() > 64 {
        return 0;
    }
    let mut cull = 0;
    for (w, wall) in walls.iter().enumerate() {
        // the smallest signed distance of the box from the plane; the particles are
        // within half the skin of a point of it
        let mut dmin = -half_skin;
        let mut size = norm(wall.point) + half_skin;
        for a in 0..3 {
            let (l, h) = (lo[a] - wall.point[a], hi[a] - wall.point[a]);
            dmin += (wall.normal[a] * l).min(wall.normal[a] * h);
            size += l.abs().max(h.abs());
        }
        if dmin - 1e-9 * size > rmax + reach && !recs.iter().any(|r| r.wall as usize == w) {
            cull |= 1 << w;
        }
    }
    cull
}

/// The relative velocity of the contact points of a pair, `v_ij - (R_i w_i + R_j w_j) x n`,
/// split into its normal part `v_n = v_ij . n` (the spin part is normal to n) and its
/// tangential part `v_t`. Computed from `d = x_i - x_j` and `u = 1/|d|`, so that only
/// the last products wait for `1/r`. The scalar pass and the lane pass's scalar branch
/// share it (the same operations, the same bits).
#[inline(always)]
pub(crate) fn contact_velocity(
    (vi, vj, wi, wj): (V3, V3, V3, V3),
    (ri, rj): (f64, f64),
    dx: V3,
    u: f64,
    nrm: V3,
) -> (f64, V3) {
    let vij = sub(vi, vj);
    let wsum = add(scale(wi, ri), scale(wj, rj));
    let (cw, a) = (cross(wsum, dx), dot(vij, dx));
    let vn = a * u;
    let vrel = sub(vij, scale(cw, u));
    (vn, sub(vrel, scale(nrm, vn)))
}

/// Read-only inputs of the gather pass ([`Engine::gather_forces`]).
struct GatherCtx<'a> {
    dt: f64,
    dt_full: f64,
    update_history: bool,
    kick: Option<(f64, bool)>,
    table: &'a [PairLaw],
    nm: usize,
    walls: &'a [PlaneWall],
    g: V3,
    gb: f64,
    radius: &'a [f64],
    mass: &'a [f64],
    /// `c` of the moments of inertia `c m R^2` (`state::inertia_of`).
    inertia_factor: f64,
    material: &'a [u32],
    inv_mass: &'a [f64],
    /// Positions at the list build, or empty before the first build.
    refp: &'a [V3],
    with_couples: bool,
    with_frac: bool,
    reach: f64,
    /// Per chunk: its particles' box at the list build and largest radius (empty where
    /// not known).
    chunk_box: &'a [([V3; 2], f64)],
    /// Half the skin: no particle is farther than this from its position at the build.
    half_skin: f64,
    row_couple: &'a [V3],
    frac_b: &'a [f64],
    frac_scale: f64,
    /// Prefetch the particle [`GATHER_AHEAD`] slots ahead.
    stream_prefetch: bool,
    /// Use the lane tail (`gather_lanes`) where a block allows it: [`Engine::lanes`],
    /// not [`Engine::baseline_only`], and the CPU has the instructions ([`lanes_isa`]).
    lanes: bool,
    /// [`Engine::plain_gather`].
    plain: bool,
    pairs: &'a [PairData],
    rev_start: &'a [u32],
    rev_pair: &'a [u32],
    couples: &'a [V3],
}

/// The arrays the gather pass writes, split into chunks by [`Shared::range`].
struct GatherParts {
    force: Shared<V3>,
    torque: Shared<V3>,
    pos: Shared<V3>,
    vel: Shared<V3>,
    omega: Shared<V3>,
    wall_recs: Shared<Vec<WallContact>>,
    wall_added: Shared<Vec<WallContact>>,
    wall_partial: Shared<V3>,
}

/// One chunk's slices of the arrays the gather pass writes: the particles' force,
/// torque, position, velocity and spin; the chunk's wall records and its buffer for
/// records that form; the chunk's partial sums of the wall forces.
struct GatherChunk<'a> {
    io: GatherIo<'a>,
    recs: &'a mut Vec<WallContact>,
    added: &'a mut Vec<WallContact>,
    wp: &'a mut [V3],
}

/// A compiled variant of [`gather_chunk`] (see [`PairChunkFn`]); returns the first
/// non-finite slot (or `usize::MAX`) and the largest squared displacement.
type GatherChunkFn = unsafe fn(&GatherCtx<'_>, usize, GatherChunk<'_>) -> (usize, f64);

/// [`gather_chunk`] for the baseline instruction set.
fn gather_chunk_base(ctx: &GatherCtx<'_>, c: usize, ch: GatherChunk<'_>) -> (usize, f64) {
    gather_chunk(ctx, c, ch)
}

/// [`gather_chunk`] compiled for AVX-512 (see [`wide_isa`]): the same scalar code with
/// more registers, bit-identical.
///
/// # Safety
/// Only where [`wide_isa`] is true.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,bmi1,bmi2,avx512f,avx512vl")]
unsafe fn gather_chunk_wide(ctx: &GatherCtx<'_>, c: usize, ch: GatherChunk<'_>) -> (usize, f64) {
    gather_chunk(ctx, c, ch)
}

/// [`gather_chunk`] compiled for AVX2 and FMA (x86-64-v3, see [`lanes4_isa`]) where the
/// CPU lacks AVX-512: the same scalar code in three-operand instructions, bit-identical.
///
/// # Safety
/// Only where [`lanes4_isa`] is true.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,bmi1,bmi2")]
unsafe fn gather_chunk_v3(ctx: &GatherCtx<'_>, c: usize, ch: GatherChunk<'_>) -> (usize, f64) {
    gather_chunk(ctx, c, ch)
}

/// Prefetch what the gather reads [`GATHER_AHEAD`] particles after `k` of its chunk: the
/// first four reverse slots of that particle (192 B) and its lines of the chunk's rows
/// (`rows`: force, torque, position, velocity, spin).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn gather_prefetch(k: usize, rev_start: &[u32], pairs: &[PairData], rows: [&[V3]; 5]) {
    use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
    let len = rows[0].len();
    let ka = (k + GATHER_AHEAD).min(len - 1);
    let sp = pairs.as_ptr().wrapping_add(rev_start[ka] as usize) as *const i8;
    // SAFETY: prefetches only (of addresses in or just past the arrays: a prefetch
    // never faults and reads nothing)
    unsafe {
        for off in [0, 64, 128] {
            _mm_prefetch::<_MM_HINT_T0>(sp.wrapping_add(off));
        }
        for r in rows {
            _mm_prefetch::<_MM_HINT_T0>(r.as_ptr().wrapping_add(ka) as *const i8);
        }
    }
}

/// One particle's body forces added to its force `f` and torque `t`: gravity `m g`,
/// then background damping `-γ_b m v`, `-γ_b I ω` where `gb = γ_b > 0`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn body_forces(f: V3, t: V3, v: V3, w: V3, m: f64, inertia: f64, g: V3, gb: f64) -> (V3, V3) {
    let mut f = add(f, scale(g, m));
    let mut t = t;
    if gb > 0.0 {
        f = sub(f, scale(v, gb * m));
        t = sub(t, scale(w, gb * inertia));
    }
    (f, t)
}

/// The half kick that closes a step (`half = dt/2`) and, with `open`, the next step's
/// opening half kick and drift over `dt` ([`open_step`]).
#[derive(Clone, Copy)]
struct KickStep {
    half: f64,
    open: bool,
    dt: f64,
}

/// The end of one particle's gather (slot `i`): the closing half kick of its velocity
/// and spin, the finite test of its state (the first non-finite slot into `bad`) and,
/// with `step.open`, the next opening kick and drift and the largest squared
/// displacement from `refp` (its position at the list build) into `m2`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn close_particle(
    i: usize,
    (v, w, x): (&mut V3, &mut V3, &mut V3),
    f: V3,
    t: V3,
    im: f64,
    inertia: f64,
    step: KickStep,
    refp: Option<V3>,
    (bad, m2): (&mut usize, &mut f64),
) {
    let ii = inv_inertia_of(im, inertia);
    let half = step.half;
    for a in 0..3 {
        v[a] += half * f[a] * im;
        w[a] += half * t[a] * ii;
    }
    // one test for nine numbers: a sum of finite numbers is finite (unless it
    // overflows, which is as bad); summed as a tree, a shorter chain of dependent adds
    let sum = ((v[0] + v[1]) + (v[2] + w[0])) + ((w[1] + w[2]) + (x[0] + x[1])) + x[2];
    if *bad == usize::MAX && !sum.is_finite() {
        *bad = i;
    }
    if step.open {
        open_step(x, v, w, f, t, im, ii, half, step.dt);
        if let Some(r) = refp {
            // max that skips NaN, as f64::max (a NaN is caught above)
            let d2 = norm2(sub(*x, r));
            if d2 > *m2 {
                *m2 = d2;
            }
        }
    }
}

/// A gather chunk's slices of the particle arrays it writes: force, torque, position,
/// velocity and spin.
struct GatherIo<'a> {
    fo: &'a mut [V3],
    to: &'a mut [V3],
    pc: &'a mut [V3],
    vc: &'a mut [V3],
    wc: &'a mut [V3],
}

/// [`gather_chunk`]'s loop from particle `k_first` for a chunk whose walls are all out
/// of reach and which has no rolling or twisting couples: each wall adds `+0`, as the
/// apart-and-free path does, and the rest is the same operations in the same order
/// (the same bits). Returns the first non-finite slot (or `bad` as given) and the
/// largest squared displacement (from `m2`).
#[inline(always)]
fn gather_plain(
    ctx: &GatherCtx<'_>,
    io: &mut GatherIo<'_>,
    o: usize,
    k_first: usize,
    step: KickStep,
    (mut bad, mut m2): (usize, f64),
) -> (usize, f64) {
    let len = io.fo.len();
    let (fo, to, pc) = (&mut io.fo[..len], &mut io.to[..len], &mut io.pc[..len]);
    let (vc, wc) = (&mut io.vc[..len], &mut io.wc[..len]);
    let (radius, mass) = (&ctx.radius[o..o + len], &ctx.mass[o..o + len]);
    let inv_mass = &ctx.inv_mass[o..o + len];
    let rev_start = &ctx.rev_start[o..o + len + 1];
    let have_ref = !ctx.refp.is_empty();
    let refp = if have_ref {
        &ctx.refp[o..o + len]
    } else {
        &ctx.refp[..0]
    };
    let (pairs, nw, g, gb) = (ctx.pairs, ctx.walls.len(), ctx.g, ctx.gb);
    #[cfg(not(target_arch = "x86_64"))]
    let _ = ctx.stream_prefetch;
    for k in k_first..len {
        #[cfg(target_arch = "x86_64")]
        if ctx.stream_prefetch {
            gather_prefetch(k, rev_start, pairs, [&*fo, &*to, &*pc, &*vc, &*wc]);
        }
        let (mut f, mut cs) = (fo[k], to[k]);
        for pd in &pairs[rev_start[k] as usize..rev_start[k + 1] as usize] {
            f = sub(f, pd.force);
            cs = add(cs, pd.cross);
        }
        let ri = radius[k];
        let t = scale(cs, -ri);
        for _ in 0..nw {
            f = add(f, [0.0; 3]);
        }
        let m = mass[k];
        let inertia = inertia_of(ctx.inertia_factor, m, ri);
        let (mut v, mut w, mut x) = (vc[k], wc[k], pc[k]);
        let (f, t) = body_forces(f, t, v, w, m, inertia, g, gb);
        fo[k] = f;
        to[k] = t;
        let im = inv_mass[k];
        let rk = if have_ref { Some(refp[k]) } else { None };
        close_particle(
            o + k,
            (&mut v, &mut w, &mut x),
            f,
            t,
            im,
            inertia,
            step,
            rk,
            (&mut bad, &mut m2),
        );
        (vc[k], wc[k], pc[k]) = (v, w, x);
    }
    (bad, m2)
}

/// The gather pass over chunk `c` (particles `c * CHUNK..`): each particle's row sum
/// minus its reverse pair forces, its walls, gravity and background damping, in this
/// order; then the closing half kick and, with `kick = Some((_, true))`, the next
/// opening kick and drift. Inlined into each instruction-set variant.
#[inline(always)]
fn gather_chunk(ctx: &GatherCtx<'_>, c: usize, ch: GatherChunk<'_>) -> (usize, f64) {
    let GatherCtx {
        dt,
        dt_full,
        update_history,
        kick,
        table,
        nm,
        walls,
        g,
        gb,
        radius,
        mass,
        inertia_factor,
        material,
        inv_mass,
        refp,
        with_couples,
        with_frac,
        reach,
        chunk_box,
        half_skin,
        row_couple,
        frac_b,
        frac_scale,
        stream_prefetch,
        lanes,
        plain,
        pairs,
        rev_start,
        rev_pair,
        couples,
    } = *ctx;
    let have_ref = !refp.is_empty();
    #[cfg(not(target_arch = "x86_64"))]
    let _ = stream_prefetch;
    let GatherChunk {
        io: GatherIo { fo, to, pc, vc, wc },
        recs,
        added,
        wp,
    } = ch;
    // records are updated in place; those that form wait in `added` and those that end
    // are marked, and the chunk's list is put back in order at the end (rare)
    added.clear();
    let mut changed = false;
    let mut cur = 0;
    wp.fill([0.0; 3]);
    let o = c * CHUNK;
    let len = fo.len();
    // chunk-local views of exact length: the compiler can then drop the
    // bounds checks of the loop below
    let (pc, to) = (&mut pc[..len], &mut to[..len]);
    let (vc, wc) = (&mut vc[..len], &mut wc[..len]);
    let (radius, mass) = (&radius[o..o + len], &mass[o..o + len]);
    let material = &material[o..o + len];
    let inv_mass = &inv_mass[o..o + len];
    let rev_start = &rev_start[o..o + len + 1];
    let refp = if have_ref {
        &refp[o..o + len]
    } else {
        &refp[..0]
    };
    let cull = chunk_box
        .get(c)
        .map_or(0, |b| walls_out_of_reach(walls, *b, reach, half_skin, recs));
    let mut bad = usize::MAX;
    let mut m2: f64 = 0.0;
    let mut k_first = 0;
    // the block's common case in lanes: every wall out of reach, no couples
    #[cfg(target_arch = "x86_64")]
    if let Some((half, open)) = kick {
        if tail_in_lanes(lanes, with_couples, walls.len(), cull) {
            // SAFETY: `lanes` only where `lanes_isa` found AVX-512 F, VL and DQ; the
            // slices are the block's (`rev_start` one longer), within `pairs`.
            let (b, d2, done) = unsafe {
                crate::gather_lanes::tail(crate::gather_lanes::Tail {
                    fo: &mut *fo,
                    to: &mut *to,
                    vc: &mut *vc,
                    wc: &mut *wc,
                    pc: &mut *pc,
                    radius,
                    mass,
                    inertia_factor,
                    inv_mass,
                    refp,
                    rev_start,
                    pairs,
                    walls: walls.len(),
                    g,
                    gb,
                    half,
                    open,
                    dt_full,
                    stream_prefetch,
                })
            };
            if b != usize::MAX {
                bad = o + b;
            }
            m2 = d2;
            k_first = done;
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = lanes;
    if let Some((half, open)) = kick {
        if takes_plain(plain, with_couples, walls.len(), cull) {
            // every wall out of reach, no couples: the loop below without its wall and
            // couple code (the same operations in the same order)
            let mut io = GatherIo { fo, to, pc, vc, wc };
            let step = KickStep {
                half,
                open,
                dt: dt_full,
            };
            return gather_plain(ctx, &mut io, o, k_first, step, (bad, m2));
        }
    }
    for k in k_first..len {
        let i = o + k;
        let (vi, wi) = (vc[k], wc[k]);
        // the pair pass left the sums over i's own row in force/torque
        let (mut f, mut cs) = (fo[k], to[k]);
        #[cfg(target_arch = "x86_64")]
        if stream_prefetch {
            gather_prefetch(k, rev_start, pairs, [&*fo, &*to, &*pc, &*vc, &*wc]);
        }
        let rev = rev_start[k] as usize..rev_start[k + 1] as usize;
        // pair forces are stored in reverse-index order: a sequential read
        for pd in &pairs[rev.clone()] {
            f = sub(f, pd.force);
            cs = add(cs, pd.cross);
        }
        let ri = radius[k];
        let mut t = scale(cs, -ri);
        if with_couples {
            t = add(t, row_couple[i]);
            for &q in &rev_pair[rev] {
                t = sub(t, couples[q as usize]);
            }
        }
        // walls: the record of this particle and wall, if any (`cur` walks the
        // chunk's records in (slot, wall) order beside the particles)
        for (w, wall) in walls.iter().enumerate() {
            if cull >> w & 1 != 0 {
                // out of reach (see `cull`): the apart-and-free path's add of +0
                f = add(f, [0.0; 3]);
                continue;
            }
            let at =
                if cur < recs.len() && recs[cur].slot as usize == i && recs[cur].wall as usize == w
                {
                    cur += 1;
                    Some(cur - 1)
                } else {
                    None
                };
            let dist = wall.distance(pc[k]);
            let delta = ri - dist;
            let nrm = wall.normal;
            let law_at = |m: u32| &table[m as usize * nm + wall.material as usize];
            if delta <= 0.0 {
                let mut fw = [0.0; 3];
                let mut flag = 0.0;
                if reach > 0.0 && -delta < reach {
                    let law = law_at(material[k]);
                    let held = at.is_some_and(|q| recs[q].hist[3] > 0.0);
                    let (fa, holds) = contact::apart(law, delta, ri, held);
                    fw = scale(nrm, -fa);
                    flag = if holds { 1.0 } else { 0.0 };
                }
                f = add(f, fw);
                if flag == 0.0 && fw.iter().all(|x| x.to_bits() == 0) {
                    // apart and free: no record (and wp[w] - (+0) = wp[w]); the sum
                    // keeps its add of zeros, for the same bits
                    if let Some(q) = at {
                        recs[q].slot = WallContact::GONE;
                        changed = true;
                    }
                    continue;
                }
                wp[w] = sub(wp[w], fw);
                // apart, pulled or held: the flag and the pull (the histories restart)
                let rec = WallContact {
                    slot: i as u32,
                    wall: w as u32,
                    hist: [0.0, 0.0, 0.0, flag],
                    force: fw,
                    extra: None,
                };
                match at {
                    Some(q) => recs[q] = rec,
                    None => {
                        added.push(rec);
                        changed = true;
                    }
                }
                continue;
            }
            let vrel = sub(sub(vi, wall.velocity), cross(scale(wi, ri), nrm));
            let law = law_at(material[k]);
            if at.is_none() {
                // a new contact: its record starts at zero
                added.push(WallContact {
                    slot: i as u32,
                    wall: w as u32,
                    ..Default::default()
                });
                changed = true;
            }
            let rec = match at {
                Some(q) => &mut recs[q],
                None => added.last_mut().expect("just pushed"),
            };
            let mut h = rec.hist;
            let mut extra = if with_couples || with_frac {
                Some(rec.extra.get_or_insert_with(Default::default))
            } else {
                None
            };
            let mut cf = contact::evaluate(law, delta, nrm, vrel, mass[k], ri, &mut h, dt, {
                match extra.as_deref_mut() {
                    Some(x) if with_frac => {
                        let d = contact::fractional_derivative(frac_b, frac_scale, &x.frac, delta);
                        if update_history {
                            contact::fractional_push(&mut x.frac, delta, frac_b.len());
                        }
                        d
                    }
                    _ => 0.0,
                }
            });
            if reach > 0.0 {
                let (fa, holds) = contact::attraction(law, 0.0, ri, true);
                cf.fn_mag -= fa;
                if holds {
                    h[3] = 1.0;
                }
            }
            let fw = add(scale(nrm, cf.fn_mag), cf.ft);
            f = add(f, fw);
            wp[w] = sub(wp[w], fw);
            t = sub(t, scale(cross(nrm, cf.ft), ri));
            if let Some(x) = extra {
                if with_couples {
                    let mut hr = x.roll;
                    t = add(t, contact::couple(law, nrm, wi, ri, cf.f_rep, &mut hr, dt));
                    if update_history {
                        x.roll = hr;
                    }
                }
            }
            if update_history {
                rec.hist = h;
            }
            rec.force = fw;
        }
        // body forces
        let m = mass[k];
        let inertia = inertia_of(inertia_factor, m, ri);
        let (f, t) = body_forces(f, t, vi, wi, m, inertia, g, gb);
        fo[k] = f;
        to[k] = t;
        if let Some((half, open)) = kick {
            // worked on in registers and stored once: a store of single
            // components read back as a pair stalls (no store forwarding)
            let (mut v, mut w, mut x) = (vc[k], wc[k], pc[k]);
            let step = KickStep {
                half,
                open,
                dt: dt_full,
            };
            let rk = if have_ref { Some(refp[k]) } else { None };
            close_particle(
                i,
                (&mut v, &mut w, &mut x),
                f,
                t,
                inv_mass[k],
                inertia,
                step,
                rk,
                (&mut bad, &mut m2),
            );
            (vc[k], wc[k], pc[k]) = (v, w, x);
        }
    }
    if changed {
        // contacts formed or ended: drop the ended, merge the new, back in order
        recs.retain(|r| r.slot != WallContact::GONE);
        recs.append(added);
        recs.sort_unstable_by_key(|r| (r.slot, r.wall));
    }
    (bad, m2)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The wall skip's geometry: a box of particles above a tilted plane is skipped only
    /// beyond its largest radius plus the reach plus half the skin (along the normal),
    /// and never while the chunk holds a record of the wall.
    #[test]
    fn walls_out_of_reach_needs_radius_reach_skin_and_no_record() {
        let n = scale([0.0, 0.6, 0.8], 1.0);
        let wall = PlaneWall::new([0.1, 0.2, 0.3], n, 0, Motion::Fixed);
        let (r, reach, half) = (1e-3, 2e-4, 5e-4);
        // a cube of side 2 mm whose nearest corner lies `gap` above the plane
        let boxed = |gap: f64| {
            let corner = add(wall.point, scale(n, gap));
            ([corner, add(corner, [2e-3, 2e-3, 2e-3])], r)
        };
        let free = |gap: f64, recs: &[WallContact]| {
            walls_out_of_reach(std::slice::from_ref(&wall), boxed(gap), reach, half, recs) == 1
        };
        let need = r + reach + half;
        assert!(free(need * 1.001, &[]));
        assert!(!free(need * 0.999, &[]));
        // without the reach, or without the skin, it would be skipped: both count
        assert!(!free(r + half + 0.5 * reach, &[]));
        assert!(!free(r + reach + 0.5 * half, &[]));
        let rec = WallContact {
            slot: 0,
            wall: 0,
            hist: [0.0; 4],
            force: [0.0; 3],
            extra: None,
        };
        assert!(!free(need * 2.0, &[rec]));
        // beyond 64 walls: no skip at all
        let many = vec![wall.clone(); 65];
        assert_eq!(walls_out_of_reach(&many, boxed(1.0), reach, half, &[]), 0);
    }
}
