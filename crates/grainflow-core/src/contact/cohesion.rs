//! Attraction beyond and at contact: capillary bridges (Rabinovich et al. 2005,
//! Langmuir 21:10992; rupture at (1 + theta/2) V^(1/3), Lian et al. 1993, J. Colloid
//! Interface Sci. 161:138) and van der Waals (Hamaker 1937). The constant cohesive force
//! is `PairLaw::coh`, subtracted in [`crate::contact::evaluate_k`]. Docs:
//! docs/laws/capillary.md, docs/laws/van_der_waals.md, docs/laws/cohesion.md.
use crate::contact::PairLaw;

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
