//! CMA-ES, the covariance matrix adaptation evolution strategy (Hansen's
//! standard (μ/μ_w, λ) form with cumulative step-size adaptation and rank-one
//! plus rank-μ covariance updates), on the raw returns, maximising.
//!
//! `batch` is λ, `sigma` the initial step size; μ = λ/2 with logarithmic
//! recombination weights; all other constants are Hansen's defaults.
//! Logarithms, powers and exponentials go through `libm`, as everywhere a
//! replayable run is computed, so a run gives the same bits on every platform.
//! The eigendecomposition of `C` is the cyclic Jacobi of `learn::linalg`,
//! once a generation, and all vectors and matrices are kept from one
//! generation to the next: an update allocates nothing once warm.

use firmware_core::HostParams;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use serde::{Deserialize, Serialize};
use sim_harness::RewardTransform;

use super::bookkeeping::positive_returns_into;
use super::learner::{Algorithm, Candidate, Feedback, Learner, LearnerError, Settings};
use super::linalg::symmetric_eigen;
use super::sampling::{normal, CandidatePool, SpareRows};
use super::space::ParamSpace;

/// The CMA-ES learner. Read back from a checkpoint, its sizes are checked
/// against its space, so a damaged file is refused rather than indexed out
/// of bounds.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(try_from = "CmaEsRecord")]
pub struct CmaEs {
    space: ParamSpace,
    mean: Vec<f64>,
    sigma: f64,
    /// Covariance, row-major `n × n`.
    covariance: Vec<f64>,
    path_sigma: Vec<f64>,
    path_c: Vec<f64>,
    generation: u64,
    lambda: usize,
    rng: ChaCha8Rng,
    /// The `y = B D z` of the last batch.
    pending: Vec<Vec<f64>>,
    /// The candidates' parameters, reused from batch to batch.
    #[serde(skip)]
    candidates: CandidatePool,
    /// What a batch and its update rewrite, kept from one to the next.
    #[serde(skip)]
    scratch: Scratch,
}

/// [`CmaEs`] as a checkpoint holds it, before its sizes are checked.
#[derive(Deserialize)]
struct CmaEsRecord {
    space: ParamSpace,
    mean: Vec<f64>,
    sigma: f64,
    covariance: Vec<f64>,
    path_sigma: Vec<f64>,
    path_c: Vec<f64>,
    generation: u64,
    lambda: usize,
    rng: ChaCha8Rng,
    pending: Vec<Vec<f64>>,
}

impl TryFrom<CmaEsRecord> for CmaEs {
    type Error = String;

    fn try_from(r: CmaEsRecord) -> Result<Self, Self::Error> {
        let n = r.space.len();
        let fits = r.mean.len() == n
            && Some(r.covariance.len()) == n.checked_mul(n)
            && r.path_sigma.len() == n
            && r.path_c.len() == n
            && r.pending.iter().all(|y| y.len() == n)
            && r.lambda >= 2;
        if !fits {
            return Err(format!(
                "a CMA-ES state of {n} parameters holds a mean of {}, a covariance of {}, paths of {} and {} entries, λ = {}",
                r.mean.len(),
                r.covariance.len(),
                r.path_sigma.len(),
                r.path_c.len(),
                r.lambda
            ));
        }
        Ok(Self {
            space: r.space,
            mean: r.mean,
            sigma: r.sigma,
            covariance: r.covariance,
            path_sigma: r.path_sigma,
            path_c: r.path_c,
            generation: r.generation,
            lambda: r.lambda,
            rng: r.rng,
            pending: r.pending,
            candidates: CandidatePool::default(),
            scratch: Scratch::default(),
        })
    }
}

/// The storage a batch and its update rewrite.
#[derive(Debug, Clone, Default)]
struct Scratch {
    /// The rows of the last batch, once read.
    rows: SpareRows,
    /// A candidate's standard normal draw `z`.
    z: Vec<f64>,
    /// A candidate's `m + σ y`, written before its policy is.
    trial: Vec<f64>,
    /// The batch's returns and their order, best first.
    returns: Vec<f64>,
    order: Vec<usize>,
    /// The constants, which depend on `n` and λ only.
    constants: Option<Constants>,
    /// `B D` and `C^{-1/2}` (row-major `n × n`) of the current `C`, and
    /// whether they are of it (false after an update and a resume).
    bd: Vec<f64>,
    inv_sqrt: Vec<f64>,
    factors_current: bool,
    /// The eigendecomposition's working copy of `C` and its eigenvectors
    /// (columns), `D`'s diagonal.
    eigen: Vec<f64>,
    vectors: Vec<f64>,
    d: Vec<f64>,
    /// An update's `y_w`, `C^{-1/2} y_w` and new `C`.
    y_w: Vec<f64>,
    whitened: Vec<f64>,
    next_covariance: Vec<f64>,
}

impl Scratch {
    /// `B D` and `C^{-1/2}` of `covariance` (`n × n`, row-major), unless
    /// they are current.
    fn factors(&mut self, covariance: &[f64], n: usize) {
        if self.factors_current && self.bd.len() == n * n {
            return;
        }
        self.eigen.clear();
        self.eigen.extend_from_slice(covariance);
        symmetric_eigen(&mut self.eigen, &mut self.vectors, n);
        self.d.clear();
        self.d
            .extend((0..n).map(|k| self.eigen[k * n + k].max(1e-20).sqrt()));
        self.bd.clear();
        self.bd.resize(n * n, 0.0);
        self.inv_sqrt.clear();
        self.inv_sqrt.resize(n * n, 0.0);
        for i in 0..n {
            for k in 0..n {
                self.bd[i * n + k] = self.vectors[i * n + k] * self.d[k];
            }
            for j in 0..n {
                self.inv_sqrt[i * n + j] = (0..n)
                    .map(|k| self.vectors[i * n + k] * self.vectors[j * n + k] / self.d[k])
                    .sum();
            }
        }
        self.factors_current = true;
    }
}

#[derive(Debug, Clone)]
struct Constants {
    mu: usize,
    weights: Vec<f64>,
    mu_eff: f64,
    c_sigma: f64,
    d_sigma: f64,
    c_c: f64,
    c_1: f64,
    c_mu: f64,
    chi_n: f64,
}

impl CmaEs {
    /// CMA-ES from the base policy of `space`.
    pub fn new(
        space: ParamSpace,
        settings: Settings,
        _transform: RewardTransform,
        seed: u64,
    ) -> Self {
        let n = space.len();
        let mean = space.initial();
        let mut covariance = vec![0.0; n * n];
        for i in 0..n {
            covariance[i * n + i] = 1.0;
        }
        Self {
            space,
            mean,
            sigma: settings.sigma,
            covariance,
            path_sigma: vec![0.0; n],
            path_c: vec![0.0; n],
            generation: 0,
            lambda: settings.batch.max(2),
            rng: ChaCha8Rng::seed_from_u64(seed),
            pending: Vec::new(),
            candidates: CandidatePool::default(),
            scratch: Scratch::default(),
        }
    }
}

/// Hansen's default constants for `n` parameters and λ = `lambda`.
fn constants(n: usize, lambda: usize) -> Constants {
    let mu = lambda / 2;
    let n = n as f64;
    let raw: Vec<f64> = (1..=mu)
        .map(|i| libm::log((mu as f64) + 0.5) - libm::log(i as f64))
        .collect();
    let sum: f64 = raw.iter().sum();
    let weights: Vec<f64> = raw.iter().map(|w| w / sum).collect();
    let mu_eff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
    let c_sigma = (mu_eff + 2.0) / (n + mu_eff + 5.0);
    let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (n + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
    let c_c = (4.0 + mu_eff / n) / (n + 4.0 + 2.0 * mu_eff / n);
    let c_1 = 2.0 / ((n + 1.3) * (n + 1.3) + mu_eff);
    let c_mu =
        (1.0 - c_1).min(2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((n + 2.0) * (n + 2.0) + mu_eff));
    let chi_n = n.sqrt() * (1.0 - 1.0 / (4.0 * n) + 1.0 / (21.0 * n * n));
    Constants {
        mu,
        weights,
        mu_eff,
        c_sigma,
        d_sigma,
        c_c,
        c_1,
        c_mu,
        chi_n,
    }
}

impl Learner for CmaEs {
    fn algorithm(&self) -> Algorithm {
        Algorithm::Cmaes
    }

    fn ask(&mut self) -> Vec<Candidate> {
        let mut batch = Vec::new();
        self.ask_into(&mut batch);
        batch
    }

    fn ask_into(&mut self, batch: &mut Vec<Candidate>) {
        batch.clear();
        let n = self.mean.len();
        let scratch = &mut self.scratch;
        scratch.factors(&self.covariance, n);
        scratch.rows.give_back(&mut self.pending);
        scratch.z.clear();
        scratch.z.resize(n, 0.0);
        for _ in 0..self.lambda {
            for z in scratch.z.iter_mut() {
                *z = normal(&mut self.rng);
            }
            let mut row = scratch.rows.take();
            row.extend(
                scratch
                    .bd
                    .chunks_exact(n.max(1))
                    .map(|bd_i| bd_i.iter().zip(&scratch.z).map(|(b, z)| b * z).sum::<f64>()),
            );
            self.pending.push(row);
        }
        for (k, y) in self.pending.iter().enumerate() {
            scratch.trial.clear();
            scratch
                .trial
                .extend(self.mean.iter().zip(y).map(|(m, y)| m + self.sigma * y));
            batch.push(self.candidates.candidate(k, &self.space, &scratch.trial));
        }
    }

    fn tell(&mut self, feedback: &[Feedback]) -> Result<(), LearnerError> {
        super::bookkeeping::check_batch(self.pending.len(), feedback.len())?;
        let scratch = &mut self.scratch;
        let returns = &mut scratch.returns;
        positive_returns_into("CMA-ES", feedback, RewardTransform::None, false, returns)?;
        let n = self.mean.len();
        let k = scratch
            .constants
            .take()
            .unwrap_or_else(|| constants(n, self.lambda));
        let order = &mut scratch.order;
        order.clear();
        order.extend(0..returns.len());
        order.sort_by(|&a, &b| returns[b].total_cmp(&returns[a]).then(a.cmp(&b)));
        let ys = &self.pending;
        let y_w = &mut scratch.y_w;
        y_w.clear();
        y_w.resize(n, 0.0);
        for (w, &i) in k.weights.iter().zip(order.iter().take(k.mu)) {
            for (acc, y) in y_w.iter_mut().zip(&ys[i]) {
                *acc += y * *w;
            }
        }
        for (m, y) in self.mean.iter_mut().zip(y_w.iter()) {
            *m += self.sigma * y;
        }
        scratch.factors(&self.covariance, n);
        let y_w = &scratch.y_w;
        scratch.whitened.clear();
        scratch.whitened.extend(
            scratch
                .inv_sqrt
                .chunks_exact(n.max(1))
                .map(|row| row.iter().zip(y_w).map(|(a, y)| a * y).sum::<f64>()),
        );
        let c_s = (k.c_sigma * (2.0 - k.c_sigma) * k.mu_eff).sqrt();
        for (p, w) in self.path_sigma.iter_mut().zip(&scratch.whitened) {
            *p = *p * (1.0 - k.c_sigma) + w * c_s;
        }
        self.generation += 1;
        let norm = self.path_sigma.iter().map(|p| p * p).sum::<f64>().sqrt();
        let denom = (1.0 - libm::pow(1.0 - k.c_sigma, 2.0 * self.generation as f64)).sqrt();
        let h_sigma = if norm / denom < (1.4 + 2.0 / (n as f64 + 1.0)) * k.chi_n {
            1.0
        } else {
            0.0
        };
        let c_p = h_sigma * (k.c_c * (2.0 - k.c_c) * k.mu_eff).sqrt();
        for (p, y) in self.path_c.iter_mut().zip(y_w) {
            *p = *p * (1.0 - k.c_c) + y * c_p;
        }
        let pc = &self.path_c;
        let keep = (1.0 - h_sigma) * k.c_c * (2.0 - k.c_c);
        let c = &mut scratch.next_covariance;
        c.clear();
        c.extend(self.covariance.iter().enumerate().map(|(at, &old)| {
            let (row, col) = (at / n, at % n);
            old * (1.0 - k.c_1 - k.c_mu) + (pc[row] * pc[col] + old * keep) * k.c_1
        }));
        for (w, &i) in k.weights.iter().zip(scratch.order.iter().take(k.mu)) {
            let (y, scale) = (&self.pending[i], k.c_mu * w);
            for (row, &y_row) in y.iter().enumerate() {
                for (col, &y_col) in y.iter().enumerate() {
                    c[row * n + col] += (y_row * y_col) * scale;
                }
            }
        }
        // Keep C exactly symmetric against rounding.
        for row in 0..n {
            for col in 0..n {
                self.covariance[row * n + col] = (c[row * n + col] + c[col * n + row]) * 0.5;
            }
        }
        scratch.factors_current = false;
        self.sigma *= libm::exp((k.c_sigma / k.d_sigma) * (norm / k.chi_n - 1.0));
        scratch.constants = Some(k);
        scratch.rows.give_back(&mut self.pending);
        Ok(())
    }

    fn mean(&self) -> HostParams {
        self.space.params(&self.mean)
    }

    fn mean_into(&self, params: &mut HostParams) {
        self.space.write_params(&self.mean, params)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_checkpointed_state_of_the_wrong_size_is_refused() {
        let init = crate::tasks::initial_policy(sim_harness::TaskId::Reach).unwrap();
        let space = ParamSpace::new(&init, crate::learn::ParamKindSet::WEIGHTS).unwrap();
        let settings = super::super::tuning::settings(
            sim_harness::TaskId::Reach,
            Algorithm::Cmaes,
            space.len(),
        );
        let mut learner = CmaEs::new(space, settings, RewardTransform::None, 3);
        let _ = learner.ask();
        let text = serde_json::to_string(&learner).unwrap();
        let back: CmaEs = serde_json::from_str(&text).unwrap();
        assert_eq!(back.covariance, learner.covariance);
        let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
        value["covariance"].as_array_mut().unwrap().pop();
        let err = serde_json::from_value::<CmaEs>(value).unwrap_err();
        assert!(err.to_string().contains("a covariance of 99"), "{err}");
        let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
        value["pending"][0].as_array_mut().unwrap().push(1.0.into());
        assert!(serde_json::from_value::<CmaEs>(value).is_err());
    }
}
