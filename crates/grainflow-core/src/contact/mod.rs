//! Contact laws: a normal law with its damping, a tangential law, Coulomb friction.
//!
//! Laws are composed per pair of materials into a [`PairLaw`] table (closed enums,
//! statically dispatched in the force loop). Sign conventions: `n` is the unit vector
//! from j to i, `delta > 0` the overlap, `vrel` the velocity of i's contact point
//! relative to j's. The force returned acts on i.
//!
//! One file per law: `normal/` (linear, hertz, kuwabara_kono, hysteretic, dmt, jkr,
//! fractional), `tangential/` (kinetic, linear_history, mindlin and their shared
//! spring), `rolling` (rolling and twisting couples), `cohesion` (capillary bridges, van
//! der Waals); `table` resolves the per-material-pair parameters. Adding a law is one
//! file, one enum variant and one arm in [`evaluate_k`] (plus its row in
//! python/grainflow/models.py and its page in docs/laws/).
use crate::config::{MaterialConfig, NormalKind, RollingKind, TangentialKind, TwistingKind};
use crate::vec3::*;
use serde::{Deserialize, Serialize};

pub mod cohesion;
pub mod normal;
pub mod rolling;
pub mod table;
pub mod tangential;

pub use cohesion::attraction;

/// The pull (N, positive = together) on a pair apart by `-delta >= 0` but within reach:
/// capillary bridge and van der Waals ([`attraction`]) and, for JKR, the neck while it
/// holds (`formed`: the contact or bridge existed at the last step). Returns the pull and
/// whether the bridge or neck still holds.
#[inline]
pub fn apart(law: &PairLaw, delta: f64, r_eff: f64, formed: bool) -> (f64, bool) {
    let (mut fa, mut holds) = attraction(law, -delta, r_eff, formed);
    if law.normal == NormalKind::Jkr && formed {
        let estar = 0.75 * law.kn;
        if delta > jkr_delta_c(estar, law.jkr_w, r_eff) {
            fa -= jkr_force(estar, law.jkr_w, r_eff, delta).0;
            holds = true;
        }
    }
    (fa, holds)
}
pub use normal::fractional::{fractional_derivative, fractional_push, gamma_fn, l1_weights};
pub use normal::hertz::{hertz_alpha_for_restitution, hertz_restitution};
pub use normal::jkr::{jkr_delta_c, jkr_force};
pub use normal::linear::linear_damping_ratio;
pub use rolling::couple;
pub use table::build_table;

/// The composed law of one pair of materials, with parameters resolved.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct PairLaw {
    /// Normal law.
    pub normal: NormalKind,
    /// Linear: k (N/m). Hertz: k_h (Pa), F_el = k_h sqrt(R* delta) delta.
    pub kn: f64,
    /// Absolute damping: linear c (kg/s); Hertz gamma_n (1/(m s)) times m* sqrt(R* delta).
    pub cn_abs: f64,
    /// Relative damping: multiplies sqrt(m* k_eff) (linear k_eff = k; Hertz k_h sqrt(R* delta)).
    pub cn_rel: f64,
    /// Tangential law.
    pub tangential: TangentialKind,
    /// Linear history: k_t (N/m). Mindlin: k_t0 (Pa), k_t = k_t0 sqrt(R* delta).
    pub kt: f64,
    /// Kinetic / linear history: c_t (kg/s). Mindlin: gamma_t (1/(m s)) times m* sqrt(R* delta).
    pub ct: f64,
    /// Friction coefficient.
    pub mu: f64,
    /// Kuwabara-Kono: (3/2) A k_h (Pa s = kg/(m s)), so that F_d = kk sqrt(R* delta) v_n.
    pub kk: f64,
    /// Hysteretic: unloading stiffness k2 (N/m).
    pub k2: f64,
    /// Hysteretic: adhesive stiffness kc (N/m).
    pub kc: f64,
    /// DMT: 4 pi gamma (N/m); the pull-off force is this times R*.
    pub adh: f64,
    /// Constant cohesive force (N).
    pub coh: f64,
    /// Rolling resistance law.
    pub rolling: RollingKind,
    /// Rolling friction coefficient.
    pub mu_r: f64,
    /// Rolling stiffness (N m/rad).
    pub k_r: f64,
    /// Twisting resistance law.
    pub twisting: TwistingKind,
    /// Twisting friction coefficient.
    pub mu_tw: f64,
    /// Twisting stiffness (N m/rad).
    pub k_tw: f64,
    /// Capillary: gamma cos(theta) (N/m); 0 = no bridges.
    pub cap_gc: f64,
    /// Capillary: bridge volume (m^3).
    pub cap_v: f64,
    /// Capillary: rupture separation (1 + theta/2) V^(1/3) (Lian et al. 1993) (m).
    pub cap_rupt: f64,
    /// van der Waals: Hamaker constant (J); 0 = off.
    pub ham: f64,
    /// van der Waals: minimum separation (m).
    pub vdw_smin: f64,
    /// van der Waals: cut-off separation (m).
    pub vdw_cut: f64,
    /// JKR: work of adhesion w = 2 gamma (J/m^2).
    pub jkr_w: f64,
    /// Fractional: c_f (N s^alpha m^-3/2).
    pub frac_c: f64,
}

impl PairLaw {
    /// How far beyond contact (surface separation, m) the law still acts.
    pub fn range(&self) -> f64 {
        let c = if self.cap_gc > 0.0 {
            self.cap_rupt
        } else {
            0.0
        };
        let v = if self.ham > 0.0 { self.vdw_cut } else { 0.0 };
        c.max(v)
    }

    /// [`PairLaw::range`] including the JKR separation overlap |delta_c| for radii up
    /// to `r_max` (|delta_c| grows with R*).
    pub fn range_for(&self, r_max: f64) -> f64 {
        let j = if self.normal == NormalKind::Jkr {
            -jkr_delta_c(0.75 * self.kn, self.jkr_w, r_max)
        } else {
            0.0
        };
        self.range().max(j)
    }

    /// True when the law keeps a scalar in slot 3 of the contact history: the
    /// hysteretic `delta_max`, the JKR "neck formed" flag, or the flag of an
    /// attraction beyond contact (capillary bridge, van der Waals).
    pub fn has_scalar_history(&self) -> bool {
        matches!(self.normal, NormalKind::Hysteretic | NormalKind::Jkr) || self.range() > 0.0
    }

    /// True when the law exerts rolling or twisting couples.
    pub fn has_couples(&self) -> bool {
        self.rolling != RollingKind::None || self.twisting != TwistingKind::None
    }
}

/// Effective Young's modulus E* = 1 / ((1-nu1^2)/E1 + (1-nu2^2)/E2).
pub fn effective_youngs(a: &MaterialConfig, b: &MaterialConfig) -> f64 {
    1.0 / ((1.0 - a.poisson_ratio.powi(2)) / a.youngs_modulus
        + (1.0 - b.poisson_ratio.powi(2)) / b.youngs_modulus)
}

/// Effective shear modulus G* = 1 / ((2-nu1)/G1 + (2-nu2)/G2), G = E / (2 (1 + nu)).
pub fn effective_shear(a: &MaterialConfig, b: &MaterialConfig) -> f64 {
    let ga = a.youngs_modulus / (2.0 * (1.0 + a.poisson_ratio));
    let gb = b.youngs_modulus / (2.0 * (1.0 + b.poisson_ratio));
    1.0 / ((2.0 - a.poisson_ratio) / ga + (2.0 - b.poisson_ratio) / gb)
}

/// Output of one contact evaluation.
#[derive(Debug, Clone, Copy, Default)]
pub struct ContactForce {
    /// Normal force magnitude (positive = repulsive); along n on i.
    pub fn_mag: f64,
    /// Its repulsive part (elastic + viscous, before adhesion), the base of the
    /// Coulomb and rolling limits.
    pub f_rep: f64,
    /// Tangential force on i.
    pub ft: V3,
}

/// Evaluate the law for one touching pair and update its tangential history.
///
/// `hist` is the accumulated tangential displacement of i relative to j (m).
/// Dispatches on the law kinds; the force loops call [`evaluate_k`] directly with the
/// kinds fixed at compile time.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn evaluate(
    law: &PairLaw,
    delta: f64,
    n: V3,
    vrel: V3,
    m_eff: f64,
    r_eff: f64,
    hist: &mut Hist,
    dt: f64,
    frac_d: f64,
) -> ContactForce {
    let vn = dot(vrel, n);
    let v = (vn, sub(vrel, scale(n, vn)));
    // the tangential history rotated about the normal (zero for the laws without one)
    let xi = tangential::spring::rotate(hist_t(hist), n);
    evaluate_kinds(law, delta, xi, v, m_eff, r_eff, hist, dt, frac_d)
}

/// [`evaluate_k`] for the law's kinds, chosen at run time.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn evaluate_kinds(
    law: &PairLaw,
    delta: f64,
    xi: V3,
    v: (f64, V3),
    m_eff: f64,
    r_eff: f64,
    hist: &mut Hist,
    dt: f64,
    frac_d: f64,
) -> ContactForce {
    macro_rules! go {
        ($nk:expr) => {
            match law.tangential {
                TangentialKind::None => evaluate_k::<{ $nk }, TK_NONE>(
                    law, delta, xi, v, m_eff, r_eff, hist, dt, frac_d,
                ),
                TangentialKind::Kinetic => evaluate_k::<{ $nk }, TK_KINETIC>(
                    law, delta, xi, v, m_eff, r_eff, hist, dt, frac_d,
                ),
                TangentialKind::LinearHistory => evaluate_k::<{ $nk }, TK_LINEAR>(
                    law, delta, xi, v, m_eff, r_eff, hist, dt, frac_d,
                ),
                TangentialKind::Mindlin => evaluate_k::<{ $nk }, TK_MINDLIN>(
                    law, delta, xi, v, m_eff, r_eff, hist, dt, frac_d,
                ),
            }
        };
    }
    match law.normal {
        NormalKind::Linear => go!(NK_LINEAR),
        NormalKind::Hertz => go!(NK_HERTZ),
        NormalKind::KuwabaraKono => go!(NK_KK),
        NormalKind::Hysteretic => go!(NK_HYST),
        NormalKind::Dmt => go!(NK_DMT),
        NormalKind::Jkr => go!(NK_JKR),
        NormalKind::Fractional => go!(NK_FRAC),
    }
}

/// Compile-time code of [`NormalKind::Linear`].
pub const NK_LINEAR: u8 = 0;
/// Compile-time code of [`NormalKind::Hertz`].
pub const NK_HERTZ: u8 = 1;
/// Compile-time code of [`NormalKind::KuwabaraKono`].
pub const NK_KK: u8 = 2;
/// Compile-time code of [`NormalKind::Hysteretic`].
pub const NK_HYST: u8 = 3;
/// Compile-time code of [`NormalKind::Dmt`].
pub const NK_DMT: u8 = 4;
/// Compile-time code of [`NormalKind::Jkr`].
pub const NK_JKR: u8 = 5;
/// Compile-time code of [`NormalKind::Fractional`].
pub const NK_FRAC: u8 = 6;
/// Compile-time code of [`NormalKind::Hertz`] when no law of the table has the relative
/// damping term (`cn_rel == 0`); see [`normal::hertz::force_abs`].
pub const NK_HERTZ_ABS: u8 = 7;
/// Compile-time code of [`TangentialKind::None`].
pub const TK_NONE: u8 = 0;
/// Compile-time code of [`TangentialKind::Kinetic`].
pub const TK_KINETIC: u8 = 1;
/// Compile-time code of [`TangentialKind::LinearHistory`].
pub const TK_LINEAR: u8 = 2;
/// Compile-time code of [`TangentialKind::Mindlin`].
pub const TK_MINDLIN: u8 = 3;

/// Codes of the law kinds, for [`evaluate_k`].
pub fn kind_codes(law: &PairLaw) -> (u8, u8) {
    let nk = match law.normal {
        NormalKind::Linear => NK_LINEAR,
        NormalKind::Hertz => NK_HERTZ,
        NormalKind::KuwabaraKono => NK_KK,
        NormalKind::Hysteretic => NK_HYST,
        NormalKind::Dmt => NK_DMT,
        NormalKind::Jkr => NK_JKR,
        NormalKind::Fractional => NK_FRAC,
    };
    let tk = match law.tangential {
        TangentialKind::None => TK_NONE,
        TangentialKind::Kinetic => TK_KINETIC,
        TangentialKind::LinearHistory => TK_LINEAR,
        TangentialKind::Mindlin => TK_MINDLIN,
    };
    (nk, tk)
}

/// [`evaluate`] with the law kinds as compile-time codes (`law` must be of those kinds),
/// given the tangential history `xi` already rotated into the tangent plane (pairs:
/// [`tangential::spring::rotate_dx`], walls: [`tangential::spring::rotate`]; unused by
/// the laws without one) and the normal and tangential parts `(v_n, v_t)` of the
/// relative velocity.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn evaluate_k<const NK: u8, const TK: u8>(
    law: &PairLaw,
    delta: f64,
    xi: V3,
    (vn, vt): (f64, V3),
    m_eff: f64,
    r_eff: f64,
    hist: &mut Hist,
    dt: f64,
    frac_d: f64,
) -> ContactForce {
    let sq = (r_eff * delta).sqrt();
    // `f_rep` is the repulsive (elastic + viscous) part, the base of the Coulomb limit;
    // adhesion (DMT, cohesion, the hysteretic adhesive branch) comes on top.
    let (f_rep, f_adh) = match NK {
        NK_LINEAR => (normal::linear::force(law, delta, m_eff, vn), 0.0),
        NK_HERTZ => (normal::hertz::force(law, delta, sq, m_eff, vn), 0.0),
        NK_HERTZ_ABS => (normal::hertz::force_abs(law, delta, sq, m_eff, vn), 0.0),
        NK_DMT => normal::dmt::force(law, delta, sq, r_eff, m_eff, vn),
        NK_KK => (normal::kuwabara_kono::force(law, delta, sq, vn), 0.0),
        NK_FRAC => (normal::fractional::force(law, delta, sq, frac_d), 0.0),
        NK_JKR => {
            // in contact: mark it (the neck then holds beyond contact until delta_c)
            hist[3] = 1.0;
            normal::jkr::force(law, delta, sq, r_eff, m_eff, vn)
        }
        _ => normal::hysteretic::force(law, delta, vn, hist),
    };
    let fn_mag = f_rep - f_adh - law.coh;
    let fcap = law.mu * f_rep.max(0.0);
    let ft = match TK {
        TK_NONE => [0.0; 3],
        TK_KINETIC => tangential::kinetic::force(law, vt, fcap),
        TK_LINEAR => tangential::linear_history::force(law, xi, vt, fcap, hist, dt),
        _ => tangential::mindlin::force(law, sq, m_eff, xi, vt, fcap, hist, dt),
    };
    ContactForce { fn_mag, f_rep, ft }
}

/// Elastic energy stored in a contact (J): normal part plus tangential spring.
#[inline]
pub fn elastic_energy(law: &PairLaw, delta: f64, r_eff: f64, hist: Hist) -> f64 {
    let sq = (r_eff * delta).sqrt();
    let en = match law.normal {
        k if k.hertzian() => 0.4 * law.kn * sq * delta * delta,
        NormalKind::Hysteretic => {
            // energy recoverable along the unloading branch from delta to delta0
            let d0 = (1.0 - law.kn / law.k2) * hist[3].max(delta);
            let x = (delta - d0).max(0.0);
            0.5 * law.k2 * x * x
        }
        // linear
        _ => 0.5 * law.kn * delta * delta,
    };
    let hist = hist_t(&hist);
    let kt = match law.tangential {
        TangentialKind::LinearHistory => law.kt,
        TangentialKind::Mindlin => law.kt * sq,
        _ => 0.0,
    };
    en + 0.5 * kt * norm2(hist)
}

/// Collision time of a pair hitting at relative normal speed `v` (undamped Hertz, or
/// the damped linear law where the speed does not matter).
pub fn contact_time(law: &PairLaw, m_eff: f64, r_eff: f64, v: f64) -> f64 {
    if law.normal.hertzian() {
        // F = K delta^{3/2}, K = k_h sqrt(R*): delta_max = (5 m* v^2 / (4 K))^{2/5},
        // t_c = 2.9432 delta_max / v.
        let k = law.kn * r_eff.sqrt();
        let dmax = (1.25 * m_eff * v * v / k).powf(0.4);
        2.943_2 * dmax / v
    } else {
        // linear and hysteretic: the hysteretic law is resolved on its stiffer
        // unloading branch
        let k = law.kn.max(law.k2);
        let c = law.cn_abs + law.cn_rel * (m_eff * k).sqrt();
        let w0 = k / m_eff;
        let eta = c / (2.0 * m_eff);
        let w2 = w0 - eta * eta;
        if w2 > 0.0 {
            std::f64::consts::PI / w2.sqrt()
        } else {
            std::f64::consts::PI / w0.sqrt()
        }
    }
}
