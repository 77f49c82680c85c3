//! Contact laws: a normal law with its damping, a tangential law, Coulomb friction.
//!
//! Laws are composed per pair of materials into a [`PairLaw`] table (closed enums,
//! statically dispatched in the force loop). Sign conventions: `n` is the unit vector
//! from j to i, `delta > 0` the overlap, `vrel` the velocity of i's contact point
//! relative to j's. The force returned acts on i.
use crate::config::{
    ContactConfig, MaterialConfig, NormalKind, RollingKind, TangentialKind, TwistingKind,
};
use crate::error::{check_nonneg, check_positive, Error, Result};
use crate::vec3::*;
use serde::{Deserialize, Serialize};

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
    /// Kuwabara-Kono: (3/2) A k_h (kg/(s m^(1/2))... so that F_d = kk sqrt(R* delta) v_n).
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

/// Gamma function for x in (0, 3] (Lanczos approximation, g = 7, 9 terms; relative
/// error below 1e-13 there), for the fractional law's weights.
pub fn gamma_fn(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        return std::f64::consts::PI / ((std::f64::consts::PI * x).sin() * gamma_fn(1.0 - x));
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    (2.0 * std::f64::consts::PI).sqrt() * t.powf(x + 0.5) * (-t).exp() * a
}

/// L1-scheme weights of the Caputo derivative of order alpha with step dt:
/// D^alpha f(t_n) = scale * sum_k b_k (f_{n-k} - f_{n-k-1}), b_k = (k+1)^(1-alpha) - k^(1-alpha),
/// scale = dt^-alpha / Gamma(2 - alpha).
pub fn l1_weights(alpha: f64, dt: f64, memory: usize) -> (Vec<f64>, f64) {
    // b_0 = 1 for every alpha (0^(1-alpha) = 0; at alpha = 1 powf would give 0^0 = 1)
    let b = (0..memory)
        .map(|k| {
            if k == 0 {
                1.0
            } else {
                ((k + 1) as f64).powf(1.0 - alpha) - (k as f64).powf(1.0 - alpha)
            }
        })
        .collect();
    (b, dt.powf(-alpha) / gamma_fn(2.0 - alpha))
}

/// The Caputo derivative of the overlap at the current step from the contact's stored
/// overlaps `past` (oldest first, starting with 0 at contact onset) and `delta` now.
#[inline]
pub fn fractional_derivative(b: &[f64], scale: f64, past: &[f64], delta: f64) -> f64 {
    let n = past.len();
    if n == 0 {
        return scale * b.first().copied().unwrap_or(1.0) * delta; // onset: f_0 = 0
    }
    let m = n.min(b.len());
    let mut s = b[0] * (delta - past[n - 1]);
    for k in 1..m {
        s += b[k] * (past[n - k] - past[n - 1 - k]);
    }
    scale * s
}

/// Append the current overlap to a contact's history, keeping about `memory` entries.
#[inline]
pub fn fractional_push(past: &mut Vec<f64>, delta: f64, memory: usize) {
    if past.is_empty() {
        past.push(0.0);
    }
    past.push(delta);
    if past.len() > 2 * memory + 2 {
        let cut = past.len() - memory - 1;
        past.drain(..cut);
    }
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

    /// True when the law exerts rolling or twisting couples.
    pub fn has_couples(&self) -> bool {
        self.rolling != RollingKind::None || self.twisting != TwistingKind::None
    }
}

/// Attraction (N, positive = pulling together) at surface separation `s >= 0` (in
/// contact: 0): capillary bridge if `bridge` (formed at an earlier contact, not yet
/// ruptured) and van der Waals. Returns the force and whether the bridge still holds.
///
/// Capillary force, Rabinovich et al. (2005), with the Derjaguin radius R*:
/// F = 4 pi R* gamma cos(theta) / (1 + s / (2 d)), d = (s/2) (-1 + sqrt(1 + V/(pi R* s^2))).
/// van der Waals: F = A R* / (6 max(s, s_min)^2) for s < cut-off.
#[inline]
pub fn attraction(law: &PairLaw, s: f64, r_eff: f64, bridge: bool) -> (f64, bool) {
    let mut f = 0.0;
    let mut holds = false;
    if law.cap_gc > 0.0 && bridge && s < law.cap_rupt {
        holds = true;
        let f0 = 4.0 * std::f64::consts::PI * r_eff * law.cap_gc;
        f += if s > 0.0 {
            let d = 0.5
                * s
                * (-1.0 + (1.0 + law.cap_v / (std::f64::consts::PI * r_eff * s * s)).sqrt());
            f0 / (1.0 + s / (2.0 * d))
        } else {
            f0
        };
    }
    if law.ham > 0.0 && s < law.vdw_cut {
        let ss = s.max(law.vdw_smin);
        f += law.ham * r_eff / (6.0 * ss * ss);
    }
    (f, holds)
}

/// JKR overlap as a function of the contact radius: delta = a^2/R - sqrt(2 pi w a / E*).
#[inline]
fn jkr_delta(a: f64, estar: f64, w: f64, r: f64) -> f64 {
    a * a / r - (2.0 * std::f64::consts::PI * w * a / estar).sqrt()
}

/// The contact radius where delta(a) is smallest, a_c = (pi w R^2 / (8 E*))^(1/3).
#[inline]
fn jkr_a_c(estar: f64, w: f64, r: f64) -> f64 {
    (std::f64::consts::PI * w * r * r / (8.0 * estar)).cbrt()
}

/// The (negative) overlap at which a JKR contact breaks under displacement control.
pub fn jkr_delta_c(estar: f64, w: f64, r: f64) -> f64 {
    jkr_delta(jkr_a_c(estar, w, r), estar, w, r)
}

/// JKR force (positive = repulsive) at overlap `delta >= delta_c` on the stable branch
/// a >= a_c: F = 4 E* a^3 / (3 R) - sqrt(8 pi w E* a^3), with a solved by Newton's method.
/// Returns (F, Hertz part 4 E* a^3 / (3 R)).
pub fn jkr_force(estar: f64, w: f64, r: f64, delta: f64) -> (f64, f64) {
    let ac = jkr_a_c(estar, w, r);
    let mut a = (r * delta.max(0.0)).sqrt().max(ac) * 1.5 + ac;
    for _ in 0..50 {
        let f = jkr_delta(a, estar, w, r) - delta;
        let df = 2.0 * a / r - 0.5 * (2.0 * std::f64::consts::PI * w / (estar * a)).sqrt();
        let step = f / df;
        a = (a - step).max(ac);
        if step.abs() <= 1e-14 * a {
            break;
        }
    }
    let hz = 4.0 * estar * a * a * a / (3.0 * r);
    (
        hz - (8.0 * std::f64::consts::PI * w * estar * a * a * a).sqrt(),
        hz,
    )
}

/// Rolling and twisting couple on i (on j it is the opposite), updating `h`:
/// `h[0..3]` the rolling angle vector (flips with i and j), `h[3]` the twist angle.
///
/// `w_rel` = w_i - w_j, `f_rep` the repulsive normal force that caps the couples.
#[inline]
pub fn couple(
    law: &PairLaw,
    n: V3,
    w_rel: V3,
    r_eff: f64,
    f_rep: f64,
    h: &mut Hist,
    dt: f64,
) -> V3 {
    let wn = dot(w_rel, n);
    let w_roll = sub(w_rel, scale(n, wn));
    let mut m = [0.0; 3];
    let f = f_rep.max(0.0);
    match law.rolling {
        RollingKind::None => {}
        RollingKind::Constant => {
            let wr = norm(w_roll);
            if wr > 0.0 {
                m = scale(w_roll, -law.mu_r * r_eff * f / wr);
            }
        }
        RollingKind::Spring => {
            let old = hist_t(h);
            let on = dot(old, n);
            let mut th = old;
            if on != 0.0 {
                let o2 = norm2(old);
                th = sub(old, scale(n, on));
                let t2 = norm2(th);
                if t2 > 0.0 {
                    th = scale(th, (o2 / t2).sqrt());
                }
            }
            th = add(th, scale(w_roll, dt));
            let mut mr = scale(th, -law.k_r);
            let cap = law.mu_r * r_eff * f;
            let m2 = norm2(mr);
            if m2 > cap * cap {
                mr = scale(mr, if m2 > 0.0 { cap / m2.sqrt() } else { 0.0 });
                th = if law.k_r > 0.0 {
                    scale(mr, -1.0 / law.k_r)
                } else {
                    [0.0; 3]
                };
            }
            h[0] = th[0];
            h[1] = th[1];
            h[2] = th[2];
            m = mr;
        }
    }
    if law.twisting == TwistingKind::Spring {
        let mut th = h[3] + wn * dt;
        let mut mt = -law.k_tw * th;
        let cap = law.mu_tw * r_eff * f;
        if mt.abs() > cap {
            mt = cap * mt.signum();
            th = if law.k_tw > 0.0 { -mt / law.k_tw } else { 0.0 };
        }
        h[3] = th;
        m = add(m, scale(n, mt));
    }
    m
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

/// Linear spring-dashpot: the relative damping 2 eta_hat for restitution e, exact:
/// c = 2 eta_hat sqrt(k m*), eta_hat = -ln e / sqrt(pi^2 + ln^2 e).
pub fn linear_damping_ratio(e: f64) -> f64 {
    let l = e.ln();
    2.0 * (-l) / (std::f64::consts::PI.powi(2) + l * l).sqrt()
}

/// Restitution and dimensionless contact time of the damped Hertz law
/// x'' = -x^{3/2} - alpha x^{1/4} x', x(0) = 0, x'(0) = 1, force clamped at zero.
/// The law is scale free, so e(alpha) holds for every velocity, mass and radius.
pub fn hertz_restitution(alpha: f64) -> (f64, f64) {
    let acc = |x: f64, v: f64| -> f64 {
        let xp = x.max(0.0);
        let f = xp * xp.sqrt() + alpha * xp.sqrt().sqrt() * v;
        -f.max(0.0)
    };
    let h = 2.0e-4;
    let (mut x, mut v, mut t) = (0.0f64, 1.0f64, 0.0f64);
    loop {
        // RK4 step
        let k1x = v;
        let k1v = acc(x, v);
        let k2x = v + 0.5 * h * k1v;
        let k2v = acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v);
        let k3x = v + 0.5 * h * k2v;
        let k3v = acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v);
        let k4x = v + h * k3v;
        let k4v = acc(x + h * k3x, v + h * k3v);
        let nx = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let nv = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if nx <= 0.0 && t > 0.0 {
            // separation: interpolate the crossing time; velocity is constant once F = 0
            let frac = x / (x - nx);
            return (-nv, t + frac * h);
        }
        x = nx;
        v = nv;
        t += h;
        if t > 100.0 {
            return (0.0, t);
        }
    }
}

/// Invert [`hertz_restitution`]: the alpha that gives restitution `e` (bisection).
pub fn hertz_alpha_for_restitution(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    while hertz_restitution(hi).0 > e {
        hi *= 2.0;
        if hi > 1.0e4 {
            break;
        }
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if hertz_restitution(mid).0 > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Resolve the contact table for every pair of materials (`n x n`, symmetric).
pub fn build_table(c: &ContactConfig, mats: &[MaterialConfig]) -> Result<Vec<PairLaw>> {
    check_nonneg("contact.friction", c.friction)?;
    if let Some(k) = c.stiffness {
        check_positive("contact.stiffness", k)?;
    }
    if let Some(d) = c.damping {
        check_nonneg("contact.damping", d)?;
    }
    if let (Some(d), Some(_)) = (c.damping, c.restitution) {
        return Err(Error::invalid(
            "contact.damping",
            d,
            "give either damping or restitution, not both",
        ));
    }
    let check_e = |key: &str, e: f64| -> Result<f64> {
        if !(e.is_finite() && e > 0.0 && e <= 1.0) {
            return Err(Error::invalid(key, e, "restitution must be in (0, 1]"));
        }
        Ok(e)
    };
    if let Some(e) = c.restitution {
        check_e("contact.restitution", e)?;
    }
    if let Some(k) = c.tangential_stiffness {
        check_positive("contact.tangential_stiffness", k)?;
    }
    if let Some(d) = c.tangential_damping {
        check_nonneg("contact.tangential_damping", d)?;
    }
    let linear_like = matches!(c.normal, NormalKind::Linear | NormalKind::Hysteretic);
    if linear_like && c.stiffness.is_none() {
        return Err(Error::invalid(
            "contact.stiffness",
            "missing",
            "the linear and hysteretic laws need a stiffness (N/m)",
        ));
    }
    let need = |key: &str, v: Option<f64>, why: &str| -> Result<f64> {
        match v {
            Some(x) => check_nonneg(&format!("contact.{key}"), x),
            None => Err(Error::invalid(format!("contact.{key}"), "missing", why)),
        }
    };
    let (mut kk_a, mut k2, mut kc, mut gamma) = (0.0, 0.0, 0.0, 0.0);
    match c.normal {
        NormalKind::KuwabaraKono => {
            kk_a = need(
                "dissipation_constant",
                c.dissipation_constant,
                "kuwabara_kono needs the dissipative constant A (s)",
            )?;
            if c.damping.is_some() || c.restitution.is_some() {
                return Err(Error::invalid(
                    "contact.restitution",
                    c.restitution.or(c.damping).unwrap_or(0.0),
                    "kuwabara_kono takes its damping from dissipation_constant only",
                ));
            }
        }
        NormalKind::Hysteretic => {
            k2 = need(
                "unloading_stiffness",
                c.unloading_stiffness,
                "the hysteretic law needs unloading_stiffness k2 (N/m)",
            )?;
            let k1 = c.stiffness.unwrap_or(0.0);
            if k2 < k1 {
                return Err(Error::invalid(
                    "contact.unloading_stiffness",
                    k2,
                    format!("must be at least the loading stiffness {k1} N/m"),
                ));
            }
            kc = check_nonneg(
                "contact.adhesive_stiffness",
                c.adhesive_stiffness.unwrap_or(0.0),
            )?;
            if c.restitution.is_some() {
                return Err(Error::invalid(
                    "contact.restitution",
                    c.restitution.unwrap_or(0.0),
                    "the hysteretic law's restitution is sqrt(k1/k2): set unloading_stiffness",
                ));
            }
        }
        NormalKind::Fractional => {
            let a = need(
                "fractional_order",
                c.fractional_order,
                "the fractional law needs fractional_order alpha in (0, 1]",
            )?;
            if !(a > 0.0 && a <= 1.0) {
                return Err(Error::invalid(
                    "contact.fractional_order",
                    a,
                    "must be in (0, 1]",
                ));
            }
            need(
                "fractional_damping",
                c.fractional_damping,
                "the fractional law needs fractional_damping c_f (N s^alpha m^-3/2)",
            )?;
            if c.fractional_memory == Some(0) {
                return Err(Error::invalid(
                    "contact.fractional_memory",
                    0,
                    "must be at least 1 step",
                ));
            }
        }
        NormalKind::Jkr => {
            gamma = need(
                "surface_energy",
                c.surface_energy,
                "jkr needs the surface energy gamma (J/m^2); work of adhesion w = 2 gamma",
            )?;
        }
        NormalKind::Dmt => {
            gamma = need(
                "surface_energy",
                c.surface_energy,
                "dmt needs the surface energy gamma (J/m^2)",
            )?;
        }
        _ => {}
    }
    let coh = check_nonneg("contact.cohesion_force", c.cohesion_force.unwrap_or(0.0))?;
    let mu_r = check_nonneg("contact.rolling_friction", c.rolling_friction)?;
    let k_r = match (c.rolling, c.rolling_stiffness) {
        (RollingKind::Spring, None) => {
            return Err(Error::invalid(
                "contact.rolling_stiffness",
                "missing",
                "the spring rolling resistance needs rolling_stiffness k_r (N m/rad)",
            ))
        }
        (_, Some(k)) => check_positive("contact.rolling_stiffness", k)?,
        _ => 0.0,
    };
    let (mut cap_gc, mut cap_v, mut cap_rupt) = (0.0, 0.0, 0.0);
    if let Some(v) = c.bridge_volume {
        cap_v = check_positive("contact.bridge_volume", v)?;
        let g = need(
            "surface_tension",
            c.surface_tension,
            "capillary bridges need surface_tension (N/m)",
        )?;
        let theta_deg = c.contact_angle.unwrap_or(0.0);
        if !(0.0..90.0).contains(&theta_deg) {
            return Err(Error::invalid(
                "contact.contact_angle",
                theta_deg,
                "must be in [0, 90) degrees",
            ));
        }
        let th = theta_deg.to_radians();
        cap_gc = g * th.cos();
        cap_rupt = (1.0 + 0.5 * th) * v.cbrt();
        if matches!(c.normal, NormalKind::Hysteretic | NormalKind::Jkr) {
            return Err(Error::invalid(
                "contact.bridge_volume",
                v,
                "capillary bridges with the hysteretic or JKR law are not supported yet (both keep per-contact state in the same slot)",
            ));
        }
    }
    let (mut ham, mut vdw_smin, mut vdw_cut) = (0.0, 0.0, 0.0);
    if let Some(a) = c.hamaker_constant {
        ham = check_positive("contact.hamaker_constant", a)?;
        vdw_smin = check_positive(
            "contact.vdw_min_separation",
            c.vdw_min_separation.unwrap_or(4e-10),
        )?;
        vdw_cut = need(
            "vdw_cutoff",
            c.vdw_cutoff,
            "van der Waals needs vdw_cutoff (m): the separation beyond which it is cut",
        )?;
        if vdw_cut <= vdw_smin {
            return Err(Error::invalid(
                "contact.vdw_cutoff",
                vdw_cut,
                format!("must exceed vdw_min_separation = {vdw_smin}"),
            ));
        }
    }
    let mu_tw = check_nonneg("contact.twisting_friction", c.twisting_friction)?;
    let k_tw = match (c.twisting, c.twisting_stiffness) {
        (TwistingKind::Spring, None) => {
            return Err(Error::invalid(
                "contact.twisting_stiffness",
                "missing",
                "the spring twisting resistance needs twisting_stiffness k_tw (N m/rad)",
            ))
        }
        (_, Some(k)) => check_positive("contact.twisting_stiffness", k)?,
        _ => 0.0,
    };
    if c.tangential == TangentialKind::LinearHistory
        && c.tangential_stiffness.is_none()
        && !matches!(c.normal, NormalKind::Linear | NormalKind::Hysteretic)
    {
        return Err(Error::invalid(
            "contact.tangential_stiffness",
            "missing",
            "linear_history with a Hertz normal law needs tangential_stiffness (N/m)",
        ));
    }
    let n = mats.len();
    let idx = |name: &str, key: &str| -> Result<usize> {
        mats.iter()
            .position(|m| m.name == name)
            .ok_or_else(|| Error::invalid(key, name, "no material of that name"))
    };
    let mut over_mu = vec![None; n * n];
    let mut over_e = vec![None; n * n];
    for (p, o) in c.pairs.iter().enumerate() {
        let a = idx(&o.materials[0], &format!("contact.pairs[{p}].materials"))?;
        let b = idx(&o.materials[1], &format!("contact.pairs[{p}].materials"))?;
        if let Some(mu) = o.friction {
            check_nonneg(&format!("contact.pairs[{p}].friction"), mu)?;
            over_mu[a * n + b] = Some(mu);
            over_mu[b * n + a] = Some(mu);
        }
        if let Some(e) = o.restitution {
            check_e(&format!("contact.pairs[{p}].restitution"), e)?;
            over_e[a * n + b] = Some(e);
            over_e[b * n + a] = Some(e);
        }
    }
    let mut table = Vec::with_capacity(n * n);
    for a in 0..n {
        for b in 0..n {
            let (ma, mb) = (&mats[a], &mats[b]);
            let estar = effective_youngs(ma, mb);
            let gstar = effective_shear(ma, mb);
            let e = over_e[a * n + b].or(c.restitution);
            let (kn, cn_abs, cn_rel) = match c.normal {
                NormalKind::Linear => {
                    let k = c.stiffness.unwrap();
                    match e {
                        Some(e) => (k, 0.0, linear_damping_ratio(e)),
                        None => (k, c.damping.unwrap_or(0.0), 0.0),
                    }
                }
                NormalKind::Hertz | NormalKind::Dmt | NormalKind::Jkr => {
                    let k = c.stiffness.unwrap_or(4.0 / 3.0 * estar);
                    match e {
                        Some(e) => (k, 0.0, hertz_alpha_for_restitution(e)),
                        None => (k, c.damping.unwrap_or(0.0), 0.0),
                    }
                }
                NormalKind::KuwabaraKono | NormalKind::Fractional => {
                    (c.stiffness.unwrap_or(4.0 / 3.0 * estar), 0.0, 0.0)
                }
                NormalKind::Hysteretic => (c.stiffness.unwrap(), c.damping.unwrap_or(0.0), 0.0),
            };
            let (kt, ct) = match c.tangential {
                TangentialKind::None => (0.0, 0.0),
                TangentialKind::Kinetic => {
                    let ct = c.tangential_damping.ok_or_else(|| {
                        Error::invalid(
                            "contact.tangential_damping",
                            "missing",
                            "kinetic friction needs tangential_damping c_t (kg/s): F_t = -min(c_t |v_t|, mu F_n)",
                        )
                    })?;
                    (0.0, ct)
                }
                TangentialKind::LinearHistory => (
                    c.tangential_stiffness.unwrap_or(2.0 / 7.0 * kn),
                    c.tangential_damping.unwrap_or(0.0),
                ),
                TangentialKind::Mindlin => (
                    c.tangential_stiffness.unwrap_or(8.0 * gstar),
                    c.tangential_damping.unwrap_or(0.0),
                ),
            };
            table.push(PairLaw {
                normal: c.normal,
                kn,
                cn_abs,
                cn_rel,
                tangential: c.tangential,
                kt,
                ct,
                mu: over_mu[a * n + b].unwrap_or(c.friction),
                kk: 1.5 * kk_a * kn,
                k2,
                kc,
                adh: 4.0 * std::f64::consts::PI * gamma,
                coh,
                rolling: c.rolling,
                mu_r,
                k_r,
                twisting: c.twisting,
                mu_tw,
                k_tw,
                cap_gc,
                cap_v,
                cap_rupt,
                ham,
                vdw_smin,
                vdw_cut,
                jkr_w: if c.normal == NormalKind::Jkr {
                    2.0 * gamma
                } else {
                    0.0
                },
                frac_c: c.fractional_damping.unwrap_or(0.0),
            });
        }
    }
    Ok(table)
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
    macro_rules! go {
        ($nk:expr) => {
            match law.tangential {
                TangentialKind::None => evaluate_k::<{ $nk }, TK_NONE>(
                    law, delta, n, vrel, m_eff, r_eff, hist, dt, frac_d,
                ),
                TangentialKind::Kinetic => evaluate_k::<{ $nk }, TK_KINETIC>(
                    law, delta, n, vrel, m_eff, r_eff, hist, dt, frac_d,
                ),
                TangentialKind::LinearHistory => evaluate_k::<{ $nk }, TK_LINEAR>(
                    law, delta, n, vrel, m_eff, r_eff, hist, dt, frac_d,
                ),
                TangentialKind::Mindlin => evaluate_k::<{ $nk }, TK_MINDLIN>(
                    law, delta, n, vrel, m_eff, r_eff, hist, dt, frac_d,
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

/// [`evaluate`] with the law kinds as compile-time codes (`law` must be of those kinds).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn evaluate_k<const NK: u8, const TK: u8>(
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
    let vt = sub(vrel, scale(n, vn));
    let sq = (r_eff * delta).sqrt();
    // `f_rep` is the repulsive (elastic + viscous) part, the base of the Coulomb limit;
    // adhesion (DMT, cohesion, the hysteretic adhesive branch) comes on top.
    let (f_rep, f_adh) = match NK {
        NK_LINEAR => {
            let c = law.cn_abs + law.cn_rel * (m_eff * law.kn).sqrt();
            (law.kn * delta - c * vn, 0.0)
        }
        NK_HERTZ | NK_DMT => {
            let ks = law.kn * sq;
            let mut c = law.cn_abs * m_eff * sq;
            if law.cn_rel != 0.0 {
                c += law.cn_rel * (m_eff * ks).sqrt();
            }
            let adh = if NK == NK_DMT { law.adh * r_eff } else { 0.0 };
            ((ks * delta - c * vn).max(0.0), adh)
        }
        NK_KK => {
            let ks = law.kn * sq;
            ((ks * delta - law.kk * sq * vn).max(0.0), 0.0)
        }
        NK_FRAC => {
            let ks = law.kn * sq;
            (
                (ks * delta + law.frac_c * delta.sqrt() * frac_d).max(0.0),
                0.0,
            )
        }
        NK_JKR => {
            // in contact (the flag hist[3] is set by the caller's beyond-contact branch)
            hist[3] = 1.0;
            let (f, hz) = jkr_force(0.75 * law.kn, law.jkr_w, r_eff, delta);
            let ks = law.kn * sq;
            let mut c = law.cn_abs * m_eff * sq;
            if law.cn_rel != 0.0 {
                c += law.cn_rel * (m_eff * ks).sqrt();
            }
            // repulsive part: the Hertz-like term with damping; adhesion the rest
            ((hz - c * vn).max(0.0), hz - f)
        }
        _ => {
            // hysteretic (Luding 2008): loading k1, unloading/reloading k2 from the
            // plastic overlap delta0 = (1 - k1/k2) delta_max, adhesive limit -kc delta
            let (k1, k2, kc) = (law.kn, law.k2, law.kc);
            let mut dmax = hist[3].max(delta);
            let mut f = k2 * (delta - (1.0 - k1 / k2) * dmax);
            if f >= k1 * delta {
                f = k1 * delta;
            } else if f <= -kc * delta {
                f = -kc * delta;
                // move delta_max so that unloading continues from the adhesive branch
                dmax = (k2 + kc) / (k2 - k1) * delta;
            }
            hist[3] = dmax;
            (f.max(0.0) - law.cn_abs * vn, (-f).max(0.0))
        }
    };
    let fn_mag = f_rep - f_adh - law.coh;
    let fcap = law.mu * f_rep.max(0.0);
    let ft = match TK {
        TK_NONE => [0.0; 3],
        TK_KINETIC => {
            let vt_mag = norm(vt);
            if vt_mag > 0.0 {
                let f = (law.ct * vt_mag).min(fcap);
                scale(vt, -f / vt_mag)
            } else {
                [0.0; 3]
            }
        }
        _ => {
            let (kt, ct) = if TK == TK_MINDLIN {
                (law.kt * sq, law.ct * m_eff * sq)
            } else {
                (law.kt, law.ct)
            };
            // rotate the stored displacement into the current tangent plane, keep |xi|
            let h = hist_t(hist);
            let hn = dot(h, n);
            let mut xi = h;
            if hn != 0.0 {
                let h2 = norm2(h);
                xi = sub(h, scale(n, hn));
                let x2 = norm2(xi);
                if x2 > 0.0 {
                    xi = scale(xi, (h2 / x2).sqrt());
                }
            }
            xi = add(xi, scale(vt, dt));
            let mut f = [
                -kt * xi[0] - ct * vt[0],
                -kt * xi[1] - ct * vt[1],
                -kt * xi[2] - ct * vt[2],
            ];
            let f2 = norm2(f);
            if f2 > fcap * fcap {
                let s = if f2 > 0.0 { fcap / f2.sqrt() } else { 0.0 };
                f = scale(f, s);
                // xi consistent with the capped force (Cundall-Strack slip)
                xi = if kt > 0.0 {
                    scale(add(f, scale(vt, ct)), -1.0 / kt)
                } else {
                    [0.0; 3]
                };
            }
            hist[0] = xi[0];
            hist[1] = xi[1];
            hist[2] = xi[2];
            f
        }
    };
    ContactForce { fn_mag, f_rep, ft }
}

/// Elastic energy stored in a contact (J): normal part plus tangential spring.
#[inline]
pub fn elastic_energy(law: &PairLaw, delta: f64, r_eff: f64, hist: Hist) -> f64 {
    let sq = (r_eff * delta).sqrt();
    let en = match law.normal {
        NormalKind::Linear => 0.5 * law.kn * delta * delta,
        NormalKind::Hertz
        | NormalKind::KuwabaraKono
        | NormalKind::Dmt
        | NormalKind::Jkr
        | NormalKind::Fractional => 0.4 * law.kn * sq * delta * delta,
        NormalKind::Hysteretic => {
            // energy recoverable along the unloading branch from delta to delta0
            let d0 = (1.0 - law.kn / law.k2) * hist[3].max(delta);
            let x = (delta - d0).max(0.0);
            0.5 * law.k2 * x * x
        }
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
    match law.normal {
        NormalKind::Linear | NormalKind::Hysteretic => {
            // the hysteretic law is resolved on its stiffer unloading branch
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
        NormalKind::Hertz
        | NormalKind::KuwabaraKono
        | NormalKind::Dmt
        | NormalKind::Jkr
        | NormalKind::Fractional => {
            // F = K delta^{3/2}, K = k_h sqrt(R*): delta_max = (5 m* v^2 / (4 K))^{2/5},
            // t_c = 2.9432 delta_max / v.
            let k = law.kn * r_eff.sqrt();
            let dmax = (1.25 * m_eff * v * v / k).powf(0.4);
            2.943_2 * dmax / v
        }
    }
}
