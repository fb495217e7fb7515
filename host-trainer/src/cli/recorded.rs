//! The files labs record as demonstrations (`imitate --demo teach.mcap
//! --topic …`, `--demo capture.c3d --markers …`) and a reproduction written
//! as a ROS 2 bag (`rollout --format mcap`). The readers and the writer are
//! the `recordings` crate; here the options become calls and the results a
//! [`Demonstration`] or a file.

use std::path::Path;

use anyhow::{bail, Context, Result};
use host_trainer::PolicyFile;
use recordings::bag::write::Messages;
use recordings::{bag, c3d, Recording, Series};
use sim_harness::demo::MIN_SAMPLES;
use sim_harness::{Channel, Demonstration};

use super::io::say;

/// How to read a recorded demonstration (flattened into `imitate`'s arguments).
#[derive(Debug, Clone, clap::Args)]
pub struct ReadArgs {
    /// MCAP demonstrations: the topic to read (JointState, PoseStamped or TransformStamped); without it the file's topics are listed.
    #[arg(long, value_name = "TOPIC")]
    topic: Option<String>,
    /// MCAP JointState topics: the joints to use, in this order (default: all, as in the first message).
    #[arg(long, value_delimiter = ',', value_name = "J1,J2,…")]
    joints: Option<Vec<String>>,
    /// C3D demonstrations: the markers whose mean position is the demonstration.
    #[arg(long, value_delimiter = ',', value_name = "M1,M2,…")]
    markers: Option<Vec<String>>,
}

fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or_default()
        .to_ascii_lowercase()
}

/// The demonstration in `path`: CSV, MCAP or C3D by its extension. `None`
/// when an MCAP file was given without `--topic` (its topics are listed).
pub fn load(path: &Path, args: &ReadArgs) -> Result<Option<Demonstration>> {
    let kind = extension(path);
    if kind != "mcap" && kind != "c3d" {
        if args.topic.is_some() || args.joints.is_some() || args.markers.is_some() {
            bail!("--topic, --joints and --markers apply to .mcap and .c3d demonstrations only");
        }
        let text = super::io::read(path)?;
        let demo = Demonstration::parse_csv(&text)
            .with_context(|| format!("{} is not a valid demonstration", path.display()))?;
        return Ok(Some(demo));
    }
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let invalid = || format!("{} is not a valid demonstration", path.display());
    let recording = if kind == "mcap" {
        if args.markers.is_some() {
            bail!("--markers applies to C3D files; an MCAP file takes --topic and --joints");
        }
        let Some(topic) = &args.topic else {
            list_topics(path, &bytes)?;
            return Ok(None);
        };
        bag::read_topic(&bytes, topic, args.joints.as_deref()).with_context(invalid)?
    } else {
        if args.topic.is_some() || args.joints.is_some() {
            bail!("--topic and --joints apply to MCAP files; a C3D file takes --markers");
        }
        let Some(markers) = &args.markers else {
            let labels = c3d::labels(&bytes).with_context(invalid)?;
            bail!(
                "name the markers to follow with --markers; {} has: {}",
                path.display(),
                labels.join(", ")
            );
        };
        let capture = c3d::read_markers(&bytes, markers).with_context(invalid)?;
        say!(
            "{} frames at {} Hz ({}), mean of {} marker(s)",
            capture.recording.len(),
            capture.rate,
            capture.units,
            markers.len()
        );
        for gap in &capture.gaps {
            say!(
                "interpolated: `{}` missing for {} frame(s) from frame {} ({:.1} ms)",
                gap.marker,
                gap.frames,
                gap.first_frame,
                1000.0 * gap.seconds
            );
        }
        capture.recording
    };
    to_demonstration(recording).map(Some).with_context(invalid)
}

fn list_topics(path: &Path, bytes: &[u8]) -> Result<()> {
    let topics = bag::topics(bytes).with_context(|| format!("cannot read {}", path.display()))?;
    say!(
        "{} has {} topic(s); choose one with --topic:",
        path.display(),
        topics.len()
    );
    for t in topics {
        say!(
            "  {}  {} ({}, {} messages)",
            t.topic,
            t.schema,
            t.encoding,
            t.messages
        );
    }
    Ok(())
}

fn to_demonstration(recording: Recording) -> Result<Demonstration> {
    if recording.len() < MIN_SAMPLES {
        bail!(
            "{} samples; at least {MIN_SAMPLES} are needed",
            recording.len()
        );
    }
    if recording.channels.is_empty() {
        bail!("the recording has no channel");
    }
    Ok(Demonstration {
        time: recording.time,
        dofs: recording
            .channels
            .into_iter()
            .map(|s| Channel::new(s.name, s.values))
            .collect(),
        ext: Vec::new(),
    })
}

/// What `rollout` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Format {
    /// The demonstration CSV format.
    #[default]
    Csv,
    /// A ROS 2 bag: JointState, or PoseStamped for a Cartesian policy.
    Mcap,
}

/// Whether `policy` is Cartesian: three dofs named `x`, `y`, `z` or ending
/// in `_x`, `_y`, `_z` (as fitted from poses, markers or `cup_x` columns).
fn is_cartesian(policy: &PolicyFile) -> bool {
    policy.dofs.len() == 3
        && policy.dofs.iter().zip(["x", "y", "z"]).all(|(d, axis)| {
            d.name == axis || d.name.strip_suffix(axis).is_some_and(|p| p.ends_with('_'))
        })
}

/// The open-loop `trajectory` of `policy` as MCAP bytes on `topic`
/// (default `/joint_states`, or `/pose` for a Cartesian policy), with what
/// they hold in words.
pub fn bag_of(
    policy: &PolicyFile,
    trajectory: &Demonstration,
    topic: Option<&str>,
) -> Result<(Vec<u8>, String)> {
    let recording = Recording {
        time: trajectory.time.clone(),
        channels: trajectory
            .dofs
            .iter()
            .map(|c| Series {
                name: c.name.clone(),
                values: c.position.clone(),
            })
            .collect(),
    };
    let messages = if is_cartesian(policy) {
        Messages::Poses {
            topic: topic.unwrap_or("/pose"),
            frame_id: "world",
        }
    } else {
        Messages::JointStates {
            topic: topic.unwrap_or("/joint_states"),
        }
    };
    let what = match messages {
        Messages::Poses { topic, .. } => format!("geometry_msgs/msg/PoseStamped on {topic}"),
        Messages::JointStates { topic } => format!("sensor_msgs/msg/JointState on {topic}"),
    };
    Ok((bag::write::write(&recording, messages, 0)?, what))
}
