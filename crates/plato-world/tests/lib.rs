//! Integration tests of plato-world.

mod canyon;
mod config;
mod distance;
mod forest;
mod limits;
mod pictures;
mod rays;
mod reference;
mod sensors;
mod strategies;
mod streaming;
