//! Small fixed-size vector helpers on `[f64; 3]`.

/// A 3-vector (2D runs keep z = 0).
pub type V3 = [f64; 3];

/// a + b
#[inline(always)]
pub fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
/// a - b
#[inline(always)]
pub fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
/// s * a
#[inline(always)]
pub fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
/// a . b
#[inline(always)]
pub fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
/// a x b
#[inline(always)]
pub fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
/// |a|^2
#[inline(always)]
pub fn norm2(a: V3) -> f64 {
    dot(a, a)
}
/// |a|
#[inline(always)]
pub fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}
/// True when every component is finite.
#[inline(always)]
pub fn finite(a: V3) -> bool {
    a[0].is_finite() && a[1].is_finite() && a[2].is_finite()
}

/// Per-contact history: `[0..3]` tangential spring displacement (flips sign when i and j
/// swap), `[3]` a normal-law scalar (largest overlap of the hysteretic law; no flip).
pub type Hist = [f64; 4];

/// The tangential part of a history.
#[inline(always)]
pub fn hist_t(h: &Hist) -> V3 {
    [h[0], h[1], h[2]]
}
