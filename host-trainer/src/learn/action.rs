//! What the learners that explore per step in action space share (eNAC,
//! VPG, RWR): the mean `θ`, the noise seeds of the batch in flight, the
//! candidates they make, and the eligibilities of the replayed noise.

use std::sync::Arc;

use firmware_core::{Exploration, HostParams};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use serde::{Deserialize, Serialize};

use super::bookkeeping::{rollout_noise_into, Noise};
use super::learner::{Candidate, Feedback, LearnerError, Settings};
use super::sampling::CandidatePool;
use super::space::ParamSpace;

/// The mean policy and the batch in flight of an action-space learner.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ActionExplorer {
    pub(crate) space: ParamSpace,
    pub(crate) theta: Vec<f64>,
    pub(crate) settings: Settings,
    rng: ChaCha8Rng,
    #[serde(with = "super::bookkeeping::exploration_list")]
    pending: Vec<Exploration>,
    /// The candidates' parameters, reused from batch to batch.
    #[serde(skip)]
    candidates: CandidatePool,
    /// A rollout's noise, rewritten for each (never part of a result).
    #[serde(skip)]
    pub(crate) noise: Noise,
    /// The eligibilities' storage, handed out by [`Self::eligibilities`]
    /// and back by [`Self::give_back`].
    #[serde(skip)]
    eligibilities: Vec<Vec<f64>>,
    /// The storage of the last batch's explorations, handed back by
    /// [`Self::give_back_batch`] for the next batch's.
    #[serde(skip)]
    spare_batch: Vec<Exploration>,
    /// The dof of every learned parameter (the space's, computed once).
    #[serde(skip)]
    dof_of: Vec<usize>,
    /// An update's returns (scratch).
    #[serde(skip)]
    pub(crate) returns: Vec<f64>,
    /// A batch's Fisher diagonal and one rollout's (scratch).
    #[serde(skip)]
    fisher: Vec<f64>,
    #[serde(skip)]
    fisher_one: Vec<f64>,
}

impl ActionExplorer {
    /// Starts at the base policy of `space`.
    pub fn new(space: ParamSpace, settings: Settings, seed: u64) -> Self {
        Self {
            theta: space.initial(),
            space,
            settings,
            rng: ChaCha8Rng::seed_from_u64(seed),
            pending: Vec::new(),
            candidates: CandidatePool::default(),
            noise: Noise::default(),
            eligibilities: Vec::new(),
            spare_batch: Vec::new(),
            dof_of: Vec::new(),
            returns: Vec::new(),
            fisher: Vec::new(),
            fisher_one: Vec::new(),
        }
    }

    /// The mean policy with a fresh noise seed per candidate.
    pub fn ask(&mut self) -> Vec<Candidate> {
        let mut batch = Vec::new();
        self.ask_into(&mut batch);
        batch
    }

    /// [`Self::ask`] into `batch`, whose candidates it replaces, in the
    /// storage of the last batch: the same candidates, no allocation.
    pub fn ask_into(&mut self, batch: &mut Vec<Candidate>) {
        // The last batch's candidates let go of the policy first, so it is
        // rewritten in place.
        batch.clear();
        let sigma = self.settings.sigma as f32;
        if self.pending.capacity() < self.spare_batch.capacity() {
            std::mem::swap(&mut self.pending, &mut self.spare_batch);
        }
        self.pending.clear();
        for _ in 0..self.settings.batch {
            self.pending.push(Exploration {
                seed: self.rng.next_u64(),
                sigma,
            });
        }
        let params = self.candidates.params(0, &self.space, &self.theta);
        batch.extend(self.pending.iter().map(|&e| Candidate {
            params: Arc::clone(&params),
            exploration: Some(e),
        }));
    }

    /// The explorations of the batch `feedback` answers, checked and taken.
    pub fn take_batch(&mut self, feedback: &[Feedback]) -> Result<Vec<Exploration>, LearnerError> {
        super::bookkeeping::check_batch(self.pending.len(), feedback.len())?;
        Ok(std::mem::take(&mut self.pending))
    }

    /// The storage of the explorations [`Self::take_batch`] gave, back for
    /// the next batch's.
    pub fn give_back_batch(&mut self, explorations: Vec<Exploration>) {
        self.spare_batch = explorations;
    }

    /// Eligibilities `ψ^{h,n}` of every rollout of the batch, in the
    /// storage the last ones were handed back in ([`Self::give_back`]).
    pub fn eligibilities(
        &mut self,
        explorations: &[Exploration],
        feedback: &[Feedback],
    ) -> Vec<Vec<f64>> {
        let dofs = self.space.dofs();
        if self.dof_of.len() != self.space.len() {
            self.dof_of = (0..self.space.len())
                .map(|i| usize::from(self.space.index(i).dof))
                .collect();
        }
        let mut psi = std::mem::take(&mut self.eligibilities);
        let rollouts = explorations.len().min(feedback.len());
        psi.truncate(rollouts);
        psi.resize_with(rollouts, Vec::new);
        for ((&e, f), psi) in explorations.iter().zip(feedback).zip(&mut psi) {
            let ticks = f.rewards.len();
            let recorded = f.exploration_noise.as_deref();
            rollout_noise_into(e, dofs, ticks, recorded, &mut self.noise);
            let sigma2 = f64::from(e.sigma) * f64::from(e.sigma);
            self.space
                .feature_noise_sums_into(&self.noise, &self.dof_of, psi);
            for s in psi.iter_mut() {
                *s /= sigma2;
            }
        }
        psi
    }

    /// The eligibilities' storage back, for the next batch's.
    pub fn give_back(&mut self, eligibilities: Vec<Vec<f64>>) {
        self.eligibilities = eligibilities;
    }

    /// The diagonal of the Fisher information of a rollout of `ticks` ticks,
    /// `F_nn = Σ_t φ_n(t)² / σ²`: the expected square of the eligibility
    /// `ψ^n` (the noise is independent per tick), known exactly from the
    /// features, so it adds no sampling noise to the step.
    pub fn fisher_diagonal(&mut self, ticks: usize) -> Vec<f64> {
        let mut diagonal = Vec::new();
        self.fisher_diagonal_into(ticks, &mut diagonal);
        diagonal
    }

    /// [`Self::fisher_diagonal`] into `out`'s storage.
    fn fisher_diagonal_into(&mut self, ticks: usize, out: &mut Vec<f64>) {
        let sigma2 = self.settings.sigma * self.settings.sigma;
        out.clear();
        out.extend(
            self.space
                .action_features(ticks)
                .iter()
                .map(|phi| phi.iter().map(|p| p * p).sum::<f64>() / sigma2),
        );
    }

    /// The Fisher diagonal of the batch `feedback` answers: that of its
    /// rollouts' length, averaged over the rollouts when their lengths differ
    /// (a rollout stopped early carries less information).
    pub fn batch_fisher_diagonal(&mut self, feedback: &[Feedback]) -> Vec<f64> {
        self.batch_fisher_diagonal_in_place(feedback).to_vec()
    }

    /// [`Self::batch_fisher_diagonal`] in storage kept from batch to batch.
    pub fn batch_fisher_diagonal_in_place(&mut self, feedback: &[Feedback]) -> &[f64] {
        let mut mean = std::mem::take(&mut self.fisher);
        let first = feedback.first().map_or(0, |f| f.rewards.len());
        if feedback.iter().all(|f| f.rewards.len() == first) {
            self.fisher_diagonal_into(first, &mut mean);
        } else {
            let mut one = std::mem::take(&mut self.fisher_one);
            let h = feedback.len() as f64;
            mean.clear();
            mean.resize(self.space.len(), 0.0);
            for f in feedback {
                self.fisher_diagonal_into(f.rewards.len(), &mut one);
                for (m, v) in mean.iter_mut().zip(&one) {
                    *m += v / h;
                }
            }
            self.fisher_one = one;
        }
        self.fisher = mean;
        &self.fisher
    }

    /// `θ ← θ + α g`.
    pub fn step(&mut self, gradient: &[f64]) {
        for (t, g) in self.theta.iter_mut().zip(gradient) {
            *t += self.settings.learning_rate * g;
        }
    }

    /// The current mean policy.
    pub fn mean(&self) -> HostParams {
        self.space.params(&self.theta)
    }

    /// [`Learner::mean_into`](super::learner::Learner::mean_into) of the learners that explore with this.
    pub fn mean_into(&self, params: &mut HostParams) {
        self.space.write_params(&self.theta, params)
    }
}
