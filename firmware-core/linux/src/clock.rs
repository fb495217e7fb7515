//! The absolute-deadline release of the control loop.
//!
//! Each release point is the previous one plus the period, on
//! `CLOCK_MONOTONIC`, slept to with `clock_nanosleep(TIMER_ABSTIME)`, so
//! jitter never accumulates. A loop that wakes after its next release point
//! has already passed counts the missed points and moves on to the next
//! future one instead of bursting to catch up.

/// Nanoseconds on `CLOCK_MONOTONIC`.
pub fn now_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec.
    #[allow(unsafe_code)]
    unsafe {
        libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts);
    }
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

fn sleep_until(ns: u64) {
    let ts = libc::timespec {
        tv_sec: (ns / 1_000_000_000) as _,
        tv_nsec: (ns % 1_000_000_000) as _,
    };
    loop {
        // SAFETY: `ts` is a valid timespec; a null remainder is allowed with TIMER_ABSTIME.
        #[allow(unsafe_code)]
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        if rc != libc::EINTR {
            return;
        }
    }
}

/// The release schedule of a periodic loop.
#[derive(Debug, Clone, Copy)]
pub struct Release {
    period_ns: u64,
    next_ns: u64,
    last_wake_ns: Option<u64>,
}

/// What one wait found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Wake {
    /// Time since the previous wake, ns (`None` at the first).
    pub period_ns: Option<u64>,
    /// Release points skipped because they had already passed.
    pub missed: u64,
}

impl Release {
    /// A schedule of `period_ns` whose first release is one period from now.
    pub fn new(period_ns: u64) -> Self {
        Self {
            period_ns: period_ns.max(1),
            next_ns: now_ns() + period_ns.max(1),
            last_wake_ns: None,
        }
    }

    /// The missed points and the next release after `now` (pure: for tests).
    pub fn advance(next_ns: u64, period_ns: u64, now: u64) -> (u64, u64) {
        if now <= next_ns {
            return (next_ns, 0);
        }
        let behind = (now - next_ns) / period_ns + 1;
        (next_ns + behind * period_ns, behind)
    }

    /// Sleeps until the next release point and schedules the one after.
    pub fn wait(&mut self) -> Wake {
        let (target, missed) = Self::advance(self.next_ns, self.period_ns, now_ns());
        sleep_until(target);
        let woke = now_ns();
        self.next_ns = target + self.period_ns;
        let period_ns = self.last_wake_ns.map(|last| woke.saturating_sub(last));
        self.last_wake_ns = Some(woke);
        Wake { period_ns, missed }
    }
}

/// Asks for `SCHED_FIFO` at `priority` and locks memory; returns what could
/// not be done, in words, instead of failing.
pub fn go_realtime(priority: i32) -> Vec<String> {
    let mut problems = Vec::new();
    // SAFETY: sched_param is plain data; all-zero is a valid value (musl adds fields glibc lacks).
    #[allow(unsafe_code)]
    let mut param: libc::sched_param = unsafe { std::mem::zeroed() };
    param.sched_priority = priority;
    // SAFETY: plain system calls on the current process with valid arguments.
    #[allow(unsafe_code)]
    unsafe {
        if libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) != 0 {
            problems.push(format!(
                "SCHED_FIFO priority {priority} refused ({}); running with the default scheduler (needs root or CAP_SYS_NICE)",
                std::io::Error::last_os_error()
            ));
        }
        if libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) != 0 {
            problems.push(format!(
                "mlockall refused ({}); memory may be paged (needs root or CAP_IPC_LOCK, or a higher RLIMIT_MEMLOCK)",
                std::io::Error::last_os_error()
            ));
        }
    }
    problems
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missed_release_points_are_counted_not_drifted() {
        assert_eq!(Release::advance(1_000, 100, 900), (1_000, 0));
        assert_eq!(Release::advance(1_000, 100, 1_000), (1_000, 0));
        assert_eq!(Release::advance(1_000, 100, 1_050), (1_100, 1));
        assert_eq!(Release::advance(1_000, 100, 1_350), (1_400, 4));
    }

    #[test]
    fn a_short_loop_keeps_its_period() {
        let mut r = Release::new(2_000_000);
        let mut periods = Vec::new();
        for _ in 0..20 {
            if let Some(p) = r.wait().period_ns {
                periods.push(p);
            }
        }
        let mean = periods.iter().sum::<u64>() / periods.len() as u64;
        // Absolute deadlines: the mean period is the period, whatever the jitter.
        assert!((1_800_000..2_500_000).contains(&mean), "{mean}");
    }
}
