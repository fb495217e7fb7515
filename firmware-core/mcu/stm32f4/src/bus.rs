//! CAN1 through `bxcan`: pins, bit timing, acceptance filters, the receive
//! interrupt and the transmit pump.
//!
//! - Pins: PA11 = CAN1_RX, PA12 = CAN1_TX (alternate function 9), to a 3.3 V
//!   transceiver such as the SN65HVD230; the bus needs 120 Ω at both ends.
//! - Classic CAN at 1 Mbit/s (bxCAN has no CAN FD, so the node's frames are
//!   8 bytes): APB1 42 MHz, prescaler 3 → 14 MHz time quanta, 14 quanta per
//!   bit: sync 1 + segment 1 of 11 + segment 2 of 2, sample point at 12/14 =
//!   85.7 %, resynchronisation jump 1. `BTR = 0x001A_0002` ([`BTR`]).
//! - Filters: one 16-bit list entry per kind the node receives
//!   (`firmware_core::node::LISTENS`) on its node number, two banks, FIFO 0.
//! - Both directions go through the `embedded_can::nb::Can` trait, which
//!   bxcan's `Can` implements, so nothing but this module knows the chip.
//! - Receiving: the FIFO 0 interrupt moves frames into a queue that the main
//!   loop hands to the node; a full FIFO or queue counts the frame as lost.
//! - Sending: [`pump`] moves the node's frames into the three mailboxes with
//!   `firmware_core::transmit::Transmitter`, which keeps every identifier's
//!   frames in order; a mailbox falling empty raises the TX interrupt, which
//!   wakes the main loop to move the next ones.

use core::cell::RefCell;
use core::sync::atomic::{AtomicU32, Ordering};

use bxcan::filter::ListEntry16;
use bxcan::{Can, Fifo, Frame, Interrupts, StandardId};
use cortex_m::interrupt::Mutex;
use firmware_core::transmit::Transmitter;
use heapless::Deque;
use protocol::id::can_id;
use stm32f4::stm32f407::{interrupt, Interrupt, CAN1, GPIOA, NVIC, RCC};

use crate::clock::APB1_HZ;
use crate::BoardNode;

/// The bit rate.
pub const BITRATE: u32 = 1_000_000;
const PRESCALER: u32 = 3;
const SEGMENT_1: u32 = 11;
const SEGMENT_2: u32 = 2;
const JUMP: u32 = 1;
const QUANTA: u32 = 1 + SEGMENT_1 + SEGMENT_2;

/// The bit timing register: BRP (prescaler − 1) in bits 0–9, TS1 − 1 in
/// 16–19, TS2 − 1 in 20–22, SJW − 1 in 24–25.
pub const BTR: u32 =
    (JUMP - 1) << 24 | (SEGMENT_2 - 1) << 20 | (SEGMENT_1 - 1) << 16 | (PRESCALER - 1);

const _: () = assert!(APB1_HZ / (PRESCALER * QUANTA) == BITRATE);
const _: () = assert!(APB1_HZ.is_multiple_of(PRESCALER * QUANTA));
const _: () = assert!(BTR == 0x001A_0002);

/// CAN1 owned: the PAC's peripheral, which is what makes the register block ours.
pub struct Can1 {
    _can: CAN1,
}

// SAFETY: `Can1` holds the only `CAN1` of the PAC, and the pointer is that
// peripheral's register block, whose layout bxcan's `RegisterBlock` is.
#[allow(unsafe_code)]
unsafe impl bxcan::Instance for Can1 {
    const REGISTERS: *mut bxcan::RegisterBlock = CAN1::PTR as *mut _;
}

// SAFETY: on the STM32F407 CAN1 is the master of the 28 filter banks it
// shares with CAN2 (reset split: banks 0–13 are CAN1's; this firmware uses
// banks 0 and 1 and leaves CAN2 off).
#[allow(unsafe_code)]
unsafe impl bxcan::FilterOwner for Can1 {
    const NUM_FILTER_BANKS: u8 = 28;
}

// SAFETY: CAN2 is its slave instance on this chip.
#[allow(unsafe_code)]
unsafe impl bxcan::MasterInstance for Can1 {}

/// Why the bus could not be brought up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum BusError {
    /// A kind's identifier for this node number is not a standard identifier.
    BadIdentifier,
}

/// Frames received and not yet handed to the node.
const QUEUE: usize = 32;

/// The controller, shared by the main loop (sending) and the interrupts.
static CAN: Mutex<RefCell<Option<Can<Can1>>>> = Mutex::new(RefCell::new(None));
static RECEIVED: Mutex<RefCell<Deque<Frame, QUEUE>>> = Mutex::new(RefCell::new(Deque::new()));
/// Frames lost to a full receive FIFO or queue.
pub static LOST: AtomicU32 = AtomicU32::new(0);

/// Turns CAN1 on: clocks, pins, bit timing, filters for node `node`,
/// interrupts. Waits for 11 recessive bits on the bus to join it.
pub fn start(rcc: &RCC, gpioa: &GPIOA, can1: CAN1, node: u8) -> Result<(), BusError> {
    rcc.ahb1enr().modify(|_, w| w.gpioaen().set_bit());
    rcc.apb1enr().modify(|_, w| w.can1en().set_bit());
    gpioa.afrh().modify(|_, w| w.afrh11().af9().afrh12().af9());
    gpioa
        .ospeedr()
        .modify(|_, w| w.ospeedr12().very_high_speed());
    gpioa
        .moder()
        .modify(|_, w| w.moder11().alternate().moder12().alternate());

    let banks = filter_banks(node)?;
    let mut can = Can::builder(Can1 { _can: can1 })
        .set_bit_timing(BTR)
        .leave_disabled();
    {
        let mut filters = can.modify_filters();
        filters.clear();
        for (index, bank) in (0u8..).zip(banks) {
            filters.enable_bank(index, Fifo::Fifo0, bank);
        }
    }
    can.enable_interrupts(Interrupts::FIFO0_MESSAGE_PENDING | Interrupts::TRANSMIT_MAILBOX_EMPTY);
    nb::block!(can.enable_non_blocking()).unwrap_or_else(|never| match never {});
    cortex_m::interrupt::free(|cs| CAN.borrow(cs).replace(Some(can)));
    // SAFETY: both handlers only touch state behind the critical-section
    // mutex above, which is set now.
    #[allow(unsafe_code)]
    unsafe {
        NVIC::unmask(Interrupt::CAN1_RX0);
        NVIC::unmask(Interrupt::CAN1_TX);
    }
    Ok(())
}

/// The list entries of every kind the node receives, four to a bank.
fn filter_banks(node: u8) -> Result<[[ListEntry16; 4]; 2], BusError> {
    const _: () = assert!(firmware_core::node::LISTENS.len() == 8);
    let mut banks = [[ListEntry16::data_frames_with_id(StandardId::ZERO); 4]; 2];
    for (slot, kind) in banks.iter_mut().flatten().zip(firmware_core::node::LISTENS) {
        let id = StandardId::new(can_id(kind, node)).ok_or(BusError::BadIdentifier)?;
        *slot = ListEntry16::data_frames_with_id(id);
    }
    Ok(banks)
}

/// Hands every received frame to the node, as arrived at tick `now`.
pub fn deliver(node: &mut BoardNode, now: u32) {
    while let Some(frame) =
        cortex_m::interrupt::free(|cs| RECEIVED.borrow(cs).borrow_mut().pop_front())
    {
        node.receive_frame(&frame, now);
    }
}

/// Moves the node's frames into free mailboxes, oldest first, through the
/// `embedded_can` trait.
pub fn pump(node: &mut BoardNode, transmitter: &mut Transmitter<Frame>) {
    cortex_m::interrupt::free(|cs| {
        if let Some(can) = CAN.borrow(cs).borrow_mut().as_mut() {
            transmitter.transmit(can, node);
        }
    });
}

#[interrupt]
fn CAN1_RX0() {
    cortex_m::interrupt::free(|cs| {
        let mut can = CAN.borrow(cs).borrow_mut();
        let Some(can) = can.as_mut() else {
            return;
        };
        let mut received = RECEIVED.borrow(cs).borrow_mut();
        // Until the FIFO is empty, which clears the interrupt.
        loop {
            match embedded_can::nb::Can::receive(can) {
                Ok(frame) => {
                    if received.push_back(frame).is_err() {
                        LOST.fetch_add(1, Ordering::Relaxed);
                    }
                }
                Err(nb::Error::WouldBlock) => return,
                Err(nb::Error::Other(_overrun)) => {
                    LOST.fetch_add(1, Ordering::Relaxed);
                }
            }
        }
    });
}

#[interrupt]
fn CAN1_TX() {
    // A mailbox fell empty: clear the flags; waking the main loop, which
    // refills the mailboxes, is all this interrupt is for.
    cortex_m::interrupt::free(|cs| {
        if let Some(can) = CAN.borrow(cs).borrow_mut().as_mut() {
            can.clear_tx_interrupt();
        }
    });
}
