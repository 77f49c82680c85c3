//! Fractional viscoelastic normal law (seed 004, non-linear form):
//! F = k_h sqrt(R* delta) delta + c_f sqrt(delta) D^alpha delta, clamped at F >= 0,
//! with D^alpha the Caputo derivative of order alpha in (0, 1] of the overlap since the
//! contact began, evaluated by the L1 scheme over the contact's own stored overlaps
//! (truncated to a memory of L steps: the short-memory principle). Docs:
//! docs/laws/fractional.md.
use crate::contact::PairLaw;

/// Gamma function for x in (0, 3] (Lanczos approximation, g = 7, 9 terms; relative
/// error below 1e-13 there), for the fractional law's weights.
pub fn gamma_fn(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        return std::f64::consts::PI / ((std::f64::consts::PI * x).sin() * gamma_fn(1.0 - x));
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    (2.0 * std::f64::consts::PI).sqrt() * t.powf(x + 0.5) * (-t).exp() * a
}

/// L1-scheme weights of the Caputo derivative of order alpha with step dt:
/// D^alpha f(t_n) = scale * sum_k b_k (f_{n-k} - f_{n-k-1}), b_k = (k+1)^(1-alpha) - k^(1-alpha),
/// scale = dt^-alpha / Gamma(2 - alpha).
pub fn l1_weights(alpha: f64, dt: f64, memory: usize) -> (Vec<f64>, f64) {
    // b_0 = 1 for every alpha (0^(1-alpha) = 0; at alpha = 1 powf would give 0^0 = 1)
    let b = (0..memory)
        .map(|k| {
            if k == 0 {
                1.0
            } else {
                ((k + 1) as f64).powf(1.0 - alpha) - (k as f64).powf(1.0 - alpha)
            }
        })
        .collect();
    (b, dt.powf(-alpha) / gamma_fn(2.0 - alpha))
}

/// The Caputo derivative of the overlap at the current step from the contact's stored
/// overlaps `past` (oldest first, starting with 0 at contact onset) and `delta` now.
#[inline]
pub fn fractional_derivative(b: &[f64], scale: f64, past: &[f64], delta: f64) -> f64 {
    let n = past.len();
    if n == 0 {
        return scale * b.first().copied().unwrap_or(1.0) * delta; // onset: f_0 = 0
    }
    let m = n.min(b.len());
    let mut s = b[0] * (delta - past[n - 1]);
    for k in 1..m {
        s += b[k] * (past[n - k] - past[n - 1 - k]);
    }
    scale * s
}

/// Append the current overlap to a contact's history, keeping about `memory` entries.
#[inline]
pub fn fractional_push(past: &mut Vec<f64>, delta: f64, memory: usize) {
    if past.is_empty() {
        past.push(0.0);
    }
    past.push(delta);
    if past.len() > 2 * memory + 2 {
        let cut = past.len() - memory - 1;
        past.drain(..cut);
    }
}

/// Repulsive force given the Caputo derivative `d_alpha` of the overlap.
#[inline(always)]
pub fn force(law: &PairLaw, delta: f64, sq: f64, d_alpha: f64) -> f64 {
    (law.kn * sq * delta + law.frac_c * delta.sqrt() * d_alpha).max(0.0)
}
