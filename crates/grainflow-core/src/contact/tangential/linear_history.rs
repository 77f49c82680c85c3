//! Linear tangential spring with history and Coulomb limit (Cundall & Strack 1979, seed
//! 000 model II): k_t constant (N/m, default 2/7 k), c_t (kg/s). Docs:
//! docs/laws/linear_history.md.
use crate::contact::PairLaw;
use crate::vec3::*;

/// Tangential force on i (`xi`: the history rotated into the tangent plane, see
/// [`super::spring::force`]).
#[inline(always)]
pub fn force(law: &PairLaw, xi: V3, vt: V3, fcap: f64, hist: &mut Hist, dt: f64) -> V3 {
    super::spring::force(law.kt, law.ct, xi, vt, fcap, hist, dt)
}
