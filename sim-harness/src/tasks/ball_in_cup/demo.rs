//! The hand-designed ball-in-a-cup swing.

/// Duration of the Cartesian demonstration, s.
pub const CARTESIAN_DURATION: f64 = 1.6;
