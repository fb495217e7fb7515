//! `mp.Task` and `mp.evaluate`: the built-in simulated tasks of
//! `sim-harness` (§4.2–§4.5) with the core in the loop at 500 Hz and the
//! 200 Hz vision model, as `host-trainer rollout --task` and
//! `host-trainer evaluate` run them.

use host_trainer::experiment::policies::run_rollout;
use host_trainer::experiment::{evaluate as evaluate_set, TestSet, Trials};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use sim_harness::tasks::ball_in_cup::Tracking;
use sim_harness::{RewardTransform, RolloutOptions, Task, TaskId, TaskInfo, VisionModel};

use crate::arrays::output;
use crate::errors::{invalid, OrValueError};
use crate::policy::PyPolicy;

/// A built-in simulated task: `reach`, `via-point`, `swing-up`,
/// `ball-in-cup`, `ball-in-cup-joint`.
#[pyclass(module = "motor_primitives", name = "Task")]
pub struct PyTask {
    pub id: TaskId,
    pub tracking: Tracking,
    pub task: Box<dyn Task>,
    pub info: TaskInfo,
}

impl std::fmt::Debug for PyTask {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PyTask").field("id", &self.id).finish()
    }
}

/// A non-negative finite perturbation scale.
fn scale(value: f64) -> PyResult<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(invalid(format!(
            "perturbation_scale must be finite and non-negative, got {value}"
        )))
    }
}

#[pymethods]
impl PyTask {
    /// The task called `name`; `alpha` is the reward scaling of eq. 4.18 for
    /// the ball-in-cup tasks (default 100), `tracking` their plant,
    /// `"realistic"` (the default) or `"ideal"` (as `--tracking`).
    #[new]
    #[pyo3(signature = (name, alpha=None, tracking=None))]
    fn new(name: &str, alpha: Option<f64>, tracking: Option<&str>) -> PyResult<Self> {
        let id: TaskId = name.parse().or_value_error()?;
        let asked = match tracking {
            Some(t) => Some(t.parse::<Tracking>().or_value_error()?),
            None => None,
        };
        let tracking = host_trainer::tasks::tracking(id, asked).or_value_error()?;
        let task = host_trainer::tasks::select_on(id, alpha, asked).or_value_error()?;
        let info = task.info();
        Ok(Self {
            id,
            tracking,
            task,
            info,
        })
    }

    /// The plant the task runs on: `"ideal"` or `"realistic"` (tasks without
    /// an arm are `"ideal"`).
    #[getter]
    fn tracking(&self) -> &'static str {
        self.tracking.name()
    }

    /// The task's name.
    #[getter]
    fn name(&self) -> &'static str {
        self.id.name()
    }

    /// One line on what the task is, and its section of the thesis.
    #[getter]
    fn summary(&self) -> String {
        format!("{} ({})", self.info.summary, self.info.section)
    }

    /// Names of the degrees of freedom a policy for it commands.
    #[getter]
    fn dof_names(&self) -> Vec<String> {
        self.info.dofs.clone()
    }

    /// Dimensions of the perceived external variable (0 if none).
    #[getter]
    fn ext_dims(&self) -> usize {
        self.info.ext_dims
    }

    /// Rollout duration, seconds.
    #[getter]
    fn duration(&self) -> f64 {
        self.info.duration
    }

    /// Control ticks of one rollout.
    #[getter]
    fn ticks(&self) -> usize {
        self.info.ticks()
    }

    /// How learners make its return positive: `"none"` or `"exp"` (exp of the return).
    #[getter]
    fn reward_transform(&self) -> &'static str {
        transform_name(self.info.reward_transform)
    }

    /// The policy a learning run starts from (`host-trainer learn` without `--init`).
    fn initial_policy(&self, py: Python<'_>) -> PyResult<PyPolicy> {
        let id = self.id;
        let file = py
            .detach(move || host_trainer::tasks::initial_policy(id))
            .or_value_error()?;
        PyPolicy::checked(file)
    }

    /// Runs `policy` (with a candidate's exploration) closed loop on the task:
    /// `(return, success, trace)`. `return` is the sum of the per-tick
    /// rewards, `success` `True`/`False` or `None` for tasks without one,
    /// `trace` a dict of numpy arrays, one entry per tick (`t`, the commands
    /// `<dof>.cmd`, `.cmd_vel`, `.cmd_acc`, the plant state, the true external
    /// state `ext0`…, `reward`), the columns of `host-trainer rollout --task`.
    #[pyo3(signature = (policy, seed=0, perturbation_scale=1.0))]
    fn rollout<'py>(
        &self,
        py: Python<'py>,
        policy: &PyPolicy,
        seed: u64,
        perturbation_scale: f64,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let options = RolloutOptions {
            seed,
            perturbation_scale: scale(perturbation_scale)?,
            exploration: policy.exploration,
            vision: VisionModel::default(),
            record: true,
        };
        let params = policy.params()?;
        let task = self.task.as_ref();
        let result = py
            .detach(|| run_rollout(task, &params, &options, 0))
            .or_value_error()?;
        let trace = PyDict::new(py);
        if let Some(t) = &result.trace {
            let n = t.rows.len();
            for (c, name) in t.columns.iter().enumerate() {
                let column = t.rows.iter().map(|r| r.get(c).copied().unwrap_or(f64::NAN));
                trace.set_item(name, output(py, &[n], column.collect())?)?;
            }
        }
        let total = result.raw_return();
        let success = result.outcome.success;
        (total, success, trace).into_pyobject(py)
    }

    fn __repr__(&self) -> String {
        format!("Task(\"{}\")", self.id.name())
    }
}

/// The name of a reward transform.
pub fn transform_name(t: RewardTransform) -> &'static str {
    match t {
        RewardTransform::None => "none",
        RewardTransform::ExpOfReturn => "exp",
    }
}

/// The names of every built-in task.
#[pyfunction]
pub fn tasks() -> Vec<&'static str> {
    TaskId::ALL.iter().map(|t| t.name()).collect()
}

/// Scores `policy` without exploration on `trials` perturbations it has
/// never seen (held-out initial states, as `host-trainer evaluate`):
/// `(success_rate, (low, high), returns)` with the 95 % Wilson score
/// interval; rate and interval are `None` for tasks without success.
#[pyfunction]
#[pyo3(signature = (task, policy, trials=200, perturbation_scale=2.0, seed=9))]
pub fn evaluate<'py>(
    py: Python<'py>,
    task: &PyTask,
    policy: &PyPolicy,
    trials: usize,
    perturbation_scale: f64,
    seed: u64,
) -> PyResult<Bound<'py, PyTuple>> {
    if trials == 0 {
        return Err(invalid("trials must be at least 1"));
    }
    let set = TestSet {
        trials,
        perturbation_scale: scale(perturbation_scale)?,
        seed,
    };
    let params = policy.params()?;
    let t = task.task.as_ref();
    let e = py
        .detach(|| evaluate_set(t, &params, VisionModel::default(), &set, Trials::HeldOut))
        .or_value_error()?;
    let returns = output(py, &[e.returns.len()], e.returns.clone())?;
    (e.success_rate(), e.success_interval, returns).into_pyobject(py)
}
