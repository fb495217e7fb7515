//! The policy survives power loss: 10,000 policies written to a simulated
//! NorFlash that loses power at a random erase or program step of each
//! write, with a reboot after every cut and after every completed write.
//!
//! Every boot must load the last completed policy or the one being written,
//! byte for byte (so a policy that decodes), never a corrupt image, and never
//! nothing once one was committed. The figures are printed:
//! `cargo test --release -p firmware-core --test power_cut -- --nocapture`
//! (the debug build runs the same 10,000 in a few seconds).

use core_fixtures::nor_flash::{Cut, SimFlash};
use firmware_core::storage::{PolicySlots, PolicyStore, Unauthenticated, HEADER_LEN};
use firmware_core::{default_constants, PolicyParams, PolicyShape};
use rand_core::{RngCore, SeedableRng};
use rand_pcg::Pcg32;

/// The flash: 4-byte words, 1 KiB sectors, two slots of four sectors.
type Flash = SimFlash<4, 1024>;
const SLOT: u32 = 4 * 1024;
/// The images' capacity.
type Params = PolicyParams<3, 20, 4, 3>;
const IMAGE: usize = protocol::policy::max_image_len(Params::image_values(&PolicyShape {
    dofs: 3,
    kernels: 20,
    coupling_kernels: 4,
    ext_dims: 3,
}));
const COMMITS: u32 = 10_000;

/// A policy of random shape and parameters, as its image.
fn random_image(rng: &mut Pcg32) -> Vec<u8> {
    let mut pick = |lo: u32, hi: u32| lo + rng.next_u32() % (hi - lo + 1);
    let shape = PolicyShape {
        dofs: pick(1, 3) as u8,
        kernels: pick(1, 20) as u16,
        coupling_kernels: pick(0, 4) as u16,
        ext_dims: pick(1, 3) as u8,
    };
    let mut params = Params::zeroed(shape, default_constants(1.0 + pick(0, 100) as f32 / 100.0));
    params.visit_mut(|_, v| *v = (rng.next_u32() >> 8) as f32 / (1u32 << 23) as f32 - 1.0);
    let mut out = vec![0u8; IMAGE];
    let len = params.encode_image(&mut out).unwrap();
    out.truncate(len);
    out
}

/// Boots on `flash`: what it loads, if anything.
fn boot(flash: &mut Flash) -> Option<(u32, Vec<u8>)> {
    flash.power_on();
    let mut slots = PolicySlots::new(&mut *flash, Unauthenticated, 0, SLOT).unwrap();
    let mut buf = vec![0u8; IMAGE];
    let (stored, len) = slots.load(&mut buf).unwrap()?;
    buf.truncate(len);
    assert_eq!(stored.image_crc, protocol::crc::crc32(&buf));
    Some((stored.sequence, buf))
}

/// Steps of a store of `len` bytes: the slot's sector erases, then the
/// image's words and the header's.
fn store_steps(len: usize) -> u64 {
    u64::from(SLOT / 1024) + len.div_ceil(4) as u64 + (HEADER_LEN / 4) as u64
}

#[derive(Debug, Default)]
struct Figures {
    cuts: u32,
    in_erase: u32,
    in_image: u32,
    in_header: u32,
    in_magic: u32,
    loaded_old: u32,
    loaded_new: u32,
    loaded_nothing_before_a_commit: u32,
    corrupt: u32,
    lost: u32,
    boots_after_a_write: u32,
}

#[test]
fn every_boot_after_a_power_cut_finds_the_old_or_the_new_policy() {
    let mut rng = Pcg32::seed_from_u64(15);
    let mut flash = Flash::new(8, 0x5EED);
    let mut figures = Figures::default();
    // The last policy whose store completed, and its sequence number.
    let mut committed: Option<(u32, Vec<u8>)> = None;
    for _ in 0..COMMITS {
        let image = random_image(&mut rng);
        let steps = store_steps(image.len());
        let cut = 1 + u64::from(rng.next_u32()) % steps;

        // Power on, load, write the new policy; the power fails at step `cut`.
        let before = boot(&mut flash);
        assert_eq!(before, committed);
        if before.is_some() {
            figures.boots_after_a_write += 1;
        }
        flash.power_on();
        flash.cut_at(cut);
        let mut slots = PolicySlots::new(&mut flash, Unauthenticated, 0, SLOT).unwrap();
        let mut buf = vec![0u8; IMAGE];
        slots.load(&mut buf).unwrap();
        assert!(
            slots.store(&image).is_err(),
            "step {cut} of {steps} cut nothing"
        );
        figures.cuts += 1;
        match flash.cut().unwrap() {
            Cut::Erase(_) => figures.in_erase += 1,
            Cut::Program(at) if at as usize % SLOT as usize == 0 => figures.in_magic += 1,
            Cut::Program(at) if (at as usize % SLOT as usize) < HEADER_LEN => {
                figures.in_header += 1
            }
            Cut::Program(_) => figures.in_image += 1,
        }

        // The boot after the cut.
        match boot(&mut flash) {
            Some((_, found)) if Some(&found) == committed.as_ref().map(|c| &c.1) => {
                figures.loaded_old += 1
            }
            Some((seq, found)) if found == image => {
                // A cut in the last word's program that cleared every bit:
                // the write was whole. It is the committed policy now.
                figures.loaded_new += 1;
                committed = Some((seq, found));
            }
            Some(_) => figures.corrupt += 1,
            None if committed.is_some() => figures.lost += 1,
            None => figures.loaded_nothing_before_a_commit += 1,
        }
        if let Some((_, image)) = &committed {
            Params::decode_image(image).unwrap();
        }

        // Power back, the same policy written again, to the end.
        if committed.as_ref().is_none_or(|c| c.1 != image) {
            flash.power_on();
            let mut slots = PolicySlots::new(&mut flash, Unauthenticated, 0, SLOT).unwrap();
            slots.load(&mut buf).unwrap();
            let stored = slots.store(&image).unwrap().unwrap();
            assert_eq!(
                stored.sequence,
                committed.as_ref().map_or(1, |c| c.0 + 1),
                "sequence numbers count the completed commits"
            );
            committed = Some((stored.sequence, image));
        }
    }
    assert_eq!(boot(&mut flash), committed);
    figures.boots_after_a_write += 1;
    println!(
        "power cuts: {} policies written, {} cuts ({} in an erase, {} in the image, {} in the header, {} in the magic word); \
         boots after a cut: {} loaded the old policy, {} the new one, {} nothing (before the first commit), {} corrupt, {} nothing after a commit; \
         {} boots after a completed write, each loaded that policy",
        COMMITS,
        figures.cuts,
        figures.in_erase,
        figures.in_image,
        figures.in_header,
        figures.in_magic,
        figures.loaded_old,
        figures.loaded_new,
        figures.loaded_nothing_before_a_commit,
        figures.corrupt,
        figures.lost,
        figures.boots_after_a_write
    );
    assert_eq!(figures.cuts, COMMITS);
    assert_eq!(figures.boots_after_a_write, COMMITS);
    assert_eq!((figures.corrupt, figures.lost), (0, 0));
    // The cuts struck every phase of a store.
    assert!(
        figures.in_erase > 0
            && figures.in_image > 0
            && figures.in_header > 0
            && figures.in_magic > 0
    );
    assert_eq!(
        figures.loaded_old + figures.loaded_new + figures.loaded_nothing_before_a_commit,
        COMMITS
    );
}

#[test]
fn a_slot_damaged_after_its_commit_falls_back_to_the_other() {
    let mut rng = Pcg32::seed_from_u64(7);
    let mut flash = Flash::new(8, 1);
    let images: Vec<Vec<u8>> = (0..2).map(|_| random_image(&mut rng)).collect();
    let mut slots = PolicySlots::new(&mut flash, Unauthenticated, 0, SLOT).unwrap();
    for image in &images {
        slots.store(image).unwrap();
    }
    // One bit of the newest slot's image flips (a worn cell).
    let at = SLOT as usize + HEADER_LEN + 5;
    flash.bytes_mut()[at] ^= 0x04;
    assert_eq!(boot(&mut flash), Some((1, images[0].clone())));
}
