//! Integration tests of plato-algos (one test binary; modules per topic).

mod common;
mod config;
mod cost;
mod diagnostics;
mod instrumented;
mod lambda;
mod learning;
mod observation;
#[cfg(feature = "replay")]
mod replay;
mod strategies;
mod switch;
