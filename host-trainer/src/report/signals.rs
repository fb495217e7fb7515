//! A rollout of a task other than ball-in-a-cup: each commanded dof against
//! the plant, any further plant signal (the swing-up's torque with both of
//! its limits labelled), and the reward per tick, stacked on one time axis,
//! with units where the task has them and the return in the title.

use plotters::coord::Shift;
use plotters::prelude::*;
use sim_harness::{TaskInfo, Trace};

use super::axis::{extent, Axis};
use super::figure::{
    chart, legend_column, titled, Descriptions, DrawResult, Entry, Failure, Figure, Sample, BALL,
    CUP, OTHER, REFERENCE, TICK_FONT,
};
use super::names;

/// Width of the legend column, px.
const LEGEND_WIDTH: u32 = 230;

/// The figure.
#[derive(Debug, Clone, Copy)]
pub struct Signals<'a> {
    /// Across the top.
    pub title: &'a str,
    /// The task.
    pub info: &'a TaskInfo,
    /// The rollout.
    pub trace: &'a Trace,
}

/// One stacked panel.
struct Panel {
    label: String,
    lines: Vec<(String, Vec<f64>, RGBColor)>,
    /// Symmetric limits `±l` drawn and labelled.
    limit: Option<(f64, &'static str)>,
}

fn column(trace: &Trace, name: &str) -> Result<Vec<f64>, Failure> {
    trace
        .column(name)
        .ok_or_else(|| Failure::MissingColumn(name.to_string()))
}

/// The torque limit from the task's parameter list (`u_max`, "1.5 N·m").
fn torque_limit(info: &TaskInfo) -> Option<f64> {
    info.parameters
        .iter()
        .find(|p| p.name == "u_max")
        .and_then(|p| p.value.split_whitespace().next()?.parse::<f64>().ok())
}

fn panels(info: &TaskInfo, trace: &Trace) -> Result<Vec<Panel>, Failure> {
    let task = info.id;
    let mut out = Vec::new();
    let mut used = vec!["t".to_string(), "reward".to_string()];
    for dof in &info.dofs {
        let symbol = names::symbol(task, dof);
        let mut lines = vec![(
            format!("{symbol} desired"),
            column(trace, &format!("{dof}.cmd"))?,
            CUP,
        )];
        used.extend([
            format!("{dof}.cmd"),
            format!("{dof}.cmd_vel"),
            format!("{dof}.cmd_acc"),
        ]);
        if let Some(actual) = trace.column(dof) {
            lines.push((format!("{symbol} of the plant"), actual, BALL));
            used.push(dof.clone());
        }
        out.push(Panel {
            label: names::signal(task, dof),
            lines,
            limit: None,
        });
    }
    for name in &trace.columns {
        if used.contains(name) || name.ends_with(".vel") || name.ends_with(".acc") {
            continue;
        }
        let limit = (name == "torque")
            .then(|| torque_limit(info))
            .flatten()
            .map(|l| (l, "N·m"));
        out.push(Panel {
            label: names::signal(task, name),
            lines: vec![(name.clone(), column(trace, name)?, OTHER)],
            limit,
        });
    }
    out.push(Panel {
        label: format!("reward per tick ({})", names::equation(task)),
        lines: vec![("reward".into(), column(trace, "reward")?, OTHER)],
        limit: None,
    });
    Ok(out)
}

/// The sum of the trace's reward column: the rollout's return.
pub fn trace_return(trace: &Trace) -> Option<f64> {
    trace.column("reward").map(|r| r.iter().sum())
}

impl Figure for Signals<'_> {
    fn draw<DB: DrawingBackend<ErrorType: 'static>>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> DrawResult {
        let time = column(self.trace, "t")?;
        let t_end = time.last().copied().unwrap_or(1.0).max(1e-3);
        let x = Axis::linear(0.0, t_end);
        let panels = panels(self.info, self.trace)?;
        let area = titled(root, self.title)?;
        let (w, _) = area.dim_in_pixel();
        let (plots, legend) = area.split_horizontally(w.saturating_sub(LEGEND_WIDTH));
        let areas = plots.split_evenly((panels.len(), 1));
        let last = panels.len().saturating_sub(1);
        let mut entries = Vec::new();
        for (i, (cell, panel)) in areas.iter().zip(&panels).enumerate() {
            let values = panel
                .lines
                .iter()
                .flat_map(|l| l.1.iter().copied())
                .chain(panel.limit.iter().flat_map(|l| [-l.0, l.0]));
            let (lo, hi) = extent(values).unwrap_or((-1.0, 1.0));
            let y = Axis::linear(lo, hi).padded(0.08);
            let mut c = chart(
                cell,
                &x,
                &y,
                Descriptions {
                    x: (i == last).then_some("t [s]"),
                    y: &panel.label,
                    y_area: 80,
                },
            )?;
            for (name, values, color) in &panel.lines {
                c.draw_series(LineSeries::new(
                    time.iter()
                        .zip(values)
                        .filter(|(_, v)| v.is_finite())
                        .map(|(&t, &v)| (t, v)),
                    color.stroke_width(2),
                ))?;
                entries.push(Entry::new(Sample::Line(*color, 3), name.clone()));
            }
            if let Some((l, unit)) = panel.limit {
                for bound in [l, -l] {
                    c.draw_series(DashedLineSeries::new(
                        [(0.0, bound), (t_end, bound)],
                        10,
                        6,
                        REFERENCE.stroke_width(2),
                    ))?;
                    // Labelled at the right end, between the limits, so
                    // that the labels stay inside the panel.
                    let style = TextStyle::from(TICK_FONT.into_font()).pos(
                        plotters::style::text_anchor::Pos::new(
                            plotters::style::text_anchor::HPos::Right,
                            if bound > 0.0 {
                                plotters::style::text_anchor::VPos::Top
                            } else {
                                plotters::style::text_anchor::VPos::Bottom
                            },
                        ),
                    );
                    let text = if bound > 0.0 {
                        format!("upper limit +{l} {unit}")
                    } else {
                        format!("lower limit \u{2212}{l} {unit}")
                    };
                    // A little inside the limit, off its line.
                    let inside = bound - bound.signum() * 0.02 * (y.range().end - y.range().start);
                    c.draw_series(std::iter::once(Text::new(
                        text,
                        (t_end * 0.995, inside),
                        style,
                    )))?;
                }
                entries.push(Entry::new(
                    Sample::Dashed(REFERENCE, 2),
                    format!("torque limits ±{l} {unit}"),
                ));
            }
        }
        legend_column(&legend, &entries)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_return_is_the_sum_of_the_rewards() {
        let trace = Trace {
            columns: vec!["t".into(), "reward".into()],
            rows: vec![vec![0.0, -0.5], vec![0.002, -0.25]],
        };
        assert_eq!(trace_return(&trace), Some(-0.75));
    }
}
