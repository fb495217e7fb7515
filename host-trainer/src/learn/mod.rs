//! Learning by trial and error: the learners of §2 behind one ask/tell trait.
//!
//! A learner proposes candidates ([`Learner::ask`]) and is told what each one
//! earned ([`Learner::tell`]); it never runs anything itself, so the same
//! learner drives the in-process simulation or a robot over CAN. A
//! [`Candidate`] is a whole policy plus, for learners that explore in action
//! space, the seed and σ of the per-step noise the core draws and the learner
//! replays ([`firmware_core::exploration`]).
//!
//! - [`space`]: which parameters are learned and their per-tick features.
//! - [`action`]: what the action-space learners (eNAC, VPG, RWR) share.
//! - [`bookkeeping`]: returns, reward-to-go and the best-rollout memory, shared.
//! - one file per learner: [`power`] (Alg. 2.5), [`enac`] (Alg. 2.3),
//!   [`vpg`] (Alg. 2.2), [`fdg`] (Alg. 2.1), [`rwr`] (Alg. 2.4), and beyond
//!   the thesis [`cmaes`] and [`pibb`].

pub mod action;
pub mod bookkeeping;
pub mod cmaes;
pub mod enac;
pub mod fdg;
pub mod pibb;
pub mod power;
pub mod rwr;
pub mod space;
pub mod vpg;

use firmware_core::{Exploration, HostParams};
use rand_chacha::ChaCha8Rng;
use rand_core::RngCore;
use serde::{Deserialize, Serialize};
use sim_harness::RewardTransform;

pub use space::{ParamKindSet, ParamSpace};

/// One policy to try.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// The policy's parameters.
    pub params: HostParams,
    /// Per-step exploration noise the core adds, if the learner explores in action space.
    pub exploration: Option<Exploration>,
}

/// What one candidate earned: its per-step rewards as the task gives them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Feedback {
    /// Reward of every control tick.
    pub rewards: Vec<f64>,
    /// Whether the rollout succeeded, where the task and the transport can
    /// tell (the learners do not read it; experiments count it).
    #[serde(default)]
    pub success: Option<bool>,
}

impl Feedback {
    /// The feedback of a rollout whose success is not known.
    pub fn rewards(rewards: Vec<f64>) -> Self {
        Self {
            rewards,
            success: None,
        }
    }
}

/// Why a learner refused its feedback or its configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LearnerError {
    /// The number of feedbacks differs from the number of candidates asked.
    #[error("told {told} results for {asked} candidates")]
    WrongBatch {
        /// Candidates of the last `ask`.
        asked: usize,
        /// Feedbacks given.
        told: usize,
    },
    /// A reward is not finite.
    #[error("candidate {0} has a non-finite reward")]
    NonFiniteReward(usize),
    /// PoWER and RWR weight by returns, which must be positive.
    #[error("{learner} needs positive returns, candidate {candidate} returned {value}; transform the task's rewards (e.g. exp of the return) so they are positive")]
    NonPositiveReturn {
        /// The learner.
        learner: &'static str,
        /// Which candidate.
        candidate: usize,
        /// Its return.
        value: f64,
    },
    /// A learner that explores in action space can adapt only shape weights.
    #[error("{0} explores in action space and adapts shape weights only; choose --params weights")]
    WeightsOnly(&'static str),
    /// Nothing to learn.
    #[error("the parameter selection is empty for this policy")]
    NoParameters,
    /// An open parameter is out of range.
    #[error("{name} = {value} is out of range: {expected}")]
    BadSetting {
        /// The setting.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        expected: &'static str,
    },
}

/// The feedback of a `tell` must answer the candidates of the last `ask`.
pub(crate) fn check_batch(asked: usize, told: usize) -> Result<(), LearnerError> {
    if asked == told {
        Ok(())
    } else {
        Err(LearnerError::WrongBatch { asked, told })
    }
}

/// Returns of a batch made positive as the task prescribes, checked.
pub(crate) fn positive_returns(
    learner: &'static str,
    feedback: &[Feedback],
    transform: RewardTransform,
    require_positive: bool,
) -> Result<Vec<f64>, LearnerError> {
    feedback
        .iter()
        .enumerate()
        .map(|(i, f)| {
            if f.rewards.iter().any(|r| !r.is_finite()) {
                return Err(LearnerError::NonFiniteReward(i));
            }
            let r = bookkeeping::transformed_return(&f.rewards, transform);
            if require_positive && r.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                return Err(LearnerError::NonPositiveReturn {
                    learner,
                    candidate: i,
                    value: r,
                });
            }
            Ok(r)
        })
        .collect()
}

/// A standard normal deviate from `rng` by Box–Muller with `libm`, so
/// learners draw the same numbers on every platform.
pub(crate) fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1 = ((rng.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64;
    let u2 = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(2.0 * core::f64::consts::PI * u2)
}

/// A parameter vector drawn around `theta`, component `k` with standard
/// deviation `sigma(k)`, one deviate per component in order (the draw order
/// is part of a run's replayable identity).
pub(crate) fn gaussian_around(
    theta: &[f64],
    sigma: impl Fn(usize) -> f64,
    rng: &mut ChaCha8Rng,
) -> Vec<f64> {
    theta
        .iter()
        .enumerate()
        .map(|(k, t)| t + sigma(k) * normal(rng))
        .collect()
}

/// The candidate of a learner that explores in parameter space only.
pub(crate) fn parameter_candidate(space: &ParamSpace, theta: &[f64]) -> Candidate {
    Candidate {
        params: space.params(theta),
        exploration: None,
    }
}

/// A uniform deviate in `[-1, 1)`.
pub(crate) fn uniform_symmetric(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

/// The learners, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algorithm {
    /// PoWER, Alg. 2.5.
    Power,
    /// Episodic Natural Actor-Critic, Alg. 2.3.
    Enac,
    /// 'Vanilla' policy gradients with optimal baseline, Alg. 2.2.
    Vpg,
    /// Finite-difference gradients, Alg. 2.1.
    Fdg,
    /// Episodic reward-weighted regression, Alg. 2.4.
    Rwr,
    /// CMA-ES.
    Cmaes,
    /// PI^BB.
    Pibb,
}

impl Algorithm {
    /// Every learner, in the order of listings.
    pub const ALL: [Algorithm; 7] = [
        Algorithm::Power,
        Algorithm::Enac,
        Algorithm::Vpg,
        Algorithm::Fdg,
        Algorithm::Rwr,
        Algorithm::Cmaes,
        Algorithm::Pibb,
    ];

    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::Power => "power",
            Algorithm::Enac => "enac",
            Algorithm::Vpg => "vpg",
            Algorithm::Fdg => "fdg",
            Algorithm::Rwr => "rwr",
            Algorithm::Cmaes => "cmaes",
            Algorithm::Pibb => "pibb",
        }
    }

    /// The learner called `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|a| a.name() == name)
    }

    /// Whether it explores per step in action space (and so adapts weights only).
    pub fn explores_actions(self) -> bool {
        matches!(self, Algorithm::Enac | Algorithm::Vpg | Algorithm::Rwr)
    }
}

/// The open parameters of a learner (see [`crate::tuning`] for the values used per task).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// Exploration standard deviation (parameter units for parameter-space
    /// learners, forcing-term units for action-space learners, a fraction of
    /// the range for FDG's uniform perturbations).
    pub sigma: f64,
    /// Learning rate of the gradient learners.
    pub learning_rate: f64,
    /// Rollouts per update.
    pub batch: usize,
    /// PoWER: best rollouts reused by importance sampling.
    pub memory: usize,
    /// PoWER: adapt the exploration variance from the best rollouts.
    pub adapt_variance: bool,
    /// PI^BB and CMA-ES: per-update decay of the exploration (1 = none).
    pub decay: f64,
    /// PoWER: also run the initial policy itself, unexplored, in the first
    /// batch, so it enters the best-rollout memory with `ε = 0`. Without it
    /// the first update moves all the way to the first explored candidate,
    /// which loses a good starting policy (the hand-tuned coupling) when that
    /// candidate is worse.
    #[serde(default)]
    pub remember_initial: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            sigma: 1.0,
            learning_rate: 0.1,
            batch: 10,
            memory: 10,
            adapt_variance: false,
            decay: 1.0,
            remember_initial: false,
        }
    }
}

/// Ask/tell, the one interface of every learner.
pub trait Learner {
    /// The learner's name.
    fn algorithm(&self) -> Algorithm;
    /// The next batch of candidates.
    fn ask(&mut self) -> Vec<Candidate>;
    /// The per-step rewards of each candidate of the last batch, in order.
    fn tell(&mut self, feedback: &[Feedback]) -> Result<(), LearnerError>;
    /// The current mean policy.
    fn mean(&self) -> HostParams;
}

/// Any learner, as one serialisable value (for checkpoints).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[allow(clippy::large_enum_variant)]
pub enum AnyLearner {
    /// PoWER.
    Power(power::Power),
    /// eNAC.
    Enac(enac::Enac),
    /// VPG.
    Vpg(vpg::Vpg),
    /// FDG.
    Fdg(fdg::Fdg),
    /// RWR.
    Rwr(rwr::Rwr),
    /// CMA-ES.
    Cmaes(cmaes::CmaEs),
    /// PI^BB.
    Pibb(pibb::PiBB),
}

impl AnyLearner {
    /// A fresh learner of `algorithm` over `space`, seeded.
    pub fn new(
        algorithm: Algorithm,
        space: ParamSpace,
        settings: Settings,
        transform: RewardTransform,
        seed: u64,
    ) -> Result<Self, LearnerError> {
        if space.is_empty() {
            return Err(LearnerError::NoParameters);
        }
        if algorithm.explores_actions() && !space.weights_only() {
            return Err(LearnerError::WeightsOnly(algorithm.name()));
        }
        check(settings)?;
        Ok(match algorithm {
            Algorithm::Power => Self::Power(power::Power::new(space, settings, transform, seed)),
            Algorithm::Enac => Self::Enac(enac::Enac::new(space, settings, transform, seed)),
            Algorithm::Vpg => Self::Vpg(vpg::Vpg::new(space, settings, transform, seed)),
            Algorithm::Fdg => Self::Fdg(fdg::Fdg::new(space, settings, transform, seed)),
            Algorithm::Rwr => Self::Rwr(rwr::Rwr::new(space, settings, transform, seed)),
            Algorithm::Cmaes => Self::Cmaes(cmaes::CmaEs::new(space, settings, transform, seed)),
            Algorithm::Pibb => Self::Pibb(pibb::PiBB::new(space, settings, transform, seed)),
        })
    }

    fn inner(&mut self) -> &mut dyn Learner {
        match self {
            Self::Power(l) => l,
            Self::Enac(l) => l,
            Self::Vpg(l) => l,
            Self::Fdg(l) => l,
            Self::Rwr(l) => l,
            Self::Cmaes(l) => l,
            Self::Pibb(l) => l,
        }
    }

    fn inner_ref(&self) -> &dyn Learner {
        match self {
            Self::Power(l) => l,
            Self::Enac(l) => l,
            Self::Vpg(l) => l,
            Self::Fdg(l) => l,
            Self::Rwr(l) => l,
            Self::Cmaes(l) => l,
            Self::Pibb(l) => l,
        }
    }
}

impl Learner for AnyLearner {
    fn algorithm(&self) -> Algorithm {
        self.inner_ref().algorithm()
    }
    fn ask(&mut self) -> Vec<Candidate> {
        self.inner().ask()
    }
    fn tell(&mut self, feedback: &[Feedback]) -> Result<(), LearnerError> {
        self.inner().tell(feedback)
    }
    fn mean(&self) -> HostParams {
        self.inner_ref().mean()
    }
}

fn check(s: Settings) -> Result<(), LearnerError> {
    let bad = |name, value: f64, expected| {
        Err(LearnerError::BadSetting {
            name,
            value,
            expected,
        })
    };
    if !(s.sigma.is_finite() && s.sigma > 0.0) {
        return bad("sigma", s.sigma, "finite and positive");
    }
    if !(s.learning_rate.is_finite() && s.learning_rate > 0.0) {
        return bad("learning_rate", s.learning_rate, "finite and positive");
    }
    if s.batch == 0 {
        return bad("batch", 0.0, "at least 1");
    }
    if s.memory == 0 {
        return bad("memory", 0.0, "at least 1");
    }
    if !(s.decay.is_finite() && s.decay > 0.0 && s.decay <= 1.0) {
        return bad("decay", s.decay, "in (0, 1]");
    }
    Ok(())
}
