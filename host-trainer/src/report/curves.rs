//! Learning curves as the thesis draws them (Fig. 4.6, 4.8, 4.13, 4.17):
//! the mean policy's return after every update, mean ± std over runs, per
//! learner, with a reference line (the optimum, the hand-tuned coupling),
//! and under it the success rate where the task has one.
//!
//! The axes follow the data: costs that span decades (the benchmarks of
//! Fig. 4.6) go on log–log axes as their magnitude, "lower is better";
//! anything else is the return on a linear axis, "higher is better". The x
//! axis starts at the first update, not at 1.

use plotters::coord::Shift;
use plotters::prelude::*;
use sim_harness::TaskId;

use super::axis::{extent, Axis, Scale};
use super::figure::{
    chart, legend_column, titled, Descriptions, DrawResult, Entry, Failure, Figure, Sample,
    REFERENCE,
};
use super::names;
use crate::experiment::CurvePoint;

/// Returns whose magnitudes span at least this ratio go on a log axis.
const LOG_RATIO: f64 = 10.0;
/// Rollout counts that span at least this ratio go on a log axis.
const LOG_X_RATIO: f64 = 30.0;
/// Width of the legend column, px.
const LEGEND_WIDTH: u32 = 270;

/// One learner's (or one setting's) runs.
#[derive(Debug, Clone)]
pub struct Series {
    /// In the legend.
    pub name: String,
    /// Its colour.
    pub color: RGBColor,
    /// Each run's curve; the runs share an update schedule.
    pub runs: Vec<Vec<CurvePoint>>,
}

/// A learning-curve figure.
#[derive(Debug, Clone)]
pub struct LearningCurves {
    /// Across the top.
    pub title: String,
    /// The task (for the return's equation).
    pub task: TaskId,
    /// What is measured, e.g. "return" or "test return at 1× σ".
    pub quantity: String,
    /// The curves.
    pub series: Vec<Series>,
    /// A horizontal line, e.g. ("hand-tuned coupling", its test return).
    pub reference: Option<(String, f64)>,
}

/// Mean and standard deviation of `values` (population; 0 for one value).
fn mean_std(values: &[f64]) -> (f64, f64) {
    let n = values.len().max(1) as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    (mean, var.sqrt())
}

/// One series reduced to what is drawn: per update, the rollouts so far,
/// mean and std of the return, and mean and std of the success rate.
struct Stats {
    name: String,
    color: RGBColor,
    runs: usize,
    points: Vec<(f64, f64, f64)>,
    success: Option<Vec<(f64, f64, f64)>>,
}

fn stats(series: &Series) -> Stats {
    let len = series.runs.iter().map(Vec::len).min().unwrap_or(0);
    let mut points = Vec::with_capacity(len);
    let mut success = Vec::with_capacity(len);
    let mut has_success = len > 0;
    for i in 0..len {
        let at: Vec<&CurvePoint> = series.runs.iter().filter_map(|r| r.get(i)).collect();
        let x = at.first().map_or(0.0, |p| p.rollout as f64);
        let values: Vec<f64> = at.iter().map(|p| p.value).collect();
        let (mean, std) = mean_std(&values);
        points.push((x, mean, std));
        // The fraction of test rollouts that succeeded, or success as 0/1.
        let rates: Option<Vec<f64>> = at
            .iter()
            .map(|p| {
                p.success_rate
                    .or(p.success.map(|s| if s { 1.0 } else { 0.0 }))
            })
            .collect();
        match rates {
            Some(r) => {
                let (m, s) = mean_std(&r);
                success.push((x, 100.0 * m, 100.0 * s));
            }
            None => has_success = false,
        }
    }
    Stats {
        name: series.name.clone(),
        color: series.color,
        runs: series.runs.len(),
        points,
        success: has_success.then_some(success),
    }
}

/// Whether the figure shows costs (−return) on a log axis.
fn shows_cost(stats: &[Stats], reference: Option<f64>) -> bool {
    let values: Vec<f64> = stats
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .chain(reference)
        .filter(|v| v.is_finite())
        .collect();
    match extent(values.iter().copied()) {
        Some((lo, hi)) if hi < 0.0 => (-lo) / (-hi) >= LOG_RATIO,
        _ => false,
    }
}

/// The y axis: the means and the reference, widened to the bands by at most
/// twice the means' own span (wider bands are clipped, so that the means
/// stay readable).
fn y_axis(stats: &[Stats], reference: Option<f64>, cost: bool) -> Result<Axis, Failure> {
    let sign = if cost { -1.0 } else { 1.0 };
    let means = stats
        .iter()
        .flat_map(|s| s.points.iter().map(move |p| sign * p.1))
        .chain(reference.map(|r| sign * r));
    let (lo, hi) = extent(means).ok_or(Failure::Empty)?;
    let bands = stats.iter().flat_map(|s| {
        s.points
            .iter()
            .flat_map(move |p| [sign * p.1 - p.2, sign * p.1 + p.2])
    });
    let (blo, bhi) = extent(bands).unwrap_or((lo, hi));
    if cost {
        // Log axis: the band's lower edge may reach zero or below; the means
        // decide the low end.
        let axis = Axis::auto(lo, bhi.min(hi * 4.0).max(hi), LOG_RATIO);
        return Ok(axis.padded(0.03));
    }
    let span = (hi - lo).max(1e-9);
    let axis = Axis::linear(blo.max(lo - 2.0 * span), bhi.min(hi + 2.0 * span));
    Ok(axis.padded(0.03))
}

/// The x axis: from the first update to the last.
fn x_axis(stats: &[Stats]) -> Result<Axis, Failure> {
    let (lo, hi) =
        extent(stats.iter().flat_map(|s| s.points.iter().map(|p| p.0))).ok_or(Failure::Empty)?;
    Ok(Axis::auto(lo, hi.max(lo + 1.0), LOG_X_RATIO))
}

/// Draws `points` (x, mean, std) on `chart` as a clamped band and a line.
fn band_and_line<DB: DrawingBackend<ErrorType: 'static>>(
    chart: &mut ChartContext<'_, DB, super::figure::Coords>,
    x: &Axis,
    y: &Axis,
    points: &[(f64, f64, f64)],
    color: RGBColor,
) -> DrawResult {
    let visible: Vec<&(f64, f64, f64)> =
        points.iter().filter(|p| x.to_axis(p.0).is_some()).collect();
    let ux = |v: f64| x.clamped(v);
    let band: Vec<(f64, f64)> = visible
        .iter()
        .map(|p| (ux(p.0), y.clamped(p.1 + p.2)))
        .chain(
            visible
                .iter()
                .rev()
                .map(|p| (ux(p.0), y.clamped(p.1 - p.2))),
        )
        .collect();
    if band.len() >= 4 {
        chart.draw_series(std::iter::once(Polygon::new(band, color.mix(0.15))))?;
    }
    chart.draw_series(LineSeries::new(
        visible.iter().map(|p| (ux(p.0), y.clamped(p.1))),
        color.stroke_width(3),
    ))?;
    Ok(())
}

fn draw_reference<DB: DrawingBackend<ErrorType: 'static>>(
    chart: &mut ChartContext<'_, DB, super::figure::Coords>,
    x: &Axis,
    y: &Axis,
    value: f64,
) -> DrawResult {
    let u = y.clamped(value);
    let (a, b) = (x.range().start, x.range().end);
    chart.draw_series(DashedLineSeries::new(
        [(a, u), (b, u)],
        10,
        6,
        REFERENCE.stroke_width(2),
    ))?;
    Ok(())
}

impl Figure for LearningCurves {
    fn draw<DB: DrawingBackend<ErrorType: 'static>>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> DrawResult {
        let stats: Vec<Stats> = self.series.iter().map(stats).collect();
        let reference = self.reference.as_ref().map(|r| r.1);
        let cost = shows_cost(&stats, reference);
        let sign = if cost { -1.0 } else { 1.0 };
        let x = x_axis(&stats)?;
        let y = y_axis(&stats, reference, cost)?;
        let eq = names::equation(self.task);
        let y_text = if cost {
            format!("cost = −{} ({eq}; lower is better)", self.quantity)
        } else {
            format!("{} ({eq}, higher is better)", self.quantity)
        };
        let x_text = if x.scale() == Scale::Log {
            "rollouts (log scale)"
        } else {
            "rollouts"
        };

        let area = titled(root, &self.title)?;
        let (w, _) = area.dim_in_pixel();
        let (plots, legend) = area.split_horizontally(w.saturating_sub(LEGEND_WIDTH));
        let with_success = stats.iter().any(|s| s.success.is_some());
        let (top, bottom) = if with_success {
            let (_, h) = plots.dim_in_pixel();
            let (a, b) = plots.split_vertically(h * 68 / 100);
            (a, Some(b))
        } else {
            (plots.clone(), None)
        };

        let mut returns = chart(
            &top,
            &x,
            &y,
            Descriptions {
                x: bottom.is_none().then_some(x_text),
                y: &y_text,
                y_area: 80,
            },
        )?;
        for s in &stats {
            let points: Vec<(f64, f64, f64)> =
                s.points.iter().map(|p| (p.0, sign * p.1, p.2)).collect();
            band_and_line(&mut returns, &x, &y, &points, s.color)?;
        }
        if let Some(r) = reference {
            draw_reference(&mut returns, &x, &y, sign * r)?;
        }

        if let Some(bottom) = &bottom {
            let rate = Axis::linear(0.0, 100.0).padded(0.04);
            let mut success = chart(
                bottom,
                &x,
                &rate,
                Descriptions {
                    x: Some(x_text),
                    y: "success [%]",
                    y_area: 80,
                },
            )?;
            // The mean rate only: a ± std band of rates that are mostly 0
            // or 100 % per run says nothing.
            for s in &stats {
                if let Some(points) = &s.success {
                    let line: Vec<(f64, f64, f64)> =
                        points.iter().map(|p| (p.0, p.1, 0.0)).collect();
                    band_and_line(&mut success, &x, &rate, &line, s.color)?;
                }
            }
        }

        let mut entries: Vec<Entry> = stats
            .iter()
            .map(|s| Entry::new(Sample::Line(s.color, 3), s.name.clone()))
            .collect();
        if let Some((label, value)) = &self.reference {
            entries.push(Entry::new(
                Sample::Dashed(REFERENCE, 2),
                format!("{label} ({})", names::number(*value, 3)),
            ));
        }
        let runs = stats.iter().map(|s| s.runs).max().unwrap_or(0);
        if runs > 1 {
            if let Some(first) = stats.first() {
                entries.push(Entry::new(
                    Sample::Band(first.color),
                    format!("± std over {runs} runs"),
                ));
            }
        }
        entries.push(Entry::new(
            Sample::Note,
            "lines: mean policy, no exploration",
        ));
        if with_success {
            entries.push(Entry::new(Sample::Note, "success: share of test rollouts"));
            for line in names::success(self.task) {
                entries.push(Entry::new(Sample::Note, *line));
            }
            if runs > 1 {
                entries.push(Entry::new(Sample::Note, "(mean over the runs)"));
            }
        }
        legend_column(&legend, &entries)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(rollout: usize, value: f64) -> CurvePoint {
        CurvePoint {
            rollout,
            value,
            success: None,
            success_rate: None,
        }
    }

    fn series(runs: Vec<Vec<CurvePoint>>) -> Vec<Stats> {
        vec![stats(&Series {
            name: "PoWER".into(),
            color: RGBColor(0, 0, 0),
            runs,
        })]
    }

    #[test]
    fn issue_17_benchmark_costs_go_on_log_log_axes_from_the_first_update() {
        let s = series(vec![(1..=100)
            .map(|i| point(10 * i, -30_000.0 / i as f64))
            .collect()]);
        assert!(shows_cost(&s, Some(-195.0)));
        let y = y_axis(&s, Some(-195.0), true).unwrap();
        assert_eq!(y.scale(), Scale::Log);
        let x = x_axis(&s).unwrap();
        assert_eq!(x.scale(), Scale::Log);
        assert!((x.range().start - 1.0).abs() < 1e-12, "{:?}", x.range());
    }

    #[test]
    fn issue_17_a_narrow_return_goes_on_a_linear_axis_with_its_band_clipped() {
        // Means 0.54–0.67 with a band of ±0.3: the axis follows the means,
        // widened by at most twice their span.
        let runs = vec![
            (1..=100)
                .map(|i| point(10 * i, 0.54 + 0.0013 * i as f64 - 0.3))
                .collect(),
            (1..=100)
                .map(|i| point(10 * i, 0.54 + 0.0013 * i as f64 + 0.3))
                .collect(),
        ];
        let s = series(runs);
        assert!(!shows_cost(&s, Some(0.55)));
        let y = y_axis(&s, Some(0.55), false).unwrap();
        assert_eq!(y.scale(), Scale::Linear);
        let r = y.range();
        assert!(r.start > 0.25 && r.end < 0.96, "{r:?}");
        assert!(y.ticks().len() >= 4, "readable ticks: {:?}", y.ticks());
        // Linear x from 10 to 1000 would waste nothing either, but the span
        // of 100× goes on a log axis as the thesis's benchmarks do.
        assert!((x_axis(&s).unwrap().range().start - 1.0).abs() < 1e-12);
    }

    #[test]
    fn success_is_the_mean_rate_over_runs_in_percent() {
        let with = |rate| CurvePoint {
            rollout: 5,
            value: 1.0,
            success: Some(rate == 1.0),
            success_rate: Some(rate),
        };
        let s = stats(&Series {
            name: "x".into(),
            color: RGBColor(0, 0, 0),
            runs: vec![vec![with(1.0)], vec![with(0.5)]],
        });
        let success = s.success.unwrap();
        assert_eq!(success, vec![(5.0, 75.0, 25.0)]);
        // A task without success has no success panel.
        assert!(series(vec![vec![point(1, 1.0)]])[0].success.is_none());
    }
}
