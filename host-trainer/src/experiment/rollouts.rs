//! The record of every exploratory rollout of a learning run: its number,
//! its return and whether it succeeded; `learn` writes it as `rollouts.csv`
//! next to `curve.csv`, and the pipeline counts the failures of exploration
//! from it.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use crate::learn::Feedback;

/// One exploratory rollout.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RolloutRecord {
    /// Its number in the run, from 1.
    pub rollout: usize,
    /// Its return: the sum of its rewards, as the learner got them.
    #[serde(rename = "return")]
    pub value: f64,
    /// Whether it succeeded, where the task tells.
    pub success: Option<bool>,
}

impl RolloutRecord {
    /// The record of rollout number `rollout` from its feedback.
    pub fn of(rollout: usize, feedback: &Feedback) -> Self {
        Self {
            rollout,
            value: feedback.total_return(),
            success: feedback.success,
        }
    }
}

/// The records as CSV: `rollout,return,success`, success `1`, `0`, or
/// empty where the task does not tell.
pub fn rollouts_csv(records: &[RolloutRecord]) -> String {
    let mut out = String::from("rollout,return,success\n");
    for r in records {
        let success = match r.success {
            Some(true) => "1",
            Some(false) => "0",
            None => "",
        };
        // Written into the string itself: no string per row.
        let _ = writeln!(out, "{},{},{}", r.rollout, r.value, success);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_csv_has_one_row_per_rollout_with_its_return_and_success() {
        let records = [
            RolloutRecord::of(
                1,
                &Feedback {
                    rewards: vec![0.25, 0.5],
                    success: Some(false),
                    exploration_noise: None,
                    summed: None,
                },
            ),
            RolloutRecord::of(2, &Feedback::rewards(vec![1.0])),
        ];
        assert_eq!(
            rollouts_csv(&records),
            "rollout,return,success\n1,0.75,0\n2,1,\n"
        );
    }
}
