//! `mp.Learner`: any learner of the trainer (§2: PoWER, eNAC, VPG, FDG, RWR;
//! CMA-ES, PI^BB) asked and told one candidate at a time from Python.
//!
//! The trainer's learners work in batches (`host_trainer::learn::Learner`:
//! `ask` a batch, `tell` all its feedback). Here `ask` hands out the
//! candidates of the current batch one by one, `tell` records each one's
//! rewards, and the update runs (without the GIL) once the whole batch has
//! been told. The learner is made exactly as `host-trainer learn` makes it
//! (`host_trainer::experiment::new_learner`: same settings table, same
//! learner seed stream), so a Python loop that runs candidate `n` with
//! environment seed `mp.rollout_seed(seed, n)` ends with the CLI's bits.

use std::sync::atomic::{AtomicU64, Ordering};

use host_trainer::experiment::new_learner;
use host_trainer::learn::{
    tuning, Algorithm, AnyLearner, Baseline, Candidate, Feedback, Learner, ParamKindSet,
    ParamSpace, Settings,
};
use host_trainer::PolicyFile;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyFloat, PyList, PyString};
use sim_harness::RewardTransform;

use crate::arrays::vector;
use crate::errors::{invalid, wrong_type, OrValueError};
use crate::policy::{Origin, PyPolicy};
use crate::task::{transform_name, PyTask};

/// Identities of learners, so a candidate is told to the learner that asked it.
static NEXT_ID: AtomicU64 = AtomicU64::new(1);

/// A learner asked and told one candidate at a time.
#[pyclass(module = "motor_primitives", name = "Learner")]
#[derive(Debug)]
pub struct PyLearner {
    id: u64,
    inner: AnyLearner,
    algorithm: Algorithm,
    settings: Settings,
    transform: RewardTransform,
    base: PolicyFile,
    /// Ticks of the base policy: a float return is told as the reward of
    /// the last of them.
    ticks: usize,
    generation: u64,
    batch: Vec<Candidate>,
    handed: usize,
    feedback: Vec<Option<Feedback>>,
}

/// The parameter kinds from `["weights", "goals"]` or `"weights,goals"`.
fn kinds(params: &Bound<'_, PyAny>) -> PyResult<ParamKindSet> {
    let text = if let Ok(s) = params.cast::<PyString>() {
        s.to_cow()?.to_string()
    } else {
        let list: Vec<String> = params.extract().map_err(|_| {
            wrong_type("params must be a list of parameter kinds or a comma-separated string")
        })?;
        list.join(",")
    };
    ParamKindSet::parse(&text).map_err(invalid)
}

fn transform(name: &str) -> PyResult<RewardTransform> {
    match name {
        "none" => Ok(RewardTransform::None),
        "exp" => Ok(RewardTransform::ExpOfReturn),
        other => Err(invalid(format!(
            "reward_transform must be \"none\" or \"exp\", got \"{other}\""
        ))),
    }
}

impl PyLearner {
    fn fill_batch(&mut self) {
        if self.handed < self.batch.len() {
            return;
        }
        self.batch = self.inner.ask();
        self.generation += 1;
        self.handed = 0;
        self.feedback = vec![None; self.batch.len()];
    }

    fn candidate(&self, index: usize) -> PyResult<PyPolicy> {
        let c = self
            .batch
            .get(index)
            .ok_or_else(|| invalid("the learner proposed no candidate"))?;
        let mut policy = PyPolicy::from_params_like(&c.params, &self.base)?;
        policy.exploration = c.exploration;
        policy.origin = Some(Origin {
            learner: self.id,
            generation: self.generation,
            index,
        });
        Ok(policy)
    }

    /// The feedback of per-tick `rewards` or of a float return.
    fn feedback_of(&self, rewards: &Bound<'_, PyAny>) -> PyResult<Feedback> {
        if rewards.is_instance_of::<PyFloat>() || rewards.extract::<i64>().is_ok() {
            let total: f64 = rewards.extract()?;
            if !total.is_finite() {
                return Err(invalid(format!(
                    "rewards: the return {total} is not finite"
                )));
            }
            let mut per_tick = vec![0.0; self.ticks.max(1)];
            if let Some(last) = per_tick.last_mut() {
                *last = total;
            }
            return Ok(Feedback::rewards(per_tick));
        }
        let per_tick = vector(rewards, "rewards", None)?;
        if per_tick.is_empty() {
            return Err(invalid("rewards must have at least one entry"));
        }
        Ok(Feedback::rewards(per_tick))
    }

    fn update(&mut self, py: Python<'_>) -> PyResult<()> {
        let feedback: Vec<Feedback> = self.feedback.iter().flatten().cloned().collect();
        let inner = &mut self.inner;
        let result = py.detach(|| inner.tell(&feedback));
        // Whatever the learner made of it, this batch is done or void: a
        // refused batch is asked again (the learner did not change).
        self.feedback = vec![None; self.batch.len()];
        match result {
            Ok(()) => {
                self.batch.clear();
                self.feedback.clear();
                self.handed = 0;
                Ok(())
            }
            Err(e) => Err(invalid(format!(
                "{}; nothing of this batch was kept, tell its candidates again",
                crate::errors::chain(&e)
            ))),
        }
    }
}

#[pymethods]
impl PyLearner {
    /// A learner `algorithm` (`"power"`, `"enac"`, `"vpg"`, `"fdg"`, `"rwr"`,
    /// `"cmaes"`, `"pibb"`) over the `params` kinds of `policy`. With `task`
    /// its open parameters are the ones tuned for that task and its reward
    /// transform the task's (as `host-trainer learn --task`); any setting
    /// given here overrides them.
    #[new]
    #[pyo3(signature = (algorithm, policy, params=None, sigma=None, seed=1, task=None, batch=None, learning_rate=None, memory=None, adapt_variance=None, decay=None, reward_transform=None, remember_initial=None, fisher_step=None, baseline=None, window=None, covariance=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        algorithm: &str,
        policy: &PyPolicy,
        params: Option<&Bound<'_, PyAny>>,
        sigma: Option<f64>,
        seed: u64,
        task: Option<&PyTask>,
        batch: Option<usize>,
        learning_rate: Option<f64>,
        memory: Option<usize>,
        adapt_variance: Option<bool>,
        decay: Option<f64>,
        reward_transform: Option<&str>,
        remember_initial: Option<bool>,
        fisher_step: Option<bool>,
        baseline: Option<&str>,
        window: Option<usize>,
        covariance: Option<&str>,
    ) -> PyResult<Self> {
        let algo = Algorithm::from_name(algorithm).ok_or_else(|| {
            let names: Vec<&str> = Algorithm::ALL.iter().map(|a| a.name()).collect();
            invalid(format!(
                "unknown learner `{algorithm}` (one of {})",
                names.join(", ")
            ))
        })?;
        let kinds = match params {
            Some(p) => kinds(p)?,
            None => ParamKindSet::WEIGHTS,
        };
        let base = policy.file.clone();
        let dims = ParamSpace::new(&base, kinds).or_value_error()?.len();
        let mut settings = match task {
            Some(t) => tuning::settings(t.id, algo, dims),
            None => Settings::default(),
        };
        settings.sigma = sigma.unwrap_or(settings.sigma);
        settings.batch = batch.unwrap_or(settings.batch);
        settings.learning_rate = learning_rate.unwrap_or(settings.learning_rate);
        settings.memory = memory.unwrap_or(settings.memory);
        // PoWER: the memory draws on the last `window` rollouts only.
        settings.window = window.unwrap_or(settings.window);
        settings.adapt_variance = adapt_variance.unwrap_or(settings.adapt_variance);
        settings.decay = decay.unwrap_or(settings.decay);
        // PoWER: the start also runs unexplored in the first batch, so the
        // first update cannot throw a good start away.
        settings.remember_initial = remember_initial.unwrap_or(settings.remember_initial);
        // VPG: each parameter's step divided by its Fisher information.
        settings.fisher_step = fisher_step.unwrap_or(settings.fisher_step);
        // PoWER: the exploration's covariance, learned (`learn --covariance`).
        if let Some(name) = covariance {
            settings.covariance = name
                .parse()
                .map_err(|e: host_trainer::learn::UnknownCovariance| invalid(e.to_string()))?;
        }
        if let Some(name) = baseline {
            settings.baseline = Baseline::from_name(name).ok_or_else(|| {
                invalid(format!(
                    "unknown baseline `{name}` (one of optimal, mean, none)"
                ))
            })?;
        }
        let transform = match (reward_transform, task) {
            (Some(name), _) => transform(name)?,
            (None, Some(t)) => t.info.reward_transform,
            (None, None) => RewardTransform::None,
        };
        let inner =
            new_learner(&base, algo, kinds, None, settings, transform, seed).or_value_error()?;
        Ok(Self {
            id: NEXT_ID.fetch_add(1, Ordering::Relaxed),
            inner,
            algorithm: algo,
            settings,
            transform,
            ticks: base.ticks(),
            base,
            generation: 0,
            batch: Vec::new(),
            handed: 0,
            feedback: Vec::new(),
        })
    }

    /// The next candidate to try: an `mp.Policy` carrying its own
    /// exploration (`policy.exploration`; run it with `policy.core()` or
    /// `task.rollout`). Raises `ValueError` when every candidate of the
    /// batch has been handed out but not all have been told.
    fn ask(&mut self) -> PyResult<PyPolicy> {
        let pending = self.feedback.iter().any(Option::is_none);
        if !self.batch.is_empty() && self.handed >= self.batch.len() && pending {
            return Err(invalid(format!(
                "all {} candidates of this batch were asked; tell their rewards before asking for more",
                self.batch.len()
            )));
        }
        self.fill_batch();
        let index = self.handed;
        let candidate = self.candidate(index)?;
        self.handed += 1;
        Ok(candidate)
    }

    /// What `candidate` earned: its per-tick rewards (a 1-d array; the
    /// learners compute the reward-to-go Q(t) of Alg. 2.5 from them) or its
    /// return as a float. The update runs once every candidate of the batch
    /// has been told.
    fn tell(
        &mut self,
        py: Python<'_>,
        candidate: &PyPolicy,
        rewards: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let Some(origin) = candidate.origin.filter(|o| o.learner == self.id) else {
            return Err(invalid(
                "this policy is not a candidate of this learner (or was changed after ask)",
            ));
        };
        if origin.generation != self.generation || origin.index >= self.feedback.len() {
            return Err(invalid("this candidate belongs to an earlier batch"));
        }
        if self.feedback.get(origin.index).is_some_and(Option::is_some) {
            return Err(invalid("this candidate was already told"));
        }
        let feedback = self.feedback_of(rewards)?;
        if let Some(slot) = self.feedback.get_mut(origin.index) {
            *slot = Some(feedback);
        }
        if self.handed >= self.batch.len() && self.feedback.iter().all(Option::is_some) {
            self.update(py)?;
        }
        Ok(())
    }

    /// The current mean policy, without exploration.
    #[getter]
    fn mean(&self) -> PyResult<PyPolicy> {
        PyPolicy::from_params_like(&self.inner.mean(), &self.base)
    }

    /// Candidates per update.
    #[getter]
    fn batch(&self) -> usize {
        self.settings.batch
    }

    /// The learner's name.
    #[getter]
    fn algorithm(&self) -> &'static str {
        self.algorithm.name()
    }

    /// Its open parameters.
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.settings;
        let d = PyDict::new(py);
        d.set_item("sigma", s.sigma)?;
        d.set_item("learning_rate", s.learning_rate)?;
        d.set_item("batch", s.batch)?;
        d.set_item("memory", s.memory)?;
        d.set_item("window", s.window)?;
        d.set_item("adapt_variance", s.adapt_variance)?;
        d.set_item("decay", s.decay)?;
        d.set_item("fisher_step", s.fisher_step)?;
        d.set_item("baseline", s.baseline.name())?;
        d.set_item("covariance", s.covariance.to_string())?;
        d.set_item("reward_transform", transform_name(self.transform))?;
        Ok(d)
    }

    /// Every learner's name.
    #[staticmethod]
    fn algorithms<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(py, Algorithm::ALL.iter().map(|a| a.name()))
    }

    fn __repr__(&self) -> String {
        format!(
            "Learner(\"{}\", batch={}, sigma={})",
            self.algorithm.name(),
            self.settings.batch,
            self.settings.sigma
        )
    }
}
