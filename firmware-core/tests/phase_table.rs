//! A tick replayed from a phase table is the tick, bit for bit, whatever the
//! table; and loading parameters of the same shape copies only what is active.

use core_fixtures::{noise, params, perturbed_observation, Fixture, FixtureParams};
use firmware_core::{DesiredState, Exploration, PhaseEntry, PhaseTableError, TickOutput};
use proptest::prelude::*;

type Table = core_fixtures::FixtureTable;

fn table(policy: &Fixture, ticks: usize) -> Table {
    core_fixtures::phase_table(policy, ticks)
}

fn bits<const D: usize>(out: &TickOutput<D>) -> Vec<u32> {
    let mut b = vec![out.phase.to_bits()];
    for d in &out.desired {
        b.extend([
            d.position.to_bits(),
            d.velocity.to_bits(),
            d.acceleration.to_bits(),
        ]);
    }
    b
}

/// Ticks `live` as it is and `replayed` from `table` side by side, with the
/// same perturbed observations, and checks every output bit; so do copies
/// of each ticking into one kept output (`tick_into`, with the table and
/// without). Returns how many ticks were replayed rather than computed.
fn same_ticks(mut live: Fixture, mut replayed: Fixture, table: &Table, ticks: u32) -> u32 {
    let coupled = live.shape().ext_dims > 0;
    let (mut live_into, mut replayed_into) = (live.clone(), replayed.clone());
    let (mut out_live, mut out_replayed) = (TickOutput::default(), TickOutput::default());
    let mut from_table = 0;
    for t in 0..ticks {
        from_table += u32::from(replayed.replays_next_tick(table));
        let o = coupled.then(|| perturbed_observation(&live, t));
        let a = live.tick(o.as_ref());
        let b = replayed.tick_replaying(o.as_ref(), table);
        assert_eq!(bits(&a), bits(&b), "tick {t}");
        assert_eq!(a.observation, b.observation, "tick {t}");
        live_into.tick_into(o.as_ref(), None::<&Table>, &mut out_live);
        replayed_into.tick_into(o.as_ref(), Some(table), &mut out_replayed);
        for into in [&out_live, &out_replayed] {
            assert_eq!(bits(&a), bits(into), "tick {t}, into");
            assert_eq!(a.observation, into.observation, "tick {t}, into");
        }
    }
    from_table
}

/// Ticks `policy` without observations one tick at a time (`tick_into`
/// with `None`) and all at once (`ticks_open_loop_into`) for `ticks` ticks,
/// with `table` or without, and checks every command's and deviate's bits,
/// and that both policies go on the same.
fn same_open_loop(policy: &Fixture, table: Option<&Table>, ticks: usize) {
    let dofs = usize::from(policy.shape().dofs);
    let (mut one, mut all) = (policy.clone(), policy.clone());
    let mut out = TickOutput::default();
    let (mut expected, mut expected_deviates) = (Vec::new(), Vec::new());
    for _ in 0..ticks {
        one.tick_into(None, table, &mut out);
        expected.extend_from_slice(&out.desired[..dofs]);
        if let Some(d) = one.last_deviates() {
            expected_deviates.extend_from_slice(d);
        }
    }
    let mut commands = vec![DesiredState::default(); ticks * dofs];
    let mut deviates = vec![f32::NAN; expected_deviates.len()];
    assert_eq!(
        all.ticks_open_loop_into(table, &mut commands, &mut deviates),
        ticks
    );
    let state_bits = |d: &[DesiredState]| -> Vec<u32> {
        d.iter()
            .flat_map(|s| [s.position, s.velocity, s.acceleration])
            .map(f32::to_bits)
            .collect()
    };
    assert_eq!(state_bits(&commands), state_bits(&expected));
    let deviate_bits = |d: &[f32]| -> Vec<u32> { d.iter().map(|v| v.to_bits()).collect() };
    assert_eq!(deviate_bits(&deviates), deviate_bits(&expected_deviates));
    assert_eq!(one.last_deviates(), all.last_deviates());
    let (a, b) = (one.tick(None), all.tick(None));
    assert_eq!(bits(&a), bits(&b), "the tick after");
}

fn shaped(dofs: u8, kernels: u16, coupling: u16, ext: u8, duration: f32) -> FixtureParams {
    params(dofs, kernels, coupling, ext, duration)
}

#[test]
fn a_coupled_seven_dof_movement_replays_bit_for_bit() {
    let p = shaped(7, 31, 13, 3, 1.5);
    let policy = Fixture::new(p.clone()).unwrap();
    let t = table(&policy, 750);
    assert!(policy.fits_phase_table(&t));
    assert_eq!(same_ticks(policy.clone(), policy, &t, 750), 750);
}

#[test]
fn ticking_into_an_output_leaves_the_states_past_the_dofs_as_they_are() {
    let mut policy = Fixture::new(shaped(2, 12, 0, 0, 1.0)).unwrap();
    let t = table(&policy, 100);
    let mut out = TickOutput::default();
    for d in &mut out.desired {
        d.position = 7.0;
    }
    policy.tick_into(None, Some(&t), &mut out);
    let fresh = Fixture::new(shaped(2, 12, 0, 0, 1.0)).unwrap().tick(None);
    assert_eq!(out.desired[..2], fresh.desired[..2]);
    assert!(out.desired[2..].iter().all(|d| d.position == 7.0));
}

#[test]
fn past_the_end_of_the_table_the_tick_computes_its_own() {
    let policy = Fixture::new(shaped(2, 12, 0, 0, 1.0)).unwrap();
    let t = table(&policy, 100);
    assert_eq!(same_ticks(policy.clone(), policy, &t, 900), 100);
}

#[test]
fn a_table_of_another_policy_is_ignored() {
    let other = Fixture::new(shaped(2, 12, 0, 0, 1.0)).unwrap();
    let t = table(&other, 600);
    let mut alpha = shaped(2, 12, 0, 0, 1.0);
    alpha.constants.alpha_z *= 1.5;
    for p in [
        shaped(2, 13, 0, 0, 1.0), // kernels
        shaped(2, 12, 0, 0, 1.1), // τ
        shaped(2, 12, 4, 2, 1.0), // coupled
        alpha,
    ] {
        let policy = Fixture::new(p).unwrap();
        assert!(!policy.fits_phase_table(&t));
        assert_eq!(same_ticks(policy.clone(), policy, &t, 600), 0);
    }
    // Other dofs and weights have the same bases: the table fits.
    let policy = Fixture::new(shaped(3, 12, 0, 0, 1.0)).unwrap();
    assert!(policy.fits_phase_table(&t));
    assert_eq!(same_ticks(policy.clone(), policy, &t, 600), 600);
}

#[test]
fn the_open_loop_ticks_are_the_ticks_with_and_without_a_table() {
    for (dofs, coupling, ext) in [
        (1, 0, 0),
        (3, 0, 0),
        (4, 0, 0),
        (7, 0, 0),
        (8, 0, 0),
        (3, 13, 3),
    ] {
        let mut policy = Fixture::new(shaped(dofs, 10, coupling, ext, 1.4)).unwrap();
        let t = table(&policy, 701);
        // The whole movement from the table, past its end, and without it.
        for ticks in [0, 1, 701, 760] {
            same_open_loop(&policy, Some(&t), ticks);
            same_open_loop(&policy, None, ticks);
        }
        // Exploring; and from the middle of a movement.
        assert!(policy.set_exploration(Some(Exploration {
            sigma: 2.0,
            seed: 5
        })));
        policy.reset();
        same_open_loop(&policy, Some(&t), 701);
        // Past the table's end the noise goes on from the last replayed tick.
        same_open_loop(&policy, Some(&t), 760);
        same_open_loop(&policy, None, 30);
        for _ in 0..100 {
            policy.tick(None);
        }
        same_open_loop(&policy, Some(&t), 650);
    }
    // A table of another movement is not replayed, and the ticks stay the same.
    let policy = Fixture::new(shaped(2, 10, 0, 0, 1.4)).unwrap();
    let other = table(&Fixture::new(shaped(2, 12, 0, 0, 1.4)).unwrap(), 701);
    same_open_loop(&policy, Some(&other), 701);
}

#[test]
fn the_open_loop_ticks_stop_where_the_rows_end() {
    let mut policy = Fixture::new(shaped(2, 10, 0, 0, 1.0)).unwrap();
    let t = table(&policy, 500);
    let mut commands = vec![DesiredState::default(); 7];
    // Three whole rows of two dofs.
    assert_eq!(
        policy.ticks_open_loop_into(Some(&t), &mut commands, &mut []),
        3
    );
    assert!(policy.set_exploration(Some(Exploration {
        sigma: 1.0,
        seed: 1
    })));
    policy.reset();
    let mut commands = vec![DesiredState::default(); 20];
    let mut deviates = [0.0; 5];
    // While exploring, the deviates' two whole rows.
    assert_eq!(
        policy.ticks_open_loop_into(Some(&t), &mut commands, &mut deviates),
        2
    );
}

#[test]
fn exploration_noise_is_drawn_as_in_the_live_tick() {
    let mut policy = Fixture::new(shaped(3, 20, 0, 0, 1.0)).unwrap();
    assert!(policy.set_exploration(Some(Exploration {
        sigma: 3.0,
        seed: 17
    })));
    policy.reset();
    let t = table(&policy, 500);
    assert_eq!(same_ticks(policy.clone(), policy, &t, 500), 500);
}

#[test]
fn a_table_built_a_few_ticks_at_a_time_replays_as_a_whole_one() {
    let policy = Fixture::new(shaped(7, 31, 13, 3, 1.5)).unwrap();
    let ticks = 750;
    let values = policy.phase_table_values(ticks);
    let mut parts = policy.start_phase_table(vec![PhaseEntry::default(); ticks], vec![0.0; values]);
    assert_eq!((parts.built(), parts.ticks()), (0, ticks));
    // Not yet built: every tick is computed, the same bits.
    assert_eq!(same_ticks(policy.clone(), policy.clone(), &parts, 50), 0);
    let mut built = 0;
    for chunk in [1, 7, 0, 100, 250, 1000] {
        built += policy.extend_phase_table(&mut parts, chunk);
        assert_eq!(parts.built(), built.min(ticks));
        // Built so far: replayed; the rest computed.
        assert_eq!(
            same_ticks(policy.clone(), policy.clone(), &parts, 800) as usize,
            parts.built()
        );
    }
    assert_eq!(built, ticks);
    assert_eq!(policy.extend_phase_table(&mut parts, 10), 0);
    // Another policy's bases do not extend it.
    let other = Fixture::new(shaped(7, 20, 13, 3, 1.5)).unwrap();
    let mut foreign = policy.start_phase_table(vec![PhaseEntry::default(); 10], vec![0.0; 1000]);
    assert_eq!(other.extend_phase_table(&mut foreign, 10), 0);
    // Values for part of the movement only: it stops where they run out.
    let short = policy.phase_table_values(300);
    let mut partial =
        policy.start_phase_table(vec![PhaseEntry::default(); ticks], vec![0.0; short]);
    assert_eq!(policy.extend_phase_table(&mut partial, ticks), 300);
    assert_eq!(policy.extend_phase_table(&mut partial, ticks), 0);
    assert_eq!(
        same_ticks(policy.clone(), policy, &partial, ticks as u32),
        300
    );
}

#[test]
fn storage_too_small_for_the_windows_is_refused() {
    let policy = Fixture::new(shaped(1, 10, 0, 0, 1.0)).unwrap();
    let needed = policy.phase_table_values(500);
    let err = policy.phase_table(vec![PhaseEntry::default(); 500], vec![0.0; needed - 1]);
    assert_eq!(
        err.unwrap_err(),
        PhaseTableError::ValuesTooShort {
            needed,
            available: needed - 1
        }
    );
}

#[test]
fn loading_a_shape_again_copies_its_active_parameters_only() {
    let p = shaped(2, 10, 3, 2, 1.0);
    let mut policy = Fixture::new(p.clone()).unwrap();
    // A candidate of the same shape, with garbage outside it that `load`
    // must not take over.
    let mut next = p.clone();
    next.dofs[0].weights[3] = 7.5;
    next.dofs[1].goal = 0.25;
    next.kappa[1][1][0] = -2.0;
    next.dofs[0].weights[50] = 1.0e3;
    next.dofs[5].goal = 9.0;
    next.kappa[20][4][6] = 4.0;
    next.expected[4].weights[0] = 3.0;
    policy.load(&next).unwrap();
    assert_eq!(policy.params(), &next.active_only());
    // Another shape, then back: each time what `new` would hold.
    let small = shaped(1, 10, 0, 0, 1.0);
    policy.load(&small).unwrap();
    assert_eq!(policy.params(), &small.active_only());
    policy.load(&next).unwrap();
    assert_eq!(policy.params(), &next.active_only());
    let fresh = Fixture::new(next.clone()).unwrap();
    assert_eq!(policy.params(), fresh.params());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn random_policies_replay_bit_for_bit(
        dofs in 1u8..=4,
        kernels in 2u16..=40,
        coupling in prop_oneof![Just(0u16), 2u16..=16],
        ext in 1u8..=3,
        duration in 0.5f32..2.0,
        moving in any::<bool>(),
        seed in any::<u32>(),
    ) {
        let ext = if coupling == 0 { 0 } else { ext };
        let mut p = shaped(dofs, kernels, coupling, ext, duration);
        for (k, d) in p.dofs.iter_mut().take(usize::from(dofs)).enumerate() {
            d.goal += noise(seed.wrapping_add(k as u32));
            if moving {
                d.final_velocity = 0.3 * noise(seed ^ k as u32);
                d.start_velocity = 0.2 * noise(seed.wrapping_mul(3) ^ k as u32);
            }
        }
        let policy = Fixture::new(p).unwrap();
        let ticks = (duration / 0.002) as usize + 50;
        let t = table(&policy, ticks);
        same_open_loop(&policy, Some(&t), ticks + 20);
        let replayed = same_ticks(policy.clone(), policy, &t, ticks as u32 + 20);
        prop_assert_eq!(replayed as usize, ticks);
    }
}
