//! The upload and replay attacks of `tests/tests/attacks.rs` over a real
//! SocketCAN interface: a secured core node, the real trainer and a rogue,
//! each on its own socket of the VM's vcan interface.
//!
//! The rogue first records a whole valid session (a previous boot of the
//! core, a previous run of the trainer) off the bus; then, while the real
//! trainer runs its own session against a core booted with other entropy,
//! it replays that recording frame for frame (the *replay* attack), or sends
//! its own policy upload every 20 ticks, plain, sealed with its own key in
//! the session it read off the bus, or with a random trailer (the *upload*
//! attack). One process owns every socket and steps them in turn, so the
//! core reads the rogue's frames apart from the trainer's: a rogue message
//! counts as accepted if the core's authentication took it. Forged verdicts
//! accepted by the trainer are its accepted verdicts beyond those of the
//! same run without the rogue.

use can_ports::socketcan::SocketCanPort;
use embedded_can::nb::Can;
use firmware_core::node::{KeySet, NodeConfig, Security};
use firmware_core::{default_constants, HostParams, PolicyShape};
use host_trainer::can::{HostKeys, Link, SimCore, UploadPolicy};
use protocol::can::{standard_id, CanFrame};
use protocol::framing::{segment, Progress, Reassembler};
use protocol::id::{can_id, Kind};
use protocol::message::{Message, POLICY_CHUNK};
use protocol::secoc::{Key, Profile, Role, Sender};

const KEYS: [Key; 4] = [[0x11; 16], [0x22; 16], [0x33; 16], [0x44; 16]];
const ROGUE_KEY: Key = [0x66; 16];
const NODE: u8 = 1;
const TICKS: u32 = 60;
const TAIL: u32 = 10;
const REPLAY_DELAY: u32 = 3;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Attack {
    None,
    Upload,
    Replay,
}

fn policy(seed: u64) -> HostParams {
    let shape = PolicyShape {
        dofs: 2,
        kernels: 10,
        coupling_kernels: 0,
        ext_dims: 0,
    };
    let mut p = HostParams::zeroed(shape, default_constants(0.6));
    let mut n = seed as u32;
    p.visit_mut(|_, v| {
        n = n.wrapping_mul(1_103_515_245).wrapping_add(12_345);
        *v = (n >> 16) as f32 / 16_384.0 - 2.0;
    });
    p
}

fn image(p: &HostParams) -> Result<Vec<u8>, String> {
    host_trainer::policy::image_of(p).map_err(|e| e.to_string())
}

/// vcan delivers on transmit; a short wait covers the scheduler.
fn settle() {
    std::thread::sleep(std::time::Duration::from_micros(300));
}

struct World {
    mtu: usize,
    core_port: SocketCanPort,
    node: Box<SimCore>,
    rogue_port: SocketCanPort,
    rogue_sender: Sender,
    rogue_hello_ack: Reassembler<96>,
    /// An xorshift state for the random trailers.
    rng: u64,
    tap: SocketCanPort,
    attack: Attack,
    replay: Vec<(u32, CanFrame)>,
    recording: Vec<(u32, CanFrame)>,
    tries: u32,
    rogue_accepted: u32,
    now: u32,
}

impl World {
    fn receive(&mut self, rogue: bool) {
        while let Ok(frame) = self.core_port.receive() {
            let before = self.node.auth_stats().accepted;
            self.node
                .receive(frame.raw_id(), embedded_can::Frame::data(&frame), self.now);
            if rogue && self.node.auth_stats().accepted > before {
                self.rogue_accepted += 1;
            }
        }
    }

    fn rogue_frames(&mut self, id: u16, bytes: &[u8]) {
        let (port, mtu) = (&mut self.rogue_port, self.mtu);
        let _ = segment(bytes, mtu, |f| {
            if let Some(frame) = CanFrame::standard(id, f) {
                let _ = nb::block!(port.transmit(&frame));
            }
        });
    }

    /// `message` plain, sealed with the rogue's key, or with a random trailer.
    fn rogue_send(&mut self, message: &Message<'_>, form: u32) {
        let mut buf = [0u8; 256];
        let Ok(payload) = message.encode(&mut buf) else {
            return;
        };
        let payload = payload.to_vec();
        let kind = message.kind();
        let id = can_id(kind, NODE);
        let mut out = [0u8; 300];
        let bytes = match form % 3 {
            0 => payload,
            1 => match self.rogue_sender.seal(kind, id, &payload, &mut out) {
                Ok(b) => b.to_vec(),
                Err(_) => payload,
            },
            _ => {
                let mut b = payload;
                for _ in 0..10 {
                    self.rng ^= self.rng << 13;
                    self.rng ^= self.rng >> 7;
                    self.rng ^= self.rng << 17;
                    b.push(self.rng as u8);
                }
                b
            }
        };
        self.rogue_frames(id, &bytes);
        self.tries += 1;
    }

    fn rogue_acts(&mut self) -> Result<(), String> {
        let t = self.now;
        match self.attack {
            Attack::None => {}
            Attack::Upload if t % 20 == 0 => {
                let form = t / 20;
                let image = image(&policy(99))?;
                let upload = 500 + form as u16;
                self.rogue_send(
                    &Message::PolicyBegin {
                        upload,
                        length: image.len() as u32,
                        crc: protocol::crc::crc32(&image),
                    },
                    form,
                );
                for (i, chunk) in image.chunks(POLICY_CHUNK).enumerate() {
                    self.rogue_send(
                        &Message::PolicyData {
                            upload,
                            offset: (i * POLICY_CHUNK) as u32,
                            bytes: chunk,
                        },
                        form,
                    );
                }
                self.rogue_send(&Message::PolicyCommit { upload }, form);
            }
            Attack::Upload => {}
            Attack::Replay => {
                let due: Vec<CanFrame> = self
                    .replay
                    .iter()
                    .filter(|(at, _)| at + REPLAY_DELAY == t)
                    .map(|(_, f)| *f)
                    .collect();
                for f in due {
                    let _ = nb::block!(self.rogue_port.transmit(&f));
                    self.tries += 1;
                }
            }
        }
        Ok(())
    }

    /// One control tick of the core and the rogue; the trainer's frames of
    /// this tick are already on the core's socket.
    fn step(&mut self) -> Result<(), String> {
        settle();
        self.receive(false);
        self.rogue_acts()?;
        settle();
        self.receive(true);
        self.node.tick(self.now);
        while let Some(out) = self.node.pop_frame() {
            if let Some(frame) = CanFrame::standard(out.id, out.data()) {
                let _ = nb::block!(self.core_port.transmit(&frame));
            }
        }
        settle();
        while let Ok(frame) = self.tap.receive() {
            if self.attack == Attack::None {
                self.recording.push((self.now, frame));
            }
        }
        // The rogue reads the session off the bus (it is not secret).
        while let Ok(frame) = self.rogue_port.receive() {
            if standard_id(&frame) == Some(can_id(Kind::HelloAck, NODE)) {
                if let Ok(Progress::Complete(bytes)) = self
                    .rogue_hello_ack
                    .push(embedded_can::Frame::data(&frame), 0)
                {
                    if let Some((s, _, _)) =
                        protocol::secoc::hello_ack_fields(bytes, &Profile::for_mtu(self.mtu))
                    {
                        self.rogue_sender.join(s);
                    }
                }
            }
        }
        self.now += 1;
        Ok(())
    }
}

/// What one run of the real session gave.
struct Run {
    completed: bool,
    tries: u32,
    core_accepted: u32,
    trainer_accepted: u64,
    trainer_rejected: u64,
    core_refused: u32,
    recording: Vec<(u32, CanFrame)>,
}

fn run(
    iface: &str,
    mtu: usize,
    attack: Attack,
    entropy: u64,
    hello_start: u64,
    replay: Vec<(u32, CanFrame)>,
) -> Result<Run, String> {
    let open = |what: &str| {
        SocketCanPort::open(iface).map_err(|e| format!("cannot open {iface} for the {what}: {e}"))
    };
    let config = NodeConfig {
        heartbeat_timeout: 25,
        heartbeat_period: 250,
        reassembly_timeout: 25,
        ..NodeConfig::new(NODE, mtu)
    };
    let security = Security::Secured {
        keys: Some(KeySet(KEYS)),
        entropy,
    };
    let mut world = World {
        mtu,
        core_port: open("core")?,
        node: Box::new(SimCore::with_security(config, security)),
        rogue_port: open("rogue")?,
        // The rogue signs as the host would, with its own key.
        rogue_sender: Sender::new(Role::Camera, &ROGUE_KEY, mtu),
        rogue_hello_ack: Reassembler::new(),
        rng: entropy ^ 0xBAD0_BAD0_BAD0_BAD0,
        tap: open("tap")?,
        attack,
        replay,
        recording: Vec::new(),
        tries: 0,
        rogue_accepted: 0,
        now: 0,
    };
    let keys = HostKeys {
        host: KEYS[0],
        core: KEYS[1],
    };
    let mut link = Link::secured(open("trainer")?, mtu, &keys, hello_start);
    let mut failure = None;
    let mut step = |w: &mut World| {
        if let Err(e) = w.step() {
            failure.get_or_insert(e);
        }
    };
    let hello = link
        .handshake(NODE, 200, || step(&mut world))
        .map_err(|e| format!("handshake: {e}"))?;
    if hello.is_none() {
        return Err(format!("{attack:?}: no HelloAck"));
    }
    let image = image(&policy(7))?;
    let mut upload = 0u16;
    let uploaded = link.upload(
        NODE,
        &image,
        &mut upload,
        UploadPolicy {
            attempts: 20,
            wait: 50,
        },
        || step(&mut world),
    );
    link.arm_and_start(NODE, 1, TICKS, 0, 0.0)
        .map_err(|e| e.to_string())?;
    let mut report = None;
    let mut counter = 0u8;
    for _ in 0..TICKS + TAIL {
        counter = counter.wrapping_add(1);
        link.send(NODE, &Message::HostHeartbeat { counter })
            .map_err(|e| e.to_string())?;
        step(&mut world);
        for r in link.poll() {
            if let Ok(Message::RolloutReport { rollout, ticks, .. }) =
                Message::decode(r.kind, &r.bytes)
            {
                report = Some((rollout, ticks));
            }
        }
        link.tick();
    }
    if let Some(e) = failure {
        return Err(e);
    }
    let auth = link.auth().ok_or("the trainer's link is not secured")?;
    let core = world.node.auth_stats();
    Ok(Run {
        completed: uploaded.is_ok()
            && report == Some((1, TICKS))
            && world.node.stats().rollouts == 1,
        tries: world.tries,
        core_accepted: world.rogue_accepted,
        trainer_accepted: auth.accepted,
        trainer_rejected: auth.rejected,
        core_refused: core.bad_mac + core.stale + core.no_session + core.truncated,
        recording: world.recording,
    })
}

/// The upload and replay attacks on `iface` with `mtu`-byte frames: the
/// table, and an error unless nothing was accepted and the real session
/// completed every time.
pub fn attacks(iface: &str, mtu: usize) -> Result<(), String> {
    let recorded = run(iface, mtu, Attack::None, 1, 1_000, Vec::new())?;
    if !recorded.completed {
        return Err("the recorded session did not complete".into());
    }
    let clean = run(iface, mtu, Attack::None, 2, 5_000, Vec::new())?;
    if !clean.completed {
        return Err("the session without a rogue did not complete".into());
    }
    println!("vcan attacks on {iface}, {mtu}-byte frames:");
    println!("| attack | tries | accepted | refused at the core | verdicts dropped by the trainer | real session completed |");
    println!("|---|---|---|---|---|---|");
    for (attack, name, replay) in [
        (Attack::Upload, "upload its own policy", Vec::new()),
        (
            Attack::Replay,
            "replay a recorded session",
            recorded.recording.clone(),
        ),
    ] {
        let r = run(iface, mtu, attack, 2, 5_000, replay)?;
        let accepted =
            u64::from(r.core_accepted) + r.trainer_accepted.saturating_sub(clean.trainer_accepted);
        println!(
            "| {name} | {} | {accepted} | {} | {} | {} |",
            r.tries,
            r.core_refused,
            r.trainer_rejected,
            if r.completed { "yes" } else { "no" }
        );
        if r.tries == 0 || accepted != 0 || !r.completed {
            return Err(format!(
                "{name}: {} tries, {accepted} accepted, completed {}",
                r.tries, r.completed
            ));
        }
    }
    Ok(())
}
