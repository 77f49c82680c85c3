//! Engine configuration, as sent by the Python layer (JSON) or built in Rust.
//!
//! Values are checked when the engine is built ([`crate::Engine::new`]); each error
//! names the key with the scenario's spelling.
use serde::{Deserialize, Serialize};

/// Simulation box.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DomainConfig {
    /// Lower corner (m).
    pub lo: [f64; 3],
    /// Upper corner (m).
    pub hi: [f64; 3],
    /// Periodicity per axis.
    pub periodic: [bool; 3],
}

/// A material: density and elastic constants.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MaterialConfig {
    /// Name used by particles and walls.
    pub name: String,
    /// Density (kg/m^3; kg/m^2 per unit thickness in 2D).
    pub density: f64,
    /// Young's modulus (Pa).
    pub youngs_modulus: f64,
    /// Poisson ratio (-1 < nu < 0.5).
    pub poisson_ratio: f64,
}

/// Normal force law.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum NormalKind {
    /// Linear spring-dashpot, F = k delta - c v_n.
    Linear,
    /// Hertz, F = k_h sqrt(R*) delta^(3/2) plus viscous damping.
    #[default]
    Hertz,
    /// Kuwabara-Kono: Hertz with damping (3/2) A k_h sqrt(R* delta) d(delta)/dt.
    KuwabaraKono,
    /// Hysteretic linear-plastic (Walton-Braun; Luding's variant with an adhesive
    /// branch): loading k1, unloading k2, adhesion kc.
    Hysteretic,
    /// DMT adhesive Hertz contact: F = k_h sqrt(R* delta) delta - 4 pi gamma R*.
    Dmt,
    /// Fractional viscoelastic (seed 004, non-linear form):
    /// F = k_h sqrt(R* delta) delta + c_f sqrt(delta) D^alpha delta, Caputo derivative of
    /// order alpha over the contact's own history (L1 scheme).
    Fractional,
    /// JKR adhesive elastic contact (Johnson, Kendall & Roberts 1971), work of adhesion
    /// w = 2 gamma; acts beyond contact until the overlap falls below delta_c < 0.
    Jkr,
}

impl NormalKind {
    /// True when the elastic part is Hertz's, k_h sqrt(R* delta) delta (contact time,
    /// elastic energy and the reference impact speed then follow Hertz); false for the
    /// linear-spring laws (linear, hysteretic).
    pub fn hertzian(self) -> bool {
        match self {
            NormalKind::Hertz
            | NormalKind::KuwabaraKono
            | NormalKind::Dmt
            | NormalKind::Jkr
            | NormalKind::Fractional => true,
            NormalKind::Linear | NormalKind::Hysteretic => false,
        }
    }
}

/// Tangential force law.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum TangentialKind {
    /// No tangential force.
    #[default]
    None,
    /// Kinetic friction, seed 000 model I: F_t = -min(c_t |v_t|, mu F_n) t.
    Kinetic,
    /// Linear spring with history and Coulomb limit (Cundall-Strack, model II).
    LinearHistory,
    /// Mindlin (no-slip) spring k_t = k_t0 sqrt(R* delta) with history and Coulomb limit.
    Mindlin,
}

/// Rolling resistance (Ai et al. 2011, Powder Technol. 206:269 classify the models).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum RollingKind {
    /// No rolling resistance.
    #[default]
    None,
    /// Constant directional torque (model A): M = -mu_r R* F_n w_r / |w_r|.
    Constant,
    /// Elastic-plastic spring (model C without dashpot): M = -k_r theta_r, |M| <= mu_r R* F_n.
    Spring,
}

/// Twisting resistance about the contact normal.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum TwistingKind {
    /// No twisting resistance.
    #[default]
    None,
    /// Elastic-plastic spring: M = -k_tw theta_tw n, |M| <= mu_tw R* F_n.
    Spring,
}

/// The contact model: normal, damping, tangential, friction.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct ContactConfig {
    /// Normal law.
    pub normal: NormalKind,
    /// Linear: k (N/m). Hertz: k_h (Pa) so that F = k_h sqrt(R* delta) delta;
    /// `None` gives the Hertz value 4/3 E*.
    #[serde(default)]
    pub stiffness: Option<f64>,
    /// Linear: c (kg/s). Hertz: gamma_n (1/(m s)), F_d = -gamma_n m* sqrt(R* delta) v_n.
    #[serde(default)]
    pub damping: Option<f64>,
    /// Coefficient of restitution, mapped exactly onto the damping (0 < e <= 1).
    #[serde(default)]
    pub restitution: Option<f64>,
    /// Kuwabara-Kono dissipative constant A (s).
    #[serde(default)]
    pub dissipation_constant: Option<f64>,
    /// Hysteretic: unloading stiffness k2 (N/m), k2 >= k1 = stiffness.
    #[serde(default)]
    pub unloading_stiffness: Option<f64>,
    /// Hysteretic: adhesive stiffness kc (N/m), default 0 (Walton-Braun).
    #[serde(default)]
    pub adhesive_stiffness: Option<f64>,
    /// DMT: surface energy gamma (J/m^2); pull-off force 4 pi gamma R*.
    #[serde(default)]
    pub surface_energy: Option<f64>,
    /// Fractional law: order alpha in (0, 1].
    #[serde(default)]
    pub fractional_order: Option<f64>,
    /// Fractional law: coefficient c_f (N s^alpha m^-3/2).
    #[serde(default)]
    pub fractional_damping: Option<f64>,
    /// Fractional law: steps of overlap history kept per contact (short memory), 4000.
    #[serde(default)]
    pub fractional_memory: Option<usize>,
    /// Constant cohesive force (N) pulling touching particles together, any normal law.
    #[serde(default)]
    pub cohesion_force: Option<f64>,
    /// Capillary bridges: surface tension of the liquid (N/m); bridges are on when
    /// `bridge_volume` is given.
    #[serde(default)]
    pub surface_tension: Option<f64>,
    /// Capillary bridges: contact angle (degrees), default 0.
    #[serde(default)]
    pub contact_angle: Option<f64>,
    /// Capillary bridges: liquid volume of one bridge (m^3).
    #[serde(default)]
    pub bridge_volume: Option<f64>,
    /// van der Waals: Hamaker constant (J); on when given.
    #[serde(default)]
    pub hamaker_constant: Option<f64>,
    /// van der Waals: minimum separation s_min (m), default 0.4 nm.
    #[serde(default)]
    pub vdw_min_separation: Option<f64>,
    /// van der Waals: cut-off separation (m), required with a Hamaker constant.
    #[serde(default)]
    pub vdw_cutoff: Option<f64>,
    /// Rolling resistance law.
    #[serde(default)]
    pub rolling: RollingKind,
    /// Rolling friction coefficient mu_r: the couple is capped at mu_r R* F_n.
    #[serde(default)]
    pub rolling_friction: f64,
    /// Rolling spring stiffness k_r (N m/rad), spring type only.
    #[serde(default)]
    pub rolling_stiffness: Option<f64>,
    /// Twisting resistance law.
    #[serde(default)]
    pub twisting: TwistingKind,
    /// Twisting friction coefficient mu_tw: the couple is capped at mu_tw R* F_n.
    #[serde(default)]
    pub twisting_friction: f64,
    /// Twisting spring stiffness k_tw (N m/rad).
    #[serde(default)]
    pub twisting_stiffness: Option<f64>,
    /// Tangential law.
    pub tangential: TangentialKind,
    /// Linear history: k_t (N/m, default 2/7 k). Mindlin: k_t0 (Pa), default 8 G*.
    #[serde(default)]
    pub tangential_stiffness: Option<f64>,
    /// Kinetic and linear history: c_t (kg/s). Mindlin: gamma_t (1/(m s)).
    #[serde(default)]
    pub tangential_damping: Option<f64>,
    /// Coulomb friction coefficient mu.
    #[serde(default)]
    pub friction: f64,
    /// Per material pair overrides.
    #[serde(default)]
    pub pairs: Vec<PairOverride>,
}

/// Override of friction and/or restitution for one pair of materials.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PairOverride {
    /// The two material names.
    pub materials: [String; 2],
    /// Friction coefficient for this pair.
    #[serde(default)]
    pub friction: Option<f64>,
    /// Restitution for this pair.
    #[serde(default)]
    pub restitution: Option<f64>,
}

/// How a wall moves.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum MotionConfig {
    /// Fixed.
    Fixed,
    /// Constant velocity (m/s).
    Velocity {
        /// Velocity vector.
        velocity: [f64; 3],
    },
    /// Sinusoidal displacement A sin(2 pi f t).
    Oscillation {
        /// Amplitude vector A (m).
        amplitude: [f64; 3],
        /// Frequency f (Hz).
        frequency: f64,
    },
}

/// An infinite plane wall.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WallConfig {
    /// A point on the plane at t = 0 (m).
    pub point: [f64; 3],
    /// Normal pointing into the region where particles live.
    pub normal: [f64; 3],
    /// Material name.
    pub material: String,
    /// Motion law.
    #[serde(default = "fixed")]
    pub motion: MotionConfig,
}

fn fixed() -> MotionConfig {
    MotionConfig::Fixed
}

/// Everything the engine needs besides the particles.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EngineConfig {
    /// 2 (discs) or 3 (spheres).
    pub dimension: u32,
    /// The box.
    pub domain: DomainConfig,
    /// Gravity (m/s^2).
    #[serde(default)]
    pub gravity: [f64; 3],
    /// Background damping rate gamma_b (1/s): force -gamma_b m v, torque -gamma_b I w.
    #[serde(default)]
    pub background_damping: f64,
    /// Materials.
    pub materials: Vec<MaterialConfig>,
    /// Contact model.
    pub contact: ContactConfig,
    /// Walls.
    #[serde(default)]
    pub walls: Vec<WallConfig>,
    /// Time step (s); `None` = automatic, a fraction [`crate::sim::DT_AUTO_FRACTION`]
    /// of the shortest contact time.
    #[serde(default)]
    pub dt: Option<f64>,
    /// Verlet skin (m); `None` = 0.2 times the smallest radius.
    #[serde(default)]
    pub skin: Option<f64>,
    /// The compact pair layout (`[neighbor] compact`): the pairs within a block of rows
    /// keep no force slot (see `neighbor::NeighborList::local_adds`). `None`: from
    /// `neighbor::COMPACT_FROM` particles (less memory and faster there; a little
    /// slower on beds that fit the cache).
    #[serde(default)]
    pub compact_pairs: Option<bool>,
    /// Pruned neighbour lists (`[neighbor] prune`; [`crate::sim::Engine::prune_lists`],
    /// which it sets at construction and at a restore): a build keeps its candidates and
    /// the list the pair pass scans is drawn from them with a tenth of the skin between
    /// builds. The same bits either way. `None`: on.
    #[serde(default)]
    pub prune_lists: Option<bool>,
    /// Largest initial overlap accepted, as a fraction of the smaller radius.
    #[serde(default = "default_overlap")]
    pub max_initial_overlap: f64,
    /// Worker threads (0 = all cores).
    #[serde(default)]
    pub threads: usize,
}

fn default_overlap() -> f64 {
    0.05
}
