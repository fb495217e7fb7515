//! Synthetic demonstrations, standing in for kinesthetic teach-in: the
//! movement profiles the tasks' own teach-ins are built from, and generic
//! minimum-jerk and multi-hump movements.
//!
//! Every generator is a closed-form function of time evaluated with `libm`,
//! so the files made from them ([`crate::bundled`]) regenerate bit for bit on
//! any platform. Demonstrations carry positions only, so the trainer's
//! derivative filter is exercised. Nothing here knows a task: the tasks use
//! these profiles, not the other way round.

use crate::demo::{Channel, Demonstration};

/// Minimum-jerk profile `10s³ − 15s⁴ + 6s⁵` on `s ∈ [0, 1]`.
pub fn minimum_jerk_profile(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 + s * (-15.0 + 6.0 * s))
}

/// Sample times `0, 1/rate, …, duration`.
pub fn sample_times(duration: f64, rate: f64) -> Vec<f64> {
    let n = (duration * rate).round() as usize;
    (0..=n).map(|i| i as f64 / rate).collect()
}

/// Minimum-jerk point-to-point movements, one per `(name, start, goal)`.
pub fn minimum_jerk(dofs: &[(&str, f64, f64)], duration: f64, rate: f64) -> Demonstration {
    let time = sample_times(duration, rate);
    let dofs = dofs
        .iter()
        .map(|&(name, start, goal)| {
            let q = time
                .iter()
                .map(|t| start + (goal - start) * minimum_jerk_profile(t / duration))
                .collect();
            Channel::new(name, q)
        })
        .collect();
    Demonstration {
        time,
        dofs,
        ext: Vec::new(),
    }
}

/// Point-to-point movements with `humps` oscillations of size `amplitude`
/// superimposed under a smooth window, so they start and end at rest; one per
/// `(name, start, goal, amplitude, humps)`.
pub fn multi_hump(dofs: &[(&str, f64, f64, f64, f64)], duration: f64, rate: f64) -> Demonstration {
    let time = sample_times(duration, rate);
    let dofs = dofs
        .iter()
        .map(|&(name, start, goal, amplitude, humps)| {
            let q = time
                .iter()
                .map(|t| {
                    let s = t / duration;
                    let window = 0.5 * (1.0 - libm::cos(2.0 * core::f64::consts::PI * s));
                    start
                        + (goal - start) * minimum_jerk_profile(s)
                        + amplitude * window * libm::sin(core::f64::consts::PI * humps * s)
                })
                .collect();
            Channel::new(name, q)
        })
        .collect();
    Demonstration {
        time,
        dofs,
        ext: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimum_jerk_starts_and_ends_at_rest() {
        assert_eq!(minimum_jerk_profile(0.0), 0.0);
        assert_eq!(minimum_jerk_profile(1.0), 1.0);
        let h = 1e-6;
        assert!((minimum_jerk_profile(h) / h).abs() < 1e-9);
    }
}
