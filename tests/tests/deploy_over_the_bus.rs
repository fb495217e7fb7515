//! `deploy` against a core on the in-memory bus: accepted, refused as too
//! large, or no core at all — each said clearly.

use can_ports::bus::{FaultModel, VirtualBus};
use embedded_can::nb::Can;
use firmware_core::node::{Node, NodeConfig};
use host_trainer::can::Link;
use host_trainer::can::{deploy, DeployError};
use host_trainer::PolicyFile;
use protocol::can::CanFrame;
use protocol::framing::FD_MTU;

fn config() -> NodeConfig<8> {
    NodeConfig {
        heartbeat_period: 0,
        reassembly_timeout: 20,
        ..NodeConfig::new(1, FD_MTU)
    }
}

#[test]
fn deploy_reports_what_the_core_accepted_or_why_not() {
    let small = host_trainer::tasks::initial_policy(sim_harness::TaskId::Reach).unwrap();
    let big = {
        let mut p = small.to_params().unwrap();
        p.shape.kernels = 40;
        PolicyFile::from_params(&p, &["q".into()], &[])
    };
    let bus = VirtualBus::new(
        FaultModel {
            loss: 0.02,
            ..FaultModel::default()
        },
        1,
    );
    let mut link = Link::new(bus.port(), FD_MTU);
    let mut core_port = bus.port();
    let mut node = Box::new(Node::<8, 32, 16, 6, 8192>::new(config()));
    let mut now = 0u32;
    let mut pump = || {
        bus.advance();
        while let Ok(f) = core_port.receive() {
            node.receive(f.raw_id(), embedded_can::Frame::data(&f), now);
        }
        node.tick(now);
        while let Some(out) = node.pop_frame() {
            let _ = core_port.transmit(&CanFrame::standard(out.id, out.data()).unwrap());
        }
        now += 1;
    };
    let report = deploy(&mut link, 1, &small, 50, &mut pump).unwrap();
    assert_eq!(report.capacity.kernels, 32);
    assert!(report.attempts >= 1);
    // This core has no storage: nothing before, nothing after.
    assert_eq!((report.stored_before, report.stored_after), (None, None));
    assert!(!report.persisted());
    match deploy(&mut link, 1, &big, 50, &mut pump) {
        Err(DeployError::TooLarge {
            policy, capacity, ..
        }) => assert_eq!((policy.kernels, capacity.kernels), (40, 32)),
        other => panic!("{other:?}"),
    }
    match deploy(&mut link, 7, &small, 20, &mut pump) {
        Err(e @ DeployError::NoCore(7)) => {
            assert_eq!(e.to_string(), "core 7 did not answer the handshake")
        }
        other => panic!("{other:?}"),
    }
}

/// Issue 15: a core with storage reports what it holds before and after a
/// deployment, and the deployed policy is what it stored.
#[test]
fn issue_15_deploy_reports_the_policy_the_core_stored() {
    use core_fixtures::nor_flash::SimFlash;
    use firmware_core::storage::{PolicySlots, Unauthenticated};

    let policy = host_trainer::tasks::initial_policy(sim_harness::TaskId::Reach).unwrap();
    let bus = VirtualBus::new(FaultModel::default(), 1);
    let mut link = Link::new(bus.port(), FD_MTU);
    let mut core_port = bus.port();
    let slots = PolicySlots::new(SimFlash::<4, 4096>::new(4, 1), Unauthenticated, 0, 8192).unwrap();
    let mut node = Box::new(Node::<8, 32, 16, 6, 8192, _>::with_storage(config(), slots));
    let mut now = 0u32;
    let mut pump = || {
        bus.advance();
        while let Ok(f) = core_port.receive() {
            node.receive(f.raw_id(), embedded_can::Frame::data(&f), now);
        }
        node.tick(now);
        while let Some(out) = node.pop_frame() {
            let _ = core_port.transmit(&CanFrame::standard(out.id, out.data()).unwrap());
        }
        now += 1;
    };
    let first = deploy(&mut link, 1, &policy, 50, &mut pump).unwrap();
    assert_eq!(first.stored_before, None);
    let stored = first.stored_after.unwrap();
    assert_eq!((stored.sequence, stored.image_crc), (1, first.image_crc));
    assert!(first.persisted());
    let second = deploy(&mut link, 1, &policy, 50, &mut pump).unwrap();
    assert_eq!(second.stored_before, Some(stored));
    assert_eq!(second.stored_after.map(|s| s.sequence), Some(2));
    assert!(second.persisted());
}
