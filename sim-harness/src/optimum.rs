//! The best return a primitive can represent on the benchmark tasks, found by
//! direct numerical optimisation (the thesis used MATLAB's `fminunc`, Fig. 4.5).
//!
//! On `reach` and `via-point` the plant tracks the primitive exactly and the
//! primitive's trajectory is linear in its shape weights, so the return is a
//! quadratic function of the weights. The optimiser identifies that quadratic
//! by central finite differences of full rollouts of the core itself (not a
//! model of it) and takes Newton steps until the return stops improving; the
//! reported optimum is the return of an actual rollout at the final weights.

use firmware_core::{default_constants, HostParams, HostPolicy, PolicyShape};
use nalgebra::{DMatrix, DVector};

use crate::rollout::{rollout_cached_into, PhaseCache, RolloutBuffers, RolloutOptions};
use crate::tasks::reach::Benchmark;

/// The optimum of a benchmark task over its shape weights.
#[derive(Debug, Clone, PartialEq)]
pub struct Optimum {
    /// The optimal parameters.
    pub params: HostParams,
    /// Their return `Σ rₜ` (negative).
    pub raw_return: f64,
    /// Newton steps taken.
    pub iterations: usize,
}

/// The zero-weight primitive of a benchmark task: start 0, goal `g`, no shape.
pub fn benchmark_params(task: &Benchmark) -> HostParams {
    let c = task.constants();
    let shape = PolicyShape {
        dofs: 1,
        kernels: c.kernels,
        coupling_kernels: 0,
        ext_dims: 0,
    };
    let mut p = HostParams::zeroed(shape, default_constants(c.duration as f32));
    p.dofs[0].goal = c.goal as f32;
    p
}

/// Rollouts of the benchmark primitive with other shape weights, all in one
/// policy, one phase table and one set of buffers (a few hundred rollouts per
/// Newton step): the returns of fresh rollouts, bit for bit.
struct Evaluator<'a> {
    task: &'a Benchmark,
    params: HostParams,
    policy: Option<HostPolicy>,
    cache: PhaseCache,
    buffers: RolloutBuffers,
}

impl<'a> Evaluator<'a> {
    fn new(task: &'a Benchmark) -> Self {
        Self {
            task,
            params: benchmark_params(task),
            policy: None,
            cache: PhaseCache::new(),
            buffers: RolloutBuffers::default(),
        }
    }

    /// The return `Σ rₜ` with weights `w`, −∞ for weights the core refuses.
    fn value(&mut self, w: &DVector<f64>) -> f64 {
        write_weights(&mut self.params, w);
        let policy = match self.policy.as_mut() {
            Some(policy) => policy.load(&self.params).map(|()| policy),
            None => HostPolicy::new(self.params.clone()).map(|p| self.policy.insert(p)),
        };
        let Ok(policy) = policy else {
            return f64::NEG_INFINITY;
        };
        let options = RolloutOptions::default();
        match rollout_cached_into(
            self.task,
            policy,
            &mut self.cache,
            &options,
            &mut self.buffers,
        ) {
            Ok(_) => self.buffers.rewards.iter().sum(),
            Err(_) => f64::NEG_INFINITY,
        }
    }
}

fn with_weights(base: &HostParams, w: &DVector<f64>) -> HostParams {
    let mut p = base.clone();
    write_weights(&mut p, w);
    p
}

/// The primitive's shape weights set to `w`.
fn write_weights(params: &mut HostParams, w: &DVector<f64>) {
    for (slot, v) in params.dofs[0].weights.iter_mut().zip(w.iter()) {
        *slot = *v as f32;
    }
}

/// The gradient and Hessian of `r` at `w` by central differences of step
/// `h` along each axis.
fn central_differences(
    r: &mut impl FnMut(&DVector<f64>) -> f64,
    w: &DVector<f64>,
    h: f64,
) -> (DVector<f64>, DMatrix<f64>) {
    let n = w.len();
    let unit = |i: usize| DVector::<f64>::from_fn(n, |k, _| if k == i { h } else { 0.0 });
    let r0 = r(w);
    let plus: Vec<f64> = (0..n).map(|i| r(&(w + unit(i)))).collect();
    let minus: Vec<f64> = (0..n).map(|i| r(&(w - unit(i)))).collect();
    let gradient = DVector::from_fn(n, |i, _| (plus[i] - minus[i]) / (2.0 * h));
    let mut hessian = DMatrix::<f64>::zeros(n, n);
    for i in 0..n {
        hessian[(i, i)] = (plus[i] - 2.0 * r0 + minus[i]) / (h * h);
        for j in (i + 1)..n {
            let (ei, ej) = (unit(i), unit(j));
            let v = (r(&(w + &ei + &ej)) - r(&(w + &ei - &ej)) - r(&(w - &ei + &ej))
                + r(&(w - &ei - &ej)))
                / (4.0 * h * h);
            hessian[(i, j)] = v;
            hessian[(j, i)] = v;
        }
    }
    (gradient, hessian)
}

/// `task`'s return `Σ rₜ` with its primitive's shape weights `w` (−∞ for
/// weights the core refuses).
pub fn benchmark_return(task: &Benchmark, w: &DVector<f64>) -> f64 {
    Evaluator::new(task).value(w)
}

/// The Hessian of `task`'s return in its primitive's shape weights at `w`,
/// by central differences of rollouts with step `h` (the return is
/// quadratic in them, so `h` only has to be large next to the core's f32
/// rounding): how ill-conditioned the benchmark is for a learner.
pub fn benchmark_hessian(task: &Benchmark, w: &DVector<f64>, h: f64) -> DMatrix<f64> {
    let mut evaluator = Evaluator::new(task);
    central_differences(&mut |x| evaluator.value(x), w, h).1
}

/// Maximises the return of `task` over the shape weights of its primitive.
pub fn benchmark_optimum(task: &Benchmark) -> Optimum {
    let base = benchmark_params(task);
    let n = usize::from(task.constants().kernels);
    let mut w = DVector::<f64>::zeros(n);
    let mut evaluator = Evaluator::new(task);
    let mut best = evaluator.value(&w);
    let mut iterations = 0;
    // The return is quadratic, so differences are exact up to the core's f32
    // rounding; a large step keeps that rounding small next to the curvature.
    let h = 20.0;
    for _ in 0..20 {
        let mut r = |x: &DVector<f64>| evaluator.value(x);
        let (gradient, hessian) = central_differences(&mut r, &w, h);
        let Some(step) = hessian.clone().lu().solve(&(-&gradient)) else {
            break;
        };
        // Backtracking along the Newton direction guards against the
        // rounding in poorly excited directions.
        let mut improved = false;
        let mut scale = 1.0;
        for _ in 0..12 {
            let candidate = &w + &step * scale;
            let value = r(&candidate);
            if value > best + 1e-12 * best.abs() {
                best = value;
                w = candidate;
                improved = true;
                break;
            }
            scale *= 0.5;
        }
        if !improved {
            break;
        }
        iterations += 1;
    }
    Optimum {
        params: with_weights(&base, &w),
        raw_return: best,
        iterations,
    }
}
