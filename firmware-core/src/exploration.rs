//! Per-step exploration noise drawn by the core, replayable anywhere.
//!
//! Learners that explore in action space (eNAC, VPG, RWR) add Gaussian noise
//! `ε ~ N(0, σ²)` to every dof's forcing term at every tick, so the policy's
//! mean stays linear in the shape weights (`f_k = z ψᵀ w_k + ε`). The noise
//! comes from a named, portable generator (PCG-XSH-RR 64/32, `rand_pcg::Pcg32`)
//! seeded explicitly and turned into normal deviates by the Box–Muller
//! transform through [`crate::math`], so the robot's core and the trainer that
//! replays a rollout draw the same bits on any platform. `rand`'s `StdRng` and
//! `SmallRng` promise no such thing.
//!
//! Draw order: one deviate per active dof per tick, dof 0 first.
//!
//! With the `micromath` backend the deviates are still deterministic, but
//! micromath's `ln` and `sqrt` inflate their standard deviation by about 6 %.

use rand_core::RngCore;
use rand_pcg::Pcg32;

use crate::math;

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
///
/// Each Box–Muller pair is drawn one call ahead: the call that hands out a
/// pair's second deviate draws the next pair, whose result that call does
/// not return. The values and their order are those of drawing each pair
/// when its first deviate is asked for; what changes is that a tick adding
/// the deviate to its forcing term no longer waits for the pair's `ln`,
/// `sqrt` and `cos` (about a hundred cycles of latency on the host), which
/// the processor runs beside the tick instead.
#[derive(Debug, Clone)]
pub struct GaussianNoise {
    rng: Pcg32,
    sigma: f32,
    /// The drawn pair: its radius and first cosine, kept apart so the first
    /// deviate is `σ · r · cos θ` in that order, and its second deviate,
    /// `r · sin θ`.
    radius: f32,
    cosine: f32,
    second: f32,
    /// Whether the pair's first deviate was handed out.
    first_taken: bool,
}

impl GaussianNoise {
    /// The stream named by `exploration`.
    pub fn new(exploration: Exploration) -> Self {
        let mut noise = Self {
            rng: Pcg32::new(exploration.seed, STREAM),
            sigma: exploration.sigma,
            radius: 0.0,
            cosine: 0.0,
            second: 0.0,
            first_taken: false,
        };
        noise.draw_pair();
        noise
    }

    /// A uniform deviate in `(0, 1]`, from the top 24 bits.
    fn uniform(&mut self) -> f32 {
        ((self.rng.next_u32() >> 8) + 1) as f32 * (1.0 / 16_777_216.0)
    }

    /// The next Box–Muller pair, from the next two uniform deviates.
    fn draw_pair(&mut self) {
        let u1 = self.uniform();
        let u2 = self.uniform();
        let radius = math::sqrt(-2.0 * math::ln(u1));
        let angle = core::f32::consts::TAU * u2;
        self.radius = radius;
        self.cosine = math::cos(angle);
        // sin(θ) = cos(θ − π/2) keeps the backend to one trigonometric function.
        self.second = radius * math::cos(angle - core::f32::consts::FRAC_PI_2);
        self.first_taken = false;
    }

    /// The next deviate, `σ` times a standard normal one.
    pub fn next_deviate(&mut self) -> f32 {
        if !self.first_taken {
            self.first_taken = true;
            return self.sigma * self.radius * self.cosine;
        }
        let z = self.sigma * self.second;
        self.draw_pair();
        z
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

    /// The stream as it drew each pair when its first deviate was asked for.
    struct DrawnWhenAsked {
        rng: Pcg32,
        sigma: f32,
        spare: Option<f32>,
    }

    impl DrawnWhenAsked {
        fn next(&mut self) -> f32 {
            if let Some(z) = self.spare.take() {
                return self.sigma * z;
            }
            let mut uniform = || ((self.rng.next_u32() >> 8) + 1) as f32 * (1.0 / 16_777_216.0);
            let u1 = uniform();
            let u2 = uniform();
            let radius = math::sqrt(-2.0 * math::ln(u1));
            let angle = core::f32::consts::TAU * u2;
            self.spare = Some(radius * math::cos(angle - core::f32::consts::FRAC_PI_2));
            self.sigma * radius * math::cos(angle)
        }
    }

    #[test]
    fn drawing_ahead_hands_out_the_same_bits() {
        for (seed, sigma) in [(0, 1.0), (42, 2.5), (u64::MAX, 1e-3), (7, 30.0)] {
            let e = Exploration { seed, sigma };
            let mut ahead = GaussianNoise::new(e);
            let mut asked = DrawnWhenAsked {
                rng: Pcg32::new(seed, STREAM),
                sigma,
                spare: None,
            };
            for i in 0..10_001 {
                let (a, b) = (ahead.next_deviate(), asked.next());
                assert_eq!(a.to_bits(), b.to_bits(), "seed {seed}, deviate {i}");
            }
        }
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
        // micromath's ln and sqrt bias Box–Muller's radius (σ comes out about
        // 6 % large); libm's do not.
        let tolerance = if cfg!(feature = "micromath") {
            0.05
        } else {
            0.005
        };
        assert!(mean.abs() < 0.005, "mean {mean}");
        assert!((std - 0.5).abs() < tolerance, "std {std}");
    }
}
