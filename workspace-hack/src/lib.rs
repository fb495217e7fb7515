//! No code. A build of one host crate alone (`cargo build -p host-trainer`,
//! `cargo install --path host-trainer`, maturin's build of the Python
//! package) resolves its dependencies' features over that crate only, and
//! so compiles again crates that `cargo test --workspace` already compiled
//! with more features: about two minutes of a fresh clone's test command.
//! Depending on this crate gives them the workspace's features. Its
//! `Cargo.toml` says how the list was found and what it must not do.
