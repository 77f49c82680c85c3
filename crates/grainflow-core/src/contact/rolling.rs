//! Rolling resistance (Ai et al. 2011, Powder Technol. 206:269: model A constant
//! directional torque, model C elastic-plastic spring without dashpot) and twisting
//! resistance (elastic-plastic spring about the normal). Couples act on i and, opposite,
//! on j. Docs: docs/laws/rolling.md, docs/laws/twisting.md.
use crate::config::{RollingKind, TwistingKind};
use crate::contact::PairLaw;
use crate::vec3::*;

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
            // the tangential spring's algorithm on the rolling angle: rotated into the
            // tangent plane keeping its length, advanced by w_roll dt, capped at
            // mu_r R* F_n (no damping)
            let cap = law.mu_r * r_eff * f;
            let xi = super::tangential::spring::rotate(hist_t(h), n);
            m = super::tangential::spring::force(law.k_r, 0.0, xi, w_roll, cap, h, dt);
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
