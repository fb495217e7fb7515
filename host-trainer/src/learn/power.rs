//! PoWER, Policy learning by Weighting Exploration with the Returns (Alg. 2.5).
//!
//! Parameter-space exploration `θ + ε` held for the whole rollout; the update
//!
//! `θᵢ ← θᵢ + Σ_m Σ_t aᵢ(t) εᵢ^m Q^m(t) / Σ_m Σ_t aᵢ(t) Q^m(t)`
//!
//! runs over the best rollouts seen so far (importance sampling by keeping
//! the `memory` best, default 10; low-importance rollouts are discarded),
//! with `ε^m = θ^m − θ` measured from the *current* mean, `Q` the reward-to-go
//! and `aᵢ(t)` the parameter's basis activation (see [`super::space`]). With
//! returns made positive as `exp(R)`, `Q^m = exp(R^m − R_best)`: the common
//! factor cancels in the ratio and keeps the weights from underflowing.
//!
//! The sums over the ticks do not depend on the current mean: each
//! rollout's `Wᵢ^m = Σ_t aᵢ(t) Q^m(t)` (with `exp(R)`, `Σ_t aᵢ(t)` and the
//! factor `exp(R^m − R_best)` applied at the update) is computed once, when
//! the rollout is offered to the memory, so an update costs
//! `memory × parameters`, not `memory × parameters × ticks`.
//! Optionally the exploration variance is re-estimated from the same
//! weighted rollouts, per group `G` of parameters (one dof's parameters of
//! one kind: its shape weights, its `κ`, its `δ`, …):
//! `c_G² = Σ_{i∈G} Σ aᵢ Q (εᵢ/σ₀ᵢ)² / Σ_{i∈G} Σ aᵢ Q` and `σᵢ = c_G σ₀ᵢ`,
//! with `c_G` kept in [[`VARIANCE_FLOOR`], 1], `εᵢ` each rollout's
//! exploration *as drawn* (from the mean it was drawn around) and `σ₀` the
//! initial σ. Measured from the updated mean instead (as Kober's published
//! sample does), the best rollout's `ε` is nearly zero right after the mean
//! moved to it, and σ collapses before anything succeeds. As drawn, `c`
//! stays near 1 while better rollouts are those that explored in the right
//! direction, and shrinks once they are those that explored least, i.e.
//! once the mean sits where the reward is. Pooling a group keeps the
//! estimate from being one rollout's noise: per parameter, the estimate
//! from the few rollouts that carry the weight is about one squared draw
//! (median 0.45 σ²), and σ would shrink from noise alone.
//! Each parameter's σ is the setting times its unit
//! ([`ParamSpace::unit`]: 1 but for coupling gains explored in physical units).

use firmware_core::{HostParams, ParamKind};
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use serde::{Deserialize, Serialize};
use sim_harness::RewardTransform;

use super::bookkeeping::{reward_to_go_into, BestRollouts, Remembered};
use super::exploration::{Exploration, Model};
use super::learner::{
    Algorithm, Candidate, Covariance, Feedback, Learner, LearnerError, Settings, SuccessCriterion,
    SuccessRule, VarianceRule,
};
use super::sampling::{gaussian_around_into, CandidatePool};
use super::space::ParamSpace;

/// The smallest exploration the variance adaptation shrinks to, as a
/// fraction of the initial σ (Kober's published sample clips at 0.1).
pub const VARIANCE_FLOOR: f64 = 0.1;

/// The PoWER learner.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Power {
    space: ParamSpace,
    theta: Vec<f64>,
    sigma: Vec<f64>,
    initial_sigma: f64,
    settings: Settings,
    transform: RewardTransform,
    rng: ChaCha8Rng,
    memory: BestRollouts,
    pending: Vec<Vec<f64>>,
    /// Whether the first pending candidate is the unexplored start, which
    /// is no draw of the exploration (the others were drawn around `theta`,
    /// which does not move before they are told).
    #[serde(default)]
    pending_unexplored: bool,
    /// The success rule's factor on σ ([`Settings::success_rule`]; 1 without it).
    #[serde(default = "one", skip_serializing_if = "is_one")]
    scale: f64,
    /// The learned exploration covariance ([`Settings::covariance`]; none without it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    covariance: Option<Exploration>,
    /// The candidates' parameters, reused from batch to batch.
    #[serde(skip)]
    candidates: CandidatePool,
    /// Storage the learner reuses from rollout to rollout, so that asking
    /// and telling allocate nothing once it is warm; what it holds never
    /// reaches a result.
    #[serde(skip)]
    scratch: Scratch,
}

fn one() -> f64 {
    1.0
}

fn is_one(x: &f64) -> bool {
    *x == 1.0
}

/// [`Power`]'s reusable storage.
#[derive(Debug, Clone, Default)]
struct Scratch {
    /// Rollouts the memory let go of: their vectors hold the next ones.
    released: Vec<Remembered>,
    /// Parameter vectors for the next candidates.
    thetas: Vec<Vec<f64>>,
    /// The remembered rollouts' factors `Q` at an update.
    factors: Vec<f64>,
    /// A rollout's reward-to-go.
    reward_to_go: Vec<f64>,
    /// The variance adaptation's sums per group.
    pooled: Vec<((u8, ParamKind), f64, f64)>,
    /// A draw's standard normal deviates, with a learned covariance.
    deviates: Vec<f64>,
    /// The covariance's reward-weighted estimate, and the covariance before
    /// an update (kept if the update's factorisation fails).
    estimate: Vec<f64>,
    previous: Vec<f64>,
}

impl Scratch {
    /// Storage for a candidate's `θ`: a spare one, or a released rollout's.
    fn theta(&mut self) -> Vec<f64> {
        if let Some(theta) = self.thetas.pop() {
            return theta;
        }
        self.released
            .iter_mut()
            .rev()
            .find(|r| r.theta.capacity() > 0)
            .map(|r| std::mem::take(&mut r.theta))
            .unwrap_or_default()
    }

    /// The rollout of `theta` to be remembered, in a released rollout's
    /// storage (whose own `θ` is kept as a spare) or in a new one.
    fn rollout(&mut self, theta: Vec<f64>) -> Remembered {
        let Some(mut rollout) = self.released.pop() else {
            return Remembered {
                theta,
                weights: Vec::new(),
                value: 0.0,
                explored: Vec::new(),
                offered: 0,
                success: None,
            };
        };
        let spare = std::mem::replace(&mut rollout.theta, theta);
        if spare.capacity() > 0 {
            self.thetas.push(spare);
        }
        rollout
    }
}

impl Power {
    /// PoWER from the base policy of `space`.
    pub fn new(
        space: ParamSpace,
        settings: Settings,
        transform: RewardTransform,
        seed: u64,
    ) -> Self {
        let theta = space.initial();
        let sigma: Vec<f64> = space.units().iter().map(|u| settings.sigma * u).collect();
        let covariance = (!settings.covariance.is_off()).then(|| {
            let mut exploration = Exploration::diagonal(&sigma);
            if settings.covariance == Covariance::Quadratic {
                exploration.model = Some(Model::new(sigma.len()));
            }
            exploration
        });
        Self {
            sigma,
            initial_sigma: settings.sigma,
            theta,
            space,
            settings,
            transform,
            rng: ChaCha8Rng::seed_from_u64(seed),
            memory: BestRollouts::forgetting(settings.memory, settings.window),
            pending: Vec::new(),
            pending_unexplored: false,
            scale: 1.0,
            covariance,
            candidates: CandidatePool::default(),
            scratch: Scratch::default(),
        }
    }

    /// The current exploration standard deviations, before the success
    /// rule's factor ([`Self::scale`]).
    pub fn sigma(&self) -> &[f64] {
        &self.sigma
    }

    /// The success rule's factor on σ (1 without the rule).
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// The current mean `θ`.
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }

    /// The factors `Q` of the remembered rollouts' weights, best first: for
    /// returns `exp(R)`, `exp(R − R_best)`; for returns as they are, 1, or
    /// `exp(β (R − R_best))` with a sharpness `β` ([`Settings::sharpness`]).
    fn factors(&self, factors: &mut Vec<f64>) {
        let entries = self.memory.entries();
        let best = entries.first().map_or(0.0, |e| e.value);
        factors.clear();
        let sharpness = self.settings.sharpness;
        factors.extend(entries.iter().map(|e| match self.transform {
            RewardTransform::ExpOfReturn => libm::exp(e.value - best),
            RewardTransform::None if sharpness > 0.0 => libm::exp(sharpness * (e.value - best)),
            RewardTransform::None => 1.0,
        }));
    }

    fn update(&mut self) {
        let mut factors = std::mem::take(&mut self.scratch.factors);
        self.factors(&mut factors);
        let entries = self.memory.entries();
        for (i, theta) in self.theta.iter_mut().enumerate() {
            let (mut num, mut den) = (0.0, 0.0);
            for (e, &q) in entries.iter().zip(&factors) {
                let (Some(&t), Some(&w)) = (e.theta.get(i), e.weights.get(i)) else {
                    continue;
                };
                let weight = q * w;
                num += (t - *theta) * weight;
                den += weight;
            }
            if den > 0.0 && den.is_finite() {
                *theta += num / den;
            }
        }
        if self.settings.adapt_variance {
            self.adapt_variance(&factors);
        }
        self.learn_covariance(&factors);
        self.scratch.factors = factors;
        self.fit_model();
    }

    /// [`Covariance::Quadratic`]: every `2n` updates once enough rollouts
    /// ran, `Σ` from the model fitted around the current mean.
    fn fit_model(&mut self) {
        let n = self.theta.len();
        let Some(cov) = self.covariance.as_mut() else {
            return;
        };
        let Some(model) = cov.model.as_mut() else {
            return;
        };
        model.since_fit += 1;
        if model.values.len() < Model::terms(n) + n || model.since_fit < (2 * n).max(1) {
            return;
        }
        model.since_fit = 0;
        let mut sigma = std::mem::take(&mut model.work.sigma);
        sigma.clear();
        sigma.extend((0..n).map(|i| self.initial_sigma * self.space.unit(i)));
        let shaped = model.shape(&self.theta, &sigma);
        model.work.sigma = sigma;
        if !shaped || cov.n != n {
            return;
        }
        cov.adopt_model_shape();
    }

    /// With a learned covariance, `Σ ← (1 − η) Σ + η Σ_w` from the remembered
    /// rollouts' explorations as drawn (the unexplored start has none),
    /// each weighted by `Q^m` times its mean `Wᵢ^m` ([`Settings::covariance`]).
    fn learn_covariance(&mut self, factors: &[f64]) {
        let Some(rate) = self.settings.covariance.rate() else {
            return;
        };
        let Some(cov) = self.covariance.as_mut() else {
            return;
        };
        let n = cov.n;
        let mut estimate = std::mem::take(&mut self.scratch.estimate);
        estimate.clear();
        estimate.resize(n * n, 0.0);
        let mut den = 0.0;
        let ranked = self.settings.covariance.ranked();
        let explored = self
            .memory
            .entries()
            .iter()
            .filter(|e| e.explored.len() == n && !e.weights.is_empty())
            .count();
        let mut rank = 0;
        for (e, &q) in self.memory.entries().iter().zip(factors) {
            if e.explored.len() != n || e.weights.is_empty() {
                continue;
            }
            rank += 1;
            let w = if ranked {
                libm::log(explored as f64 + 0.5) - libm::log(rank as f64)
            } else {
                q * e.weights.iter().sum::<f64>() / e.weights.len() as f64
            };
            if !(w > 0.0 && w.is_finite()) {
                continue;
            }
            den += w;
            for (i, a) in e.explored.iter().enumerate() {
                for (j, b) in e.explored[..=i].iter().enumerate() {
                    estimate[i * n + j] += w * a * b;
                }
            }
        }
        if den > 0.0 && den.is_finite() {
            let keep_determinant = matches!(self.settings.covariance, Covariance::Shape { .. });
            cov.blend(
                &estimate,
                den,
                rate,
                keep_determinant,
                &mut self.scratch.previous,
            );
        }
        self.scratch.estimate = estimate;
    }

    /// `σᵢ = c_G σ₀ᵢ` from the remembered rollouts' explorations as drawn,
    /// pooled over each group `G` (a dof's parameters of one kind), each in
    /// units of its initial σ, so the estimate is not one rollout's noise.
    fn adapt_variance(&mut self, factors: &[f64]) {
        let group = |space: &ParamSpace, i: usize| {
            let index = space.index(i);
            (index.dof, index.kind)
        };
        let entries = self.memory.entries();
        let mut pooled = std::mem::take(&mut self.scratch.pooled);
        pooled.clear();
        for i in 0..self.theta.len() {
            let start = self.initial_sigma * self.space.unit(i);
            let (mut var, mut den) = (0.0, 0.0);
            for (e, &q) in entries.iter().zip(factors) {
                let (Some(&drawn), Some(&w)) = (e.explored.get(i), e.weights.get(i)) else {
                    continue;
                };
                let weight = q * w;
                var += (drawn / start) * (drawn / start) * weight;
                den += weight;
            }
            let key = group(&self.space, i);
            match pooled.iter_mut().find(|g| g.0 == key) {
                Some(g) => {
                    g.1 += var;
                    g.2 += den;
                }
                None => pooled.push((key, var, den)),
            }
        }
        for i in 0..self.sigma.len() {
            let key = group(&self.space, i);
            let Some(&(_, var, den)) = pooled.iter().find(|g| g.0 == key) else {
                continue;
            };
            if !(den > 0.0 && den.is_finite()) {
                continue;
            }
            let pooled_var = var / den;
            let estimate = match self.settings.variance_rule {
                VarianceRule::Pooled => pooled_var,
                VarianceRule::Diagonal { prior } => {
                    self.diagonal_variance(i, factors, pooled_var, prior)
                }
            };
            let scale = estimate.sqrt().clamp(VARIANCE_FLOOR, 1.0);
            if let Some(sigma) = self.sigma.get_mut(i) {
                *sigma = scale * self.initial_sigma * self.space.unit(i);
            }
        }
        self.scratch.pooled = pooled;
    }

    /// Parameter `i`'s `c_i² = (n v_i + prior c_G²) / (n + prior)`: its own
    /// weighted mean square `v_i` of the explorations as drawn (in units of
    /// the initial σ) from `n = 1 / Σ ω²` effective rollouts, shrunk toward
    /// the group's pooled `c_G²` with `prior` pseudo-rollouts.
    fn diagonal_variance(&self, i: usize, factors: &[f64], pooled: f64, prior: f64) -> f64 {
        let start = self.initial_sigma * self.space.unit(i);
        let (mut var, mut den, mut squares) = (0.0, 0.0, 0.0);
        for (e, &q) in self.memory.entries().iter().zip(factors) {
            let (Some(&drawn), Some(&w)) = (e.explored.get(i), e.weights.get(i)) else {
                continue;
            };
            let weight = q * w;
            var += (drawn / start) * (drawn / start) * weight;
            den += weight;
            squares += weight * weight;
        }
        if !(den > 0.0 && den.is_finite() && squares > 0.0) {
            return pooled;
        }
        let own = var / den;
        let n = den * den / squares;
        (n * own + prior * pooled) / (n + prior)
    }

    /// The success rule after rollouts returning `values` were remembered: once
    /// the memory is full and every remembered rollout is within the rule's
    /// ratio of the best, each rollout near the best grows the factor on σ
    /// and each one that is not shrinks it.
    fn success_rule(&mut self, rule: SuccessRule, values: impl Iterator<Item = f64>) {
        let transform = self.transform;
        let entries = self.memory.entries();
        let Some(best) = entries.first().map(|e| e.value) else {
            return;
        };
        let relative = move |value: f64| match transform {
            RewardTransform::ExpOfReturn => libm::exp(value - best),
            RewardTransform::None if best > 0.0 => value / best,
            RewardTransform::None => 1.0,
        };
        let quorum = match rule.quorum {
            0 => self.settings.memory,
            k => k.min(self.settings.memory),
        };
        let mut near = entries.iter().take(quorum);
        if !(entries.len() >= quorum && near.all(|e| relative(e.value) >= rule.ratio)) {
            return;
        }
        for v in values {
            self.count_towards_rule(rule, relative(v) >= rule.ratio);
        }
    }

    /// One exploratory rollout of the success rule: a good one grows the
    /// factor on σ by `exp(step (1 − target) / target)`, any other shrinks
    /// it by `exp(−step)`, so it settles where a fraction `target` are good.
    fn count_towards_rule(&mut self, rule: SuccessRule, good: bool) {
        let step = if good {
            rule.step * (1.0 - rule.target) / rule.target
        } else {
            -rule.step
        };
        self.scale = (self.scale * libm::exp(step)).clamp(VARIANCE_FLOOR, 1.0);
    }

    /// The success rule on the task's own success, after rollouts that
    /// succeeded or not (`successes`) were remembered: once at least the
    /// rule's quorum of the remembered rollouts succeeded (the whole memory
    /// for a quorum of 0), each successful rollout grows the factor on σ and
    /// each failed one shrinks it; one whose success is unknown does not.
    fn task_success_rule(
        &mut self,
        rule: SuccessRule,
        successes: impl Iterator<Item = Option<bool>>,
    ) {
        let quorum = match rule.quorum {
            0 => self.settings.memory,
            k => k,
        };
        let entries = self.memory.entries();
        let succeeded = entries.iter().filter(|e| e.success == Some(true)).count();
        if succeeded < quorum {
            return;
        }
        for success in successes.flatten() {
            self.count_towards_rule(rule, success);
        }
    }

    /// `Wᵢ = Σ_t aᵢ(t) Q(t)` of a rollout with `rewards`, per parameter,
    /// written over `weights`.
    fn weights(&mut self, rewards: &[f64], weights: &mut Vec<f64>) {
        let ticks = rewards.len();
        match self.transform {
            // Q(t) = exp(R) at every tick: the factor is applied at the
            // update, and `Σ_t aᵢ(t)` is the same for every rollout, summed
            // once with the features.
            RewardTransform::ExpOfReturn => {
                weights.clear();
                weights.extend_from_slice(self.space.activation_sums(ticks));
            }
            RewardTransform::None => {
                let mut q = std::mem::take(&mut self.scratch.reward_to_go);
                reward_to_go_into(rewards, RewardTransform::None, &mut q);
                self.space.activation_weighted_sums_into(&q, weights);
                self.scratch.reward_to_go = q;
            }
        }
    }
}

impl Learner for Power {
    fn algorithm(&self) -> Algorithm {
        Algorithm::Power
    }

    fn ask(&mut self) -> Vec<Candidate> {
        let mut batch = Vec::new();
        self.ask_into(&mut batch);
        batch
    }

    fn ask_into(&mut self, batch: &mut Vec<Candidate>) {
        // Let go of the last batch first, so its policies are rewritten in
        // place; a pending θ not yet told is released the same way.
        batch.clear();
        self.scratch.thetas.append(&mut self.pending);
        let first = self.memory.entries().is_empty();
        self.pending_unexplored = first && self.settings.remember_initial;
        if self.pending_unexplored {
            let mut theta = self.scratch.theta();
            theta.clear();
            theta.extend_from_slice(&self.theta);
            self.pending.push(theta);
        }
        for _ in 0..self.settings.batch {
            let mut theta = self.scratch.theta();
            let (sigma, scale) = (&self.sigma, self.scale);
            match &self.covariance {
                Some(cov) => cov.draw_into(
                    &self.theta,
                    scale,
                    &mut self.rng,
                    &mut self.scratch.deviates,
                    &mut theta,
                ),
                None => gaussian_around_into(
                    &self.theta,
                    |k| sigma[k] * scale,
                    &mut self.rng,
                    &mut theta,
                ),
            }
            self.pending.push(theta);
        }
        batch.extend(
            self.pending
                .iter()
                .enumerate()
                .map(|(k, theta)| self.candidates.candidate(k, &self.space, theta)),
        );
    }

    fn tell(&mut self, feedback: &[Feedback]) -> Result<(), LearnerError> {
        super::bookkeeping::check_batch(self.pending.len(), feedback.len())?;
        for (i, f) in feedback.iter().enumerate() {
            if f.rewards.iter().any(|r| !r.is_finite()) {
                return Err(LearnerError::NonFiniteReward(i));
            }
            if self.transform == RewardTransform::None {
                if let Some(&r) = f.rewards.iter().find(|r| **r < 0.0) {
                    return Err(LearnerError::NonPositiveReturn {
                        learner: "PoWER",
                        candidate: i,
                        value: r,
                    });
                }
            }
        }
        let mut pending = std::mem::take(&mut self.pending);
        let unexplored = std::mem::take(&mut self.pending_unexplored);
        // The exploration as drawn is recorded before the success rule's
        // factor, so the variance adaptation estimates what it would draw.
        let scale = self.scale;
        for (k, (theta, f)) in pending.drain(..).zip(feedback).enumerate() {
            let mut rollout = self.scratch.rollout(theta);
            rollout.value = f.total_return();
            if let Some(model) = self.covariance.as_mut().and_then(|c| c.model.as_mut()) {
                model.push(&rollout.theta, rollout.value);
                if !(unexplored && k == 0) {
                    let best = self.memory.entries().first().map(|e| e.value);
                    let n = rollout.theta.len();
                    model.count(best.is_none_or(|b| rollout.value >= b), n);
                }
            }
            self.weights(&f.rewards, &mut rollout.weights);
            rollout.explored.clear();
            let drawn = (self.settings.adapt_variance || self.covariance.is_some())
                && !(unexplored && k == 0);
            if drawn {
                let explored = rollout
                    .theta
                    .iter()
                    .zip(&self.theta)
                    .map(|(t, m)| (t - m) / scale);
                rollout.explored.extend(explored);
            }
            rollout.success = match self.settings.success_rule {
                Some(r) if r.criterion == SuccessCriterion::Task => f.success,
                _ => None,
            };
            self.memory
                .offer_returning(rollout, &mut self.scratch.released);
        }
        // The batch's outer vector too is kept for the next.
        self.pending = pending;
        self.update();
        if let Some(rule) = self.settings.success_rule {
            let explored = feedback.iter().skip(usize::from(unexplored));
            match rule.criterion {
                SuccessCriterion::Return => {
                    self.success_rule(rule, explored.map(Feedback::total_return))
                }
                SuccessCriterion::Task => self.task_success_rule(rule, explored.map(|f| f.success)),
            }
        }
        Ok(())
    }

    fn mean(&self) -> HostParams {
        self.space.params(&self.theta)
    }

    fn mean_into(&self, params: &mut HostParams) {
        self.space.write_params(&self.theta, params)
    }
}
