//! Synthetic demonstrations, standing in for kinesthetic teach-in.
//!
//! Every generator is a closed-form function of time evaluated with `libm`,
//! so the files under `sim-harness/demos/` regenerate bit for bit on any
//! platform (`cargo run -p sim-harness --bin make-demos` rewrites them; a test
//! checks they are current). Demonstrations carry positions only, so the
//! trainer's derivative filter is exercised.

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

/// The swing-up teach-in ([`crate::tasks::swing_up::demonstration_angle`]) at 500 Hz.
pub fn swing_up() -> Demonstration {
    let duration = crate::tasks::swing_up::SWING_UP.duration;
    let time = sample_times(duration, 500.0);
    let phi = time
        .iter()
        .map(|&t| crate::tasks::swing_up::demonstration_angle(t))
        .collect();
    Demonstration {
        time,
        dofs: vec![Channel::new("phi", phi)],
        ext: Vec::new(),
    }
}

/// A teach-in for the benchmark tasks: a minimum-jerk movement of the task's
/// duration from 0 to its goal, and for `via-point` one that passes the via
/// point on the way (minimum jerk to `p_M` at `M`, then to the goal).
pub fn benchmark(constants: &crate::tasks::reach::BenchmarkConstants) -> Demonstration {
    let time = sample_times(constants.duration, 500.0);
    let (goal, t_end) = (constants.goal, constants.duration);
    let q = time
        .iter()
        .map(|&t| {
            if constants.c3 > 0.0 {
                let m = constants.via_time * t_end;
                if t <= m {
                    constants.via_point * minimum_jerk_profile(t / m)
                } else {
                    constants.via_point
                        + (goal - constants.via_point) * minimum_jerk_profile((t - m) / (t_end - m))
                }
            } else {
                goal * minimum_jerk_profile(t / t_end)
            }
        })
        .collect();
    Demonstration {
        time,
        dofs: vec![Channel::new("q", q)],
        ext: Vec::new(),
    }
}

/// The demonstrations bundled under `sim-harness/demos/`, by file name.
pub fn bundled() -> Vec<(&'static str, Demonstration)> {
    let joint = crate::tasks::ball_in_cup::demo::joint()
        .expect("the bundled swing stays inside the WAM's workspace");
    vec![
        ("reach.csv", benchmark(&crate::tasks::reach::REACH)),
        ("via-point.csv", benchmark(&crate::tasks::reach::VIA_POINT)),
        ("swing-up.csv", swing_up()),
        (
            "ball-in-cup.csv",
            crate::tasks::ball_in_cup::demo::cartesian(),
        ),
        ("ball-in-cup-joint.csv", joint),
        (
            "minimum-jerk.csv",
            minimum_jerk(
                &[
                    ("shoulder", 0.0, 1.0),
                    ("elbow", 0.5, -0.3),
                    ("wrist", -0.2, 0.4),
                ],
                2.0,
                500.0,
            ),
        ),
        (
            "multi-hump.csv",
            multi_hump(
                &[
                    ("shoulder", 0.0, 1.0, 0.4, 3.0),
                    ("elbow", 0.5, -0.3, 0.3, 5.0),
                    ("wrist", -0.2, 0.4, 0.25, 4.0),
                ],
                2.0,
                500.0,
            ),
        ),
    ]
}

/// Path of the folder holding the bundled demonstrations.
pub fn demos_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("demos")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demo::WriteOptions;

    #[test]
    fn minimum_jerk_starts_and_ends_at_rest() {
        assert_eq!(minimum_jerk_profile(0.0), 0.0);
        assert_eq!(minimum_jerk_profile(1.0), 1.0);
        let h = 1e-6;
        assert!((minimum_jerk_profile(h) / h).abs() < 1e-9);
    }

    #[test]
    fn bundled_files_are_current_and_parse() {
        for (name, demo) in bundled() {
            let path = demos_dir().join(name);
            let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
                panic!(
                    "{}: {e}; run `cargo run -p sim-harness --bin make-demos`",
                    path.display()
                )
            });
            assert_eq!(
                text,
                demo.to_csv(WriteOptions::default()),
                "{name} is stale; run make-demos"
            );
            assert_eq!(Demonstration::parse_csv(&text).unwrap(), demo);
        }
    }
}
