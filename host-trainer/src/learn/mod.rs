//! Learning by trial and error: the learners of §2 behind one ask/tell trait.
//!
//! A learner proposes candidates ([`Learner::ask`]) and is told what each one
//! earned ([`Learner::tell`]); it never runs anything itself, so the same
//! learner drives the in-process simulation or a robot over CAN. A
//! [`Candidate`] is a whole policy plus, for learners that explore in action
//! space, the seed and σ of the per-step noise the core draws and the learner
//! replays ([`firmware_core::exploration`]).
//!
//! - [`learner`]: the ask/tell trait and its values; [`any`]: any learner
//!   as one value, for runs and checkpoints.
//! - [`space`]: which parameters are learned and their per-tick features;
//!   [`gain_map`]: a joint-space coupling learned as Cartesian gains.
//! - [`action`]: what the action-space learners (eNAC, VPG, RWR) share.
//! - [`bookkeeping`]: returns, reward-to-go and the best-rollout memory, shared.
//! - [`sampling`]: the random draws, the same on every platform; `linalg`:
//!   the per-update decompositions, in kept storage.
//! - [`tuning`]: every learner's open parameters on every task, in one table.
//! - one file per learner: [`power`] (Alg. 2.5), [`enac`] (Alg. 2.3),
//!   [`vpg`] (Alg. 2.2), [`fdg`] (Alg. 2.1), [`rwr`] (Alg. 2.4), and beyond
//!   the thesis [`cmaes`] and [`pibb`].

pub mod action;
pub mod any;
pub mod bookkeeping;
pub mod cmaes;
pub mod enac;
mod exploration;
pub mod fdg;
pub mod gain_map;
pub mod learner;
mod linalg;
pub mod pibb;
pub mod power;
pub mod rwr;
pub mod sampling;
pub mod space;
pub mod tuning;
pub mod vpg;

pub use any::AnyLearner;
pub use gain_map::{GainMap, SpaceError};
pub use learner::{
    Algorithm, Baseline, Candidate, Covariance, Feedback, Learner, LearnerError, Settings,
    SuccessCriterion, SuccessRule, UnknownCovariance, VarianceRule,
};
pub use space::{ParamKindSet, ParamSpace};
