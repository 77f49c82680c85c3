//! Hysteretic linear-plastic law (Walton & Braun 1986, J. Rheol. 30:949; Luding 2008,
//! Granular Matter 10:235, with an adhesive branch): loading k1 delta, unloading and
//! reloading k2 (delta - delta0) with delta0 = (1 - k1/k2) delta_max, adhesive limit
//! -kc delta. Without adhesion e = sqrt(k1/k2). `hist[3]` stores delta_max.
//! Docs: docs/laws/hysteretic.md.
use crate::contact::PairLaw;
use crate::vec3::Hist;

/// (repulsive part, adhesive part), updating delta_max in `hist[3]`.
#[inline(always)]
pub fn force(law: &PairLaw, delta: f64, vn: f64, hist: &mut Hist) -> (f64, f64) {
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
