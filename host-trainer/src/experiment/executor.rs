//! Where candidates run: the [`Executor`] trait, which a learning run asks to
//! run each batch, and its in-process implementations. The CAN executor is
//! `crate::can::BusExecutor`.
//!
//! - [`SimExecutor`]: the simulated task in this process, a batch's rollouts
//!   in parallel (the results do not depend on the thread count: each
//!   rollout's environment seed is a function of its number);
//! - [`Averaging`]: wraps any executor and scores each candidate on several
//!   freshly drawn perturbations (§3.4), averaging in the log domain of the
//!   return the learners weight by ([`BatchMean`]).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sim_harness::{
    RewardTransform, RolloutBuffers, RolloutOptions, RolloutSummary, Task, VisionModel,
};

use super::error::ExperimentError;
use super::policies::{run_rollout, with_rollout, with_rollout_pair};
use super::seeds::rollout_seed;
use crate::learn::{Candidate, Feedback};

/// Runs candidates and reports their per-step rewards.
pub trait Executor {
    /// Runs `batch`, whose first rollout has number `first` in the run.
    fn execute(&self, batch: &[Candidate], first: u64) -> Result<Vec<Feedback>, ExperimentError>;

    /// [`Executor::execute`] into `feedback`, whose entries it overwrites:
    /// an executor that can (the in-process one) writes each rollout's
    /// rewards into the storage of the last batch's, allocating nothing
    /// once it has their size. The same feedback either way; after an
    /// error its contents are unspecified (some entries may be this
    /// batch's, some the last one's).
    fn execute_into(
        &self,
        batch: &[Candidate],
        first: u64,
        feedback: &mut Vec<Feedback>,
    ) -> Result<(), ExperimentError> {
        *feedback = self.execute(batch, first)?;
        Ok(())
    }
}

/// Runs candidates in this process on a simulated task, several at once.
pub struct SimExecutor<'a> {
    /// The task.
    pub task: &'a dyn Task,
    /// Initial-state perturbation scale of training rollouts.
    pub perturbation_scale: f64,
    /// The vision model.
    pub vision: VisionModel,
    /// Seed of the environment (perturbations, vision noise).
    pub seed: u64,
    /// Run the batch's rollouts in parallel.
    pub parallel: bool,
}

impl std::fmt::Debug for SimExecutor<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimExecutor")
            .field("task", &self.task.layout().id)
            .finish()
    }
}

impl<'a> SimExecutor<'a> {
    /// Runs one rollout at a time on `task` with the default vision model:
    /// for runs that are themselves run in parallel.
    pub fn serial(task: &'a dyn Task, perturbation_scale: f64, seed: u64) -> Self {
        Self {
            task,
            perturbation_scale,
            vision: VisionModel::default(),
            seed,
            parallel: false,
        }
    }

    fn options(&self, candidate: &Candidate, number: u64) -> RolloutOptions {
        RolloutOptions {
            seed: rollout_seed(self.seed, number),
            perturbation_scale: self.perturbation_scale,
            exploration: candidate.exploration,
            vision: self.vision,
            record: false,
        }
    }

    fn run_one(&self, candidate: &Candidate, number: u64) -> Result<Feedback, ExperimentError> {
        let options = self.options(candidate, number);
        let result = run_rollout(self.task, &candidate.params, &options, number)?;
        Ok(Feedback {
            summed: Some(result.rewards.iter().sum()),
            rewards: result.rewards,
            success: result.outcome.success,
            exploration_noise: result.exploration_noise,
        })
    }

    /// [`Self::run_one`] into `slot`: the rollout fills this thread's
    /// buffers, which then trade places with the slot's vectors.
    fn run_one_into(
        &self,
        candidate: &Candidate,
        number: u64,
        slot: &mut Feedback,
    ) -> Result<(), ExperimentError> {
        let options = self.options(candidate, number);
        with_rollout(
            self.task,
            &candidate.params,
            &options,
            number,
            |summary, buffers| trade(slot, &summary, buffers),
        )
    }

    /// [`Self::run_one_into`] of up to two candidates (`candidates[l]` as
    /// rollout `first + l` into `slots[l]`), run together where the task's
    /// plant can ([`with_rollout_pair`]): the same feedback as one by one.
    fn run_pair_into(
        &self,
        candidates: &[Candidate],
        first: u64,
        slots: &mut [Feedback],
    ) -> Result<(), ExperimentError> {
        let (Some([a, b]), Some([sa, sb])) =
            (candidates.first_chunk::<2>(), slots.first_chunk_mut::<2>())
        else {
            return candidates
                .iter()
                .zip(slots)
                .enumerate()
                .try_for_each(|(i, (c, s))| self.run_one_into(c, first + i as u64, s));
        };
        let numbers = [first, first + 1];
        let options = [self.options(a, numbers[0]), self.options(b, numbers[1])];
        let mut slots = [sa, sb];
        let [ra, rb] = with_rollout_pair(
            self.task,
            [&a.params, &b.params],
            [&options[0], &options[1]],
            numbers,
            |l, summary, buffers| {
                if let Some(slot) = slots.get_mut(l) {
                    trade(slot, &summary, buffers);
                }
            },
        );
        ra.and(rb)
    }
}

/// A rollout's feedback into `slot`, its vectors traded with `buffers`'.
fn trade(slot: &mut Feedback, summary: &RolloutSummary, buffers: &mut RolloutBuffers) {
    std::mem::swap(&mut slot.rewards, &mut buffers.rewards);
    slot.summed = Some(summary.total);
    slot.success = summary.outcome.success;
    slot.exploration_noise = if summary.explored {
        let mut noise = slot.exploration_noise.take().unwrap_or_default();
        std::mem::swap(&mut noise, &mut buffers.exploration_noise);
        Some(noise)
    } else {
        None
    };
}

impl Executor for SimExecutor<'_> {
    fn execute_into(
        &self,
        batch: &[Candidate],
        first: u64,
        feedback: &mut Vec<Feedback>,
    ) -> Result<(), ExperimentError> {
        feedback.truncate(batch.len());
        feedback.resize_with(batch.len(), Feedback::default);
        // Two rollouts at a time where the plant steps two together (the
        // realistic joint-space arms in the lanes of one vector), with the
        // feedback of one at a time; not where that would leave a core
        // idle.
        let threads = if self.parallel {
            rayon::current_num_threads()
        } else {
            1
        };
        if !self.task.pairs_rollouts() || batch.len() < 2 * threads {
            let run = |(i, (slot, c)): (usize, (&mut Feedback, &Candidate))| {
                self.run_one_into(c, first + i as u64, slot)
            };
            return if self.parallel && batch.len() > 1 {
                feedback
                    .par_iter_mut()
                    .zip(batch.par_iter())
                    .enumerate()
                    .try_for_each(run)
            } else {
                feedback.iter_mut().zip(batch).enumerate().try_for_each(run)
            };
        }
        let run = |(i, (slots, pair)): (usize, (&mut [Feedback], &[Candidate]))| {
            self.run_pair_into(pair, first + 2 * i as u64, slots)
        };
        if self.parallel {
            feedback
                .par_chunks_mut(2)
                .zip(batch.par_chunks(2))
                .enumerate()
                .try_for_each(run)
        } else {
            feedback
                .chunks_mut(2)
                .zip(batch.chunks(2))
                .enumerate()
                .try_for_each(run)
        }
    }

    fn execute(&self, batch: &[Candidate], first: u64) -> Result<Vec<Feedback>, ExperimentError> {
        if self.parallel && batch.len() > 1 {
            batch
                .par_iter()
                .enumerate()
                .map(|(i, c)| self.run_one(c, first + i as u64))
                .collect()
        } else {
            batch
                .iter()
                .enumerate()
                .map(|(i, c)| self.run_one(c, first + i as u64))
                .collect()
        }
    }
}

/// Runs every candidate on `perturbations` initial states and reports the
/// per-step mean of their rewards (§3.4: "we average over the rewards of a
/// small batch of rollouts in order not to optimize for one specific kind of
/// perturbation"). Each rollout gets its own number, so its own freshly drawn
/// perturbation: no fixed set of initial states is reused (no PEGASUS trick,
/// §4.5). Wraps any executor, in process or over CAN.
pub struct Averaging<'a> {
    /// Runs the rollouts.
    pub inner: &'a dyn Executor,
    /// Rollouts per candidate (1: no averaging).
    pub perturbations: usize,
    /// How the rollouts of one candidate combine into its score.
    pub mean: BatchMean,
    /// How the task makes its returns positive for the learners.
    pub transform: RewardTransform,
}

/// How the rollouts of one candidate, each on its own perturbation, combine
/// into the feedback its learner is told.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BatchMean {
    /// The per-step rewards averaged over the rollouts: their returns'
    /// arithmetic mean.
    Arithmetic,
    /// The mean in the log domain of the positive return the learner weights
    /// by. With returns made positive as `exp(R)` that is [`Self::Arithmetic`]
    /// over the rewards again (`exp` of the mean `R`). With positive returns
    /// used as they are, such as the ball-in-a-cup's `exp(−α d²)` (eq. 4.18),
    /// it is their geometric mean, `exp(−α · mean d²)`: the arithmetic mean
    /// of such near-binary rewards is dominated by the one perturbation
    /// that happened to go in, and tells a candidate that handles every
    /// perturbation a little better from one that got lucky once, poorly.
    /// The per-step rewards keep their arithmetic mean's timing, scaled so
    /// that they sum to the geometric mean. A rollout that earned nothing
    /// (the ball never crossed the rim, or `exp(−α d²)` underflowed) counts
    /// as the smallest positive double, `exp(−708)`, so a candidate is not
    /// scored 0 for one such rollout and a batch of them still ranks by the
    /// others; a batch with a negative return is averaged arithmetically.
    #[default]
    LogDomain,
}

impl std::fmt::Debug for Averaging<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Averaging")
            .field("perturbations", &self.perturbations)
            .field("mean", &self.mean)
            .finish()
    }
}

impl BatchMean {
    /// Both, in the order the command line lists them.
    pub const ALL: [Self; 2] = [Self::LogDomain, Self::Arithmetic];

    /// The name on the command line and in files.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Arithmetic => "arithmetic",
            Self::LogDomain => "log-domain",
        }
    }

    /// The feedback of one candidate from those of its rollouts.
    fn combine(self, group: &[Feedback], transform: RewardTransform) -> Feedback {
        let mut combined = Feedback::default();
        self.combine_into(group, transform, &mut combined);
        combined
    }

    /// [`Self::combine`] written over `combined`, in the storage it has.
    fn combine_into(self, group: &[Feedback], transform: RewardTransform, combined: &mut Feedback) {
        let k = group.len().max(1) as f64;
        let ticks = group.iter().map(|f| f.rewards.len()).max().unwrap_or(0);
        let rewards = &mut combined.rewards;
        rewards.clear();
        rewards.resize(ticks, 0.0);
        for f in group {
            for (sum, r) in rewards.iter_mut().zip(&f.rewards) {
                *sum += r / k;
            }
        }
        if self == BatchMean::LogDomain && transform == RewardTransform::None {
            // Each rollout's return, summed again where it is needed: the
            // same sums, in the same order, without a vector of them.
            let returns = || group.iter().map(Feedback::total_return);
            if returns().all(|r| r >= 0.0) {
                let arithmetic: f64 = returns().sum::<f64>() / k;
                let logs = returns().map(|r| libm::log(r.max(f64::MIN_POSITIVE)));
                let geometric = libm::exp(logs.sum::<f64>() / k);
                let scale = if arithmetic > 0.0 {
                    geometric / arithmetic
                } else {
                    0.0
                };
                for r in rewards.iter_mut() {
                    *r *= scale;
                }
            }
        }
        combined.success = group
            .iter()
            .try_fold(true, |all, f| f.success.map(|s| all && s));
        combined.exploration_noise = None;
        combined.summed = None;
    }
}

/// A batch mean that is neither `log-domain` nor `arithmetic`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown batch mean `{0}` (log-domain, arithmetic)")]
pub struct UnknownBatchMean(pub String);

impl std::str::FromStr for BatchMean {
    type Err = UnknownBatchMean;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == s.trim())
            .ok_or_else(|| UnknownBatchMean(s.to_string()))
    }
}

impl Averaging<'_> {
    /// [`Executor::execute`], and the feedback of every single rollout
    /// behind the averages, in order, when there is more than one rollout
    /// per candidate (`None`: the rollouts are the candidates' feedback).
    pub fn execute_each(
        &self,
        batch: &[Candidate],
        first: u64,
    ) -> Result<(Vec<Feedback>, Option<Vec<Feedback>>), ExperimentError> {
        let k = self.perturbations.max(1);
        if k == 1 {
            return Ok((self.inner.execute(batch, first)?, None));
        }
        let repeated: Vec<Candidate> = batch
            .iter()
            .flat_map(|c| std::iter::repeat_n(c.clone(), k))
            .collect();
        let all = self.inner.execute(&repeated, first)?;
        let averaged = all
            .chunks(k)
            .map(|group| self.mean.combine(group, self.transform))
            .collect();
        Ok((averaged, Some(all)))
    }

    /// [`Self::execute_each`] with the candidates' feedback written into
    /// `feedback` ([`Executor::execute_into`]) and, with more than one
    /// rollout per candidate, every rollout's into `each` (then `true`);
    /// both in the storage of the last batch's. With one rollout per
    /// candidate the feedback is the inner executor's and `each` is left
    /// alone (`false`).
    pub fn execute_each_into(
        &self,
        batch: &[Candidate],
        first: u64,
        feedback: &mut Vec<Feedback>,
        each: &mut Vec<Feedback>,
    ) -> Result<bool, ExperimentError> {
        let k = self.perturbations.max(1);
        if k == 1 {
            self.inner.execute_into(batch, first, feedback)?;
            return Ok(false);
        }
        // One vector an update, of its size (the candidates' policies are
        // shared, not copied).
        let mut repeated = Vec::with_capacity(batch.len() * k);
        for c in batch {
            repeated.extend(std::iter::repeat_n(c, k).cloned());
        }
        self.inner.execute_into(&repeated, first, each)?;
        feedback.truncate(batch.len());
        feedback.resize_with(batch.len(), Feedback::default);
        for (combined, group) in feedback.iter_mut().zip(each.chunks(k)) {
            self.mean.combine_into(group, self.transform, combined);
        }
        Ok(true)
    }
}

impl Executor for Averaging<'_> {
    fn execute(&self, batch: &[Candidate], first: u64) -> Result<Vec<Feedback>, ExperimentError> {
        self.execute_each(batch, first)
            .map(|(averaged, _)| averaged)
    }

    fn execute_into(
        &self,
        batch: &[Candidate],
        first: u64,
        feedback: &mut Vec<Feedback>,
    ) -> Result<(), ExperimentError> {
        self.execute_each_into(batch, first, feedback, &mut Vec::new())
            .map(|_| ())
    }
}
