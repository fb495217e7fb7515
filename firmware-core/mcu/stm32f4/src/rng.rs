//! Session entropy from the STM32F407's true random number generator (RNG,
//! clocked at 48 MHz from the PLL's Q output, see [`crate::clock`]).
//!
//! Every boot draws its session numbers from here, so a session recorded
//! before a reset cannot be replayed after it. The generator flags a seed
//! or clock error in its status register; a draw during one is refused, and
//! the node then runs without a key rather than with guessable sessions.

use stm32f4::stm32f407::{RCC, RNG};

/// Why no entropy could be drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RngError {
    /// The generator reported a seed error (its noise source failed).
    Seed,
    /// The generator reported a clock error (its 48 MHz clock is too slow).
    Clock,
    /// No value became ready in the time a draw takes many times over.
    Timeout,
}

/// Polls before a draw is given up: a value takes 40 cycles of the 48 MHz
/// clock, about 140 core cycles at 168 MHz, so this is ample.
const POLLS: u32 = 100_000;

/// 64 bits from the generator: two 32-bit draws.
pub fn entropy(rcc: &RCC, rng: RNG) -> Result<u64, RngError> {
    rcc.ahb2enr().modify(|_, w| w.rngen().set_bit());
    rng.cr().modify(|_, w| w.rngen().set_bit());
    let draw = || {
        for _ in 0..POLLS {
            let sr = rng.sr().read();
            if sr.secs().bit_is_set() {
                return Err(RngError::Seed);
            }
            if sr.cecs().bit_is_set() {
                return Err(RngError::Clock);
            }
            if sr.drdy().bit_is_set() {
                return Ok(rng.dr().read().rndata().bits());
            }
        }
        Err(RngError::Timeout)
    };
    // The first value, drawn right after the generator starts, is thrown
    // away: two more draws cost nothing at boot.
    let _ = draw()?;
    let high = draw()?;
    let low = draw()?;
    rng.cr().modify(|_, w| w.rngen().clear_bit());
    Ok((u64::from(high) << 32) | u64::from(low))
}
