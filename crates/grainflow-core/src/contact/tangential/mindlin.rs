//! Mindlin no-slip tangential stiffness (Mindlin 1949) with history and Coulomb limit:
//! k_t = k_t0 sqrt(R* delta) (k_t0 = 8 G* by default, or the LAMMPS kt), damping
//! gamma_t m* sqrt(R* delta); equals the tangential part of LAMMPS gran/hertz/history.
//! Docs: docs/laws/mindlin.md.
use crate::contact::PairLaw;
use crate::vec3::*;

/// Tangential force on i (`sq` = sqrt(R* delta); `xi`: the history rotated into the
/// tangent plane, see [`super::spring::force`]).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn force(
    law: &PairLaw,
    sq: f64,
    m_eff: f64,
    xi: V3,
    vt: V3,
    fcap: f64,
    hist: &mut Hist,
    dt: f64,
) -> V3 {
    super::spring::force(law.kt * sq, law.ct * m_eff * sq, xi, vt, fcap, hist, dt)
}
