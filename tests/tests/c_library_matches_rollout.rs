//! The C library is the core: a policy imitated from a bundled
//! demonstration, written as its image (what `host-trainer image` writes) and
//! ticked through `mp_core_tick`, commands the very bits of the trainer's
//! open-loop reproduction (`host-trainer rollout`).

// The test drives the C entry points, which are unsafe by nature.
#![allow(unsafe_code)]

use host_trainer::{imitate, reproduce, BasisChoice, ImitationOptions};
use mpcore::{mp_core_load, mp_core_tick, MpCore, MpDesired, MpStatus, MP_CORE_WORDS, MP_MAX_DOFS};
use sim_harness::{bundled, TaskId};

#[test]
fn ticks_through_the_c_library_are_the_rollout_bit_for_bit() {
    let demo = bundled::teach_in(TaskId::BallInCup).unwrap();
    let options = ImitationOptions {
        basis: BasisChoice::Fixed(31),
        ..ImitationOptions::default()
    };
    let file = imitate(&demo, &options).unwrap().policy;
    let image = file.to_image().unwrap();
    let rollout = reproduce(&file).unwrap();

    let mut core = Box::new(MpCore {
        words: [0; MP_CORE_WORDS],
    });
    let mut out = [MpDesired::default(); MP_MAX_DOFS];
    unsafe {
        assert_eq!(
            mp_core_load(&mut *core, image.as_ptr(), image.len()),
            MpStatus::Ok
        );
        for tick in 0..rollout.len() {
            let status = mp_core_tick(
                &mut *core,
                std::ptr::null(),
                out.as_mut_ptr(),
                out.len(),
                std::ptr::null_mut(),
            );
            assert_eq!(status, MpStatus::Ok);
            for (dof, channel) in rollout.dofs.iter().enumerate() {
                let c = out[dof];
                let velocity = channel.velocity.as_ref().unwrap()[tick];
                let acceleration = channel.acceleration.as_ref().unwrap()[tick];
                assert_eq!(
                    (
                        c.position.to_bits(),
                        c.velocity.to_bits(),
                        c.acceleration.to_bits()
                    ),
                    (
                        (channel.position[tick] as f32).to_bits(),
                        (velocity as f32).to_bits(),
                        (acceleration as f32).to_bits()
                    ),
                    "dof {dof} at tick {tick}"
                );
            }
        }
    }
}
