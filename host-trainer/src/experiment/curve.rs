//! A learning curve: the mean policy's score after every update.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

/// The mean policy's performance after an update.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Rollouts run so far.
    pub rollout: usize,
    /// The return of the task's equation of the mean policy without
    /// exploration, on the test set (nominal: no perturbation), averaged.
    pub value: f64,
    /// Whether it succeeded on every test rollout, for tasks that have success.
    pub success: Option<bool>,
    /// The fraction of test rollouts that succeeded.
    #[serde(default)]
    pub success_rate: Option<f64>,
}

/// The learning curve as CSV: `rollout,return,success,success_rate`
/// (success empty for tasks without one; `success` is 1 when every test
/// rollout succeeded).
pub fn curve_csv(curve: &[CurvePoint]) -> String {
    let mut out = String::from("rollout,return,success,success_rate\n");
    for p in curve {
        let success = match p.success {
            Some(true) => "1",
            Some(false) => "0",
            None => "",
        };
        // Written into the string itself: no string per row.
        let _ = write!(out, "{},{},{},", p.rollout, p.value, success);
        if let Some(rate) = p.success_rate {
            let _ = write!(out, "{rate}");
        }
        out.push('\n');
    }
    out
}
