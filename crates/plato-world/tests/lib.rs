//! Integration tests of plato-world.

mod canyon;
mod config;
mod coverage;
mod distance;
mod forest;
mod limits;
mod open_geometry;
mod pictures;
mod proprioception;
mod rays;
mod reference;
mod sensors;
mod strategies;
mod streaming;
