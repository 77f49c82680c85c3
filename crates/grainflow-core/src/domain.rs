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
    /// 1 / length on periodic axes, 0 elsewhere (branch-free minimum image).
    inv_len_p: V3,
}

impl Domain {
    /// Build a box.
    pub fn new(lo: V3, hi: V3, periodic: [bool; 3]) -> Self {
        let len = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        let mut inv = [0.0; 3];
        for a in 0..3 {
            if periodic[a] {
                inv[a] = 1.0 / len[a];
            }
        }
        Domain { lo, hi, periodic, len, inv_len_p: inv }
    }

    /// Minimum-image displacement a - b.
    #[inline(always)]
    pub fn delta(&self, a: V3, b: V3) -> V3 {
        let mut d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        for k in 0..3 {
            d[k] -= self.len[k] * (d[k] * self.inv_len_p[k]).round();
        }
        d
    }

    /// Wrap a position into the box along periodic axes, updating the image counter.
    #[inline(always)]
    pub fn wrap(&self, x: &mut V3, image: &mut [i32; 3]) {
        for k in 0..3 {
            if self.periodic[k] {
                let s = ((x[k] - self.lo[k]) * self.inv_len_p[k]).floor();
                if s != 0.0 {
                    x[k] -= s * self.len[k];
                    // Guard against x == hi after rounding.
                    if x[k] >= self.hi[k] {
                        x[k] -= self.len[k];
                        image[k] += 1;
                    }
                    image[k] += s as i32;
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
