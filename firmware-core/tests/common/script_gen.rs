//! Writes the benchmark rollout's frame script (host only: it allocates).
//!
//! What a trainer and a camera would put on the bus, built from the protocol
//! crate's own messages and segmentation: the handshake, the segmented upload
//! of the 7-DOF coupled benchmark policy's image, `Arm`, `StartRollout` for
//! 1,500 ticks, the perturbed observations of the golden-hash rollout one per
//! tick, and host heartbeats every 10 ticks (the node's watchdog allows 50).

use protocol::framing::segment;
use protocol::id::can_id;
use protocol::message::{Message, POLICY_CHUNK, SCHEMA_HASH};
use protocol::PROTOCOL_VERSION;

use crate::common::frame_script::{BenchPolicy, MAGIC, MTU, NODE};

/// Ticks of the scripted rollout: 3 s at 500 Hz.
pub const ROLLOUT_TICKS: u32 = 1500;
/// Ticks between host heartbeats.
pub const HEARTBEAT_EVERY: u32 = 10;
/// Ticks the node runs after the rollout's last one, to send its report.
pub const TAIL: u32 = 5;

/// Frames with their delivery ticks, in order.
#[derive(Debug, Default)]
struct Frames(Vec<(u32, u16, Vec<u8>)>);

impl Frames {
    fn send(&mut self, tick: u32, message: &Message<'_>) {
        let mut buf = [0u8; 256];
        let bytes = message
            .encode(&mut buf)
            .expect("every scripted message fits 256 bytes");
        let id = can_id(message.kind(), NODE);
        segment(bytes, MTU, |data| self.0.push((tick, id, data.to_vec())))
            .expect("the classic MTU is valid");
    }
}

/// The benchmark policy's image (policy wire format).
pub fn bench_image() -> Vec<u8> {
    let params = crate::common::params_in::<7, 32, 16, 3>(7, 31, 13, 3, 1.5);
    let mut image = vec![0u8; crate::common::frame_script::IMAGE];
    let n = params
        .encode_image(&mut image)
        .expect("the image fits its capacity");
    image.truncate(n);
    image
}

/// The whole script file.
pub fn generate() -> Vec<u8> {
    let image = bench_image();
    let chunks: Vec<&[u8]> = image.chunks(POLICY_CHUNK).collect();
    // Tick 0 the handshake, tick 1 the upload begins, one data chunk a tick.
    let begin = 1;
    let commit = begin + 1 + chunks.len() as u32;
    let arm = commit + 1;
    let start = arm + 1;
    let total = start + ROLLOUT_TICKS + TAIL;

    // The observations are the golden rollout's: perturbed around the
    // expected state of a reference policy that is fed the same ones.
    let mut reference = BenchPolicy::new(crate::common::params_in(7, 31, 13, 3, 1.5))
        .expect("the benchmark policy is valid");
    let mut frames = Frames::default();
    for t in 0..total {
        if t % HEARTBEAT_EVERY == 0 {
            let counter = (t / HEARTBEAT_EVERY) as u8;
            frames.send(t, &Message::HostHeartbeat { counter });
        }
        if t == 0 {
            frames.send(
                t,
                &Message::Hello {
                    protocol: PROTOCOL_VERSION,
                    schema: SCHEMA_HASH,
                },
            );
        } else if t == begin {
            frames.send(
                t,
                &Message::PolicyBegin {
                    upload: 1,
                    length: image.len() as u32,
                    crc: protocol::crc::crc32(&image),
                },
            );
        } else if t > begin && t < commit {
            let i = (t - begin - 1) as usize;
            frames.send(
                t,
                &Message::PolicyData {
                    upload: 1,
                    offset: (i * POLICY_CHUNK) as u32,
                    bytes: chunks[i],
                },
            );
        } else if t == commit {
            frames.send(t, &Message::PolicyCommit { upload: 1 });
        } else if t == arm {
            frames.send(t, &Message::Arm);
        } else if t == start {
            frames.send(
                t,
                &Message::StartRollout {
                    rollout: 1,
                    ticks: ROLLOUT_TICKS,
                    seed: 0,
                    sigma: 0.0,
                },
            );
        }
        if (start..start + ROLLOUT_TICKS).contains(&t) {
            let i = t - start;
            let o = crate::common::perturbed(&reference, i);
            reference.tick(Some(&o));
            frames.send(
                t,
                &Message::Observation {
                    counter: i as u8,
                    position: o.position,
                    velocity: o.velocity,
                },
            );
        }
    }

    let mut out = Vec::new();
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&total.to_le_bytes());
    for (tick, id, data) in frames.0 {
        out.extend_from_slice(&tick.to_le_bytes());
        out.extend_from_slice(&id.to_le_bytes());
        out.push(data.len() as u8);
        out.extend_from_slice(&data);
    }
    out
}
