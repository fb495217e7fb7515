//! What figures call things: the learners by the names the thesis gives
//! them, each task's reward equation, the units of its signals, and a
//! colour per learner that stays the same from figure to figure.

use plotters::style::RGBColor;
use sim_harness::TaskId;

use crate::learn::Algorithm;

/// The learner's name as the thesis writes it (the CLI's names are lower case).
pub fn algorithm(algorithm: Algorithm) -> &'static str {
    match algorithm {
        Algorithm::Power => "PoWER",
        Algorithm::Enac => "eNAC",
        Algorithm::Vpg => "VPG",
        Algorithm::Fdg => "FDG",
        Algorithm::Rwr => "eRWR",
        Algorithm::Cmaes => "CMA-ES",
        Algorithm::Pibb => "PI^BB",
    }
}

/// The learner's colour (matplotlib's "tab10", PoWER red as in the thesis).
pub fn color(algorithm: Algorithm) -> RGBColor {
    match algorithm {
        Algorithm::Power => RGBColor(214, 39, 40),
        Algorithm::Enac => RGBColor(31, 119, 180),
        Algorithm::Vpg => RGBColor(44, 160, 44),
        Algorithm::Fdg => RGBColor(255, 127, 14),
        Algorithm::Rwr => RGBColor(148, 103, 189),
        Algorithm::Cmaes => RGBColor(140, 86, 75),
        Algorithm::Pibb => RGBColor(23, 190, 207),
    }
}

/// The equation of the task's return in the thesis.
pub fn equation(task: TaskId) -> &'static str {
    match task {
        TaskId::Reach => "eq. 4.14",
        TaskId::ViaPoint => "eq. 4.15",
        TaskId::SwingUp => "eq. 4.17",
        TaskId::BallInCup | TaskId::BallInCupJoint => "eq. 4.18",
    }
}

/// "1 run", "20 runs".
pub fn runs(n: usize) -> String {
    if n == 1 {
        "1 run".into()
    } else {
        format!("{n} runs")
    }
}

/// What success means on the task, to finish "share of test rollouts …"
/// (lines of a legend note).
pub fn success(task: TaskId) -> &'static [&'static str] {
    match task {
        TaskId::BallInCup | TaskId::BallInCupJoint => &["with the ball in the cup at the end"],
        TaskId::SwingUp => &[
            "within 10° of upright and slower",
            "than 0.5 rad/s at the end",
        ],
        TaskId::Reach | TaskId::ViaPoint => &["that succeed"],
    }
}

/// `value` with `decimals` digits and a typographic minus (never "−0.0").
pub fn number(value: f64, decimals: usize) -> String {
    let text = format!("{value:.decimals$}");
    match text.strip_prefix('-') {
        Some(rest) if rest.trim_matches(['0', '.']).is_empty() => rest.to_string(),
        Some(rest) => format!("\u{2212}{rest}"),
        None => text,
    }
}

/// A trace column's name in a legend: the swing-up's `phi` is φ.
pub fn symbol(task: TaskId, column: &str) -> String {
    match (task, column) {
        (TaskId::SwingUp, "phi") => "φ".into(),
        _ => column.to_string(),
    }
}

/// A trace column's axis description with its unit, for the tasks whose
/// units are known (the swing-up's angle and torque, ball-in-a-cup's
/// positions); the bare name otherwise (the benchmarks are unitless).
pub fn signal(task: TaskId, column: &str) -> String {
    let unit = match (task, column) {
        (TaskId::SwingUp, "phi") => Some(("φ", "rad")),
        (TaskId::SwingUp, "phi.vel") => Some(("φ̇", "rad/s")),
        (TaskId::SwingUp, "torque") => Some(("torque u", "N·m")),
        (TaskId::BallInCup | TaskId::BallInCupJoint, c)
            if c.starts_with("cup_") || c.starts_with("ball_") =>
        {
            Some((c, "m"))
        }
        _ => None,
    };
    match unit {
        Some((name, unit)) => format!("{name} [{unit}]"),
        None => column.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn issue_17_learners_go_by_their_proper_names() {
        let names: Vec<&str> = Algorithm::ALL.iter().map(|&a| algorithm(a)).collect();
        assert_eq!(
            names,
            ["PoWER", "eNAC", "VPG", "FDG", "eRWR", "CMA-ES", "PI^BB"]
        );
        let mut colors: Vec<(u8, u8, u8)> = Algorithm::ALL
            .iter()
            .map(|&a| {
                let c = color(a);
                (c.0, c.1, c.2)
            })
            .collect();
        colors.dedup();
        assert_eq!(colors.len(), Algorithm::ALL.len(), "one colour each");
    }

    #[test]
    fn issue_17_the_swing_up_signals_have_units() {
        assert_eq!(signal(TaskId::SwingUp, "phi"), "φ [rad]");
        assert_eq!(signal(TaskId::SwingUp, "torque"), "torque u [N·m]");
        assert_eq!(signal(TaskId::Reach, "x"), "x");
        assert_eq!(symbol(TaskId::SwingUp, "phi"), "φ");
    }

    #[test]
    fn run_counts_are_singular_or_plural() {
        assert_eq!(runs(1), "1 run");
        assert_eq!(runs(20), "20 runs");
    }

    #[test]
    fn numbers_have_a_proper_minus_and_no_negative_zero() {
        assert_eq!(number(-1.2113, 3), "\u{2212}1.211");
        assert_eq!(number(-0.0001, 2), "0.00");
        assert_eq!(number(0.5, 1), "0.5");
    }
}
