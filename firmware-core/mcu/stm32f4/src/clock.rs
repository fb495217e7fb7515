//! The STM32F407's clock tree at full speed: 168 MHz from an 8 MHz crystal.
//!
//! HSE 8 MHz (the STM32F4DISCOVERY's crystal) → PLL: `/M` 8 = 1 MHz,
//! `×N` 336 = 336 MHz, `/P` 2 = 168 MHz system clock, `/Q` 7 = 48 MHz for
//! USB. AHB 168 MHz, APB1 `/4` = 42 MHz (its maximum; bxCAN's clock), APB2
//! `/2` = 84 MHz. Flash at 168 MHz and 3.3 V needs 5 wait states. A board
//! with another crystal changes [`HSE_HZ`] and `PLL_M`.

use stm32f4::stm32f407::{FLASH, RCC};

/// The crystal.
pub const HSE_HZ: u32 = 8_000_000;
const PLL_M: u8 = 8;
const PLL_N: u16 = 336;
const PLL_P: u32 = 2;
const PLL_Q: u8 = 7;

/// The core clock, and SysTick's.
pub const SYSCLK_HZ: u32 = HSE_HZ / PLL_M as u32 * PLL_N as u32 / PLL_P;
/// The APB1 bus clock that drives bxCAN.
pub const APB1_HZ: u32 = SYSCLK_HZ / 4;

const _: () = assert!(SYSCLK_HZ == 168_000_000);
const _: () = assert!(APB1_HZ == 42_000_000);
const _: () = assert!(HSE_HZ / PLL_M as u32 * PLL_N as u32 / PLL_Q as u32 == 48_000_000);

/// Switches the system clock from the 16 MHz HSI to the PLL on the crystal.
/// Spins while an oscillator starts: without a crystal the board stays here.
pub fn to_168_mhz(rcc: &RCC, flash: &FLASH) {
    rcc.cr().modify(|_, w| w.hseon().set_bit());
    while rcc.cr().read().hserdy().bit_is_clear() {}
    // SAFETY: the PLL is off (reset state), and M, N and Q are in their
    // documented ranges (2–63, 50–432, 2–15), checked above by the
    // resulting frequencies.
    #[allow(unsafe_code)]
    rcc.pllcfgr().write(|w| unsafe {
        w.pllm()
            .bits(PLL_M)
            .plln()
            .bits(PLL_N)
            .pllq()
            .bits(PLL_Q)
            .pllp()
            .div2()
            .pllsrc()
            .hse()
    });
    rcc.cr().modify(|_, w| w.pllon().set_bit());
    // Wait states before the clock rises, not after.
    flash.acr().modify(|_, w| {
        w.latency()
            .ws5()
            .prften()
            .set_bit()
            .icen()
            .set_bit()
            .dcen()
            .set_bit()
    });
    while flash.acr().read().latency().bits() != 5 {}
    rcc.cfgr()
        .modify(|_, w| w.hpre().div1().ppre1().div4().ppre2().div2());
    while rcc.cr().read().pllrdy().bit_is_clear() {}
    rcc.cfgr().modify(|_, w| w.sw().pll());
    while !rcc.cfgr().read().sws().is_pll() {}
}
