//! The simulated tasks of the thesis, each named by a [`TaskId`].

pub mod ball_in_cup;
pub mod reach;
pub mod swing_up;

use crate::task::Task;

/// Which task: the identity every tool selects tasks by (`--task NAME` on
/// the command line, `task` in a checkpoint), so a task's name is spelled in
/// one place, [`TaskId::name`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TaskId {
    /// Point-to-point movement with minimum squared acceleration (§4.2, eq. 4.14).
    Reach,
    /// The same through a via point (§4.2, eq. 4.15).
    ViaPoint,
    /// Pendulum swing-up under a torque limit (§4.3).
    SwingUp,
    /// Ball-in-a-cup with the cup moved by Cartesian primitives (§4.5).
    BallInCup,
    /// Ball-in-a-cup on the seven joints of a Barrett WAM (§4.4).
    BallInCupJoint,
}

impl TaskId {
    /// Every task, in the order `host-trainer tasks` lists them.
    pub const ALL: [TaskId; 5] = [
        TaskId::Reach,
        TaskId::ViaPoint,
        TaskId::SwingUp,
        TaskId::BallInCup,
        TaskId::BallInCupJoint,
    ];

    /// The name users select the task by.
    pub const fn name(self) -> &'static str {
        match self {
            TaskId::Reach => "reach",
            TaskId::ViaPoint => "via-point",
            TaskId::SwingUp => "swing-up",
            TaskId::BallInCup => "ball-in-cup",
            TaskId::BallInCupJoint => "ball-in-cup-joint",
        }
    }

    /// The task called `name`, if there is one.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|id| id.name() == name)
    }

    /// Whether this is one of the ball-in-a-cup tasks (which report a miss
    /// distance and take a reward scaling `α`).
    pub const fn is_ball_in_cup(self) -> bool {
        matches!(self, TaskId::BallInCup | TaskId::BallInCupJoint)
    }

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

impl core::fmt::Display for TaskId {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// A task name that is none of [`TaskId::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown task `{0}`; `host-trainer tasks` lists them")]
pub struct UnknownTask(pub String);

impl core::str::FromStr for TaskId {
    type Err = UnknownTask;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::from_name(s).ok_or_else(|| UnknownTask(s.to_string()))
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
}
