//! `mp.Core`: one controller, the deployed core's tick (`firmware_core::Policy`)
//! at 500 Hz, driven from Python one 2 ms step at a time.
//!
//! This is the same code the microcontroller runs (no copy of the DMP math):
//! each `tick` returns the desired position, velocity and acceleration of
//! every dof (eq. 3.3, 3.4 integrated by semi-implicit Euler, eq. 4.13) and
//! advances the phase (eq. 3.1). An observation of the external variable
//! feeds the perceptual coupling (eq. 3.12, 3.13); like the deployed core, a
//! non-finite or out-of-range observation counts as missing and the last
//! deviation is held.

use firmware_core::phase_table::NO_TABLE;
use firmware_core::{Exploration, HostPolicy, Observation, TickOutput, HOST_DOFS, HOST_EXT_DIMS};
use host_trainer::PolicyFile;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::arrays::{real, shape_text, vector};
use crate::errors::{invalid, OrValueError};

/// One controller running a policy: the firmware-core tick.
#[pyclass(module = "motor_primitives", name = "Core")]
#[derive(Debug)]
pub struct PyCore {
    policy: Box<HostPolicy>,
    /// The policy's own start positions, for `reset(None)`.
    starts: Vec<f32>,
    dofs: usize,
    ext: usize,
    ticks: usize,
    /// The last tick's output, which each tick writes over in place.
    last: TickOutput<HOST_DOFS>,
}

impl PyCore {
    /// A controller for `file` with `exploration`, at the start of its movement.
    pub fn new(file: &PolicyFile, exploration: Option<Exploration>) -> PyResult<Self> {
        let mut policy = Box::new(file.to_policy().or_value_error()?);
        if !policy.set_exploration(exploration) {
            return Err(invalid(
                "the exploration's sigma must be finite and non-negative",
            ));
        }
        Ok(Self {
            starts: file.dofs.iter().map(|d| d.start).collect(),
            dofs: file.dofs.len(),
            ext: file.external.len(),
            ticks: file.ticks(),
            last: TickOutput::default(),
            policy,
        })
    }

    fn observation(&self, value: &Bound<'_, PyAny>) -> PyResult<Observation<HOST_EXT_DIMS>> {
        let pair = value.cast::<PyTuple>().ok().filter(|t| t.len() == 2);
        let Some(pair) = pair else {
            return Err(crate::errors::wrong_type(
                "observation must be a tuple (position, velocity) of arrays of shape (ext_dims,), or None",
            ));
        };
        let mut o = Observation::new([0.0; HOST_EXT_DIMS], [0.0; HOST_EXT_DIMS]);
        for (i, (what, out)) in [
            ("observation position", &mut o.position),
            ("observation velocity", &mut o.velocity),
        ]
        .into_iter()
        .enumerate()
        {
            let item = pair.get_item(i)?;
            // The common case, a float64 vector, read in place: this runs
            // every 2 ms tick and is most of a coupled tick's cost.
            if let Ok(array) = item.cast::<PyArray1<f64>>() {
                let array = array.readonly();
                if let Ok(values) = array.as_slice() {
                    if values.len() == self.ext {
                        for (slot, &v) in out.iter_mut().zip(values) {
                            *slot = v as f32;
                        }
                        continue;
                    }
                }
            }
            let array = real(&item, what)?;
            if array.shape != [self.ext] {
                return Err(invalid(format!(
                    "{what} must have shape ({},), got {}",
                    self.ext,
                    shape_text(&array.shape)
                )));
            }
            for (slot, &v) in out.iter_mut().zip(&array.data) {
                *slot = v as f32;
            }
        }
        Ok(o)
    }
}

#[pymethods]
impl PyCore {
    /// Back to the start of the movement: phase 1, every dof at rest at
    /// `start` (shape `(dofs,)`), or at the policy's start if `None`; a
    /// candidate's exploration noise starts over from its seed.
    #[pyo3(signature = (start=None))]
    fn reset(&mut self, start: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let wanted: Vec<f32> = match start {
            Some(s) => vector(s, "start", Some(self.dofs))?
                .into_iter()
                .map(|v| v as f32)
                .collect(),
            None => self.starts.clone(),
        };
        let current: Vec<f32> = self
            .policy
            .params()
            .dofs
            .iter()
            .take(self.dofs)
            .map(|d| d.start)
            .collect();
        if wanted == current {
            self.policy.reset();
            return Ok(());
        }
        let mut params = self.policy.params().clone();
        for (p, &s) in params.dofs.iter_mut().zip(&wanted) {
            p.start = s;
        }
        let exploration = self.policy.exploration();
        self.policy.load(&params).or_value_error()?;
        self.policy.set_exploration(exploration);
        Ok(())
    }

    /// One 2 ms tick: `(pos, vel, acc)`, each of shape `(dofs,)`, the desired
    /// state now; then the core advances. `observation` is `(position,
    /// velocity)` of the external variable (each `(ext_dims,)`) or `None`.
    #[pyo3(signature = (observation=None))]
    fn tick<'py>(
        &mut self,
        py: Python<'py>,
        observation: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let observation = observation.map(|o| self.observation(o)).transpose()?;
        // No phase table: a Python loop's policy computes its kernels.
        self.policy
            .tick_into(observation.as_ref(), NO_TABLE, &mut self.last);
        let mut values = [[0.0f64; HOST_DOFS]; 3];
        for (k, d) in self.last.desired.iter().enumerate().take(self.dofs) {
            values[0][k] = f64::from(d.position);
            values[1][k] = f64::from(d.velocity);
            values[2][k] = f64::from(d.acceleration);
        }
        let dofs = self.dofs.min(HOST_DOFS);
        let [pos, vel, acc] = values.map(|v| PyArray1::from_slice(py, &v[..dofs]));
        PyTuple::new(py, [pos, vel, acc])
    }

    /// The phase `z` of the coming tick (1 at the start, decaying, eq. 3.1).
    #[getter]
    fn phase(&self) -> f32 {
        self.policy.phase()
    }

    /// Ticks run since the last reset.
    #[getter]
    fn tick_count(&self) -> u32 {
        self.policy.ticks()
    }

    /// Ticks that cover the policy's nominal duration, plus the start.
    #[getter]
    fn ticks(&self) -> usize {
        self.ticks
    }

    /// Degrees of freedom.
    #[getter]
    fn dofs(&self) -> usize {
        self.dofs
    }

    /// External dimensions the coupling reads (0 when uncoupled).
    #[getter]
    fn ext_dims(&self) -> usize {
        self.ext
    }

    /// The expected external state `(ȳ, dȳ/dt)` of the coming tick (eq. 3.12),
    /// each of shape `(ext_dims,)`.
    fn expected_external<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let o = self.policy.expected_external();
        let take =
            |v: &[f32]| -> Vec<f64> { v.iter().take(self.ext).map(|&x| f64::from(x)).collect() };
        let pos = PyArray1::from_vec(py, take(&o.position));
        let vel = PyArray1::from_vec(py, take(&o.velocity));
        PyTuple::new(py, [pos, vel])
    }

    fn __repr__(&self) -> String {
        format!(
            "Core(dofs={}, ext_dims={}, tick_count={}, phase={})",
            self.dofs,
            self.ext,
            self.policy.ticks(),
            self.policy.phase()
        )
    }
}
