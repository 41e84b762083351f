//! The `hoapimit` binary.
fn main() {}
