//! The node's send queue: frames written once, in place, into a fixed ring
//! and read by reference.
//!
//! A frame is 68 bytes (room for CAN FD) while a classic frame carries 8, so
//! moving whole frames in and out of a queue costs more than building them:
//! a 7-joint command is 16 classic frames every 2 ms. Here a frame's bytes
//! are copied once, from the segmenter into its slot, and a CAN driver reads
//! the slot ([`Outbox::front`]) and forgets it once the frame is on its way.

use protocol::framing::FD_MTU;

/// A frame ready to send.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutFrame {
    /// Standard identifier.
    pub id: u16,
    len: u8,
    data: [u8; FD_MTU],
}

impl OutFrame {
    const EMPTY: Self = Self {
        id: 0,
        len: 0,
        data: [0; FD_MTU],
    };

    /// The frame's data bytes.
    pub fn data(&self) -> &[u8] {
        self.data.get(..usize::from(self.len)).unwrap_or(&[])
    }
}

/// At most `C` frames, oldest first.
pub(crate) struct Outbox<const C: usize> {
    frames: [OutFrame; C],
    head: usize,
    len: usize,
    /// Frames written behind the `len` shown, not yet to be sent: the
    /// node's work ahead ([`crate::node::Node::idle`]). Any push drops them.
    hidden: usize,
}

impl<const C: usize> Outbox<C> {
    pub(crate) const fn new() -> Self {
        Self {
            frames: [OutFrame::EMPTY; C],
            head: 0,
            len: 0,
            hidden: 0,
        }
    }

    fn slot(&self, i: usize) -> usize {
        let at = self.head + i;
        if at >= C {
            at - C
        } else {
            at
        }
    }

    /// Appends a frame of `data` (at most [`FD_MTU`] bytes, the rest is cut)
    /// on `id`. A full outbox first drops its oldest frame, and says so: a
    /// stale command is worth less than the newest message, and a fault
    /// must get out.
    #[cfg(test)]
    pub(crate) fn push(&mut self, id: u16, data: &[u8]) -> bool {
        self.push_parts(id, data, &[])
    }

    /// [`Outbox::push`] of the frame `head` then `body`, written straight
    /// into its slot: what [`protocol::framing::segment_in_place`] hands out.
    pub(crate) fn push_parts(&mut self, id: u16, head: &[u8], body: &[u8]) -> bool {
        let dropped = self.len == C;
        if dropped {
            self.discard_front();
        }
        let at = self.slot(self.len);
        let Some(frame) = self.frames.get_mut(at) else {
            return dropped;
        };
        let h = head.len().min(FD_MTU);
        let n = body.len().min(FD_MTU - h);
        if let (Some(dst), Some(src)) = (frame.data.get_mut(..h), head.get(..h)) {
            dst.copy_from_slice(src);
        }
        if let (Some(dst), Some(src)) = (frame.data.get_mut(h..h + n), body.get(..n)) {
            dst.copy_from_slice(src);
        }
        frame.id = id;
        frame.len = (h + n) as u8;
        self.len += 1;
        dropped
    }

    /// Frames shown.
    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// Whether `n` frames more fit without dropping one.
    pub(crate) fn has_room(&self, n: usize) -> bool {
        self.len + n <= C
    }

    /// Hides the frames pushed after the first `shown`.
    pub(crate) fn hide_from(&mut self, shown: usize) {
        if shown <= self.len {
            self.hidden = self.len - shown;
            self.len = shown;
        }
    }

    /// Shows the hidden frames, if there are any; says whether there were.
    pub(crate) fn reveal(&mut self) -> bool {
        let any = self.hidden > 0;
        self.len += self.hidden;
        self.hidden = 0;
        any
    }

    /// Forgets the hidden frames.
    pub(crate) fn drop_hidden(&mut self) {
        self.hidden = 0;
    }

    /// The oldest frame.
    pub(crate) fn front(&self) -> Option<&OutFrame> {
        if self.len == 0 {
            return None;
        }
        self.frames.get(self.head)
    }

    /// Every frame, oldest first, left in place.
    pub(crate) fn iter(&self) -> impl Iterator<Item = &OutFrame> + '_ {
        (0..self.len).filter_map(|i| self.frames.get(self.slot(i)))
    }

    /// Forgets the oldest frame.
    pub(crate) fn discard_front(&mut self) {
        if self.len > 0 {
            self.head = self.slot(1);
            self.len -= 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_come_out_in_order_and_a_full_outbox_drops_its_oldest() {
        let mut outbox = Outbox::<3>::new();
        assert!(outbox.front().is_none());
        for i in 0..3u8 {
            assert!(!outbox.push(u16::from(i), &[i; 8]));
        }
        // The fourth wraps the ring and pushes the first out.
        assert!(outbox.push(3, &[3; 2]));
        let ids: std::vec::Vec<u16> = outbox.iter().map(|f| f.id).collect();
        assert_eq!(ids, [1, 2, 3]);
        for expected in 1..4u16 {
            let frame = outbox.front().copied().unwrap();
            assert_eq!(frame.id, expected);
            outbox.discard_front();
        }
        assert_eq!(outbox.iter().count(), 0);
        outbox.discard_front();
        assert!(outbox.front().is_none());
        // Longer than CAN FD: cut to 64 bytes, never a panic.
        outbox.push(9, &[7; 80]);
        assert_eq!(outbox.front().map(|f| f.data().len()), Some(FD_MTU));
        outbox.discard_front();
        // A header and a body make one frame, cut the same way.
        outbox.push_parts(4, &[1, 2], &[3, 4, 5]);
        assert_eq!(outbox.front().map(|f| f.data()), Some(&[1, 2, 3, 4, 5][..]));
        outbox.discard_front();
        outbox.push_parts(5, &[1; 3], &[2; 70]);
        let frame = outbox.front().copied().unwrap();
        assert_eq!(frame.data().len(), FD_MTU);
        assert_eq!(&frame.data()[..4], &[1, 1, 1, 2]);
    }
}
