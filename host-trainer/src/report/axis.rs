//! Axes a reader can read values off: linear or logarithmic by the data's
//! span, ticks at round numbers (1, 2, 5 × 10ᵏ), labels with as many
//! digits as the tick step needs and never a "−0.0".
//!
//! Figures draw in *axis units*: the value itself on a linear axis, its
//! decimal logarithm on a logarithmic one. Plotters then only ever sees a
//! linear `f64` range with the ticks given here, so the tick choice and the
//! labels are ours, and tested, rather than the backend's defaults (whose
//! log axes labelled 0.54–0.67 with "1.0" and "2.0" only).

use std::ops::Range;

/// Linear or logarithmic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// Values as they are.
    Linear,
    /// Decimal logarithm of positive values.
    Log,
}

/// One axis: its scale, its extent in axis units, and where its ticks go.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    scale: Scale,
    lo: f64,
    hi: f64,
    /// Labelled ticks, axis units.
    ticks: Vec<f64>,
    /// Unlabelled grid lines, axis units.
    light: Vec<f64>,
    /// Digits after the decimal point of a linear axis's labels.
    decimals: usize,
}

/// About this many labelled ticks on a linear axis.
const TARGET_TICKS: f64 = 6.0;

/// The round step (1, 2 or 5 × 10ᵏ) nearest to `raw`, and its mantissa.
fn nice_step(raw: f64) -> (f64, u8) {
    let magnitude = libm::pow(10.0, libm::floor(libm::log10(raw)));
    let fraction = raw / magnitude;
    let (nice, mantissa) = if fraction < 1.5 {
        (1.0, 1)
    } else if fraction < 3.0 {
        (2.0, 2)
    } else if fraction < 7.0 {
        (5.0, 5)
    } else {
        (10.0, 1)
    };
    (nice * magnitude, mantissa)
}

/// Digits after the decimal point that a step needs (0 for steps ≥ 1).
fn decimals_of(step: f64) -> usize {
    let d = -libm::floor(libm::log10(step) + 1e-9);
    if d > 0.0 {
        d as usize
    } else {
        0
    }
}

/// `text` with a typographic minus sign.
fn minus(text: String) -> String {
    match text.strip_prefix('-') {
        Some(rest) => format!("\u{2212}{rest}"),
        None => text,
    }
}

/// `(lo, hi)` of the finite values in `values`, `None` if there are none.
pub fn extent(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

impl Axis {
    /// A linear axis over exactly `[lo, hi]` (widened around a single value).
    pub fn linear(lo: f64, hi: f64) -> Self {
        let (lo, hi) = if lo.is_finite() && hi.is_finite() {
            (lo.min(hi), lo.max(hi))
        } else {
            (0.0, 1.0)
        };
        let (lo, hi) = if hi - lo > 1e-12 * hi.abs().max(lo.abs()).max(1e-300) {
            (lo, hi)
        } else {
            let half = (0.05 * lo.abs()).max(1e-3);
            (lo - half, hi + half)
        };
        let (step, mantissa) = nice_step((hi - lo) / TARGET_TICKS);
        // Grid lines at the next round subdivision: 1 → 0.5, 2 → 1, 5 → 1.
        let fine = step / if mantissa == 5 { 5.0 } else { 2.0 };
        let multiples = |s: f64| -> Vec<f64> {
            let first = libm::ceil(lo / s - 1e-9) as i64;
            let last = libm::floor(hi / s + 1e-9) as i64;
            // Integer multiples, so that the tick at zero is exactly 0.0.
            (first..=last).map(|i| i as f64 * s).collect()
        };
        Self {
            scale: Scale::Linear,
            lo,
            hi,
            ticks: multiples(step),
            light: multiples(fine),
            decimals: decimals_of(step),
        }
    }

    /// A logarithmic axis over exactly `[lo, hi]`, both positive; `None`
    /// otherwise.
    pub fn log(lo: f64, hi: f64) -> Option<Self> {
        if !(lo > 0.0 && hi > lo && hi.is_finite()) {
            return None;
        }
        let (ulo, uhi) = (libm::log10(lo), libm::log10(hi));
        let first = libm::floor(ulo) as i32;
        let last = libm::ceil(uhi) as i32;
        // Few decades: label 1, 2 and 5 of each; many: the powers of ten.
        let labelled: &[f64] = if uhi - ulo <= 2.5 {
            &[1.0, 2.0, 5.0]
        } else {
            &[1.0]
        };
        let inside = |u: f64| u >= ulo - 1e-9 && u <= uhi + 1e-9;
        let mut ticks = Vec::new();
        let mut light = Vec::new();
        for k in first..=last {
            for m in 1..10 {
                let u = libm::log10(f64::from(m)) + f64::from(k);
                if !inside(u) {
                    continue;
                }
                if labelled.contains(&f64::from(m)) {
                    ticks.push(u);
                }
                light.push(u);
            }
        }
        Some(Self {
            scale: Scale::Log,
            lo: ulo,
            hi: uhi,
            ticks,
            light,
            decimals: 0,
        })
    }

    /// Logarithmic if the values are all positive and span at least
    /// `log_ratio` (max / min), else linear; over exactly `[lo, hi]`.
    pub fn auto(lo: f64, hi: f64, log_ratio: f64) -> Self {
        if lo > 0.0 && hi / lo >= log_ratio {
            if let Some(axis) = Self::log(lo, hi) {
                return axis;
            }
        }
        Self::linear(lo, hi)
    }

    /// The same axis widened by `fraction` of its extent on each side (in
    /// axis units, so a log axis widens by a factor).
    pub fn padded(&self, fraction: f64) -> Self {
        let pad = (self.hi - self.lo) * fraction;
        match self.scale {
            Scale::Linear => Self::linear(self.lo - pad, self.hi + pad),
            Scale::Log => Self::log(
                libm::pow(10.0, self.lo - pad),
                libm::pow(10.0, self.hi + pad),
            )
            .unwrap_or_else(|| self.clone()),
        }
    }

    /// Linear or logarithmic.
    pub fn scale(&self) -> Scale {
        self.scale
    }

    /// The extent in axis units.
    pub fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }

    /// The labelled ticks, axis units.
    pub fn ticks(&self) -> &[f64] {
        &self.ticks
    }

    /// The unlabelled grid lines, axis units.
    pub fn light(&self) -> &[f64] {
        &self.light
    }

    /// `value` in axis units (`None` for a non-positive value on a log axis
    /// or a non-finite one).
    pub fn to_axis(&self, value: f64) -> Option<f64> {
        if !value.is_finite() {
            return None;
        }
        match self.scale {
            Scale::Linear => Some(value),
            Scale::Log if value > 0.0 => Some(libm::log10(value)),
            Scale::Log => None,
        }
    }

    /// `value` in axis units, clamped into the axis (values a log axis
    /// cannot show go to its low end): for bands that must stay inside the
    /// plot.
    pub fn clamped(&self, value: f64) -> f64 {
        self.to_axis(value)
            .unwrap_or(self.lo)
            .clamp(self.lo, self.hi)
    }

    /// The label of the tick at `u` (axis units).
    pub fn label(&self, u: f64) -> String {
        match self.scale {
            Scale::Linear => {
                // Snap to the tick grid so that rounding never shows "−0.0".
                let v = if u.abs() < 1e-9 * (self.hi - self.lo) {
                    0.0
                } else {
                    u
                };
                minus(format!("{v:.*}", self.decimals))
            }
            Scale::Log => {
                let exponent = libm::floor(u + 1e-9);
                let mantissa = libm::round(libm::pow(10.0, u - exponent));
                let exponent = exponent as i32;
                if (-4..=5).contains(&exponent) {
                    let decimals = usize::try_from(-exponent).unwrap_or(0);
                    format!(
                        "{:.*}",
                        decimals,
                        mantissa * libm::pow(10.0, f64::from(exponent))
                    )
                } else {
                    format!("{mantissa}e{exponent}")
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(axis: &Axis) -> Vec<String> {
        axis.ticks().iter().map(|&u| axis.label(u)).collect()
    }

    #[test]
    fn issue_17_a_narrow_positive_span_gets_a_linear_axis_with_readable_ticks() {
        let axis = Axis::auto(0.54, 0.67, 10.0);
        assert_eq!(axis.scale(), Scale::Linear);
        assert_eq!(
            labels(&axis),
            ["0.54", "0.56", "0.58", "0.60", "0.62", "0.64", "0.66"]
        );
    }

    #[test]
    fn issue_17_costs_over_decades_get_a_log_axis_labelled_at_round_values() {
        let axis = Axis::auto(200.0, 30_000.0, 10.0);
        assert_eq!(axis.scale(), Scale::Log);
        assert_eq!(
            labels(&axis),
            ["200", "500", "1000", "2000", "5000", "10000", "20000"]
        );
        // Many decades: only the powers of ten.
        let wide = Axis::auto(0.01, 1.0e6, 10.0);
        assert_eq!(
            labels(&wide),
            ["0.01", "0.1", "1", "10", "100", "1000", "10000", "100000", "1e6"]
        );
    }

    #[test]
    fn issue_17_the_rollout_axis_starts_where_the_data_starts_and_labels_its_end() {
        let axis = Axis::auto(10.0, 1000.0, 30.0);
        let range = axis.range();
        assert!((range.start - 1.0).abs() < 1e-12 && (range.end - 3.0).abs() < 1e-12);
        let l = labels(&axis);
        assert_eq!(l.first().map(String::as_str), Some("10"));
        assert_eq!(l.last().map(String::as_str), Some("1000"), "{l:?}");
    }

    #[test]
    fn issue_17_no_tick_reads_minus_zero() {
        for (lo, hi) in [(-0.1, 0.25), (-1e-17, 1.6), (-0.3, 0.2), (-0.45, 0.8)] {
            let axis = Axis::linear(lo, hi);
            let l = labels(&axis);
            let negative_zero = |s: &String| {
                s.strip_prefix('\u{2212}')
                    .is_some_and(|rest| rest.trim_matches(['0', '.']).is_empty())
            };
            assert!(
                l.iter().all(|s| !s.starts_with('-') && !negative_zero(s)),
                "{l:?}"
            );
            assert!(l
                .iter()
                .any(|s| s.trim_start_matches(['0', '.']).is_empty()));
        }
        let l = labels(&Axis::linear(-1.5, 1.5));
        assert_eq!(
            l,
            [
                "\u{2212}1.5",
                "\u{2212}1.0",
                "\u{2212}0.5",
                "0.0",
                "0.5",
                "1.0",
                "1.5"
            ]
        );
    }

    #[test]
    fn bands_are_clamped_into_the_axis() {
        let axis = Axis::linear(0.5, 0.7);
        assert_eq!(axis.clamped(0.2), 0.5);
        assert_eq!(axis.clamped(0.9), 0.7);
        let log = Axis::log(1.0, 100.0).unwrap();
        assert_eq!(
            log.clamped(-3.0),
            0.0,
            "a negative value goes to the low end"
        );
        assert_eq!(log.clamped(1.0e4), 2.0);
    }

    #[test]
    fn degenerate_input_still_gives_an_axis() {
        let flat = Axis::linear(0.0, 0.0);
        assert!(flat.range().end > flat.range().start);
        assert!(!flat.ticks().is_empty());
        let nan = Axis::auto(f64::NAN, f64::NAN, 10.0);
        assert_eq!(nan.range(), 0.0..1.0);
        assert!(Axis::log(-1.0, 10.0).is_none());
    }
}
