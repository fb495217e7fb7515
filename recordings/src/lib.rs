//! The files labs record, read into time stamps and named channels, and
//! reproductions written back for the tools that play those files.
//!
//! - [`bag`]: ROS 2 bags in MCAP (rosbag2's default storage):
//!   `sensor_msgs/msg/JointState`, `geometry_msgs/msg/PoseStamped` and
//!   `geometry_msgs/msg/TransformStamped` topics, CDR-encoded, timed by their
//!   message headers; [`bag::write`] writes joint states or poses that
//!   Foxglove and RViz play back.
//! - [`c3d`]: motion capture in C3D (VICON and others): the mean of named
//!   markers, with short dropouts interpolated and reported.
//! - [`cdr`]: the OMG CDR encoding of ROS 2 messages, both directions;
//!   [`ros`]: the few message types above and their schemas.
//!
//! The crate knows nothing of motor primitives: a reader yields a
//! [`Recording`] whose times start at zero, and the trainer turns it into a
//! demonstration.
//!
//! **Contract.** No byte string makes a reader panic, loop without end or
//! allocate beyond a small multiple of the file's size: every length read
//! from a file is checked against the bytes that remain before anything is
//! allocated (a release-mode property test mutates valid files a million
//! times, `tests/fuzz.rs`). Every problem is a typed error that names its
//! place: the topic and message index, or the frame and marker.

pub mod bag;
pub mod c3d;
pub mod cdr;
mod recording;
pub mod ros;

pub use recording::{Recording, Series};
