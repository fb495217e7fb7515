//! Many runs of the pipeline and the thesis's figures over them (§4.4,
//! §4.5): the table the README shows, with the thesis's value beside ours.

use rayon::prelude::*;

use super::config::PipelineConfig;
use super::error::PipelineError;
use super::progress::Progress;
use super::run::{run, CouplingStage, PipelineRun};
use crate::experiment::seeds::study_run_seed;
use crate::experiment::CurvePoint;

/// Independent runs of the Cartesian and the joint-space pipeline.
#[derive(Debug, Clone)]
pub struct Study {
    /// Runs of the Cartesian pipeline (shape and coupling).
    pub cartesian: Vec<PipelineRun>,
    /// Runs of the joint-space pipeline (shape only).
    pub joint: Vec<PipelineRun>,
}

/// Runs `runs` seeds (derived from `seed`) of each config maker, in parallel.
pub fn study(
    runs: usize,
    seed: u64,
    joint: bool,
    adjust: &(dyn Fn(PipelineConfig) -> PipelineConfig + Sync),
    progress: &dyn Progress,
) -> Result<Study, PipelineError> {
    let one = |make: fn(u64) -> PipelineConfig, r: usize| {
        let config = adjust(make(study_run_seed(seed, r)));
        run(&config, progress)
    };
    let cartesian = (0..runs)
        .into_par_iter()
        .map(|r| one(PipelineConfig::cartesian, r))
        .collect::<Result<Vec<_>, _>>()?;
    let joint = if joint {
        (0..runs)
            .into_par_iter()
            .map(|r| one(PipelineConfig::joint, r))
            .collect::<Result<Vec<_>, _>>()?
    } else {
        Vec::new()
    };
    Ok(Study { cartesian, joint })
}

/// Mean and population standard deviation.
pub fn mean_std(values: &[f64]) -> Option<(f64, f64)> {
    if values.is_empty() {
        return None;
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    Some((mean, var.sqrt()))
}

/// `mean ± std (k of n runs)` of the runs that have a value.
fn over_runs(values: &[Option<usize>]) -> String {
    let got: Vec<f64> = values.iter().flatten().map(|&v| v as f64).collect();
    let n = values.len();
    match mean_std(&got) {
        None => format!("never (0 of {n} runs)"),
        Some((m, s)) if got.len() == n => format!("{m:.0} ± {s:.0} ({n} runs)"),
        Some((m, s)) => format!(
            "{m:.0} ± {s:.0} ({} of {n} runs; the others never)",
            got.len()
        ),
    }
}

/// The mean over runs of the curves, point by point.
pub fn mean_curve(curves: &[&[CurvePoint]]) -> Vec<CurvePoint> {
    let len = curves.iter().map(|c| c.len()).min().unwrap_or(0);
    (0..len)
        .map(|i| {
            let n = curves.len() as f64;
            let value = curves.iter().map(|c| c[i].value).sum::<f64>() / n;
            let rate = curves
                .iter()
                .map(|c| c[i].success_rate.unwrap_or(0.0))
                .sum::<f64>()
                / n;
            CurvePoint {
                rollout: curves[0][i].rollout,
                value,
                success: None,
                success_rate: Some(rate),
            }
        })
        .collect()
}

/// One row of the results table.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// What is measured.
    pub result: String,
    /// The thesis's figure.
    pub thesis: String,
    /// Ours.
    pub ours: String,
}

impl Study {
    /// The thesis's figures and ours.
    pub fn table(&self) -> Vec<Row> {
        let mut rows = Vec::new();
        let mut row = |result: &str, thesis: &str, ours: String| {
            rows.push(Row {
                result: result.to_string(),
                thesis: thesis.to_string(),
                ours,
            })
        };
        let joint = [
            "misses by several cm",
            "42 (robot)",
            "~75",
            "virtually none",
        ];
        shape_rows(&mut row, "joint-space (7 DOF)", &self.joint, joint);
        let cartesian = ["goes in, off the center", "—", "60–80", "—"];
        shape_rows(&mut row, "Cartesian", &self.cartesian, cartesian);
        coupling_rows(&mut row, "Cartesian", &self.cartesian);
        coupling_rows(&mut row, "joint-space", &self.joint);
        rows
    }
}

/// The imitation and shape-learning rows of one task's runs, with the
/// thesis's figures for: the imitation, first success, regular success and
/// failed trials after 100 rollouts.
fn shape_rows(
    row: &mut impl FnMut(&str, &str, String),
    task: &str,
    runs: &[PipelineRun],
    thesis: [&str; 4],
) {
    let Some(first) = runs.first() else {
        return;
    };
    let imitated =
        first
            .shape
            .imitated_score
            .success
            .map_or("—", |s| if s { "succeeds" } else { "misses" });
    row(
        &format!("{task}: the imitation"),
        thesis[0],
        imitated.to_string(),
    );
    let first_success: Vec<_> = runs.iter().map(|r| r.shape.first_success()).collect();
    row(
        &format!("{task}, no perturbation: rollouts to first success"),
        thesis[1],
        over_runs(&first_success),
    );
    let regular: Vec<_> = runs.iter().map(|r| r.shape.constant_success()).collect();
    row(
        &format!("{task}, no perturbation: rollouts to constant success"),
        thesis[2],
        over_runs(&regular),
    );
    let (failed, tried) = runs.iter().fold((0, 0), |(f, t), r| {
        let (a, b) = r.shape.failures_after(100);
        (f + a, t + b)
    });
    row(
        &format!("{task}: failed exploratory rollouts after 100"),
        thesis[3],
        format!(
            "{failed} of {tried} ({:.1} %)",
            100.0 * failed as f64 / tried.max(1) as f64
        ),
    );
}

/// The coupling and robustness rows of one task's runs.
fn coupling_rows(row: &mut impl FnMut(&str, &str, String), task: &str, runs: &[PipelineRun]) {
    if runs.is_empty() {
        return;
    }
    let cartesian = task == "Cartesian";
    let coupled: Vec<&CouplingStage> = runs.iter().filter_map(|r| r.coupling.as_ref()).collect();
    // The coupling configuration of a run that ran its coupling stage.
    let configured = runs
        .iter()
        .find_map(|r| r.coupling.as_ref().and(r.config.coupling.as_ref()));
    if let Some(c) = configured {
        row(
            &format!("{task} coupling: perturbations learned on / hand-tuned on"),
            if cartesian {
                "the desired stability region / small"
            } else {
                "—"
            },
            format!("{}× σ / {}× σ", c.training_scale, c.hand_tuning_scale),
        );
        row(
            &format!("{task} coupling: rollouts to converge (test return within 5 % of final)"),
            if cartesian { "600–800" } else { "—" },
            over_runs(
                &coupled
                    .iter()
                    .map(|c| c.converged_after())
                    .collect::<Vec<_>>(),
            ),
        );
        row(
            &format!("{task} coupling: learned beats hand-tuned (test return) after"),
            if cartesian {
                "< 50 rollouts"
            } else {
                "no hand-tuned gains found"
            },
            over_runs(
                &coupled
                    .iter()
                    .map(|c| c.beats_hand_tuned_after())
                    .collect::<Vec<_>>(),
            ),
        );
    }
    for scale in super::run::HELD_OUT_SCALES {
        let labels: &[&str] = if coupled.is_empty() {
            &["none"]
        } else {
            &["none", "hand-tuned", "learned"]
        };
        let cells: Vec<String> = labels
            .iter()
            .map(|label| {
                let rates: Vec<f64> = runs
                    .iter()
                    .filter_map(|r| r.success_percent(label, scale))
                    .collect();
                mean_std(&rates).map_or("—".into(), |(m, s)| format!("{m:.0} ± {s:.0} %"))
            })
            .collect();
        let thesis = match (cartesian, scale) {
            (true, s) if s <= 1.0 => "hand-tuned copes with small perturbations",
            (true, s) if s <= 2.0 => "learned works at 2× σ",
            (true, _) => "learned pushes the limits significantly further",
            (false, _) => "learned works, worse than Cartesian",
        };
        row(
            &format!(
                "{task}: success at {scale}× σ, held-out perturbations: {}",
                labels.join(" / ")
            ),
            thesis,
            cells.join(" / "),
        );
    }
}

/// The figures the table summarises, one row per run: the run's seed,
/// the shape stage's first and constant success and its failed
/// explorations after 100 rollouts, the coupling stage's convergence and
/// when it beat the hand-tuned gains (empty where never, or without a
/// coupling stage), and the held-out success rate, %, of each coupling at
/// each scale of σ (the seed is the run's own, derived from the study's).
/// It is what `demo` writes as `<task>/runs.csv`, so the runs that pull a
/// mean down can be found.
pub fn runs_csv(runs: &[PipelineRun]) -> String {
    let labels = ["none", "hand-tuned", "learned"];
    let mut out = String::from(
        "run,seed,first_success,constant_success,failed_after_100,explored_after_100,\
         coupling_converged,beats_hand_tuned",
    );
    for scale in super::run::HELD_OUT_SCALES {
        for label in labels {
            out.push_str(&format!(",success_{label}_{scale}x"));
        }
    }
    out.push('\n');
    let cell = |v: Option<usize>| v.map_or(String::new(), |v| v.to_string());
    for (r, run) in runs.iter().enumerate() {
        let (failed, explored) = run.shape.failures_after(100);
        let coupling = run.coupling.as_ref();
        out.push_str(&format!(
            "{r},{},{},{},{failed},{explored},{},{}",
            run.config.seed,
            cell(run.shape.first_success()),
            cell(run.shape.constant_success()),
            cell(coupling.and_then(CouplingStage::converged_after)),
            cell(coupling.and_then(CouplingStage::beats_hand_tuned_after)),
        ));
        for scale in super::run::HELD_OUT_SCALES {
            for label in labels {
                let rate = run.success_percent(label, scale);
                out.push_str(&rate.map_or(",".into(), |v| format!(",{v}")));
            }
        }
        out.push('\n');
    }
    out
}

/// The table as Markdown.
pub fn markdown(rows: &[Row]) -> String {
    let mut out = String::from("| result | thesis | ours |\n|---|---|---|\n");
    for r in rows {
        out.push_str(&format!("| {} | {} | {} |\n", r.result, r.thesis, r.ours));
    }
    out
}
