//! The rollout bookkeeping every learner shares: returns, reward-to-go, the
//! memory of the best rollouts, and the replay of action noise.

use firmware_core::{Exploration, GaussianNoise};
use serde::{Deserialize, Serialize};
use sim_harness::RewardTransform;

use super::learner::{Feedback, LearnerError};
use super::linalg::MinNormLeastSquares;

/// The return of `rewards` made positive as `transform` prescribes.
pub fn transformed_return(rewards: &[f64], transform: RewardTransform) -> f64 {
    made_positive(rewards.iter().sum(), transform)
}

/// The return `sum` made positive as `transform` prescribes.
fn made_positive(sum: f64, transform: RewardTransform) -> f64 {
    match transform {
        RewardTransform::None => sum,
        RewardTransform::ExpOfReturn => libm::exp(sum),
    }
}

/// `Q(t) = Σ_{t' ≥ t} r_{t'}` for every tick (Alg. 2.5's unbiased estimate).
///
/// When the task's return is made positive as `exp(R)`, per-step rewards have
/// no positive counterpart; the transformed return is then the one terminal
/// reward and `Q(t) = exp(R)` at every tick.
pub fn reward_to_go(rewards: &[f64], transform: RewardTransform) -> Vec<f64> {
    let mut q = Vec::with_capacity(rewards.len());
    reward_to_go_into(rewards, transform, &mut q);
    q
}

/// [`reward_to_go`] written over `q`, in the storage it has.
pub fn reward_to_go_into(rewards: &[f64], transform: RewardTransform, q: &mut Vec<f64>) {
    q.clear();
    match transform {
        RewardTransform::None => {
            q.resize(rewards.len(), 0.0);
            let mut acc = 0.0;
            for (slot, r) in q.iter_mut().zip(rewards).rev() {
                acc += r;
                *slot = acc;
            }
        }
        RewardTransform::ExpOfReturn => {
            q.resize(rewards.len(), transformed_return(rewards, transform));
        }
    }
}

/// A rollout kept for reuse: where it was, what it earned.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Remembered {
    /// The parameters it ran.
    pub theta: Vec<f64>,
    /// Per learned parameter `i`, the rollout's reward-to-go weighted by the
    /// parameter's activation and summed over the ticks, `Σ_t aᵢ(t) Q(t)`,
    /// computed once when the rollout is offered (for a learner that scales
    /// `Q` by a factor of the return, without that factor).
    pub weights: Vec<f64>,
    /// Its (positive) return.
    pub value: f64,
    /// Its exploration as drawn, `θ − θ̄` with `θ̄` the mean it was drawn
    /// around (empty for a learner that does not adapt its variance).
    #[serde(default)]
    pub explored: Vec<f64>,
    /// The number the memory offered it as (1 for the first), which a
    /// memory with a window forgets it by; set by [`BestRollouts::offer`].
    #[serde(default)]
    pub offered: u64,
    /// Whether the task counted it a success, where a learner keeps that
    /// (PoWER's success rule on the task's success); `None` otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub success: Option<bool>,
}

/// The rollouts a reusing learner draws on: the best `capacity` of those
/// seen so far or, with a `window`, of the last `window` offered.
///
/// Kept forever, a rollout that was lucky once (a candidate that drew five
/// easy perturbations) stays ahead of every later one and new candidates
/// rarely enter; forgotten by age, each rollout is reused for as many
/// updates as the window lasts and is never run again.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BestRollouts {
    capacity: usize,
    /// Rollouts offered before the last `window` are forgotten (0: never).
    #[serde(default)]
    window: usize,
    /// Rollouts offered so far.
    #[serde(default)]
    offered: u64,
    /// With a window, every rollout of it, best first; without one, the
    /// best `capacity`.
    entries: Vec<Remembered>,
}

impl BestRollouts {
    /// An empty memory of the best `capacity` rollouts ever offered.
    pub fn new(capacity: usize) -> Self {
        Self::forgetting(capacity, 0)
    }

    /// An empty memory of the best `capacity` of the last `window` rollouts
    /// offered (`window` 0: never forget). A window shorter than the
    /// capacity is the capacity.
    pub fn forgetting(capacity: usize, window: usize) -> Self {
        let capacity = capacity.max(1);
        Self {
            capacity,
            window: if window == 0 { 0 } else { window.max(capacity) },
            offered: 0,
            entries: Vec::new(),
        }
    }

    /// Offers a rollout; it is kept if it is among the best. Among equal
    /// returns the older one stays ahead, so the order is deterministic.
    pub fn offer(&mut self, rollout: Remembered) {
        self.offer_returning(rollout, &mut Vec::new());
    }

    /// [`Self::offer`], with every rollout the memory lets go of (forgotten,
    /// pushed out, or the one offered when it is not kept) added to
    /// `released`, so their storage can hold later ones.
    pub fn offer_returning(&mut self, mut rollout: Remembered, released: &mut Vec<Remembered>) {
        self.offered += 1;
        rollout.offered = self.offered;
        let limit = if self.window > 0 {
            let oldest = self.offered.saturating_sub(self.window as u64);
            // In order, as `retain` would keep the rest (a few entries).
            let mut i = 0;
            while let Some(entry) = self.entries.get(i) {
                if entry.offered <= oldest {
                    released.push(self.entries.remove(i));
                } else {
                    i += 1;
                }
            }
            self.window
        } else {
            self.capacity
        };
        let at = self.entries.partition_point(|e| e.value >= rollout.value);
        if at < limit {
            self.entries.insert(at, rollout);
            if self.entries.len() > limit {
                released.extend(self.entries.drain(limit..));
            }
        } else {
            released.push(rollout);
        }
    }

    /// The rollouts an update reuses, best first.
    pub fn entries(&self) -> &[Remembered] {
        let n = self.entries.len().min(self.capacity);
        self.entries.get(..n).unwrap_or(&[])
    }

    /// The best return kept.
    pub fn best(&self) -> Option<&Remembered> {
        self.entries.first()
    }
}

/// The per-step noise `ε[t][k]` of one rollout, tick by tick, in one buffer.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Noise {
    dofs: usize,
    values: Vec<f64>,
}

impl Noise {
    /// `ε[t][k]` (0 outside the rollout).
    pub fn at(&self, tick: usize, dof: usize) -> f64 {
        if dof >= self.dofs {
            return 0.0;
        }
        self.values
            .get(tick * self.dofs + dof)
            .copied()
            .unwrap_or(0.0)
    }

    /// Every tick's deviates of `dof` (the values, dof innermost, and the
    /// stride between ticks), if the noise has that dof.
    pub fn column(&self, dof: usize) -> Option<(&[f64], usize)> {
        (dof < self.dofs).then_some((self.values.as_slice(), self.dofs))
    }

    /// Ticks of noise.
    pub fn len(&self) -> usize {
        self.values.len() / self.dofs.max(1)
    }

    /// Whether there is no tick of noise.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether every deviate is finite.
    pub fn all_finite(&self) -> bool {
        self.values.iter().all(|v| v.is_finite())
    }

    /// Every tick's deviates, one per dof.
    pub fn ticks(&self) -> impl Iterator<Item = &[f64]> {
        self.values.chunks_exact(self.dofs.max(1))
    }
}

/// The per-step noise of a rollout run with `exploration` over `ticks`
/// ticks of `dofs` dofs: the deviates its executor saw the core add
/// ([`super::learner::Feedback::exploration_noise`]) when they are there for
/// exactly these ticks and dofs, else replayed from the seed. Both are the
/// same values; reading them saves drawing the stream a second time.
pub fn rollout_noise(
    exploration: Exploration,
    dofs: usize,
    ticks: usize,
    recorded: Option<&[f32]>,
) -> Noise {
    let mut noise = Noise::default();
    rollout_noise_into(exploration, dofs, ticks, recorded, &mut noise);
    noise
}

/// [`rollout_noise`] written over `noise`, in the storage it has.
pub fn rollout_noise_into(
    exploration: Exploration,
    dofs: usize,
    ticks: usize,
    recorded: Option<&[f32]>,
    noise: &mut Noise,
) {
    noise.dofs = dofs;
    noise.values.clear();
    match recorded {
        Some(drawn) if drawn.len() == ticks * dofs => {
            noise.values.extend(drawn.iter().map(|&x| f64::from(x)));
        }
        _ => {
            let mut stream = GaussianNoise::new(exploration);
            let deviates = (0..ticks * dofs).map(|_| f64::from(stream.next_deviate()));
            noise.values.extend(deviates);
        }
    }
}

/// The per-step noise the core drew for `exploration`: one deviate per dof
/// per tick, dof 0 first, exactly as `firmware_core::Policy::tick` draws.
pub fn replay_noise(exploration: Exploration, dofs: usize, ticks: usize) -> Noise {
    rollout_noise(exploration, dofs, ticks, None)
}

/// The feedback of a `tell` must answer the candidates of the last `ask`.
pub(crate) fn check_batch(asked: usize, told: usize) -> Result<(), LearnerError> {
    if asked == told {
        Ok(())
    } else {
        Err(LearnerError::WrongBatch { asked, told })
    }
}

/// Returns of a batch made positive as the task prescribes, checked,
/// written over `returns` in the storage it has (an update's scratch).
pub(crate) fn positive_returns_into(
    learner: &'static str,
    feedback: &[Feedback],
    transform: RewardTransform,
    require_positive: bool,
    returns: &mut Vec<f64>,
) -> Result<(), LearnerError> {
    returns.clear();
    for (i, f) in feedback.iter().enumerate() {
        if f.rewards.iter().any(|r| !r.is_finite()) {
            return Err(LearnerError::NonFiniteReward(i));
        }
        let r = made_positive(f.total_return(), transform);
        if require_positive && r.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return Err(LearnerError::NonPositiveReturn {
                learner,
                candidate: i,
                value: r,
            });
        }
        returns.push(r);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reward_to_go_sums_what_is_still_to_come() {
        let q = reward_to_go(&[1.0, 0.0, 2.0, 0.5], RewardTransform::None);
        assert_eq!(q, vec![3.5, 2.5, 2.5, 0.5]);
        let q = reward_to_go(&[-1.0, -1.0], RewardTransform::ExpOfReturn);
        assert_eq!(q, vec![libm::exp(-2.0); 2]);
    }

    #[test]
    fn memory_keeps_the_best_in_order() {
        let mut m = BestRollouts::new(3);
        for (i, v) in [0.2, 0.9, 0.5, 0.1, 0.9, 0.7].into_iter().enumerate() {
            m.offer(Remembered {
                theta: vec![i as f64],
                weights: vec![],
                value: v,
                explored: vec![],
                offered: 0,
                success: None,
            });
        }
        let kept: Vec<(f64, f64)> = m.entries().iter().map(|e| (e.value, e.theta[0])).collect();
        assert_eq!(kept, vec![(0.9, 1.0), (0.9, 4.0), (0.7, 5.0)]);
    }

    #[test]
    fn a_window_forgets_the_lucky_old_rollout_and_lets_later_ones_in() {
        // Best 2 of the last 4: the 0.95 of rollout 0 is reused while it is
        // among the last four offered, then the best of the newer ones are.
        let mut m = BestRollouts::forgetting(2, 4);
        let kept =
            |m: &BestRollouts| -> Vec<f64> { m.entries().iter().map(|e| e.theta[0]).collect() };
        let mut seen = Vec::new();
        for (i, v) in [0.95, 0.2, 0.5, 0.3, 0.4, 0.1, 0.6].into_iter().enumerate() {
            m.offer(Remembered {
                theta: vec![i as f64],
                weights: vec![],
                value: v,
                explored: vec![],
                offered: 0,
                success: None,
            });
            seen.push(kept(&m));
        }
        assert_eq!(seen[3], vec![0.0, 2.0]);
        // Rollout 0 left with rollout 4; rollout 1 (0.2), rejected from
        // the best two when it came, is still in the window's record.
        assert_eq!(seen[4], vec![2.0, 4.0]);
        assert_eq!(seen[5], vec![2.0, 4.0]);
        assert_eq!(seen[6], vec![6.0, 4.0]);
    }

    #[test]
    fn a_memory_releases_every_rollout_it_lets_go_of_and_keeps_what_offer_keeps() {
        let values = [0.95, 0.2, 0.5, 0.3, 0.4, 0.1, 0.6, 0.6, 0.05, 0.8];
        for (capacity, window) in [(3, 0), (2, 4), (1, 1), (4, 6)] {
            let (mut plain, mut returning) = (
                BestRollouts::forgetting(capacity, window),
                BestRollouts::forgetting(capacity, window),
            );
            let mut released = Vec::new();
            for (i, &v) in values.iter().enumerate() {
                let rollout = Remembered {
                    theta: vec![i as f64],
                    weights: vec![v],
                    value: v,
                    explored: vec![],
                    offered: 0,
                    success: None,
                };
                plain.offer(rollout.clone());
                returning.offer_returning(rollout, &mut released);
                assert_eq!(plain, returning, "capacity {capacity}, window {window}");
                // Every rollout offered is held or released, once.
                let mut seen: Vec<f64> = returning
                    .entries
                    .iter()
                    .chain(&released)
                    .map(|r| r.theta[0])
                    .collect();
                seen.sort_by(f64::total_cmp);
                let offered: Vec<f64> = (0..=i).map(|k| k as f64).collect();
                assert_eq!(seen, offered, "capacity {capacity}, window {window}");
            }
        }
    }

    #[test]
    #[allow(clippy::needless_range_loop)]
    fn replayed_noise_is_what_the_core_adds() {
        use firmware_core::{default_constants, HostParams, HostPolicy, PolicyShape};
        let shape = PolicyShape {
            dofs: 2,
            kernels: 5,
            coupling_kernels: 0,
            ext_dims: 0,
        };
        let mut p = HostParams::zeroed(shape, default_constants(1.0));
        p.dofs[0].goal = 1.0;
        p.dofs[1].goal = -1.0;
        let e = Exploration {
            seed: 11,
            sigma: 4.0,
        };
        let mut noisy = HostPolicy::new(p.clone()).unwrap();
        noisy.set_exploration(Some(e));
        let mut clean = HostPolicy::new(p).unwrap();
        let eps = replay_noise(e, 2, 1);
        let (a, b) = (noisy.tick(None), clean.tick(None));
        let tau = 1.0f32 * 0.5;
        for k in 0..2 {
            let s = if k == 0 { 1.0 } else { -1.0 };
            let predicted = tau * tau * s * eps.at(0, k) as f32;
            let effect = a.desired[k].acceleration - b.desired[k].acceleration;
            assert!(
                (effect - predicted).abs() < 1e-4,
                "dof {k}: {effect} vs {predicted}"
            );
        }
    }
}

/// The least-squares gradient estimate of FDG (Alg. 2.1, rows are
/// perturbations) and eNAC (Alg. 2.3, rows are eligibilities), in storage
/// kept from update to update. The minimum-norm solution, so a
/// rank-deficient batch gives a step instead of failing.
#[derive(Debug, Clone, Default)]
pub struct Regression {
    solver: MinNormLeastSquares,
}

impl Regression {
    /// `[g; R_ref] = (XᵀX)⁻¹ Xᵀ R` with `X = [rows, 1]`: the gradient and
    /// the reference return its constant column estimates; `None` if the
    /// rows do not fit `returns` or the solution is not finite.
    pub fn with_offset(&mut self, rows: &[Vec<f64>], returns: &[f64]) -> Option<(&[f64], f64)> {
        let (offset, g) = self.solver.solve(rows, returns, true)?.split_last()?;
        Some((g, *offset))
    }

    /// `g = (XᵀX)⁻¹ Xᵀ R` without the constant column (eNAC with a baseline
    /// other than its own).
    pub fn without_offset(&mut self, rows: &[Vec<f64>], returns: &[f64]) -> Option<&[f64]> {
        self.solver.solve(rows, returns, false)
    }
}

/// The mean of a batch's returns (0 for none): what
/// [`super::learner::Baseline::Mean`] subtracts.
pub fn mean_return(returns: &[f64]) -> f64 {
    returns.iter().sum::<f64>() / returns.len().max(1) as f64
}

/// Eligibilities `ψ^n = Σ_t ε_{t,k(n)} φ_n(t) / σ²` of a rollout run with
/// `exploration` (Alg. 2.2 and 2.3), one per learned weight, its noise
/// replayed from the seed.
pub fn eligibilities(
    features: &[Vec<f64>],
    dof_of: &[usize],
    exploration: Exploration,
    dofs: usize,
    ticks: usize,
) -> Vec<f64> {
    let eps = replay_noise(exploration, dofs, ticks);
    eligibilities_of(features, dof_of, &eps, exploration.sigma)
}

/// [`eligibilities`] of the rollout noise `eps` drawn with `σ = sigma`.
pub fn eligibilities_of(
    features: &[Vec<f64>],
    dof_of: &[usize],
    eps: &Noise,
    sigma: f32,
) -> Vec<f64> {
    let sigma2 = f64::from(sigma) * f64::from(sigma);
    features
        .iter()
        .zip(dof_of)
        .map(|(phi, &k)| {
            phi.iter()
                .zip(eps.ticks())
                .map(|(p, e)| p * e.get(k).copied().unwrap_or(0.0))
                .sum::<f64>()
                / sigma2
        })
        .collect()
}

#[cfg(test)]
mod regression_tests {
    use super::*;

    #[test]
    fn recovers_a_linear_return_exactly() {
        // R = 3 + 2 x0 − x1, sampled at 6 points.
        let rows: Vec<Vec<f64>> = [
            [0.1, 0.3],
            [-0.2, 0.5],
            [0.4, -0.1],
            [0.0, 0.0],
            [0.3, 0.3],
            [-0.5, -0.2],
        ]
        .iter()
        .map(|r| r.to_vec())
        .collect();
        let returns: Vec<f64> = rows.iter().map(|r| 3.0 + 2.0 * r[0] - r[1]).collect();
        let mut regression = Regression::default();
        let (g, offset) = regression.with_offset(&rows, &returns).unwrap();
        assert!(
            (g[0] - 2.0).abs() < 1e-12
                && (g[1] + 1.0).abs() < 1e-12
                && (offset - 3.0).abs() < 1e-12
        );
    }

    #[test]
    fn without_the_constant_column_a_return_through_the_origin_is_recovered() {
        let rows: Vec<Vec<f64>> = [[0.1, 0.3], [-0.2, 0.5], [0.4, -0.1], [0.3, 0.3]]
            .iter()
            .map(|r| r.to_vec())
            .collect();
        let returns: Vec<f64> = rows.iter().map(|r| 2.0 * r[0] - r[1]).collect();
        let mut regression = Regression::default();
        let g = regression.without_offset(&rows, &returns).unwrap();
        assert!((g[0] - 2.0).abs() < 1e-12 && (g[1] + 1.0).abs() < 1e-12);
    }
}

/// Serde for a list of [`Exploration`]s (seed and σ pairs), for checkpoints.
pub mod exploration_list {
    use firmware_core::Exploration;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    /// Writes the list as `[[seed, sigma], …]`.
    pub fn serialize<S: Serializer>(list: &[Exploration], s: S) -> Result<S::Ok, S::Error> {
        let pairs: Vec<(u64, f32)> = list.iter().map(|e| (e.seed, e.sigma)).collect();
        pairs.serialize(s)
    }

    /// Reads the list back.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Exploration>, D::Error> {
        let pairs = Vec::<(u64, f32)>::deserialize(d)?;
        Ok(pairs
            .into_iter()
            .map(|(seed, sigma)| Exploration { seed, sigma })
            .collect())
    }
}
