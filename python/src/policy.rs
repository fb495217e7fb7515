//! `mp.Policy`: a motor-primitive policy (eq. 3.3–3.6, coupled by eq. 3.12,
//! 3.13) as the host tools keep it, a `host_trainer::PolicyFile`.
//!
//! A `Policy` is always valid: it is checked by the core's own rules
//! (`PolicyFile::to_policy`) when it is made, loaded or changed, so a setter
//! that would break it raises `ValueError` and leaves it as it was. A
//! learner's candidate also carries its exploration (the seed and σ of the
//! per-step noise the core draws) and which batch of which learner it
//! belongs to; changing a candidate's parameters makes it an ordinary policy.

use std::path::PathBuf;

use firmware_core::{Exploration, HostParams};
use host_trainer::policy::SystemEntry;
use host_trainer::{reproduce, PolicyFile};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use crate::arrays::{exact, output};
use crate::core::PyCore;
use crate::errors::{chain, invalid, os_error, OrValueError};

/// Where a learner's candidate came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Origin {
    /// The learner's identity.
    pub learner: u64,
    /// Its batch number.
    pub generation: u64,
    /// The candidate's place in the batch.
    pub index: usize,
}

/// A motor-primitive policy: one transformation system per degree of freedom
/// (eq. 3.3), its shape weights on normalized Gaussian kernels of the phase
/// (eq. 3.5, 3.6), and for a perceptually coupled policy the expected
/// external state and the coupling gains κ, δ (eq. 3.12, 3.13).
#[pyclass(module = "motor_primitives", name = "Policy")]
#[derive(Debug, Clone)]
pub struct PyPolicy {
    /// The policy; `to_policy()` succeeds on it (checked on every change).
    pub file: PolicyFile,
    /// Per-step exploration of a learner's candidate.
    pub exploration: Option<Exploration>,
    /// The learner batch a candidate belongs to.
    pub origin: Option<Origin>,
}

impl PyPolicy {
    /// A checked policy from a file.
    pub fn checked(file: PolicyFile) -> PyResult<Self> {
        file.to_policy().or_value_error()?;
        Ok(Self {
            file,
            exploration: None,
            origin: None,
        })
    }

    /// The policy of core parameters `params` with the names of `like`.
    pub fn from_params_like(params: &HostParams, like: &PolicyFile) -> PyResult<Self> {
        let names: Vec<String> = like.dofs.iter().map(|d| d.name.clone()).collect();
        let ext: Vec<String> = like.external.iter().map(|d| d.name.clone()).collect();
        Self::checked(PolicyFile::from_params(params, &names, &ext))
    }

    /// The core parameters (valid by the type's invariant).
    pub fn params(&self) -> PyResult<HostParams> {
        self.file.to_params().or_value_error()
    }

    /// Replaces the file by `changed` if the core accepts it; a changed
    /// candidate is no longer its learner's.
    fn replace(&mut self, changed: PolicyFile) -> PyResult<()> {
        changed.to_policy().or_value_error()?;
        self.file = changed;
        self.origin = None;
        Ok(())
    }

    fn dof_count(&self) -> usize {
        self.file.dofs.len()
    }

    fn system_field<'py>(
        &self,
        py: Python<'py>,
        field: fn(&SystemEntry) -> f32,
    ) -> PyResult<Bound<'py, PyAny>> {
        let values = self.file.dofs.iter().map(|d| f64::from(field(d))).collect();
        output(py, &[self.dof_count()], values)
    }

    fn set_system_field(
        &mut self,
        value: &Bound<'_, PyAny>,
        what: &str,
        field: fn(&mut SystemEntry) -> &mut f32,
    ) -> PyResult<()> {
        let values = exact(value, what, &[self.dof_count()])?;
        let mut changed = self.file.clone();
        for (entry, v) in changed.dofs.iter_mut().zip(values) {
            *field(entry) = narrow(v, what)?;
        }
        self.replace(changed)
    }

    fn gains<'py>(&self, py: Python<'py>, velocity: bool) -> PyResult<Bound<'py, PyAny>> {
        let (dofs, kernels, ext) = self.gain_shape();
        let gains = if velocity {
            &self.file.delta
        } else {
            &self.file.kappa
        };
        let values = gains
            .iter()
            .flatten()
            .flatten()
            .map(|&g| f64::from(g))
            .collect();
        let values = if gains.is_empty() { Vec::new() } else { values };
        output(py, &[dofs, kernels, ext], values)
    }

    fn gain_shape(&self) -> (usize, usize, usize) {
        let kernels = usize::from(self.file.coupling_kernels);
        let ext = self.file.external.len();
        if kernels == 0 {
            (self.dof_count(), 0, ext)
        } else {
            (self.dof_count(), kernels, ext)
        }
    }

    fn set_gains(&mut self, value: &Bound<'_, PyAny>, velocity: bool) -> PyResult<()> {
        let what = if velocity { "delta" } else { "kappa" };
        let (dofs, kernels, ext) = self.gain_shape();
        if kernels == 0 {
            return Err(invalid(format!(
                "{what}: the policy is not perceptually coupled (0 coupling kernels)"
            )));
        }
        let values = exact(value, what, &[dofs, kernels, ext])?;
        let mut nested = Vec::with_capacity(dofs);
        let mut it = values.into_iter();
        for _ in 0..dofs {
            let mut per_dof = Vec::with_capacity(kernels);
            for _ in 0..kernels {
                let row: Vec<f64> = it.by_ref().take(ext).collect();
                per_dof.push(
                    row.into_iter()
                        .map(|v| narrow(v, what))
                        .collect::<PyResult<Vec<f32>>>()?,
                );
            }
            nested.push(per_dof);
        }
        let mut changed = self.file.clone();
        if velocity {
            changed.delta = nested;
        } else {
            changed.kappa = nested;
        }
        self.replace(changed)
    }
}

/// `v` as the core's `f32`, refusing what does not fit.
fn narrow(v: f64, what: &str) -> PyResult<f32> {
    let f = v as f32;
    if f.is_finite() {
        Ok(f)
    } else {
        Err(invalid(format!("{what}: {v} does not fit a 32-bit float")))
    }
}

#[pymethods]
impl PyPolicy {
    /// Reads a policy file (JSON, the format `host-trainer` writes).
    ///
    /// Raises `OSError` if the file cannot be read, `ValueError` if it is not
    /// a valid policy.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(&path).map_err(|e| os_error("read", &shown, &e))?;
        let file = PolicyFile::from_json(&text)
            .map_err(|e| invalid(format!("{shown} is not a valid policy: {}", chain(&e))))?;
        Self::checked(file)
    }

    /// Writes the policy file (JSON; numbers round-trip bit for bit).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|e| os_error("create", &dir.display().to_string(), &e))?;
        }
        std::fs::write(&path, self.file.to_json())
            .map_err(|e| os_error("write", &path.display().to_string(), &e))
    }

    /// The policy from the text of a policy file.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        Self::checked(PolicyFile::from_json(text).or_value_error()?)
    }

    /// The policy file's text.
    fn to_json(&self) -> String {
        self.file.to_json()
    }

    /// The postcard policy image the core's upload carries (`protocol/SPEC.md`).
    fn to_image<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let image = self.file.to_image().or_value_error()?;
        Ok(PyBytes::new(py, &image))
    }

    /// The policy of a postcard image; it carries no names, so dofs are
    /// named `q0`, `q1`, … unless `names` are given.
    #[staticmethod]
    #[pyo3(signature = (image, names=None))]
    fn from_image(image: &[u8], names: Option<Vec<String>>) -> PyResult<Self> {
        let params = HostParams::decode_image(image).or_value_error()?;
        let dofs = usize::from(params.shape.dofs);
        let names = names.unwrap_or_else(|| (0..dofs).map(|i| format!("q{i}")).collect());
        if names.len() != dofs {
            return Err(invalid(format!(
                "names: {} given for {dofs} degrees of freedom",
                names.len()
            )));
        }
        let ext: Vec<String> = (0..usize::from(params.shape.ext_dims))
            .map(|i| format!("ext_{i}"))
            .collect();
        Self::checked(PolicyFile::from_params(&params, &names, &ext))
    }

    /// Degrees of freedom.
    #[getter]
    fn dofs(&self) -> usize {
        self.dof_count()
    }

    /// Shape kernels per system (eq. 3.5).
    #[getter]
    fn kernels(&self) -> u16 {
        self.file.kernels
    }

    /// Coupling kernels per dof (eq. 3.13; 0 when uncoupled).
    #[getter]
    fn coupling_kernels(&self) -> u16 {
        self.file.coupling_kernels
    }

    /// External dimensions of the perceptual coupling (0 when uncoupled).
    #[getter]
    fn ext_dims(&self) -> usize {
        self.file.external.len()
    }

    /// Nominal duration `0.5/τ` in seconds.
    #[getter]
    fn duration(&self) -> f64 {
        self.file.duration()
    }

    /// Control ticks (2 ms) covering the duration, plus the start.
    #[getter]
    fn ticks(&self) -> usize {
        self.file.ticks()
    }

    /// Names of the degrees of freedom.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.file.dofs.iter().map(|d| d.name.clone()).collect()
    }

    /// Names of the external variables.
    #[getter]
    fn external_names(&self) -> Vec<String> {
        self.file.external.iter().map(|d| d.name.clone()).collect()
    }

    /// `α_g`, `β_g`, `α_z`, `τ` (1/s) and `dt` (s) of eq. 3.3 and the canonical system.
    #[getter]
    fn constants<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.file.constants;
        let d = PyDict::new(py);
        for (k, v) in [
            ("alpha_g", c.alpha_g),
            ("beta_g", c.beta_g),
            ("alpha_z", c.alpha_z),
            ("tau", c.tau),
            ("dt", c.dt),
        ] {
            d.set_item(k, f64::from(v))?;
        }
        Ok(d)
    }

    /// A candidate's per-step exploration `(seed, sigma)`, or `None`.
    #[getter]
    fn exploration(&self) -> Option<(u64, f32)> {
        self.exploration.map(|e| (e.seed, e.sigma))
    }

    /// Shape weights `w` (eq. 3.5), shape `(dofs, kernels)`; settable.
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let values = self
            .file
            .dofs
            .iter()
            .flat_map(|d| d.weights.iter().map(|&w| f64::from(w)))
            .collect();
        output(
            py,
            &[self.dof_count(), usize::from(self.file.kernels)],
            values,
        )
    }

    #[setter]
    fn set_weights(&mut self, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let kernels = usize::from(self.file.kernels);
        let values = exact(value, "weights", &[self.dof_count(), kernels])?;
        let mut changed = self.file.clone();
        for (entry, row) in changed.dofs.iter_mut().zip(values.chunks(kernels.max(1))) {
            for (w, &v) in entry.weights.iter_mut().zip(row) {
                *w = narrow(v, "weights")?;
            }
        }
        self.replace(changed)
    }

    /// Goals `g` (eq. 3.3), shape `(dofs,)`; settable.
    #[getter]
    fn goals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.system_field(py, |d| d.goal)
    }

    #[setter]
    fn set_goals(&mut self, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_system_field(value, "goals", |d| &mut d.goal)
    }

    /// Start positions `x⁰`, shape `(dofs,)`; settable.
    #[getter]
    fn starts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.system_field(py, |d| d.start)
    }

    #[setter]
    fn set_starts(&mut self, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_system_field(value, "starts", |d| &mut d.start)
    }

    /// Start velocities (unit/s), shape `(dofs,)`: where the state starts
    /// when a demonstration starts moving (0 at rest); settable.
    #[getter]
    fn start_velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.system_field(py, |d| d.start_velocity)
    }

    #[setter]
    fn set_start_velocities(&mut self, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_system_field(value, "start_velocities", |d| &mut d.start_velocity)
    }

    /// Final (goal) velocities (unit/s), shape `(dofs,)`: 0 for a fixed goal,
    /// the velocity a moving goal moves with (Mülling et al. 2013); settable.
    #[getter]
    fn final_velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.system_field(py, |d| d.final_velocity)
    }

    #[setter]
    fn set_final_velocities(&mut self, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_system_field(value, "final_velocities", |d| &mut d.final_velocity)
    }

    /// Amplitude modifiers `a` (eq. 3.3), shape `(dofs,)`; settable.
    #[getter]
    fn amplitudes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.system_field(py, |d| d.amplitude)
    }

    #[setter]
    fn set_amplitudes(&mut self, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_system_field(value, "amplitudes", |d| &mut d.amplitude)
    }

    /// Position coupling gains κ (eq. 3.13), shape `(dofs, coupling_kernels, ext_dims)`; settable.
    #[getter]
    fn kappa<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.gains(py, false)
    }

    #[setter]
    fn set_kappa(&mut self, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_gains(value, false)
    }

    /// Velocity coupling gains δ (eq. 3.13), shape `(dofs, coupling_kernels, ext_dims)`; settable.
    #[getter]
    fn delta<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.gains(py, true)
    }

    #[setter]
    fn set_delta(&mut self, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_gains(value, true)
    }

    /// One controller running this policy: the firmware-core tick at 500 Hz,
    /// with a candidate's exploration.
    fn core(&self) -> PyResult<PyCore> {
        PyCore::new(&self.file, self.exploration)
    }

    /// The open-loop trajectory over the nominal duration, one row per 2 ms
    /// tick: `t` `(n,)`, `pos`, `vel`, `acc` `(n, dofs)`; bit-identical to
    /// `host-trainer rollout` (no exploration, no observation).
    fn rollout<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let file = self.file.clone();
        let demo = py.detach(move || reproduce(&file)).or_value_error()?;
        let (n, dofs) = (demo.len(), demo.dofs.len());
        let d = PyDict::new(py);
        d.set_item("t", output(py, &[n], demo.time.clone())?)?;
        let column = |pick: fn(&sim_harness::Channel) -> Option<&Vec<f64>>| {
            let mut values = vec![0.0; n * dofs];
            for (k, channel) in demo.dofs.iter().enumerate() {
                if let Some(series) = pick(channel) {
                    for (i, &v) in series.iter().enumerate().take(n) {
                        values[i * dofs + k] = v;
                    }
                }
            }
            values
        };
        d.set_item(
            "pos",
            output(py, &[n, dofs], column(|c| Some(&c.position)))?,
        )?;
        d.set_item(
            "vel",
            output(py, &[n, dofs], column(|c| c.velocity.as_ref()))?,
        )?;
        d.set_item(
            "acc",
            output(py, &[n, dofs], column(|c| c.acceleration.as_ref()))?,
        )?;
        Ok(d)
    }

    /// A copy (an ordinary policy even if this is a candidate).
    fn copy(&self) -> Self {
        Self {
            origin: None,
            ..self.clone()
        }
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.file == other.file && self.exploration == other.exploration
    }

    fn __repr__(&self) -> String {
        let names = self.names().join(", ");
        format!(
            "Policy(dofs=[{names}], kernels={}, coupling_kernels={}, ext_dims={}, duration={})",
            self.file.kernels,
            self.file.coupling_kernels,
            self.file.external.len(),
            self.file.duration()
        )
    }
}
