//! The control core on a Cortex-M4F, run under QEMU's `mps2-an386`.
//!
//! No control math lives here: it runs `firmware-core`'s 7-DOF, 31-kernel,
//! 13-coupling-kernel benchmark policy (capacity 7 × 32 × 16 × 3) for 1,500
//! ticks with the same perturbed observations the host tests use, hashes
//! every command's bits (FNV-1a) and prints the hash over semihosting for the
//! test command to compare with the host's. Around the ticks it reads
//! SysTick, which under `-icount shift=0` counts instructions (calibrated
//! against `cortex_m::asm::delay`), and it measures its stack high-water mark.
#![no_std]
#![no_main]

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use panic_semihosting as _;

#[path = "../../tests/common/mod.rs"]
mod common;

/// Bytes below the initial stack pointer painted to find the high-water mark.
const PAINTED: usize = 96 * 1024;
const PAINT: u32 = 0xDEAD_BEEF;
/// Initial stack pointer: the end of RAM in `memory.x`.
const STACK_TOP: usize = 0x2040_0000;

/// Fills the stack below the current frame with a pattern. Never inlined:
/// the stack pointer read here must lie below every live local of `main`.
#[inline(never)]
fn paint() -> usize {
    let top = (cortex_m::register::msp::read() as usize - 256) & !3;
    let bottom = top - PAINTED;
    let mut p = bottom;
    while p < top {
        // SAFETY: below the current stack frame, inside RAM, unused yet.
        #[allow(unsafe_code)]
        unsafe {
            core::ptr::write_volatile(p as *mut u32, PAINT)
        };
        p += 4;
    }
    bottom
}

/// Bytes of the painted region that were written since.
fn used(bottom: usize) -> usize {
    let mut p = bottom;
    // SAFETY: reads the region painted above.
    #[allow(unsafe_code)]
    while p < bottom + PAINTED && unsafe { core::ptr::read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    bottom + PAINTED - p
}

fn elapsed(before: u32, after: u32) -> u32 {
    // SysTick counts down over 24 bits.
    before.wrapping_sub(after) & 0x00FF_FFFF
}

/// Ends the QEMU run with `status`; on hardware without a debugger attached
/// the semihosting call does not return, so the core sleeps.
fn exit(status: debug::ExitStatus) -> ! {
    debug::exit(status);
    loop {
        cortex_m::asm::wfi();
    }
}

#[entry]
fn main() -> ! {
    let Some(mut core) = cortex_m::Peripherals::take() else {
        exit(debug::EXIT_FAILURE)
    };
    core.SYST.set_clock_source(SystClkSource::Core);
    core.SYST.set_reload(0x00FF_FFFF);
    core.SYST.clear_current();
    core.SYST.enable_counter();
    let bottom = paint();

    // Calibration: `delay(n)` runs about n instructions.
    let before = SYST::get_current();
    cortex_m::asm::delay(1_000_000);
    let per_million = elapsed(before, SYST::get_current());

    // The benchmark parameters, built at this build's capacity.
    let small = common::params_in::<7, 32, 16, 3>(7, 31, 13, 3, 1.5);
    let Ok(mut policy) = firmware_core::Policy::new(small) else {
        hprintln!("the benchmark policy is invalid");
        exit(debug::EXIT_FAILURE)
    };
    let before = SYST::get_current();
    let hash = common::command_hash(&mut policy, 1500);
    let total = elapsed(before, SYST::get_current());

    let stack = used(bottom);
    let main_frame = STACK_TOP - (bottom + PAINTED + 256);
    hprintln!("hash {:016x}", hash);
    hprintln!(
        "calibration: {} SysTick counts per 1,000,000 delay instructions",
        per_million
    );
    hprintln!(
        "1500 ticks (with observations and hashing): {} SysTick counts",
        total
    );
    hprintln!(
        "size_of: Policy<7,32,16,3> {} bytes, its PolicyParams {} bytes",
        core::mem::size_of::<firmware_core::Policy<7, 32, 16, 3>>(),
        core::mem::size_of::<firmware_core::PolicyParams<7, 32, 16, 3>>()
    );
    hprintln!(
        "main's frame (fixture, parameters, policy): {} bytes",
        main_frame
    );
    hprintln!(
        "stack below main (ticks, hashing): {} bytes of {} painted",
        stack,
        PAINTED
    );
    let deepest = bottom + PAINTED - stack;
    let stack_total = STACK_TOP - deepest;
    let image = linker_image();
    let ram = image.static_ram + stack_total;
    let per_tick = u64::from(total) * 1_000_000 / u64::from(per_million.max(1)) / 1500;
    hprintln!(
        "flash {} bytes; RAM {} bytes ({} static + {} stack high-water)",
        image.flash,
        ram,
        image.static_ram,
        stack_total
    );
    hprintln!(
        "figures: instructions_per_tick={} ram_bytes={} flash_bytes={}",
        per_tick,
        ram,
        image.flash
    );
    exit(debug::EXIT_SUCCESS)
}

/// What the linker placed, from `cortex-m-rt`'s section symbols.
struct LinkerImage {
    /// Vectors, code, read-only data and the initial values of `.data`.
    flash: usize,
    /// `.data` and `.bss`.
    static_ram: usize,
}

fn linker_image() -> LinkerImage {
    extern "C" {
        static __sidata: u8;
        static __sdata: u8;
        static __edata: u8;
        static __sbss: u8;
        static __ebss: u8;
    }
    // Only the symbols' addresses are taken; nothing is read through them.
    let (sidata, sdata, edata, sbss, ebss) = (
        core::ptr::addr_of!(__sidata) as usize,
        core::ptr::addr_of!(__sdata) as usize,
        core::ptr::addr_of!(__edata) as usize,
        core::ptr::addr_of!(__sbss) as usize,
        core::ptr::addr_of!(__ebss) as usize,
    );
    LinkerImage {
        flash: sidata + (edata - sdata),
        static_ram: (edata - sdata) + (ebss - sbss),
    }
}
