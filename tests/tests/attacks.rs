//! Attacks on authenticated control (issue 15): a rogue node on the
//! in-memory bus tries each attack while the real trainer runs its session
//! (handshake, upload of a coupled policy, arm, a 300-tick rollout with a
//! heartbeat and a camera observation every tick, the report), and the table
//! says how many tries the rogue made (messages; frames for the replay, the
//! flood and the stale resends, which send raw frames), how many its receiver accepted, and
//! whether the real session still completed with the commands of a run
//! without the rogue, bit for bit.
//!
//! `cargo test --release -p scenarios --test attacks -- --nocapture` prints
//! the table.
//!
//! *Accepted* is counted where the message lands. At the core, each frame
//! the rogue sent is told apart by the bus port it came from
//! ([`BusPort::receive_from`]), and a message counts as accepted if the
//! core's authentication took it (its `accepted` count rose while the frame
//! was handled). At the trainer, forged verdicts accepted are the trainer's
//! accepted verdicts beyond those of the same run without the rogue (every
//! run is deterministic, so that baseline is exact). The core of each run
//! boots with its own entropy and the trainer's hello freshness is above
//! the recorded run's, as after a restart of either.

use can_ports::bus::{BusPort, FaultModel, VirtualBus};
use embedded_can::nb::Can;
use firmware_core::node::{KeySet, NodeConfig, Security};
use firmware_core::{default_constants, HostParams, PolicyShape};
use host_trainer::can::{HostKeys, Link, SimCore, UploadPolicy};
use protocol::alive::AliveCounter;
use protocol::can::{standard_id, CanFrame};
use protocol::framing::{segment, FD_MTU};
use protocol::id::{can_id, parse_id, Kind};
use protocol::message::{FaultCode, Message, POLICY_CHUNK, SCHEMA_HASH};
use protocol::secoc::{Key, Role, Sender, SECURED_PROTOCOL_VERSION};
use rand::{Rng, SeedableRng};
use sim_harness::robot::SensorAuth;

/// The node's keys: host, core, camera, robot.
const KEYS: [Key; 4] = [[0x11; 16], [0x22; 16], [0x33; 16], [0x44; 16]];
/// The rogue's own key: it knows none of the node's.
const ROGUE_KEY: Key = [0x66; 16];
const NODE: u8 = 1;
const TICKS: u32 = 300;
/// Ticks after the rollout's last one, for the report to arrive.
const TAIL: u32 = 10;
/// The recorded session is replayed this many ticks late: from when the
/// real trainer has its own session.
const REPLAY_DELAY: u32 = 3;
/// Stale frames are the trainer's and camera's own, resent this much later.
const STALE_DELAY: u32 = 5;
/// The flood lasts from tick 0 to this one, through the handshake and the upload.
const FLOOD_UNTIL: u32 = 60;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Attack {
    None,
    Upload,
    ArmStart,
    Replay,
    ForgeVerdicts,
    Observations,
    Flood,
    Stale,
}

impl Attack {
    const ALL: [Attack; 7] = [
        Attack::Upload,
        Attack::ArmStart,
        Attack::Replay,
        Attack::ForgeVerdicts,
        Attack::Observations,
        Attack::Flood,
        Attack::Stale,
    ];

    fn name(self) -> &'static str {
        match self {
            Attack::None => "none",
            Attack::Upload => "upload its own policy",
            Attack::ArmStart => "Arm and StartRollout",
            Attack::Replay => "replay a recorded session",
            Attack::ForgeVerdicts => "forge PolicyResult/RolloutReport",
            Attack::Observations => "forged camera observations",
            Attack::Flood => "flood first frames",
            Attack::Stale => "stale freshness values",
        }
    }
}

fn policy(seed: u64) -> HostParams {
    let shape = PolicyShape {
        dofs: 2,
        kernels: 10,
        coupling_kernels: 4,
        ext_dims: 3,
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut p = HostParams::zeroed(shape, default_constants(0.6));
    p.visit_mut(|_, v| *v = rng.gen_range(-2.0..2.0));
    p
}

fn image(p: &HostParams) -> Vec<u8> {
    host_trainer::policy::image_of(p).unwrap()
}

/// The rogue node: a port, its own key, and what it heard.
struct Rogue {
    port: BusPort,
    /// Secures with the rogue's key in the session it read off the bus.
    sender: Sender,
    session: Option<u32>,
    rng: rand_chacha::ChaCha8Rng,
    heard: Vec<(u32, CanFrame)>,
    replay: Vec<(u32, CanFrame)>,
    tries: u32,
}

impl Rogue {
    /// Sends `message` on `kind`'s identifier in one of three forms by
    /// `form`: plain (no trailer), secured with the rogue's key in the
    /// current session, or with a random trailer.
    fn send(&mut self, message: &Message<'_>, form: u32) {
        let mut buf = [0u8; 256];
        let payload = message.encode(&mut buf).unwrap().to_vec();
        let kind = message.kind();
        let id = can_id(kind, NODE);
        // The rogue reads the session off the bus (it is not secret).
        if let Some(s) = self.session {
            self.sender.join(s);
        }
        let mut out = [0u8; 300];
        let bytes: Vec<u8> = match form % 3 {
            0 => payload,
            1 => match self.sender.seal(kind, id, &payload, &mut out) {
                Ok(b) => b.to_vec(),
                Err(_) => payload,
            },
            _ => {
                let mut b = payload;
                let n = if kind == Kind::Hello { 16 } else { 10 };
                b.extend((0..n).map(|_| self.rng.gen::<u8>()));
                b
            }
        };
        self.frames(id, &bytes);
        self.tries += 1;
    }

    fn frames(&mut self, id: u16, bytes: &[u8]) {
        let port = &mut self.port;
        segment(bytes, FD_MTU, |f| {
            let _ = port.transmit(&CanFrame::standard(id, f).unwrap());
        })
        .unwrap();
    }

    fn raw(&mut self, frame: &CanFrame) {
        let _ = self.port.transmit(frame);
        self.tries += 1;
    }
}

struct World {
    bus: VirtualBus,
    core_port: BusPort,
    node: Box<SimCore>,
    camera_port: BusPort,
    camera: SensorAuth,
    camera_counter: AliveCounter,
    camera_on: bool,
    rogue: Rogue,
    attack: Attack,
    tap: BusPort,
    recording: Vec<(u32, CanFrame)>,
    commands: Vec<[u32; 6]>,
    rogue_accepted: u32,
    now: u32,
}

impl World {
    fn new(attack: Attack, entropy: u64, replay: Vec<(u32, CanFrame)>) -> Self {
        let bus = VirtualBus::new(FaultModel::default(), 15);
        let core_port = bus.port();
        let camera_port = bus.port();
        let tap = bus.port();
        let rogue_port = bus.port();
        let config = NodeConfig {
            heartbeat_timeout: 25,
            heartbeat_period: 250,
            reassembly_timeout: 25,
            ..NodeConfig::new(NODE, FD_MTU)
        };
        let security = Security::Secured {
            keys: Some(KeySet(KEYS)),
            entropy,
        };
        World {
            core_port,
            node: Box::new(SimCore::with_security(config, security)),
            camera_port,
            camera: SensorAuth::new(&KEYS[2], &KEYS[3], NODE, FD_MTU),
            camera_counter: AliveCounter::default(),
            camera_on: false,
            rogue: Rogue {
                port: rogue_port,
                sender: Sender::new(Role::Camera, &ROGUE_KEY, FD_MTU),
                session: None,
                rng: rand_chacha::ChaCha8Rng::seed_from_u64(entropy ^ 0xBAD),
                heard: Vec::new(),
                replay,
                tries: 0,
            },
            attack,
            tap,
            recording: Vec::new(),
            commands: Vec::new(),
            rogue_accepted: 0,
            now: 0,
            bus,
        }
    }

    fn camera_sample(&mut self) {
        let t = self.now as f32 * 0.002;
        let message = Message::Observation {
            counter: self.camera_counter.advance(),
            position: [0.01 * t, -0.02 * t, 0.005],
            velocity: [0.01, -0.02, 0.0],
        };
        let mut buf = [0u8; 64];
        let payload = message.encode(&mut buf).unwrap();
        let id = can_id(Kind::Observation, NODE);
        let mut out = [0u8; 96];
        if let Some(bytes) = self.camera.seal(Kind::Observation, id, payload, &mut out) {
            let port = &mut self.camera_port;
            segment(bytes, FD_MTU, |f| {
                let _ = port.transmit(&CanFrame::standard(id, f).unwrap());
            })
            .unwrap();
        }
    }

    fn rogue_acts(&mut self) {
        let t = self.now;
        let r = &mut self.rogue;
        match self.attack {
            Attack::None => {}
            Attack::Upload if t % 20 == 0 => {
                let form = t / 20;
                let image = image(&policy(99));
                let crc = protocol::crc::crc32(&image);
                let upload = 500 + form as u16;
                r.send(
                    &Message::PolicyBegin {
                        upload,
                        length: image.len() as u32,
                        crc,
                    },
                    form,
                );
                for (i, chunk) in image.chunks(POLICY_CHUNK).enumerate() {
                    r.send(
                        &Message::PolicyData {
                            upload,
                            offset: (i * POLICY_CHUNK) as u32,
                            bytes: chunk,
                        },
                        form,
                    );
                }
                r.send(&Message::PolicyCommit { upload }, form);
            }
            Attack::ArmStart if t % 5 == 0 => {
                r.send(&Message::Arm, t / 5);
                r.send(
                    &Message::StartRollout {
                        rollout: 99,
                        ticks: 5000,
                        seed: 1,
                        sigma: 5.0,
                    },
                    t / 5,
                );
            }
            Attack::ForgeVerdicts => {
                r.send(
                    &Message::PolicyResult {
                        upload: 1 + (t % 3) as u16,
                        error: FaultCode::UploadCrc,
                    },
                    t,
                );
                r.send(
                    &Message::RolloutReport {
                        rollout: 1,
                        ticks: TICKS,
                        faults: 999,
                        overruns: 0,
                    },
                    t,
                );
                r.send(
                    &Message::HelloAck {
                        protocol: SECURED_PROTOCOL_VERSION,
                        schema: SCHEMA_HASH,
                        capacity: protocol::policy::PolicyShape {
                            dofs: 1,
                            kernels: 1,
                            coupling_kernels: 0,
                            ext_dims: 0,
                        },
                        stored: None,
                    },
                    t,
                );
            }
            Attack::Observations => {
                r.send(
                    &Message::Observation {
                        counter: t as u8,
                        position: [5.0, -5.0, 5.0],
                        velocity: [50.0, 50.0, -50.0],
                    },
                    t,
                );
            }
            Attack::Flood if t < FLOOD_UNTIL => {
                // First frames announcing long messages, never finished, on
                // every identifier the core and the trainer reassemble.
                for kind in firmware_core::node::LISTENS.into_iter().chain([
                    Kind::HelloAck,
                    Kind::PolicyResult,
                    Kind::RolloutReport,
                ]) {
                    for _ in 0..2 {
                        let mut data = [0u8; 64];
                        data[0] = 0x40;
                        data[1..3].copy_from_slice(&90u16.to_le_bytes());
                        r.rng.fill(&mut data[3..]);
                        r.raw(&CanFrame::standard(can_id(kind, NODE), &data).unwrap());
                    }
                }
            }
            Attack::Stale => {
                let due: Vec<CanFrame> = r
                    .heard
                    .iter()
                    .filter(|(at, _)| at + STALE_DELAY == t)
                    .map(|(_, f)| *f)
                    .collect();
                for f in due {
                    r.raw(&f);
                }
            }
            Attack::Replay => {
                let due: Vec<CanFrame> = r
                    .replay
                    .iter()
                    .filter(|(at, _)| at + REPLAY_DELAY == t)
                    .map(|(_, f)| *f)
                    .collect();
                for f in due {
                    r.raw(&f);
                }
            }
            _ => {}
        }
    }

    /// One control tick of everything but the trainer.
    fn step(&mut self) {
        if self.camera_on {
            self.camera_sample();
        }
        self.rogue_acts();
        self.bus.advance();
        let rogue = self.rogue.port.index();
        while let Some((from, frame)) = self.core_port.receive_from() {
            let before = self.node.auth_stats().accepted;
            self.node
                .receive(frame.raw_id(), embedded_can::Frame::data(&frame), self.now);
            if from == rogue && self.node.auth_stats().accepted > before {
                self.rogue_accepted += 1;
            }
        }
        let tick = self.node.tick(self.now);
        if tick.ran_policy {
            let mut c = [0u32; 6];
            for (k, d) in tick.command.iter().take(2).enumerate() {
                c[3 * k] = d.position.to_bits();
                c[3 * k + 1] = d.velocity.to_bits();
                c[3 * k + 2] = d.acceleration.to_bits();
            }
            self.commands.push(c);
        }
        while let Some(out) = self.node.pop_frame() {
            let _ = self
                .core_port
                .transmit(&CanFrame::standard(out.id, out.data()).unwrap());
        }
        self.bus.advance();
        while let Some((from, frame)) = self.tap.receive_from() {
            if from != rogue {
                self.recording.push((self.now, frame));
            }
        }
        while let Ok(frame) = self.camera_port.receive() {
            self.camera.watch(&frame);
        }
        while let Some((from, frame)) = self.rogue.port.receive_from() {
            if standard_id(&frame) == Some(can_id(Kind::HelloAck, NODE)) {
                // A single FD frame: header byte, then the message.
                let data = embedded_can::Frame::data(&frame);
                let profile = protocol::secoc::Profile::FD;
                if let Some((s, _, _)) = data
                    .get(1..1 + usize::from(data[0] & 0x3F).saturating_sub(4))
                    .and_then(|m| protocol::secoc::hello_ack_fields(m, &profile))
                {
                    self.rogue.session = Some(s);
                }
            }
            // What the trainer and the camera send is what a stale attack resends.
            let from_host_or_camera = standard_id(&frame)
                .and_then(parse_id)
                .and_then(|(k, _)| protocol::secoc::sender(k))
                .is_some_and(|r| matches!(r, Role::Host | Role::Camera));
            if from != rogue && from_host_or_camera {
                self.rogue.heard.push((self.now, frame));
            }
        }
        self.now += 1;
    }
}

/// What one run of the real session gave.
#[derive(Debug)]
struct Run {
    completed: bool,
    upload_attempts: u32,
    commands: Vec<[u32; 6]>,
    tries: u32,
    core_accepted: u32,
    trainer_accepted: u64,
    trainer_rejected: u64,
    core_refused: u32,
    recording: Vec<(u32, CanFrame)>,
}

fn run(attack: Attack, entropy: u64, hello_start: u64, replay: Vec<(u32, CanFrame)>) -> Run {
    let mut world = World::new(attack, entropy, replay);
    let port = world.bus.port();
    let keys = HostKeys {
        host: KEYS[0],
        core: KEYS[1],
    };
    let mut link = Link::secured(port, FD_MTU, &keys, hello_start);
    let hello = link.handshake(NODE, 200, || world.step()).unwrap();
    assert!(
        matches!(hello, Some(a) if a.protocol == SECURED_PROTOCOL_VERSION && a.schema == SCHEMA_HASH),
        "{attack:?}: handshake {hello:?}"
    );
    let image = image(&policy(7));
    let mut upload = 0u16;
    let policy = UploadPolicy {
        attempts: 20,
        wait: 50,
    };
    let uploaded = link.upload(NODE, &image, &mut upload, policy, || world.step());
    let upload_attempts = uploaded.as_ref().map_or(0, |o| o.attempts);
    world.camera_on = true;
    link.arm_and_start(NODE, 1, TICKS, 0, 0.0).unwrap();
    let mut report = None;
    let mut counter = 0u8;
    for _ in 0..TICKS + TAIL {
        counter = counter.wrapping_add(1);
        link.send(NODE, &Message::HostHeartbeat { counter })
            .unwrap();
        world.step();
        for r in link.poll() {
            if let Ok(Message::RolloutReport { rollout, ticks, .. }) =
                Message::decode(r.kind, &r.bytes)
            {
                report = Some((rollout, ticks));
            }
        }
        link.tick();
    }
    world.camera_on = false;
    let auth = link.auth().unwrap();
    let core = world.node.auth_stats();
    Run {
        completed: uploaded.is_ok()
            && report == Some((1, TICKS))
            && world.node.stats().rollouts == 1,
        upload_attempts,
        commands: world.commands,
        tries: world.rogue.tries,
        core_accepted: world.rogue_accepted,
        trainer_accepted: auth.accepted,
        trainer_rejected: auth.rejected,
        core_refused: core.bad_mac + core.stale + core.no_session + core.truncated,
        recording: world.recording,
    }
}

#[test]
fn a_rogue_node_gets_nothing_accepted_and_the_real_session_completes() {
    // A valid session recorded on an earlier boot of the core, by an
    // earlier run of the trainer: the replay attack's material.
    let recorded = run(Attack::None, 1, 1_000, Vec::new());
    assert!(recorded.completed);
    let clean = run(Attack::None, 2, 5_000, Vec::new());
    assert!(clean.completed && clean.upload_attempts == 1);
    assert_eq!(clean.commands.len(), TICKS as usize);
    assert_eq!(
        clean.commands, recorded.commands,
        "the same rollout either boot"
    );

    println!(
        "| attack | tries | accepted | refused at the core | verdicts dropped by the trainer | real session completed | commands as without the rogue |"
    );
    println!("|---|---|---|---|---|---|---|");
    for attack in Attack::ALL {
        let replay = if attack == Attack::Replay {
            recorded.recording.clone()
        } else {
            Vec::new()
        };
        let r = run(attack, 2, 5_000, replay);
        let trainer_accepted = r.trainer_accepted.saturating_sub(clean.trainer_accepted);
        let accepted = u64::from(r.core_accepted) + trainer_accepted;
        let same = r.commands == clean.commands;
        println!(
            "| {} | {} | {} | {} | {} | {} (upload attempts {}) | {} |",
            attack.name(),
            r.tries,
            accepted,
            r.core_refused,
            r.trainer_rejected,
            if r.completed { "yes" } else { "no" },
            r.upload_attempts,
            if same { "bit for bit" } else { "no" }
        );
        assert!(r.tries > 0, "{attack:?}: the rogue tried");
        assert_eq!(accepted, 0, "{attack:?}: {r:?}");
        assert!(r.completed, "{attack:?}: the real session completed");
        assert!(same, "{attack:?}: the rogue changed no command");
    }
}

#[test]
fn a_core_without_a_key_refuses_commands_and_says_so_but_obeys_stop() {
    let bus = VirtualBus::new(FaultModel::default(), 1);
    let mut host = bus.port();
    let mut core_port = bus.port();
    let mut node = Box::new(SimCore::with_security(
        NodeConfig::new(NODE, FD_MTU),
        Security::Secured {
            keys: None,
            entropy: 3,
        },
    ));
    let keys = HostKeys {
        host: KEYS[0],
        core: KEYS[1],
    };
    let mut link = Link::secured(bus.port(), FD_MTU, &keys, 1);
    let mut faults = Vec::new();
    let mut pump = |node: &mut SimCore, now: u32| {
        bus.advance();
        while let Ok(f) = core_port.receive() {
            node.receive(f.raw_id(), embedded_can::Frame::data(&f), now);
        }
        node.tick(now);
        while let Some(out) = node.pop_frame() {
            let _ = core_port.transmit(&CanFrame::standard(out.id, out.data()).unwrap());
        }
        bus.advance();
    };
    let mut now = 0;
    let answer = link
        .handshake(NODE, 60, || {
            pump(&mut node, now);
            now += 1;
        })
        .unwrap();
    assert_eq!(answer, None, "no HelloAck without a key");
    while let Ok(f) = host.receive() {
        if standard_id(&f) == Some(can_id(Kind::Fault, NODE)) {
            faults.push(f);
        }
    }
    assert!(!faults.is_empty(), "the core says why it refuses");
    let stats = node.auth_stats();
    assert!(stats.no_key >= 1 && stats.accepted == 0, "{stats:?}");
    // A bare Stop is still obeyed (and counted).
    let mut plain = Link::new(host, FD_MTU);
    plain.send(NODE, &Message::Stop).unwrap();
    pump(&mut node, now);
    assert_eq!(node.auth_stats().unauthenticated_stops, 1);
}
