//! The SocketCAN scenario, run as root inside a throw-away Linux VM that has
//! the `vcan` module (see `scripts/vcan-vm.sh`): the trainer's link and a
//! core node, each on its own socket of a real vcan interface, upload a
//! policy and run a rollout, with classic CAN frames and with CAN FD frames.
//! The core's commands, read back by the trainer off the bus, must be the
//! policy's own, bit for bit. A secured core then meets a rogue on its own
//! socket that uploads its own policy and replays a recorded session
//! ([`attacks`]): nothing may be accepted, and the real session completes.

use std::process::ExitCode;

/// The upload and replay attacks over SocketCAN.
#[path = "../vcan_attacks.rs"]
mod attacks;

use can_ports::socketcan::SocketCanPort;
use embedded_can::nb::Can;
use firmware_core::node::{HostNode, Node, NodeConfig};
use firmware_core::{default_constants, HostParams, HostPolicy, PolicyShape};
use host_trainer::can::{Link, UploadPolicy};
use protocol::can::CanFrame;
use protocol::id::Kind;
use protocol::message::{ControllerState, Message};

type Core = HostNode<8192>;

fn policy() -> HostParams {
    let shape = PolicyShape {
        dofs: 3,
        kernels: 12,
        coupling_kernels: 0,
        ext_dims: 0,
    };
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
    let open = |what: &str| {
        SocketCanPort::open(iface).map_err(|e| format!("cannot open {iface} for the {what}: {e}"))
    };
    let mut link = Link::new(open("trainer")?, mtu);
    let mut core_port = open("core")?;
    let config = NodeConfig::new(1, mtu);
    let mut node = Box::new(Core::new(config));
    let params = policy();
    let mut image = vec![0u8; 4096];
    let n = params.encode_image(&mut image).map_err(|e| e.to_string())?;
    let mut now = 0u32;
    let mut upload = 0u16;
    let outcome = link
        .upload(
            1,
            &image[..n],
            &mut upload,
            UploadPolicy {
                attempts: 3,
                wait: 50,
            },
            || pump(&mut node, &mut core_port, &mut now),
        )
        .map_err(|e| format!("upload: {e}"))?;
    if node.staged_params() != Some(&params) {
        return Err("the staged policy differs from the uploaded one".into());
    }
    let ticks = 300u32;
    link.arm_and_start(1, 1, ticks, 0, 0.0)
        .map_err(|e| e.to_string())?;
    let mut reference = HostPolicy::new(params.clone()).map_err(|e| e.to_string())?;
    let (mut commands, mut report) = (0u32, None);
    for t in 0..ticks + 20 {
        link.send(1, &Message::HostHeartbeat { counter: t as u8 })
            .map_err(|e| e.to_string())?;
        pump(&mut node, &mut core_port, &mut now);
        std::thread::sleep(std::time::Duration::from_micros(200));
        for r in link.poll() {
            match Message::decode(r.kind, &r.bytes) {
                Ok(Message::JointCommand {
                    tick,
                    position,
                    velocity,
                    acceleration,
                    ..
                }) => {
                    let expected = reference.tick(None);
                    for k in 0..3 {
                        let d = expected.desired[k];
                        if position[k].to_bits() != d.position.to_bits()
                            || velocity[k].to_bits() != d.velocity.to_bits()
                            || acceleration[k].to_bits() != d.acceleration.to_bits()
                        {
                            return Err(format!(
                                "tick {tick} joint {k}: the command differs from the policy's"
                            ));
                        }
                    }
                    if tick != commands {
                        return Err(format!(
                            "command {tick} arrived where {commands} was expected"
                        ));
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
        return Err(format!(
            "rollout: {commands} of {ticks} commands, report {report:?}"
        ));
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

/// Learning over SocketCAN (trainer, core node and simulated robot each on
/// their own socket) ends with the policy in-process learning ends with.
fn learning_matches_in_process(iface: &str) -> Result<(), String> {
    use host_trainer::can::BusExecutor;
    use host_trainer::experiment::{learn, LearnConfig, SimExecutor};
    use host_trainer::learn::{Algorithm, ParamKindSet, Settings};
    use sim_harness::tasks::ball_in_cup::{demo, BallInCup};
    use sim_harness::VisionModel;
    let options = host_trainer::ImitationOptions::default();
    let init = host_trainer::imitate(&demo::cartesian(), &options)
        .map_err(|e| e.to_string())?
        .policy;
    let task = BallInCup::cartesian();
    let config = LearnConfig {
        task: sim_harness::TaskId::BallInCup,
        algorithm: Algorithm::Power,
        settings: Settings {
            sigma: 2.0,
            batch: 1,
            memory: 10,
            ..Settings::default()
        },
        kinds: ParamKindSet::parse("coupling")?,
        rollouts: 4,
        seed: 3,
        perturbation_scale: 1.0,
        perturbation_batch: 1,
        batch_mean: Default::default(),
        test: host_trainer::experiment::TestSet::NOMINAL,
        tracking: Default::default(),
        vision_latency: 0.0,
        gain_map: None,
        score_every: 1,
        keep_best_scored: false,
    };
    let local = SimExecutor {
        task: &task,
        perturbation_scale: 1.0,
        vision: VisionModel::default(),
        seed: 3,
        parallel: false,
    };
    let a = learn(&task, &init, &config, &local, None, |_| {}).map_err(|e| e.to_string())?;
    let bus = BusExecutor::socketcan(&task, 1.0, VisionModel::default(), 3, iface)
        .map_err(|e| e.to_string())?;
    let b = learn(&task, &init, &config, &bus, None, |_| {})
        .map_err(|e| format!("over SocketCAN: {e}"))?;
    if a.policy.to_json() != b.policy.to_json() || a.curve != b.curve {
        return Err("learning over SocketCAN differs from learning in process".into());
    }
    println!("vcan scenario on {iface}: coupling gains learned over SocketCAN equal the in-process ones ({} rollouts)", b.rollouts);
    Ok(())
}

/// `deploy` to a core running in its own thread on its own socket, as a
/// separate control computer would.
fn deploy_to_a_running_core(iface: &str) -> Result<(), String> {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    let stop = Arc::new(AtomicBool::new(false));
    let (flag, name) = (stop.clone(), iface.to_string());
    let core = std::thread::spawn(move || -> Result<Option<HostParams>, String> {
        let mut port = SocketCanPort::open(&name).map_err(|e| e.to_string())?;
        let config = NodeConfig::new(1, protocol::framing::FD_MTU);
        let mut node = Box::new(Node::<8, 32, 16, 6, 8192>::new(config));
        let mut now = 0;
        while !flag.load(Ordering::SeqCst) {
            while let Ok(frame) = port.receive() {
                node.receive(frame.raw_id(), embedded_can::Frame::data(&frame), now);
            }
            node.tick(now);
            while let Some(out) = node.pop_frame() {
                if let Some(frame) = CanFrame::standard(out.id, out.data()) {
                    let _ = nb::block!(port.transmit(&frame));
                }
            }
            now += 1;
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        Ok(node.staged_params().map(|p| {
            let mut host = HostParams::zeroed(p.shape, p.constants);
            p.visit(|i, v| {
                if let Some(slot) = host.get_mut(i) {
                    *slot = v;
                }
            });
            host
        }))
    });
    // Give the core's thread a moment to open its socket.
    std::thread::sleep(std::time::Duration::from_millis(20));
    let params = policy();
    let names: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
    let file = host_trainer::PolicyFile::from_params(&params, &names, &[]);
    let port = SocketCanPort::open(iface).map_err(|e| e.to_string())?;
    let mut link = Link::new(port, protocol::framing::FD_MTU);
    let report = host_trainer::can::deploy(&mut link, 1, &file, 500, || {
        std::thread::sleep(std::time::Duration::from_millis(2))
    });
    stop.store(true, Ordering::SeqCst);
    let staged = core
        .join()
        .map_err(|_| "the core thread panicked".to_string())??;
    let report = report.map_err(|e| format!("deploy: {e}"))?;
    if staged.as_ref() != Some(&params) {
        return Err("the core staged something else than the deployed policy".into());
    }
    println!(
        "vcan scenario on {iface}: deploy reached a core with capacity {:?}, accepted after {} attempt(s)",
        report.capacity, report.attempts
    );
    Ok(())
}

/// Trainer, core and robot as three processes on one vcan bus: the
/// `core-runner` and `sim-robot` binaries, and this process as the trainer.
/// The robot's return must be the in-process rollout's, to the bit.
fn three_processes(iface: &str) -> Result<(), String> {
    use sim_harness::tasks::reach::Benchmark;
    use std::process::{Command, Stdio};
    let spawn = |cmd: &mut Command| cmd.stdout(Stdio::piped()).stderr(Stdio::inherit()).spawn();
    let runner = spawn(Command::new("core-runner").args([
        "--can",
        iface,
        "--node",
        "1",
        "--heartbeat-timeout-ms",
        "500",
        "--insecure",
    ]))
    .map_err(|e| format!("cannot start core-runner: {e}"))?;
    let robot = spawn(Command::new("sim-robot").args([
        "--can", iface, "--task", "reach", "--node", "1", "--start", "0",
    ]))
    .map_err(|e| format!("cannot start sim-robot: {e}"))?;
    std::thread::sleep(std::time::Duration::from_millis(300));
    let task = Benchmark::reach();
    let mut params = sim_harness::optimum::benchmark_params(&task);
    for (i, w) in params.dofs[0].weights.iter_mut().take(10).enumerate() {
        *w = 20.0 * (i as f32 - 4.5);
    }
    let file = host_trainer::PolicyFile::from_params(&params, &["q".to_string()], &[]);
    let wait = || std::thread::sleep(std::time::Duration::from_millis(2));
    let mut link = Link::new(
        SocketCanPort::open(iface).map_err(|e| e.to_string())?,
        protocol::framing::FD_MTU,
    );
    host_trainer::can::deploy(&mut link, 1, &file, 1000, wait)
        .map_err(|e| format!("deploy to core-runner: {e}"))?;
    let ticks = (sim_harness::Task::info(&task).duration / sim_harness::DT).round() as u32 + 1;
    link.arm_and_start(1, 1, ticks, 0, 0.0)
        .map_err(|e| e.to_string())?;
    let mut report = None;
    for i in 0..20_000u32 {
        link.send(1, &Message::HostHeartbeat { counter: i as u8 })
            .map_err(|e| e.to_string())?;
        wait();
        link.tick();
        for r in link.poll() {
            if let Ok(Message::RolloutReport { ticks, .. }) = Message::decode(r.kind, &r.bytes) {
                report = Some(ticks);
            }
        }
        if report.is_some() {
            break;
        }
    }
    let robot_out = robot.wait_with_output().map_err(|e| e.to_string())?;
    // SAFETY: sending SIGTERM to our own child.
    #[allow(unsafe_code)]
    unsafe {
        libc::kill(runner.id() as libc::pid_t, libc::SIGTERM);
    }
    let runner_out = runner.wait_with_output().map_err(|e| e.to_string())?;
    let robot_text = String::from_utf8_lossy(&robot_out.stdout).to_string();
    let runner_text = String::from_utf8_lossy(&runner_out.stdout).to_string();
    print!("{robot_text}{runner_text}");
    if report != Some(ticks) {
        return Err(format!("the core reported {report:?} of {ticks} ticks"));
    }
    let mut local = HostPolicy::new(params).map_err(|e| e.to_string())?;
    let expected = sim_harness::rollout(&task, &mut local, &sim_harness::RolloutOptions::default())
        .map_err(|e| e.to_string())?
        .raw_return();
    let wanted = format!("return {expected:.17e}");
    if !robot_text.contains(&wanted) {
        return Err(format!(
            "the robot's rollout differs from the in-process one ({wanted} expected)"
        ));
    }
    if !runner_out.status.success() || !runner_text.contains("period min") {
        return Err("core-runner did not stop cleanly with its statistics".into());
    }
    println!("vcan scenario on {iface}: trainer, core-runner and sim-robot as three processes; the rollout is bit-identical");
    Ok(())
}

fn main() -> ExitCode {
    let iface = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "vcan0".to_string());
    for mtu in [protocol::framing::CLASSIC_MTU, protocol::framing::FD_MTU] {
        if let Err(e) = scenario(&iface, mtu) {
            eprintln!("vcan scenario FAILED ({mtu}-byte frames): {e}");
            return ExitCode::FAILURE;
        }
    }
    for mtu in [protocol::framing::CLASSIC_MTU, protocol::framing::FD_MTU] {
        if let Err(e) = attacks::attacks(&iface, mtu) {
            eprintln!("vcan scenario FAILED (attacks, {mtu}-byte frames): {e}");
            return ExitCode::FAILURE;
        }
    }
    if let Err(e) = deploy_to_a_running_core(&iface) {
        eprintln!("vcan scenario FAILED (deploy): {e}");
        return ExitCode::FAILURE;
    }
    if let Err(e) = three_processes(&iface) {
        eprintln!("vcan scenario FAILED (three processes): {e}");
        return ExitCode::FAILURE;
    }
    if let Err(e) = learning_matches_in_process(&iface) {
        eprintln!("vcan scenario FAILED (learning): {e}");
        return ExitCode::FAILURE;
    }
    println!("vcan scenario: all passed");
    ExitCode::SUCCESS
}
