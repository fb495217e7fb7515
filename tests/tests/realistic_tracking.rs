//! The realistic ball-in-a-cup plant: the imitated swings, run through the
//! WAM's controller and dynamics, move the cup close to, but not exactly
//! where, the ideal plant puts it; the string's pull is felt; the same seed
//! replays the same rollout bit for bit.
//! `cargo test -p scenarios --test realistic_tracking -- --nocapture` prints
//! the tracking errors.

use host_trainer::{imitate, BasisChoice, ImitationOptions};
use sim_harness::tasks::ball_in_cup::{BallInCup, Tracking};
use sim_harness::{bundled, rollout, RolloutOptions, TaskId};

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
    let (worst, rms) = ideal
        .trace
        .as_ref()
        .unwrap()
        .cup_distance(real.trace.as_ref().unwrap())
        .unwrap();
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
