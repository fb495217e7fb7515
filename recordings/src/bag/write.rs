//! A recording written as a ROS 2 bag in MCAP, so that Foxglove or RViz
//! (through rosbag2) can play a reproduction next to the demonstration.
//!
//! The file has the `ros2` profile, one channel with a `ros2msg` schema and
//! `cdr` messages, zstd-compressed chunks, and a summary with the indexes.
//! Log and publish times equal the header stamps.

use std::collections::BTreeMap;
use std::io::Cursor;

use crate::ros::{self, Header, JointState, PoseStamped};
use crate::Recording;

/// Which message the samples become.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Messages<'a> {
    /// A `sensor_msgs/msg/JointState` per sample, one joint per channel
    /// (named after it), positions only.
    JointStates {
        /// The topic, e.g. `/joint_states`.
        topic: &'a str,
    },
    /// A `geometry_msgs/msg/PoseStamped` per sample: the three channels are
    /// x, y, z of the position, the orientation is the identity.
    Poses {
        /// The topic, e.g. `/cup_pose`.
        topic: &'a str,
        /// The header's frame, e.g. `world`.
        frame_id: &'a str,
    },
}

/// What keeps a recording from being written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WriteError {
    /// The MCAP writer failed.
    #[error("cannot write MCAP: {0}")]
    Mcap(#[from] mcap::McapError),
    /// Poses need exactly three channels.
    #[error("a pose needs 3 channels (x, y, z), the recording has {0}")]
    NotThreeChannels(usize),
    /// A channel's length differs from the times'.
    #[error("channel `{name}` has {found} samples, the recording {expected}")]
    LengthMismatch {
        /// The channel.
        name: String,
        /// Its samples.
        found: usize,
        /// Samples in the recording.
        expected: usize,
    },
    /// A time is negative, not finite or beyond the range of a ROS stamp.
    #[error("sample {index}: time {value} s is not a valid stamp")]
    InvalidTime {
        /// The sample.
        index: usize,
        /// Its time.
        value: f64,
    },
}

/// The bag of `recording` as `messages`, stamped from `start_ns` (nanoseconds
/// since the epoch) on.
pub fn write(
    recording: &Recording,
    messages: Messages<'_>,
    start_ns: u64,
) -> Result<Vec<u8>, WriteError> {
    for channel in &recording.channels {
        if channel.values.len() != recording.len() {
            return Err(WriteError::LengthMismatch {
                name: channel.name.clone(),
                found: channel.values.len(),
                expected: recording.len(),
            });
        }
    }
    let (topic, schema_name, schema) = match messages {
        Messages::JointStates { topic } => (topic, ros::JOINT_STATE, ros::joint_state_schema()),
        Messages::Poses { topic, .. } => {
            if recording.channels.len() != 3 {
                return Err(WriteError::NotThreeChannels(recording.channels.len()));
            }
            (topic, ros::POSE_STAMPED, ros::pose_stamped_schema())
        }
    };
    let options = mcap::WriteOptions::new()
        .profile("ros2")
        .library(concat!("recordings ", env!("CARGO_PKG_VERSION")));
    let mut writer = mcap::Writer::with_options(Cursor::new(Vec::new()), options)?;
    let schema_id = writer.add_schema(schema_name, "ros2msg", schema.as_bytes())?;
    let channel_id = writer.add_channel(schema_id, topic, "cdr", &BTreeMap::new())?;
    let names: Vec<&str> = recording.channels.iter().map(|c| c.name.as_str()).collect();
    for (index, &t) in recording.time.iter().enumerate() {
        let stamp_ns = stamp(start_ns, t).ok_or(WriteError::InvalidTime { index, value: t })?;
        let values = recording.channels.iter().map(|c| c.values[index]);
        let data = match messages {
            Messages::JointStates { .. } => JointState {
                header: Header::at_ns(stamp_ns, ""),
                name: names.iter().map(|&n| n.to_owned()).collect(),
                position: values.collect(),
                velocity: Vec::new(),
                effort: Vec::new(),
            }
            .encode(),
            Messages::Poses { frame_id, .. } => {
                let mut position = [0.0; 3];
                for (p, v) in position.iter_mut().zip(values) {
                    *p = v;
                }
                PoseStamped {
                    header: Header::at_ns(stamp_ns, frame_id),
                    position,
                    orientation: [0.0, 0.0, 0.0, 1.0],
                }
                .encode()
            }
        };
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: u32::try_from(index).unwrap_or(u32::MAX),
            log_time: stamp_ns as u64,
            publish_time: stamp_ns as u64,
        };
        writer.write_to_known_channel(&header, &data)?;
    }
    writer.finish()?;
    Ok(writer.into_inner().into_inner())
}

/// `start_ns + t` seconds in nanoseconds, if it is a stamp ROS can hold
/// (`int32` seconds).
fn stamp(start_ns: u64, t: f64) -> Option<i64> {
    if !(t.is_finite() && t >= 0.0) {
        return None;
    }
    // `as` saturates, and a saturated value fails the range check below.
    let ns = i64::try_from(start_ns)
        .ok()?
        .checked_add((t * 1e9).round() as i64)?;
    (ns < i64::from(i32::MAX) * 1_000_000_000).then_some(ns)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bag::read_topic;
    use crate::Series;

    fn recording(channels: &[&str]) -> Recording {
        let time: Vec<f64> = (0..50).map(|i| f64::from(i) * 0.002).collect();
        Recording {
            channels: channels
                .iter()
                .enumerate()
                .map(|(k, name)| Series {
                    name: (*name).to_owned(),
                    values: time.iter().map(|t| (k as f64 + 1.0) * t.sin()).collect(),
                })
                .collect(),
            time,
        }
    }

    #[test]
    fn joint_states_read_back_exactly() {
        let rec = recording(&["shoulder", "elbow"]);
        let bytes = write(&rec, Messages::JointStates { topic: "/js" }, 0).unwrap();
        let back = read_topic(&bytes, "/js", None).unwrap();
        assert_eq!(back.channels, rec.channels);
        for (a, b) in back.time.iter().zip(&rec.time) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }

    #[test]
    fn poses_read_back_and_need_three_channels() {
        let rec = recording(&["x", "y", "z"]);
        let poses = Messages::Poses {
            topic: "/cup",
            frame_id: "world",
        };
        let bytes = write(&rec, poses, 1_700_000_000_000_000_000).unwrap();
        let back = read_topic(&bytes, "/cup", None).unwrap();
        assert_eq!(back.channels, rec.channels);
        let err = write(&recording(&["x", "y"]), poses, 0).unwrap_err();
        assert!(matches!(err, WriteError::NotThreeChannels(2)));
    }

    #[test]
    fn invalid_times_are_refused() {
        let mut rec = recording(&["a"]);
        rec.time[3] = f64::NAN;
        let err = write(&rec, Messages::JointStates { topic: "/js" }, 0).unwrap_err();
        assert!(matches!(err, WriteError::InvalidTime { index: 3, .. }));
    }
}
