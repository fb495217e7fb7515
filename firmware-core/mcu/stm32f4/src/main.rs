//! The control core's node on an STM32F407 board, over its bxCAN
//! peripheral: the reference hardware of the Cortex-M4F target.
//!
//! No control math lives here. Every 2 ms SysTick release point the frames
//! received since the last one go into `firmware-core`'s node, the node
//! ticks, and its frames go out through CAN1's mailboxes. Between release
//! points the core sleeps in `wfi` and wakes for the CAN interrupts: a
//! received frame is queued by the FIFO 0 interrupt and handed to the node,
//! a mailbox falling empty lets the next frame out. CAN goes through the
//! `embedded_can` traits (bxcan implements them; `firmware-core`'s
//! `Transmitter` and `Node::receive_frame` use them). A late wake skips the
//! release points it missed instead of drifting (counted in [`MISSED`]).
//!
//! The node is the QEMU firmware's (`core-mcu`): capacity 7 dofs × 32
//! kernels × 16 coupling kernels × 3 external dimensions, the upload buffer
//! for the largest such image, classic 8-byte frames. Its flash, RAM and
//! instructions per tick are measured under QEMU by `scripts/mcu-qemu.sh`.
//! Modules: [`clock`] (168 MHz), [`bus`] (pins, bit timing, filters, the
//! interrupts and the transmit pump), [`flash`] (the policy storage in
//! flash sectors 1 and 2: the node loads the last committed policy at
//! boot and stores every commit, so a power cycle needs no new upload),
//! [`rng`] (the session entropy).
//!
//! Control is authenticated (protocol SPEC §9): the node reads its keys
//! from the 96-byte key block the provisioning step wrote to flash sector 3
//! (0x0800C000), never from the firmware image, and draws each boot's
//! session entropy from the RNG. Its policy slots are tagged under the host
//! key ([`UploadMac`]). Without a valid key block, or if the RNG fails, it
//! runs without a key: it refuses every secured command and says so.
//!
//! Build and flash (a debug probe on the board's SWD port):
//!
//! ```text
//! cd firmware-core/mcu/stm32f4 && cargo build --release
//! probe-rs download --chip STM32F407VGTx --binary-format bin --base-address 0x0800C000 keys.bin
//! probe-rs run --chip STM32F407VGTx ../target/thumbv7em-none-eabihf/release/core-stm32f4
//! ```
//!
//! (`keys.bin` is the node's key block, made by
//! `firmware_core::auth::key_block`; flashing the firmware leaves sector 3
//! alone, since the image starts at sector 4.)
#![no_std]
#![no_main]

mod bus;
mod clock;
mod flash;
mod rng;

use core::sync::atomic::{AtomicU32, Ordering};

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_rt::{entry, exception};
use firmware_core::limits::LimitAction;
use firmware_core::node::{Boot, Node, NodeConfig, Security};
use firmware_core::storage::{PolicySlots, UploadMac};
use firmware_core::transmit::Transmitter;
use firmware_core::{Policy, PolicyParams};
use panic_halt as _;
use stm32f4::stm32f407;

/// The node's capacity, as under QEMU.
type BoardPolicy = Policy<7, 32, 16, 3>;
/// The upload buffer: the largest image a [`BoardPolicy`] can hold.
const IMAGE: usize = protocol::policy::max_image_len(PolicyParams::<7, 32, 16, 3>::image_values(
    &BoardPolicy::CAPACITY,
));
/// The node this board runs, its policy in flash sectors 1 and 2, each slot
/// tagged under the host key ([`UploadMac`]), CRC-checked only when the
/// node has no key.
pub type BoardNode = Node<7, 32, 16, 3, IMAGE, PolicySlots<flash::Sectors, Option<UploadMac>>>;
/// One slot per 16 KiB sector.
const SLOT: u32 = 16 * 1024;

/// This core's node number on the bus (0–15).
const NODE: u8 = 1;

/// The node's behaviour: the timeouts of the Linux runner's scenario, in
/// 2 ms ticks. Joint limits are the robot's; none are set here, so the
/// robot's own joint controllers must enforce theirs.
fn config() -> NodeConfig<7> {
    NodeConfig {
        limit_action: LimitAction::Fault,
        ..NodeConfig::new(NODE, protocol::framing::CLASSIC_MTU)
    }
}

/// The control rate.
const RATE_HZ: u32 = 500;
/// SysTick counts of one period at the core clock: 336,000.
const PERIOD: u32 = clock::SYSCLK_HZ / RATE_HZ;
const _: () = assert!(PERIOD <= 0x0100_0000, "SysTick counts 24 bits");

/// Release points so far, counted by the SysTick exception.
static RELEASES: AtomicU32 = AtomicU32::new(0);
/// Release points the loop was too late for.
pub static MISSED: AtomicU32 = AtomicU32::new(0);
/// What the boot loaded, for a debugger: 0 nothing stored, 1 a policy
/// (its sequence number in [`BOOT_SEQUENCE`]), 2 a stored image that is not
/// a policy for this node, 3 the flash could not be read.
pub static BOOT: AtomicU32 = AtomicU32::new(0);
/// The sequence number of the policy loaded at boot.
pub static BOOT_SEQUENCE: AtomicU32 = AtomicU32::new(0);

#[exception]
fn SysTick() {
    RELEASES.fetch_add(1, Ordering::Release);
}

/// Why the node runs without a key, for a debugger: 0 it has its keys, 1 no
/// valid key block in sector 3, 2 the RNG failed.
pub static NO_KEY: AtomicU32 = AtomicU32::new(0);

/// The node's keys from the key block in sector 3 and a boot's entropy from
/// the RNG, or no key (and why, in [`NO_KEY`]).
fn security(rcc: &stm32f407::RCC, rng: stm32f407::RNG) -> (Security, Option<UploadMac>) {
    extern "C" {
        static __keys_start: [u8; firmware_core::auth::KEY_BLOCK_LEN];
    }
    // SAFETY: memory.x puts this symbol at sector 3, which the firmware
    // image never occupies; it is only read, and flash is always readable.
    #[allow(unsafe_code)]
    let block = unsafe { core::ptr::read_volatile(core::ptr::addr_of!(__keys_start)) };
    let without_key = |why| {
        NO_KEY.store(why, Ordering::Relaxed);
        let security = Security::Secured {
            keys: None,
            entropy: 0,
        };
        (security, None)
    };
    let Ok((keys, seed)) = firmware_core::auth::read_key_block(&block) else {
        return without_key(1);
    };
    let Ok(drawn) = rng::entropy(rcc, rng) else {
        return without_key(2);
    };
    // The block's seed mixed in under the core key, as the QEMU build
    // mixes its boot count: a weak draw still differs per board.
    let entropy = firmware_core::auth::boot_entropy(&keys, seed ^ drawn, (drawn >> 32) as u32);
    let slots = UploadMac::new(keys.of(protocol::secoc::Role::Host));
    (
        Security::Secured {
            keys: Some(keys),
            entropy,
        },
        Some(slots),
    )
}

/// Nothing more can be done without the peripherals or the bus: sleep.
fn halt() -> ! {
    loop {
        cortex_m::asm::wfi();
    }
}

#[entry]
fn main() -> ! {
    let (Some(mut core), Some(dp)) = (
        cortex_m::Peripherals::take(),
        stm32f407::Peripherals::take(),
    ) else {
        halt()
    };
    clock::to_168_mhz(&dp.RCC, &dp.FLASH);
    if bus::start(&dp.RCC, &dp.GPIOA, dp.CAN1, NODE).is_err() {
        halt()
    }
    let (security, slot_auth) = security(&dp.RCC, dp.RNG);
    let Ok(slots) = PolicySlots::new(flash::Sectors::new(dp.FLASH), slot_auth, 0, SLOT) else {
        halt()
    };
    // Built in place, then loaded (a returned node would be a second copy
    // on the stack).
    let mut node = BoardNode::empty_secured(config(), slots, security);
    let (boot, sequence) = match node.load_stored() {
        Boot::Empty => (0, 0),
        Boot::Loaded(stored) => (1, stored.sequence),
        Boot::NotAPolicy(stored) => (2, stored.sequence),
        _ => (3, 0),
    };
    BOOT.store(boot, Ordering::Relaxed);
    BOOT_SEQUENCE.store(sequence, Ordering::Relaxed);
    let mut transmitter = Transmitter::new();

    core.SYST.set_clock_source(SystClkSource::Core);
    core.SYST.set_reload(PERIOD - 1);
    core.SYST.clear_current();
    core.SYST.enable_interrupt();
    core.SYST.enable_counter();

    let mut next = 0u32;
    loop {
        // Until release point `next`: take frames in, let frames out.
        loop {
            bus::deliver(&mut node, next);
            bus::pump(&mut node, &mut transmitter);
            // Checked and slept with interrupts masked: an interrupt that
            // comes between the two still ends the sleep.
            let released = cortex_m::interrupt::free(|_| {
                let released = RELEASES.load(Ordering::Acquire) > next;
                if !released {
                    cortex_m::asm::wfi();
                }
                released
            });
            if released {
                break;
            }
        }
        let now = RELEASES.load(Ordering::Acquire).wrapping_sub(1);
        MISSED.fetch_add(now.wrapping_sub(next), Ordering::Relaxed);
        bus::deliver(&mut node, now);
        node.tick(now);
        bus::pump(&mut node, &mut transmitter);
        next = now.wrapping_add(1);
    }
}
