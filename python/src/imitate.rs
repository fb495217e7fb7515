//! `mp.imitate`: a policy fitted to one demonstration given as arrays, by
//! the trainer's imitation (`host_trainer::imitate`: eq. 3.3 solved for the
//! forcing term, each weight by locally weighted regression, eq. 3.7–3.9;
//! the expected external state first when there are external variables,
//! §3.4). The arrays are checked as a demonstration file is
//! (`sim_harness::Demonstration::new`).

use host_trainer::imitation::derivatives::{Window, DEFAULT_HALF_WIDTH};
use host_trainer::imitation::{FitChoice, GoalMotion};
use host_trainer::{imitate as fit_demo, BasisChoice, ImitationOptions};
use pyo3::prelude::*;
use pyo3::types::PyString;
use sim_harness::{Channel, DemoError, Demonstration};

use crate::arrays::{finite, shape_text, vector, Real};
use crate::errors::{chain, invalid, OrValueError};
use crate::policy::PyPolicy;

/// The columns of a `(n,)` or `(n, k)` array as channels named `names` (or
/// `prefix0`, `prefix1`, …).
fn channels(
    array: &Real,
    n: usize,
    what: &str,
    names: Option<Vec<String>>,
    prefix: &str,
) -> PyResult<Vec<Channel>> {
    let k = match array.shape.as_slice() {
        [rows] if *rows == n => 1,
        [rows, k] if *rows == n => *k,
        shape => {
            return Err(invalid(format!(
                "{what} must have shape ({n},) or ({n}, k) like t, got {}",
                shape_text(shape)
            )))
        }
    };
    let names = names.unwrap_or_else(|| (0..k).map(|i| format!("{prefix}{i}")).collect());
    if names.len() != k {
        return Err(invalid(format!(
            "{what} has {k} columns but {} names were given",
            names.len()
        )));
    }
    Ok(names
        .into_iter()
        .enumerate()
        .map(|(c, name)| {
            let column = (0..n).map(|i| array.data.get(i * k + c).copied().unwrap_or(f64::NAN));
            Channel::new(name, column.collect())
        })
        .collect())
}

/// The kernel count: an integer or `"auto"` (cross-validation).
fn basis(kernels: &Bound<'_, PyAny>) -> PyResult<BasisChoice> {
    if let Ok(text) = kernels.cast::<PyString>() {
        return match text.to_cow()?.as_ref() {
            "auto" => Ok(BasisChoice::Auto),
            other => Err(invalid(format!(
                "kernels must be a count from 2 to 128 or \"auto\", got \"{other}\""
            ))),
        };
    }
    match kernels.extract::<i64>() {
        Ok(n) => u16::try_from(n).map(BasisChoice::Fixed).map_err(|_| {
            invalid(format!(
                "kernels must be a count from 2 to 128 or \"auto\", got {n}"
            ))
        }),
        Err(_) => Err(crate::errors::wrong_type(
            "kernels must be an int or \"auto\"",
        )),
    }
}

fn demo_error(e: &DemoError) -> PyErr {
    match (&e.column, e.line) {
        (Some((_, name)), 0) => invalid(format!("`{name}`: {}", e.kind)),
        (Some((_, name)), line) => invalid(format!("`{name}`, sample {}: {}", line - 1, e.kind)),
        (None, _) => invalid(format!("demonstration: {}", chain(&e.kind))),
    }
}

/// Fits a policy to a demonstration: `t` `(n,)` seconds, strictly
/// increasing; `y` `(n,)` or `(n, dofs)` positions; `ext` `(n,)` or `(n, k)`
/// external variables (for a perceptually coupled policy) or `None`;
/// `final_velocity=True` gives a movement that ends moving a goal that moves
/// with its final velocity.
#[pyfunction]
#[pyo3(signature = (t, y, names=None, kernels=None, ext=None, coupling_kernels=13, ext_names=None, derivative_window=None, fit="lwr", final_velocity=false))]
#[allow(clippy::too_many_arguments)]
pub fn imitate(
    py: Python<'_>,
    t: &Bound<'_, PyAny>,
    y: &Bound<'_, PyAny>,
    names: Option<Vec<String>>,
    kernels: Option<&Bound<'_, PyAny>>,
    ext: Option<&Bound<'_, PyAny>>,
    coupling_kernels: u16,
    ext_names: Option<Vec<String>>,
    derivative_window: Option<&Bound<'_, PyAny>>,
    fit: &str,
    final_velocity: bool,
) -> PyResult<PyPolicy> {
    let fit_choice: FitChoice = fit
        .parse()
        .map_err(|e: String| invalid(format!("fit: {e}")))?;
    let derivative_window = match derivative_window {
        None => Window::Fixed(DEFAULT_HALF_WIDTH),
        Some(w) => match (w.extract::<String>(), w.extract::<i64>()) {
            (Ok(text), _) => text
                .parse::<Window>()
                .map_err(|e| invalid(format!("derivative_window: {e}")))?,
            (_, Ok(n)) => n
                .to_string()
                .parse::<Window>()
                .map_err(|e| invalid(format!("derivative_window: {e}")))?,
            _ => {
                return Err(crate::errors::wrong_type(
                    "derivative_window must be an int or \"auto\"",
                ))
            }
        },
    };
    let time = vector(t, "t", None)?;
    let n = time.len();
    let dofs = channels(&finite(y, "y")?, n, "y", names, "q")?;
    let ext = match ext {
        Some(e) => channels(&finite(e, "ext")?, n, "ext", ext_names, "ext_")?,
        None if ext_names.is_some() => return Err(invalid("ext_names given without ext")),
        None => Vec::new(),
    };
    let demo = Demonstration::new(time, dofs, ext).map_err(|e| demo_error(&e))?;
    let options = ImitationOptions {
        basis: match kernels {
            Some(k) => basis(k)?,
            None => BasisChoice::Fixed(host_trainer::imitation::DEFAULT_KERNELS),
        },
        fit: fit_choice,
        coupling_kernels,
        derivative_window,
        goal: if final_velocity {
            GoalMotion::Moving
        } else {
            GoalMotion::Fixed
        },
    };
    let imitation = py
        .detach(move || fit_demo(&demo, &options))
        .or_value_error()?;
    PyPolicy::checked(imitation.policy)
}
