//! Kinetic friction, seed 000 model I: F_t = -min(c_t |v_t|, mu F_n) v_t/|v_t|, active
//! only while the contact slides. Docs: docs/laws/kinetic.md.
use crate::contact::PairLaw;
use crate::vec3::*;

/// Tangential force on i for the tangential relative velocity `vt` and Coulomb cap.
#[inline(always)]
pub fn force(law: &PairLaw, vt: V3, fcap: f64) -> V3 {
    let vt_mag = norm(vt);
    if vt_mag > 0.0 {
        let f = (law.ct * vt_mag).min(fcap);
        scale(vt, -f / vt_mag)
    } else {
        [0.0; 3]
    }
}
