//! Particle storage: structure of arrays, one entry per particle.
use crate::vec3::V3;
use serde::{Deserialize, Serialize};

/// All particles, as parallel arrays indexed by the current (sorted) slot.
///
/// Slots are permuted by the spatial sort at neighbour-list rebuilds; `id` is the
/// stable identity of a particle.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct ParticleSet {
    /// Stable ids.
    pub id: Vec<u64>,
    /// Positions (m), wrapped into the box along periodic axes.
    pub pos: Vec<V3>,
    /// Velocities (m/s).
    pub vel: Vec<V3>,
    /// Angular velocities (rad/s).
    pub omega: Vec<V3>,
    /// Forces of the last evaluation (N).
    pub force: Vec<V3>,
    /// Torques of the last evaluation (N m).
    pub torque: Vec<V3>,
    /// Radii (m).
    pub radius: Vec<f64>,
    /// Masses (kg).
    pub mass: Vec<f64>,
    /// 1 / mass, 0 for frozen particles.
    pub inv_mass: Vec<f64>,
    /// `c` of the moments of inertia `c m R^2` ([`inertia_factor`]); the moments are
    /// not stored but computed where used ([`ParticleSet::inertia`]), with the
    /// operations of [`mass_inertia`], so they are the same numbers (16 B per particle
    /// less to hold and to stream through every step).
    pub inertia_factor: f64,
    /// Material index.
    pub material: Vec<u32>,
    /// Frozen particles are not accelerated by forces (infinite mass): they keep their
    /// given velocity, zero unless set, and still exert forces.
    pub frozen: Vec<bool>,
    /// Periodic image counters (unwrapped = pos + image * L).
    pub image: Vec<[i32; 3]>,
}

impl ParticleSet {
    /// The moment of inertia of slot `k` (kg m^2).
    #[inline]
    pub fn inertia(&self, k: usize) -> f64 {
        inertia_of(self.inertia_factor, self.mass[k], self.radius[k])
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.id.len()
    }
    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Reorder every array so that new slot `k` holds old slot `perm[k]`.
    pub fn permute(&mut self, perm: &[usize]) {
        fn p<T: Copy>(v: &mut Vec<T>, perm: &[usize]) {
            let n: Vec<T> = perm.iter().map(|&k| v[k]).collect();
            *v = n;
        }
        p(&mut self.id, perm);
        p(&mut self.pos, perm);
        p(&mut self.vel, perm);
        p(&mut self.omega, perm);
        p(&mut self.force, perm);
        p(&mut self.torque, perm);
        p(&mut self.radius, perm);
        p(&mut self.mass, perm);
        p(&mut self.inv_mass, perm);
        p(&mut self.material, perm);
        p(&mut self.frozen, perm);
        p(&mut self.image, perm);
    }
}

/// Mass and moment of inertia of a sphere (3D) or a disc per unit thickness (2D).
pub fn mass_inertia(dimension: u32, density: f64, radius: f64) -> (f64, f64) {
    let m = if dimension == 2 {
        density * std::f64::consts::PI * radius * radius
    } else {
        density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3)
    };
    (m, inertia_of(inertia_factor(dimension), m, radius))
}

/// `c` of the moment of inertia `c m R^2`: 2/5 for a solid sphere (3D), 1/2 for a disc
/// (2D).
pub fn inertia_factor(dimension: u32) -> f64 {
    if dimension == 2 {
        0.5
    } else {
        0.4
    }
}

/// The moment of inertia `c m R^2`, evaluated as `((c m) R) R` everywhere (the set-up,
/// the passes, the observers), so every place has the same number.
#[inline(always)]
pub fn inertia_of(c: f64, mass: f64, radius: f64) -> f64 {
    c * mass * radius * radius
}

/// `1 / inertia`, or 0 where `inv_mass` is 0 (a frozen particle).
#[inline(always)]
pub fn inv_inertia_of(inv_mass: f64, inertia: f64) -> f64 {
    if inv_mass == 0.0 {
        0.0
    } else {
        1.0 / inertia
    }
}
