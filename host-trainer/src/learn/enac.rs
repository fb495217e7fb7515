//! The episodic Natural Actor-Critic (Alg. 2.3).
//!
//! Per-step Gaussian exploration on the forcing term, drawn by the core from
//! a seed and replayed here; eligibilities `ψ^{h,n} = Σ_t ε_t φ_n(t) / σ²`;
//! the natural gradient and the constant baseline from one regression,
//! `[g; R_ref] = (ΨᵀΨ)⁻¹ Ψᵀ R` with a column of ones; `θ ← θ + α g`.
//! Returns are the task's raw returns. [`Baseline::Mean`] and
//! [`Baseline::None`] replace the fitted `R_ref` by the batch's mean return
//! or nothing, for the sweep that compares them (`docs/tuning.md`).

use firmware_core::HostParams;
use serde::{Deserialize, Serialize};
use sim_harness::RewardTransform;

use super::action::ActionExplorer;
use super::bookkeeping::positive_returns_into;
use super::bookkeeping::{mean_return, Regression};
use super::learner::{Algorithm, Baseline, Candidate, Feedback, Learner, LearnerError, Settings};
use super::space::ParamSpace;

/// The eNAC learner.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Enac {
    explorer: ActionExplorer,
    /// The regression's storage, and the mean baseline's centred returns.
    #[serde(skip)]
    regression: Regression,
    #[serde(skip)]
    centred: Vec<f64>,
}

impl Enac {
    /// eNAC from the base policy of `space`.
    pub fn new(
        space: ParamSpace,
        settings: Settings,
        _transform: RewardTransform,
        seed: u64,
    ) -> Self {
        Self {
            explorer: ActionExplorer::new(space, settings, seed),
            regression: Regression::default(),
            centred: Vec::new(),
        }
    }
}

impl Learner for Enac {
    fn algorithm(&self) -> Algorithm {
        Algorithm::Enac
    }

    fn ask(&mut self) -> Vec<Candidate> {
        self.explorer.ask()
    }

    fn ask_into(&mut self, batch: &mut Vec<Candidate>) {
        self.explorer.ask_into(batch)
    }

    fn tell(&mut self, feedback: &[Feedback]) -> Result<(), LearnerError> {
        let explorations = self.explorer.take_batch(feedback)?;
        let mut returns = std::mem::take(&mut self.explorer.returns);
        positive_returns_into("eNAC", feedback, RewardTransform::None, false, &mut returns)?;
        let psi = self.explorer.eligibilities(&explorations, feedback);
        let regression = &mut self.regression;
        let gradient = match self.explorer.settings.baseline {
            Baseline::Optimal => regression
                .with_offset(&psi, &returns)
                .map(|(g, _reference)| g),
            Baseline::Mean => {
                let mean = mean_return(&returns);
                self.centred.clear();
                self.centred.extend(returns.iter().map(|r| r - mean));
                regression.without_offset(&psi, &self.centred)
            }
            Baseline::None => regression.without_offset(&psi, &returns),
        };
        if let Some(g) = gradient {
            self.explorer.step(g);
        }
        self.explorer.give_back(psi);
        self.explorer.give_back_batch(explorations);
        self.explorer.returns = returns;
        Ok(())
    }

    fn mean(&self) -> HostParams {
        self.explorer.mean()
    }

    fn mean_into(&self, params: &mut HostParams) {
        self.explorer.mean_into(params)
    }
}
