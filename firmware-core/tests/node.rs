//! The core node driven frame by frame, as a host and a robot would.

use firmware_core::limits::{JointLimits, LimitAction};
use firmware_core::node::{HostNode, NodeConfig};
use firmware_core::HostPolicy;
use protocol::framing::{segment, Progress, Reassembler, CLASSIC_MTU, FD_MTU};
use protocol::id::{can_id, parse_id, Kind};
use protocol::message::{ControllerState, FaultCode, Message, POLICY_CHUNK, SCHEMA_HASH};

type TestNode = HostNode<24576>;

const NODE: u8 = 2;

fn config(mtu: usize) -> NodeConfig<8> {
    NodeConfig {
        heartbeat_timeout: 10,
        heartbeat_period: 50,
        reassembly_timeout: 20,
        ..NodeConfig::new(NODE, mtu)
    }
}

fn frames_of(message: &Message<'_>, mtu: usize) -> Vec<(u16, Vec<u8>)> {
    let mut buf = [0u8; 256];
    let bytes = message.encode(&mut buf).unwrap();
    let id = can_id(message.kind(), NODE);
    let mut out = Vec::new();
    segment(bytes, mtu, |f| out.push((id, f.to_vec()))).unwrap();
    out
}

fn send(node: &mut TestNode, message: &Message<'_>, mtu: usize, now: u32) {
    for (id, data) in frames_of(message, mtu) {
        node.receive(id, &data, now);
    }
}

/// Every message the node sent since the last call, decoded.
fn drain(node: &mut TestNode) -> Vec<(Kind, Vec<u8>)> {
    let mut buffers: std::collections::HashMap<u16, Reassembler<512>> = Default::default();
    let mut out = Vec::new();
    while let Some(frame) = node.pop_frame() {
        let r = buffers.entry(frame.id).or_default();
        if let Ok(Progress::Complete(bytes)) = r.push(frame.data(), 0) {
            let (kind, node_id) = parse_id(frame.id).unwrap();
            assert_eq!(node_id, NODE);
            out.push((kind, bytes.to_vec()));
        }
    }
    out
}

fn upload(node: &mut TestNode, image: &[u8], id: u16, mtu: usize, corrupt: bool) -> FaultCode {
    let crc = protocol::crc::crc32(image) ^ u32::from(corrupt);
    send(
        node,
        &Message::PolicyBegin {
            upload: id,
            length: image.len() as u32,
            crc,
        },
        mtu,
        0,
    );
    for (i, chunk) in image.chunks(POLICY_CHUNK).enumerate() {
        let data = Message::PolicyData {
            upload: id,
            offset: (i * POLICY_CHUNK) as u32,
            bytes: chunk,
        };
        send(node, &data, mtu, 0);
    }
    send(node, &Message::PolicyCommit { upload: id }, mtu, 0);
    let result = drain(node)
        .into_iter()
        .find(|(k, _)| *k == Kind::PolicyResult)
        .expect("the core answers every upload");
    match Message::decode(Kind::PolicyResult, &result.1).unwrap() {
        Message::PolicyResult { upload, error } => {
            assert_eq!(upload, id);
            error
        }
        other => panic!("{other:?}"),
    }
}

fn image_of(params: &core_fixtures::FixtureParams) -> Vec<u8> {
    let mut buf = vec![0u8; 32768];
    let n = params.encode_image(&mut buf).unwrap();
    buf.truncate(n);
    buf
}

#[test]
fn handshake_reports_version_schema_and_capacity() {
    let mut node = TestNode::new(config(CLASSIC_MTU));
    send(
        &mut node,
        &Message::Hello {
            protocol: 1,
            schema: SCHEMA_HASH,
        },
        CLASSIC_MTU,
        0,
    );
    let out = drain(&mut node);
    assert_eq!(out.len(), 1);
    match Message::decode(Kind::HelloAck, &out[0].1).unwrap() {
        Message::HelloAck {
            protocol,
            schema,
            capacity,
            stored,
        } => {
            assert_eq!((protocol, schema), (1, SCHEMA_HASH));
            assert_eq!(capacity.kernels, 128);
            // A node without storage keeps nothing.
            assert_eq!(stored, None);
        }
        other => panic!("{other:?}"),
    }
    send(
        &mut node,
        &Message::Hello {
            protocol: 1,
            schema: 7,
        },
        CLASSIC_MTU,
        0,
    );
    assert!(drain(&mut node).iter().any(|(k, _)| *k == Kind::Fault));
}

#[test]
fn upload_arm_and_rollout_command_exactly_what_the_policy_computes() {
    for mtu in [CLASSIC_MTU, FD_MTU] {
        let params = core_fixtures::params(3, 12, 0, 0, 0.4);
        let mut node = TestNode::new(config(mtu));
        assert_eq!(
            upload(&mut node, &image_of(&params), 1, mtu, false),
            FaultCode::None
        );
        assert!(node.has_staged() && node.active_params().is_none());
        send(&mut node, &Message::Arm, mtu, 0);
        assert_eq!(node.state(), ControllerState::Armed);
        send(
            &mut node,
            &Message::StartRollout {
                rollout: 7,
                ticks: 200,
                seed: 0,
                sigma: 0.0,
            },
            mtu,
            0,
        );
        assert_eq!(node.state(), ControllerState::Running);
        let mut reference = HostPolicy::new(params.clone()).unwrap();
        for t in 0..200u32 {
            send(
                &mut node,
                &Message::HostHeartbeat { counter: t as u8 },
                mtu,
                t,
            );
            let tick = node.tick(t);
            assert!(tick.ran_policy);
            let expected = reference.tick(None);
            for k in 0..3 {
                assert_eq!(tick.command[k], expected.desired[k], "tick {t} dof {k}");
            }
            let sent = drain(&mut node);
            let command = sent
                .iter()
                .find(|(k, _)| *k == Kind::JointCommand)
                .expect("a command every tick");
            match Message::decode(Kind::JointCommand, &command.1).unwrap() {
                Message::JointCommand {
                    tick,
                    dofs,
                    position,
                    ..
                } => {
                    assert_eq!((tick, dofs), (t, 3));
                    assert_eq!(
                        position[1].to_bits(),
                        expected.desired[1].position.to_bits()
                    );
                }
                other => panic!("{other:?}"),
            }
            if t == 199 {
                assert!(sent.iter().any(|(k, _)| *k == Kind::RolloutReport));
            }
        }
        assert_eq!(node.state(), ControllerState::Armed);
        assert_eq!(node.stats().rollouts, 1);
    }
}

#[test]
fn a_rejected_upload_leaves_the_active_policy_untouched_and_says_why() {
    let a = core_fixtures::params(2, 10, 0, 0, 1.0);
    let mut b = core_fixtures::params(2, 10, 0, 0, 1.0);
    b.dofs[0].goal = 5.0;
    let mut node = TestNode::new(config(FD_MTU));
    assert_eq!(
        upload(&mut node, &image_of(&a), 1, FD_MTU, false),
        FaultCode::None
    );
    send(&mut node, &Message::Arm, FD_MTU, 0);
    assert_eq!(
        upload(&mut node, &image_of(&b), 2, FD_MTU, true),
        FaultCode::UploadCrc
    );
    let mut truncated = image_of(&b);
    truncated.truncate(truncated.len() - 8);
    assert_eq!(
        upload(&mut node, &truncated, 3, FD_MTU, false),
        FaultCode::UploadInvalid
    );
    let mut nan = b.clone();
    nan.dofs[1].weights[3] = f32::NAN;
    assert_eq!(
        upload(&mut node, &image_of(&nan), 4, FD_MTU, false),
        FaultCode::UploadInvalid
    );
    assert_eq!(node.state(), ControllerState::Armed, "back where it was");
    assert_eq!(node.active_params().unwrap().dofs[0].goal, a.dofs[0].goal);
    assert!(!node.has_staged());
    assert_eq!(node.stats().uploads_rejected, 3);
}

#[test]
fn a_policy_is_swapped_only_between_rollouts() {
    let a = core_fixtures::params(1, 10, 0, 0, 1.0);
    let mut node = TestNode::new(config(FD_MTU));
    upload(&mut node, &image_of(&a), 1, FD_MTU, false);
    send(&mut node, &Message::Arm, FD_MTU, 0);
    send(
        &mut node,
        &Message::StartRollout {
            rollout: 1,
            ticks: 50,
            seed: 0,
            sigma: 0.0,
        },
        FD_MTU,
        0,
    );
    send(
        &mut node,
        &Message::PolicyBegin {
            upload: 9,
            length: 10,
            crc: 0,
        },
        FD_MTU,
        0,
    );
    assert_eq!(
        node.state(),
        ControllerState::Running,
        "an upload cannot interrupt a rollout"
    );
    let out = drain(&mut node);
    assert!(out.iter().any(|(k, _)| *k == Kind::Fault));
}

#[test]
fn losing_the_host_heartbeat_holds_within_the_timeout() {
    let params = core_fixtures::params(2, 10, 0, 0, 1.0);
    let mut node = TestNode::new(config(FD_MTU));
    upload(&mut node, &image_of(&params), 1, FD_MTU, false);
    send(&mut node, &Message::Arm, FD_MTU, 0);
    send(
        &mut node,
        &Message::StartRollout {
            rollout: 1,
            ticks: 1000,
            seed: 0,
            sigma: 0.0,
        },
        FD_MTU,
        0,
    );
    for t in 0..30u32 {
        send(
            &mut node,
            &Message::HostHeartbeat { counter: t as u8 },
            FD_MTU,
            t,
        );
        node.tick(t);
    }
    node.tick(30);
    let mut held_at = None;
    for t in 31..60u32 {
        let tick = node.tick(t);
        if tick.state == ControllerState::Hold && held_at.is_none() {
            held_at = Some(t);
            assert!(tick
                .command
                .iter()
                .all(|d| d.velocity == 0.0 && d.acceleration == 0.0));
        }
    }
    // Last heartbeat at tick 29, timeout 10 ticks: hold at the first tick past it.
    assert_eq!(held_at, Some(40));
    assert!(drain(&mut node).iter().any(|(k, b)| *k == Kind::Fault
        && matches!(
            Message::decode(Kind::Fault, b),
            Ok(Message::Fault {
                code: FaultCode::HeartbeatLost,
                ..
            })
        )));
}

/// Joint commands as sent: tick, then (position, velocity, acceleration) per dof.
type Sent = Vec<(u32, Vec<[f32; 3]>)>;

/// The joint commands among `out`, decoded: (tick, position, velocity, acceleration) of dof 0..dofs.
fn commands(out: &[(Kind, Vec<u8>)]) -> Sent {
    out.iter()
        .filter(|(k, _)| *k == Kind::JointCommand)
        .map(
            |(_, b)| match Message::decode(Kind::JointCommand, b).unwrap() {
                Message::JointCommand {
                    tick,
                    dofs,
                    position,
                    velocity,
                    acceleration,
                    ..
                } => (
                    tick,
                    (0..usize::from(dofs))
                        .map(|k| [position[k], velocity[k], acceleration[k]])
                        .collect(),
                ),
                other => panic!("{other:?}"),
            },
        )
        .collect()
}

/// Runs the 2-dof test policy for 400 ticks with `limits`; `how` stops it
/// ("stop" at tick 100, "watchdog": no heartbeat after tick 99, "fault": a
/// limit). The commands sent, the index of the first one after the stop
/// began, and the node.
fn run_until_rest(
    params: &core_fixtures::FixtureParams,
    limits: [JointLimits; 8],
    action: LimitAction,
    how: &str,
) -> (Sent, Option<usize>, TestNode) {
    let mut cfg = config(FD_MTU);
    cfg.limits = limits;
    cfg.limit_action = action;
    let mut node = TestNode::new(cfg);
    upload(&mut node, &image_of(params), 1, FD_MTU, false);
    send(&mut node, &Message::Arm, FD_MTU, 0);
    let start = Message::StartRollout {
        rollout: 1,
        ticks: 500,
        seed: 0,
        sigma: 0.0,
    };
    send(&mut node, &start, FD_MTU, 0);
    let mut sent = Vec::new();
    let mut stopped_at = None;
    for t in 0..400u32 {
        if how != "watchdog" || t < 100 {
            let heartbeat = Message::HostHeartbeat { counter: t as u8 };
            send(&mut node, &heartbeat, FD_MTU, t);
        }
        if how == "stop" && t == 100 {
            send(&mut node, &Message::Stop, FD_MTU, t);
        }
        let tick = node.tick(t);
        if tick.state != ControllerState::Running && stopped_at.is_none() {
            stopped_at = Some(sent.len());
        }
        sent.extend(commands(&drain(&mut node)));
    }
    (sent, stopped_at, node)
}

/// Stop, the heartbeat watchdog and a limit fault all brake every joint to
/// rest within its limits, one command per tick, in the minimal time, then
/// the node goes quiet.
#[test]
fn issue_15_hold_stop_and_fault_brake_to_rest_within_the_limits() {
    let params = core_fixtures::params(2, 10, 0, 0, 1.0);
    let dt = params.constants.dt;
    // The unlimited movement's peak speed of dof 1, for a velocity limit
    // that the fault case exceeds half-way.
    let (free, _, _) = run_until_rest(
        &params,
        [JointLimits::UNLIMITED; 8],
        LimitAction::Clamp,
        "none",
    );
    let peak = free
        .iter()
        .map(|(_, j)| j[1][1].abs())
        .fold(0.0f32, f32::max);
    assert!(peak > 0.1, "{peak}");
    for how in ["stop", "watchdog", "fault"] {
        let mut limits = [JointLimits {
            min: -100.0,
            max: 100.0,
            max_velocity: 100.0,
            max_acceleration: 30.0,
        }; 8];
        let mut action = LimitAction::Clamp;
        if how == "fault" {
            // Faulting on the policy's own accelerations is not the point:
            // a bound it respects, and dof 1's speed halved.
            for l in &mut limits {
                l.max_acceleration = 1000.0;
            }
            limits[1].max_velocity = peak / 2.0;
            action = LimitAction::Fault;
        }
        let (sent, stopped_at, node) = run_until_rest(&params, limits, action, how);
        let stopped_at = stopped_at.expect(how);
        assert!(stopped_at > 10, "{how}: stopped at command {stopped_at}");
        assert_ne!(node.state(), ControllerState::Running, "{how}");
        assert!(!node.stopping(), "{how}: not at rest after 400 ticks");
        let last_running = &sent[stopped_at - 1].1;
        let braking = &sent[stopped_at..];
        let (_, rest) = braking.last().expect(how);
        assert!(
            rest.iter().all(|j| j[1] == 0.0 && j[2] == 0.0),
            "{how}: {rest:?}"
        );
        // Every step of the stop: within the limits, the velocity at most
        // one braking step from the one before, never a velocity step.
        let mut before = last_running.clone();
        for (tick, joints) in braking {
            for (k, (j, b)) in joints.iter().zip(&before).enumerate() {
                let l = &limits[k];
                assert!(j[0] >= l.min && j[0] <= l.max, "{how} tick {tick}");
                assert!(
                    j[1].abs() <= l.max_velocity && j[2].abs() <= l.max_acceleration,
                    "{how} tick {tick} dof {k}: {j:?}"
                );
                assert!(
                    (j[1] - b[1]).abs() <= l.max_acceleration * dt * 1.0001,
                    "{how} tick {tick} dof {k}: {b:?} → {j:?}"
                );
            }
            before = joints.clone();
        }
        // The minimal stop time of the fastest joint, ± 1 tick (the fault
        // tick itself sends the clamped command with the braking acceleration).
        let from = if how == "fault" {
            &braking[0].1
        } else {
            last_running
        };
        let fastest = (0..2)
            .map(|k| {
                firmware_core::stopping::minimal_ticks(from[k][1], limits[k].max_acceleration, dt)
            })
            .max()
            .unwrap();
        let took = braking.len() as u64 - u64::from(how == "fault");
        assert!(
            took.abs_diff(fastest) <= 1,
            "{how}: {took} ticks, minimal {fastest}"
        );
        assert!(braking.windows(2).all(|w| w[1].0 == w[0].0 + 1), "{how}");
        if how != "fault" {
            assert!(
                braking.len() > 5,
                "{how}: a real deceleration, {} ticks",
                braking.len()
            );
        }
    }
}

#[test]
fn limits_clamp_or_fault_as_configured() {
    let params = core_fixtures::params(1, 10, 0, 0, 1.0);
    for action in [LimitAction::Clamp, LimitAction::Fault] {
        let mut cfg = config(FD_MTU);
        cfg.limits[0] = JointLimits {
            min: -10.0,
            max: 10.0,
            max_velocity: 0.05,
            max_acceleration: 1e6,
        };
        cfg.limit_action = action;
        let mut node = TestNode::new(cfg);
        upload(&mut node, &image_of(&params), 1, FD_MTU, false);
        send(&mut node, &Message::Arm, FD_MTU, 0);
        send(
            &mut node,
            &Message::StartRollout {
                rollout: 1,
                ticks: 300,
                seed: 0,
                sigma: 0.0,
            },
            FD_MTU,
            0,
        );
        let mut worst = 0.0f32;
        for t in 0..300u32 {
            send(
                &mut node,
                &Message::HostHeartbeat { counter: t as u8 },
                FD_MTU,
                t,
            );
            let tick = node.tick(t);
            worst = worst.max(tick.command[0].velocity.abs());
        }
        assert!(worst <= 0.05, "{action:?}: {worst}");
        match action {
            LimitAction::Clamp => {
                assert!(node.stats().clamps > 0 && node.state() == ControllerState::Armed)
            }
            LimitAction::Fault => assert_eq!(node.state(), ControllerState::Fault),
        }
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(2_000))]
    #[test]
    fn no_frames_make_the_node_panic_or_command_a_non_finite_value(
        frames in proptest::collection::vec((0u16..0x800, proptest::collection::vec(proptest::num::u8::ANY, 0..65)), 0..40)
    ) {
        let params = core_fixtures::params(2, 10, 3, 3, 1.0);
        let mut node = TestNode::new(config(FD_MTU));
        upload(&mut node, &image_of(&params), 1, FD_MTU, false);
        send(&mut node, &Message::Arm, FD_MTU, 0);
        send(&mut node, &Message::StartRollout { rollout: 1, ticks: 1000, seed: 3, sigma: 1.0 }, FD_MTU, 0);
        for (t, (id, data)) in frames.iter().enumerate() {
            // Also aim some frames at this node's identifiers.
            let id = if t % 2 == 0 { (id & 0x7F0) | u16::from(NODE) } else { *id };
            node.receive(id, data, t as u32);
            let tick = node.tick(t as u32);
            for d in &tick.command {
                proptest::prop_assert!(d.position.is_finite() && d.velocity.is_finite() && d.acceleration.is_finite());
            }
            while node.pop_frame().is_some() {}
        }
    }
}

/// Every frame the node queued, in order, raw.
fn raw_frames(node: &mut TestNode) -> Vec<(u16, Vec<u8>)> {
    let mut out = Vec::new();
    while let Some(frame) = node.pop_frame() {
        out.push((frame.id, frame.data().to_vec()));
    }
    out
}

/// `Node::idle` encodes the next heartbeat tick's messages ahead; whatever
/// changes between it and that tick (a Stop, the watchdog's hold, new
/// timing figures, a fault), the node sends exactly the frames of a node
/// never given idle time, tick by tick.
#[test]
fn idle_time_work_ahead_changes_no_frame() {
    for mtu in [CLASSIC_MTU, FD_MTU] {
        let params = core_fixtures::params(2, 10, 0, 0, 1.0);
        let image = image_of(&params);
        let cfg = NodeConfig {
            heartbeat_period: 4,
            ..config(mtu)
        };
        let mut plain = TestNode::new(cfg);
        let mut ahead = TestNode::new(cfg);
        let mut ticks_ahead_used = 0;
        for node in [&mut plain, &mut ahead] {
            upload(node, &image, 1, mtu, false);
        }
        for t in 0..80u32 {
            let mut script: Vec<Message<'_>> = Vec::new();
            // Heartbeats until tick 30 (the watchdog then holds at 41),
            // again from 50; a rollout from tick 1 and again from 52.
            if !(30..50).contains(&t) {
                script.push(Message::HostHeartbeat { counter: t as u8 });
            }
            if t == 1 || t == 51 {
                script.push(Message::Arm);
            }
            if t == 2 || t == 52 {
                script.push(Message::StartRollout {
                    rollout: t,
                    ticks: 1000,
                    seed: 0,
                    sigma: 0.0,
                });
            }
            // A Stop on a heartbeat tick, after the idle time before it.
            if t == 64 {
                script.push(Message::Stop);
            }
            // Arm while running: a fault on a heartbeat tick.
            if t == 20 {
                script.push(Message::Arm);
            }
            for node in [&mut plain, &mut ahead] {
                if t == 12 || t == 70 {
                    node.set_timing(firmware_core::node::TimingReport {
                        min_us: 1990 + t,
                        mean_us: 2000,
                        max_us: 2100 + t,
                        p99_us: 2050,
                        overruns: t / 10,
                    });
                }
                for m in &script {
                    send(node, m, mtu, t);
                }
            }
            let a = plain.tick(t);
            let b = ahead.tick(t);
            assert_eq!(a, b, "tick {t}");
            let (sent, sent_ahead) = (raw_frames(&mut plain), raw_frames(&mut ahead));
            assert_eq!(sent, sent_ahead, "mtu {mtu} tick {t}");
            if t % 4 == 0 && !sent.is_empty() {
                ticks_ahead_used += 1;
            }
            ahead.idle(t);
        }
        assert!(ticks_ahead_used > 10);
        assert_eq!(plain.stats(), ahead.stats());
    }
}
