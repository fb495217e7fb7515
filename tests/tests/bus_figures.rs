//! The protocol's figures: how fast a lost host takes the core to hold, and
//! how loaded the bus is by a 500 Hz rollout.

use can_ports::bus::{FaultModel, VirtualBus};
use embedded_can::nb::Can;
use firmware_core::node::{HostNode, NodeConfig};
use host_trainer::can::BusExecutor;
use host_trainer::experiment::Executor;
use host_trainer::learn::Candidate;
use protocol::can::CanFrame;
use protocol::framing::{CLASSIC_MTU, FD_MTU};
use protocol::message::{ControllerState, Message};
use rand::{Rng, SeedableRng};
use sim_harness::tasks::ball_in_cup::BallInCup;
use sim_harness::{Task, VisionModel};

#[test]
fn a_lost_host_heartbeat_holds_the_core_within_the_timeout_every_time() {
    let timeout = 25;
    let faults = FaultModel {
        loss: 0.05,
        corruption: 0.01,
        duplication: 0.01,
        delay: 0.01,
        max_delay: 3,
        bus_off: None,
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut latencies = Vec::new();
    for trial in 0..300u64 {
        let bus = VirtualBus::new(faults, trial);
        let mut host = bus.port();
        let mut core_port = bus.port();
        let config = NodeConfig {
            heartbeat_timeout: timeout,
            heartbeat_period: 0,
            reassembly_timeout: 25,
            ..NodeConfig::new(1, FD_MTU)
        };
        let mut node = Box::new(HostNode::<4096>::new(config));
        let params = {
            let shape = firmware_core::PolicyShape {
                dofs: 1,
                kernels: 5,
                coupling_kernels: 0,
                ext_dims: 0,
            };
            firmware_core::HostParams::zeroed(shape, firmware_core::default_constants(1.0))
        };
        // Stage and start directly: the upload path has its own test.
        let mut image = [0u8; 512];
        let n = params.encode_image(&mut image).unwrap();
        let send = |host: &mut can_ports::bus::BusPort, m: &Message<'_>| {
            let mut buf = [0u8; 128];
            let bytes = m.encode(&mut buf).unwrap();
            protocol::framing::segment(bytes, FD_MTU, |f| {
                host.transmit(&CanFrame::standard(protocol::id::can_id(m.kind(), 1), f).unwrap())
                    .unwrap();
            })
            .unwrap();
        };
        let crc = protocol::crc::crc32(&image[..n]);
        let mut t = 0u32;
        let mut step = |node: &mut HostNode<4096>, t: &mut u32| {
            bus.advance();
            while let Ok(f) = core_port.receive() {
                node.receive(f.raw_id(), embedded_can::Frame::data(&f), *t);
            }
            let tick = node.tick(*t);
            while node.pop_frame().is_some() {}
            *t += 1;
            tick.state
        };
        // Retry the start until it runs (the bus loses frames).
        while node.state() != ControllerState::Running {
            send(
                &mut host,
                &Message::PolicyBegin {
                    upload: t as u16,
                    length: n as u32,
                    crc,
                },
            );
            for (i, chunk) in image[..n].chunks(48).enumerate() {
                send(
                    &mut host,
                    &Message::PolicyData {
                        upload: t as u16,
                        offset: (i * 48) as u32,
                        bytes: chunk,
                    },
                );
            }
            send(&mut host, &Message::PolicyCommit { upload: t as u16 });
            send(&mut host, &Message::Arm);
            send(
                &mut host,
                &Message::StartRollout {
                    rollout: 1,
                    ticks: 100_000,
                    seed: 0,
                    sigma: 0.0,
                },
            );
            send(&mut host, &Message::HostHeartbeat { counter: t as u8 });
            step(&mut node, &mut t);
        }
        let stop_after = rng.gen_range(10..200);
        let mut last_sent = t;
        for _ in 0..stop_after {
            send(&mut host, &Message::HostHeartbeat { counter: t as u8 });
            last_sent = t;
            step(&mut node, &mut t);
        }
        let held = loop {
            if step(&mut node, &mut t) == ControllerState::Hold {
                break t - 1;
            }
            assert!(t < last_sent + 10 * timeout, "never held");
        };
        latencies.push(held as i64 - (last_sent as i64 + timeout as i64));
    }
    let (min, max) = (
        latencies.iter().min().unwrap(),
        latencies.iter().max().unwrap(),
    );
    let mean = latencies.iter().sum::<i64>() as f64 / latencies.len() as f64;
    println!("heartbeat loss over 300 trials on a lossy bus: hold {min}..{max} ticks after the timeout (mean {mean:.2})");
    // The core counts from the last heartbeat it *received*: one tick past
    // the timeout, plus however long the bus delayed that heartbeat (at most
    // 3 ticks here); lost heartbeats before the stop can only make it earlier.
    assert!(*max <= 1 + faults.max_delay as i64, "{max}");
}

#[test]
fn bus_load_of_one_500_hz_rollout() {
    let task = BallInCup::joint();
    let init = host_trainer::tasks::initial_policy(sim_harness::TaskId::BallInCupJoint).unwrap();
    let candidate = Candidate {
        params: init.to_params().unwrap().into(),
        exploration: None,
    };
    // Unauthenticated (version 1) and secured (version 2: MACs on the
    // heartbeats, observations and joint states, protocol/SPEC.md 9.4).
    let keys = [[0x11; 16], [0x22; 16], [0x33; 16], [0x44; 16]];
    let runs = [
        (CLASSIC_MTU, "classic CAN", false),
        (FD_MTU, "CAN FD", false),
        (CLASSIC_MTU, "classic CAN, secured", true),
        (FD_MTU, "CAN FD, secured", true),
    ];
    for (mtu, name, secured) in runs {
        let exec = if secured {
            BusExecutor::secured(
                &task,
                0.0,
                VisionModel::default(),
                1,
                FaultModel::default(),
                mtu,
                keys,
                9,
            )
        } else {
            BusExecutor::with_mtu(
                &task,
                0.0,
                VisionModel::default(),
                1,
                FaultModel::default(),
                mtu,
            )
        };
        exec.execute(std::slice::from_ref(&candidate), 0).unwrap();
        let s = exec.last_rollout_traffic();
        let seconds = task.info().duration;
        let frames_per_s = s.sent as f64 / seconds;
        let bytes_per_frame = s.bytes as f64 / s.sent as f64;
        // Nominal bits per frame (standard id, no stuffing; worst-case
        // stuffing adds up to about a fifth): classic 47 + 8n at 1 Mbit/s;
        // FD with bit-rate switch: ~30 bits at the 1 Mbit/s arbitration rate
        // plus 8n + 30 at a 5 Mbit/s data rate.
        let load = if mtu == CLASSIC_MTU {
            s.sent as f64 * (47.0 + 8.0 * bytes_per_frame) / 1e6 / seconds
        } else {
            s.sent as f64 * (30.0 / 1e6 + (8.0 * bytes_per_frame + 30.0) / 5e6) / seconds
        };
        println!(
            "{name}: {} frames in {seconds} s ({frames_per_s:.0}/s, {bytes_per_frame:.1} bytes each): bus load {:.1} %",
            s.sent,
            100.0 * load
        );
        assert!(s.sent > 0);
        if secured {
            let auth = exec.core_auth();
            assert!(
                auth.accepted > 0 && auth.bad_mac == 0 && auth.stale == 0,
                "{auth:?}"
            );
        }
        if mtu == FD_MTU {
            assert!(load < 1.0, "a 500 Hz, 7-joint rollout fits CAN FD");
        }
    }
}
