//! The control core's node on a Cortex-M4F, run under QEMU's `mps2-an386`.
//!
//! No control math lives here, and no CAN peripheral (QEMU models none for
//! this board): the frame script (`firmware-core/tests/frame-script.bin`,
//! generated on the host from the protocol crate) stands in for the bus. At
//! each 2 ms SysTick release point the frames scripted for that tick go into
//! `firmware-core`'s [`Node`](firmware_core::node::Node) (the handshake, the
//! segmented upload of the 7-DOF, 31-kernel, 13-coupling-kernel benchmark
//! policy, `Arm`, `StartRollout`, the perturbed observations of the
//! golden-hash rollout and host heartbeats), the node ticks, and its frames
//! are taken out as a CAN driver takes them. The firmware hashes every
//! command of the rollout and every frame sent (FNV-1a) and prints both over
//! semihosting for the test command to compare with the host's replay of the
//! same script.
//!
//! Around each tick it reads SysTick, which under `-icount shift=0` counts
//! instructions (calibrated against `cortex_m::asm::delay`), counts ticks
//! whose work ran into the next release point (overruns) apart from ticks
//! the emulator woke late, and it measures its flash, static RAM and stack
//! high-water mark. The
//! board's CAN glue is the `core-stm32f4` crate beside this one.
//!
//! The node keeps its policy in a RAM-backed NorFlash ([`storage`]) through
//! `firmware-core`'s two policy slots. The first boot finds the storage
//! empty, runs the script (whose commit stores the benchmark policy),
//! prints what it stored and resets the system; the second boot must load
//! that policy, and prints it and the commands hash of a rollout of the
//! loaded policy, which the test command checks against the first boot's
//! and the golden hash.
#![no_std]
#![no_main]

mod storage;

use core::sync::atomic::{AtomicU32, Ordering};
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_rt::{entry, exception};
use cortex_m_semihosting::{debug, hprintln};
#[cfg(feature = "defmt")]
use defmt_rtt as _;
use panic_semihosting as _;

use core_fixtures::frame_script::{bench_config, Replay, Script, IMAGE};
use firmware_core::node::{Boot, Node};
use firmware_core::storage::{PolicySlots, StoredPolicy, UploadMac};
use storage::RamFlash;

/// The benchmark node (`core_fixtures::frame_script::BenchNode`) with its
/// policy in the two 16 KiB slots of the RAM-backed NorFlash, each slot
/// tagged from the upload's image tag when the node has keys
/// ([`UploadMac`]), CRC-checked only when not.
type McuNode = Node<7, 32, 16, 3, IMAGE, PolicySlots<RamFlash<{ 16 * 1024 }>, Option<UploadMac>>>;
/// One slot: a 16 KiB sector, as on the STM32F407.
const SLOT: u32 = 16 * 1024;
/// Ticks of the golden-hash rollout.
const ROLLOUT_TICKS: u32 = 1500;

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

/// Release points so far, counted by the SysTick exception.
static RELEASES: AtomicU32 = AtomicU32::new(0);

#[exception]
fn SysTick() {
    RELEASES.fetch_add(1, Ordering::Release);
}

/// SysTick counts in one 2 ms period. Under QEMU's `-icount shift=0` one
/// instruction is 1 ns of virtual time, so `per_million` counts are 1 ms; on
/// a board SysTick runs at the core clock and this is `2 ms × f_core`
/// (336,000 at 168 MHz).
fn period_counts(per_million: u32) -> u32 {
    (2 * per_million).clamp(2, 0x0100_0000)
}

/// Sleeps until release point `t + 1`. The check and the sleep happen with
/// interrupts masked, so a release between them still wakes the core.
fn wait_for_release(t: u32) {
    loop {
        let released = cortex_m::interrupt::free(|_| {
            let released = RELEASES.load(Ordering::Acquire) > t;
            if !released {
                cortex_m::asm::wfi();
            }
            released
        });
        if released {
            return;
        }
    }
}

/// The scripted bus: what a trainer and a camera send the node, frame by frame.
#[cfg(not(feature = "secured"))]
static SCRIPT: &[u8] = include_bytes!("../../tests/frame-script.bin");
/// The same session secured with the test keys (feature `secured`).
#[cfg(feature = "secured")]
static SCRIPT: &[u8] = include_bytes!("../../tests/frame-script-secured.bin");

/// The node's security: the unauthenticated protocol, or (feature
/// `secured`) the keys and entropy seed of the key block that the
/// provisioning step wrote to the key flash area. An unprovisioned or
/// damaged area leaves the node without a key: it refuses every secured
/// command and says so. With keys, the policy slots are tagged under the
/// host key.
///
/// The session entropy is not the key block's seed itself, which would
/// give every boot the same session numbers (and let a session recorded on
/// one boot be replayed after a reset): the board has no random source, so
/// the boot counter in its own flash area advances first, is written back,
/// and the entropy is the CMAC under the core key of the seed and that
/// count ([`firmware_core::auth::boot_entropy`]). A counter that cannot be
/// advanced leaves the node without a key.
fn security() -> (firmware_core::node::Security, Option<UploadMac>) {
    if cfg!(not(feature = "secured")) {
        return (firmware_core::node::Security::Insecure, None);
    }
    extern "C" {
        static __keys_start: [u8; firmware_core::auth::KEY_BLOCK_LEN];
    }
    // SAFETY: the linker script reserves the key flash area at this symbol;
    // it is only read, and flash is always readable.
    #[allow(unsafe_code)]
    let block = unsafe { core::ptr::read_volatile(core::ptr::addr_of!(__keys_start)) };
    match firmware_core::auth::read_key_block(&block) {
        Ok((keys, seed)) => {
            let boot = firmware_core::boot_count::BootCounter::new(RamFlash::boots(), 0)
                .and_then(|mut counter| counter.advance());
            let Ok(boot) = boot else {
                hprintln!("no key: the boot counter cannot be advanced");
                let security = firmware_core::node::Security::Secured {
                    keys: None,
                    entropy: 0,
                };
                return (security, None);
            };
            hprintln!("boot count {}: session entropy from it", boot);
            let entropy = firmware_core::auth::boot_entropy(&keys, seed, boot);
            let slots = UploadMac::new(keys.of(protocol::secoc::Role::Host));
            let security = firmware_core::node::Security::Secured {
                keys: Some(keys),
                entropy,
            };
            (security, Some(slots))
        }
        Err(error) => {
            hprintln!("no key: {}", error);
            let security = firmware_core::node::Security::Secured {
                keys: None,
                entropy: 0,
            };
            (security, None)
        }
    }
}

/// Instructions per tick, from SysTick counts, over a class of ticks.
#[derive(Default)]
struct Work {
    ticks: u32,
    total: u64,
    worst: u32,
    worst_at: u32,
}

/// Per-tick log (feature `tick-log`): each rollout tick's script tick and
/// its instructions in the three measured phases (frames in, node tick,
/// frames out), kept in RAM during the run and printed after it, so that the
/// printing does not disturb the ticks it measures.
#[cfg(feature = "tick-log")]
struct TickLog {
    entries: [(u32, [u32; 3]); LOGGED],
    len: usize,
}
/// Rollout ticks the log holds: the script's rollout and a few more.
#[cfg(feature = "tick-log")]
const LOGGED: usize = ROLLOUT_TICKS as usize + 8;

#[cfg(feature = "tick-log")]
impl TickLog {
    fn add(&mut self, t: u32, phases: [u32; 3]) {
        if let Some(e) = self.entries.get_mut(self.len) {
            *e = (t, phases);
            self.len += 1;
        }
    }
}

impl Work {
    fn add(&mut self, counts: u32, t: u32) {
        self.ticks += 1;
        self.total += u64::from(counts);
        if counts > self.worst {
            self.worst = counts;
            self.worst_at = t;
        }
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

    let parsed = Script::parse(SCRIPT).inspect_err(|_error| {
        #[cfg(feature = "defmt")]
        defmt::error!("the frame script is damaged");
    });
    let Ok(script) = parsed else {
        hprintln!("the frame script is damaged");
        exit(debug::EXIT_FAILURE)
    };
    let (security, slot_auth) = security();
    let Ok(slots) = PolicySlots::new(RamFlash::policy(), slot_auth, 0, SLOT) else {
        hprintln!("the storage region does not hold two slots");
        exit(debug::EXIT_FAILURE)
    };
    // Built in place, then loaded: `with_storage`'s returned node would be
    // one more copy of it in this frame.
    let mut node = McuNode::empty_secured(bench_config(), slots, security);
    // The boot's load reads both slots and checks their CRC and, with keys,
    // their tags over the whole image: measured, not budgeted (it is not
    // in the control loop).
    let before = SYST::get_current();
    let boot = node.load_stored();
    let load =
        u64::from(elapsed(before, SYST::get_current())) * 1_000_000 / u64::from(per_million.max(1));
    match boot {
        Boot::Empty => hprintln!("boot 1: the policy storage is empty"),
        Boot::Loaded(stored) => {
            hprintln!(
                "boot 2: loading the stored policy took {} instructions",
                load
            );
            second_boot(&node, stored)
        }
        other => {
            hprintln!("boot: unexpected storage state {:?}", other);
            exit(debug::EXIT_FAILURE)
        }
    }
    let mut replay = Replay::new(&script);
    let period = period_counts(per_million);
    core.SYST.set_reload(period - 1);
    core.SYST.clear_current();
    core.SYST.enable_interrupt();

    // Ticks of the rollout (the node ran the policy) and all the others
    // (handshake, upload, arming), measured apart: the budget is the
    // control tick's; the upload's commit is the costliest tick of all.
    let mut running = Work::default();
    let mut other = Work::default();
    let mut overruns = 0u32;
    let mut late = 0u32;
    let mut phases = [0u64; 4];
    let mut idle_worst = 0u32;
    #[cfg(feature = "tick-log")]
    let log = {
        static mut LOG: TickLog = TickLog {
            entries: [(0, [0; 3]); LOGGED],
            len: 0,
        };
        // SAFETY: `main` runs once and is the only user of the log.
        #[allow(unsafe_code)]
        unsafe {
            &mut *core::ptr::addr_of_mut!(LOG)
        }
    };
    for t in 0..script.ticks() {
        wait_for_release(t);
        let woke = RELEASES.load(Ordering::Acquire);
        let start = SYST::get_current();
        replay.deliver(&mut node, t);
        let delivered = SYST::get_current();
        let tick = node.tick(t);
        let ticked = SYST::get_current();
        // Hashing what came out is the test's work, not the node's: it is
        // read apart and left out of the tick's instructions.
        replay.record(&node, &tick);
        let recorded = SYST::get_current();
        Replay::take_frames(&mut node);
        let end = SYST::get_current();
        // The command is out: the rest of the period is idle time, some of
        // which the node uses for the next tick's work (`Node::idle`).
        node.idle(t);
        idle_worst = idle_worst.max(end.wrapping_sub(SYST::get_current()));
        // A tick starts a few counts after its release point. One that
        // starts later than half a period after it was woken late: under
        // QEMU's `-icount` only the emulator does that (while the core
        // sleeps, virtual time follows the host's clock, which a loaded
        // host overshoots), not this firmware, whose ticks take well under
        // 1 % of the period.
        let since_release = (period - 1).saturating_sub(start);
        let late_start = woke > t + 1 || since_release > period / 2;
        if late_start {
            late += 1;
        }
        // SysTick counts down and reloads at each release point: a release
        // during a tick that started on time means its work overran the
        // period; one started late is left out of the figures.
        if RELEASES.load(Ordering::Acquire) > woke {
            if !late_start {
                overruns += 1;
            }
        } else {
            let counts = start.wrapping_sub(ticked) + recorded.wrapping_sub(end);
            if tick.ran_policy {
                running.add(counts, t);
                phases[0] += u64::from(start.wrapping_sub(delivered));
                phases[1] += u64::from(delivered.wrapping_sub(ticked));
                phases[2] += u64::from(recorded.wrapping_sub(end));
                phases[3] += u64::from(ticked.wrapping_sub(recorded));
                #[cfg(feature = "tick-log")]
                log.add(
                    t,
                    [
                        start.wrapping_sub(delivered),
                        delivered.wrapping_sub(ticked),
                        recorded.wrapping_sub(end),
                    ],
                );
            } else {
                other.add(counts, t);
            }
        }
    }
    core.SYST.disable_interrupt();
    let instructions = |counts: u64| counts * 1_000_000 / u64::from(per_million.max(1));
    let mean = |w: &Work| instructions(w.total) / u64::from(w.ticks.max(1));

    #[cfg(feature = "tick-log")]
    for (t, [frames_in, node_tick, frames_out]) in log.entries.iter().take(log.len) {
        hprintln!(
            "tick-log {} in {} tick {} out {} total {}",
            t,
            instructions(u64::from(*frames_in)),
            instructions(u64::from(*node_tick)),
            instructions(u64::from(*frames_out)),
            instructions(u64::from(frames_in + node_tick + frames_out))
        );
    }
    #[cfg(feature = "tick-log")]
    {
        // Free-running again: the parts are measured without release points.
        core.SYST.set_reload(0x00FF_FFFF);
        core.SYST.clear_current();
        profile_parts(&node, per_million);
    }
    let stack = used(bottom);
    let main_frame = STACK_TOP - (bottom + PAINTED + 256);
    let stats = node.stats();
    let auth = node.auth_stats();
    hprintln!(
        "auth: {} secured messages accepted, {} bad MACs, {} stale, {} refused without a key",
        auth.accepted,
        auth.bad_mac,
        auth.stale,
        auth.no_key
    );
    hprintln!("commands hash {:016x}", replay.command_hash);
    hprintln!("frames hash {:016x}", replay.frame_hash);
    hprintln!(
        "node: {} frames in, {} out; {} policy ticks; uploads {} accepted, {} rejected; {} rollouts; {} bad frames, {} stale, {} dropped",
        script.frames().count(),
        replay.frames_out,
        replay.policy_ticks,
        stats.uploads_accepted,
        stats.uploads_rejected,
        stats.rollouts,
        stats.bad_frames,
        stats.stale,
        stats.dropped_out
    );
    hprintln!(
        "calibration: {} SysTick counts per 1,000,000 delay instructions",
        per_million
    );
    hprintln!(
        "{} ticks paced by SysTick every {} counts: {} overran, {} started late",
        script.ticks(),
        period,
        overruns,
        late
    );
    let per = |counts: u64| instructions(counts) / u64::from(running.ticks.max(1));
    hprintln!(
        "rollout ticks (frames in, node tick, frames out): {} of them, {} instructions mean, {} worst (tick {})",
        running.ticks,
        mean(&running),
        instructions(u64::from(running.worst)),
        running.worst_at
    );
    hprintln!(
        "  of which, mean: frames in {}, node tick {}, frames out {}; hashing them (not counted) {}",
        per(phases[0]),
        per(phases[1]),
        per(phases[2]),
        per(phases[3])
    );
    hprintln!(
        "idle work ahead: {} instructions worst",
        instructions(u64::from(idle_worst))
    );
    hprintln!(
        "other ticks: {} of them, {} instructions mean, {} worst (tick {})",
        other.ticks,
        mean(&other),
        instructions(u64::from(other.worst)),
        other.worst_at
    );
    hprintln!(
        "size_of: Node {} bytes (upload buffer {} bytes), its Policy<7,32,16,3> {} bytes",
        core::mem::size_of::<McuNode>(),
        IMAGE,
        core::mem::size_of::<firmware_core::Policy<7, 32, 16, 3>>()
    );
    hprintln!("main's frame (node, script replay): {} bytes", main_frame);
    hprintln!(
        "stack below main (frames, ticks, upload commit): {} bytes of {} painted",
        stack,
        PAINTED
    );
    let deepest = bottom + PAINTED - stack;
    let stack_total = STACK_TOP - deepest;
    let image = linker_image();
    // The script stands in for the bus and is not part of a board's firmware.
    let flash = image.flash - SCRIPT.len();
    let ram = image.static_ram + stack_total;
    let per_tick = instructions(u64::from(running.worst));
    hprintln!(
        "flash {} bytes (and the {}-byte frame script); RAM {} bytes ({} static + {} stack high-water)",
        flash,
        SCRIPT.len(),
        ram,
        image.static_ram,
        stack_total
    );
    hprintln!(
        "figures: instructions_per_tick={} instructions_mean={} instructions_other_worst={} overruns={} late_starts={} policy_ticks={} ram_bytes={} static_bytes={} stack_bytes={} flash_bytes={}",
        per_tick,
        mean(&running),
        instructions(u64::from(other.worst)),
        overruns,
        late,
        replay.policy_ticks,
        ram,
        image.static_ram,
        stack_total,
        flash
    );
    #[cfg(feature = "defmt")]
    defmt::info!(
        "commands {=u64:x}, frames {=u64:x}; {=u64} instructions per tick worst, {=u32} overruns; RAM {=usize} B, flash {=usize} B",
        replay.command_hash,
        replay.frame_hash,
        per_tick,
        overruns,
        ram,
        flash
    );
    let Some(stored) = node.stored() else {
        hprintln!("boot 1: the committed policy was not stored");
        exit(debug::EXIT_FAILURE)
    };
    hprintln!(
        "boot 1: stored policy sequence {} image_crc {:08x}; resetting",
        stored.sequence,
        stored.image_crc
    );
    cortex_m::peripheral::SCB::sys_reset()
}

/// The boot after the reset: the stored policy is the active one. Its
/// identity and a rollout's commands hash go to the test command. Not
/// inlined, so that its policy stays out of `main`'s frame.
#[inline(never)]
fn second_boot(node: &McuNode, stored: StoredPolicy) -> ! {
    hprintln!(
        "boot 2: loaded policy sequence {} image_crc {:08x}",
        stored.sequence,
        stored.image_crc
    );
    let Some(Ok(mut policy)) = node
        .active_params()
        .map(|p| firmware_core::Policy::new(p.clone()))
    else {
        hprintln!("boot 2: the loaded policy is not active");
        exit(debug::EXIT_FAILURE)
    };
    let hash = core_fixtures::command_hash(&mut policy, ROLLOUT_TICKS);
    hprintln!("boot 2: loaded policy commands hash {:016x}", hash);
    exit(debug::EXIT_SUCCESS)
}

/// Feature `tick-log`: the parts of a rollout tick measured one by one, to
/// tell the policy's share from the frames': a bare policy tick over a whole
/// rollout, and one joint command's encoding, CRC-32 and segmentation.
#[cfg(feature = "tick-log")]
#[inline(never)]
fn profile_parts(node: &McuNode, per_million: u32) {
    let instructions = |counts: u32| u64::from(counts) * 1_000_000 / u64::from(per_million.max(1));
    let Some(Ok(mut policy)) = node
        .active_params()
        .map(|p| firmware_core::Policy::new(p.clone()))
    else {
        return;
    };
    let (mean, worst) = rollout_tick_counts(&mut policy, None);
    hprintln!(
        "profile: bare policy tick mean {} worst {}",
        instructions(mean),
        instructions(worst)
    );
    let message = protocol::message::Message::JointCommand {
        counter: 7,
        tick: 700,
        dofs: 7,
        position: core::hint::black_box([0.5; 8]),
        velocity: core::hint::black_box([-0.25; 8]),
        acceleration: core::hint::black_box([1.5; 8]),
    };
    let mut buf = [0u8; 160];
    let before = SYST::get_current();
    let len = message.encode(&mut buf).map_or(0, |b| b.len());
    let encode = elapsed(before, SYST::get_current());
    let bytes = buf.get(..len).unwrap_or(&[]);
    let before = SYST::get_current();
    let crc = protocol::crc::crc32(core::hint::black_box(bytes));
    let crc_counts = elapsed(before, SYST::get_current());
    core::hint::black_box(crc);
    let mut frames = [[0u8; 64]; 20];
    let mut lens = [0usize; 20];
    let mut n = 0usize;
    let before = SYST::get_current();
    let _ = protocol::framing::segment_in_place(&mut buf, len, 8, |head, body| {
        if let Some(f) = frames.get_mut(n) {
            if let Some(dst) = f.get_mut(..head.len()) {
                dst.copy_from_slice(head);
            }
            if let Some(dst) = f.get_mut(head.len()..head.len() + body.len()) {
                dst.copy_from_slice(body);
            }
        }
        if let Some(l) = lens.get_mut(n) {
            *l = head.len() + body.len();
        }
        n += 1;
    });
    let segment = elapsed(before, SYST::get_current());
    core::hint::black_box(&frames);
    hprintln!(
        "profile: joint command of {} bytes: encode {}, crc32 {}, segment into {} frames (with its crc32) {}",
        len,
        instructions(encode),
        instructions(crc_counts),
        n,
        instructions(segment)
    );
    // An observation as the camera sends it: reassembled and decoded.
    let observation = protocol::message::Message::Observation {
        counter: 3,
        position: core::hint::black_box([0.1, 0.2, 0.3]),
        velocity: core::hint::black_box([-0.1, 0.0, 0.4]),
    };
    let mut buf = [0u8; 64];
    let len = observation.encode(&mut buf).map_or(0, |b| b.len());
    let mut frames = [[0u8; 8]; 8];
    let mut lens = [0usize; 8];
    let mut n = 0usize;
    let _ = protocol::framing::segment_in_place(&mut buf, len, 8, |head, body| {
        if let (Some(f), Some(l)) = (frames.get_mut(n), lens.get_mut(n)) {
            let (h, b) = f.split_at_mut(head.len().min(8));
            h.copy_from_slice(head.get(..h.len()).unwrap_or(&[]));
            if let Some(dst) = b.get_mut(..body.len()) {
                dst.copy_from_slice(body);
            }
            *l = head.len() + body.len();
        }
        n += 1;
    });
    let mut reassembler = protocol::framing::Reassembler::<96>::new();
    let mut message = [0u8; 96];
    let mut got = 0;
    let before = SYST::get_current();
    for (f, l) in frames.iter().zip(lens).take(n) {
        if let Ok(protocol::framing::Progress::Complete(bytes)) =
            reassembler.push(f.get(..l).unwrap_or(&[]), 1)
        {
            got = bytes.len();
            if let Some(dst) = message.get_mut(..got) {
                dst.copy_from_slice(bytes);
            }
        }
    }
    let reassemble = elapsed(before, SYST::get_current());
    let before = SYST::get_current();
    let decoded = protocol::message::Message::decode(
        protocol::id::Kind::Observation,
        core::hint::black_box(message.get(..got).unwrap_or(&[])),
    );
    let decode = elapsed(before, SYST::get_current());
    core::hint::black_box(&decoded);
    hprintln!(
        "profile: observation of {} bytes in {} frames: reassembly (with its crc32) {}, decode {}",
        got,
        n,
        instructions(reassemble),
        instructions(decode)
    );
    let o = firmware_core::coupling::Observation::new([0.1, 0.2, 0.3], [-0.1, 0.0, 0.4]);
    policy.reset();
    let (mean, worst) = rollout_tick_counts(&mut policy, Some(&o));
    hprintln!(
        "profile: policy tick with an observation mean {} worst {}",
        instructions(mean),
        instructions(worst)
    );
}

/// Mean and worst SysTick counts of `policy`'s ticks over a rollout, each
/// with `observation`.
#[cfg(feature = "tick-log")]
fn rollout_tick_counts(
    policy: &mut firmware_core::Policy<7, 32, 16, 3>,
    observation: Option<&firmware_core::coupling::Observation<3>>,
) -> (u32, u32) {
    let (mut total, mut worst) = (0u64, 0u32);
    for _ in 0..ROLLOUT_TICKS {
        let before = SYST::get_current();
        let out = policy.tick(observation);
        let counts = elapsed(before, SYST::get_current());
        core::hint::black_box(&out);
        total += u64::from(counts);
        worst = worst.max(counts);
    }
    ((total / u64::from(ROLLOUT_TICKS)) as u32, worst)
}

/// What the linker placed, from `cortex-m-rt`'s section symbols.
struct LinkerImage {
    /// Vectors, code, read-only data and the initial values of `.data`.
    flash: usize,
    /// `.data`, `.bss` and `.uninit`.
    static_ram: usize,
}

fn linker_image() -> LinkerImage {
    extern "C" {
        static __sidata: u8;
        static __sdata: u8;
        static __edata: u8;
        static __euninit: u8;
    }
    // Only the symbols' addresses are taken; nothing is read through them.
    // RAM holds `.data`, `.bss` and `.uninit` (defmt's RTT buffer) in turn.
    let (sidata, sdata, edata, euninit) = (
        core::ptr::addr_of!(__sidata) as usize,
        core::ptr::addr_of!(__sdata) as usize,
        core::ptr::addr_of!(__edata) as usize,
        core::ptr::addr_of!(__euninit) as usize,
    );
    LinkerImage {
        flash: sidata + (edata - sdata),
        static_ram: euninit - sdata,
    }
}
