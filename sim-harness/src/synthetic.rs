//! Synthetic demonstrations, standing in for kinesthetic teach-in: the
//! movement profiles the tasks' own teach-ins are built from, and generic
//! minimum-jerk, multi-hump and striking movements.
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

/// The quintic from rest at 0 to 1 at `s = 1`, where it arrives with the
/// slope `k` (its velocity in units of the mean velocity) and no
/// acceleration: `(10 − 4k)s³ + (7k − 15)s⁴ + (6 − 3k)s⁵`; `k = 0` is
/// [`minimum_jerk_profile`].
pub fn strike_profile(s: f64, k: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * ((10.0 - 4.0 * k) + s * ((7.0 * k - 15.0) + s * (6.0 - 3.0 * k)))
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

/// Strikes: movements from rest that end moving, one per `(name, start,
/// goal, k)`, arriving at `goal` with `k` times the mean velocity
/// `(goal − start)/duration` ([`strike_profile`]), as a hit or a throw
/// does; the recording stops at the moment of impact.
pub fn strike(dofs: &[(&str, f64, f64, f64)], duration: f64, rate: f64) -> Demonstration {
    let time = sample_times(duration, rate);
    let dofs = dofs
        .iter()
        .map(|&(name, start, goal, k)| {
            let q = time
                .iter()
                .map(|t| start + (goal - start) * strike_profile(t / duration, k))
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

    #[test]
    fn a_strike_starts_at_rest_and_arrives_at_its_slope() {
        for k in [0.0, 1.5, 2.5] {
            assert_eq!(strike_profile(0.0, k), 0.0);
            assert!((strike_profile(1.0, k) - 1.0).abs() < 1e-12);
            let h = 1e-6;
            let slope = (strike_profile(1.0, k) - strike_profile(1.0 - h, k)) / h;
            assert!((slope - k).abs() < 1e-4, "{k}: {slope}");
            let curve = (strike_profile(1.0, k) - 2.0 * strike_profile(1.0 - h, k)
                + strike_profile(1.0 - 2.0 * h, k))
                / (h * h);
            assert!(curve.abs() < 1e-2, "{k}: {curve}");
            assert_eq!(strike_profile(0.5, 0.0), minimum_jerk_profile(0.5));
        }
    }
}
