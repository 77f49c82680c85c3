//! DMT adhesive contact (Derjaguin, Muller & Toporov 1975, J. Colloid Interface Sci.
//! 53:314): the Hertz force minus the pull-off force 4 pi gamma R*, acting while in
//! contact (as LAMMPS pair granular dmt). Docs: docs/laws/dmt.md.
use crate::contact::PairLaw;

/// (repulsive Hertz part with damping, adhesive part 4 pi gamma R*).
#[inline(always)]
pub fn force(law: &PairLaw, delta: f64, sq: f64, r_eff: f64, m_eff: f64, vn: f64) -> (f64, f64) {
    (
        super::hertz::force(law, delta, sq, m_eff, vn),
        law.adh * r_eff,
    )
}
