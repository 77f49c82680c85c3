//! Normal force laws, one file each.
pub mod dmt;
pub mod fractional;
pub mod hertz;
pub mod hysteretic;
pub mod jkr;
pub mod kuwabara_kono;
pub mod linear;
