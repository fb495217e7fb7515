//! The benchmark tasks of §4.2: reaching a goal with minimum squared
//! acceleration (`reach`, eq. 4.14), and the same through a via point
//! (`via-point`, eq. 4.15).
//!
//! One dof whose acceleration is the primitive's: the plant integrates the
//! commanded acceleration by semi-implicit Euler, which is exactly what the
//! primitive does, so the plant tracks perfectly. Start at rest at zero.
//!
//! Constants, all in [`BenchmarkConstants`]:
//! - `c1`, `c2`, `c3`, `g`, `p_M`, `M = 7/40 T`: eq. 4.14 and 4.15 as printed.
//! - `T = 1.4 s`: Fig. 4.5's caption, "t = 1.4 corresponds to T".
//! - The sums of eq. 4.14 run over the 500 Hz control ticks `i = 0 … T/Δt`,
//!   the first half (`i ≤ n/2`) paying `c1 q̈ᵢ²`, the rest `c2 ((qᵢ − g)² + q̇ᵢ²)`;
//!   the thesis does not give its step, and the ratio of the via-point term
//!   to the sums depends on it, so results are comparable in shape, not in
//!   absolute value, with Fig. 4.6.
//! - 10 shape kernels: the thesis does not say; 10 is the usual size of this
//!   benchmark's primitive and keeps the optimum computable exactly.
//! - Returns are negative; learners that need positive ones use `exp(R)`.

use firmware_core::DesiredState;
use rand_chacha::ChaCha8Rng;

use crate::demo::{Channel, Demonstration};
use crate::synthetic::{minimum_jerk_profile, sample_times};
use crate::task::TaskId;
use crate::task::{
    plant_in_place, Outcome, Plant, RewardTransform, Task, TaskInfo, TaskLayout, TaskParameter,
};

/// The constants of both benchmark tasks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchmarkConstants {
    /// Duration `T`, s.
    pub duration: f64,
    /// Goal `g`.
    pub goal: f64,
    /// Weight of squared accelerations in the first half.
    pub c1: f64,
    /// Weight of the squared goal error and velocity in the second half.
    pub c2: f64,
    /// Via-point: weight of the squared miss at `M` (0 for `reach`).
    pub c3: f64,
    /// Via-point position `p_M`.
    pub via_point: f64,
    /// Via-point time `M` as a fraction of `T`.
    pub via_time: f64,
    /// Shape kernels of the primitive.
    pub kernels: u16,
}

/// `reach` (eq. 4.14).
pub const REACH: BenchmarkConstants = BenchmarkConstants {
    duration: 1.4,
    goal: 1.0,
    c1: 1.0 / 100.0,
    c2: 1000.0,
    c3: 0.0,
    via_point: 0.0,
    via_time: 0.0,
    kernels: 10,
};

/// `via-point` (eq. 4.15).
pub const VIA_POINT: BenchmarkConstants = BenchmarkConstants {
    duration: 1.4,
    goal: 1.0,
    c1: 1.0 / 10000.0,
    c2: 200.0,
    c3: 20000.0,
    via_point: 0.5,
    via_time: 7.0 / 40.0,
    kernels: 10,
};

/// A benchmark task: `reach` or `via-point`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Benchmark {
    id: TaskId,
    constants: BenchmarkConstants,
}

impl Benchmark {
    /// `reach` (eq. 4.14).
    pub const fn reach() -> Self {
        Self {
            id: TaskId::Reach,
            constants: REACH,
        }
    }

    /// `via-point` (eq. 4.15).
    pub const fn via_point() -> Self {
        Self {
            id: TaskId::ViaPoint,
            constants: VIA_POINT,
        }
    }

    /// The task's constants.
    pub const fn constants(&self) -> &BenchmarkConstants {
        &self.constants
    }

    /// Ticks of a rollout, `n + 1` with `n = T/Δt`.
    pub fn ticks(&self) -> usize {
        crate::task::ticks_for(self.constants.duration, crate::rollout::DT)
    }
}

impl Task for Benchmark {
    fn layout(&self) -> TaskLayout {
        TaskLayout {
            id: self.id,
            dofs: 1,
            ext_dims: 0,
            duration: self.constants.duration,
            kernels: self.constants.kernels,
            reward_transform: RewardTransform::ExpOfReturn,
        }
    }

    fn info(&self) -> TaskInfo {
        let c = &self.constants;
        let mut parameters = vec![
            TaskParameter {
                name: "T",
                value: format!("{} s", c.duration),
                source: "Fig. 4.5 caption",
            },
            TaskParameter {
                name: "g",
                value: format!("{}", c.goal),
                source: "§4.2",
            },
            TaskParameter {
                name: "c1",
                value: format!("{}", c.c1),
                source: "eq. 4.14/4.15",
            },
            TaskParameter {
                name: "c2",
                value: format!("{}", c.c2),
                source: "eq. 4.14/4.15",
            },
        ];
        if c.c3 > 0.0 {
            parameters.extend([
                TaskParameter {
                    name: "c3",
                    value: format!("{}", c.c3),
                    source: "eq. 4.15",
                },
                TaskParameter {
                    name: "p_M",
                    value: format!("{}", c.via_point),
                    source: "§4.2",
                },
                TaskParameter {
                    name: "M",
                    value: format!("{} T", c.via_time),
                    source: "§4.2",
                },
            ]);
        }
        parameters.push(TaskParameter {
            name: "kernels",
            value: format!("{}", c.kernels),
            source: "our choice (the thesis does not say)",
        });
        TaskInfo::new(
            self.layout(),
            if c.c3 > 0.0 {
                "1-DOF point mass through a via point to a goal with minimum squared acceleration"
            } else {
                "1-DOF point mass to a goal with minimum squared acceleration"
            },
            "§4.2",
            vec!["q".into()],
            parameters,
        )
    }

    fn plant(&self, _rng: &mut ChaCha8Rng, _perturbation_scale: f64) -> Box<dyn Plant> {
        Box::new(self.point_mass())
    }

    fn plant_in<'s>(
        &self,
        _rng: &mut ChaCha8Rng,
        _perturbation_scale: f64,
        slot: &'s mut Option<Box<dyn Plant>>,
    ) -> &'s mut dyn Plant {
        plant_in_place(slot, self.point_mass())
    }
}

impl Benchmark {
    fn point_mass(&self) -> PointMass {
        let n = self.ticks() - 1;
        PointMass {
            constants: self.constants,
            half: n / 2,
            via_tick: (self.constants.via_time * n as f64).round() as usize,
            q: 0.0,
            qd: 0.0,
            qdd: 0.0,
        }
    }
}

/// A unit point mass whose acceleration is the command.
struct PointMass {
    constants: BenchmarkConstants,
    half: usize,
    via_tick: usize,
    q: f64,
    qd: f64,
    qdd: f64,
}

impl PointMass {
    /// One step of eq. 4.14 / 4.15 from `(q, q̇, q̈)`: the reward of the
    /// state it starts from and the commanded acceleration, then the
    /// semi-implicit Euler step.
    #[inline(always)]
    fn advance(
        &self,
        (q, qd, qdd): &mut (f64, f64, f64),
        acceleration: f64,
        dt: f64,
        tick: usize,
    ) -> f64 {
        let c = &self.constants;
        let mut reward = if tick <= self.half {
            -c.c1 * acceleration * acceleration
        } else {
            let e = *q - c.goal;
            -c.c2 * (e * e + *qd * *qd)
        };
        if c.c3 > 0.0 && tick == self.via_tick {
            let e = *q - c.via_point;
            reward -= c.c3 * e * e;
        }
        *qdd = acceleration;
        *qd += dt * acceleration;
        *q += dt * *qd;
        reward
    }
}

impl Plant for PointMass {
    fn begin(&mut self, _start: &[DesiredState]) {}

    fn external(&self) -> Option<crate::task::ExternalState> {
        None
    }

    fn step(&mut self, command: &[DesiredState], dt: f64, tick: usize) -> f64 {
        let acceleration = command.first().map_or(0.0, |d| f64::from(d.acceleration));
        let mut state = (self.q, self.qd, self.qdd);
        let reward = self.advance(&mut state, acceleration, dt, tick);
        (self.q, self.qd, self.qdd) = state;
        reward
    }

    fn step_all(
        &mut self,
        commands: &[DesiredState],
        dofs: usize,
        dt: f64,
        rewards: &mut Vec<f64>,
    ) -> f64 {
        let mut state = (self.q, self.qd, self.qdd);
        let mut total = -0.0;
        for (tick, row) in commands.chunks_exact(dofs.max(1)).enumerate() {
            let acceleration = row.first().map_or(0.0, |d| f64::from(d.acceleration));
            let reward = self.advance(&mut state, acceleration, dt, tick);
            rewards.push(reward);
            total += reward;
        }
        (self.q, self.qd, self.qdd) = state;
        total
    }

    fn outcome(&self) -> Outcome {
        Outcome::default()
    }

    fn state_columns(&self) -> Vec<String> {
        vec!["q".into(), "q.vel".into(), "q.acc".into()]
    }

    fn state(&self, out: &mut Vec<f64>) {
        out.extend([self.q, self.qd, self.qdd]);
    }

    fn as_any_mut(&mut self) -> &mut dyn std::any::Any {
        self
    }
}

/// A teach-in for the benchmark tasks: a minimum-jerk movement of the task's
/// duration from 0 to its goal, and for `via-point` one that passes the via
/// point on the way (minimum jerk to `p_M` at `M`, then to the goal).
pub fn teach_in(constants: &BenchmarkConstants) -> Demonstration {
    let time = sample_times(constants.duration, 500.0);
    let (goal, t_end) = (constants.goal, constants.duration);
    let q = time
        .iter()
        .map(|&t| {
            if constants.c3 > 0.0 {
                let m = constants.via_time * t_end;
                if t <= m {
                    constants.via_point * minimum_jerk_profile(t / m)
                } else {
                    constants.via_point
                        + (goal - constants.via_point) * minimum_jerk_profile((t - m) / (t_end - m))
                }
            } else {
                goal * minimum_jerk_profile(t / t_end)
            }
        })
        .collect();
    Demonstration {
        time,
        dofs: vec![Channel::new("q", q)],
        ext: Vec::new(),
    }
}
