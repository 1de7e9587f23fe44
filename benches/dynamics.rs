//! Criterion benches of plato-dynamics (filled in by its issue).
fn main() {}
