//! Coupled imitation (§3.4): the expected external state is fitted first, the
//! coupled shape second, and the coupling gains start at zero.

use firmware_core::ObservationStatus;
use host_trainer::{imitate, reproduce, ImitationOptions};
use sim_harness::synthetic::{minimum_jerk, multi_hump};
use sim_harness::Channel;

fn demo_with_ball() -> sim_harness::Demonstration {
    let mut demo = multi_hump(
        &[("x", 0.0, 0.3, 0.1, 2.0), ("z", 0.0, 0.0, 0.2, 3.0)],
        1.5,
        500.0,
    );
    let ball = minimum_jerk(
        &[("ext_ball_x", 0.0, 0.05), ("ext_ball_z", -0.4, 0.1)],
        1.5,
        500.0,
    );
    demo.ext = ball
        .dofs
        .into_iter()
        .map(|c| Channel::new(c.name, c.position))
        .collect();
    demo
}

#[test]
fn expected_state_follows_the_demonstrated_external_variable() {
    let demo = demo_with_ball();
    let imitation = imitate(&demo, &ImitationOptions::default()).unwrap();
    let file = &imitation.policy;
    assert_eq!(file.coupling_kernels, 13);
    assert_eq!(file.external.len(), 2);
    assert_eq!(file.external[1].name, "ext_ball_z");
    assert_eq!(file.kappa.len(), 2);
    assert!(file.kappa.iter().flatten().flatten().all(|&g| g == 0.0));
    assert!(file.delta.iter().flatten().flatten().all(|&g| g == 0.0));
    // The amplitude rule applies to the dof that returns to its start.
    assert_ne!(file.dofs[1].amplitude, 0.0);

    let mut policy = file.to_policy().unwrap();
    let mut worst = [0.0f64; 2];
    for i in 0..demo.len() {
        let expected = policy.expected_external();
        for (e, w) in worst.iter_mut().enumerate() {
            let err = (f64::from(expected.position[e]) - demo.ext[e].position[i]).abs();
            *w = w.max(err);
        }
        let out = policy.tick(Some(&expected));
        assert_eq!(out.observation, ObservationStatus::Fresh);
    }
    // Ranges are 0.05 m and 0.5 m; the fit stays within 1 % of each.
    assert!(worst[0] < 0.01 * 0.05 && worst[1] < 0.01 * 0.5, "{worst:?}");
}

#[test]
fn coupled_policy_with_zero_gains_reproduces_the_plain_one() {
    let demo = demo_with_ball();
    let coupled = imitate(&demo, &ImitationOptions::default()).unwrap().policy;
    let plain = imitate(
        &demo,
        &ImitationOptions {
            coupling_kernels: 0,
            ..ImitationOptions::default()
        },
    )
    .unwrap()
    .policy;
    assert!(plain.external.is_empty() && plain.kappa.is_empty());
    assert_eq!(
        coupled.dofs, plain.dofs,
        "the coupled shape regression is the plain one"
    );
    assert_eq!(reproduce(&coupled).unwrap(), reproduce(&plain).unwrap());
}
