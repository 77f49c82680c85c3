//! grainflow-core: the engines of grainflow, in pure Rust (no Python).
//!
//! The soft-sphere engine ([`sim::Engine`]) integrates spheres (3D) or discs (2D)
//! interacting through composed contact laws ([`contact`]) in a box with periodicity
//! per axis ([`domain`]), with plane walls ([`wall`]), gravity and background damping.
//! Neighbours come from a cell grid and a Verlet list with a skin ([`neighbor`]).
//! A run is bit-for-bit independent of the number of threads and restartable bit for
//! bit from a checkpoint ([`checkpoint`]).
#![warn(missing_docs)]
// Component loops over x, y, z read best as index loops in numeric code.
#![allow(clippy::needless_range_loop)]

pub mod checkpoint;
pub mod config;
pub mod contact;
pub mod domain;
pub mod error;
#[cfg(target_arch = "x86_64")]
mod gather_lanes;
pub mod mem;
pub mod neighbor;
pub mod observe;
#[cfg(target_arch = "x86_64")]
mod pair_lanes;
#[cfg(target_arch = "x86_64")]
mod pair_lanes4;
pub mod pool;
pub mod sim;
pub mod state;
pub mod text;
pub mod vec3;
pub mod wall;
pub mod wall_contacts;

pub use config::EngineConfig;
pub use error::{Error, Result};
pub use sim::Engine;
