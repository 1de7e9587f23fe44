//! Criterion benches of plato-policy (filled in by its issue).
fn main() {}
