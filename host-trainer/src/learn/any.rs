//! Any learner as one value, dispatching to the learner of its
//! [`Algorithm`]: what a run and its checkpoint hold.

use firmware_core::HostParams;
use serde::{Deserialize, Serialize};
use sim_harness::RewardTransform;

use super::learner::{
    Algorithm, Candidate, Covariance, Feedback, Learner, LearnerError, Settings,
    QUADRATIC_MAX_PARAMETERS,
};
use super::space::ParamSpace;
use super::{cmaes, enac, fdg, pibb, power, rwr, vpg};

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
        settings.check()?;
        let quadratic =
            algorithm == Algorithm::Power && settings.covariance == Covariance::Quadratic;
        if quadratic && space.len() > QUADRATIC_MAX_PARAMETERS {
            let n = space.len();
            return Err(LearnerError::TooManyForQuadratic {
                parameters: n,
                coefficients: (n + 1) * (n + 2) / 2,
            });
        }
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
    fn ask_into(&mut self, batch: &mut Vec<Candidate>) {
        self.inner().ask_into(batch)
    }
    fn tell(&mut self, feedback: &[Feedback]) -> Result<(), LearnerError> {
        self.inner().tell(feedback)
    }
    fn mean(&self) -> HostParams {
        self.inner_ref().mean()
    }
    fn mean_into(&self, params: &mut HostParams) {
        self.inner_ref().mean_into(params)
    }
}
