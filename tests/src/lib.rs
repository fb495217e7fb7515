//! End-to-end scenarios across the crates live in `tests/tests/`; this library is empty.
