//! cg
fn main() {}
