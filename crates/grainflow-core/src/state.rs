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
    /// Moments of inertia (kg m^2).
    pub inertia: Vec<f64>,
    /// 1 / inertia, 0 for frozen particles.
    pub inv_inertia: Vec<f64>,
    /// Material index.
    pub material: Vec<u32>,
    /// Frozen particles are not accelerated by forces (infinite mass): they keep their
    /// given velocity, zero unless set, and still exert forces.
    pub frozen: Vec<bool>,
    /// Periodic image counters (unwrapped = pos + image * L).
    pub image: Vec<[i32; 3]>,
}

impl ParticleSet {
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
        p(&mut self.inertia, perm);
        p(&mut self.inv_inertia, perm);
        p(&mut self.material, perm);
        p(&mut self.frozen, perm);
        p(&mut self.image, perm);
    }
}

/// Mass and moment of inertia of a sphere (3D) or a disc per unit thickness (2D).
pub fn mass_inertia(dimension: u32, density: f64, radius: f64) -> (f64, f64) {
    if dimension == 2 {
        let m = density * std::f64::consts::PI * radius * radius;
        (m, 0.5 * m * radius * radius)
    } else {
        let m = density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
        (m, 0.4 * m * radius * radius)
    }
}
