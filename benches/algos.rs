//! Criterion benches of plato-algos (filled in by its issue).
fn main() {}
