//! The demonstrations that ship with the project, in `sim-harness/demos/`:
//! how each one is made ([`generate`]) and its text, compiled into the
//! library ([`text`], [`teach_in`]), so a tool installed anywhere finds the
//! tasks' teach-ins without the source tree.
//!
//! `cargo run -p sim-harness --bin make-demos` rewrites the files from
//! [`generate`]; a test checks that the committed files, and so the
//! compiled-in texts, are current.

use crate::demo::{DemoError, Demonstration};
use crate::synthetic::{minimum_jerk, multi_hump, strike};
use crate::tasks::ball_in_cup::wam::IkError;
use crate::tasks::{ball_in_cup, reach, swing_up, TaskId};

/// Every bundled file, by name, with its text.
pub const FILES: [(&str, &str); 8] = [
    ("reach.csv", include_str!("../demos/reach.csv")),
    ("via-point.csv", include_str!("../demos/via-point.csv")),
    ("swing-up.csv", include_str!("../demos/swing-up.csv")),
    ("ball-in-cup.csv", include_str!("../demos/ball-in-cup.csv")),
    (
        "ball-in-cup-joint.csv",
        include_str!("../demos/ball-in-cup-joint.csv"),
    ),
    (
        "minimum-jerk.csv",
        include_str!("../demos/minimum-jerk.csv"),
    ),
    ("multi-hump.csv", include_str!("../demos/multi-hump.csv")),
    ("strike.csv", include_str!("../demos/strike.csv")),
];

/// The text of the bundled file called `name` (e.g. `multi-hump.csv`).
pub fn text(name: &str) -> Option<&'static str> {
    FILES.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// The file name of `task`'s teach-in: `<task name>.csv`.
pub fn file_name(task: TaskId) -> String {
    format!("{}.csv", task.name())
}

/// The teach-in of `task`, parsed from its bundled file.
pub fn teach_in(task: TaskId) -> Result<Demonstration, DemoError> {
    let name = file_name(task);
    // Every task has its file in FILES (tested); an empty text would be an
    // error with a place, not a panic.
    Demonstration::parse_csv(text(&name).unwrap_or_default())
}

/// Every bundled demonstration as generated today, by file name.
pub fn generate() -> Result<Vec<(&'static str, Demonstration)>, IkError> {
    Ok(vec![
        ("reach.csv", reach::teach_in(&reach::REACH)),
        ("via-point.csv", reach::teach_in(&reach::VIA_POINT)),
        ("swing-up.csv", swing_up::demonstration()),
        ("ball-in-cup.csv", ball_in_cup::demo::cartesian()),
        ("ball-in-cup-joint.csv", ball_in_cup::demo::joint()?),
        (
            "minimum-jerk.csv",
            minimum_jerk(
                &[
                    ("shoulder", 0.0, 1.0),
                    ("elbow", 0.5, -0.3),
                    ("wrist", -0.2, 0.4),
                ],
                2.0,
                500.0,
            ),
        ),
        (
            "multi-hump.csv",
            multi_hump(
                &[
                    ("shoulder", 0.0, 1.0, 0.4, 3.0),
                    ("elbow", 0.5, -0.3, 0.3, 5.0),
                    ("wrist", -0.2, 0.4, 0.25, 4.0),
                ],
                2.0,
                500.0,
            ),
        ),
        (
            "strike.csv",
            strike(
                &[("shoulder", 0.0, 0.8, 1.6), ("elbow", 1.2, 0.5, 1.3)],
                0.6,
                500.0,
            ),
        ),
    ])
}

/// The folder the files live in within the source tree, for `make-demos`
/// and the currency test (an installed tool uses [`text`] instead).
pub fn source_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("demos")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demo::WriteOptions;

    #[test]
    fn bundled_files_are_current_and_parse() {
        let generated = generate().expect("the bundled swing stays inside the WAM's workspace");
        assert_eq!(generated.len(), FILES.len());
        for (name, demo) in generated {
            let path = source_dir().join(name);
            let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
                panic!(
                    "{}: {e}; run `cargo run -p sim-harness --bin make-demos`",
                    path.display()
                )
            });
            assert_eq!(
                text,
                demo.to_csv(WriteOptions::default()),
                "{name} is stale; run make-demos"
            );
            assert_eq!(super::text(name), Some(text.as_str()));
            assert_eq!(Demonstration::parse_csv(&text).unwrap(), demo);
        }
    }

    #[test]
    fn every_task_has_a_teach_in() {
        for task in TaskId::ALL {
            let demo = teach_in(task).unwrap();
            assert_eq!(demo.dofs.len(), task.task().info().dofs.len(), "{task}");
        }
    }
}
