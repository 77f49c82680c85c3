//! JKR adhesive elastic contact (Johnson, Kendall & Roberts 1971, Proc. R. Soc. A 324:301):
//! F = 4 E* a^3 / (3 R*) - sqrt(8 pi w E* a^3), delta = a^2/R* - sqrt(2 pi w a / E*),
//! work of adhesion w = 2 gamma. Pull-off -(3/2) pi w R*; under displacement control the
//! neck breaks at delta_c = -(3/4) (pi^2 w^2 R* / E*^2)^(1/3). Docs: docs/laws/jkr.md.
use crate::contact::PairLaw;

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

/// (repulsive, adhesive) parts in contact: the Hertz-like term 4 E* a^3/(3 R*) with the
/// Hertz damping, and the adhesive remainder.
#[inline(always)]
pub fn force(law: &PairLaw, delta: f64, sq: f64, r_eff: f64, m_eff: f64, vn: f64) -> (f64, f64) {
    let (f, hz) = jkr_force(0.75 * law.kn, law.jkr_w, r_eff, delta);
    let c = super::hertz::damping(law, sq, m_eff);
    ((hz - c * vn).max(0.0), hz - f)
}
