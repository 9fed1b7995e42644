//! The `mbd` command.
fn main() {}
