//! Empty: `syn` is a build dependency only so that the proc-macros' `syn`
//! resolves with the workspace build's features (see `Cargo.toml`).

fn main() {}
