//! Bad input through the C entry points: each gets its status code, leaves
//! the core as it was, and nothing panics, whatever the bytes.

// The test drives the C entry points, which are unsafe by nature.
#![allow(unsafe_code)]

use std::ffi::CStr;

use mpcore::*;
use proptest::prelude::*;

fn image() -> Vec<u8> {
    std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/benchmark-policy.bin"
    ))
    .unwrap()
}

fn zeroed() -> Box<MpCore> {
    Box::new(MpCore {
        words: [0; MP_CORE_WORDS],
    })
}

fn message(status: MpStatus) -> String {
    unsafe { CStr::from_ptr(mp_status_message(status as i32)) }
        .to_str()
        .unwrap()
        .to_owned()
}

#[test]
fn every_status_has_its_own_message() {
    let all = MpStatus::ALL;
    let messages: std::collections::BTreeSet<String> = all.iter().map(|&s| message(s)).collect();
    assert_eq!(messages.len(), all.len());
    assert!(!messages.contains("unknown status"));
    let unknown = unsafe { CStr::from_ptr(mp_status_message(12345)) };
    assert_eq!(unknown.to_str().unwrap(), "unknown status");
}

#[test]
fn null_misaligned_and_unloaded_cores_are_refused() {
    let image = image();
    let mut out = [MpDesired::default(); MP_MAX_DOFS];
    unsafe {
        assert_eq!(
            mp_core_load(std::ptr::null_mut(), image.as_ptr(), image.len()),
            MpStatus::NullArgument
        );
        let mut core = zeroed();
        assert_eq!(
            mp_core_load(&mut *core, std::ptr::null(), 10),
            MpStatus::NullArgument
        );
        assert_eq!(mp_core_reset(&mut *core), MpStatus::NotLoaded);
        assert_eq!(
            mp_core_tick(
                &mut *core,
                std::ptr::null(),
                out.as_mut_ptr(),
                8,
                std::ptr::null_mut()
            ),
            MpStatus::NotLoaded
        );
        let misaligned = (&mut *core as *mut MpCore)
            .cast::<u8>()
            .add(4)
            .cast::<MpCore>();
        assert_eq!(mp_core_init(misaligned), MpStatus::Misaligned);
        assert_eq!(
            mp_core_load(&mut *core, image.as_ptr(), image.len()),
            MpStatus::Ok
        );
        assert_eq!(
            mp_core_tick(
                &mut *core,
                std::ptr::null(),
                std::ptr::null_mut(),
                8,
                std::ptr::null_mut()
            ),
            MpStatus::NullArgument
        );
        let mut info = MpCoreInfo::default();
        assert_eq!(
            mp_core_info(&mut *core, std::ptr::null_mut()),
            MpStatus::NullArgument
        );
        assert_eq!(mp_core_info(&mut *core, &mut info), MpStatus::Ok);
        assert_eq!(info.ticks, 0);
        // `init` drops the policy.
        assert_eq!(mp_core_init(&mut *core), MpStatus::Ok);
        assert_eq!(mp_core_info(&mut *core, &mut info), MpStatus::NotLoaded);
    }
}

#[test]
fn a_refused_image_leaves_the_loaded_policy_running() {
    let image = image();
    let mut core = zeroed();
    let mut out = [MpDesired::default(); MP_MAX_DOFS];
    let mut info = MpCoreInfo::default();
    unsafe {
        assert_eq!(
            mp_core_load(&mut *core, image.as_ptr(), image.len()),
            MpStatus::Ok
        );
        for _ in 0..10 {
            mp_core_tick(
                &mut *core,
                std::ptr::null(),
                out.as_mut_ptr(),
                8,
                std::ptr::null_mut(),
            );
        }
        let mut bad = image.clone();
        bad[0] = 99; // the format byte
        assert_eq!(
            mp_core_load(&mut *core, bad.as_ptr(), bad.len()),
            MpStatus::ImageUnsupportedFormat
        );
        assert_eq!(
            mp_core_load(&mut *core, image.as_ptr(), image.len() - 4),
            MpStatus::ImageLengthMismatch
        );
        assert_eq!(mp_core_info(&mut *core, &mut info), MpStatus::Ok);
        assert_eq!(info.ticks, 10, "the running movement is untouched");
    }
}

#[test]
fn a_non_finite_parameter_is_refused_by_name() {
    let mut image = image();
    let n = image.len();
    image[n - 4..].copy_from_slice(&f32::NAN.to_le_bytes());
    let mut core = zeroed();
    unsafe {
        assert_eq!(
            mp_core_load(&mut *core, image.as_ptr(), image.len()),
            MpStatus::InvalidParameter
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2_000))]

    /// Any mutation of a valid image loads or is refused with a status;
    /// a loaded one ticks to finite commands.
    #[test]
    fn mutated_images_never_panic(
        flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..8),
        cut in any::<prop::sample::Index>(),
    ) {
        let mut bytes = image();
        for (at, value) in flips {
            let i = at.index(bytes.len());
            bytes[i] = value;
        }
        bytes.truncate(cut.index(bytes.len() + 1));
        let mut core = zeroed();
        let mut out = [MpDesired::default(); MP_MAX_DOFS];
        unsafe {
            let status = mp_core_load(&mut *core, bytes.as_ptr(), bytes.len());
            prop_assert!(status != MpStatus::Internal);
            if status == MpStatus::Ok {
                for _ in 0..5 {
                    let s = mp_core_tick(&mut *core, std::ptr::null(), out.as_mut_ptr(), 8, std::ptr::null_mut());
                    prop_assert_eq!(s, MpStatus::Ok);
                }
            }
        }
    }
}

/// A format-2 image (boundary velocities after the parameters) of the
/// benchmark policy, with dof 0's final velocity set to `final_velocity`.
fn moving_image(final_velocity: f32) -> Vec<u8> {
    let mut params = firmware_core::HostParams::decode_image(&image()).unwrap();
    params.dofs[0].start_velocity = 0.25;
    params.dofs[0].final_velocity = final_velocity;
    let count = firmware_core::HostParams::image_values(&params.shape);
    let mut out = vec![0; protocol::policy::max_image_len(count)];
    let n = params.encode_image(&mut out).unwrap();
    out.truncate(n);
    assert_eq!(out[0], protocol::policy::POLICY_IMAGE_FORMAT_BOUNDARY);
    out
}

#[test]
fn a_bad_boundary_velocity_is_refused_and_a_good_one_loads() {
    let mut core = zeroed();
    unsafe {
        let good = moving_image(-0.5);
        assert_eq!(
            mp_core_load(&mut *core, good.as_ptr(), good.len()),
            MpStatus::Ok
        );
        for bad in [f32::NAN, f32::INFINITY, 1e30] {
            let image = moving_image(bad);
            assert_eq!(
                mp_core_load(&mut *core, image.as_ptr(), image.len()),
                MpStatus::InvalidBoundaryVelocity,
                "{bad}"
            );
        }
    }
    assert!(message(MpStatus::InvalidBoundaryVelocity).contains("final velocity"));
}
