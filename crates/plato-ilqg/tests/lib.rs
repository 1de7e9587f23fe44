//! Integration tests of plato-ilqg (one binary; modules below).
#![allow(clippy::needless_range_loop)] // tests index several parallel arrays by knot

mod boxqp;
mod config;
mod controller;
mod expansions;
mod kl;
mod lqr;
mod mpc;
mod pendulum;
mod quadrotor;
mod strategies;
mod systems;
