//! Ball-in-a-cup (§4.1.2, §4.4, §4.5): the physics, the WAM, the tasks and
//! the hand-designed demonstration.

pub mod arm_drive;
mod arm_pair;
pub mod demo;
pub mod dynamics;
pub mod joint_control;
mod lane_sincos;
mod lanes;
pub mod operational_space;
pub mod physics;
#[cfg(test)]
mod reference;
mod spatial;
pub mod task;
pub mod wam;

pub use task::{BallInCup, Tracking, UnknownTracking, Variant, ALPHA_COUPLING, ALPHA_JOINT};
