//! Pictures of rollouts, as SVG or PNG (by the file's extension).
//!
//! - Ball-in-a-cup: the cup's and the ball's x, y and z over time (as Fig.
//!   4.18) and a side view (x against z) of both paths with the cup drawn
//!   where it ends.
//! - Other tasks: each commanded dof against the plant's state, any further
//!   plant signal (e.g. the swing-up's torque, with its limit), and the reward.
//!
//! Text uses DejaVu Sans, embedded, so PNGs look the same on any machine.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use sim_harness::{TaskId, TaskInfo, Trace};

use crate::experiment::Comparison;

/// Why a plot could not be drawn.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// The file name ends in neither `.svg` nor `.png`.
    #[error("plot file `{0}` must end in .svg or .png")]
    UnknownFormat(String),
    /// The trace lacks a column the plot needs.
    #[error("the rollout has no column `{0}`")]
    MissingColumn(String),
    /// Drawing or writing failed.
    #[error("cannot draw {path}")]
    Draw {
        /// The file.
        path: String,
        /// What went wrong, as the drawing backend said.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

const SIZE: (u32, u32) = (1200, 800);
const CUP: RGBColor = RGBColor(31, 119, 180);
const BALL: RGBColor = RGBColor(214, 39, 40);
const OTHER: RGBColor = RGBColor(44, 160, 44);
const CUP_LIGHT: RGBColor = RGBColor(150, 195, 230);
const BALL_LIGHT: RGBColor = RGBColor(240, 155, 150);

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// Something that can be drawn on any plotters backend.
trait Figure {
    fn draw<DB: DrawingBackend<ErrorType: 'static>>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> DrawResult;
}

/// Draws `figure` to `path`, SVG or PNG by the extension.
fn render(path: &Path, size: (u32, u32), figure: &impl Figure) -> Result<(), PlotError> {
    register_font();
    let name = path.display().to_string();
    let failed = |f: Failure| match f {
        Failure::MissingColumn(c) => PlotError::MissingColumn(c),
        Failure::Backend(source) => PlotError::Draw {
            path: name.clone(),
            source,
        },
    };
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match extension.as_deref() {
        Some("svg") => {
            let root = SVGBackend::new(path, size).into_drawing_area();
            figure.draw(&root).map_err(failed)?;
            root.present().map_err(|e| failed(e.into()))
        }
        Some("png") => {
            let root = BitMapBackend::new(path, size).into_drawing_area();
            figure.draw(&root).map_err(failed)?;
            root.present().map_err(|e| failed(e.into()))
        }
        _ => Err(PlotError::UnknownFormat(name)),
    }
}

struct RolloutFigure<'a> {
    info: &'a TaskInfo,
    trace: &'a Trace,
}

impl Figure for RolloutFigure<'_> {
    fn draw<DB: DrawingBackend<ErrorType: 'static>>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> DrawResult {
        draw(root, self.info, self.trace)
    }
}

/// Draws the rollout `trace` of `info`'s task to `path`.
pub fn rollout(info: &TaskInfo, trace: &Trace, path: &Path) -> Result<(), PlotError> {
    render(path, SIZE, &RolloutFigure { info, trace })
}

/// What stopped a drawing, before it is tied to a file.
enum Failure {
    MissingColumn(String),
    Backend(Box<dyn std::error::Error + Send + Sync>),
}

impl<E: std::error::Error + Send + Sync + 'static> From<DrawingAreaErrorKind<E>> for Failure {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        Self::Backend(Box::new(e))
    }
}

type DrawResult = Result<(), Failure>;

/// A panel's lines: label, values, colour.
type Lines = Vec<(String, Vec<f64>, RGBColor)>;

fn column(trace: &Trace, name: &str) -> Result<Vec<f64>, Failure> {
    trace
        .column(name)
        .ok_or_else(|| Failure::MissingColumn(name.to_string()))
}

fn range(series: &[&[f64]]) -> (f64, f64) {
    let (lo, hi) = series
        .iter()
        .flat_map(|s| s.iter())
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-3);
    (lo - pad, hi + pad)
}

fn draw<DB: DrawingBackend<ErrorType: 'static>>(
    root: &DrawingArea<DB, Shift>,
    info: &TaskInfo,
    trace: &Trace,
) -> DrawResult {
    root.fill(&WHITE)?;
    let title = format!("{}: {}", info.name(), info.summary);
    let root = root.titled(&title, ("sans-serif", 22))?;
    if info.id.is_ball_in_cup() {
        draw_ball_in_cup(&root, trace)
    } else {
        draw_signals(&root, info, trace)
    }
}

/// One time-series panel with labelled lines.
fn panel<DB: DrawingBackend<ErrorType: 'static>>(
    area: &DrawingArea<DB, Shift>,
    time: &[f64],
    label: &str,
    lines: &[(&str, &[f64], RGBColor)],
    limits: Option<f64>,
) -> DrawResult {
    let series: Vec<&[f64]> = lines.iter().map(|l| l.1).collect();
    let (mut lo, mut hi) = range(&series);
    if let Some(l) = limits {
        lo = lo.min(-l * 1.1);
        hi = hi.max(l * 1.1);
    }
    let t_end = time.last().copied().unwrap_or(1.0).max(1e-3);
    let mut chart = ChartBuilder::on(area)
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, lo..hi)?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc(label)
        .label_style(("sans-serif", 14))
        .draw()?;
    for &(name, values, color) in lines {
        chart
            .draw_series(LineSeries::new(
                time.iter()
                    .zip(values)
                    .filter(|(_, v)| v.is_finite())
                    .map(|(&t, &v)| (t, v)),
                color.stroke_width(2),
            ))?
            .label(name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
    }
    if let Some(l) = limits {
        for bound in [-l, l] {
            chart.draw_series(LineSeries::new(
                [(0.0, bound), (t_end, bound)],
                BLACK.mix(0.5),
            ))?;
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK.mix(0.3))
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(Failure::from)
}

fn draw_ball_in_cup<DB: DrawingBackend<ErrorType: 'static>>(
    root: &DrawingArea<DB, Shift>,
    trace: &Trace,
) -> DrawResult {
    let time = column(trace, "t")?;
    let (left, right) = root.split_horizontally(680);
    let rows = left.split_evenly((3, 1));
    for (area, axis) in rows.iter().zip(["x", "y", "z"]) {
        let cup = column(trace, &format!("cup_{axis}"))?;
        let ball = column(trace, &format!("ball_{axis}"))?;
        panel(
            area,
            &time,
            &format!("{axis} [m]"),
            &[("cup", &cup, CUP), ("ball", &ball, BALL)],
            None,
        )?;
    }
    // Side view: x against z, equal scales, with the cup outline at its final pose.
    let (cx, cz) = (column(trace, "cup_x")?, column(trace, "cup_z")?);
    let (bx, bz) = (column(trace, "ball_x")?, column(trace, "ball_z")?);
    let (xlo, xhi) = range(&[&cx, &bx]);
    let (zlo, zhi) = range(&[&cz, &bz]);
    let span = (xhi - xlo).max(zhi - zlo);
    let (xm, zm) = (0.5 * (xlo + xhi), 0.5 * (zlo + zhi));
    let mut chart = ChartBuilder::on(&right)
        .margin(12)
        .caption("side view (x-z)", ("sans-serif", 18))
        .x_label_area_size(30)
        .y_label_area_size(60)
        .build_cartesian_2d(
            xm - span / 2.0..xm + span / 2.0,
            zm - span / 2.0..zm + span / 2.0,
        )?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("z [m]")
        .label_style(("sans-serif", 14))
        .draw()?;
    for (xs, zs, color, name) in [(&cx, &cz, CUP, "cup"), (&bx, &bz, BALL, "ball")] {
        chart
            .draw_series(LineSeries::new(
                xs.iter()
                    .zip(zs.iter())
                    .filter(|(x, z)| x.is_finite() && z.is_finite())
                    .map(|(&x, &z)| (x, z)),
                color.stroke_width(2),
            ))?
            .label(name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
    }
    if let (Some(&x), Some(&z)) = (cx.last(), cz.last()) {
        let toy = sim_harness::tasks::ball_in_cup::physics::TOY;
        let (r, h) = (toy.cup_radius, toy.cup_height);
        let outline = vec![(x - r, z + h), (x - r, z), (x + r, z), (x + r, z + h)];
        chart
            .draw_series(std::iter::once(PathElement::new(
                outline,
                BLACK.stroke_width(3),
            )))?
            .label("cup at the end")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(3)));
    }
    if let (Some(&x), Some(&z)) = (bx.last(), bz.last()) {
        chart.draw_series(std::iter::once(Circle::new((x, z), 5, BALL.filled())))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK.mix(0.3))
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(Failure::from)
}

fn draw_signals<DB: DrawingBackend<ErrorType: 'static>>(
    root: &DrawingArea<DB, Shift>,
    info: &TaskInfo,
    trace: &Trace,
) -> DrawResult {
    let time = column(trace, "t")?;
    let mut panels: Vec<(String, Lines, Option<f64>)> = Vec::new();
    let mut used = vec!["t".to_string(), "reward".to_string()];
    for dof in &info.dofs {
        let mut lines = vec![(
            format!("{dof} desired"),
            column(trace, &format!("{dof}.cmd"))?,
            CUP,
        )];
        used.extend([
            format!("{dof}.cmd"),
            format!("{dof}.cmd_vel"),
            format!("{dof}.cmd_acc"),
        ]);
        if let Some(actual) = trace.column(dof) {
            lines.push((format!("{dof} plant"), actual, BALL));
            used.push(dof.clone());
        }
        panels.push((dof.clone(), lines, None));
    }
    let torque_limit = info
        .parameters
        .iter()
        .find(|p| p.name == "u_max")
        .and_then(|p| p.value.split_whitespace().next()?.parse::<f64>().ok());
    for name in &trace.columns {
        if used.contains(name) || name.ends_with(".vel") || name.ends_with(".acc") {
            continue;
        }
        let limit = if name == "torque" { torque_limit } else { None };
        panels.push((
            name.clone(),
            vec![(name.clone(), column(trace, name)?, OTHER)],
            limit,
        ));
    }
    panels.push((
        "reward".into(),
        vec![("reward".into(), column(trace, "reward")?, OTHER)],
        None,
    ));
    let areas = root.split_evenly((panels.len(), 1));
    for (area, (label, lines, limit)) in areas.iter().zip(&panels) {
        let borrowed: Vec<(&str, &[f64], RGBColor)> = lines
            .iter()
            .map(|(n, v, c)| (n.as_str(), v.as_slice(), *c))
            .collect();
        panel(area, &time, label, &borrowed, *limit)?;
    }
    Ok(())
}

struct ComparisonFigure<'a> {
    title: &'a str,
    comparison: &'a Comparison,
    reference: Option<(&'a str, f64)>,
}

impl Figure for ComparisonFigure<'_> {
    fn draw<DB: DrawingBackend<ErrorType: 'static>>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> DrawResult {
        draw_comparison(root, self.title, self.comparison, self.reference)
    }
}

/// Draws learning curves as [`comparison`] does, titled `title`, with a
/// horizontal reference line (a baseline's return, say) labelled as given.
pub fn learning_curves(
    title: &str,
    comparison: &Comparison,
    reference: Option<(&str, f64)>,
    path: &Path,
) -> Result<(), PlotError> {
    render(
        path,
        (1000, 700),
        &ComparisonFigure {
            title,
            comparison,
            reference,
        },
    )
}

/// Draws the learning curves of a comparison: mean ± standard deviation over
/// the runs of each learner, on log-log axes (the thesis's Fig. 4.6, 4.8).
/// Negative returns (costs) are drawn as their magnitude, `−return`.
pub fn comparison(
    task: TaskId,
    comparison: &Comparison,
    optimum: Option<f64>,
    path: &Path,
) -> Result<(), PlotError> {
    let cost = comparison
        .runs
        .iter()
        .flat_map(|(_, runs)| runs.iter().flatten())
        .any(|p| p.value < 0.0);
    let title = if cost {
        format!("{task}: cost (−return) of the mean policy, mean ± std over runs")
    } else {
        format!("{task}: return of the mean policy, mean ± std over runs")
    };
    learning_curves(&title, comparison, optimum.map(|o| ("optimum", o)), path)
}

const PALETTE: [RGBColor; 7] = [
    RGBColor(214, 39, 40),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(23, 190, 207),
];

fn draw_comparison<DB: DrawingBackend<ErrorType: 'static>>(
    root: &DrawingArea<DB, Shift>,
    caption: &str,
    comparison: &Comparison,
    reference: Option<(&str, f64)>,
) -> DrawResult {
    root.fill(&WHITE)?;
    let cost = comparison
        .runs
        .iter()
        .flat_map(|(_, runs)| runs.iter().flatten())
        .any(|p| p.value < 0.0);
    let magnitude = |v: f64| if cost { -v } else { v };
    // Mean and std per learner per rollout count (runs share the update schedule).
    let mut series = Vec::new();
    for (algorithm, runs) in &comparison.runs {
        let len = runs.iter().map(Vec::len).min().unwrap_or(0);
        let points: Vec<(f64, f64, f64)> = (0..len)
            .map(|i| {
                let values: Vec<f64> = runs.iter().map(|c| magnitude(c[i].value)).collect();
                let n = values.len() as f64;
                let mean = values.iter().sum::<f64>() / n;
                let std = (values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n).sqrt();
                (runs[0][i].rollout as f64, mean, std)
            })
            .filter(|p| p.0 >= 1.0)
            .collect();
        series.push((*algorithm, points));
    }
    let positive: Vec<f64> = series
        .iter()
        .flat_map(|(_, p)| p.iter().map(|q| q.1))
        .chain(reference.map(|r| magnitude(r.1)))
        .filter(|v| *v > 0.0 && v.is_finite())
        .collect();
    let lo = positive
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
        .max(1e-12);
    let hi = positive
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max)
        .max(lo * 3.0);
    let x_hi = series
        .iter()
        .flat_map(|(_, p)| p.iter().map(|q| q.0))
        .fold(10.0, f64::max);
    let mut chart = ChartBuilder::on(root)
        .margin(15)
        .caption(caption, ("sans-serif", 20))
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d((1.0..x_hi).log_scale(), (lo / 1.5..hi * 1.5).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("rollouts")
        .y_desc(if cost { "−return" } else { "return" })
        .label_style(("sans-serif", 14))
        .draw()?;
    for (i, (algorithm, points)) in series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let band: Vec<(f64, f64)> = points
            .iter()
            .map(|p| (p.0, (p.1 + p.2).max(lo / 1.5)))
            .chain(
                points
                    .iter()
                    .rev()
                    .map(|p| (p.0, (p.1 - p.2).max(lo / 1.5))),
            )
            .collect();
        chart.draw_series(std::iter::once(Polygon::new(band, color.mix(0.15))))?;
        chart
            .draw_series(LineSeries::new(
                points.iter().map(|p| (p.0, p.1.max(lo / 1.5))),
                color.stroke_width(2),
            ))?
            .label(algorithm.name())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
    }
    if let Some((label, o)) = reference {
        let v = magnitude(o);
        if v > 0.0 {
            let label = label.to_string();
            chart
                .draw_series(LineSeries::new([(1.0, v), (x_hi, v)], BLACK.mix(0.6)))?
                .label(label)
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.mix(0.6)));
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK.mix(0.3))
        .label_font(("sans-serif", 14))
        .draw()?;
    Ok(())
}

struct CouplingFigure<'a> {
    title: &'a str,
    traces: &'a [(&'a str, &'a Trace)],
}

impl Figure for CouplingFigure<'_> {
    fn draw<DB: DrawingBackend<ErrorType: 'static>>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> DrawResult {
        root.fill(&WHITE)?;
        let root = root.titled(self.title, ("sans-serif", 22))?;
        let Some((_, first)) = self.traces.first() else {
            return Ok(());
        };
        let time = column(first, "t")?;
        let rows = root.split_evenly((3, 1));
        for (area, axis) in rows.iter().zip(["x", "y", "z"]) {
            let mut lines: Lines = Vec::new();
            for (i, (label, trace)) in self.traces.iter().enumerate() {
                let (cup, ball) = if i == 0 {
                    (CUP, BALL)
                } else {
                    (CUP_LIGHT, BALL_LIGHT)
                };
                lines.push((
                    format!("cup, {label}"),
                    column(trace, &format!("cup_{axis}"))?,
                    cup,
                ));
                lines.push((
                    format!("ball, {label}"),
                    column(trace, &format!("ball_{axis}"))?,
                    ball,
                ));
            }
            let borrowed: Vec<(&str, &[f64], RGBColor)> = lines
                .iter()
                .map(|(n, v, c)| (n.as_str(), v.as_slice(), *c))
                .collect();
            panel(area, &time, &format!("{axis} [m]"), &borrowed, None)?;
        }
        Ok(())
    }
}

/// The cup's and the ball's x, y, z over time for several rollouts from the
/// same initial state (the thesis's Fig. 4.18: with and without coupling).
pub fn coupling_trajectories(
    title: &str,
    traces: &[(&str, &Trace)],
    path: &Path,
) -> Result<(), PlotError> {
    render(path, (1000, 900), &CouplingFigure { title, traces })
}
