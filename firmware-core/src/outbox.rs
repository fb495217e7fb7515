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

    /// Appends the frame `head` then `body` (as the tests' `push` does one slice), written straight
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
            copy_bytes(dst, src);
        }
        if let (Some(dst), Some(src)) = (frame.data.get_mut(h..h + n), body.get(..n)) {
            copy_bytes(dst, src);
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

/// `dst.copy_from_slice(src)` for the few bytes of a frame's part (the
/// lengths are equal): a word at a time, then the last one to three bytes.
/// A copy of a length known only at run time is otherwise a call to the
/// byte-wise `memcpy` of the Cortex-M4F's compiler builtins, whose call and
/// byte loop cost more than the bytes, twice a frame.
#[inline]
fn copy_bytes(dst: &mut [u8], src: &[u8]) {
    let mut to = dst.chunks_exact_mut(4);
    let mut from = src.chunks_exact(4);
    for (d, s) in (&mut to).zip(&mut from) {
        let mut word = [0u8; 4];
        word.copy_from_slice(s);
        d.copy_from_slice(&word);
    }
    match (to.into_remainder(), from.remainder()) {
        ([d0], [s0]) => *d0 = *s0,
        ([d0, d1], [s0, s1]) => (*d0, *d1) = (*s0, *s1),
        ([d0, d1, d2], [s0, s1, s2]) => (*d0, *d1, *d2) = (*s0, *s1, *s2),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn copying_a_part_copies_every_byte_of_any_length() {
        let src: [u8; 70] = core::array::from_fn(|i| (i as u8).wrapping_mul(37) ^ 0x5a);
        for start in 0..4 {
            for len in 0..=(src.len() - start) {
                let mut dst = [0xeeu8; 72];
                copy_bytes(&mut dst[1..1 + len], &src[start..start + len]);
                assert_eq!(&dst[1..1 + len], &src[start..start + len], "{start}, {len}");
                assert_eq!(dst[0], 0xee);
                assert!(dst[1 + len..].iter().all(|&b| b == 0xee), "{start}, {len}");
            }
        }
    }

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
