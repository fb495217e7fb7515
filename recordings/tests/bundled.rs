//! The recordings that ship in `sim-harness/demos/` (made by the official
//! `mcap` Python writer and the `c3d` package, `scripts/make-recordings.py
//! demos`) read back as the CSV demonstrations they were made from.

use std::path::PathBuf;

use recordings::bag::{self, BagError};
use recordings::c3d::{self, C3dError, Gap};

fn demos() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../sim-harness/demos")
}

fn read(name: &str) -> Vec<u8> {
    std::fs::read(demos().join(name)).unwrap()
}

/// The columns of a bundled CSV demonstration.
fn csv(name: &str) -> Vec<(String, Vec<f64>)> {
    let text = std::fs::read_to_string(demos().join(name)).unwrap();
    let mut lines = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.is_empty());
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let mut columns: Vec<(String, Vec<f64>)> =
        header.into_iter().map(|h| (h, Vec::new())).collect();
    for line in lines {
        for (c, cell) in columns.iter_mut().zip(line.split(',')) {
            c.1.push(cell.parse().unwrap());
        }
    }
    columns
}

fn column<'a>(columns: &'a [(String, Vec<f64>)], name: &str) -> &'a [f64] {
    &columns.iter().find(|(n, _)| n == name).unwrap().1
}

#[test]
fn teach_mcap_lists_its_topics() {
    let topics = bag::topics(&read("teach.mcap")).unwrap();
    let listed: Vec<(&str, &str, &str, usize)> = topics
        .iter()
        .map(|t| {
            (
                t.topic.as_str(),
                t.schema.as_str(),
                t.encoding.as_str(),
                t.messages,
            )
        })
        .collect();
    assert_eq!(
        listed,
        vec![
            ("/joint_states", "sensor_msgs/msg/JointState", "cdr", 801),
            ("/cup_pose", "geometry_msgs/msg/PoseStamped", "cdr", 801),
            ("/cup_tf", "geometry_msgs/msg/TransformStamped", "cdr", 801),
        ]
    );
}

#[test]
fn joint_states_are_the_joint_space_demo_timed_by_their_headers() {
    let demo = csv("ball-in-cup-joint.csv");
    let rec = bag::read_topic(&read("teach.mcap"), "/joint_states", None).unwrap();
    let names: Vec<&str> = rec.channels.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["j1", "j2", "j3", "j4", "j5", "j6", "j7"]);
    for channel in &rec.channels {
        assert_eq!(
            channel.values,
            column(&demo, &channel.name),
            "{}",
            channel.name
        );
    }
    // The bag's log times lag the stamps by 1.3 ms; the times are the stamps'.
    let t = column(&demo, "t");
    assert_eq!(rec.time.len(), t.len());
    for (a, b) in rec.time.iter().zip(t) {
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }
}

#[test]
fn joints_are_picked_by_name_and_unknown_ones_named() {
    let bytes = read("teach.mcap");
    let joints = ["j4".to_string(), "j2".to_string()];
    let rec = bag::read_topic(&bytes, "/joint_states", Some(&joints)).unwrap();
    let demo = csv("ball-in-cup-joint.csv");
    assert_eq!(rec.channels[0].name, "j4");
    assert_eq!(rec.channels[0].values, column(&demo, "j4"));
    assert_eq!(rec.channels[1].values, column(&demo, "j2"));

    let err = bag::read_topic(&bytes, "/joint_states", Some(&["elbow".to_string()])).unwrap_err();
    assert!(matches!(&err, BagError::UnknownJoints { missing, .. } if missing == &["elbow"]));
    assert!(err.to_string().contains("`j7`"), "{err}");
}

#[test]
fn poses_and_transforms_are_the_cartesian_demo() {
    let demo = csv("ball-in-cup.csv");
    let bytes = read("teach.mcap");
    for topic in ["/cup_pose", "/cup_tf"] {
        let rec = bag::read_topic(&bytes, topic, None).unwrap();
        for (channel, axis) in rec.channels.iter().zip(["x", "y", "z"]) {
            assert_eq!(channel.name, axis);
            assert_eq!(
                channel.values,
                column(&demo, &format!("cup_{axis}")),
                "{topic}"
            );
        }
    }
}

#[test]
fn a_missing_topic_names_the_ones_there() {
    let err = bag::read_topic(&read("teach.mcap"), "/tf", None).unwrap_err();
    assert_eq!(
        err.to_string(),
        "no messages on topic `/tf`; the file has: `/joint_states`, `/cup_pose`, `/cup_tf`"
    );
}

#[test]
fn cup_c3d_is_the_mean_of_the_rim_markers_with_its_dropout_reported() {
    let demo = csv("ball-in-cup.csv");
    let bytes = read("cup.c3d");
    assert_eq!(
        c3d::labels(&bytes).unwrap(),
        ["cup_rim_1", "cup_rim_2", "cup_rim_3", "cup_rim_4", "ball"]
    );
    let rim: Vec<String> = (1..=4).map(|i| format!("cup_rim_{i}")).collect();
    let capture = c3d::read_markers(&bytes, &rim).unwrap();
    assert_eq!(capture.rate, 250.0);
    assert_eq!(capture.units, "mm");
    assert_eq!(
        capture.gaps,
        vec![Gap {
            marker: "cup_rim_2".into(),
            first_frame: 101,
            frames: 10,
            seconds: 0.04,
        }]
    );
    let rec = &capture.recording;
    assert_eq!(rec.len(), 401);
    assert_eq!(rec.time[1], 0.004);
    for (channel, axis) in rec.channels.iter().zip(["x", "y", "z"]) {
        let truth = column(&demo, &format!("cup_{axis}"));
        for (frame, &v) in channel.values.iter().enumerate() {
            let expected = truth[2 * frame];
            // f32 millimetres away from the dropout; during it one marker is
            // a straight line between its neighbours, a quarter of the
            // cup's deviation from a straight line over 44 ms.
            let tolerance = if (100..110).contains(&frame) {
                2e-3
            } else {
                1e-6
            };
            assert!(
                (v - expected).abs() < tolerance,
                "{axis} frame {frame}: {v} vs {expected}"
            );
        }
    }
}

#[test]
fn c3d_markers_that_are_not_there_are_named() {
    let bytes = read("cup.c3d");
    let err = c3d::read_markers(&bytes, &["cup_rim_9".to_string()]).unwrap_err();
    assert!(matches!(&err, C3dError::UnknownMarker { marker, .. } if marker == "cup_rim_9"));
    assert!(err.to_string().contains("ball"), "{err}");
}
