//! ROS 2 bags in MCAP: the topics of a file, one topic read into a
//! [`Recording`](crate::Recording), and reproductions written as messages.
//!
//! Supported topic types (schema encoding `ros2msg`, message encoding
//! `cdr`): `sensor_msgs/msg/JointState` (a channel per joint, picked by
//! name in every message, since publishers may reorder them),
//! `geometry_msgs/msg/PoseStamped` and `geometry_msgs/msg/TransformStamped`
//! (channels `x`, `y`, `z` of the position). Times come from the message
//! headers, not from the bag's receive times, and start at zero.
//!
//! Errors name the topic and the message's index among that topic's
//! messages (from 0, in file order) with its log time.

mod error;
mod read;
mod records;
pub mod write;

pub use error::{BagError, MessageError};
pub use read::{read_topic, topics, TopicInfo};
