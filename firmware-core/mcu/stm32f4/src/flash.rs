//! The policy storage on the STM32F407's own flash: sectors 1 and 2, the
//! 16 KiB sectors at `0x0800_4000` and `0x0800_8000`, as an
//! `embedded-storage` NorFlash driven through the FLASH registers.
//!
//! Why those two: the core's policy slot needs 32 bytes plus the largest
//! image (4,127 bytes), so a 16 KiB sector holds it with room to spare.
//! The F407's other sectors are 64 KiB (4) and 128 KiB (5–11): sectors 10
//! and 11 would take 256 KiB of flash for 8 KiB of data, and erasing one
//! takes 1–2 s (RM0090/datasheet: 16 KiB typ. 250 ms, max 500 ms at x32;
//! 128 KiB typ. 1 s, max 2 s), during which the node does not tick. Sector
//! 0 must hold the vector table (the boot address), so `memory.x` places
//! `.text` from sector 3 on (`_stext`), leaving sectors 1–2 to the slots;
//! the cost is the rest of sector 0 (16 KiB less the 392-byte vector table).
//!
//! Programming is by 32-bit words (`PSIZE = x32`, for a 2.7–3.6 V supply).
//! While an erase or program runs the CPU stalls on its next flash fetch,
//! so a commit (PolicyCommit, between rollouts only) pauses the node for
//! one sector erase and about 1,000 word programs (16 µs each typ.): about
//! 0.27 s typ., 0.5 s max. The data cache is reset after each operation so
//! reads see the new contents.

use embedded_storage::nor_flash::{
    check_erase, check_read, check_write, ErrorType, NorFlash, NorFlashErrorKind, ReadNorFlash,
};
use stm32f4::stm32f407::FLASH;

/// The first byte of sector 1, where the slots start.
const BASE: usize = 0x0800_4000;
/// Sectors 1 and 2.
const SECTORS: [u8; 2] = [1, 2];
/// Bytes of each.
const SECTOR: usize = 16 * 1024;
/// The FLASH_KEYR unlock sequence (RM0090 §3.6.1).
const KEYS: [u32; 2] = [0x4567_0123, 0xCDEF_89AB];

/// Sectors 1 and 2 of the on-chip flash.
pub struct Sectors {
    flash: FLASH,
}

impl Sectors {
    /// The two sectors, through the FLASH peripheral (the clock setup has
    /// set its wait states already).
    pub fn new(flash: FLASH) -> Self {
        Self { flash }
    }

    fn unlock(&mut self) {
        if self.flash.cr().read().lock().is_locked() {
            for key in KEYS {
                self.flash.keyr().write(|w| w.key().set(key));
            }
        }
    }

    fn lock(&mut self) {
        self.flash.cr().modify(|_, w| w.lock().locked());
    }

    fn wait(&self) {
        while self.flash.sr().read().bsy().bit_is_set() {}
    }

    /// The error flags of the last operation, cleared; `Other` if any was set.
    fn take_errors(&mut self) -> Result<(), NorFlashErrorKind> {
        let sr = self.flash.sr().read();
        let failed = sr.pgserr().is_active()
            || sr.pgperr().is_active()
            || sr.pgaerr().is_active()
            || sr.wrperr().is_active()
            || sr.operr().is_active();
        self.flash.sr().write(|w| {
            w.pgserr()
                .clear()
                .pgperr()
                .clear()
                .pgaerr()
                .clear()
                .wrperr()
                .clear()
                .operr()
                .clear()
                .eop()
                .clear()
        });
        if failed {
            Err(NorFlashErrorKind::Other)
        } else {
            Ok(())
        }
    }

    /// Resets the data cache so that reads see what was just written.
    fn flush_data_cache(&mut self) {
        self.flash.acr().modify(|_, w| w.dcen().clear_bit());
        self.flash.acr().modify(|_, w| w.dcrst().set_bit());
        self.flash.acr().modify(|_, w| w.dcrst().clear_bit());
        self.flash.acr().modify(|_, w| w.dcen().set_bit());
    }
}

impl ErrorType for Sectors {
    type Error = NorFlashErrorKind;
}

impl ReadNorFlash for Sectors {
    const READ_SIZE: usize = 1;

    fn read(&mut self, offset: u32, bytes: &mut [u8]) -> Result<(), Self::Error> {
        check_read(self, offset, bytes.len())?;
        let base = BASE + offset as usize;
        for (i, b) in bytes.iter_mut().enumerate() {
            // SAFETY: inside sectors 1–2 (checked above), which memory.x
            // keeps free of code and data; flash is always readable.
            *b = unsafe { core::ptr::read_volatile((base + i) as *const u8) };
        }
        Ok(())
    }

    fn capacity(&self) -> usize {
        SECTORS.len() * SECTOR
    }
}

impl NorFlash for Sectors {
    const WRITE_SIZE: usize = 4;
    const ERASE_SIZE: usize = SECTOR;

    fn erase(&mut self, from: u32, to: u32) -> Result<(), Self::Error> {
        check_erase(self, from, to)?;
        let first = from as usize / SECTOR;
        let last = to as usize / SECTOR;
        self.unlock();
        let mut result = Ok(());
        for &sector in SECTORS.get(first..last).unwrap_or(&[]) {
            self.wait();
            result = self.take_errors();
            if result.is_err() {
                break;
            }
            // SAFETY: SNB takes any sector number of the device; 1 and 2 exist.
            self.flash
                .cr()
                .modify(|_, w| unsafe { w.ser().set_bit().snb().bits(sector).psize().psize32() });
            self.flash.cr().modify(|_, w| w.strt().set_bit());
            self.wait();
            self.flash.cr().modify(|_, w| w.ser().clear_bit());
            result = self.take_errors();
            if result.is_err() {
                break;
            }
        }
        self.lock();
        self.flush_data_cache();
        result
    }

    fn write(&mut self, offset: u32, bytes: &[u8]) -> Result<(), Self::Error> {
        check_write(self, offset, bytes.len())?;
        self.unlock();
        self.wait();
        let mut result = self.take_errors();
        if result.is_ok() {
            self.flash
                .cr()
                .modify(|_, w| w.pg().set_bit().psize().psize32());
            let base = BASE + offset as usize;
            for (i, word) in bytes.chunks_exact(4).enumerate() {
                // `chunks_exact(4)`: always 4 bytes (0xFF, erased, otherwise).
                let value = u32::from_le_bytes(word.try_into().unwrap_or([0xFF; 4]));
                // SAFETY: word-aligned (checked above) and inside sectors
                // 1–2; with PG set, a word store programs the flash.
                unsafe { core::ptr::write_volatile((base + 4 * i) as *mut u32, value) };
                self.wait();
                result = self.take_errors();
                if result.is_err() {
                    break;
                }
            }
            self.flash.cr().modify(|_, w| w.pg().clear_bit());
        }
        self.lock();
        self.flush_data_cache();
        result
    }
}
