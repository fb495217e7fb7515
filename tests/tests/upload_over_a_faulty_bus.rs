//! Policy uploads from the trainer's link to a core node over the in-memory
//! bus with 5 % frame loss, 1 % corrupted frames, duplicates and reordering.
//!
//! `UPLOADS=10000 cargo test --release -p scenarios --test upload_over_a_faulty_bus -- --nocapture`
//! runs the 10,000-upload figure; the test command runs 1,000.

use can_ports::bus::{BusPort, FaultModel, VirtualBus};
use embedded_can::nb::Can;
use firmware_core::node::{HostNode, NodeConfig};
use firmware_core::{default_constants, HostParams, PolicyShape};
use host_trainer::can::{Link, UploadPolicy};
use protocol::can::CanFrame;
use protocol::framing::FD_MTU;
use rand::{Rng, SeedableRng};

type CoreNode = HostNode<24576>;

fn random_policy(rng: &mut rand_chacha::ChaCha8Rng) -> HostParams {
    let shape = PolicyShape {
        dofs: 2,
        kernels: 10,
        coupling_kernels: 0,
        ext_dims: 0,
    };
    let mut p = HostParams::zeroed(shape, default_constants(1.0));
    p.visit_mut(|_, v| *v = rng.gen_range(-50.0..50.0));
    p
}

fn pump(bus: &VirtualBus, core_port: &mut BusPort, node: &mut CoreNode, now: &mut u32) {
    bus.advance();
    while let Ok(frame) = core_port.receive() {
        node.receive(frame.raw_id(), embedded_can::Frame::data(&frame), *now);
    }
    node.tick(*now);
    while let Some(out) = node.pop_frame() {
        if let Some(frame) = CanFrame::standard(out.id, out.data()) {
            let _ = core_port.transmit(&frame);
        }
    }
    *now += 1;
}

#[test]
fn uploads_survive_a_faulty_bus_and_no_corrupted_policy_is_ever_accepted() {
    let uploads: usize = std::env::var("UPLOADS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1000);
    let faults = FaultModel {
        loss: 0.05,
        corruption: 0.01,
        duplication: 0.01,
        delay: 0.01,
        max_delay: 3,
        bus_off: None,
    };
    let bus = VirtualBus::new(faults, 2026);
    let host_port = bus.port();
    let mut core_port = bus.port();
    let config = NodeConfig {
        heartbeat_period: 0,
        reassembly_timeout: 10,
        ..NodeConfig::new(1, FD_MTU)
    };
    let mut node = Box::new(CoreNode::new(config));
    let mut link = Link::new(host_port, FD_MTU);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let (mut committed, mut failed, mut corrupted_accepted) = (0usize, 0usize, 0usize);
    let mut attempts_histogram = [0usize; 6];
    let mut upload_id = 0u16;
    let mut now = 0u32;
    let mut image = vec![0u8; 2048];
    for _ in 0..uploads {
        let params = random_policy(&mut rng);
        let n = params.encode_image(&mut image).unwrap();
        let result = link.upload(
            1,
            &image[..n],
            &mut upload_id,
            UploadPolicy {
                attempts: 5,
                wait: 20,
            },
            || pump(&bus, &mut core_port, &mut node, &mut now),
        );
        match result {
            Ok(outcome) => {
                attempts_histogram[outcome.attempts as usize] += 1;
                if node.staged_params() == Some(&params) {
                    committed += 1;
                } else {
                    corrupted_accepted += 1;
                }
            }
            Err(_) => failed += 1,
        }
    }
    let stats = bus.stats();
    println!(
        "{uploads} uploads: {committed} committed exactly, {failed} reported failed, {corrupted_accepted} corrupted accepted; \
         attempts to success 1..5: {:?}; bus: {} frames, {} lost, {} corrupted, {} duplicated, {} delayed; core: {:?}",
        &attempts_histogram[1..],
        stats.sent,
        stats.lost,
        stats.corrupted,
        stats.duplicated,
        stats.delayed,
        node.stats()
    );
    assert_eq!(corrupted_accepted, 0);
    assert!(stats.corrupted > 0 && stats.lost > 0 && stats.duplicated > 0 && stats.delayed > 0);
    assert_eq!(committed + failed, uploads);
    assert!(
        failed * 100 <= uploads,
        "more than 1 % failed after 5 attempts: {failed}"
    );
}
