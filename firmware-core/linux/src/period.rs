//! Statistics of the measured control period, allocation-free after setup.

use firmware_core::node::TimingReport;

/// Histogram bins of 1 µs up to this many µs; longer periods land in the last bin.
pub const BINS: usize = 20_000;

/// Min, mean, max and 99th percentile of the periods between releases, and
/// the missed release points.
#[derive(Debug, Clone)]
pub struct PeriodStats {
    histogram: Vec<u32>,
    count: u64,
    sum_ns: u64,
    min_ns: u64,
    max_ns: u64,
    /// Release points missed (the loop woke after the next one had passed).
    pub overruns: u64,
}

impl Default for PeriodStats {
    fn default() -> Self {
        Self::new()
    }
}

impl PeriodStats {
    /// Empty statistics; the histogram is allocated here, once.
    pub fn new() -> Self {
        Self {
            histogram: vec![0; BINS],
            count: 0,
            sum_ns: 0,
            min_ns: u64::MAX,
            max_ns: 0,
            overruns: 0,
        }
    }

    /// Records one measured period.
    pub fn record(&mut self, period_ns: u64) {
        self.count += 1;
        self.sum_ns += period_ns;
        self.min_ns = self.min_ns.min(period_ns);
        self.max_ns = self.max_ns.max(period_ns);
        let bin = ((period_ns / 1_000) as usize).min(BINS - 1);
        if let Some(b) = self.histogram.get_mut(bin) {
            *b = b.saturating_add(1);
        }
    }

    /// Periods recorded.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The `q` quantile (0–1) in µs, from the histogram (1 µs resolution).
    pub fn quantile_us(&self, q: f64) -> u32 {
        if self.count == 0 {
            return 0;
        }
        let target = ((self.count as f64) * q).ceil().max(1.0) as u64;
        let mut seen = 0u64;
        for (us, &n) in self.histogram.iter().enumerate() {
            seen += u64::from(n);
            if seen >= target {
                return us as u32;
            }
        }
        (BINS - 1) as u32
    }

    /// The figures the node reports in its status.
    pub fn report(&self) -> TimingReport {
        if self.count == 0 {
            return TimingReport {
                overruns: self.overruns as u32,
                ..TimingReport::default()
            };
        }
        TimingReport {
            min_us: (self.min_ns / 1_000) as u32,
            mean_us: (self.sum_ns / self.count / 1_000) as u32,
            max_us: (self.max_ns / 1_000) as u32,
            p99_us: self.quantile_us(0.99),
            overruns: self.overruns.min(u64::from(u32::MAX)) as u32,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summarises_periods() {
        let mut s = PeriodStats::new();
        for i in 0..1000u64 {
            s.record(2_000_000 + (i % 10) * 1_000);
        }
        s.record(9_500_000);
        s.overruns = 3;
        let r = s.report();
        assert_eq!((r.min_us, r.max_us, r.overruns), (2_000, 9_500, 3));
        assert_eq!(
            r.mean_us,
            (1000 * 2_000_000 + 100 * 45_000 + 9_500_000) / 1001 / 1000
        );
        assert_eq!(r.p99_us, 2_009);
        assert_eq!(s.quantile_us(0.5), 2_005);
    }
}
