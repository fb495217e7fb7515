//! Pictures of rollouts and learning curves, as SVG or PNG (by the file's
//! extension): the entry points the CLI and [`super::artifacts`] call.
//!
//! - [`rollout`]: one rollout of any task; ball-in-a-cup as the cup's and
//!   the ball's x, y, z over time with a side view ([`super::trajectories`]),
//!   the other tasks as their signals ([`super::signals`]).
//! - [`coupling_trajectories`]: several rollouts from one perturbation side
//!   by side (Fig. 4.18).
//! - [`comparison`] and [`learning_curves`]: learning curves
//!   ([`super::curves`]).
//!
//! Text uses DejaVu Sans, embedded, so PNGs look the same on any machine.

use std::path::Path;

use sim_harness::{TaskId, TaskInfo, Trace};

use super::curves::{LearningCurves, Series};
use super::figure::render;
pub use super::figure::PlotError;
use super::names;
use super::signals::{trace_return, Signals};
use super::trajectories::{crossing_from_reward, Column, Trajectories};
use crate::experiment::Comparison;

/// The pixel size of each figure (the README's test checks the PNGs in
/// `docs/` against these, so a stale picture shows).
pub mod size {
    /// [`super::rollout`] of ball-in-a-cup.
    pub const CUP_ROLLOUT: (u32, u32) = (1400, 860);
    /// [`super::rollout`] of the other tasks.
    pub const SIGNALS: (u32, u32) = (1300, 860);
    /// [`super::coupling_trajectories`].
    pub const TRAJECTORIES: (u32, u32) = (1500, 900);
    /// [`super::comparison`] and [`super::learning_curves`].
    pub const CURVES: (u32, u32) = (1200, 760);
}

/// Draws the rollout `trace` of `info`'s task to `path`, titled with the
/// task and the rollout's return.
pub fn rollout(info: &TaskInfo, trace: &Trace, path: &Path) -> Result<(), PlotError> {
    let title = format!(
        "{}: {}; return {}",
        info.name(),
        info.summary,
        names::number(trace_return(trace).unwrap_or(f64::NAN), 4)
    );
    rollout_titled(info, trace, &title, path)
}

/// [`rollout`] with a title of the caller's (e.g. which policy this is).
pub fn rollout_titled(
    info: &TaskInfo,
    trace: &Trace,
    title: &str,
    path: &Path,
) -> Result<(), PlotError> {
    if info.id.is_ball_in_cup() {
        let columns = [Column {
            label: "cup and ball over time",
            trace,
            crossing: crossing_from_reward(trace),
        }];
        render(
            path,
            size::CUP_ROLLOUT,
            &Trajectories {
                title,
                columns: &columns,
                side_view: true,
            },
        )
    } else {
        render(path, size::SIGNALS, &Signals { title, info, trace })
    }
}

/// The cup's and the ball's x, y, z over time for several rollouts from the
/// same initial state, side by side on one scale (the thesis's Fig. 4.18).
pub fn coupling_trajectories(
    title: &str,
    columns: &[Column<'_>],
    path: &Path,
) -> Result<(), PlotError> {
    render(
        path,
        size::TRAJECTORIES,
        &Trajectories {
            title,
            columns,
            side_view: false,
        },
    )
}

/// Draws learning curves (see [`LearningCurves`]).
pub fn learning_curves(figure: &LearningCurves, path: &Path) -> Result<(), PlotError> {
    render(path, size::CURVES, figure)
}

/// Draws the learning curves of a comparison: the mean policy's return,
/// mean ± standard deviation over the runs of each learner, against the
/// task's optimum where it is known; costs spanning decades on log–log
/// axes as the thesis's Fig. 4.6 and 4.8.
pub fn comparison(
    task: TaskId,
    comparison: &Comparison,
    optimum: Option<f64>,
    path: &Path,
) -> Result<(), PlotError> {
    let runs = comparison
        .runs
        .iter()
        .map(|(_, r)| r.len())
        .max()
        .unwrap_or(0);
    let learners: Vec<&str> = comparison
        .runs
        .iter()
        .map(|(a, _)| names::algorithm(*a))
        .collect();
    let figure = LearningCurves {
        title: format!(
            "{task}: {} on the same task, {} each",
            learners.join(", "),
            names::runs(runs)
        ),
        task,
        quantity: "return".into(),
        series: comparison
            .runs
            .iter()
            .map(|(a, r)| Series {
                name: names::algorithm(*a).to_string(),
                color: names::color(*a),
                runs: r.clone(),
            })
            .collect(),
        reference: optimum.map(|o| ("optimum, return".to_string(), o)),
    };
    learning_curves(&figure, path)
}
