//! Criterion benches of plato-world (filled in by its issue).
fn main() {}
