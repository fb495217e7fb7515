//! The open parameters of every learner on every task, in one table.
//!
//! §4.2: "All open parameters were manually optimized for each algorithm in
//! order to maximize the performance while not destabilizing the convergence
//! of the learning process." Here every learner got the same effort: one
//! sweep of its step-size parameter (σ or the learning rate) over three to
//! six values about a factor of 3 apart, 3 runs each of the task's rollout
//! budget, extended once past the grid's edge when the best value sat on it,
//! keeping the value with the best mean final return that did not diverge in
//! any run. Batch sizes are each algorithm's usual choice (PoWER one new
//! rollout per update reusing the 10 best, the regression learners the
//! parameter count plus 5, CMA-ES Hansen's default λ). The sweeps and their
//! results are in `docs/tuning.md`; every cell there is a `host-trainer learn`
//! command with `--sigma` or `--learning-rate`. eNAC and VPG on `reach` got
//! more: σ, learning rate and batch swept together on tuning seeds (VPG also
//! with and without its Fisher-scaled step), then the baseline, the same grid
//! for both.

use sim_harness::TaskId;

use super::learner::{
    Algorithm, Baseline, Covariance, Settings, SuccessCriterion, SuccessRule, VarianceRule,
};

/// PoWER's exploration σ on the coupling gains `κ`, `δ` of the ball-in-a-cup,
/// in physical units (1/s² of cup acceleration per metre of deviation,
/// `ParamSpace::unit`), learned from zero gains; swept with the memory, the
/// window and the coupling kernels on tuning seeds (`docs/tuning.md`).
pub const COUPLING_SIGMA: f64 = 30.0;

/// Scale of the ball's perturbations, in units of §4.5's σ, that the
/// coupling learns on: §4.5's own σ. The thesis sets them "according to the
/// desired stability region", and the held-out tests go to 3× σ, but
/// learning on 1.5× or 2× σ did not hold more at 3× σ over 20 runs of each
/// of two tuning seeds (`docs/tuning.md`).
pub const COUPLING_TRAINING_SCALE: f64 = 1.0;

/// Coupling kernels per dof the pipeline learns from zero gains: §3.3's "it
/// can be useful to set N > M"; 2 beat 3, 4, 7 and 13 in the sweep
/// (`docs/tuning.md`). Imitation's own default stays 13 (§4.5).
pub const COUPLING_KERNELS: u16 = 2;

/// PoWER's memory, forgetting and variance rule on the coupling gains
/// (`docs/tuning.md`): the best 10 of the last 50 rollouts, so that a
/// candidate that drew easy perturbations once is not reused forever, and
/// a fixed σ (adapted per dof, each dof's two gains per kernel are too few
/// to pool and σ shrank from noise).
pub const COUPLING_POWER: PowerChoices = PowerChoices {
    memory: 10,
    window: 50,
    adapt_variance: false,
    success_rule: None,
};

/// PoWER's success rule on the ball-in-cup shapes: once the 10 remembered
/// rollouts all return at least 97 % of the best (a catch; a ball on the
/// rim returns 65–78 %, so the rule waits for the swing to succeed), σ
/// shrinks until 95 % of the explorations are as good. Swept on the tuning
/// seeds (`docs/tuning.md`): failed explorations among rollouts 101–150
/// fall from 54 % to 0.8 % (Cartesian) and from 21 % to 0.4 % (joint
/// space) with the same first and constant success of every run.
pub const SHAPE_SUCCESS_RULE: SuccessRule = SuccessRule {
    target: 0.95,
    ratio: 0.97,
    step: 0.5,
    quorum: 0,
    criterion: SuccessCriterion::Return,
};

/// The PoWER settings a pipeline stage can choose besides σ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerChoices {
    /// Best rollouts each update reuses.
    pub memory: usize,
    /// Rollouts older than the last `window` are forgotten (0: never).
    pub window: usize,
    /// Adapt the exploration variance.
    pub adapt_variance: bool,
    /// The success rule on σ, if any.
    pub success_rule: Option<SuccessRule>,
}

impl PowerChoices {
    /// The tuned choices of PoWER on `task` (`learn::tuning`).
    pub fn tuned(task: TaskId) -> Self {
        let s = settings(task, Algorithm::Power, 1);
        Self {
            memory: s.memory,
            window: s.window,
            adapt_variance: s.adapt_variance,
            success_rule: s.success_rule,
        }
    }

    /// `settings` with these choices.
    pub fn apply(self, mut settings: Settings) -> Settings {
        settings.memory = self.memory;
        settings.window = self.window;
        settings.adapt_variance = self.adapt_variance;
        settings.success_rule = self.success_rule;
        settings
    }
}

/// PoWER's σ on the joint-space coupling's Cartesian same-axis gains
/// (`learn::GainMap`), in the Cartesian task's units (`docs/tuning.md`).
pub const JOINT_COUPLING_SIGMA: f64 = COUPLING_SIGMA;

/// PoWER's other choices on the joint-space coupling's Cartesian gains
/// (`docs/tuning.md`).
pub const JOINT_COUPLING_POWER: PowerChoices = COUPLING_POWER;

/// Perturbations each joint-space coupling candidate is scored on: 3, so
/// that the budget holds more candidates (5, the Cartesian stage's, learns
/// more slowly; `docs/tuning.md`).
pub const JOINT_COUPLING_BATCH: usize = 3;

/// Rollouts of the joint-space coupling stage, every perturbation counted:
/// at 1,000 and 2,000 it is still learning, 4,000 hold what 3,000 do
/// (`docs/tuning.md`).
pub const JOINT_COUPLING_ROLLOUTS: usize = 3000;

/// Rollouts between the joint-space coupling's learning-curve scores: with
/// a candidate every 3 rollouts, scoring every update on 10 test states
/// would cost three times the learning.
pub const JOINT_COUPLING_SCORE_EVERY: usize = 30;

/// The joint-space coupling stage's result is the mean that scored best on
/// its learning curve (10 test states of its own), not the last mean: on
/// both tuning seeds it holds 1–2 points more at 2× and 3× σ, where the last
/// mean has often wandered off a better one (`docs/tuning.md`). The
/// Cartesian stage ties with and without it and keeps the last mean.
pub const JOINT_COUPLING_KEEP_BEST: bool = true;

/// PoWER's σ on the joint-space coupling when every gain from the ball's
/// three axes to the seven joints is learned on its own, from the
/// hand-tuned PD mapped through the WAM's Jacobian: 30 drifts away from
/// that start and loses success, 10 keeps it (`docs/tuning.md`).
pub const JOINT_EVERY_GAIN_SIGMA: f64 = 10.0;

/// PoWER's memory on every joint-space gain: the best ever seen, so the
/// hand-tuned start is not forgotten after 50 rollouts.
pub const JOINT_EVERY_GAIN_POWER: PowerChoices = PowerChoices {
    window: 0,
    ..COUPLING_POWER
};

/// The settings of `algorithm` on `task`, with `dims` learned parameters.
pub fn settings(task: TaskId, algorithm: Algorithm, dims: usize) -> Settings {
    let regression_batch = dims + 5;
    let cmaes_lambda = 4 + (3.0 * libm::log(dims.max(1) as f64)).floor() as usize;
    // (sigma, learning rate, batch, memory, adapt variance, decay); the
    // sweep that chose each value is in `docs/tuning.md`.
    let (sigma, learning_rate, batch, memory, adapt, decay) = match (task, algorithm) {
        (TaskId::Reach, Algorithm::Power) => (10.0, 1.0, 1, 10, false, 1.0),
        // eNAC and VPG on reach: σ, learning rate and batch swept together
        // (VPG with its step scaled by the Fisher diagonal, `fisher_step`).
        (TaskId::Reach, Algorithm::Enac) => (1.0, 3.6, 20, 1, false, 1.0),
        (TaskId::Reach, Algorithm::Vpg) => (1.0, 3.6, regression_batch, 1, false, 1.0),
        (TaskId::Reach, Algorithm::Fdg) => (10.0, 1.0, regression_batch, 1, false, 1.0),
        (TaskId::Reach, Algorithm::Rwr) => (30.0, 1.0, regression_batch, 1, false, 1.0),
        (TaskId::Reach, Algorithm::Cmaes) => (10.0, 1.0, cmaes_lambda, 1, false, 1.0),
        (TaskId::Reach, Algorithm::Pibb) => (10.0, 1.0, regression_batch, 1, false, 0.98),
        (TaskId::ViaPoint, Algorithm::Power) => (3.0, 1.0, 1, 10, false, 1.0),
        (TaskId::ViaPoint, Algorithm::Enac) => (30.0, 0.03, regression_batch, 1, false, 1.0),
        (TaskId::ViaPoint, Algorithm::Vpg) => (30.0, 1.0, regression_batch, 1, false, 1.0),
        (TaskId::ViaPoint, Algorithm::Fdg) => (10.0, 3.0, regression_batch, 1, false, 1.0),
        (TaskId::ViaPoint, Algorithm::Rwr) => (30.0, 1.0, regression_batch, 1, false, 1.0),
        (TaskId::ViaPoint, Algorithm::Cmaes) => (3.0, 1.0, cmaes_lambda, 1, false, 1.0),
        (TaskId::ViaPoint, Algorithm::Pibb) => (10.0, 1.0, regression_batch, 1, false, 0.98),
        // Swing-up: weights O(10-100), returns O(-1), so the gradient
        // learners need large rates.
        (TaskId::SwingUp, Algorithm::Power) => (100.0, 1.0, 1, 10, false, 1.0),
        (TaskId::SwingUp, Algorithm::Enac) => (30.0, 1.0e4, regression_batch, 1, false, 1.0),
        (TaskId::SwingUp, Algorithm::Vpg) => (30.0, 1.0e5, regression_batch, 1, false, 1.0),
        (TaskId::SwingUp, Algorithm::Fdg) => (10.0, 3.0e5, regression_batch, 1, false, 1.0),
        (TaskId::SwingUp, Algorithm::Rwr) => (1000.0, 1.0, regression_batch, 1, false, 1.0),
        (TaskId::SwingUp, Algorithm::Cmaes) => (30.0, 1.0, cmaes_lambda, 1, false, 1.0),
        (TaskId::SwingUp, Algorithm::Pibb) => (100.0, 1.0, regression_batch, 1, false, 0.98),
        // Ball-in-a-cup, PoWER on the shape weights: swept 10/30/100/300
        // on 6 (Cartesian) and 4 (joint) seeds, 200 rollouts each, for the
        // earliest constant success, then the variance adaptation on for
        // fewer failed explorations once the ball goes in (docs/tuning.md).
        // The other learners are not tuned on these tasks.
        (TaskId::BallInCup, Algorithm::Power) => (100.0, 1.0, 1, 10, true, 1.0),
        (TaskId::BallInCupJoint, Algorithm::Power) => (30.0, 1.0, 1, 10, true, 1.0),
        (_, Algorithm::Pibb) => (30.0, 1.0, regression_batch, 1, false, 0.98),
        (_, Algorithm::Cmaes) => (30.0, 1.0, cmaes_lambda, 1, false, 1.0),
        (_, Algorithm::Fdg) => (10.0, 3.0e4, regression_batch, 1, false, 1.0),
        (_, Algorithm::Rwr) => (1000.0, 1.0, regression_batch, 1, false, 1.0),
        (_, Algorithm::Enac | Algorithm::Vpg) => (30.0, 3.0e4, regression_batch, 1, false, 1.0),
    };
    Settings {
        sigma,
        learning_rate,
        batch,
        memory,
        // Ball-in-a-cup's shape: forgetting what is older than the last 50
        // changes no success of the mean and lets the variance adaptation
        // shrink further (docs/tuning.md); elsewhere the best are kept.
        window: match (task, algorithm) {
            (TaskId::BallInCup | TaskId::BallInCupJoint, Algorithm::Power) => 50,
            _ => 0,
        },
        adapt_variance: adapt,
        decay,
        remember_initial: true,
        // Swept on `reach` only; elsewhere VPG keeps the plain step its
        // learning rate was swept with.
        fisher_step: matches!((task, algorithm), (TaskId::Reach, Algorithm::Vpg)),
        // Each algorithm's own baseline; on `reach` the batch's mean return
        // tied with it and no baseline diverged (docs/tuning.md).
        baseline: Baseline::Optimal,
        variance_rule: VarianceRule::Pooled,
        // Ball-in-a-cup's shape: exploration shrinks once the swing
        // succeeds (`SHAPE_SUCCESS_RULE`); elsewhere not swept.
        success_rule: match (task, algorithm) {
            (TaskId::BallInCup | TaskId::BallInCupJoint, Algorithm::Power) => {
                Some(SHAPE_SUCCESS_RULE)
            }
            _ => None,
        },
        sharpness: 0.0,
        // PoWER on the benchmarks, whose return is quadratic in the weights
        // (condition numbers 3.5e3 on `reach`, 1.9e4 on `via-point`): the
        // exploration's shape from a quadratic model of the returns ends
        // within 1 % of the optimum in 20 of 20 tuning runs on both, where
        // the fixed σ ends 11 % above in all (docs/tuning.md).
        covariance: match (task, algorithm) {
            (TaskId::Reach | TaskId::ViaPoint, Algorithm::Power) => Covariance::Quadratic,
            _ => Covariance::Off,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_success_rule_is_on_for_the_ball_in_cup_shapes_and_off_for_their_coupling() {
        for task in [TaskId::BallInCup, TaskId::BallInCupJoint] {
            let shape = PowerChoices::tuned(task);
            assert_eq!(shape.success_rule, Some(SHAPE_SUCCESS_RULE));
            assert_eq!(
                shape
                    .apply(settings(task, Algorithm::Power, 3))
                    .success_rule,
                Some(SHAPE_SUCCESS_RULE)
            );
            // The coupling stage starts from the same table but not its rule.
            for coupling in [COUPLING_POWER, JOINT_COUPLING_POWER] {
                let s = coupling.apply(settings(task, Algorithm::Power, 3));
                assert_eq!(s.success_rule, None);
            }
        }
        for task in [TaskId::Reach, TaskId::ViaPoint, TaskId::SwingUp] {
            for algorithm in Algorithm::ALL {
                assert_eq!(settings(task, algorithm, 10).success_rule, None);
            }
        }
        for algorithm in Algorithm::ALL {
            if algorithm != Algorithm::Power {
                assert_eq!(
                    settings(TaskId::BallInCup, algorithm, 10).success_rule,
                    None
                );
            }
        }
    }
}
