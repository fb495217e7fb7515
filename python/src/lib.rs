//! `motor_primitives`: the project's motor primitives for Python, built with
//! pyo3 and rust-numpy and packaged by maturin as one abi3 wheel.
//!
//! Nothing here computes a motor primitive: every tick is
//! `firmware_core::Policy::tick` (the deployed core), imitation is
//! `host_trainer::imitate`, the learners are `host_trainer::learn`'s and the
//! tasks `sim_harness`'s. This crate only converts and checks:
//!
//! - [`arrays`]: numpy arrays in (kind, shape and finiteness checked) and out;
//! - [`errors`]: the libraries' errors as `ValueError`/`OSError`/`TypeError`
//!   with the CLI's messages;
//! - [`policy`]: `Policy` (load, save, image, parameters, open-loop rollout);
//! - [`core`]: `Core`, the 500 Hz tick;
//! - [`imitate`]: `imitate`, a policy from a demonstration;
//! - [`learner`]: `Learner`, ask/tell one candidate at a time;
//! - [`task`]: `Task` and `evaluate`, the simulated tasks.
//!
//! No input raises a panic: every argument is checked before it reaches the
//! libraries, whose own checks report typed errors. The GIL is released
//! while rollouts, evaluations, imitation and learner updates run.

pub mod arrays;
pub mod core;
pub mod errors;
pub mod imitate;
pub mod learner;
pub mod policy;
pub mod task;

use pyo3::prelude::*;

/// The environment seed of rollout `number` of a learning run with seed
/// `seed` (what `host-trainer learn` gives its `number`-th training rollout).
#[pyfunction]
fn rollout_seed(seed: u64, number: u64) -> u64 {
    host_trainer::experiment::seeds::rollout_seed(seed, number)
}

#[pymodule]
fn motor_primitives(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<policy::PyPolicy>()?;
    m.add_class::<core::PyCore>()?;
    m.add_class::<learner::PyLearner>()?;
    m.add_class::<task::PyTask>()?;
    m.add_function(wrap_pyfunction!(imitate::imitate, m)?)?;
    m.add_function(wrap_pyfunction!(task::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(task::tasks, m)?)?;
    m.add_function(wrap_pyfunction!(rollout_seed, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
