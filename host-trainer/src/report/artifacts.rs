//! What `host-trainer demo` writes: per task the policies of every stage,
//! the learning curves (CSV, SVG, PNG), the trajectories with and without
//! coupling under one perturbation, an animated replay, the swing-up end to
//! end, and `summary.md` with the table of results.

use std::path::{Path, PathBuf};

use firmware_core::HostPolicy;
use sim_harness::{rollout, RolloutOptions, Task, Trace};

use sim_harness::TaskId;

use super::animation::{self, Clip};
use super::plot::{self, PlotError};
use crate::experiment::seeds::{derive_seed, Stream};
use crate::experiment::{curve_csv, Comparison, CurvePoint};
use crate::learn::Algorithm;
use crate::pipeline::study::{markdown, mean_curve, Study};
use crate::pipeline::swing_up::SwingUpRun;
use crate::pipeline::{coupling_task, CouplingStage, PipelineError, PipelineRun};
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

fn learning_figure(
    w: &mut Writer,
    stem: &str,
    title: &str,
    curves: Vec<Vec<CurvePoint>>,
    reference: Option<(&str, f64)>,
) -> Result<(), ArtifactError> {
    let comparison = Comparison {
        runs: vec![(Algorithm::Power, curves)],
    };
    w.figure(stem, |path| {
        plot::learning_curves(title, &comparison, reference, path)
    })
}

/// A recorded rollout of `policy` on `task` from the perturbation of `seed` at `scale`.
fn replay(
    task: &dyn Task,
    policy: &PolicyFile,
    seed: u64,
    scale: f64,
) -> Result<(Trace, bool), PipelineError> {
    let mut core: HostPolicy = policy.to_policy()?;
    let options = RolloutOptions {
        seed,
        perturbation_scale: scale,
        record: true,
        ..RolloutOptions::default()
    };
    let result = rollout(task, &mut core, &options)?;
    let success = result.outcome.success == Some(true);
    Ok((result.trace.ok_or(PipelineError::NoTrace)?, success))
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
        "{}: PoWER on the shape, return of the mean policy, mean ± std over {} run(s)",
        first.config.task,
        runs.len()
    );
    learning_figure(w, &format!("{dir}/shape-curve"), &title, curves, None)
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
        "{dir} coupling: test return of the mean policy (1× σ), mean ± std over {} run(s)",
        coupled.len()
    );
    learning_figure(
        w,
        &format!("{dir}/coupling-curve"),
        &title,
        curves,
        Some(("hand-tuned coupling", hand)),
    )?;

    // One perturbation, three couplings (Fig. 4.18), and the replay: the
    // first 2× σ perturbation where the learned coupling succeeds and no
    // coupling fails, else the first one.
    let task = run
        .config
        .coupling
        .map_or_else(coupling_task, |c| c.task(run.config.task));
    let base = Stream::Figures.of(run.config.seed);
    let mut chosen = None;
    for i in 0..200 {
        let seed = derive_seed(base, i);
        let (none, none_ok) = replay(&task, &run.shape.learning.policy, seed, 2.0)?;
        let (learned, learned_ok) = replay(&task, &first.learning.policy, seed, 2.0)?;
        if chosen.is_none() || (learned_ok && !none_ok) {
            let (hand, hand_ok) = replay(&task, &first.hand_tuned.policy, seed, 2.0)?;
            chosen = Some((
                seed,
                [(none, none_ok), (hand, hand_ok), (learned, learned_ok)],
            ));
        }
        if learned_ok && !none_ok {
            break;
        }
    }
    let Some((_, [(none, none_ok), (hand, hand_ok), (learned, learned_ok)])) = chosen else {
        return Ok(());
    };
    let verdict = |ok: bool| if ok { "in the cup" } else { "missed" };
    let labels = [
        format!("learned coupling ({})", verdict(learned_ok)),
        format!("no coupling ({})", verdict(none_ok)),
    ];
    w.figure(&format!("{dir}/trajectories"), |path| {
        plot::coupling_trajectories(
            &format!(
                "{dir}, one 2× σ perturbation: cup and ball with and without learned coupling"
            ),
            &[(&labels[0], &learned), (&labels[1], &none)],
            path,
        )
    })?;
    let titles = [
        format!(
            "learned coupling, 2× σ perturbation: {}",
            verdict(learned_ok)
        ),
        format!(
            "hand-tuned coupling, same perturbation: {}",
            verdict(hand_ok)
        ),
        format!("no coupling, same perturbation: {}", verdict(none_ok)),
    ];
    let page = animation::html(
        &format!("{dir}: one perturbation, three couplings"),
        &[
            Clip {
                title: &titles[0],
                trace: &learned,
            },
            Clip {
                title: &titles[1],
                trace: &hand,
            },
            Clip {
                title: &titles[2],
                trace: &none,
            },
        ],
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
    w.figure(&format!("{dir}/imitated-rollout"), |path| {
        plot::rollout(&info, &swing.imitated_trace, path)
    })?;
    w.figure(&format!("{dir}/learned-rollout"), |path| {
        plot::rollout(&info, &swing.learned_trace, path)
    })?;
    learning_figure(
        w,
        &format!("{dir}/shape-curve"),
        "swing-up: PoWER on the shape, cost (−return) of the mean policy",
        vec![swing.learning.curve.clone()],
        None,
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
    }
    if let Some(swing) = swing {
        write_swing_up(&mut w, swing)?;
    }
    let mut summary = String::from("# ball-in-a-cup: the thesis's figures and ours\n\n");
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
