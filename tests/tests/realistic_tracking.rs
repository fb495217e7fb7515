//! The realistic ball-in-a-cup plant: the imitated swings, run through the
//! WAM's controller and dynamics, move the cup close to, but not exactly
//! where, the ideal plant puts it; the string's pull is felt; the same seed
//! replays the same rollout bit for bit.
//! `cargo test -p scenarios --test realistic_tracking -- --nocapture` prints
//! the tracking errors.

use host_trainer::{imitate, BasisChoice, ImitationOptions};
use sim_harness::tasks::ball_in_cup::{BallInCup, Tracking};
use sim_harness::{bundled, rollout, RolloutOptions, TaskId, Trace};

/// Largest and RMS distance between the cup of two traces, m.
fn cup_error(a: &Trace, b: &Trace) -> (f64, f64) {
    let cup = |t: &Trace| -> Vec<[f64; 3]> {
        let c: Vec<Vec<f64>> = ["cup_x", "cup_y", "cup_z"]
            .iter()
            .map(|n| t.column(n).unwrap())
            .collect();
        (0..c[0].len())
            .map(|k| [c[0][k], c[1][k], c[2][k]])
            .collect()
    };
    let (pa, pb) = (cup(a), cup(b));
    let d: Vec<f64> = pa
        .iter()
        .zip(&pb)
        .map(|(x, y)| {
            ((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2)).sqrt()
        })
        .collect();
    let worst = d.iter().copied().fold(0.0, f64::max);
    let rms = (d.iter().map(|e| e * e).sum::<f64>() / d.len() as f64).sqrt();
    (worst, rms)
}

fn check(id: TaskId, task: BallInCup) {
    let demo = bundled::teach_in(id).unwrap();
    let options = ImitationOptions {
        basis: BasisChoice::Fixed(31),
        ..ImitationOptions::default()
    };
    let file = imitate(&demo, &options).unwrap().policy;
    let mut policy = file.to_policy().unwrap();
    let run = RolloutOptions {
        seed: 4,
        perturbation_scale: 1.0,
        record: true,
        ..RolloutOptions::default()
    };
    let ideal = rollout(&task, &mut policy, &run).unwrap();
    let realistic_task = task.with_tracking(Tracking::Realistic);
    let real = rollout(&realistic_task, &mut policy, &run).unwrap();
    let again = rollout(&realistic_task, &mut policy, &run).unwrap();
    let (worst, rms) = cup_error(ideal.trace.as_ref().unwrap(), real.trace.as_ref().unwrap());
    println!(
        "{}: realistic cup vs commanded (ideal) cup: worst {:.1} mm, RMS {:.1} mm",
        id.name(),
        worst * 1e3,
        rms * 1e3
    );
    assert!(worst > 1e-4, "the realistic plant does not track perfectly");
    assert!(worst < 0.05, "but it tracks: worst {worst} m");
    assert_eq!(
        real.trace, again.trace,
        "same seed, same rollout, bit for bit"
    );
}

#[test]
fn the_cartesian_swing_tracks_through_operational_space_control() {
    check(TaskId::BallInCup, BallInCup::cartesian());
}

#[test]
fn the_joint_swing_tracks_through_the_wam_joint_controller() {
    check(TaskId::BallInCupJoint, BallInCup::joint());
}
