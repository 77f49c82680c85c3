//! The tangential spring with history and Coulomb limit shared by the linear_history
//! (Cundall & Strack 1979, seed 000 model II) and Mindlin laws: the stored displacement
//! xi is rotated into the current tangent plane keeping its length, incremented by
//! v_t dt, F_t = -k_t xi - c_t v_t, and when |F_t| > mu F_n the force is capped and xi
//! reset to -(F_t + c_t v_t)/k_t.
use crate::vec3::*;

/// Tangential force on i; updates the displacement in `hist[0..3]`.
#[inline(always)]
pub fn force(kt: f64, ct: f64, n: V3, vt: V3, fcap: f64, hist: &mut Hist, dt: f64) -> V3 {
    let h = hist_t(hist);
    let hn = dot(h, n);
    let mut xi = h;
    if hn != 0.0 {
        let h2 = norm2(h);
        xi = sub(h, scale(n, hn));
        let x2 = norm2(xi);
        if x2 > 0.0 {
            xi = scale(xi, (h2 / x2).sqrt());
        }
    }
    xi = add(xi, scale(vt, dt));
    let mut f = [
        -kt * xi[0] - ct * vt[0],
        -kt * xi[1] - ct * vt[1],
        -kt * xi[2] - ct * vt[2],
    ];
    let f2 = norm2(f);
    if f2 > fcap * fcap {
        let s = if f2 > 0.0 { fcap / f2.sqrt() } else { 0.0 };
        f = scale(f, s);
        xi = if kt > 0.0 {
            scale(add(f, scale(vt, ct)), -1.0 / kt)
        } else {
            [0.0; 3]
        };
    }
    hist[0] = xi[0];
    hist[1] = xi[1];
    hist[2] = xi[2];
    f
}
