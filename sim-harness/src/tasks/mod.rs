//! The simulated tasks of the thesis, each named by a [`TaskId`].

pub mod ball_in_cup;
pub mod reach;
pub mod swing_up;

use crate::task::Task;
pub use crate::task::{TaskId, UnknownTask};

impl TaskId {
    /// The task with its default constants.
    pub fn task(self) -> Box<dyn Task> {
        match self {
            TaskId::Reach => Box::new(reach::Benchmark::reach()),
            TaskId::ViaPoint => Box::new(reach::Benchmark::via_point()),
            TaskId::SwingUp => Box::new(swing_up::SwingUp::new()),
            TaskId::BallInCup => Box::new(ball_in_cup::BallInCup::cartesian()),
            TaskId::BallInCupJoint => Box::new(ball_in_cup::BallInCup::joint()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_match_the_tasks() {
        for id in TaskId::ALL {
            assert_eq!(id.name().parse::<TaskId>(), Ok(id));
            assert_eq!(id.task().info().id, id);
        }
        assert!("juggling".parse::<TaskId>().is_err());
    }

    #[test]
    fn every_task_layout_agrees_with_its_info() {
        use crate::tasks::ball_in_cup::{BallInCup, Tracking};
        let mut tasks: Vec<Box<dyn Task>> = TaskId::ALL.iter().map(|id| id.task()).collect();
        for tracking in [Tracking::Ideal, Tracking::Realistic] {
            tasks.push(Box::new(BallInCup::cartesian().with_tracking(tracking)));
            tasks.push(Box::new(BallInCup::joint().with_tracking(tracking)));
        }
        for task in &tasks {
            let (layout, info) = (task.layout(), task.info());
            assert_eq!(layout.id, info.id);
            assert_eq!(layout.dofs, info.dofs.len(), "{}", info.id);
            assert_eq!(layout.ext_dims, info.ext_dims, "{}", info.id);
            assert_eq!(layout.duration.to_bits(), info.duration.to_bits());
            assert_eq!(layout.kernels, info.kernels, "{}", info.id);
            assert_eq!(layout.reward_transform, info.reward_transform);
            assert_eq!(layout.ticks(), info.ticks());
        }
    }
}
