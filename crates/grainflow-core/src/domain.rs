//! The simulation box: bounds, periodicity per axis, minimum image and wrapping.
use crate::vec3::V3;
use serde::{Deserialize, Serialize};

/// An axis-aligned box, periodic along chosen axes.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Domain {
    /// Lower corner.
    pub lo: V3,
    /// Upper corner.
    pub hi: V3,
    /// Periodicity per axis.
    pub periodic: [bool; 3],
    /// Box lengths.
    pub len: V3,
    /// Half length on periodic axes, infinity elsewhere (minimum image by comparison).
    half_p: V3,
}

impl Domain {
    /// Build a box.
    pub fn new(lo: V3, hi: V3, periodic: [bool; 3]) -> Self {
        let len = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        let mut half = [f64::INFINITY; 3];
        for a in 0..3 {
            if periodic[a] {
                half[a] = 0.5 * len[a];
            }
        }
        Domain {
            lo,
            hi,
            periodic,
            len,
            half_p: half,
        }
    }

    /// Minimum-image displacement a - b, for wrapped positions (|a - b| < L per axis).
    #[inline(always)]
    pub fn delta(&self, a: V3, b: V3) -> V3 {
        let mut d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        for k in 0..3 {
            if d[k] > self.half_p[k] {
                d[k] -= self.len[k];
            } else if d[k] < -self.half_p[k] {
                d[k] += self.len[k];
            }
        }
        d
    }

    /// Wrap a position into the box along periodic axes, updating the image counter.
    #[inline(always)]
    pub fn wrap(&self, x: &mut V3, image: &mut [i32; 3]) {
        for k in 0..3 {
            if self.periodic[k] && (x[k] < self.lo[k] || x[k] >= self.hi[k]) {
                let s = ((x[k] - self.lo[k]) / self.len[k]).floor();
                x[k] -= s * self.len[k];
                image[k] += s as i32;
                // rounding can land exactly on hi
                if x[k] >= self.hi[k] {
                    x[k] -= self.len[k];
                    image[k] += 1;
                }
                if x[k] < self.lo[k] {
                    x[k] = self.lo[k];
                }
            }
        }
    }

    /// Volume (3D) or area (2D) of the box.
    pub fn volume(&self, dimension: u32) -> f64 {
        if dimension == 2 {
            self.len[0] * self.len[1]
        } else {
            self.len[0] * self.len[1] * self.len[2]
        }
    }
}
