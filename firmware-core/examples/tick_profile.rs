//! Runs one of the benchmark configurations for many ticks, for a profiler
//! or an instruction counter (`valgrind --tool=callgrind`), which count the
//! same on a loaded machine:
//!
//! ```text
//! cargo build --release -p firmware-core --example tick_profile
//! valgrind --tool=callgrind target/release/examples/tick_profile c 100000
//! ```
//!
//! `a`: 1 dof × 10 kernels; `b`: 7 dofs × 31 kernels; `c`: the same with
//! 13 coupling kernels over a 3-D external variable (the benchmark's three,
//! at the host capacity); `a1`: `a` at exactly its own capacity;
//! `a-fixed`: `a` by the tick written for its shape, the same bits
//! (`core_fixtures::fixed_tick`, the computing tick's floor);
//! `a-fixed-other-bits`: that tick with its sums split and its exponential
//! by Estrin's scheme (`FixedTick::tick_other_bits`, other bits). With
//! `--replay` after the tick count, `a`, `b` and `c` tick from a phase
//! table built before the loop (`Policy::tick_replaying`), as the trainer's
//! rollouts do. With `--open-loop` instead, `a` and `b` tick whole
//! 750-tick movements from that table at once
//! (`Policy::ticks_open_loop_into`, the trainer's uncoupled rollouts), with
//! `--explore` exploring as the action-space learners do.

use std::hint::black_box;
use std::process::ExitCode;

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let which = args.next().unwrap_or_else(|| "c".into());
    let ticks: u32 = args.next().and_then(|n| n.parse().ok()).unwrap_or(100_000);
    // `--time`: print the wall time per tick too (for scripts/bench-peers.sh;
    // the README's figures are criterion's, `cargo bench --bench core_tick`).
    let flags: Vec<String> = args.collect();
    let timed = flags.iter().any(|f| f == "--time");
    let has = |flag: &str| flags.iter().any(|f| f == flag);
    let replay = has("--replay");
    let start = std::time::Instant::now();
    let report = |which: &str, sum: f32| {
        println!("{ticks} ticks of configuration {which}: checksum {sum}");
        if timed {
            let ns = start.elapsed().as_secs_f64() * 1e9 / f64::from(ticks.max(1));
            println!("{ns:.2} ns per tick");
        }
    };
    if which == "a1" {
        // The same 1 × 10 policy at exactly its own capacity.
        let mut small =
            firmware_core::Policy::<1, 10, 0, 0>::new(core_fixtures::params_in(1, 10, 0, 0, 1.5))
                .expect("a valid fixture");
        let mut sum = 0.0f32;
        for _ in 0..ticks {
            if small.ticks() == 750 {
                small.reset();
            }
            sum += small.tick(black_box(None)).desired[0].acceleration;
        }
        report("a1", sum);
        return ExitCode::SUCCESS;
    }
    if which == "a-fixed" || which == "a-fixed-other-bits" {
        use core_fixtures::fixed_tick::FixedTick;
        let params = core_fixtures::params(1, 10, 0, 0, 1.5);
        let mut fixed = FixedTick::new(&params).expect("benchmark (a)'s shape");
        // One loop for each tick (a generic function each), so that
        // neither's loop holds the other's code.
        fn run(
            fixed: &mut FixedTick,
            ticks: u32,
            mut tick: impl FnMut(&mut FixedTick) -> f32,
        ) -> f32 {
            let mut sum = 0.0f32;
            for t in 0..ticks {
                if t % 750 == 0 {
                    fixed.reset();
                }
                sum += tick(fixed);
            }
            sum
        }
        let sum = if which == "a-fixed" {
            run(&mut fixed, ticks, |f| black_box(f.tick()).0.acceleration)
        } else {
            run(&mut fixed, ticks, |f| {
                black_box(f.tick_other_bits()).0.acceleration
            })
        };
        report(&which, sum);
        return ExitCode::SUCCESS;
    }
    let mut policy = match which.as_str() {
        "a" => core_fixtures::Fixture::new(core_fixtures::params(1, 10, 0, 0, 1.5))
            .expect("a valid fixture"),
        "b" => core_fixtures::plain_7dof(),
        "c" => core_fixtures::coupled_7dof(),
        other => {
            eprintln!(
                "unknown configuration `{other}` (a, a1, a-fixed, a-fixed-other-bits, b or c)"
            );
            return ExitCode::FAILURE;
        }
    };
    if has("--open-loop") {
        let sum = open_loop(&mut policy, ticks, has("--explore"));
        report(&which, sum);
        return ExitCode::SUCCESS;
    }
    let observations = core_fixtures::coupled_7dof_observations(750);
    let table = replay.then(|| core_fixtures::phase_table(&policy, 750));
    let sum = match &table {
        Some(table) => run(&mut policy, &observations, ticks, |p, o| {
            p.tick_replaying(o, table)
        }),
        None => run(&mut policy, &observations, ticks, |p, o| p.tick(o)),
    };
    report(&which, sum);
    ExitCode::SUCCESS
}

// Never inlined, and a copy per `tick` closure, so each count includes only
// its own loop's code.
#[inline(never)]
fn run(
    policy: &mut core_fixtures::Fixture,
    observations: &[firmware_core::Observation<6>],
    ticks: u32,
    mut tick: impl FnMut(
        &mut core_fixtures::Fixture,
        Option<&firmware_core::Observation<6>>,
    ) -> firmware_core::TickOutput<8>,
) -> f32 {
    let mut sum = 0.0f32;
    for _ in 0..ticks {
        if policy.ticks() == 750 {
            policy.reset();
        }
        let o = observations.get(policy.ticks() as usize);
        sum += tick(policy, black_box(o)).desired[0].acceleration;
    }
    sum
}

/// `ticks` ticks of `policy` as whole movements from its phase table,
/// exploring or not.
#[inline(never)]
fn open_loop(policy: &mut core_fixtures::Fixture, ticks: u32, explore: bool) -> f32 {
    let table = core_fixtures::phase_table(policy, 750);
    let dofs = usize::from(policy.shape().dofs);
    policy.set_exploration(explore.then_some(firmware_core::Exploration {
        seed: 7,
        sigma: 0.5,
    }));
    let mut commands = vec![firmware_core::DesiredState::default(); 750 * dofs];
    let mut deviates = vec![0.0f32; 750 * dofs];
    let mut sum = 0.0f32;
    let mut done = 0;
    while done < ticks as usize {
        policy.reset();
        done += black_box(policy.ticks_open_loop_into(Some(&table), &mut commands, &mut deviates));
        sum += commands[749 * dofs].acceleration;
    }
    sum
}
