//! Walls: infinite planes, fixed or moving (constant velocity, sinusoidal oscillation).
use crate::config::MotionConfig;
use crate::vec3::*;
use serde::{Deserialize, Serialize};

/// Motion law of a wall.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub enum Motion {
    /// Does not move.
    Fixed,
    /// x(t) = x0 + v t.
    Velocity(V3),
    /// x(t) = x0 + A sin(2 pi f t).
    Oscillation {
        /// Amplitude (m).
        amplitude: V3,
        /// Frequency (Hz).
        frequency: f64,
    },
}

impl From<&MotionConfig> for Motion {
    fn from(m: &MotionConfig) -> Self {
        match m {
            MotionConfig::Fixed => Motion::Fixed,
            MotionConfig::Velocity { velocity } => Motion::Velocity(*velocity),
            MotionConfig::Oscillation {
                amplitude,
                frequency,
            } => Motion::Oscillation {
                amplitude: *amplitude,
                frequency: *frequency,
            },
        }
    }
}

/// An infinite plane; particles live on the side its normal points to.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PlaneWall {
    /// Point on the plane at t = 0.
    pub point0: V3,
    /// Unit normal.
    pub normal: V3,
    /// Material index.
    pub material: u32,
    /// Motion law.
    pub motion: Motion,
    /// Current point on the plane.
    pub point: V3,
    /// Current velocity.
    pub velocity: V3,
    /// Force exerted by the particles on the wall in the last evaluation (N).
    pub force: V3,
}

impl PlaneWall {
    /// Build a wall; `normal` must be non-zero (it is normalised).
    pub fn new(point: V3, normal: V3, material: u32, motion: Motion) -> Self {
        let nn = norm(normal);
        let mut w = PlaneWall {
            point0: point,
            normal: scale(normal, 1.0 / nn),
            material,
            motion,
            point,
            velocity: [0.0; 3],
            force: [0.0; 3],
        };
        w.set_time(0.0);
        w
    }

    /// Place the wall at time t.
    pub fn set_time(&mut self, t: f64) {
        match self.motion {
            Motion::Fixed => {
                self.point = self.point0;
                self.velocity = [0.0; 3];
            }
            Motion::Velocity(v) => {
                self.point = add(self.point0, scale(v, t));
                self.velocity = v;
            }
            Motion::Oscillation {
                amplitude,
                frequency,
            } => {
                let w = 2.0 * std::f64::consts::PI * frequency;
                self.point = add(self.point0, scale(amplitude, (w * t).sin()));
                self.velocity = scale(amplitude, w * (w * t).cos());
            }
        }
    }

    /// Largest speed the wall reaches.
    pub fn max_speed(&self) -> f64 {
        match self.motion {
            Motion::Fixed => 0.0,
            Motion::Velocity(v) => norm(v),
            Motion::Oscillation {
                amplitude,
                frequency,
            } => norm(amplitude) * 2.0 * std::f64::consts::PI * frequency,
        }
    }

    /// Signed distance of x from the plane along the normal.
    #[inline(always)]
    pub fn distance(&self, x: V3) -> f64 {
        dot(sub(x, self.point), self.normal)
    }
}
