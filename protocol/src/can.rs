//! A CAN frame type for the `embedded_can` traits, classic and FD alike.
//!
//! `embedded_can` 0.4 has no FD frame trait, so [`CanFrame`] implements
//! [`embedded_can::Frame`] for up to 64 data bytes: a frame with more than
//! 8 is a CAN FD frame. Only standard (11-bit) identifiers are used by this
//! protocol; extended ones are refused.

use embedded_can::{Frame, Id, StandardId};

use crate::framing::{CLASSIC_MTU, FD_MTU};

/// A data frame with a standard identifier and up to 64 bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CanFrame {
    id: u16,
    len: u8,
    data: [u8; FD_MTU],
}

impl CanFrame {
    /// A frame of `data` on standard identifier `id`, if both are valid.
    pub fn standard(id: u16, data: &[u8]) -> Option<Self> {
        if id > 0x7FF || data.len() > FD_MTU {
            return None;
        }
        let mut frame = Self {
            id,
            len: data.len() as u8,
            data: [0; FD_MTU],
        };
        frame.data.get_mut(..data.len())?.copy_from_slice(data);
        Some(frame)
    }

    /// The standard identifier.
    pub fn raw_id(&self) -> u16 {
        self.id
    }

    /// Whether it needs CAN FD (more than 8 data bytes).
    pub fn is_fd(&self) -> bool {
        usize::from(self.len) > CLASSIC_MTU
    }

    /// The data bytes, mutably (for fault injection in tests and simulations).
    pub fn data_mut(&mut self) -> &mut [u8] {
        let len = usize::from(self.len);
        self.data.get_mut(..len).unwrap_or(&mut [])
    }
}

impl Frame for CanFrame {
    fn new(id: impl Into<Id>, data: &[u8]) -> Option<Self> {
        match id.into() {
            Id::Standard(s) => Self::standard(s.as_raw(), data),
            Id::Extended(_) => None,
        }
    }

    fn new_remote(_id: impl Into<Id>, _dlc: usize) -> Option<Self> {
        None
    }

    fn is_extended(&self) -> bool {
        false
    }

    fn is_remote_frame(&self) -> bool {
        false
    }

    fn id(&self) -> Id {
        Id::Standard(StandardId::new(self.id).unwrap_or(StandardId::ZERO))
    }

    fn dlc(&self) -> usize {
        usize::from(self.len)
    }

    fn data(&self) -> &[u8] {
        self.data.get(..usize::from(self.len)).unwrap_or(&[])
    }
}

/// The standard identifier of any `embedded_can` frame (`None` for extended ones).
pub fn standard_id<F: Frame>(frame: &F) -> Option<u16> {
    match frame.id() {
        Id::Standard(s) => Some(s.as_raw()),
        Id::Extended(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classic_and_fd_frames_through_the_trait() {
        let id = StandardId::new(0x123).unwrap();
        let f = <CanFrame as Frame>::new(id, &[1, 2, 3]).unwrap();
        assert_eq!(
            (standard_id(&f), f.dlc(), f.data()),
            (Some(0x123), 3, &[1u8, 2, 3][..])
        );
        assert!(!f.is_fd());
        let fd = CanFrame::standard(0x10, &[7; 64]).unwrap();
        assert!(fd.is_fd() && fd.data().len() == 64);
        assert!(CanFrame::standard(0x800, &[]).is_none());
        assert!(CanFrame::standard(0x1, &[0; 65]).is_none());
        assert!(<CanFrame as Frame>::new(embedded_can::ExtendedId::new(5).unwrap(), &[]).is_none());
    }
}
