//! Per-step exploration noise drawn by the core, replayable anywhere.
//!
//! Learners that explore in action space (eNAC, VPG, RWR) add Gaussian noise
//! `ε ~ N(0, σ²)` to every dof's forcing term at every tick, so the policy's
//! mean stays linear in the shape weights (`f_k = z ψᵀ w_k + ε`). The noise
//! comes from a named, portable generator (PCG-XSH-RR 64/32, `rand_pcg::Pcg32`)
//! seeded explicitly and turned into normal deviates by the ziggurat method
//! (`crate::ziggurat`: single-precision arithmetic and [`crate::math`] only),
//! so the robot's core and the trainer that replays a rollout draw the same
//! bits on any platform. `rand`'s `StdRng` and `SmallRng` promise no such
//! thing.
//!
//! Draw order: one deviate per active dof per tick, dof 0 first.
//!
//! Until issue 16 the deviates came from the Box–Muller transform (an `ln`,
//! a `sqrt` and two `cos` for every two deviates): 12.3 ns a deviate on the
//! host against the ziggurat's 4.2 ns (`cargo bench -p firmware-core --bench
//! core_tick -- exploration`, both in one session), where the noise had been
//! a quarter of an action-space learner's run. The stream of a seed changed
//! with it, and with it the protocol's schema hash, so a core and a trainer
//! on either side of the change refuse each other.

use rand_pcg::Pcg32;

/// The generator's stream, fixed so that a seed alone names a sequence.
const STREAM: u64 = 0x6d70_5f6e_6f69_7365; // "mp_noise"

/// Seed and size of per-step exploration.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Exploration {
    /// Seed of the noise sequence.
    pub seed: u64,
    /// Standard deviation `σ` in forcing-term units.
    pub sigma: f32,
}

/// A stream of `N(0, σ²)` deviates.
#[derive(Debug, Clone)]
pub struct GaussianNoise {
    rng: Pcg32,
    sigma: f32,
}

impl GaussianNoise {
    /// The stream named by `exploration`.
    pub fn new(exploration: Exploration) -> Self {
        Self {
            rng: Pcg32::new(exploration.seed, STREAM),
            sigma: exploration.sigma,
        }
    }

    /// The next deviate, `σ` times a standard normal one.
    pub fn next_deviate(&mut self) -> f32 {
        self.sigma * crate::ziggurat::standard_normal(&mut self.rng)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_bits_other_seed_other_bits() {
        let e = Exploration {
            seed: 42,
            sigma: 2.0,
        };
        let mut a = GaussianNoise::new(e);
        let mut b = GaussianNoise::new(e);
        let mut c = GaussianNoise::new(Exploration { seed: 43, ..e });
        let mut differs = false;
        for _ in 0..1000 {
            let (x, y, z) = (a.next_deviate(), b.next_deviate(), c.next_deviate());
            assert_eq!(x.to_bits(), y.to_bits());
            differs |= x != z;
        }
        assert!(differs);
    }

    #[test]
    fn deviates_have_the_asked_moments() {
        let mut n = GaussianNoise::new(Exploration {
            seed: 7,
            sigma: 0.5,
        });
        let count = 200_000;
        let (mut sum, mut sq) = (0.0f64, 0.0f64);
        for _ in 0..count {
            let x = f64::from(n.next_deviate());
            assert!(x.is_finite());
            sum += x;
            sq += x * x;
        }
        let mean = sum / count as f64;
        let std = (sq / count as f64 - mean * mean).sqrt();
        // The ziggurat's common path uses no transcendental function, so
        // micromath's approximate `exp` and `ln` (in the wedges and the tail)
        // move σ far less than they moved Box–Muller's.
        let tolerance = 0.005;
        assert!(mean.abs() < 0.005, "mean {mean}");
        assert!((std - 0.5).abs() < tolerance, "std {std}");
    }

    /// The stream a seed names is part of the protocol: a learner replays
    /// it from a `StartRollout`'s seed, and `protocol::message::SCHEMA_HASH`
    /// describes the generator so that a host and a core that draw
    /// different streams refuse each other at `Hello`. A change that fails
    /// this test changes what a seed means: change that description with it.
    #[test]
    fn the_stream_of_a_seed_is_pinned() {
        let mut n = GaussianNoise::new(Exploration {
            seed: 1,
            sigma: 1.0,
        });
        let drawn: [u32; 8] = core::array::from_fn(|_| n.next_deviate().to_bits());
        assert_eq!(
            drawn,
            [
                0x3f29_5bbc,
                0xbea2_9e66,
                0x3ef6_9834,
                0x3dea_a130,
                0xbf25_f930,
                0x3f8f_b239,
                0xbc79_ce4f,
                0xbf85_7b34
            ]
        );
    }
}
