//! Every seed of an experiment, derived from the one the user gives.
//!
//! A stream of random numbers is named here once and derived from its
//! parent seed by [`derive_seed`] (SplitMix64), so results depend on the
//! seed and on what a number is for, never on the order or the threads
//! things ran on. The values of the names are part of every figure's
//! identity: changing one changes results.

/// SplitMix64: a seed for stream `index` of experiment `seed`.
pub fn derive_seed(seed: u64, index: u64) -> u64 {
    let mut z = seed
        ^ index
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(0x6A09_E667_F3BC_C909);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The named streams of one seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// The learner's own draws (exploration, candidate noise) in a run.
    Learner,
    /// The in-memory bus's faults in a run over the bus.
    BusFaults,
    /// The pipeline's shape stage (its run seed).
    ShapeStage,
    /// The pipeline's tuning of the hand-tuned coupling.
    HandTuning,
    /// The pipeline's coupling test set (the learning curve's perturbations).
    CouplingTest,
    /// The pipeline's coupling stage (its run seed).
    CouplingStage,
    /// The pipeline's evaluation on held-out perturbations.
    HeldOut,
    /// The swing-up pipeline's learning run.
    SwingUp,
    /// The perturbation the demo's figures and replay show.
    Figures,
}

impl Stream {
    /// The stream's index under its parent seed.
    pub const fn index(self) -> u64 {
        match self {
            Stream::Learner => u64::MAX,
            Stream::BusFaults => 0xB05,
            Stream::ShapeStage => 1,
            Stream::HandTuning => 2,
            Stream::CouplingTest => 3,
            Stream::CouplingStage => 4,
            Stream::HeldOut => 0xE7A1,
            Stream::SwingUp => 5,
            Stream::Figures => 0xF16,
        }
    }

    /// The stream's seed under `seed`.
    pub fn of(self, seed: u64) -> u64 {
        derive_seed(seed, self.index())
    }
}

/// What a set of evaluation rollouts is for, which decides the seeds of
/// their initial states: rollout `i` of a set with seed `s` starts from
/// `derive_seed(s ^ tag, i)`, so sets for different purposes never share a
/// perturbation even under the same seed (tested: disjoint from training's).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trials {
    /// The learning curve's test set, scored after every update. Unperturbed,
    /// it is the nominal rollout (seed 0), the one every tool runs.
    LearningCurve,
    /// Perturbations never seen in training or tuning (`evaluate`, the
    /// pipeline's robustness table).
    HeldOut,
}

impl Trials {
    const fn tag(self) -> u64 {
        match self {
            Trials::LearningCurve => 0x7E57_0000_0000_0000,
            Trials::HeldOut => 0xE7A1_0000_0000_0000,
        }
    }

    /// The seed of rollout `i` of a set with seed `seed` at perturbation `scale`.
    pub fn seed(self, seed: u64, i: u64, scale: f64) -> u64 {
        match self {
            Trials::LearningCurve if scale <= 0.0 => 0,
            _ => derive_seed(seed ^ self.tag(), i),
        }
    }
}

/// The environment seed of rollout `number` of a run with seed `seed`.
pub fn rollout_seed(seed: u64, number: u64) -> u64 {
    derive_seed(seed, number)
}

/// The seed of run `run` of learner `learner` (its index in the comparison)
/// in a comparison with seed `seed`.
pub fn comparison_run_seed(seed: u64, learner: usize, run: usize) -> u64 {
    derive_seed(derive_seed(seed, learner as u64), run as u64)
}

/// The experiment seed the sweeps of `docs/tuning.md` ran the pipeline and
/// `learn` with (`--seed 1001`, and `learn --seed 1001` to `1008`): never
/// the seed the README's figures are reported with (1, the default).
pub const TUNING_SEED: u64 = 1001;

/// The seed of run `run` of a study (many runs of the pipeline) with seed `seed`.
pub fn study_run_seed(seed: u64, run: usize) -> u64 {
    derive_seed(seed, run as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn issue_12_tuning_seeds_never_meet_the_reported_runs() {
        // The demo's runs under the reported seed 1 and under the tuning
        // seed, and every stream each run derives, are disjoint; so are the
        // seeds `learn` was swept with and the reported runs' streams.
        let streams = [
            Stream::Learner,
            Stream::ShapeStage,
            Stream::HandTuning,
            Stream::CouplingTest,
            Stream::CouplingStage,
            Stream::HeldOut,
        ];
        let derived = |seed: u64| -> std::collections::HashSet<u64> {
            (0..100)
                .map(|r| study_run_seed(seed, r))
                .flat_map(|run| std::iter::once(run).chain(streams.iter().map(move |s| s.of(run))))
                .collect()
        };
        let reported = derived(1);
        let tuning = derived(TUNING_SEED);
        assert!(reported.is_disjoint(&tuning));
        let swept: Vec<u64> = (TUNING_SEED..TUNING_SEED + 8)
            .flat_map(|s| [s, Stream::Learner.of(s)])
            .collect();
        assert!(swept.iter().all(|s| !reported.contains(s)));
    }

    #[test]
    fn evaluation_seeds_never_meet_training_seeds() {
        // Training rollouts of a run draw rollout_seed(seed, n); the sets
        // tagged above must not reuse one of them under the same seed.
        for seed in [0u64, 1, 7, 12345] {
            let training: std::collections::HashSet<u64> =
                (0..20_000).map(|n| rollout_seed(seed, n)).collect();
            for set in [Trials::LearningCurve, Trials::HeldOut] {
                for i in 0..2_000 {
                    assert!(!training.contains(&set.seed(seed, i, 1.0)), "{set:?} {i}");
                }
            }
            let curve: std::collections::HashSet<u64> = (0..2_000)
                .map(|i| Trials::LearningCurve.seed(seed, i, 1.0))
                .collect();
            assert!((0..2_000).all(|i| !curve.contains(&Trials::HeldOut.seed(seed, i, 1.0))));
        }
    }
}
