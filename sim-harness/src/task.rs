//! What a simulated task is: a plant the core drives, its reward, and what a
//! person needs to know about it.

use firmware_core::DesiredState;
use rand_chacha::ChaCha8Rng;

/// The control period, 2 ms (500 Hz): the core ticks and every plant steps once per `DT`.
pub const DT: f64 = 0.002;

/// The state of the perceived external object relative to the robot's
/// effector (for ball-in-a-cup: the ball relative to the cup), as the truth
/// the vision model samples.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExternalState {
    /// Position, first `ext_dims` entries used.
    pub position: [f64; 3],
    /// Velocity, first `ext_dims` entries used.
    pub velocity: [f64; 3],
}

/// How a rollout ended, beyond its rewards.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Outcome {
    /// Whether the task succeeded, for tasks that have a notion of success.
    pub success: Option<bool>,
    /// Horizontal distance from the cup's center when the ball crossed the
    /// rim plane downwards, in metres (ball-in-a-cup only; `None` if it never did).
    pub miss_distance: Option<f64>,
}

/// How the return is made positive for learners that need it (PoWER, RWR).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum RewardTransform {
    /// The per-step rewards are positive already.
    None,
    /// The return `R` of the thesis's equation is replaced by `exp(R)`.
    ExpOfReturn,
}

/// A parameter of a task, for listings.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskParameter {
    /// Name as in the thesis, e.g. `c1`.
    pub name: &'static str,
    /// Value with unit.
    pub value: String,
    /// Where the value comes from.
    pub source: &'static str,
}

/// What a task is, for people and for the runner.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskInfo {
    /// Which task.
    pub id: TaskId,
    /// One line on what the task is.
    pub summary: &'static str,
    /// Section of the thesis.
    pub section: &'static str,
    /// Names of the commanded degrees of freedom.
    pub dofs: Vec<String>,
    /// Dimensions of the perceived external variable (0 when the task has none).
    pub ext_dims: usize,
    /// Rollout duration in seconds.
    pub duration: f64,
    /// Shape kernels per dof of the task's primitive.
    pub kernels: u16,
    /// How the return is made positive.
    pub reward_transform: RewardTransform,
    /// The task's constants.
    pub parameters: Vec<TaskParameter>,
}

impl TaskInfo {
    /// The info of a task of `layout`, its dofs called `dofs`.
    pub fn new(
        layout: TaskLayout,
        summary: &'static str,
        section: &'static str,
        dofs: Vec<String>,
        parameters: Vec<TaskParameter>,
    ) -> Self {
        debug_assert_eq!(dofs.len(), layout.dofs, "{:?}", layout.id);
        let TaskLayout {
            id,
            dofs: _,
            ext_dims,
            duration,
            kernels,
            reward_transform,
        } = layout;
        Self {
            id,
            summary,
            section,
            dofs,
            ext_dims,
            duration,
            kernels,
            reward_transform,
            parameters,
        }
    }

    /// Name as selected by `--task`.
    pub const fn name(&self) -> &'static str {
        self.id.name()
    }

    /// Control ticks of one rollout: the start and one per [`DT`] of the
    /// duration.
    pub fn ticks(&self) -> usize {
        ticks_for(self.duration, DT)
    }
}

/// Control ticks that cover `duration` seconds at period `dt`, the start
/// included: `round(duration / dt) + 1`. The one place this count is made.
pub fn ticks_for(duration: f64, dt: f64) -> usize {
    (duration / dt).round() as usize + 1
}

/// What a rollout needs to know of a task, without the strings of
/// [`TaskInfo`]: asked once per rollout, so it costs nothing to make.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskLayout {
    /// Which task.
    pub id: TaskId,
    /// Commanded degrees of freedom.
    pub dofs: usize,
    /// Dimensions of the perceived external variable (0 when the task has none).
    pub ext_dims: usize,
    /// Rollout duration in seconds.
    pub duration: f64,
    /// Shape kernels per dof of the task's primitive.
    pub kernels: u16,
    /// How the return is made positive.
    pub reward_transform: RewardTransform,
}

impl TaskLayout {
    /// Control ticks of one rollout (see [`ticks_for`]).
    pub fn ticks(&self) -> usize {
        ticks_for(self.duration, DT)
    }
}

/// A simulated task.
pub trait Task: Send + Sync {
    /// What a rollout needs to know of the task; [`Task::info`] agrees with it.
    fn layout(&self) -> TaskLayout;

    /// What the task is, for people.
    fn info(&self) -> TaskInfo;

    /// A fresh plant for one rollout, its initial state perturbed with `rng`
    /// at `perturbation_scale` times the task's nominal perturbation (0 for
    /// the nominal initial state).
    fn plant(&self, rng: &mut ChaCha8Rng, perturbation_scale: f64) -> Box<dyn Plant>;

    /// [`Task::plant`] in `slot`: the same plant, drawn the same way, written
    /// over the one the slot holds when that is of the task's kind (every
    /// task here), so a loop of rollouts does not allocate one each.
    fn plant_in<'s>(
        &self,
        rng: &mut ChaCha8Rng,
        perturbation_scale: f64,
        slot: &'s mut Option<Box<dyn Plant>>,
    ) -> &'s mut dyn Plant {
        slot.insert(self.plant(rng, perturbation_scale)).as_mut()
    }

    /// Whether two of this task's plants step together
    /// ([`Plant::with_pair`]), so that running rollouts two at a time
    /// (`rollout_pair_cached_into`) saves time; the default does not.
    fn pairs_rollouts(&self) -> bool {
        false
    }
}

/// `fresh` in `slot`, in the box it holds if that holds a plant of the same
/// kind, for [`Task::plant_in`].
pub(crate) fn plant_in_place<P: Plant + 'static>(
    slot: &mut Option<Box<dyn Plant>>,
    fresh: P,
) -> &mut dyn Plant {
    let reusable = slot.as_mut().is_some_and(|old| old.as_any_mut().is::<P>());
    if !reusable {
        return slot.insert(Box::new(fresh)).as_mut();
    }
    match slot {
        Some(old) => {
            if let Some(same) = old.as_any_mut().downcast_mut::<P>() {
                *same = fresh;
            }
            old.as_mut()
        }
        None => slot.insert(Box::new(fresh)).as_mut(),
    }
}

/// One rollout's plant: the physics and the reward, stepped once per control tick.
pub trait Plant {
    /// Places the plant at the start of the movement: `start` is the policy's
    /// initial desired state (its start positions, at rest), one per dof.
    fn begin(&mut self, start: &[DesiredState]);

    /// The true external state now, for the vision model (`None` for tasks without one).
    fn external(&self) -> Option<ExternalState>;

    /// Applies the core's `command` (one entry per dof) over one step of `dt`
    /// seconds by semi-implicit Euler, and returns the reward of this step.
    /// `tick` counts from 0.
    fn step(&mut self, command: &[DesiredState], dt: f64, tick: usize) -> f64;

    /// [`Plant::step`] over a whole movement whose commands are known before
    /// it starts (an uncoupled policy's): `commands` holds a row of `dofs`
    /// per tick from tick 0, and each step's reward is pushed onto
    /// `rewards`. The same as stepping row by row, which the default does;
    /// a plant may run it as one loop that keeps its state in registers.
    /// Returns the pushed rewards' sum, added in tick order from `−0.0`
    /// (the bits of `Iterator::sum`): a chain of additions that costs
    /// nothing beside the steps, and a whole pass over the rewards after.
    fn step_all(
        &mut self,
        commands: &[DesiredState],
        dofs: usize,
        dt: f64,
        rewards: &mut Vec<f64>,
    ) -> f64 {
        let mut total = -0.0;
        for (tick, row) in commands.chunks_exact(dofs.max(1)).enumerate() {
            let reward = self.step(row, dt, tick);
            rewards.push(reward);
            total += reward;
        }
        total
    }

    /// How the rollout ended (called after the last step).
    fn outcome(&self) -> Outcome;

    /// Names of the plant-state columns of a trajectory file.
    fn state_columns(&self) -> Vec<String>;

    /// The plant state now, in the order of [`Plant::state_columns`].
    fn state(&self, out: &mut Vec<f64>);

    /// The plant as [`std::any::Any`], for [`Task::plant_in`] to tell its kind.
    fn as_any_mut(&mut self) -> &mut dyn std::any::Any;

    /// Runs `f` with this plant and `other`, another rollout's plant of
    /// the same task, stepped together ([`PlantPair`]), if this plant can
    /// run two rollouts at once, and returns whether it did. Each plant
    /// then steps as it would alone, bit for bit, and after `f` each is
    /// whole again (its [`Plant::outcome`] and [`Plant::state`] as
    /// alone). The default cannot: the realistic ball-in-cup plants can,
    /// running the two arms in the lanes of a vector.
    fn with_pair(&mut self, other: &mut dyn Plant, f: &mut dyn FnMut(&mut dyn PlantPair)) -> bool {
        let _ = (other, f);
        false
    }
}

/// Two rollouts' plants stepped together ([`Plant::with_pair`]); plant 0
/// is the one `with_pair` was called on.
pub trait PlantPair {
    /// [`Plant::external`] of plant `lane`.
    fn external(&self, lane: usize) -> Option<ExternalState>;

    /// [`Plant::step`] of both, `commands[l]` to plant `l`: their rewards.
    fn step(&mut self, commands: [&[DesiredState]; 2], dt: f64, tick: usize) -> [f64; 2];
}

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
