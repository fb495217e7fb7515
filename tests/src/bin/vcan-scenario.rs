//! The SocketCAN scenario, run as root inside a throw-away Linux VM that has
//! the `vcan` module (see `scripts/vcan-vm.sh`): the trainer's link and a
//! core node, each on its own socket of a real vcan interface, upload a
//! policy and run a rollout, with classic CAN frames and with CAN FD frames.
//! The core's commands, read back by the trainer off the bus, must be the
//! policy's own, bit for bit.

use std::process::ExitCode;

use embedded_can::nb::Can;
use firmware_core::limits::{JointLimits, LimitAction};
use firmware_core::node::{Node, NodeConfig};
use firmware_core::{default_constants, HostParams, HostPolicy, PolicyShape};
use host_trainer::link::Link;
use host_trainer::socketcan_port::SocketCanPort;
use protocol::can::CanFrame;
use protocol::id::Kind;
use protocol::message::{ControllerState, Message};

type Core = Node<8, 128, 32, 6, 8192>;

fn policy() -> HostParams {
    let shape = PolicyShape { dofs: 3, kernels: 12, coupling_kernels: 0, ext_dims: 0 };
    let mut p = HostParams::zeroed(shape, default_constants(0.5));
    let mut n = 0u32;
    p.visit_mut(|_, v| {
        n += 1;
        *v = ((n * 37) % 101) as f32 / 10.0 - 5.0;
    });
    p
}

fn pump(node: &mut Core, port: &mut SocketCanPort, now: &mut u32) {
    // vcan delivers synchronously; a short wait covers scheduling.
    std::thread::sleep(std::time::Duration::from_micros(200));
    while let Ok(frame) = port.receive() {
        node.receive(frame.raw_id(), embedded_can::Frame::data(&frame), *now);
    }
    node.tick(*now);
    while let Some(out) = node.pop_frame() {
        if let Some(frame) = CanFrame::standard(out.id, out.data()) {
            let _ = nb::block!(port.transmit(&frame));
        }
    }
    *now += 1;
}

fn scenario(iface: &str, mtu: usize) -> Result<(), String> {
    let open = |what: &str| SocketCanPort::open(iface).map_err(|e| format!("cannot open {iface} for the {what}: {e}"));
    let mut link = Link::new(open("trainer")?, mtu);
    let mut core_port = open("core")?;
    let config = NodeConfig {
        node: 1,
        mtu,
        heartbeat_timeout: 50,
        heartbeat_period: 100,
        reassembly_timeout: 50,
        observation_timeout: 10,
        limits: [JointLimits::UNLIMITED; 8],
        limit_action: LimitAction::Clamp,
    };
    let mut node = Box::new(Core::new(config));
    let params = policy();
    let mut image = vec![0u8; 4096];
    let n = params.encode_image(&mut image).map_err(|e| e.to_string())?;
    let mut now = 0u32;
    let mut upload = 0u16;
    let outcome = link
        .upload(1, &image[..n], &mut upload, 3, 50, || pump(&mut node, &mut core_port, &mut now))
        .map_err(|e| format!("upload: {e}"))?;
    if node.staged_params() != Some(&params) {
        return Err("the staged policy differs from the uploaded one".into());
    }
    let ticks = 300u32;
    link.send(1, &Message::Arm).map_err(|e| e.to_string())?;
    link.send(1, &Message::StartRollout { rollout: 1, ticks, seed: 0, sigma: 0.0 }).map_err(|e| e.to_string())?;
    let mut reference = HostPolicy::new(params.clone()).map_err(|e| e.to_string())?;
    let (mut commands, mut report) = (0u32, None);
    for t in 0..ticks + 20 {
        link.send(1, &Message::HostHeartbeat { counter: t as u8 }).map_err(|e| e.to_string())?;
        pump(&mut node, &mut core_port, &mut now);
        std::thread::sleep(std::time::Duration::from_micros(200));
        for r in link.poll() {
            match Message::decode(r.kind, &r.bytes) {
                Ok(Message::JointCommand { tick, position, velocity, acceleration, .. }) => {
                    let expected = reference.tick(None);
                    for k in 0..3 {
                        let d = expected.desired[k];
                        if position[k].to_bits() != d.position.to_bits()
                            || velocity[k].to_bits() != d.velocity.to_bits()
                            || acceleration[k].to_bits() != d.acceleration.to_bits()
                        {
                            return Err(format!("tick {tick} joint {k}: the command differs from the policy's"));
                        }
                    }
                    if tick != commands {
                        return Err(format!("command {tick} arrived where {commands} was expected"));
                    }
                    commands += 1;
                }
                Ok(Message::RolloutReport { ticks, .. }) => report = Some(ticks),
                _ => {}
            }
            let _ = r.kind == Kind::Status;
        }
        if report.is_some() {
            break;
        }
    }
    if report != Some(ticks) || commands != ticks {
        return Err(format!("rollout: {commands} of {ticks} commands, report {report:?}"));
    }
    if node.state() != ControllerState::Armed {
        return Err(format!("the core ended in {:?}, not Armed", node.state()));
    }
    println!(
        "vcan scenario on {iface}, {}-byte frames: upload in {} attempt(s), {ticks} commands bit-identical, report received",
        mtu, outcome.attempts
    );
    Ok(())
}

fn main() -> ExitCode {
    let iface = std::env::args().nth(1).unwrap_or_else(|| "vcan0".to_string());
    for mtu in [protocol::framing::CLASSIC_MTU, protocol::framing::FD_MTU] {
        if let Err(e) = scenario(&iface, mtu) {
            eprintln!("vcan scenario FAILED ({mtu}-byte frames): {e}");
            return ExitCode::FAILURE;
        }
    }
    println!("vcan scenario: all passed");
    ExitCode::SUCCESS
}
