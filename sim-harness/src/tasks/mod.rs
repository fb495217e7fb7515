//! The simulated tasks of the thesis, selectable by name.

pub mod ball_in_cup;
pub mod reach;
pub mod swing_up;

use crate::task::Task;

/// Names of every task, in the order `host-trainer tasks` lists them.
pub const NAMES: &[&str] = &[
    "reach",
    "via-point",
    "swing-up",
    "ball-in-cup",
    "ball-in-cup-joint",
];

/// The task called `name`.
pub fn by_name(name: &str) -> Option<Box<dyn Task>> {
    match name {
        "reach" => Some(Box::new(reach::Benchmark::reach())),
        "via-point" => Some(Box::new(reach::Benchmark::via_point())),
        "swing-up" => Some(Box::new(swing_up::SwingUp::new())),
        "ball-in-cup" => Some(Box::new(ball_in_cup::BallInCup::cartesian())),
        "ball-in-cup-joint" => Some(Box::new(ball_in_cup::BallInCup::joint())),
        _ => None,
    }
}
