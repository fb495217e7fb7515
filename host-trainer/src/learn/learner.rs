//! The interface every learner implements: ask for candidates, tell what
//! they earned. Its values: a [`Candidate`], its [`Feedback`], the learner's
//! [`Algorithm`] and [`Settings`], and [`LearnerError`].

use std::sync::Arc;

use firmware_core::{Exploration, HostParams};
use serde::{Deserialize, Serialize};

/// Ask/tell, the one interface of every learner.
pub trait Learner {
    /// The learner's name.
    fn algorithm(&self) -> Algorithm;
    /// The next batch of candidates.
    fn ask(&mut self) -> Vec<Candidate>;
    /// [`Learner::ask`] into `batch`, whose last candidates it replaces: a
    /// learner that keeps its candidates' storage (PoWER) writes them there
    /// without allocating; the same candidates either way.
    fn ask_into(&mut self, batch: &mut Vec<Candidate>) {
        // The last batch is let go of first, so its policies can be reused.
        batch.clear();
        batch.append(&mut self.ask());
    }
    /// The per-step rewards of each candidate of the last batch, in order.
    fn tell(&mut self, feedback: &[Feedback]) -> Result<(), LearnerError>;
    /// The current mean policy.
    fn mean(&self) -> HostParams;
    /// [`Learner::mean`] written over `params`, which holds an earlier mean
    /// of this learner (from `mean` or `mean_into`): a learner whose mean
    /// is its space's base with `θ` in place rewrites only the learned
    /// entries ([`super::ParamSpace::write_params`]), instead of building
    /// and moving a 20 KB policy every update.
    fn mean_into(&self, params: &mut HostParams) {
        *params = self.mean();
    }
}

/// One policy to try.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// The policy's parameters, shared: the candidates of an action-space
    /// batch are one policy explored with different noise seeds, and a
    /// policy of the host's capacity is 20 KB.
    pub params: Arc<HostParams>,
    /// Per-step exploration noise the core adds, if the learner explores in action space.
    pub exploration: Option<Exploration>,
}

/// What one candidate earned: its per-step rewards as the task gives them.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Feedback {
    /// Reward of every control tick.
    pub rewards: Vec<f64>,
    /// Whether the rollout succeeded, where the task and the transport can
    /// tell (the learners do not read it; experiments count it).
    #[serde(default)]
    pub success: Option<bool>,
    /// The per-step exploration deviates the core added (`ticks × dofs`,
    /// dof-innermost), where the executor can see them (in process): an
    /// action-space learner then reads them instead of replaying the
    /// exploration's seed, which gives the same values. Not stored.
    #[serde(skip)]
    pub exploration_noise: Option<Vec<f32>>,
    /// The return, `rewards` summed in tick order as `Iterator::sum` sums
    /// them, where the executor summed them already (in process, with the
    /// rewards in its hands): the learners and the run's record read it
    /// instead of summing a rollout's rewards once each. `None`: it is
    /// summed where it is needed ([`Feedback::total_return`]). Not stored.
    #[serde(skip)]
    pub summed: Option<f64>,
}

impl Feedback {
    /// The feedback of a rollout whose success is not known.
    pub fn rewards(rewards: Vec<f64>) -> Self {
        Self {
            rewards,
            success: None,
            exploration_noise: None,
            summed: None,
        }
    }

    /// The return, `Σ_t r_t` in tick order: [`Feedback::summed`] where the
    /// executor has it, else the sum of `rewards`.
    pub fn total_return(&self) -> f64 {
        // Every debug build (the tests) checks what an executor handed on.
        debug_assert!(
            self.summed
                .is_none_or(|s| s.to_bits() == self.rewards.iter().sum::<f64>().to_bits()),
            "a feedback's `summed` is not its rewards' sum"
        );
        self.summed.unwrap_or_else(|| self.rewards.iter().sum())
    }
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

/// The open parameters of a learner (see [`super::tuning`] for the values used per task).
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
    /// PoWER: the memory draws on the last `window` rollouts only, older
    /// ones are forgotten (0: the best ever seen are kept forever).
    #[serde(default)]
    pub window: usize,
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
    /// VPG: divide each parameter's gradient by its Fisher information
    /// `F_nn = Σ_t φ_n(t)² / σ²` (a per-parameter learning rate `α / F_nn`,
    /// the diagonal of the metric eNAC uses in full). The features `z ψ_n`
    /// of the late kernels are orders of magnitude smaller than the early
    /// ones', so with one rate for all the step is either unstable on the
    /// early weights or stalls on the late ones.
    #[serde(default)]
    pub fisher_step: bool,
    /// eNAC and VPG: what is subtracted from the returns.
    #[serde(default)]
    pub baseline: Baseline,
    /// PoWER with `adapt_variance`: how σ is estimated from the remembered
    /// rollouts (default: pooled per group of parameters).
    #[serde(default, skip_serializing_if = "VarianceRule::is_pooled")]
    pub variance_rule: VarianceRule,
    /// PoWER: a success rule on the exploration's size once the remembered
    /// rollouts are all near the best (`None`: off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub success_rule: Option<SuccessRule>,
    /// PoWER on returns used as they are (no `exp(R)`): each remembered
    /// rollout's weight is also multiplied by `exp(β (R − R_best))`, a
    /// selection pressure of `β` per unit of return (0: off, Alg. 2.5 as
    /// it is). The task's reward is unchanged; only how sharply the update
    /// prefers the best of the remembered rollouts.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub sharpness: f64,
    /// PoWER: explore with a full covariance learned from the remembered
    /// rollouts (default: off, each parameter's own σ).
    #[serde(default, skip_serializing_if = "Covariance::is_off")]
    pub covariance: Covariance,
}

fn is_false(x: &bool) -> bool {
    !*x
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// How PoWER's variance adaptation estimates each parameter's σ from the
/// remembered rollouts' explorations as drawn.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum VarianceRule {
    /// One σ per group (a dof's parameters of one kind), pooled over it.
    #[default]
    Pooled,
    /// One σ per parameter, its weighted mean square shrunk toward the
    /// group's pooled one with `prior` pseudo-rollouts:
    /// `c_i² = (n v_i + prior c_G²) / (n + prior)`, `n` the effective number
    /// of remembered rollouts (`1 / Σ ω²` of their normalised weights).
    Diagonal {
        /// Pseudo-rollouts of the pooled estimate (0: per parameter alone).
        prior: f64,
    },
}

impl VarianceRule {
    /// Whether it is the default, pooled rule.
    pub fn is_pooled(&self) -> bool {
        *self == VarianceRule::Pooled
    }
}

/// PoWER's exploration covariance: `θ + s L z`, `z` standard normal, `L`
/// the Cholesky factor of a covariance `Σ` that starts as `diag(σᵢ²)` and
/// after every update moves toward the reward-weighted estimate from the
/// remembered rollouts' explorations as drawn (each relative to the mean it
/// was drawn around, before the success rule's factor `s`),
/// `Σ_w = Σ_m Q^m ε^m ε^mᵀ / Σ_m Q^m`, by `Σ ← (1 − η) Σ + η Σ_w` (the
/// thesis's σᵢⱼ "meta-parameters of the exploration that can also be
/// optimized", §2.3; PI²-CMA's update, Stulp & Sigaud 2012).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Covariance {
    /// No covariance: each parameter explored with its own σ.
    #[default]
    Off,
    /// `Σ` learned, its size too.
    Full {
        /// The rate `η` in (0, 1].
        rate: f64,
        /// Weigh the remembered rollouts by rank instead of by `Q`:
        /// `log(μ + ½) − log k` for the `k`-th best of the `μ` explored ones
        /// (CMA-ES's weights), so that the one best rollout does not carry
        /// the estimate alone.
        #[serde(default, skip_serializing_if = "is_false")]
        ranked: bool,
    },
    /// `Σ` learned, rescaled after every update to the determinant it
    /// started with: its shape only; the size stays the initial σ's (times
    /// the success rule's factor, if on).
    Shape {
        /// The rate `η` in (0, 1].
        rate: f64,
        /// As [`Covariance::Full`]'s.
        #[serde(default, skip_serializing_if = "is_false")]
        ranked: bool,
    },
    /// `Σ`'s shape from a quadratic model of the return, fitted by least
    /// squares to the last `3/2 · (n + 1)(n + 2)/2` rollouts (refitted every
    /// `2n` updates once `(n + 1)(n + 2)/2 + n` have run; until then `diag(σᵢ²)`):
    /// `Σ ∝ A⁻¹` with `A = −∇²R̂` (its eigenvalues kept at least 10⁻⁶ of the
    /// largest), at the determinant `Π σᵢ²` it started with. With returns
    /// made positive as `exp(R)` and `R` quadratic, `A⁻¹` is the shape of
    /// the reward-weighted EM's covariance `(Σ⁻¹ + A)⁻¹` once it has
    /// converged, computed from the model instead of from the few rollouts
    /// that carry the weights. Its size is a factor on `Σ` set by the
    /// (1+1)-ES success rule (Rechenberg's 1/5 rule as in the (1+1)-CMA-ES,
    /// Igel et al. 2006): target 2/11 of the explored rollouts the new best,
    /// damping `1 + n/2`; nothing to tune. A model of the return: meant for
    /// returns close to quadratic in the learned parameters (the benchmarks,
    /// whose trajectory is linear in the weights and whose cost is quadratic).
    Quadratic,
}

impl Covariance {
    /// Whether it is off, the default.
    pub fn is_off(&self) -> bool {
        *self == Covariance::Off
    }

    /// Its rate `η`, if on.
    pub fn rate(&self) -> Option<f64> {
        match *self {
            Covariance::Off | Covariance::Quadratic => None,
            Covariance::Full { rate, .. } | Covariance::Shape { rate, .. } => Some(rate),
        }
    }

    /// Whether the estimate weighs the rollouts by rank.
    pub fn ranked(&self) -> bool {
        match *self {
            Covariance::Off | Covariance::Quadratic => false,
            Covariance::Full { ranked, .. } | Covariance::Shape { ranked, .. } => ranked,
        }
    }
}

/// The most parameters [`Covariance::Quadratic`] models: a quadratic in
/// 100 has 5,151 coefficients, fitted from the last 7,726 rollouts (6 MB of
/// them kept); the benchmarks have 10, the Cartesian ball-in-a-cup's shape
/// 93, the joint-space one's 217 (23,871 coefficients).
pub const QUADRATIC_MAX_PARAMETERS: usize = 100;

/// A covariance name that is not `off`, `quadratic`, `full:RATE` or
/// `shape:RATE` (RATE in (0, 1], optionally then `:rank`).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown covariance `{0}` (off, quadratic, full:RATE, shape:RATE, with RATE in (0, 1], then optionally :rank)")]
pub struct UnknownCovariance(pub String);

impl std::str::FromStr for Covariance {
    type Err = UnknownCovariance;

    /// `off`, `quadratic`, `full:RATE` or `shape:RATE`, each of the last
    /// two optionally followed by `:rank`.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let s = text.trim();
        let bad = || UnknownCovariance(s.to_string());
        match s {
            "off" => return Ok(Covariance::Off),
            "quadratic" => return Ok(Covariance::Quadratic),
            _ => {}
        }
        let mut parts = s.split(':');
        let (Some(kind), Some(rate)) = (parts.next(), parts.next()) else {
            return Err(bad());
        };
        let ranked = match parts.next() {
            None => false,
            Some("rank") => true,
            Some(_) => return Err(bad()),
        };
        if parts.next().is_some() {
            return Err(bad());
        }
        let rate = match rate.trim().parse::<f64>() {
            Ok(rate) if rate > 0.0 && rate <= 1.0 => rate,
            _ => return Err(bad()),
        };
        match kind {
            "full" => Ok(Covariance::Full { rate, ranked }),
            "shape" => Ok(Covariance::Shape { rate, ranked }),
            _ => Err(bad()),
        }
    }
}

impl std::fmt::Display for Covariance {
    /// The name [`Covariance::from_str`](std::str::FromStr) reads back.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (kind, rate, ranked) = match *self {
            Covariance::Off => return f.write_str("off"),
            Covariance::Quadratic => return f.write_str("quadratic"),
            Covariance::Full { rate, ranked } => ("full", rate, ranked),
            Covariance::Shape { rate, ranked } => ("shape", rate, ranked),
        };
        write!(f, "{kind}:{rate}{}", if ranked { ":rank" } else { "" })
    }
}

/// PoWER's success rule: once the memory is full of rollouts whose returns
/// are all within `ratio` of the best (for returns made positive as
/// `exp(R)`, `exp(R − R_best) ≥ ratio`), every new exploratory rollout that
/// is as good grows the exploration by `exp(step (1 − target) /
/// target)` and every one that is not shrinks it by `exp(−step)`, so that at
/// equilibrium a fraction `target` of the rollouts stays near the best
/// (Rechenberg's 1/5 rule with a target of `target`). The factor multiplies
/// σ, in [[`super::power::VARIANCE_FLOOR`], 1]; before the memory is full of
/// near-best rollouts it does not move.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SuccessRule {
    /// The fraction of exploratory rollouts near the best it aims at, in (0, 1).
    pub target: f64,
    /// What "near the best" is: a return of at least `ratio` times the best.
    pub ratio: f64,
    /// The logarithm of the factor a rollout that is not near the best
    /// shrinks the exploration by.
    pub step: f64,
    /// How many of the best remembered rollouts must be near the best for
    /// the rule to act (0: all the memory holds); with
    /// [`SuccessCriterion::Task`], how many remembered rollouts must have
    /// succeeded.
    #[serde(default)]
    pub quorum: usize,
    /// What counts as a rollout near the best.
    #[serde(default)]
    pub criterion: SuccessCriterion,
}

/// What PoWER's success rule counts as a good rollout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SuccessCriterion {
    /// A return of at least the rule's ratio times the best remembered.
    #[default]
    Return,
    /// The task's own success ([`Feedback::success`]; a rollout whose
    /// success is not known does not move the rule). The returns alone
    /// cannot tell a cluster of near misses from one of catches.
    Task,
}

/// The baseline of the gradient learners eNAC and VPG.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Baseline {
    /// The algorithm's own: eNAC's constant `R_ref` fitted with the gradient
    /// (Alg. 2.3), VPG's per-parameter optimal `b_n` (Alg. 2.2).
    #[default]
    Optimal,
    /// The batch's mean return (for eNAC, subtracted before a regression
    /// without the constant column).
    Mean,
    /// None: the raw returns.
    None,
}

impl Baseline {
    /// Every baseline, in the order of listings.
    pub const ALL: [Baseline; 3] = [Baseline::Optimal, Baseline::Mean, Baseline::None];

    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Baseline::Optimal => "optimal",
            Baseline::Mean => "mean",
            Baseline::None => "none",
        }
    }

    /// The baseline called `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|b| b.name() == name)
    }
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            sigma: 1.0,
            learning_rate: 0.1,
            batch: 10,
            memory: 10,
            window: 0,
            adapt_variance: false,
            decay: 1.0,
            remember_initial: false,
            fisher_step: false,
            baseline: Baseline::Optimal,
            variance_rule: VarianceRule::Pooled,
            success_rule: None,
            sharpness: 0.0,
            covariance: Covariance::Off,
        }
    }
}

impl Settings {
    /// Checks every value is in its range.
    pub fn check(&self) -> Result<(), LearnerError> {
        check(*self)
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
    if !(s.sharpness.is_finite() && s.sharpness >= 0.0) {
        return bad("sharpness", s.sharpness, "finite and non-negative");
    }
    if let VarianceRule::Diagonal { prior } = s.variance_rule {
        if !(prior.is_finite() && prior >= 0.0) {
            return bad("variance_rule.prior", prior, "finite and non-negative");
        }
    }
    if let Some(rate) = s.covariance.rate() {
        if !(rate > 0.0 && rate <= 1.0) {
            return bad("covariance.rate", rate, "in (0, 1]");
        }
    }
    if let Some(r) = s.success_rule {
        if !(r.target > 0.0 && r.target < 1.0) {
            return bad("success_rule.target", r.target, "in (0, 1)");
        }
        if !(r.ratio > 0.0 && r.ratio <= 1.0) {
            return bad("success_rule.ratio", r.ratio, "in (0, 1]");
        }
        if !(r.step.is_finite() && r.step > 0.0) {
            return bad("success_rule.step", r.step, "finite and positive");
        }
    }
    Ok(())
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
    /// PoWER's quadratic covariance over more parameters than it can model.
    #[error("PoWER's quadratic covariance models at most {QUADRATIC_MAX_PARAMETERS} parameters, here {parameters}: a quadratic in them has {coefficients} coefficients to fit from as many rollouts; choose --covariance off or full:RATE")]
    TooManyForQuadratic {
        /// The parameters learned.
        parameters: usize,
        /// The coefficients of a quadratic in them.
        coefficients: usize,
    },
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_covariance_reads_back_what_it_prints_and_refuses_what_is_not_one() {
        let all = [
            Covariance::Off,
            Covariance::Quadratic,
            Covariance::Full {
                rate: 0.01,
                ranked: false,
            },
            Covariance::Shape {
                rate: 1.0,
                ranked: true,
            },
        ];
        for c in all {
            assert_eq!(c.to_string().parse::<Covariance>(), Ok(c), "{c}");
        }
        for bad in [
            "",
            "full",
            "full:",
            "full:0",
            "full:1.5",
            "full:nan",
            "shape:-1",
            "full:0.1:rnk",
            "full:0.1:rank:x",
            "quadratic:2",
            "diagonal",
        ] {
            let err = bad.parse::<Covariance>().unwrap_err();
            assert!(
                err.to_string().contains("unknown covariance"),
                "{bad}: {err}"
            );
        }
    }
}
