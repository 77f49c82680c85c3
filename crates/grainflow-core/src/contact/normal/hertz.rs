//! Hertz normal law (Hertz 1882; Johnson, Contact Mechanics, 1985, ch. 4):
//! F = k_h sqrt(R* delta) delta - c v_n, k_h = 4/3 E* by default (or the LAMMPS kn).
//! Damping either from a restitution coefficient, c = alpha sqrt(m* k_h sqrt(R* delta))
//! (Tsuji et al. 1992 form, alpha solved numerically so e is exact and speed
//! independent), or explicit gamma_n: c = gamma_n m* sqrt(R* delta) (LAMMPS
//! gran/hertz/history). Clamped at F >= 0. Docs: docs/laws/hertz.md.
use crate::contact::PairLaw;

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

/// The damping coefficient c (kg/s) at the current overlap.
#[inline(always)]
pub fn damping(law: &PairLaw, sq: f64, m_eff: f64) -> f64 {
    let mut c = law.cn_abs * m_eff * sq;
    if law.cn_rel != 0.0 {
        c += law.cn_rel * (m_eff * (law.kn * sq)).sqrt();
    }
    c
}

/// Repulsive normal force.
#[inline(always)]
pub fn force(law: &PairLaw, delta: f64, sq: f64, m_eff: f64, vn: f64) -> f64 {
    (law.kn * sq * delta - damping(law, sq, m_eff) * vn).max(0.0)
}

/// [`force`] of a law without the relative damping term (`cn_rel == 0`, as the LAMMPS
/// style `gamma_n m* sqrt(R* delta)`), the same numbers. A separate function because
/// the compiler turns the `cn_rel != 0` test of [`damping`] into a select: the square
/// root it guards would then be computed, on the contact's critical path, for every
/// contact.
#[inline(always)]
pub fn force_abs(law: &PairLaw, delta: f64, sq: f64, m_eff: f64, vn: f64) -> f64 {
    (law.kn * sq * delta - law.cn_abs * m_eff * sq * vn).max(0.0)
}
