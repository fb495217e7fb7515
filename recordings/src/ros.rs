//! The ROS 2 messages this crate reads and writes, with their `ros2msg`
//! schemas as rosbag2 stores them (the type's definition, then each nested
//! type after a line of `=`), so that Foxglove and the official decoders
//! can read what [`crate::bag::write`] produces.

use crate::cdr::{CdrError, Reader, Writer};

/// `builtin_interfaces/Time` plus the frame: a `std_msgs/Header`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Header {
    /// Seconds of the stamp.
    pub sec: i32,
    /// Nanoseconds of the stamp (below 10⁹ in a valid stamp).
    pub nanosec: u32,
    /// The coordinate frame.
    pub frame_id: String,
}

impl Header {
    fn read(r: &mut Reader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            sec: r.i32()?,
            nanosec: r.u32()?,
            frame_id: r.string()?,
        })
    }

    fn write(&self, w: &mut Writer) {
        w.i32(self.sec);
        w.u32(self.nanosec);
        w.string(&self.frame_id);
    }

    /// The stamp in nanoseconds, if it is a valid stamp.
    pub fn stamp_ns(&self) -> Option<i64> {
        (self.nanosec < 1_000_000_000)
            .then(|| i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec))
    }

    /// A header stamped `ns` nanoseconds after the epoch (`ns` within `i32` seconds).
    pub fn at_ns(ns: i64, frame_id: &str) -> Self {
        Self {
            sec: i32::try_from(ns.div_euclid(1_000_000_000)).unwrap_or(i32::MAX),
            nanosec: ns.rem_euclid(1_000_000_000) as u32,
            frame_id: frame_id.to_owned(),
        }
    }
}

/// `sensor_msgs/msg/JointState`.
#[derive(Debug, Clone, PartialEq)]
pub struct JointState {
    /// Stamp and frame.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions (rad or m), empty or one per name.
    pub position: Vec<f64>,
    /// Velocities, empty or one per name.
    pub velocity: Vec<f64>,
    /// Efforts, empty or one per name.
    pub effort: Vec<f64>,
}

/// The schema name of [`JointState`].
pub const JOINT_STATE: &str = "sensor_msgs/msg/JointState";
/// The schema name of [`PoseStamped`].
pub const POSE_STAMPED: &str = "geometry_msgs/msg/PoseStamped";
/// The schema name of [`TransformStamped`].
pub const TRANSFORM_STAMPED: &str = "geometry_msgs/msg/TransformStamped";

const SEPARATOR: &str =
    "================================================================================\n";
const HEADER_DEF: &str = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n";
const TIME_DEF: &str = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";

/// The `ros2msg` schema of [`JointState`].
pub fn joint_state_schema() -> String {
    format!(
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n\
         {SEPARATOR}{HEADER_DEF}{SEPARATOR}{TIME_DEF}"
    )
}

/// The `ros2msg` schema of [`PoseStamped`].
pub fn pose_stamped_schema() -> String {
    format!(
        "std_msgs/Header header\ngeometry_msgs/Pose pose\n\
         {SEPARATOR}{HEADER_DEF}{SEPARATOR}{TIME_DEF}\
         {SEPARATOR}MSG: geometry_msgs/Pose\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n\
         {SEPARATOR}MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n\
         {SEPARATOR}MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
    )
}

impl JointState {
    /// Decodes a CDR message.
    pub fn decode(data: &[u8]) -> Result<Self, CdrError> {
        let mut r = Reader::new(data)?;
        Ok(Self {
            header: Header::read(&mut r)?,
            name: r.strings()?,
            position: r.f64s()?,
            velocity: r.f64s()?,
            effort: r.f64s()?,
        })
    }

    /// Encodes as a little-endian CDR message.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = Writer::new();
        self.header.write(&mut w);
        w.strings(&self.name);
        w.f64s(&self.position);
        w.f64s(&self.velocity);
        w.f64s(&self.effort);
        w.finish()
    }
}

/// `geometry_msgs/msg/PoseStamped`: a stamped position and orientation.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseStamped {
    /// Stamp and frame.
    pub header: Header,
    /// `pose.position` x, y, z.
    pub position: [f64; 3],
    /// `pose.orientation` x, y, z, w.
    pub orientation: [f64; 4],
}

fn read_f64s<const N: usize>(r: &mut Reader<'_>) -> Result<[f64; N], CdrError> {
    let mut out = [0.0; N];
    for v in &mut out {
        *v = r.f64()?;
    }
    Ok(out)
}

impl PoseStamped {
    /// Decodes a CDR message.
    pub fn decode(data: &[u8]) -> Result<Self, CdrError> {
        let mut r = Reader::new(data)?;
        Ok(Self {
            header: Header::read(&mut r)?,
            position: read_f64s(&mut r)?,
            orientation: read_f64s(&mut r)?,
        })
    }

    /// Encodes as a little-endian CDR message.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = Writer::new();
        self.header.write(&mut w);
        for &v in self.position.iter().chain(&self.orientation) {
            w.f64(v);
        }
        w.finish()
    }
}

/// `geometry_msgs/msg/TransformStamped`: a stamped transform to a child frame.
#[derive(Debug, Clone, PartialEq)]
pub struct TransformStamped {
    /// Stamp and parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// `transform.translation` x, y, z.
    pub translation: [f64; 3],
    /// `transform.rotation` x, y, z, w.
    pub rotation: [f64; 4],
}

impl TransformStamped {
    /// Decodes a CDR message.
    pub fn decode(data: &[u8]) -> Result<Self, CdrError> {
        let mut r = Reader::new(data)?;
        Ok(Self {
            header: Header::read(&mut r)?,
            child_frame_id: r.string()?,
            translation: read_f64s(&mut r)?,
            rotation: read_f64s(&mut r)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_state_round_trips() {
        let msg = JointState {
            header: Header::at_ns(1_500_000_001, "base"),
            name: vec!["j1".into(), "j2".into()],
            position: vec![0.5, -1.25],
            velocity: vec![],
            effort: vec![],
        };
        assert_eq!(msg.header.sec, 1);
        assert_eq!(msg.header.nanosec, 500_000_001);
        assert_eq!(JointState::decode(&msg.encode()).unwrap(), msg);
    }

    #[test]
    fn pose_stamped_round_trips_with_exact_layout() {
        let msg = PoseStamped {
            header: Header::at_ns(0, ""),
            position: [1.0, 2.0, 3.0],
            orientation: [0.0, 0.0, 0.0, 1.0],
        };
        let bytes = msg.encode();
        // header 4 + stamp 8 + empty frame (len 1 + NUL) 5 = 17, padded to 20
        // (offset 16 after the header), then 7 doubles.
        assert_eq!(bytes.len(), 20 + 7 * 8);
        assert_eq!(PoseStamped::decode(&bytes).unwrap(), msg);
    }
}
