//! The tangential spring with history and Coulomb limit shared by the linear_history
//! (Cundall & Strack 1979, seed 000 model II) and Mindlin laws (and the rolling spring):
//! the stored displacement xi is rotated into the current tangent plane keeping its
//! length ([`rotate`] about the normal, or [`rotate_dx`] from the branch vector; the
//! caller rotates), incremented by v_t dt, F_t = -k_t xi - c_t v_t, and when
//! |F_t| > mu F_n the force is capped and xi reset to -(F_t + c_t v_t)/k_t.
use crate::vec3::*;

/// The stored displacement `h` rotated into the tangent plane of the unit normal `n`,
/// keeping its length.
#[inline(always)]
pub fn rotate(h: V3, n: V3) -> V3 {
    let hn = dot(h, n);
    if hn == 0.0 {
        return h;
    }
    rescale(sub(h, scale(n, hn)), norm2(h))
}

/// `xi` scaled to the length `sqrt(h2)` (unchanged when it is zero).
#[inline(always)]
fn rescale(xi: V3, h2: f64) -> V3 {
    let x2 = norm2(xi);
    if x2 > 0.0 {
        scale(xi, (h2 / x2).sqrt())
    } else {
        xi
    }
}

/// [`rotate`] for a pair, from the unnormalised branch vector `dx` (`r2 = |dx|^2`)
/// instead of the unit normal: the same rotation, `xi = h - dx (h . dx)/r2` scaled by
/// `sqrt(h^2 r2 / (h^2 r2 - (h . dx)^2))`. It needs neither `sqrt(r2)` nor the
/// normal, so the contact's chain of divisions and square roots is half as long
/// (the results differ from [`rotate`] by rounding only). A history nearly along the
/// normal (where the difference would lose digits) takes [`rotate`]'s formula.
#[inline(always)]
pub fn rotate_dx(h: V3, dx: V3, r2: f64) -> V3 {
    let hd = dot(h, dx);
    if hd == 0.0 {
        return h;
    }
    let h2 = norm2(h);
    let xi = sub(h, scale(dx, hd / r2));
    let a = h2 * r2;
    let den = a - hd * hd;
    if den > 1.0e-6 * a {
        scale(xi, (a / den).sqrt())
    } else {
        rescale(xi, h2)
    }
}

/// Tangential force on i from `xi`, the stored displacement `hist[0..3]` already
/// rotated into the tangent plane; stores the new displacement in `hist[0..3]`.
#[inline(always)]
pub fn force(kt: f64, ct: f64, xi: V3, vt: V3, fcap: f64, hist: &mut Hist, dt: f64) -> V3 {
    let mut xi = add(xi, scale(vt, dt));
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
