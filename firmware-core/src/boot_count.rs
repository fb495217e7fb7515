//! A boot counter in NorFlash that never gives the same number twice, power
//! cuts included: what a core without a random source (the QEMU board; a
//! board without a provisioned RNG) mixes into its session entropy
//! ([`crate::auth::boot_entropy`]), so that no two boots draw the same
//! session numbers and a session recorded on one boot cannot be replayed on
//! the next.
//!
//! Two sectors of the flash's erase size hold a log of 8-byte records,
//! `count (u32 LE) ‖ !count (u32 LE)`; a record whose second word is not the
//! first's complement (a program or an erase cut short) is ignored. The
//! current count is the largest valid record. [`BootCounter::advance`]
//! programs the next count after the last record of that sector, reads it
//! back, and only then returns it: a cut before that leaves no valid record
//! of it, and the next boot takes the same number, which was never used.
//! When the sector is full the next count goes to the start of the other
//! sector (erased first), and only then is the full one erased, so a valid
//! record of the latest count exists at every step. Tested with 10,000
//! random cuts (`tests/boot_count.rs`).

use embedded_storage::nor_flash::{NorFlash, NorFlashError};

use crate::storage::StorageError;

/// Bytes of a record.
pub const RECORD: usize = 8;

/// The counter over the two sectors from `base` of a NorFlash `F`.
#[derive(Debug)]
pub struct BootCounter<F> {
    flash: F,
    base: u32,
}

impl<F: NorFlash> BootCounter<F> {
    /// The counter in the two erase sectors at `base` of `flash`.
    pub fn new(flash: F, base: u32) -> Result<Self, StorageError> {
        let sector = F::ERASE_SIZE;
        let fits = u64::from(base) + 2 * sector as u64 <= flash.capacity() as u64;
        let aligned = F::READ_SIZE > 0
            && F::WRITE_SIZE > 0
            && RECORD % F::READ_SIZE == 0
            && RECORD % F::WRITE_SIZE == 0
            && sector >= RECORD
            && base as usize % sector == 0;
        if !(fits && aligned) {
            return Err(StorageError::Geometry);
        }
        Ok(Self { flash, base })
    }

    fn at(&self, sector: u32, slot: u32) -> u32 {
        self.base + sector * F::ERASE_SIZE as u32 + slot * RECORD as u32
    }

    fn read(&mut self, at: u32) -> Result<[u8; RECORD], StorageError> {
        let mut r = [0u8; RECORD];
        self.flash
            .read(at, &mut r)
            .map_err(|e| StorageError::Flash(e.kind()))?;
        Ok(r)
    }

    fn record(r: &[u8; RECORD]) -> (u32, u32) {
        let (a, b) = r.split_at(4);
        let word = |w: &[u8]| u32::from_le_bytes(w.try_into().unwrap_or([0xFF; 4]));
        (word(a), word(b))
    }

    /// The count after the largest valid one (1 on a fresh flash), written
    /// and read back before it is returned.
    pub fn advance(&mut self) -> Result<u32, StorageError> {
        let slots = (F::ERASE_SIZE / RECORD) as u32;
        let mut best: Option<(u32, u32)> = None;
        let mut last_used = [None::<u32>; 2];
        for sector in 0..2u32 {
            for slot in 0..slots {
                let (a, b) = Self::record(&self.read(self.at(sector, slot))?);
                if a == u32::MAX && b == u32::MAX {
                    continue;
                }
                if let Some(l) = last_used.get_mut(sector as usize) {
                    *l = Some(slot);
                }
                if b == !a && best.is_none_or(|(c, _)| a > c) {
                    best = Some((a, sector));
                }
            }
        }
        let count = best
            .map_or(0, |(c, _)| c)
            .checked_add(1)
            .filter(|c| *c < u32::MAX)
            .ok_or(StorageError::SequenceExhausted)?;
        let sector = best.map_or(0, |(_, s)| s);
        let next = last_used
            .get(sector as usize)
            .copied()
            .flatten()
            .map_or(0, |s| s + 1);
        let mut record = [0u8; RECORD];
        let (a, b) = record.split_at_mut(4);
        a.copy_from_slice(&count.to_le_bytes());
        b.copy_from_slice(&(!count).to_le_bytes());
        let flash_error = |e: F::Error| StorageError::Flash(e.kind());
        let (target, full) = if next < slots {
            (self.at(sector, next), None)
        } else {
            // Full: the other sector, erased, takes the count first.
            let other = 1 - sector;
            let start = self.at(other, 0);
            self.flash
                .erase(start, start + F::ERASE_SIZE as u32)
                .map_err(flash_error)?;
            (start, Some(sector))
        };
        self.flash.write(target, &record).map_err(flash_error)?;
        if self.read(target)? != record {
            return Err(StorageError::Verify);
        }
        if let Some(full) = full {
            let start = self.at(full, 0);
            self.flash
                .erase(start, start + F::ERASE_SIZE as u32)
                .map_err(flash_error)?;
        }
        Ok(count)
    }

    /// The flash, given back.
    pub fn into_flash(self) -> F {
        self.flash
    }
}
