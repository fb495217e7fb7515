//! What can be wrong with a bag or one of its messages.

use crate::cdr::CdrError;

/// A problem in one message of the topic being read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MessageError {
    /// The CDR payload cannot be decoded as the topic's type.
    #[error("malformed CDR: {0}")]
    Cdr(#[from] CdrError),
    /// The header stamp has 10⁹ nanoseconds or more.
    #[error("invalid header stamp: {nanosec} nanoseconds")]
    InvalidStamp {
        /// The stamp's nanoseconds field.
        nanosec: u32,
    },
    /// The header stamp is not after the previous message's.
    #[error("header stamp {value} s does not increase after {previous} s")]
    TimeNotIncreasing {
        /// Seconds of the previous message, from the first.
        previous: f64,
        /// Seconds of this message, from the first.
        value: f64,
    },
    /// A selected joint is not in this message.
    #[error("joint `{0}` is missing")]
    MissingJoint(String),
    /// A joint name appears twice.
    #[error("joint `{0}` appears twice")]
    DuplicateJoint(String),
    /// There are fewer positions than names.
    #[error("{names} joint names but {positions} positions")]
    MissingPositions {
        /// Names in the message.
        names: usize,
        /// Positions in the message.
        positions: usize,
    },
    /// A value is NaN or infinite.
    #[error("`{channel}` is {value}")]
    NotFinite {
        /// The channel.
        channel: String,
        /// The value.
        value: f64,
    },
}

/// A problem reading a bag.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BagError {
    /// The file's MCAP structure is broken (records, chunks, compression).
    #[error("not a readable MCAP file: {0}")]
    Mcap(#[from] mcap::McapError),
    /// A schema, channel, message or chunk record is malformed.
    #[error("malformed MCAP record: {what}")]
    Record {
        /// What is wrong.
        what: &'static str,
    },
    /// No message of the file is on the topic.
    #[error("no messages on topic `{topic}`; the file has: {}", list(available))]
    NoSuchTopic {
        /// The topic asked for.
        topic: String,
        /// Topics that have messages.
        available: Vec<String>,
    },
    /// The topic's type or encoding is not one this crate reads.
    #[error(
        "topic `{topic}` carries `{schema}` encoded as `{encoding}`; supported are \
         sensor_msgs/msg/JointState, geometry_msgs/msg/PoseStamped and \
         geometry_msgs/msg/TransformStamped in `cdr`"
    )]
    Unsupported {
        /// The topic.
        topic: String,
        /// Its schema name (empty without a schema).
        schema: String,
        /// Its message encoding.
        encoding: String,
    },
    /// Joints asked for are not in the topic's first message.
    #[error(
        "topic `{topic}` has no joint(s) {}; its joints are {}",
        list(missing),
        list(available)
    )]
    UnknownJoints {
        /// The topic.
        topic: String,
        /// Joints asked for but absent.
        missing: Vec<String>,
        /// Joints of the first message.
        available: Vec<String>,
    },
    /// A message is malformed.
    #[error("topic `{topic}`, message {index} (log time {log_time_ns} ns): {kind}")]
    Message {
        /// The topic.
        topic: String,
        /// The message's index on the topic, from 0, in file order.
        index: usize,
        /// The message's log time in the bag.
        log_time_ns: u64,
        /// What is wrong.
        kind: MessageError,
    },
}

fn list(names: &[String]) -> String {
    if names.is_empty() {
        return "(none)".to_owned();
    }
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}
