//! `sim-robot`: a simulated robot and its camera as a process on a SocketCAN bus.
//!
//! It serves one core for one rollout: it starts the task's plant at the
//! policy's start (`--start`), sends the camera's samples (for coupled
//! tasks, `--ext-dims`), applies every joint command in order and answers
//! with joint states; when the rollout's ticks are done it prints the return
//! (all 17 digits, to compare with an in-process rollout) and exits.
//!
//! With `--key FILE` (the `camera` and `robot` keys; the file must not be
//! world-readable) the camera and the joint sensors sign their messages
//! (`protocol/SPEC.md` 9) and join the session of the core's next
//! `HelloAck`: start it before the trainer's `Hello`. Without it they send
//! the unauthenticated protocol, which a secured core refuses.

use std::process::ExitCode;

#[cfg(target_os = "linux")]
fn run() -> Result<(), String> {
    use sim_harness::robot::BusRobot;
    use sim_harness::RolloutOptions;
    let mut args = std::env::args().skip(1);
    let (mut iface, mut task_name, mut node, mut seed, mut ext) = (
        String::from("vcan0"),
        String::from("reach"),
        1u8,
        0u64,
        0usize,
    );
    let mut start: Vec<f32> = Vec::new();
    let mut key: Option<std::path::PathBuf> = None;
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--can" => iface = value()?,
            "--task" => task_name = value()?,
            "--node" => node = value()?.parse().map_err(|_| "--node takes 0-15")?,
            "--seed" => seed = value()?.parse().map_err(|_| "--seed takes a number")?,
            "--ext-dims" => ext = value()?.parse().map_err(|_| "--ext-dims takes a number")?,
            "--key" => key = Some(value()?.into()),
            "--start" => {
                start = value()?
                    .split(',')
                    .map(|v| {
                        v.trim()
                            .parse::<f32>()
                            .map_err(|_| format!("--start: `{v}` is not a number"))
                    })
                    .collect::<Result<_, _>>()?
            }
            "--help" | "-h" => {
                println!("usage: sim-robot --can IFACE --task NAME --start Q1,Q2,... [--node N] [--seed S] [--ext-dims D] [--key FILE]");
                return Ok(());
            }
            other => return Err(format!("unknown argument {other}")),
        }
    }
    let task = task_name
        .parse::<sim_harness::tasks::TaskId>()
        .map_err(|e| e.to_string())?
        .task();
    let info = task.info();
    let ticks = info.ticks();
    if start.len() != info.dofs.len() {
        return Err(format!(
            "--start needs {} values for {}",
            info.dofs.len(),
            info.name()
        ));
    }
    let start: Vec<firmware_core::DesiredState> = start
        .iter()
        .map(|&position| firmware_core::DesiredState {
            position,
            velocity: 0.0,
            acceleration: 0.0,
        })
        .collect();
    let mut port = can_ports::socketcan::SocketCanPort::open(&iface)
        .map_err(|e| format!("cannot open {iface}: {e}"))?;
    let options = RolloutOptions {
        seed,
        ..RolloutOptions::default()
    };
    let auth = match &key {
        Some(path) => {
            let (camera, robot) =
                sim_harness::keys::read_sensor_keys(path).map_err(|e| e.to_string())?;
            Some(sim_harness::robot::SensorAuth::new(
                &camera,
                &robot,
                node,
                protocol::framing::FD_MTU,
            ))
        }
        None => None,
    };
    let robot = BusRobot::new(
        task.as_ref(),
        &options,
        &start,
        ext,
        node,
        protocol::framing::FD_MTU,
        Default::default(),
    );
    let mut robot = match auth {
        Some(auth) => robot.with_auth(auth),
        None => robot,
    };
    robot.before_tick(&mut port);
    while robot.ticks() < ticks {
        let before = robot.ticks();
        robot.after_tick(&mut port);
        if robot.ticks() > before && robot.ticks() < ticks {
            robot.before_tick(&mut port);
        }
        std::thread::sleep(std::time::Duration::from_micros(100));
    }
    let robot = Some(robot);
    let (rewards, outcome, _) = robot.ok_or("no rollout")?.finish();
    let raw: f64 = rewards.iter().sum();
    println!(
        "sim-robot: {} ticks of {}, return {raw:.17e}, success {:?}",
        rewards.len(),
        info.name(),
        outcome.success
    );
    Ok(())
}

#[cfg(not(target_os = "linux"))]
fn run() -> Result<(), String> {
    Err("sim-robot needs SocketCAN, which only Linux has".into())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("sim-robot: error: {e}");
            ExitCode::FAILURE
        }
    }
}
