//! Reading a bag: its topics, and one topic as a recording.

use super::error::{BagError, MessageError};
use super::records;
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
    records::messages(bytes, |channel, _, _| {
        match out.iter_mut().find(|t| t.topic == channel.topic) {
            Some(t) => t.messages += 1,
            None => out.push(TopicInfo {
                topic: channel.topic.clone(),
                schema: channel.schema.clone(),
                encoding: channel.encoding.clone(),
                messages: 1,
            }),
        }
        Ok(())
    })?;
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
    let mut state = TopicReader {
        topic,
        joints,
        names: None,
        kind: None,
        time: Vec::new(),
        columns: Vec::new(),
        first_ns: 0,
        available: Vec::new(),
    };
    records::messages(bytes, |channel, log_time, data| {
        state.on_message(channel, log_time, data)
    })?;
    state.finish()
}

/// What has been read of a topic so far.
struct TopicReader<'a> {
    topic: &'a str,
    joints: Option<&'a [String]>,
    names: Option<Vec<String>>,
    kind: Option<Kind>,
    time: Vec<f64>,
    columns: Vec<Vec<f64>>,
    first_ns: i64,
    available: Vec<String>,
}

impl TopicReader<'_> {
    fn on_message(
        &mut self,
        channel: &records::Channel,
        log_time_ns: u64,
        data: &[u8],
    ) -> Result<(), BagError> {
        let topic = self.topic;
        if channel.topic != topic {
            if !self.available.contains(&channel.topic) {
                self.available.push(channel.topic.clone());
            }
            return Ok(());
        }
        let kind = match self.kind {
            Some(k) => k,
            None => {
                let k = Kind::of(&channel.schema, &channel.encoding).ok_or_else(|| {
                    BagError::Unsupported {
                        topic: topic.to_owned(),
                        schema: channel.schema.clone(),
                        encoding: channel.encoding.clone(),
                    }
                })?;
                *self.kind.insert(k)
            }
        };
        let index = self.time.len();
        let at = |kind| BagError::Message {
            topic: topic.to_owned(),
            index,
            log_time_ns,
            kind,
        };
        let sample = match kind {
            Kind::Joints => {
                let msg = JointState::decode(data).map_err(|e| at(e.into()))?;
                if self.names.is_none() {
                    self.names = Some(select_joints(topic, &msg, self.joints)?);
                }
                joint_sample(&msg, self.names.as_deref().unwrap_or_default()).map_err(at)?
            }
            Kind::Pose => {
                let msg = PoseStamped::decode(data).map_err(|e| at(e.into()))?;
                position_sample(msg.header.stamp_ns(), msg.header.nanosec, msg.position)
                    .map_err(at)?
            }
            Kind::Transform => {
                let msg = TransformStamped::decode(data).map_err(|e| at(e.into()))?;
                position_sample(msg.header.stamp_ns(), msg.header.nanosec, msg.translation)
                    .map_err(at)?
            }
        };
        if index == 0 {
            self.first_ns = sample.stamp_ns;
            self.columns = vec![Vec::new(); sample.values.len()];
        }
        let t = sample.stamp_ns.saturating_sub(self.first_ns) as f64 * 1e-9;
        if let Some(&previous) = self.time.last() {
            if t <= previous {
                return Err(at(MessageError::TimeNotIncreasing { previous, value: t }));
            }
        }
        self.time.push(t);
        for (column, value) in self.columns.iter_mut().zip(sample.values) {
            column.push(value);
        }
        Ok(())
    }

    fn finish(self) -> Result<Recording, BagError> {
        let Some(kind) = self.kind else {
            return Err(BagError::NoSuchTopic {
                topic: self.topic.to_owned(),
                available: self.available,
            });
        };
        let names = match kind {
            Kind::Joints => self.names.unwrap_or_default(),
            Kind::Pose | Kind::Transform => ["x", "y", "z"].map(str::to_owned).to_vec(),
        };
        Ok(Recording {
            time: self.time,
            channels: names
                .into_iter()
                .zip(self.columns)
                .map(|(name, values)| Series { name, values })
                .collect(),
        })
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::Header;
    use std::collections::BTreeMap;

    fn joint_state(ns: i64, names: &[&str], position: &[f64]) -> Vec<u8> {
        JointState {
            header: Header::at_ns(ns, ""),
            name: names.iter().map(|n| (*n).to_owned()).collect(),
            position: position.to_vec(),
            velocity: vec![],
            effort: vec![],
        }
        .encode()
    }

    /// An uncompressed bag with one JointState topic of these payloads.
    fn bag(payloads: &[Vec<u8>]) -> Vec<u8> {
        let options = mcap::WriteOptions::new().compression(None);
        let mut w = mcap::Writer::with_options(std::io::Cursor::new(Vec::new()), options).unwrap();
        let schema = ros::joint_state_schema();
        let s = w
            .add_schema(ros::JOINT_STATE, "ros2msg", schema.as_bytes())
            .unwrap();
        let c = w.add_channel(s, "/js", "cdr", &BTreeMap::new()).unwrap();
        for (i, data) in payloads.iter().enumerate() {
            let header = mcap::records::MessageHeader {
                channel_id: c,
                sequence: i as u32,
                log_time: i as u64 * 1000,
                publish_time: i as u64 * 1000,
            };
            w.write_to_known_channel(&header, data).unwrap();
        }
        w.finish().unwrap();
        w.into_inner().into_inner()
    }

    fn error_of(payloads: Vec<Vec<u8>>) -> (usize, MessageError) {
        match read_topic(&bag(&payloads), "/js", None).unwrap_err() {
            BagError::Message { index, kind, .. } => (index, kind),
            other => panic!("{other}"),
        }
    }

    fn good(i: i64) -> Vec<u8> {
        joint_state(i * 10_000_000, &["a", "b"], &[0.1, 0.2])
    }

    #[test]
    fn joints_may_be_reordered_between_messages() {
        let payloads = vec![good(0), joint_state(10_000_000, &["b", "a"], &[2.0, 1.0])];
        let rec = read_topic(&bag(&payloads), "/js", None).unwrap();
        assert_eq!(rec.channels[0].values, [0.1, 1.0]);
        assert_eq!(rec.channels[1].values, [0.2, 2.0]);
        assert_eq!(rec.time, [0.0, 0.01]);
    }

    #[test]
    fn malformed_messages_are_named_by_index() {
        let mut truncated = good(2);
        truncated.truncate(30);
        let (index, kind) = error_of(vec![good(0), good(1), truncated]);
        assert_eq!(index, 2);
        assert!(matches!(kind, MessageError::Cdr(_)), "{kind}");

        let short = joint_state(30_000_000, &["a", "b"], &[0.1]);
        let (index, kind) = error_of(vec![good(0), good(1), good(2), short]);
        assert_eq!(
            (index, kind),
            (
                3,
                MessageError::MissingPositions {
                    names: 2,
                    positions: 1
                }
            )
        );

        let missing = joint_state(10_000_000, &["a"], &[0.1]);
        let (index, kind) = error_of(vec![good(0), missing]);
        assert_eq!((index, kind), (1, MessageError::MissingJoint("b".into())));

        let nan = joint_state(10_000_000, &["a", "b"], &[0.1, f64::NAN]);
        let (index, kind) = error_of(vec![good(0), nan]);
        assert_eq!(index, 1);
        assert!(matches!(kind, MessageError::NotFinite { ref channel, .. } if channel == "b"));

        let (index, kind) = error_of(vec![good(0), good(1), good(1)]);
        assert_eq!(
            (index, kind),
            (
                2,
                MessageError::TimeNotIncreasing {
                    previous: 0.01,
                    value: 0.01
                }
            )
        );
    }

    #[test]
    fn the_error_says_where() {
        let err = read_topic(&bag(&[good(0), good(0)]), "/js", None).unwrap_err();
        assert_eq!(
            err.to_string(),
            "topic `/js`, message 1 (log time 1000 ns): header stamp 0 s does not increase after 0 s"
        );
    }

    #[test]
    fn other_types_are_refused_by_name() {
        let options = mcap::WriteOptions::new().compression(None);
        let mut w = mcap::Writer::with_options(std::io::Cursor::new(Vec::new()), options).unwrap();
        let s = w.add_schema("sensor_msgs/msg/Imu", "ros2msg", b"").unwrap();
        let c = w.add_channel(s, "/imu", "cdr", &BTreeMap::new()).unwrap();
        let header = mcap::records::MessageHeader {
            channel_id: c,
            sequence: 0,
            log_time: 0,
            publish_time: 0,
        };
        w.write_to_known_channel(&header, &[0, 1, 0, 0]).unwrap();
        w.finish().unwrap();
        let bytes = w.into_inner().into_inner();
        let err = read_topic(&bytes, "/imu", None).unwrap_err();
        assert!(
            matches!(err, BagError::Unsupported { ref schema, .. } if schema == "sensor_msgs/msg/Imu")
        );
        assert!(matches!(
            read_topic(b"not a bag", "/imu", None),
            Err(BagError::Mcap(_))
        ));
    }
}
