//! Imitation of motion as it is recorded rather than generated: a movement
//! that is already under way when the recording starts, fitted by the
//! global regression or by LWR, and several demonstrations of one skill
//! fitted together. Each reproduction is the core's own open-loop run.

use host_trainer::imitation::{imitate_all, pool, FitChoice, FitMethod};
use host_trainer::policy::relative_rms_error;
use host_trainer::{imitate, reproduce, BasisChoice, ImitationOptions, PolicyFile};
use sim_harness::{Channel, Demonstration};

/// A quintic from `start` to `goal` over `duration` that starts at the speed
/// `lead · (goal − start) / duration` and ends at rest, sampled at `rate`.
fn moving_start(dofs: &[(&str, f64, f64, f64)], duration: f64, rate: f64) -> Demonstration {
    let time = sim_harness::synthetic::sample_times(duration, rate);
    let dofs = dofs
        .iter()
        .map(|&(name, start, goal, lead)| {
            // q(s) = a1 s + a3 s³ + a4 s⁴ + a5 s⁵ in units of (goal − start),
            // with q'(0) = a1 and q(1) = 1, q'(1) = q''(1) = 0.
            let (a1, b) = (lead, 1.0 - lead);
            let (a3, a4, a5) = (
                10.0 * b + 4.0 * a1,
                -7.0 * a1 - 15.0 * b,
                3.0 * a1 + 6.0 * b,
            );
            let q = time
                .iter()
                .map(|t| {
                    let s = t / duration;
                    start + (goal - start) * s * (a1 + s * s * (a3 + s * (a4 + s * a5)))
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

fn recording() -> Demonstration {
    moving_start(&[("x", 0.0, 1.0, 1.5), ("y", 0.5, -0.3, -0.8)], 2.0, 500.0)
}

fn fitted(demo: &Demonstration, fit: FitChoice) -> host_trainer::Imitation {
    let options = ImitationOptions {
        basis: BasisChoice::Fixed(31),
        fit,
        ..ImitationOptions::default()
    };
    imitate(demo, &options).unwrap()
}

/// The worst distance between reproduction and demonstration over the first
/// `seconds`, relative to the dof's range.
fn early_error(policy: &PolicyFile, demo: &Demonstration, seconds: f64) -> f64 {
    let rep = reproduce(policy).unwrap();
    let ticks = rep.time.iter().take_while(|&&t| t <= seconds).count();
    demo.dofs
        .iter()
        .zip(&rep.dofs)
        .map(|(d, r)| {
            let range = d.position.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
                - d.position.iter().cloned().fold(f64::INFINITY, f64::min);
            // One sample per 2 ms tick on both sides.
            (0..ticks)
                .map(|i| (d.position[i] - r.position[i]).abs() / range)
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max)
}

#[test]
fn a_recording_that_starts_moving_is_reproduced_without_initial_lag() {
    let demo = recording();
    let policy = fitted(&demo, FitChoice::Fixed(FitMethod::Global)).policy;
    // The initial speeds are 1.5 · 1 / 2 s and −0.8 · (−0.8) / 2 s.
    let v: Vec<f32> = policy.dofs.iter().map(|d| d.start_velocity).collect();
    assert!(
        (v[0] - 0.75).abs() < 0.01 && (v[1] - 0.32).abs() < 0.01,
        "{v:?}"
    );
    let with = early_error(&policy, &demo, 0.5);
    let mut at_rest = policy.clone();
    for d in &mut at_rest.dofs {
        d.start_velocity = 0.0;
    }
    let without = early_error(&at_rest, &demo, 0.5);
    println!("worst error over the first 0.5 s: {with:.5} with the start velocity, {without:.5} from rest");
    assert!(with < 0.002, "{with}");
    assert!(without > 10.0 * with, "{without} vs {with}");
    let errors = relative_rms_error(&policy, &demo).unwrap();
    assert!(errors.iter().all(|&e| e < 0.002), "{errors:?}");
}

#[test]
fn the_global_fit_is_the_more_accurate_and_auto_picks_it() {
    let demo = recording();
    let global = fitted(&demo, FitChoice::Fixed(FitMethod::Global));
    let lwr = fitted(&demo, FitChoice::Fixed(FitMethod::Lwr));
    let auto = fitted(&demo, FitChoice::Auto);
    let rms = |p: &PolicyFile| {
        let e = relative_rms_error(p, &demo).unwrap();
        e.iter().sum::<f64>() / e.len() as f64
    };
    let (g, l) = (rms(&global.policy), rms(&lwr.policy));
    println!("mean relative RMS error: global {g:.5}, lwr {l:.5}");
    assert!(g < 0.5 * l, "global {g}, lwr {l}");
    assert_eq!(auto.method, FitMethod::Global);
    assert_eq!(auto.policy, global.policy);
    let (chosen, best) = auto.held_out_errors().unwrap();
    assert_eq!(chosen, best);
    // The thesis's LWR stays the default, fixed, with no cross-validation.
    assert_eq!(lwr.method, FitMethod::Lwr);
    assert!(lwr.cross_validation.is_none());
}

#[test]
fn several_demonstrations_are_fitted_together_and_their_spread_reported() {
    let demos: Vec<Demonstration> = [(1.8, 0.95, 1.4), (2.0, 1.0, 1.5), (2.3, 1.07, 1.6)]
        .iter()
        .map(|&(duration, goal, lead)| moving_start(&[("x", 0.0, goal, lead)], duration, 500.0))
        .collect();
    let options = ImitationOptions {
        fit: FitChoice::Fixed(FitMethod::Global),
        ..ImitationOptions::default()
    };
    let pooled = imitate_all(&demos, &options).unwrap().policy;
    let duration = pool::common_duration(&demos);
    assert!(
        (pooled.duration() - duration).abs() < 1e-3,
        "{}",
        pooled.duration()
    );
    let spread = pool::spread(&demos, 1000)[0];
    let errors: Vec<f64> = demos
        .iter()
        .map(|d| relative_rms_error(&pooled, &pool::normalised(d, duration)).unwrap()[0])
        .collect();
    println!("spread {spread:.4}, reproduction errors {errors:?}");
    assert!(spread > 0.01, "{spread}");
    // The one primitive runs near the middle of the demonstrations: no
    // farther from any than they are from each other.
    assert!(
        errors.iter().all(|&e| e < 2.0 * spread),
        "{errors:?} vs {spread}"
    );
    let goal = pooled.dofs[0].goal;
    assert!((goal - (0.95 + 1.0 + 1.07) / 3.0).abs() < 1e-6, "{goal}");
    // Copies of one demonstration pool to the policy of that demonstration.
    let one = imitate(&demos[1], &options).unwrap().policy;
    let copies = imitate_all(&[demos[1].clone(), demos[1].clone()], &options)
        .unwrap()
        .policy;
    let worst = one.dofs[0]
        .weights
        .iter()
        .zip(&copies.dofs[0].weights)
        .map(|(a, b)| (a - b).abs() / a.abs().max(1.0))
        .fold(0.0, f32::max);
    assert!(worst < 1e-4, "{worst}");
    assert_eq!(one.dofs[0].start_velocity, copies.dofs[0].start_velocity);
}

#[test]
fn demonstrations_of_different_skills_are_refused() {
    let a = recording();
    let b = moving_start(&[("x", 0.0, 1.0, 1.5)], 2.0, 500.0);
    let e = imitate_all(&[a, b], &ImitationOptions::default()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "demonstration 2 has the columns [x], the first has [x, y]: all must have the same"
    );
    assert_eq!(
        imitate_all(&[], &ImitationOptions::default())
            .unwrap_err()
            .to_string(),
        "no demonstration to imitate"
    );
}

#[test]
fn the_bundled_demonstrations_start_at_rest_as_the_thesis_has_them() {
    // Their policies, and so every task's starting policy, stay what they
    // were before start velocities existed.
    for (name, text) in sim_harness::bundled::FILES {
        let demo = Demonstration::parse_csv(text).unwrap();
        let policy = imitate(&demo, &ImitationOptions::default()).unwrap().policy;
        for d in policy.dofs.iter().chain(&policy.external) {
            assert_eq!(d.start_velocity, 0.0, "{name}: {}", d.name);
        }
    }
}
