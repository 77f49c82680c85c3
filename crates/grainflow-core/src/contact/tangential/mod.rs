//! Tangential force laws, one file each, and the spring with history they share.
pub mod kinetic;
pub mod linear_history;
pub mod mindlin;
pub mod spring;
