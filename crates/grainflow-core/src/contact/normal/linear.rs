//! Linear spring-dashpot (seed 000; Cundall & Strack 1979): F = k delta - c v_n, not
//! clamped (the textbook law: contact time pi/sqrt(k/m* - (c/2m*)^2), restitution
//! exp(-c t_c / 2m*)). c from a restitution coefficient is exact:
//! c = 2 eta_hat sqrt(k m*), eta_hat = -ln e / sqrt(pi^2 + ln^2 e). Docs: docs/laws/linear.md.
use crate::contact::PairLaw;

/// Linear spring-dashpot: the relative damping 2 eta_hat for restitution e, exact:
/// c = 2 eta_hat sqrt(k m*), eta_hat = -ln e / sqrt(pi^2 + ln^2 e).
pub fn linear_damping_ratio(e: f64) -> f64 {
    let l = e.ln();
    2.0 * (-l) / (std::f64::consts::PI.powi(2) + l * l).sqrt()
}

/// Normal force (positive = repulsive).
#[inline(always)]
pub fn force(law: &PairLaw, delta: f64, m_eff: f64, vn: f64) -> f64 {
    let c = law.cn_abs + law.cn_rel * (m_eff * law.kn).sqrt();
    law.kn * delta - c * vn
}
