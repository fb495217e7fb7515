//! A node with storage across power cycles: the committed policy is loaded
//! at the next boot, reported in HelloAck, and runs without a new upload; a
//! power cut during the commit's write leaves the previous policy.

use core_fixtures::nor_flash::SimFlash;
use firmware_core::node::{Boot, Node, NodeConfig};
use firmware_core::storage::{PolicySlots, Unauthenticated};
use firmware_core::{HOST_COUPLING_KERNELS, HOST_DOFS, HOST_EXT_DIMS, HOST_KERNELS};
use protocol::framing::{segment, Progress, Reassembler, FD_MTU};
use protocol::id::{can_id, parse_id, Kind};
use protocol::message::{FaultCode, Message, StoredPolicy, POLICY_CHUNK, SCHEMA_HASH};

type Flash = SimFlash<4, 1024>;
type Slots<'a> = PolicySlots<&'a mut Flash, Unauthenticated>;
type StoringNode<'a> =
    Node<HOST_DOFS, HOST_KERNELS, HOST_COUPLING_KERNELS, HOST_EXT_DIMS, 24576, Slots<'a>>;

const NODE: u8 = 3;
const SLOT: u32 = 4096;

fn boot(flash: &mut Flash) -> StoringNode<'_> {
    flash.power_on();
    let slots = PolicySlots::new(flash, Unauthenticated, 0, SLOT).unwrap();
    Node::with_storage(NodeConfig::new(NODE, FD_MTU), slots)
}

fn send(node: &mut StoringNode<'_>, message: &Message<'_>) {
    let mut buf = [0u8; 256];
    let bytes = message.encode(&mut buf).unwrap();
    let id = can_id(message.kind(), NODE);
    let mut frames = Vec::new();
    segment(bytes, FD_MTU, |f| frames.push(f.to_vec())).unwrap();
    for f in frames {
        node.receive(id, &f, 0);
    }
}

fn drain(node: &mut StoringNode<'_>) -> Vec<(Kind, Vec<u8>)> {
    let mut buffers: std::collections::HashMap<u16, Reassembler<512>> = Default::default();
    let mut out = Vec::new();
    while let Some(frame) = node.pop_frame() {
        let r = buffers.entry(frame.id).or_default();
        if let Ok(Progress::Complete(bytes)) = r.push(frame.data(), 0) {
            out.push((parse_id(frame.id).unwrap().0, bytes.to_vec()));
        }
    }
    out
}

fn upload(node: &mut StoringNode<'_>, image: &[u8], id: u16) -> Vec<Message<'static>> {
    let begin = Message::PolicyBegin {
        upload: id,
        length: image.len() as u32,
        crc: protocol::crc::crc32(image),
    };
    send(node, &begin);
    for (i, chunk) in image.chunks(POLICY_CHUNK).enumerate() {
        let data = Message::PolicyData {
            upload: id,
            offset: (i * POLICY_CHUNK) as u32,
            bytes: chunk,
        };
        send(node, &data);
    }
    send(node, &Message::PolicyCommit { upload: id });
    drain(node)
        .into_iter()
        .filter_map(|(k, b)| match Message::decode(k, &b).unwrap() {
            m @ (Message::PolicyResult { .. } | Message::Fault { .. }) => Some(owned(m)),
            _ => None,
        })
        .collect()
}

/// The verdicts carry no borrowed bytes.
fn owned(m: Message<'_>) -> Message<'static> {
    match m {
        Message::PolicyResult { upload, error } => Message::PolicyResult { upload, error },
        Message::Fault { code, detail } => Message::Fault { code, detail },
        other => panic!("{other:?}"),
    }
}

fn hello_ack(node: &mut StoringNode<'_>) -> Option<StoredPolicy> {
    send(
        node,
        &Message::Hello {
            protocol: protocol::PROTOCOL_VERSION,
            schema: SCHEMA_HASH,
        },
    );
    let out = drain(node);
    match Message::decode(Kind::HelloAck, &out[0].1).unwrap() {
        Message::HelloAck { stored, .. } => stored,
        other => panic!("{other:?}"),
    }
}

fn image(seed: u32) -> Vec<u8> {
    let mut params = core_fixtures::params(2, 10, 3, 3, 1.0);
    params.dofs[0].goal += seed as f32 * 0.1;
    let mut buf = vec![0u8; 4096];
    let n = params.encode_image(&mut buf).unwrap();
    buf.truncate(n);
    buf
}

/// The first 50 commands of a rollout, armed from whatever the node holds.
fn rollout(node: &mut StoringNode<'_>) -> Vec<firmware_core::DesiredState> {
    send(node, &Message::Arm);
    let start = Message::StartRollout {
        rollout: 1,
        ticks: 50,
        seed: 1,
        sigma: 0.0,
    };
    send(node, &start);
    (0..50u32).map(|t| node.tick(t).command[0]).collect()
}

#[test]
fn issue_15_the_committed_policy_survives_a_power_cycle() {
    let mut flash = Flash::new(8, 3);
    let mut node = boot(&mut flash);
    assert_eq!(node.boot(), Boot::Empty);
    assert_eq!(hello_ack(&mut node), None);
    let first = image(1);
    let verdicts = upload(&mut node, &first, 1);
    assert_eq!(
        verdicts,
        [Message::PolicyResult {
            upload: 1,
            error: FaultCode::None
        }]
    );
    let stored = StoredPolicy {
        sequence: 1,
        image_crc: protocol::crc::crc32(&first),
    };
    assert_eq!(hello_ack(&mut node), Some(stored));
    let before = rollout(&mut node);
    // Power off: the node is gone, the flash stays.

    // Power cycle: the policy is back, reported, and runs as it did.
    let mut node = boot(&mut flash);
    assert_eq!(node.boot(), Boot::Loaded(stored));
    assert_eq!(hello_ack(&mut node), Some(stored));
    assert_eq!(rollout(&mut node), before);

    // A second commit counts on.
    upload(&mut node, &image(2), 2);
    // Power off: the node is gone, the flash stays.
    let node = boot(&mut flash);
    assert_eq!(node.stored().map(|s| s.sequence), Some(2));
}

#[test]
fn issue_15_a_power_cut_during_the_commit_leaves_the_previous_policy() {
    let mut flash = Flash::new(8, 4);
    let mut node = boot(&mut flash);
    upload(&mut node, &image(1), 1);
    // Power off: the node is gone, the flash stays.
    let node = boot(&mut flash);
    let old = node.stored().unwrap();
    // Power off: the node is gone, the flash stays.
    // The power fails at the 20th step of the next commit's write (after
    // the erase, in the image): the node reports it, the upload itself was
    // fine and is staged for this power cycle.
    flash.power_on();
    flash.cut_at(20);
    let slots = PolicySlots::new(&mut flash, Unauthenticated, 0, SLOT).unwrap();
    let mut node: StoringNode<'_> = Node::with_storage(NodeConfig::new(NODE, FD_MTU), slots);
    let verdicts = upload(&mut node, &image(2), 2);
    assert_eq!(
        verdicts[0],
        Message::PolicyResult {
            upload: 2,
            error: FaultCode::None
        }
    );
    assert!(matches!(
        verdicts[1],
        Message::Fault {
            code: FaultCode::StorageFailed,
            ..
        }
    ));
    assert!(node.has_staged());
    assert_eq!(node.stored(), Some(old));
    // Power off: the node is gone, the flash stays.
    let node = boot(&mut flash);
    assert_eq!(node.boot(), Boot::Loaded(old));
}

#[test]
fn a_stored_image_this_core_cannot_run_is_reported_not_loaded() {
    let mut flash = Flash::new(8, 5);
    {
        let mut slots = PolicySlots::new(&mut flash, Unauthenticated, 0, SLOT).unwrap();
        firmware_core::storage::PolicyStore::store(&mut slots, b"not a policy image").unwrap();
    }
    let node = boot(&mut flash);
    assert!(matches!(node.boot(), Boot::NotAPolicy(s) if s.sequence == 1));
    assert_eq!(node.stored(), None);
    assert!(node.active_params().is_none());
}
