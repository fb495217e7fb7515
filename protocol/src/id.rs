//! CAN identifiers: one per message kind and direction, lower for more urgent.
//!
//! Standard 11-bit identifiers: `id = kind << 4 | node`, so that the kind's
//! code alone decides bus arbitration (lower wins) and up to 16 cores share a
//! bus. The codes are append-only; a new kind takes a free code in its band.

/// A 4-bit node number.
pub type Node = u8;

/// What a frame carries, and so its priority.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum Kind {
    /// Core → host: a fault (highest priority).
    Fault = 0x01,
    /// Host → core: stop now.
    Stop = 0x02,
    /// Core → robot: desired joint state of this tick.
    JointCommand = 0x10,
    /// Robot → core: measured joint state.
    JointState = 0x11,
    /// Vision → core: the perceived external object.
    Observation = 0x12,
    /// Host → core: heartbeat.
    HostHeartbeat = 0x20,
    /// Core → host: heartbeat.
    CoreHeartbeat = 0x21,
    /// Host → core: arm the controller.
    Arm = 0x30,
    /// Host → core: start a rollout.
    StartRollout = 0x31,
    /// Core → host: controller status.
    Status = 0x40,
    /// Core → host: a finished rollout's report.
    RolloutReport = 0x41,
    /// Core → host: control-period statistics.
    Timing = 0x42,
    /// Host → core: policy upload (begin, data, commit).
    PolicyUpload = 0x50,
    /// Core → host: the verdict on an upload.
    PolicyResult = 0x51,
    /// Host → core: version handshake.
    Hello = 0x60,
    /// Core → host: version handshake answer.
    HelloAck = 0x61,
}

impl Kind {
    /// Every kind, most urgent first.
    pub const ALL: [Kind; 16] = [
        Kind::Fault,
        Kind::Stop,
        Kind::JointCommand,
        Kind::JointState,
        Kind::Observation,
        Kind::HostHeartbeat,
        Kind::CoreHeartbeat,
        Kind::Arm,
        Kind::StartRollout,
        Kind::Status,
        Kind::RolloutReport,
        Kind::Timing,
        Kind::PolicyUpload,
        Kind::PolicyResult,
        Kind::Hello,
        Kind::HelloAck,
    ];

    /// The kind with code `code`.
    pub fn from_code(code: u8) -> Option<Self> {
        Self::ALL.into_iter().find(|k| *k as u8 == code)
    }
}

/// The identifier of `kind` for `node` (0–15; higher bits are ignored).
pub const fn can_id(kind: Kind, node: Node) -> u16 {
    ((kind as u16) << 4) | (node as u16 & 0x0F)
}

/// Kind and node of an 11-bit identifier, if the kind is known.
pub fn parse_id(id: u16) -> Option<(Kind, Node)> {
    if id > 0x7FF {
        return None;
    }
    Some((Kind::from_code((id >> 4) as u8)?, (id & 0x0F) as u8))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_fit_11_bits_order_by_urgency_and_round_trip() {
        let mut previous = 0;
        for kind in Kind::ALL {
            for node in 0..16 {
                let id = can_id(kind, node);
                assert!(id <= 0x7FF);
                assert_eq!(parse_id(id), Some((kind, node)));
            }
            assert!(
                can_id(kind, 15) > previous,
                "{kind:?} sorts after the more urgent kinds"
            );
            previous = can_id(kind, 15);
        }
        assert_eq!(can_id(Kind::Fault, 3), 0x013);
        assert_eq!(can_id(Kind::HelloAck, 0), 0x610);
        assert_eq!(parse_id(0x7F0), None);
        assert_eq!(parse_id(0x800), None);
    }
}
