//! Criterion benches of plato-ilqg (filled in by its issue).
fn main() {}
