//! Ball-in-a-cup (§4.1.2, §4.4, §4.5).

pub mod physics;
