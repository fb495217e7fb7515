//! CMA-ES, the covariance matrix adaptation evolution strategy (Hansen's
//! standard (μ/μ_w, λ) form with cumulative step-size adaptation and rank-one
//! plus rank-μ covariance updates), on the raw returns, maximising.
//!
//! `batch` is λ, `sigma` the initial step size; μ = λ/2 with logarithmic
//! recombination weights; all other constants are Hansen's defaults.
//! Logarithms, powers and exponentials go through `libm`, as everywhere a
//! replayable run is computed, so a run gives the same bits on every platform.

use firmware_core::HostParams;
use nalgebra::{DMatrix, DVector};
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use serde::{Deserialize, Serialize};
use sim_harness::RewardTransform;

use super::bookkeeping::positive_returns_into;
use super::learner::{Algorithm, Candidate, Feedback, Learner, LearnerError, Settings};
use super::sampling::{normal, CandidatePool, SpareRows};
use super::space::ParamSpace;

/// The CMA-ES learner.
#[derive(Debug, Clone, Serialize, Deserialize)]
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

/// The storage a batch and its update rewrite.
#[derive(Debug, Clone)]
struct Scratch {
    /// The rows of the last batch, once read.
    rows: SpareRows,
    /// A candidate's standard normal draw `z` and its `y = B D z`.
    z: DVector<f64>,
    y: DVector<f64>,
    /// A candidate's `m + σ y`, written before its policy is.
    trial: Vec<f64>,
    /// The batch's returns and their order, best first.
    returns: Vec<f64>,
    order: Vec<usize>,
}

impl Default for Scratch {
    fn default() -> Self {
        Self {
            rows: SpareRows::default(),
            z: DVector::zeros(0),
            y: DVector::zeros(0),
            trial: Vec::new(),
            returns: Vec::new(),
            order: Vec::new(),
        }
    }
}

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

    fn constants(&self) -> Constants {
        let n = self.mean.len() as f64;
        let mu = self.lambda / 2;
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

    fn covariance_matrix(&self) -> DMatrix<f64> {
        let n = self.mean.len();
        DMatrix::from_row_slice(n, n, &self.covariance)
    }

    /// `B D` and `C^{-1/2}` from the eigendecomposition of `C`.
    fn factors(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        let c = self.covariance_matrix();
        let eigen = c.symmetric_eigen();
        let d: DVector<f64> = eigen.eigenvalues.map(|v| v.max(1e-20).sqrt());
        let b = eigen.eigenvectors;
        let bd = &b * DMatrix::from_diagonal(&d);
        let inv_sqrt = &b * DMatrix::from_diagonal(&d.map(|v| 1.0 / v)) * b.transpose();
        (bd, inv_sqrt)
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
        let (bd, _) = self.factors();
        let scratch = &mut self.scratch;
        scratch.rows.give_back(&mut self.pending);
        if scratch.z.len() != n {
            scratch.z = DVector::zeros(n);
            scratch.y = DVector::zeros(n);
        }
        for _ in 0..self.lambda {
            // In row order, as `DVector::from_fn` draws them.
            for z in scratch.z.iter_mut() {
                *z = normal(&mut self.rng);
            }
            // `&bd * z`: the same product (`gemm` with β = 0).
            bd.mul_to(&scratch.z, &mut scratch.y);
            let mut row = scratch.rows.take();
            row.extend(scratch.y.iter().copied());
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
        let mut returns = std::mem::take(&mut self.scratch.returns);
        positive_returns_into(
            "CMA-ES",
            feedback,
            RewardTransform::None,
            false,
            &mut returns,
        )?;
        let k = self.constants();
        let n = self.mean.len();
        let mut order = std::mem::take(&mut self.scratch.order);
        order.clear();
        order.extend(0..returns.len());
        order.sort_by(|&a, &b| returns[b].total_cmp(&returns[a]).then(a.cmp(&b)));
        let ys = &self.pending;
        let mut y_w = DVector::<f64>::zeros(n);
        for (w, &i) in k.weights.iter().zip(order.iter().take(k.mu)) {
            // `y_w += y · w`, entry by entry.
            for (acc, y) in y_w.iter_mut().zip(&ys[i]) {
                *acc += y * *w;
            }
        }
        for (m, y) in self.mean.iter_mut().zip(y_w.iter()) {
            *m += self.sigma * y;
        }
        let (_, inv_sqrt) = self.factors();
        let ps = DVector::from_column_slice(&self.path_sigma) * (1.0 - k.c_sigma)
            + (&inv_sqrt * &y_w) * (k.c_sigma * (2.0 - k.c_sigma) * k.mu_eff).sqrt();
        self.generation += 1;
        let norm = ps.norm();
        let denom = (1.0 - libm::pow(1.0 - k.c_sigma, 2.0 * self.generation as f64)).sqrt();
        let h_sigma = if norm / denom < (1.4 + 2.0 / (n as f64 + 1.0)) * k.chi_n {
            1.0
        } else {
            0.0
        };
        let pc = DVector::from_column_slice(&self.path_c) * (1.0 - k.c_c)
            + &y_w * (h_sigma * (k.c_c * (2.0 - k.c_c) * k.mu_eff).sqrt());
        let mut c = self.covariance_matrix() * (1.0 - k.c_1 - k.c_mu)
            + (&pc * pc.transpose()
                + self.covariance_matrix() * ((1.0 - h_sigma) * k.c_c * (2.0 - k.c_c)))
                * k.c_1;
        for (w, &i) in k.weights.iter().zip(order.iter().take(k.mu)) {
            // `c += (y yᵀ) · (c_μ w)`: each entry of `y yᵀ` is `y_r y_c`
            // exactly (`gemm` of an `n × 1` by a `1 × n` is one product).
            let (y, scale) = (&self.pending[i], k.c_mu * w);
            for (col, &y_col) in y.iter().enumerate() {
                for (row, &y_row) in y.iter().enumerate() {
                    c[(row, col)] += (y_row * y_col) * scale;
                }
            }
        }
        // Keep C exactly symmetric against rounding.
        let c = (&c + c.transpose()) * 0.5;
        self.sigma *= libm::exp((k.c_sigma / k.d_sigma) * (norm / k.chi_n - 1.0));
        self.covariance = c.transpose().iter().copied().collect();
        self.path_sigma = ps.iter().copied().collect();
        self.path_c = pc.iter().copied().collect();
        self.scratch.rows.give_back(&mut self.pending);
        self.scratch.returns = returns;
        self.scratch.order = order;
        Ok(())
    }

    fn mean(&self) -> HostParams {
        self.space.params(&self.mean)
    }

    fn mean_into(&self, params: &mut HostParams) {
        self.space.write_params(&self.mean, params)
    }
}
