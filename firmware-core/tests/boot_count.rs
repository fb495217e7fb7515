//! The boot counter never gives a number twice: 10,000 boots on a simulated
//! NorFlash, each advance cut at a random erase or program step half of the
//! time, with small sectors so that the log fills and moves to the other
//! sector hundreds of times. Every count that was returned (so used for a
//! session) is above every count returned before it. The figures are
//! printed: `cargo test -p firmware-core --test boot_count -- --nocapture`.

use core_fixtures::nor_flash::{Cut, SimFlash};
use firmware_core::auth::{boot_entropy, KeySet};
use firmware_core::boot_count::BootCounter;
use rand_core::{RngCore, SeedableRng};
use rand_pcg::Pcg32;

/// 4-byte words, 64-byte sectors: 8 records a sector.
type Flash = SimFlash<4, 64>;
const BOOTS: u32 = 10_000;

#[test]
fn issue_15_a_boot_count_never_repeats_across_power_cuts() {
    let mut flash = Flash::new(2, 7);
    let mut rng = Pcg32::seed_from_u64(15);
    let mut last_used = 0u32;
    let (mut used, mut cut_in_erase, mut cut_in_program, mut rotations) = (0u32, 0, 0, 0);
    for _ in 0..BOOTS {
        flash.power_on();
        // How many steps an uncut advance takes here: a record's 2 word
        // programs, and 2 sector erases more when the log moves sectors.
        let mut probe = flash.clone();
        BootCounter::new(&mut probe, 0).unwrap().advance().unwrap();
        let steps = probe.steps();
        if steps > 2 {
            rotations += 1;
        }
        let cut = rng.next_u32() % 2 == 0;
        if cut {
            flash.cut_at(1 + u64::from(rng.next_u32()) % steps);
        }
        let result = BootCounter::new(&mut flash, 0).unwrap().advance();
        match (result, flash.cut()) {
            (Ok(count), None) => {
                assert!(count > last_used, "count {count} after {last_used}");
                last_used = count;
                used += 1;
            }
            (Err(_), Some(Cut::Erase(_))) => cut_in_erase += 1,
            (Err(_), Some(Cut::Program(_))) => cut_in_program += 1,
            (r, c) => panic!("advance {r:?} with cut {c:?}"),
        }
    }
    println!(
        "boot count: {BOOTS} boots, {used} counts used ({cut_in_erase} cuts in an erase, {cut_in_program} in a program), {rotations} moves to the other sector, 0 repeats; last count {last_used}"
    );
    assert!(used > BOOTS / 3 && rotations > 100);
}

#[test]
fn each_boot_draws_other_session_entropy() {
    let keys = KeySet([[1; 16], [2; 16], [3; 16], [4; 16]]);
    let e: Vec<u64> = (1..=4).map(|b| boot_entropy(&keys, 99, b)).collect();
    for (i, a) in e.iter().enumerate() {
        for b in &e[i + 1..] {
            assert_ne!(a, b);
        }
    }
    // The core key makes it: another key, other entropy.
    let other = KeySet([[1; 16], [5; 16], [3; 16], [4; 16]]);
    assert_ne!(boot_entropy(&other, 99, 1), e[0]);
    assert_eq!(boot_entropy(&keys, 99, 1), e[0]);
}
