//! Force-overlap paths of the history-dependent normal laws.
use grainflow_core::config::{NormalKind, RollingKind, TangentialKind, TwistingKind};
use grainflow_core::contact::{evaluate, PairLaw};

fn hysteretic(k1: f64, k2: f64, kc: f64) -> PairLaw {
    PairLaw {
        normal: NormalKind::Hysteretic,
        kn: k1,
        cn_abs: 0.0,
        cn_rel: 0.0,
        tangential: TangentialKind::None,
        kt: 0.0,
        ct: 0.0,
        mu: 0.0,
        kk: 0.0,
        k2,
        kc,
        adh: 0.0,
        coh: 0.0,
        rolling: RollingKind::None,
        mu_r: 0.0,
        k_r: 0.0,
        twisting: TwistingKind::None,
        mu_tw: 0.0,
        k_tw: 0.0,
        cap_gc: 0.0,
        cap_v: 0.0,
        cap_rupt: 0.0,
        ham: 0.0,
        vdw_smin: 0.0,
        vdw_cut: 0.0,
        jkr_w: 0.0,
        frac_c: 0.0,
    }
}

fn force(law: &PairLaw, delta: f64, hist: &mut [f64; 4]) -> f64 {
    let n = [1.0, 0.0, 0.0];
    evaluate(law, delta, n, [0.0; 3], 1.0, 1.0, hist, 0.0, 0.0).fn_mag
}

/// Luding (2008), Granular Matter 10:235: loading on k1, unloading on k2 from
/// delta0 = (1 - k1/k2) delta_max, adhesive branch -kc delta, reloading on k2 up to k1.
#[test]
fn issue_3_hysteretic_force_follows_loading_unloading_and_adhesive_branches() {
    let (k1, k2, kc) = (1.0e5, 5.0e5, 0.5e5);
    let law = hysteretic(k1, k2, kc);
    let mut h = [0.0; 4];
    // loading
    for &d in &[1e-6, 5e-6, 1e-5] {
        assert!((force(&law, d, &mut h) - k1 * d).abs() < 1e-9);
    }
    let d0 = (1.0 - k1 / k2) * 1e-5;
    // unloading on k2
    let d = 9e-6;
    assert!((force(&law, d, &mut h) - k2 * (d - d0)).abs() < 1e-9);
    // reloading below delta_max stays on k2
    let d = 9.5e-6;
    assert!((force(&law, d, &mut h) - k2 * (d - d0)).abs() < 1e-9);
    // down to the adhesive limit: k2 (d - d0) = -kc d  at d = k2 d0 / (k2 + kc)
    let d_adh = k2 * d0 / (k2 + kc);
    let d = 0.5 * d_adh;
    assert!((force(&law, d, &mut h) + kc * d).abs() < 1e-9);
    // past the maximum again: back on k1
    let mut h2 = h;
    assert!((force(&law, 2e-5, &mut h2) - k1 * 2e-5).abs() < 1e-9);
}

/// The L1 scheme is exact for f(t) = t: D^alpha t = t^(1-alpha) / Gamma(2 - alpha).
#[test]
fn issue_3_fractional_l1_scheme_is_exact_for_a_linear_overlap() {
    use grainflow_core::contact::{fractional_derivative, gamma_fn, l1_weights};
    assert!((gamma_fn(1.5) - std::f64::consts::PI.sqrt() / 2.0).abs() < 1e-13);
    assert!((gamma_fn(2.0) - 1.0).abs() < 1e-13);
    for &alpha in &[0.103, 0.5, 0.9, 1.0] {
        let dt = 1e-3;
        let (b, scale) = l1_weights(alpha, dt, 10_000);
        let past: Vec<f64> = (0..500).map(|k| k as f64 * dt).collect();
        let t = 500.0 * dt;
        let d = fractional_derivative(&b, scale, &past, t);
        let exact = t.powf(1.0 - alpha) / gamma_fn(2.0 - alpha);
        assert!(
            (d - exact).abs() < 1e-10 * exact,
            "alpha {alpha}: {d} vs {exact}"
        );
    }
}

/// The pair pass rotates the tangential history from the branch vector `dx` and `r2`
/// (`spring::rotate_dx`), the walls from the unit normal (`spring::rotate`): the same
/// rotation to rounding, into the tangent plane and keeping the length, also for a
/// history nearly along the normal (the fallback branch) and for none at all.
#[test]
fn history_rotation_from_dx_matches_the_rotation_about_the_normal() {
    use grainflow_core::contact::tangential::spring::{rotate, rotate_dx};
    let mut s: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut uni = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let norm = |a: [f64; 3]| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let mut worst: f64 = 0.0;
    for case in 0..20_000 {
        let r = 1e-3 * (0.5 + uni().abs());
        let mut dx = [uni(), uni(), uni()];
        let l = norm(dx);
        dx = dx.map(|c| c * r / l);
        let r2 = dot(dx, dx);
        let n = dx.map(|c| c / r2.sqrt());
        // a tangential history with a normal part: small (a step's rotation), large,
        // or nearly all normal (every 10th case)
        let tilt = match case % 10 {
            0 => 1e3,
            1..=4 => 1e-6,
            _ => 0.3,
        };
        let mut h = [uni(), uni(), uni()];
        let hn = dot(h, n);
        h = [0, 1, 2].map(|a| 1e-6 * (h[a] - hn * n[a] + tilt * n[a] * uni().abs()));
        let a = rotate(h, n);
        let b = rotate_dx(h, dx, r2);
        let scale = norm(h);
        let d = norm([a[0] - b[0], a[1] - b[1], a[2] - b[2]]) / scale;
        worst = worst.max(d);
        // the result lies in the tangent plane and keeps |h| (to rounding, or to the
        // accuracy of the near-normal direction in the fallback)
        assert!(dot(b, n).abs() <= 1e-9 * scale, "case {case}: not tangent");
        assert!(
            (norm(b) - scale).abs() <= 1e-9 * scale,
            "case {case}: length changed"
        );
    }
    assert!(worst < 1e-9, "largest relative difference {worst:e}");
    // no history: unchanged
    assert_eq!(rotate_dx([0.0; 3], [1e-3, 0.0, 0.0], 1e-6), [0.0; 3]);
}
