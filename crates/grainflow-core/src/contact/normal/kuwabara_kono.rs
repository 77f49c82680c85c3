//! Kuwabara-Kono viscoelastic Hertz law (Kuwabara & Kono 1987, Jpn. J. Appl. Phys.
//! 26:1230; Brilliantov et al. 1996, Phys. Rev. E 53:5382):
//! F = k_h sqrt(R* delta) delta - (3/2) A k_h sqrt(R* delta) v_n, clamped at F >= 0;
//! restitution falls with the impact speed, 1 - e ~ v^(1/5). Docs: docs/laws/kuwabara_kono.md.
use crate::contact::PairLaw;

/// Repulsive normal force; `law.kk` holds (3/2) A k_h.
#[inline(always)]
pub fn force(law: &PairLaw, delta: f64, sq: f64, vn: f64) -> f64 {
    (law.kn * sq * delta - law.kk * sq * vn).max(0.0)
}
