//! Reading a bag: its topics, and one topic as a recording.

use super::error::{BagError, MessageError};
use crate::ros::{self, JointState, PoseStamped, TransformStamped};
use crate::{Recording, Series};

/// One topic of a bag.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInfo {
    /// The topic name.
    pub topic: String,
    /// The schema name (the message type), empty without a schema.
    pub schema: String,
    /// The message encoding (`cdr` for ROS 2).
    pub encoding: String,
    /// Messages on the topic.
    pub messages: usize,
}

/// The topics that have messages, in order of their first message.
pub fn topics(bytes: &[u8]) -> Result<Vec<TopicInfo>, BagError> {
    let mut out: Vec<TopicInfo> = Vec::new();
    for message in mcap::MessageStream::new(bytes)? {
        let message = message?;
        let channel = &message.channel;
        match out.iter_mut().find(|t| t.topic == channel.topic) {
            Some(t) => t.messages += 1,
            None => out.push(TopicInfo {
                topic: channel.topic.clone(),
                schema: channel
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default(),
                encoding: channel.message_encoding.clone(),
                messages: 1,
            }),
        }
    }
    Ok(out)
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Joints,
    Pose,
    Transform,
}

impl Kind {
    fn of(schema: &str, encoding: &str) -> Option<Self> {
        if encoding != "cdr" {
            return None;
        }
        // ROS 1 style names (`pkg/Type`) appear in converted bags.
        let canonical = schema.replacen("/msg/", "/", 1);
        [
            (ros::JOINT_STATE, Kind::Joints),
            (ros::POSE_STAMPED, Kind::Pose),
            (ros::TRANSFORM_STAMPED, Kind::Transform),
        ]
        .into_iter()
        .find(|(name, _)| name.replacen("/msg/", "/", 1) == canonical)
        .map(|(_, kind)| kind)
    }
}

/// What one message contributes: its stamp and its values in channel order.
struct Sample {
    stamp_ns: i64,
    values: Vec<f64>,
}

/// Reads `topic`. For joint states, `joints` picks the joints and their
/// order (default: all joints of the first message).
pub fn read_topic(
    bytes: &[u8],
    topic: &str,
    joints: Option<&[String]>,
) -> Result<Recording, BagError> {
    let mut names: Option<Vec<String>> = None;
    let mut kind = None;
    let mut time: Vec<f64> = Vec::new();
    let mut columns: Vec<Vec<f64>> = Vec::new();
    let mut first_ns = 0i64;
    let mut available: Vec<String> = Vec::new();
    for message in mcap::MessageStream::new(bytes)? {
        let message = message?;
        let channel = &message.channel;
        if channel.topic != topic {
            if !available.contains(&channel.topic) {
                available.push(channel.topic.clone());
            }
            continue;
        }
        let kind = match kind {
            Some(k) => k,
            None => {
                let schema = channel
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default();
                let k = Kind::of(&schema, &channel.message_encoding).ok_or_else(|| {
                    BagError::Unsupported {
                        topic: topic.to_owned(),
                        schema,
                        encoding: channel.message_encoding.clone(),
                    }
                })?;
                *kind.insert(k)
            }
        };
        let index = time.len();
        let at = |kind| BagError::Message {
            topic: topic.to_owned(),
            index,
            log_time_ns: message.log_time,
            kind,
        };
        let sample = match kind {
            Kind::Joints => {
                let msg = JointState::decode(&message.data).map_err(|e| at(e.into()))?;
                if names.is_none() {
                    names = Some(select_joints(topic, &msg, joints)?);
                }
                joint_sample(&msg, names.as_deref().unwrap_or_default()).map_err(at)?
            }
            Kind::Pose => {
                let msg = PoseStamped::decode(&message.data).map_err(|e| at(e.into()))?;
                position_sample(msg.header.stamp_ns(), msg.header.nanosec, msg.position)
                    .map_err(at)?
            }
            Kind::Transform => {
                let msg = TransformStamped::decode(&message.data).map_err(|e| at(e.into()))?;
                position_sample(msg.header.stamp_ns(), msg.header.nanosec, msg.translation)
                    .map_err(at)?
            }
        };
        if index == 0 {
            first_ns = sample.stamp_ns;
            columns = vec![Vec::new(); sample.values.len()];
        }
        let t = sample.stamp_ns.saturating_sub(first_ns) as f64 * 1e-9;
        if let Some(&previous) = time.last() {
            if t <= previous {
                return Err(at(MessageError::TimeNotIncreasing { previous, value: t }));
            }
        }
        time.push(t);
        for (column, value) in columns.iter_mut().zip(sample.values) {
            column.push(value);
        }
    }
    let Some(kind) = kind else {
        return Err(BagError::NoSuchTopic {
            topic: topic.to_owned(),
            available,
        });
    };
    let names = match kind {
        Kind::Joints => names.unwrap_or_default(),
        Kind::Pose | Kind::Transform => ["x", "y", "z"].map(str::to_owned).to_vec(),
    };
    Ok(Recording {
        time,
        channels: names
            .into_iter()
            .zip(columns)
            .map(|(name, values)| Series { name, values })
            .collect(),
    })
}

fn select_joints(
    topic: &str,
    first: &JointState,
    joints: Option<&[String]>,
) -> Result<Vec<String>, BagError> {
    let Some(wanted) = joints else {
        return Ok(first.name.clone());
    };
    let missing: Vec<String> = wanted
        .iter()
        .filter(|j| !first.name.contains(j))
        .cloned()
        .collect();
    if missing.is_empty() {
        Ok(wanted.to_vec())
    } else {
        Err(BagError::UnknownJoints {
            topic: topic.to_owned(),
            missing,
            available: first.name.clone(),
        })
    }
}

fn stamp(stamp_ns: Option<i64>, nanosec: u32) -> Result<i64, MessageError> {
    stamp_ns.ok_or(MessageError::InvalidStamp { nanosec })
}

fn joint_sample(msg: &JointState, names: &[String]) -> Result<Sample, MessageError> {
    let stamp_ns = stamp(msg.header.stamp_ns(), msg.header.nanosec)?;
    if msg.position.len() < msg.name.len() {
        return Err(MessageError::MissingPositions {
            names: msg.name.len(),
            positions: msg.position.len(),
        });
    }
    let mut values = Vec::with_capacity(names.len());
    for joint in names {
        let mut hits = msg.name.iter().enumerate().filter(|(_, n)| *n == joint);
        let (i, _) = hits
            .next()
            .ok_or_else(|| MessageError::MissingJoint(joint.clone()))?;
        if hits.next().is_some() {
            return Err(MessageError::DuplicateJoint(joint.clone()));
        }
        values.push(finite(joint, msg.position[i])?);
    }
    Ok(Sample { stamp_ns, values })
}

fn position_sample(
    stamp_ns: Option<i64>,
    nanosec: u32,
    position: [f64; 3],
) -> Result<Sample, MessageError> {
    let stamp_ns = stamp(stamp_ns, nanosec)?;
    let values = ["x", "y", "z"]
        .iter()
        .zip(position)
        .map(|(axis, v)| finite(axis, v))
        .collect::<Result<_, _>>()?;
    Ok(Sample { stamp_ns, values })
}

fn finite(channel: &str, value: f64) -> Result<f64, MessageError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(MessageError::NotFinite {
            channel: channel.to_owned(),
            value,
        })
    }
}
