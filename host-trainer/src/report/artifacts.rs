//! What `host-trainer demo` writes: per task the policies of every stage,
//! the learning curves (CSV, SVG, PNG), the trajectories with and without
//! coupling under one perturbation, an animated replay, the swing-up end to
//! end, `summary.md` with the table of results and, per task, `runs.csv`
//! with each run's figures behind it.

use std::path::{Path, PathBuf};

use firmware_core::HostPolicy;
use sim_harness::tasks::ball_in_cup::BallInCup;
use sim_harness::{rollout, RolloutOptions, Task, TaskId, Trace, DT};

use super::animation;
use super::curves::{LearningCurves, Series};
use super::names;
use super::plot::{self, PlotError};
use super::scene::{Clip, Verdict};
use super::trajectories::Column;
use crate::experiment::seeds::{derive_seed, Stream};
use crate::experiment::{curve_csv, CurvePoint};
use crate::learn::Algorithm;
use crate::pipeline::study::{markdown, mean_curve, runs_csv, Study};
use crate::pipeline::swing_up::SwingUpRun;
use crate::pipeline::{coupling_task_on, CouplingStage, PipelineError, PipelineRun};
use crate::policy::PolicyFile;

/// Why the demo's files could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ArtifactError {
    /// A file could not be written.
    #[error("cannot write {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A plot could not be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// A replayed rollout failed.
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
}

/// The perturbation of the trajectories and the replay, in multiples of
/// the training σ (the thesis's robustness test).
const SCALE: f64 = 2.0;

struct Writer {
    dir: PathBuf,
    written: usize,
}

impl Writer {
    fn file(&mut self, name: &str, text: &str) -> Result<(), ArtifactError> {
        let path = self.dir.join(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|source| ArtifactError::Io {
                path: parent.to_path_buf(),
                source,
            })?;
        }
        std::fs::write(&path, text).map_err(|source| ArtifactError::Io { path, source })?;
        self.written += 1;
        Ok(())
    }

    fn policy(&mut self, name: &str, policy: &PolicyFile) -> Result<(), ArtifactError> {
        self.file(name, &policy.to_json())
    }

    /// Both formats of one figure, through `draw`.
    fn figure(
        &mut self,
        stem: &str,
        draw: impl Fn(&Path) -> Result<(), PlotError>,
    ) -> Result<(), ArtifactError> {
        for ext in ["svg", "png"] {
            let path = self.dir.join(format!("{stem}.{ext}"));
            if let Some(parent) = path.parent() {
                std::fs::create_dir_all(parent).map_err(|source| ArtifactError::Io {
                    path: parent.to_path_buf(),
                    source,
                })?;
            }
            draw(&path)?;
            self.written += 1;
        }
        Ok(())
    }
}

/// PoWER's curves over `curves` (one per run) as a learning-curve figure.
fn learning_figure(
    w: &mut Writer,
    stem: &str,
    figure: LearningFigure<'_>,
    curves: Vec<Vec<CurvePoint>>,
) -> Result<(), ArtifactError> {
    let figure = LearningCurves {
        title: figure.title.to_string(),
        task: figure.task,
        quantity: figure.quantity.to_string(),
        series: vec![Series {
            name: names::algorithm(Algorithm::Power).to_string(),
            color: names::color(Algorithm::Power),
            runs: curves,
        }],
        reference: figure.reference.map(|(l, v)| (l.to_string(), v)),
    };
    w.figure(stem, |path| plot::learning_curves(&figure, path))
}

/// The words of a learning-curve figure.
struct LearningFigure<'a> {
    title: &'a str,
    task: TaskId,
    quantity: &'a str,
    reference: Option<(&'a str, f64)>,
}

/// A recorded rollout and what the task made of it.
struct Replayed {
    trace: Trace,
    verdict: Verdict,
}

/// Runs `policy` on `task` from the perturbation of `seed` at `scale`,
/// recording the trace when `record`.
fn run(
    task: &dyn Task,
    policy: &PolicyFile,
    seed: u64,
    scale: f64,
    record: bool,
) -> Result<sim_harness::RolloutResult, PipelineError> {
    let mut core: HostPolicy = policy.to_policy()?;
    let options = RolloutOptions {
        seed,
        perturbation_scale: scale,
        record,
        ..RolloutOptions::default()
    };
    Ok(rollout(task, &mut core, &options)?)
}

/// Whether `policy` keeps the ball from the perturbation of `seed` at `scale`.
fn succeeds(
    task: &BallInCup,
    policy: &PolicyFile,
    seed: u64,
    scale: f64,
) -> Result<bool, PipelineError> {
    Ok(run(task, policy, seed, scale, false)?.outcome.success == Some(true))
}

/// The recorded rollout of `policy` on `task` from the perturbation of
/// `seed` at `scale`, and when the ball came down through the rim plane.
///
/// The tick of the crossing is the task's own: eq. 4.18 pays
/// `exp(−α d²)` at that tick and nothing elsewhere, so the same rollout
/// with `α = 0` (nothing else depends on α) pays exactly 1 there, where
/// with the task's α a far miss can underflow to 0.
fn replay(
    task: &BallInCup,
    policy: &PolicyFile,
    seed: u64,
    scale: f64,
) -> Result<Replayed, PipelineError> {
    let recorded = run(task, policy, seed, scale, true)?;
    let marker = run(&task.with_alpha(0.0), policy, seed, scale, false)?;
    let trace = recorded.trace.ok_or(PipelineError::NoTrace)?;
    let crossing_row = marker
        .rewards
        .iter()
        .position(|r| *r > 0.0)
        .map(|k| (k + 1).min(trace.rows.len().saturating_sub(1)));
    Ok(Replayed {
        trace,
        verdict: Verdict {
            success: recorded.outcome.success == Some(true),
            miss_distance: recorded.outcome.miss_distance,
            crossing_row,
        },
    })
}

fn write_shape(w: &mut Writer, dir: &str, runs: &[PipelineRun]) -> Result<(), ArtifactError> {
    let Some(first) = runs.first() else {
        return Ok(());
    };
    w.policy(&format!("{dir}/imitated.json"), &first.shape.imitated)?;
    w.policy(&format!("{dir}/learned.json"), &first.shape.learning.policy)?;
    w.file(
        &format!("{dir}/shape-curve.csv"),
        &curve_csv(&first.shape.learning.curve),
    )?;
    let curves: Vec<Vec<CurvePoint>> = runs
        .iter()
        .map(|r| r.shape.learning.curve.clone())
        .collect();
    let title = format!(
        "{}: PoWER on the shape from the imitation, nominal initial state, {}",
        first.config.task,
        names::runs(runs.len())
    );
    learning_figure(
        w,
        &format!("{dir}/shape-curve"),
        LearningFigure {
            title: &title,
            task: first.config.task,
            quantity: "return",
            reference: None,
        },
        curves,
    )
}

fn write_coupling(w: &mut Writer, dir: &str, runs: &[PipelineRun]) -> Result<(), ArtifactError> {
    let coupled: Vec<&CouplingStage> = runs.iter().filter_map(|r| r.coupling.as_ref()).collect();
    let (Some(first), Some(run)) = (coupled.first(), runs.first()) else {
        return Ok(());
    };
    w.policy(&format!("{dir}/coupled-zero-gains.json"), &first.uncoupled)?;
    w.policy(
        &format!("{dir}/coupled-hand-tuned.json"),
        &first.hand_tuned.policy,
    )?;
    w.policy(
        &format!("{dir}/coupled-learned.json"),
        &first.learning.policy,
    )?;
    w.file(
        &format!("{dir}/coupling-curve.csv"),
        &curve_csv(&first.learning.curve),
    )?;
    let curves: Vec<Vec<CurvePoint>> = coupled.iter().map(|c| c.learning.curve.clone()).collect();
    let borrowed: Vec<&[CurvePoint]> = curves.iter().map(Vec::as_slice).collect();
    w.file(
        &format!("{dir}/coupling-curve-mean.csv"),
        &curve_csv(&mean_curve(&borrowed)),
    )?;
    let hand = coupled.iter().map(|c| c.hand_tuned_test.value).sum::<f64>() / coupled.len() as f64;
    let title = format!(
        "{dir}: PoWER on the coupling gains, perturbed at 1× σ, {}",
        names::runs(coupled.len())
    );
    learning_figure(
        w,
        &format!("{dir}/coupling-curve"),
        LearningFigure {
            title: &title,
            task: run.config.task,
            quantity: "test return at 1× σ",
            reference: Some(("hand-tuned coupling", hand)),
        },
        curves,
    )?;

    // One perturbation, three couplings (Fig. 4.18), and the replay: the
    // first 2× σ perturbation where the learned coupling succeeds and no
    // coupling fails, else the first one.
    let task = run.config.coupling.map_or_else(
        || coupling_task_on(run.config.tracking),
        |c| c.task(run.config.task, run.config.tracking),
    );
    let base = Stream::Figures.of(run.config.seed);
    let uncoupled = &run.shape.learning.policy;
    let learned_policy = &first.learning.policy;
    let mut seed = derive_seed(base, 0);
    for i in 0..200 {
        let candidate = derive_seed(base, i);
        if succeeds(&task, learned_policy, candidate, SCALE)?
            && !succeeds(&task, uncoupled, candidate, SCALE)?
        {
            seed = candidate;
            break;
        }
    }
    let clips = [
        (
            "learned coupling",
            replay(&task, learned_policy, seed, SCALE)?,
        ),
        (
            "hand-tuned coupling",
            replay(&task, &first.hand_tuned.policy, seed, SCALE)?,
        ),
        ("no coupling", replay(&task, uncoupled, seed, SCALE)?),
    ];
    let labels: Vec<String> = clips
        .iter()
        .map(|(name, r)| format!("{name}: {}", r.verdict.short()))
        .collect();
    let columns: Vec<Column<'_>> = clips
        .iter()
        .zip(&labels)
        .map(|((_, r), label)| Column {
            label,
            trace: &r.trace,
            crossing: r.verdict.crossing_row.map(|k| k as f64 * DT),
        })
        .collect();
    w.figure(&format!("{dir}/trajectories"), |path| {
        plot::coupling_trajectories(
            &format!("{dir}: one {SCALE}× σ perturbation, learned, hand-tuned and no coupling"),
            &columns,
            path,
        )
    })?;
    let replay_clips: Vec<Clip<'_>> = clips
        .iter()
        .map(|(name, r)| Clip {
            name,
            trace: &r.trace,
            verdict: r.verdict,
        })
        .collect();
    let page = animation::html(
        &format!("{dir}: one perturbation, three couplings"),
        &replay_clips,
        SCALE,
    );
    w.file(&format!("{dir}/replay.html"), &page)
}

fn write_swing_up(w: &mut Writer, swing: &SwingUpRun) -> Result<(), ArtifactError> {
    let dir = "swing-up";
    w.policy(&format!("{dir}/imitated.json"), &swing.imitated)?;
    w.policy(&format!("{dir}/learned.json"), &swing.learning.policy)?;
    w.file(
        &format!("{dir}/shape-curve.csv"),
        &curve_csv(&swing.learning.curve),
    )?;
    w.file(
        &format!("{dir}/learned-rollout.csv"),
        &swing.learned_trace.to_csv(),
    )?;
    let info = crate::pipeline::swing_up::TASK.task().info();
    let imitated = format!(
        "swing-up, the imitated demonstration under the torque limit: return {}",
        names::number(swing.imitated_score.value, 3)
    );
    w.figure(&format!("{dir}/imitated-rollout"), |path| {
        plot::rollout_titled(&info, &swing.imitated_trace, &imitated, path)
    })?;
    let end = swing.learning.curve.last();
    let learned = format!(
        "swing-up, learned by PoWER in {} rollouts: return {}{}",
        swing.learning.rollouts,
        names::number(end.map_or(f64::NAN, |p| p.value), 3),
        match end.and_then(|p| p.success) {
            Some(true) => ", upright at the end",
            Some(false) => ", not upright at the end",
            None => "",
        }
    );
    w.figure(&format!("{dir}/learned-rollout"), |path| {
        plot::rollout_titled(&info, &swing.learned_trace, &learned, path)
    })?;
    learning_figure(
        w,
        &format!("{dir}/shape-curve"),
        LearningFigure {
            title: "swing-up: PoWER on the shape from the imitation, 1 run",
            task: TaskId::SwingUp,
            quantity: "return",
            reference: None,
        },
        vec![swing.learning.curve.clone()],
    )
}

/// Writes everything about `study` (figures from its first runs) and
/// `swing` under `dir`; returns how many files.
pub fn write(
    study: &Study,
    swing: Option<&SwingUpRun>,
    dir: &Path,
) -> Result<usize, ArtifactError> {
    let mut w = Writer {
        dir: dir.to_path_buf(),
        written: 0,
    };
    for (task, runs) in [
        (TaskId::BallInCup, &study.cartesian),
        (TaskId::BallInCupJoint, &study.joint),
    ] {
        write_shape(&mut w, task.name(), runs)?;
        write_coupling(&mut w, task.name(), runs)?;
        if !runs.is_empty() {
            w.file(&format!("{}/runs.csv", task.name()), &runs_csv(runs))?;
        }
    }
    if let Some(swing) = swing {
        write_swing_up(&mut w, swing)?;
    }
    let mut summary = String::from("# ball-in-a-cup: the thesis's figures and ours\n\n");
    let plants: Vec<String> = study
        .cartesian
        .iter()
        .chain(&study.joint)
        .map(|r| r.config.tracking.to_string())
        .fold(Vec::new(), |mut seen, t| {
            if !seen.contains(&t) {
                seen.push(t);
            }
            seen
        });
    summary.push_str(&format!(
        "Plant: `--tracking {}` (see `host-trainer tasks`).\n\n",
        plants.join(", ")
    ));
    summary.push_str(&markdown(&study.table()));
    if let Some(s) = swing {
        let last = s.learning.curve.last().map_or(f64::NAN, |p| p.value);
        summary.push_str(&format!(
            "\nswing-up: return {:.4} imitated, {:.4} after {} rollouts of PoWER\n",
            s.imitated_score.value, last, s.learning.rollouts
        ));
    }
    w.file("summary.md", &summary)?;
    Ok(w.written)
}
