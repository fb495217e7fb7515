//! Several demonstrations of one skill: their common duration, each one
//! time-normalised to it, and how far they spread from each other.
//!
//! Time normalisation stretches a demonstration's time axis by
//! `k = T / T_d` (its duration `T_d` onto the common `T`, the mean), so
//! velocities scale by `1/k` and accelerations by `1/k²`. Normalising a
//! demonstration to its own duration changes nothing, bit for bit.

use sim_harness::{Channel, Demonstration};

use crate::policy::reproduce::interpolate;
use crate::policy::MIN_RANGE;

/// The mean duration of `demos` (0 for none).
pub fn common_duration(demos: &[Demonstration]) -> f64 {
    match demos {
        [] => 0.0,
        [one] => one.duration(),
        many => many.iter().map(Demonstration::duration).sum::<f64>() / many.len() as f64,
    }
}

/// `demo` with its time axis stretched onto `duration`, starting where it did.
pub fn normalised(demo: &Demonstration, duration: f64) -> Demonstration {
    let own = demo.duration();
    if own == duration || own.is_nan() || own <= 0.0 {
        return demo.clone();
    }
    let k = duration / own;
    let t0 = demo.time.first().copied().unwrap_or(0.0);
    let scale = |c: &Channel| Channel {
        name: c.name.clone(),
        position: c.position.clone(),
        velocity: c
            .velocity
            .as_ref()
            .map(|v| v.iter().map(|x| x / k).collect()),
        acceleration: c
            .acceleration
            .as_ref()
            .map(|a| a.iter().map(|x| x / (k * k)).collect()),
    };
    Demonstration {
        time: demo.time.iter().map(|t| t0 + (t - t0) * k).collect(),
        dofs: demo.dofs.iter().map(scale).collect(),
        ext: demo.ext.iter().map(scale).collect(),
    }
}

/// The spread of `demos` per dof: the RMS distance of each time-normalised
/// demonstration from their mean, over `samples` equally spaced instants of
/// the common duration, relative to the dof's range over all of them (at
/// least [`MIN_RANGE`]). 0 for one demonstration.
pub fn spread(demos: &[Demonstration], samples: usize) -> Vec<f64> {
    let duration = common_duration(demos);
    let normal: Vec<Demonstration> = demos.iter().map(|d| normalised(d, duration)).collect();
    let dofs = normal.iter().map(|d| d.dofs.len()).min().unwrap_or(0);
    let samples = samples.max(2);
    (0..dofs)
        .map(|k| {
            let curves: Vec<Vec<f64>> = normal
                .iter()
                .map(|d| {
                    let t0 = d.time.first().copied().unwrap_or(0.0);
                    let time: Vec<f64> = d.time.iter().map(|t| t - t0).collect();
                    (0..samples)
                        .map(|i| {
                            let t = duration * i as f64 / (samples - 1) as f64;
                            interpolate(&time, &d.dofs[k].position, t)
                        })
                        .collect()
                })
                .collect();
            let (lo, hi) = curves
                .iter()
                .flatten()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &q| {
                    (a.min(q), b.max(q))
                });
            let n = curves.len() as f64;
            let mut sum = 0.0;
            for i in 0..samples {
                let mean = curves.iter().map(|c| c[i]).sum::<f64>() / n;
                sum += curves.iter().map(|c| (c[i] - mean).powi(2)).sum::<f64>();
            }
            (sum / (n * samples as f64)).sqrt() / (hi - lo).max(MIN_RANGE)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_harness::synthetic::minimum_jerk;

    #[test]
    fn normalising_stretches_time_and_scales_the_derivatives() {
        let mut d = minimum_jerk(&[("a", 0.0, 1.0)], 1.0, 100.0);
        d.dofs[0].velocity = Some(vec![2.0; d.len()]);
        d.dofs[0].acceleration = Some(vec![4.0; d.len()]);
        let n = normalised(&d, 2.0);
        assert!((n.duration() - 2.0).abs() < 1e-12);
        assert_eq!(n.dofs[0].position, d.dofs[0].position);
        assert!((n.dofs[0].velocity.as_ref().unwrap()[3] - 1.0).abs() < 1e-12);
        assert!((n.dofs[0].acceleration.as_ref().unwrap()[3] - 1.0).abs() < 1e-12);
        assert_eq!(normalised(&d, d.duration()).time, d.time);
    }

    #[test]
    fn the_spread_of_copies_is_zero_and_of_shifted_copies_their_offset() {
        let a = minimum_jerk(&[("a", 0.0, 1.0)], 1.0, 500.0);
        let slow = minimum_jerk(&[("a", 0.0, 1.0)], 1.5, 500.0);
        assert!(spread(&[a.clone(), slow], 200)[0] < 1e-5);
        let mut b = a.clone();
        for q in &mut b.dofs[0].position {
            *q += 0.1;
        }
        // Each is 0.05 from the mean; the range over both is 1.1.
        let s = spread(&[a.clone(), b], 200)[0];
        assert!((s - 0.05 / 1.1).abs() < 1e-9, "{s}");
        assert_eq!(spread(&[a], 200), vec![0.0]);
    }
}
