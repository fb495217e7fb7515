//! Files made by other people's tools (the official `mcap` and
//! `mcap-ros2-support` writers, the `c3d` package) read as those tools' own
//! readers read them. `scripts/make-recordings.py cases DIR` writes the files
//! and `DIR/expected.json`; the test command runs this with
//! `RECORDINGS_CASES=DIR cargo test -p recordings --test python_made -- --ignored`.

use recordings::c3d::{self, C3dError};
use recordings::{bag, Recording};
use serde_json::Value;

fn compare(name: &str, rec: &Recording, expected: &Value, tolerance: f64) {
    let time: Vec<f64> = serde_json::from_value(expected["time"].clone()).unwrap();
    assert_eq!(rec.len(), time.len(), "{name}");
    for (a, b) in rec.time.iter().zip(&time) {
        assert!((a - b).abs() < 1e-9, "{name}: time {a} vs {b}");
    }
    let channels = expected["channels"].as_object().unwrap();
    assert_eq!(rec.channels.len(), channels.len(), "{name}");
    for (series, (key, values)) in rec.channels.iter().zip(channels) {
        assert_eq!(&series.name, key, "{name}");
        let values: Vec<f64> = serde_json::from_value(values.clone()).unwrap();
        for (i, (a, b)) in series.values.iter().zip(&values).enumerate() {
            assert!((a - b).abs() <= tolerance, "{name} {key}[{i}]: {a} vs {b}");
        }
    }
}

#[test]
#[ignore = "needs the files of scripts/make-recordings.py cases (the test command makes them)"]
fn python_made_files_read_as_the_official_readers_read_them() {
    let dir = std::path::PathBuf::from(
        std::env::var("RECORDINGS_CASES").expect("RECORDINGS_CASES names the folder of the cases"),
    );
    let text = std::fs::read_to_string(dir.join("expected.json")).unwrap();
    let cases: serde_json::Map<String, Value> = serde_json::from_str(&text).unwrap();
    assert!(cases.len() >= 8);
    for (name, expected) in &cases {
        let file = name.split(' ').next().unwrap();
        let bytes = std::fs::read(dir.join(file)).unwrap();
        let markers =
            || -> Vec<String> { serde_json::from_value(expected["markers"].clone()).unwrap() };
        match expected["kind"].as_str().unwrap() {
            "bag" => {
                let topic = expected["topic"].as_str().unwrap();
                let rec = bag::read_topic(&bytes, topic, None).unwrap();
                // Bags carry float64: exact but for rounding of the mean.
                compare(name, &rec, expected, 1e-12);
            }
            "c3d" => {
                let capture = c3d::read_markers(&bytes, &markers()).unwrap();
                // The c3d package scales integers in float32; 0.1 µm is
                // below float32 resolution of millimetres at 1 m.
                compare(name, &capture.recording, expected, 1e-7);
                let gaps: Vec<(String, usize, usize)> =
                    serde_json::from_value(expected["gaps"].clone()).unwrap();
                let got: Vec<(String, usize, usize)> = capture
                    .gaps
                    .iter()
                    .map(|g| (g.marker.clone(), g.first_frame, g.frames))
                    .collect();
                assert_eq!(got, gaps, "{name}");
            }
            "c3d-error" => {
                let err = c3d::read_markers(&bytes, &markers()).unwrap_err();
                let (first, last) = (expected["first"].as_u64(), expected["last"].as_u64());
                assert!(
                    matches!(&err, C3dError::GapTooLong { marker, first: f, last: l, .. }
                        if Some(marker.as_str()) == expected["marker"].as_str()
                            && Some(*f as u64) == first && Some(*l as u64) == last),
                    "{name}: {err}"
                );
            }
            other => panic!("{name}: unknown kind {other}"),
        }
        println!("{name}: as expected");
    }
}
