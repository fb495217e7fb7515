//! Alive counters of cyclic messages, after the AUTOSAR E2E fault model.
//!
//! Every cyclic message (heartbeats, observations, joint commands and
//! states, status) carries a `u8` counter that its sender increments by one
//! per message, wrapping. A receiver keeps one [`AliveCheck`] per stream and
//! classifies each counter it sees: the next one, a repetition, a loss of
//! some messages, or one from the past (reordering, delay, or an inserted or
//! masquerading frame). Corruption is the CRC's job, not this.

/// How a received counter relates to the last accepted one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Freshness {
    /// The first message of the stream.
    First,
    /// Exactly the next one.
    Next,
    /// The same counter again: a repetition; drop it.
    Repeated,
    /// `lost` messages are missing before this one; accepted.
    Lost {
        /// Messages skipped.
        lost: u8,
    },
    /// Older than the last accepted (reordered, delayed, inserted); drop it.
    Stale,
}

impl Freshness {
    /// Whether the message should be used.
    pub fn accepted(self) -> bool {
        matches!(self, Self::First | Self::Next | Self::Lost { .. })
    }
}

/// Consecutive stale counters after which a receiver takes the stream as
/// restarted (its sender rebooted) and resynchronises on the next one.
pub const RESYNC_AFTER: u8 = 3;

/// The receiving end of one counter stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AliveCheck {
    last: Option<u8>,
    stale_run: u8,
    /// The largest jump still taken as loss rather than staleness (at most 127).
    pub max_gap: u8,
}

impl AliveCheck {
    /// A stream not yet heard, tolerating up to `max_gap` lost messages.
    pub const fn new(max_gap: u8) -> Self {
        Self {
            last: None,
            stale_run: 0,
            max_gap: if max_gap > 127 { 127 } else { max_gap },
        }
    }

    /// Classifies `counter` and, if accepted, makes it the last one.
    pub fn check(&mut self, counter: u8) -> Freshness {
        let verdict = match self.last {
            None => Freshness::First,
            Some(last) => match counter.wrapping_sub(last) {
                0 => Freshness::Repeated,
                1 => Freshness::Next,
                d if d <= self.max_gap.saturating_add(1) => Freshness::Lost { lost: d - 1 },
                _ => Freshness::Stale,
            },
        };
        if verdict == Freshness::Stale {
            self.stale_run = self.stale_run.saturating_add(1);
            if self.stale_run >= RESYNC_AFTER {
                self.last = None;
                self.stale_run = 0;
            }
        } else {
            self.stale_run = 0;
        }
        if verdict.accepted() {
            self.last = Some(counter);
        }
        verdict
    }

    /// Forgets the stream (after a restart of the sender).
    pub fn reset(&mut self) {
        self.last = None;
        self.stale_run = 0;
    }
}

/// The sending end of one counter stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AliveCounter(u8);

impl AliveCounter {
    /// The counter for the next message.
    pub fn advance(&mut self) -> u8 {
        let c = self.0;
        self.0 = self.0.wrapping_add(1);
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classifies_the_e2e_faults() {
        let mut rx = AliveCheck::new(5);
        assert_eq!(rx.check(254), Freshness::First);
        assert_eq!(rx.check(255), Freshness::Next);
        assert_eq!(rx.check(0), Freshness::Next, "wraps");
        assert_eq!(rx.check(0), Freshness::Repeated);
        assert_eq!(rx.check(3), Freshness::Lost { lost: 2 });
        assert_eq!(rx.check(2), Freshness::Stale, "reordered");
        assert_eq!(rx.check(200), Freshness::Stale, "far jump");
        assert_eq!(rx.check(4), Freshness::Next, "stale ones are not accepted");
    }

    #[test]
    fn a_restarted_sender_is_resynchronised_after_three_stale_counters() {
        let mut rx = AliveCheck::new(5);
        for c in 100..110 {
            rx.check(c);
        }
        assert_eq!(rx.check(0), Freshness::Stale);
        assert_eq!(rx.check(1), Freshness::Stale);
        assert_eq!(rx.check(2), Freshness::Stale);
        assert_eq!(rx.check(3), Freshness::First, "resynchronised");
        assert_eq!(rx.check(4), Freshness::Next);
    }

    #[test]
    fn sender_and_receiver_agree_over_a_wrap() {
        let (mut tx, mut rx) = (AliveCounter::default(), AliveCheck::new(3));
        assert_eq!(rx.check(tx.advance()), Freshness::First);
        for _ in 0..600 {
            assert_eq!(rx.check(tx.advance()), Freshness::Next);
        }
    }
}
