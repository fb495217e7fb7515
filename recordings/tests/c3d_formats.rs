//! C3D storage variants the Python writers do not make: DEC floats, analog
//! samples between frames, other units, and the files that must be refused.

mod common;

use common::C3d;
use recordings::c3d::{self, C3dError};

fn ab() -> Vec<String> {
    vec!["a".into(), "b".into()]
}

#[test]
fn dec_and_intel_floats_read_the_same() {
    let intel = C3d::moving(12);
    let dec = C3d {
        processor: 85,
        ..C3d::moving(12)
    };
    let a = c3d::read_markers(&intel.build(), &ab()).unwrap();
    let b = c3d::read_markers(&dec.build(), &ab()).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.rate, 100.0);
    let x = &a.recording.channels[0].values;
    // Mean of a and b: 10 f + 10 mm, in metres.
    assert!((x[3] - 0.04).abs() < 1e-12, "{}", x[3]);
    assert_eq!(a.recording.channels[1].values[0], 0.2);
    assert_eq!(a.recording.time[5], 0.05);
}

#[test]
fn integer_storage_is_scaled_and_analog_samples_skipped() {
    let capture = C3d {
        scale: 0.5,
        analog_per_frame: 3,
        ..C3d::moving(10)
    };
    let got = c3d::read_markers(&capture.build(), &["b".to_string()]).unwrap();
    assert_eq!(got.recording.channels[0].values[4], 0.06);
    assert_eq!(got.recording.channels[2].values[9], 0.05);
    let floats = C3d {
        analog_per_frame: 2,
        ..C3d::moving(10)
    };
    let got = c3d::read_markers(&floats.build(), &["b".to_string()]).unwrap();
    assert_eq!(got.recording.channels[1].values[9], 0.3);
}

#[test]
fn units_in_metres_are_not_scaled() {
    let mut capture = C3d::moving(6);
    capture.units = "m";
    let got = c3d::read_markers(&capture.build(), &["a".to_string()]).unwrap();
    assert_eq!(got.recording.channels[1].values[0], 100.0);
    capture.units = "in";
    let err = c3d::read_markers(&capture.build(), &ab()).unwrap_err();
    assert_eq!(err, C3dError::Units("in".into()));
}

#[test]
fn mips_and_unknown_processors_are_refused() {
    let capture = C3d {
        processor: 86,
        ..C3d::moving(4)
    };
    let err = c3d::read_markers(&capture.build(), &ab()).unwrap_err();
    assert_eq!(err, C3dError::Processor(86));
    assert!(err.to_string().contains("MIPS"), "{err}");
}

#[test]
fn a_cut_file_names_the_first_incomplete_frame() {
    let mut bytes = C3d::moving(100).build();
    // Frames of 2 points × 16 bytes from byte 1024: keep 40.5 frames.
    bytes.truncate(1024 + 40 * 32 + 16);
    let err = c3d::read_markers(&bytes, &ab()).unwrap_err();
    assert_eq!(err, C3dError::Truncated { frame: 41 });
}

#[test]
fn dropouts_in_integer_files_are_interpolated_and_long_ones_refused() {
    let mut capture = C3d {
        scale: 0.1,
        ..C3d::moving(20)
    };
    for f in 5..10 {
        capture.frames[f][0] = None;
    }
    let got = c3d::read_markers(&capture.build(), &["a".to_string()]).unwrap();
    assert_eq!(got.gaps.len(), 1);
    assert_eq!((got.gaps[0].first_frame, got.gaps[0].frames), (6, 5));
    // The scale is an f32 (0.1 is 0.100000001…).
    assert!((got.recording.channels[0].values[7] - 0.07).abs() < 1e-8);

    capture.frames[10][0] = None;
    let err = c3d::read_markers(&capture.build(), &["a".to_string()]).unwrap_err();
    assert!(
        matches!(err, C3dError::GapTooLong { ref marker, first: 6, last: 11, .. } if marker == "a"),
        "{err}"
    );
    // Marker b has no dropout: only the markers asked for count.
    assert!(c3d::read_markers(&capture.build(), &["b".to_string()]).is_ok());
}

#[test]
fn a_nan_coordinate_of_a_valid_sample_is_named() {
    let mut capture = C3d::moving(8);
    capture.frames[4][1] = Some([f32::NAN, 0.0, 0.0]);
    let err = c3d::read_markers(&capture.build(), &ab()).unwrap_err();
    assert_eq!(
        err.to_string(),
        "frame 5, marker `b`: a coordinate is not finite"
    );
}

#[test]
fn not_c3d_at_all() {
    assert_eq!(c3d::labels(b"short").unwrap_err(), C3dError::TooShort(5));
    assert_eq!(c3d::labels(&[0; 600]).unwrap_err(), C3dError::NotC3d(0));
}
