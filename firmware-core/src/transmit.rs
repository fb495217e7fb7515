//! A node's frames onto any `embedded_can::nb::Can` controller, in order.
//!
//! A controller takes as many frames as it has free transmit buffers (bxCAN
//! has three mailboxes) and may hand one back: `transmit` swaps a pending
//! lower-priority frame out for a more urgent one. A segmented message is
//! only reassembled if its frames arrive in order, so [`Transmitter`] keeps
//! the frame handed back and sends it before anything else, and a frame
//! leaves the node's outbox only once the controller has taken it.

use embedded_can::nb::Can;
use embedded_can::{Frame, StandardId};

use crate::node::Node;
use crate::storage::PolicyStore;

/// What the transmitter could not send.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TransmitStats {
    /// Frames the controller's frame type could not hold (dropped).
    pub unrepresentable: u32,
    /// Errors the controller reported (the frame is kept and tried again).
    pub errors: u32,
}

/// Moves a node's frames into a controller of frame type `F`.
#[derive(Debug)]
pub struct Transmitter<F> {
    carry: Option<F>,
    stats: TransmitStats,
}

impl<F: Frame> Default for Transmitter<F> {
    fn default() -> Self {
        Self::new()
    }
}

impl<F: Frame> Transmitter<F> {
    /// Nothing in hand.
    pub const fn new() -> Self {
        Self {
            carry: None,
            stats: TransmitStats {
                unrepresentable: 0,
                errors: 0,
            },
        }
    }

    /// What could not be sent so far.
    pub fn stats(&self) -> TransmitStats {
        self.stats
    }

    /// Whether a frame handed back by the controller waits to go first.
    pub fn holds_frame(&self) -> bool {
        self.carry.is_some()
    }

    /// Gives `can` the node's frames, oldest first, until it would block,
    /// reports an error or hands a frame back; call again when a transmit
    /// buffer falls empty.
    pub fn transmit<
        C,
        const D: usize,
        const N: usize,
        const M: usize,
        const E: usize,
        const I: usize,
        S: PolicyStore,
    >(
        &mut self,
        can: &mut C,
        node: &mut Node<D, N, M, E, I, S>,
    ) where
        C: Can<Frame = F>,
    {
        loop {
            let (frame, from_node) = match self.carry.take() {
                Some(frame) => (frame, false),
                None => {
                    let Some(out) = node.peek_frame() else {
                        return;
                    };
                    let Some(frame) = StandardId::new(out.id).and_then(|id| F::new(id, out.data()))
                    else {
                        // E.g. a CAN FD frame for a classic controller: a
                        // configuration error that must not stall the bus.
                        self.stats.unrepresentable = self.stats.unrepresentable.saturating_add(1);
                        node.frame_sent();
                        continue;
                    };
                    (frame, true)
                }
            };
            let result = can.transmit(&frame);
            let taken = result.is_ok();
            if from_node && taken {
                node.frame_sent();
            }
            match result {
                Ok(None) => {}
                Ok(Some(handed_back)) => {
                    self.carry = Some(handed_back);
                    return;
                }
                Err(error) => {
                    if let nb::Error::Other(_) = error {
                        self.stats.errors = self.stats.errors.saturating_add(1);
                    }
                    if !from_node {
                        self.carry = Some(frame);
                    }
                    return;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::node::NodeConfig;
    use protocol::can::CanFrame;
    use protocol::id::{can_id, Kind};
    use protocol::message::Message;
    use std::vec::Vec;

    /// Three transmit buffers under the `embedded_can` contract: frames of
    /// one identifier in FIFO order, the most urgent pending frame on the
    /// bus first, and a full set swapping its least urgent frame for a more
    /// urgent one.
    #[derive(Default)]
    struct Mailboxes {
        pending: Vec<CanFrame>,
        sent: Vec<CanFrame>,
        swaps: u32,
    }

    impl Mailboxes {
        fn send_one(&mut self) {
            if let Some(i) = (0..self.pending.len()).min_by_key(|&i| self.pending[i].raw_id()) {
                self.sent.push(self.pending.remove(i));
            }
        }
    }

    #[derive(Debug)]
    struct Never;
    impl embedded_can::Error for Never {
        fn kind(&self) -> embedded_can::ErrorKind {
            embedded_can::ErrorKind::Other
        }
    }

    impl Can for Mailboxes {
        type Frame = CanFrame;
        type Error = Never;

        fn transmit(&mut self, frame: &CanFrame) -> nb::Result<Option<CanFrame>, Never> {
            if self.pending.iter().any(|p| p.raw_id() == frame.raw_id()) {
                return Err(nb::Error::WouldBlock);
            }
            if self.pending.len() < 3 {
                self.pending.push(*frame);
                return Ok(None);
            }
            let (i, least) = self
                .pending
                .iter()
                .enumerate()
                .max_by_key(|(_, p)| p.raw_id())
                .unwrap();
            if least.raw_id() < frame.raw_id() {
                return Err(nb::Error::WouldBlock);
            }
            self.swaps += 1;
            Ok(Some(core::mem::replace(&mut self.pending[i], *frame)))
        }

        fn receive(&mut self) -> nb::Result<CanFrame, Never> {
            Err(nb::Error::WouldBlock)
        }
    }

    fn node() -> Node<2, 8, 0, 0, 256> {
        Node::new(NodeConfig {
            heartbeat_period: 1,
            ..NodeConfig::new(3, 8)
        })
    }

    #[test]
    fn every_identifier_keeps_its_order_through_swapped_mailboxes() {
        let mut node = node();
        // A handshake with a wrong schema: a three-frame answer, then a
        // fault (the most urgent kind); then a tick's heartbeat and status.
        let mut buf = [0u8; 64];
        let hello = Message::Hello {
            protocol: protocol::PROTOCOL_VERSION,
            schema: 0,
        };
        let bytes = hello.encode(&mut buf).unwrap();
        protocol::framing::segment(bytes, 8, |f| node.receive(can_id(Kind::Hello, 3), f, 0))
            .unwrap();
        node.tick(0);
        let expected: Vec<(u16, Vec<u8>)> = node
            .queued_frames()
            .map(|f| (f.id, f.data().to_vec()))
            .collect();
        assert!(expected.len() > 6);

        let mut can = Mailboxes::default();
        let mut tx = Transmitter::new();
        for _ in 0..100 {
            tx.transmit(&mut can, &mut node);
            can.send_one();
        }
        assert!(node.peek_frame().is_none() && !tx.holds_frame());
        assert_eq!(can.sent.len(), expected.len());
        for id in expected.iter().map(|(id, _)| *id) {
            let want: Vec<&Vec<u8>> = expected
                .iter()
                .filter(|(i, _)| *i == id)
                .map(|(_, d)| d)
                .collect();
            let got: Vec<Vec<u8>> = can
                .sent
                .iter()
                .filter(|f| f.raw_id() == id)
                .map(|f| embedded_can::Frame::data(f).to_vec())
                .collect();
            assert_eq!(got.iter().collect::<Vec<_>>(), want, "identifier {id:#x}");
        }
        assert!(can.swaps > 0, "the swap path was taken");
        assert_eq!(tx.stats(), TransmitStats::default());
    }

    #[test]
    fn a_full_controller_keeps_the_frames_in_the_node() {
        let mut node = node();
        node.tick(0);
        let queued = node.queued_frames().count();
        let mut can = Mailboxes::default();
        let mut tx = Transmitter::new();
        tx.transmit(&mut can, &mut node);
        // The heartbeat and status differ in identifier: both fit.
        assert_eq!(node.queued_frames().count() + can.pending.len(), queued);
        tx.transmit(&mut can, &mut node);
        assert_eq!(node.queued_frames().count() + can.pending.len(), queued);
    }
}
