//! An in-memory CAN bus with seeded fault injection.
//!
//! Endpoints ([`BusPort`]) implement `embedded_can::nb::Can`, so the code
//! that runs over a microcontroller's CAN peripheral or SocketCAN runs over
//! this bus unchanged. Time advances in control ticks ([`VirtualBus::advance`]);
//! every frame sent is delivered to every other endpoint, in order of
//! delivery tick, then identifier (lower first, as arbitration would), then
//! sending order. The [`FaultModel`] loses, corrupts (one bit flipped),
//! duplicates, delays and reorders frames, and can take the bus off for a
//! window; all from one seed, so a faulty run replays exactly.

use std::cell::RefCell;
use std::rc::Rc;

use embedded_can::Frame as _;
use protocol::can::CanFrame;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// What goes wrong on the bus, per frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FaultModel {
    /// Probability a frame is lost.
    pub loss: f64,
    /// Probability one data bit of a frame is flipped.
    pub corruption: f64,
    /// Probability a frame is delivered twice.
    pub duplication: f64,
    /// Probability a frame is held back by 1–`max_delay` ticks (so later
    /// frames overtake it: reordering and delay).
    pub delay: f64,
    /// Largest delay, ticks.
    pub max_delay: u64,
    /// Ticks `[from, to)` during which the bus is off: nothing is delivered.
    pub bus_off: Option<(u64, u64)>,
}

/// What happened on the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BusStats {
    /// Frames sent.
    pub sent: u64,
    /// Of which classic (≤ 8 bytes).
    pub classic: u64,
    /// Data bytes sent.
    pub bytes: u64,
    /// Frames lost (including bus-off).
    pub lost: u64,
    /// Frames corrupted.
    pub corrupted: u64,
    /// Frames duplicated.
    pub duplicated: u64,
    /// Frames delayed.
    pub delayed: u64,
}

impl core::ops::Sub for BusStats {
    type Output = BusStats;

    /// What happened between two readings of [`VirtualBus::stats`] (the
    /// later minus the earlier; counts never go back, so nothing wraps).
    fn sub(self, earlier: BusStats) -> BusStats {
        BusStats {
            sent: self.sent.saturating_sub(earlier.sent),
            classic: self.classic.saturating_sub(earlier.classic),
            bytes: self.bytes.saturating_sub(earlier.bytes),
            lost: self.lost.saturating_sub(earlier.lost),
            corrupted: self.corrupted.saturating_sub(earlier.corrupted),
            duplicated: self.duplicated.saturating_sub(earlier.duplicated),
            delayed: self.delayed.saturating_sub(earlier.delayed),
        }
    }
}

struct Pending {
    at: u64,
    seq: u64,
    from: usize,
    frame: CanFrame,
}

struct Inner {
    now: u64,
    seq: u64,
    faults: FaultModel,
    rng: ChaCha8Rng,
    pending: Vec<Pending>,
    /// Per port, the frames delivered to it with the port that sent each.
    inboxes: Vec<std::collections::VecDeque<(usize, CanFrame)>>,
    stats: BusStats,
}

/// The bus; clone it to share, make ports with [`VirtualBus::port`].
#[derive(Clone)]
pub struct VirtualBus(Rc<RefCell<Inner>>);

impl std::fmt::Debug for VirtualBus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VirtualBus")
            .field("stats", &self.stats())
            .finish()
    }
}

impl VirtualBus {
    /// A bus with `faults`, seeded.
    pub fn new(faults: FaultModel, seed: u64) -> Self {
        Self(Rc::new(RefCell::new(Inner {
            now: 0,
            seq: 0,
            faults,
            rng: ChaCha8Rng::seed_from_u64(seed),
            pending: Vec::new(),
            inboxes: Vec::new(),
            stats: BusStats::default(),
        })))
    }

    /// A new endpoint on the bus.
    pub fn port(&self) -> BusPort {
        let mut inner = self.0.borrow_mut();
        inner.inboxes.push(Default::default());
        BusPort {
            bus: self.clone(),
            index: inner.inboxes.len() - 1,
        }
    }

    /// The current tick.
    pub fn now(&self) -> u64 {
        self.0.borrow().now
    }

    /// What happened so far.
    pub fn stats(&self) -> BusStats {
        self.0.borrow().stats
    }

    /// Delivers everything due at the current tick, then moves to the next.
    pub fn advance(&self) {
        let mut inner = self.0.borrow_mut();
        let now = inner.now;
        let mut due: Vec<Pending> = Vec::new();
        let mut keep = Vec::new();
        for p in inner.pending.drain(..) {
            if p.at <= now {
                due.push(p);
            } else {
                keep.push(p);
            }
        }
        inner.pending = keep;
        due.sort_by_key(|p| (p.at, p.frame.raw_id(), p.seq));
        let off = inner
            .faults
            .bus_off
            .is_some_and(|(a, b)| now >= a && now < b);
        for p in due {
            if off {
                inner.stats.lost += 1;
                continue;
            }
            for (i, inbox) in inner.inboxes.iter_mut().enumerate() {
                if i != p.from {
                    inbox.push_back((p.from, p.frame));
                }
            }
        }
        inner.now += 1;
    }

    fn transmit(&self, from: usize, frame: CanFrame) {
        let mut inner = self.0.borrow_mut();
        let inner = &mut *inner;
        inner.stats.sent += 1;
        inner.stats.bytes += frame.data().len() as u64;
        if !frame.is_fd() {
            inner.stats.classic += 1;
        }
        let f = inner.faults;
        if inner.rng.gen::<f64>() < f.loss {
            inner.stats.lost += 1;
            return;
        }
        let mut frame = frame;
        if inner.rng.gen::<f64>() < f.corruption && !frame.data().is_empty() {
            let bits = frame.data().len() * 8;
            let bit = inner.rng.gen_range(0..bits);
            if let Some(byte) = frame.data_mut().get_mut(bit / 8) {
                *byte ^= 1 << (bit % 8);
            }
            inner.stats.corrupted += 1;
        }
        let mut at = inner.now;
        if f.max_delay > 0 && inner.rng.gen::<f64>() < f.delay {
            at += inner.rng.gen_range(1..=f.max_delay);
            inner.stats.delayed += 1;
        }
        let copies = if inner.rng.gen::<f64>() < f.duplication {
            inner.stats.duplicated += 1;
            2
        } else {
            1
        };
        for _ in 0..copies {
            inner.seq += 1;
            let seq = inner.seq;
            inner.pending.push(Pending {
                at,
                seq,
                from,
                frame,
            });
        }
    }

    fn receive(&self, index: usize) -> Option<(usize, CanFrame)> {
        self.0.borrow_mut().inboxes.get_mut(index)?.pop_front()
    }
}

/// One endpoint of a [`VirtualBus`].
#[derive(Debug, Clone)]
pub struct BusPort {
    bus: VirtualBus,
    index: usize,
}

/// The in-memory bus never fails a transmission itself; faults are silent,
/// as on a real bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BusError;

impl embedded_can::Error for BusError {
    fn kind(&self) -> embedded_can::ErrorKind {
        embedded_can::ErrorKind::Other
    }
}

impl embedded_can::nb::Can for BusPort {
    type Frame = CanFrame;
    type Error = BusError;

    fn transmit(&mut self, frame: &CanFrame) -> nb::Result<Option<CanFrame>, BusError> {
        self.bus.transmit(self.index, *frame);
        Ok(None)
    }

    fn receive(&mut self) -> nb::Result<CanFrame, BusError> {
        self.bus
            .receive(self.index)
            .map(|(_, f)| f)
            .ok_or(nb::Error::WouldBlock)
    }
}

impl BusPort {
    /// This port's number on its bus (ports are numbered as made, from 0).
    pub fn index(&self) -> usize {
        self.index
    }

    /// The next frame delivered to this port with the number of the port
    /// that sent it: what a test needs to tell an intruder's frames from
    /// the others' (a real bus carries no sender).
    pub fn receive_from(&mut self) -> Option<(usize, CanFrame)> {
        self.bus.receive(self.index)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use embedded_can::nb::Can;

    #[test]
    fn delivers_to_every_other_port_by_priority() {
        let bus = VirtualBus::new(FaultModel::default(), 1);
        let (mut a, mut b, mut c) = (bus.port(), bus.port(), bus.port());
        a.transmit(&CanFrame::standard(0x300, &[1]).unwrap())
            .unwrap();
        a.transmit(&CanFrame::standard(0x100, &[2]).unwrap())
            .unwrap();
        assert!(b.receive().is_err(), "nothing before the bus advances");
        bus.advance();
        for port in [&mut b, &mut c] {
            assert_eq!(port.receive().unwrap().raw_id(), 0x100, "lower id first");
            assert_eq!(port.receive().unwrap().raw_id(), 0x300);
        }
        assert!(a.receive().is_err(), "a sender does not hear itself");
    }

    #[test]
    fn faults_happen_at_their_rates_and_replay_from_the_seed() {
        let faults = FaultModel {
            loss: 0.05,
            corruption: 0.01,
            duplication: 0.01,
            delay: 0.01,
            max_delay: 3,
            bus_off: None,
        };
        let run = |seed| {
            let bus = VirtualBus::new(faults, seed);
            let (mut a, mut b) = (bus.port(), bus.port());
            let mut got = Vec::new();
            for i in 0..20_000u32 {
                a.transmit(&CanFrame::standard(0x10, &i.to_le_bytes()).unwrap())
                    .unwrap();
                bus.advance();
                while let Ok(f) = b.receive() {
                    got.push(f);
                }
            }
            (bus.stats(), got)
        };
        let (stats, got) = run(3);
        assert_eq!(run(3).1, got, "same seed, same faults");
        let rate = |n: u64| n as f64 / stats.sent as f64;
        assert!((rate(stats.lost) - 0.05).abs() < 0.01, "{stats:?}");
        assert!((rate(stats.corrupted) - 0.0095).abs() < 0.004);
        assert!(stats.duplicated > 100 && stats.delayed > 100);
    }

    #[test]
    fn stats_subtract_field_by_field() {
        let bus = VirtualBus::new(FaultModel::default(), 0);
        let mut a = bus.port();
        a.transmit(&CanFrame::standard(0x20, &[1, 2]).unwrap())
            .unwrap();
        let before = bus.stats();
        a.transmit(&CanFrame::standard(0x20, &[0; 12]).unwrap())
            .unwrap();
        let between = bus.stats() - before;
        assert_eq!(
            between,
            BusStats {
                sent: 1,
                bytes: 12,
                ..BusStats::default()
            }
        );
    }

    #[test]
    fn a_bus_off_window_delivers_nothing() {
        let faults = FaultModel {
            bus_off: Some((2, 5)),
            ..FaultModel::default()
        };
        let bus = VirtualBus::new(faults, 0);
        let (mut a, mut b) = (bus.port(), bus.port());
        let mut delivered = Vec::new();
        for t in 0..8u8 {
            a.transmit(&CanFrame::standard(0x20, &[t]).unwrap())
                .unwrap();
            bus.advance();
            while let Ok(f) = b.receive() {
                delivered.push(f.data()[0]);
            }
        }
        assert_eq!(delivered, vec![0, 1, 5, 6, 7]);
    }
}
