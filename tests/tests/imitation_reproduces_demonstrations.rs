//! Imitation end to end: a demonstration file, the fit, and the core's own
//! open-loop reproduction, compared sample by sample.

use host_trainer::{imitate, reproduce, BasisChoice, ImitationOptions, PolicyFile};
use sim_harness::synthetic::{minimum_jerk, multi_hump};
use sim_harness::Demonstration;

/// RMS error of each dof of `reproduction` against `demo` at the same times,
/// relative to the dof's range, or to 0.01 (m or rad) for a dof that barely moves.
fn relative_rms(demo: &Demonstration, reproduction: &Demonstration) -> Vec<f64> {
    assert_eq!(
        demo.len(),
        reproduction.len(),
        "one sample per control tick"
    );
    demo.dofs
        .iter()
        .zip(&reproduction.dofs)
        .map(|(d, r)| {
            assert_eq!(d.name, r.name);
            let (lo, hi) = d
                .position
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &q| {
                    (a.min(q), b.max(q))
                });
            let mse = d
                .position
                .iter()
                .zip(&r.position)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                / d.position.len() as f64;
            mse.sqrt() / (hi - lo).max(0.01)
        })
        .collect()
}

fn fit(demo: &Demonstration, basis: BasisChoice) -> PolicyFile {
    let options = ImitationOptions {
        basis,
        ..ImitationOptions::default()
    };
    imitate(demo, &options).unwrap().policy
}

#[test]
fn minimum_jerk_with_31_kernels_is_reproduced_within_one_percent() {
    let demo = minimum_jerk(
        &[("a", 0.0, 1.0), ("b", 0.4, -0.6), ("c", 2.0, 2.5)],
        2.0,
        500.0,
    );
    let errors = relative_rms(
        &demo,
        &reproduce(&fit(&demo, BasisChoice::Fixed(31))).unwrap(),
    );
    println!("minimum jerk, 31 kernels: {errors:?}");
    assert!(errors.iter().all(|&e| e < 0.01), "{errors:?}");
}

#[test]
fn multi_hump_with_31_kernels_is_reproduced_within_one_percent() {
    let demo = multi_hump(
        &[
            ("a", 0.0, 1.0, 0.4, 3.0),
            ("b", 0.5, -0.3, 0.3, 5.0),
            ("c", -0.2, 0.4, 0.25, 4.0),
        ],
        2.0,
        500.0,
    );
    let errors = relative_rms(
        &demo,
        &reproduce(&fit(&demo, BasisChoice::Fixed(31))).unwrap(),
    );
    println!("multi hump, 31 kernels: {errors:?}");
    assert!(errors.iter().all(|&e| e < 0.01), "{errors:?}");
}

#[test]
fn bundled_demonstrations_are_reproduced_with_cross_validated_kernels() {
    for (name, text) in sim_harness::bundled::FILES {
        let demo = Demonstration::parse_csv(text).unwrap();
        let imitation = imitate(
            &demo,
            &ImitationOptions {
                basis: BasisChoice::Auto,
                ..ImitationOptions::default()
            },
        )
        .unwrap();
        let errors = relative_rms(&demo, &reproduce(&imitation.policy).unwrap());
        println!(
            "{name}: {} kernels chosen, errors {errors:?}",
            imitation.policy.kernels
        );
        assert!(errors.iter().all(|&e| e < 0.01), "{name}: {errors:?}");
    }
}

#[test]
fn the_same_movement_sampled_slowly_and_unevenly_is_still_reproduced() {
    // 100 Hz with jittered sample times: the fit resamples to the 2 ms ticks.
    let fine = multi_hump(&[("a", 0.0, 1.0, 0.4, 3.0)], 2.0, 500.0);
    let mut coarse = fine.clone();
    let keep: Vec<usize> = (0..fine.len())
        .filter(|i| i % 5 == 0 || i % 7 == 3)
        .collect();
    coarse.time = keep.iter().map(|&i| fine.time[i]).collect();
    coarse.dofs[0].position = keep.iter().map(|&i| fine.dofs[0].position[i]).collect();
    let errors = relative_rms(
        &fine,
        &reproduce(&fit(&coarse, BasisChoice::Fixed(31))).unwrap(),
    );
    assert!(errors[0] < 0.01, "{errors:?}");
}
