//! The C library ticks the core's own bits: the benchmark policy, loaded
//! from its image through the C entry points and fed the benchmark's
//! perturbed observations, hashes to firmware-core's golden value (the C
//! program `examples/golden.c` checks the same from C in the test command).
//! Also pins `tests/benchmark-policy.bin`, the image that program loads
//! (`UPDATE_IMAGE=1 cargo test -p core-ffi --test golden` rewrites it).

// The test drives the C entry points, which are unsafe by nature.
#![allow(unsafe_code)]

use core_fixtures::{hash_commands, noise, FNV_OFFSET};
use firmware_core::DesiredState;
use mpcore::*;

const IMAGE_PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/benchmark-policy.bin");

fn golden() -> u64 {
    u64::from_str_radix(include_str!("../../tests/golden-hash.txt").trim(), 16).unwrap()
}

fn benchmark_image() -> Vec<u8> {
    let params = core_fixtures::params(7, 31, 13, 3, 1.5);
    let mut out = vec![0; protocol::policy::max_image_len(20_000)];
    let n = params.encode_image(&mut out).unwrap();
    out.truncate(n);
    out
}

fn new_core() -> Box<MpCore> {
    Box::new(MpCore {
        words: [0; MP_CORE_WORDS],
    })
}

#[test]
fn the_committed_image_is_the_benchmark_policy() {
    let image = benchmark_image();
    if std::env::var_os("UPDATE_IMAGE").is_some() {
        std::fs::write(IMAGE_PATH, &image).unwrap();
    }
    assert!(
        std::fs::read(IMAGE_PATH).unwrap_or_default() == image,
        "tests/benchmark-policy.bin is stale: UPDATE_IMAGE=1 cargo test -p core-ffi --test golden"
    );
}

#[test]
fn ticks_through_the_c_entry_points_hash_to_the_golden_value() {
    let image = benchmark_image();
    let mut core = new_core();
    unsafe {
        assert_eq!(
            mp_core_load(&mut *core, image.as_ptr(), image.len()),
            MpStatus::Ok
        );
        let mut hash = FNV_OFFSET;
        let mut out = [MpDesired::default(); MP_MAX_DOFS];
        for t in 0..1500u32 {
            let mut o = MpObservation::default();
            assert_eq!(mp_core_expected_external(&mut *core, &mut o), MpStatus::Ok);
            for i in 0..MP_MAX_EXT_DIMS {
                o.position[i] += 0.02 * noise(t * 7 + i as u32);
                o.velocity[i] += 0.1 * noise(t * 13 + i as u32 + 3);
            }
            assert_eq!(
                mp_core_tick(
                    &mut *core,
                    &o,
                    out.as_mut_ptr(),
                    out.len(),
                    std::ptr::null_mut()
                ),
                MpStatus::Ok
            );
            let desired: Vec<DesiredState> = out[..7]
                .iter()
                .map(|d| DesiredState {
                    position: d.position,
                    velocity: d.velocity,
                    acceleration: d.acceleration,
                })
                .collect();
            hash = hash_commands(hash, &desired);
        }
        assert_eq!(hash, golden(), "C-library hash {hash:016x}");
    }
}
