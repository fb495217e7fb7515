//! The policy storage and the boot counter of the QEMU build: RAM-backed
//! NorFlash over the 32 KiB and the 8 KiB that `memory.x` reserves at the
//! end of the code memory.
//!
//! It behaves as the STM32F407's flash does for the core's slots: 16 KiB
//! sectors that erase to `0xFF`, programs of 4-byte words that can only
//! clear bits, and refuses what is out of bounds or not aligned. QEMU's
//! code memory is RAM, and a system reset leaves it as it is, so a policy
//! stored before `SCB::sys_reset` is there at the next boot, as it would be
//! in flash after a power cycle.

use embedded_storage::nor_flash::{
    check_erase, check_read, check_write, ErrorType, NorFlash, NorFlashErrorKind, ReadNorFlash,
};

/// A reserved region as a NorFlash of `SECTOR`-byte sectors. One exists
/// per region at a time (each is made in `main` only), so nothing else
/// writes it.
pub struct RamFlash<const SECTOR: usize> {
    start: usize,
    len: usize,
}

impl RamFlash<{ 16 * 1024 }> {
    /// The policy storage region: 16 KiB sectors, as the STM32F407's.
    pub fn policy() -> Self {
        extern "C" {
            static __storage_start: u8;
            static __storage_end: u8;
        }
        // Only the symbols' addresses are taken.
        let start = core::ptr::addr_of!(__storage_start) as usize;
        let end = core::ptr::addr_of!(__storage_end) as usize;
        Self {
            start,
            len: end - start,
        }
    }
}

impl RamFlash<4096> {
    /// The boot counter's region: two 4 KiB sectors.
    pub fn boots() -> Self {
        extern "C" {
            static __boots_start: u8;
            static __boots_end: u8;
        }
        let start = core::ptr::addr_of!(__boots_start) as usize;
        let end = core::ptr::addr_of!(__boots_end) as usize;
        Self {
            start,
            len: end - start,
        }
    }
}

impl<const SECTOR: usize> ErrorType for RamFlash<SECTOR> {
    type Error = NorFlashErrorKind;
}

impl<const SECTOR: usize> ReadNorFlash for RamFlash<SECTOR> {
    const READ_SIZE: usize = 1;

    fn read(&mut self, offset: u32, bytes: &mut [u8]) -> Result<(), Self::Error> {
        check_read(self, offset, bytes.len())?;
        let base = self.start + offset as usize;
        for (i, b) in bytes.iter_mut().enumerate() {
            // SAFETY: inside the reserved region (checked above), which no
            // Rust object occupies; volatile so that the reads are not
            // folded away across the reset.
            #[allow(unsafe_code)]
            unsafe {
                *b = core::ptr::read_volatile((base + i) as *const u8)
            };
        }
        Ok(())
    }

    fn capacity(&self) -> usize {
        self.len
    }
}

impl<const SECTOR: usize> NorFlash for RamFlash<SECTOR> {
    const WRITE_SIZE: usize = 4;
    const ERASE_SIZE: usize = SECTOR;

    fn erase(&mut self, from: u32, to: u32) -> Result<(), Self::Error> {
        check_erase(self, from, to)?;
        for at in (self.start + from as usize..self.start + to as usize).step_by(4) {
            // SAFETY: word-aligned (sector-aligned region) and inside it.
            #[allow(unsafe_code)]
            unsafe {
                core::ptr::write_volatile(at as *mut u32, u32::MAX)
            };
        }
        Ok(())
    }

    fn write(&mut self, offset: u32, bytes: &[u8]) -> Result<(), Self::Error> {
        check_write(self, offset, bytes.len())?;
        let base = self.start + offset as usize;
        for (i, &b) in bytes.iter().enumerate() {
            let at = (base + i) as *mut u8;
            // SAFETY: inside the reserved region (checked above). NOR
            // programming only clears bits: the new byte is old AND data.
            #[allow(unsafe_code)]
            unsafe {
                core::ptr::write_volatile(at, core::ptr::read_volatile(at) & b)
            };
        }
        Ok(())
    }
}
