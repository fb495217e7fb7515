//! The cup's and the ball's x, y and z over time, one column per rollout
//! (the thesis's Fig. 4.18: the same perturbation with learned, hand-tuned
//! and no coupling), every row on one scale so that columns compare, the
//! moment the ball comes down through the rim plane marked, and one legend
//! above the panels. A single rollout gets a side view (x against z, equal
//! scales) beside it, with the cup drawn where it ends.
//!
//! A caught ball shows as overlapping x and y curves of cup and ball and
//! parallel z curves after the catch, as in the thesis's figure.

use plotters::coord::Shift;
use plotters::prelude::*;
use sim_harness::tasks::ball_in_cup::physics::TOY;
use sim_harness::Trace;

use super::axis::{extent, Axis};
use super::figure::{
    chart, legend_row, titled, Descriptions, DrawResult, Entry, Failure, Figure, Sample, BALL,
    CAPTION_FONT, CUP, REFERENCE,
};

/// One rollout's column.
#[derive(Debug, Clone, Copy)]
pub struct Column<'a> {
    /// Above the column, e.g. "learned coupling: in the cup".
    pub label: &'a str,
    /// The trace (`t`, `cup_x…z`, `ball_x…z`).
    pub trace: &'a Trace,
    /// When the ball's center came down through the rim plane, s.
    pub crossing: Option<f64>,
}

/// The figure.
#[derive(Debug, Clone, Copy)]
pub struct Trajectories<'a> {
    /// Across the top.
    pub title: &'a str,
    /// One column each.
    pub columns: &'a [Column<'a>],
    /// Draw a side view beside a single column.
    pub side_view: bool,
}

/// The first time at which the trace's reward is positive: eq. 4.18 pays
/// exactly once, at the tick the ball's center comes down through the rim
/// plane, so for ball-in-a-cup this is the crossing (none if the reward
/// underflowed, more than √(745/α) m from the axis).
pub fn crossing_from_reward(trace: &Trace) -> Option<f64> {
    let t = trace.column("t")?;
    let reward = trace.column("reward")?;
    t.iter()
        .zip(&reward)
        .find(|(_, r)| **r > 0.0)
        .map(|(t, _)| *t)
}

fn column(trace: &Trace, name: &str) -> Result<Vec<f64>, Failure> {
    trace
        .column(name)
        .ok_or_else(|| Failure::MissingColumn(name.to_string()))
}

/// One column's series: time and the cup's and ball's x, y, z.
struct Paths {
    t: Vec<f64>,
    cup: [Vec<f64>; 3],
    ball: [Vec<f64>; 3],
}

fn paths(trace: &Trace) -> Result<Paths, Failure> {
    let get = |prefix: &str| -> Result<[Vec<f64>; 3], Failure> {
        Ok([
            column(trace, &format!("{prefix}_x"))?,
            column(trace, &format!("{prefix}_y"))?,
            column(trace, &format!("{prefix}_z"))?,
        ])
    };
    Ok(Paths {
        t: column(trace, "t")?,
        cup: get("cup")?,
        ball: get("ball")?,
    })
}

fn line<DB: DrawingBackend<ErrorType: 'static>>(
    chart: &mut ChartContext<'_, DB, super::figure::Coords>,
    xs: &[f64],
    ys: &[f64],
    color: RGBColor,
) -> DrawResult {
    chart.draw_series(LineSeries::new(
        xs.iter()
            .zip(ys)
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|(&x, &y)| (x, y)),
        color.stroke_width(2),
    ))?;
    Ok(())
}

fn vertical<DB: DrawingBackend<ErrorType: 'static>>(
    chart: &mut ChartContext<'_, DB, super::figure::Coords>,
    at: f64,
    y: &Axis,
) -> DrawResult {
    let r = y.range();
    chart.draw_series(DashedLineSeries::new(
        [(at, r.start), (at, r.end)],
        6,
        5,
        REFERENCE.stroke_width(1),
    ))?;
    Ok(())
}

/// The side view: x against z on equal scales in `area`, cup outline at
/// the end, the ball where it ends.
fn side_view<DB: DrawingBackend<ErrorType: 'static>>(
    area: &DrawingArea<DB, Shift>,
    p: &Paths,
) -> DrawResult {
    let (bx, bz) = (
        extent(p.cup[0].iter().chain(&p.ball[0]).copied()).ok_or(Failure::Empty)?,
        extent(p.cup[2].iter().chain(&p.ball[2]).copied()).ok_or(Failure::Empty)?,
    );
    let (w, h) = area.dim_in_pixel();
    // Pixels of the plotting area, less the label areas and margins of `chart`.
    let (pw, ph) = (
        f64::from(w.saturating_sub(110)),
        f64::from(h.saturating_sub(90)),
    );
    let pad = 0.05 + TOY.cup_radius;
    let (mut x0, mut x1) = (bx.0 - pad, bx.1 + pad);
    let (mut z0, mut z1) = (bz.0 - pad, bz.1 + pad + TOY.cup_height);
    let per_px = ((x1 - x0) / pw).max((z1 - z0) / ph);
    let (xm, zm) = (0.5 * (x0 + x1), 0.5 * (z0 + z1));
    (x0, x1) = (xm - 0.5 * per_px * pw, xm + 0.5 * per_px * pw);
    (z0, z1) = (zm - 0.5 * per_px * ph, zm + 0.5 * per_px * ph);
    let (x, z) = (Axis::linear(x0, x1), Axis::linear(z0, z1));
    let (caption, body) = area.split_vertically(30);
    caption.draw(&Text::new(
        "side view (x–z, equal scales)",
        (80, 8),
        CAPTION_FONT.into_font(),
    ))?;
    let mut c = chart(
        &body,
        &x,
        &z,
        Descriptions {
            x: Some("x [m]"),
            y: "z [m]",
            y_area: 70,
        },
    )?;
    line(&mut c, &p.cup[0], &p.cup[2], CUP)?;
    line(&mut c, &p.ball[0], &p.ball[2], BALL)?;
    if let (Some(&cx), Some(&cz)) = (p.cup[0].last(), p.cup[2].last()) {
        let (r, hh) = (TOY.cup_radius, TOY.cup_height);
        c.draw_series(std::iter::once(PathElement::new(
            vec![
                (cx - r, cz + hh),
                (cx - r, cz),
                (cx + r, cz),
                (cx + r, cz + hh),
            ],
            BLACK.stroke_width(3),
        )))?;
    }
    if let (Some(&bx), Some(&bz)) = (p.ball[0].last(), p.ball[2].last()) {
        if bx.is_finite() && bz.is_finite() {
            c.draw_series(std::iter::once(Circle::new((bx, bz), 6, BALL.filled())))?;
        }
    }
    Ok(())
}

impl Figure for Trajectories<'_> {
    fn draw<DB: DrawingBackend<ErrorType: 'static>>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> DrawResult {
        let all: Vec<Paths> = self
            .columns
            .iter()
            .map(|c| paths(c.trace))
            .collect::<Result<_, _>>()?;
        let t_end = all
            .iter()
            .filter_map(|p| p.t.last().copied())
            .fold(0.0, f64::max)
            .max(1e-3);
        let time = Axis::linear(0.0, t_end);
        // One scale per row across the columns.
        let rows: Vec<Axis> = (0..3)
            .map(|k| {
                let values = all
                    .iter()
                    .flat_map(|p| p.cup[k].iter().chain(&p.ball[k]).copied());
                let (lo, hi) = extent(values).unwrap_or((-1.0, 1.0));
                let span = (hi - lo).max(0.02);
                let mid = 0.5 * (lo + hi);
                Axis::linear(mid - 0.5 * span, mid + 0.5 * span).padded(0.06)
            })
            .collect();

        let area = titled(root, self.title)?;
        let (legend, body) = area.split_vertically(34);
        let mut entries = vec![
            Entry::new(Sample::Line(CUP, 3), "cup"),
            Entry::new(Sample::Line(BALL, 3), "ball"),
            Entry::new(
                Sample::Dashed(REFERENCE, 2),
                "the ball comes down through the rim plane (eq. 4.18 is paid here)",
            ),
        ];
        if self.side_view {
            entries.push(Entry::new(Sample::Line(BLACK, 3), "cup at the end"));
        }
        legend_row(&legend, &entries)?;

        let (w, _) = body.dim_in_pixel();
        let (panels, side) = if self.side_view && self.columns.len() == 1 {
            let (a, b) = body.split_horizontally(w * 58 / 100);
            (a, Some(b))
        } else {
            (body, None)
        };
        let columns = panels.split_evenly((1, self.columns.len().max(1)));
        for ((area, col), p) in columns.iter().zip(self.columns).zip(&all) {
            let (caption, grid) = area.split_vertically(30);
            caption.draw(&Text::new(
                col.label.to_string(),
                (80, 8),
                CAPTION_FONT.into_font(),
            ))?;
            let cells = grid.split_evenly((3, 1));
            for (k, (cell, y)) in cells.iter().zip(&rows).enumerate() {
                let name = ["x", "y", "z"][k];
                let mut c = chart(
                    cell,
                    &time,
                    y,
                    Descriptions {
                        // The rows share the time axis: labelled once, at the bottom.
                        x: (k == 2).then_some("t [s]"),
                        y: &format!("{name} [m]"),
                        y_area: 70,
                    },
                )?;
                line(&mut c, &p.t, &p.cup[k], CUP)?;
                line(&mut c, &p.t, &p.ball[k], BALL)?;
                if let Some(at) = col.crossing {
                    vertical(&mut c, at, y)?;
                }
            }
        }
        if let (Some(side), Some(p)) = (side, all.first()) {
            side_view(&side, p)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_crossing_is_where_the_reward_is_paid() {
        let trace = Trace {
            columns: vec!["t".into(), "reward".into()],
            rows: vec![
                vec![0.0, 0.0],
                vec![0.002, 0.0],
                vec![0.004, 0.3],
                vec![0.006, 0.0],
            ],
        };
        assert_eq!(crossing_from_reward(&trace), Some(0.004));
        let never = Trace {
            columns: vec!["t".into(), "reward".into()],
            rows: vec![vec![0.0, 0.0]],
        };
        assert_eq!(crossing_from_reward(&never), None);
    }
}
