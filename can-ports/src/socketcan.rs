//! SocketCAN as an `embedded_can::nb::Can` port (Linux).
//!
//! One raw CAN FD socket (`CanFdSocket`, which also carries classic frames)
//! in non-blocking mode: [`CanFrame`]s of up to 8 bytes go out as classic
//! frames, longer ones as CAN FD frames (the interface's MTU must be 72 for
//! those). Remote and error frames received are skipped.

use embedded_can::{Frame as _, StandardId};
use protocol::can::CanFrame;
use socketcan::{CanAnyFrame, CanDataFrame, CanFdFrame, CanFdSocket, Socket};

/// An error of the socket, by kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SocketCanError(pub std::io::ErrorKind);

impl embedded_can::Error for SocketCanError {
    fn kind(&self) -> embedded_can::ErrorKind {
        embedded_can::ErrorKind::Other
    }
}

/// A SocketCAN interface.
pub struct SocketCanPort {
    socket: CanFdSocket,
}

impl std::fmt::Debug for SocketCanPort {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SocketCanPort").finish()
    }
}

impl SocketCanPort {
    /// Opens interface `iface` (e.g. `can0`, `vcan0`).
    pub fn open(iface: &str) -> std::io::Result<Self> {
        let socket = CanFdSocket::open(iface)?;
        socket.set_nonblocking(true)?;
        Ok(Self { socket })
    }
}

/// A received frame as ours, if it has a standard identifier (no allocation).
fn convert(id: embedded_can::Id, data: &[u8]) -> Option<CanFrame> {
    match id {
        embedded_can::Id::Standard(id) => CanFrame::standard(id.as_raw(), data),
        embedded_can::Id::Extended(_) => None,
    }
}

fn nb_error(e: std::io::Error) -> nb::Error<SocketCanError> {
    if e.kind() == std::io::ErrorKind::WouldBlock {
        nb::Error::WouldBlock
    } else {
        nb::Error::Other(SocketCanError(e.kind()))
    }
}

impl embedded_can::nb::Can for SocketCanPort {
    type Frame = CanFrame;
    type Error = SocketCanError;

    fn transmit(&mut self, frame: &CanFrame) -> nb::Result<Option<CanFrame>, SocketCanError> {
        let id = StandardId::new(frame.raw_id()).ok_or(nb::Error::Other(SocketCanError(
            std::io::ErrorKind::InvalidInput,
        )))?;
        let result = if frame.is_fd() {
            let f = CanFdFrame::new(id, frame.data()).ok_or(nb::Error::Other(SocketCanError(
                std::io::ErrorKind::InvalidInput,
            )))?;
            self.socket.write_frame(&f)
        } else {
            let f = CanDataFrame::new(id, frame.data()).ok_or(nb::Error::Other(SocketCanError(
                std::io::ErrorKind::InvalidInput,
            )))?;
            self.socket.write_frame(&f)
        };
        result.map(|()| None).map_err(nb_error)
    }

    fn receive(&mut self) -> nb::Result<CanFrame, SocketCanError> {
        loop {
            let frame = self.socket.read_frame().map_err(nb_error)?;
            let converted = match &frame {
                CanAnyFrame::Normal(f) => convert(f.id(), f.data()),
                CanAnyFrame::Fd(f) => convert(f.id(), f.data()),
                _ => None,
            };
            if let Some(f) = converted {
                return Ok(f);
            }
        }
    }
}
