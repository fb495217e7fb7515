//! Values of arguments that are checked while the command line is parsed,
//! so a subcommand starts only with valid ones; a bad value's message names
//! its flag (`--trials must be at least 1`).

use std::ffi::OsStr;

use clap::builder::TypedValueParser;
use clap::error::ErrorKind;
use host_trainer::learn::{
    Algorithm, Baseline, Covariance, ParamKindSet, SuccessCriterion, VarianceRule,
};
use host_trainer::BasisChoice;
use sim_harness::tasks::ball_in_cup::Tracking;

fn invalid(cmd: &clap::Command, arg: Option<&clap::Arg>, rule: &str) -> clap::Error {
    let flag = arg
        .and_then(|a| a.get_long().map(|l| format!("--{l}")))
        .unwrap_or_else(|| "the value".to_string());
    clap::Error::raw(ErrorKind::ValueValidation, format!("{flag} {rule}\n")).with_cmd(cmd)
}

fn text<'a>(
    cmd: &clap::Command,
    arg: Option<&clap::Arg>,
    value: &'a OsStr,
) -> Result<&'a str, clap::Error> {
    value
        .to_str()
        .ok_or_else(|| invalid(cmd, arg, "must be valid UTF-8"))
}

/// A value of type `T` that must satisfy a rule, said in the error after
/// the flag's name.
#[derive(Debug, Clone, Copy)]
pub struct Checked<T> {
    accept: fn(&T) -> bool,
    rule: &'static str,
}

/// A count of at least 1.
pub const AT_LEAST_ONE: Checked<usize> = Checked {
    accept: |n| *n >= 1,
    rule: "must be at least 1",
};

/// A finite number of at least 0 (a perturbation scale, a latency).
pub const NON_NEGATIVE: Checked<f64> = Checked {
    accept: |x| x.is_finite() && *x >= 0.0,
    rule: "must be a finite, non-negative number",
};

/// A finite number above 0 (a rate, a gain's σ, a reward scaling).
pub const POSITIVE: Checked<f64> = Checked {
    accept: |x| x.is_finite() && *x > 0.0,
    rule: "must be a finite positive number",
};

impl<T: std::str::FromStr + Clone + Send + Sync + 'static> TypedValueParser for Checked<T> {
    type Value = T;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &OsStr,
    ) -> Result<T, clap::Error> {
        match text(cmd, arg, value)?.parse::<T>() {
            Ok(v) if (self.accept)(&v) => Ok(v),
            _ => Err(invalid(cmd, arg, self.rule)),
        }
    }
}

/// Where a learning run's candidates run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Transport {
    /// In this process, on the simulated task.
    InProcess,
    /// A core node and the simulated robot on an in-memory CAN bus (CAN FD frames).
    Loopback,
    /// The same on a SocketCAN interface (MTU 72).
    SocketCan(String),
}

impl std::str::FromStr for Transport {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "inprocess" => Ok(Self::InProcess),
            "loopback" => Ok(Self::Loopback),
            _ => match s.strip_prefix("socketcan:") {
                Some(iface) if !iface.is_empty() => Ok(Self::SocketCan(iface.to_string())),
                _ => Err(format!(
                    "unknown transport `{s}` (inprocess, loopback, socketcan:IFACE)"
                )),
            },
        }
    }
}

/// A learner by name.
pub fn algorithm(s: &str) -> Result<Algorithm, String> {
    let s = s.trim();
    Algorithm::from_name(s)
        .ok_or_else(|| format!("unknown learner `{s}` (power, enac, vpg, fdg, rwr, cmaes, pibb)"))
}

/// The baseline of eNAC and VPG by name.
pub fn baseline(s: &str) -> Result<Baseline, String> {
    let s = s.trim();
    Baseline::from_name(s).ok_or_else(|| format!("unknown baseline `{s}` (optimal, mean, none)"))
}

/// PoWER's variance rule: `pooled` (one σ per group) or `diagonal:PRIOR`
/// (one σ per parameter, shrunk toward the pooled one with PRIOR
/// pseudo-rollouts; `diagonal` alone is `diagonal:0`).
pub fn variance_rule(s: &str) -> Result<VarianceRule, String> {
    let s = s.trim();
    let bad = || format!("unknown variance rule `{s}` (pooled, diagonal, diagonal:PRIOR)");
    match s.split_once(':') {
        None if s == "pooled" => Ok(VarianceRule::Pooled),
        None if s == "diagonal" => Ok(VarianceRule::Diagonal { prior: 0.0 }),
        Some(("diagonal", prior)) => match prior.trim().parse::<f64>() {
            Ok(prior) if prior.is_finite() && prior >= 0.0 => Ok(VarianceRule::Diagonal { prior }),
            _ => Err(bad()),
        },
        _ => Err(bad()),
    }
}

/// PoWER's exploration covariance: `off`, `full:RATE` (learned, its size
/// too) or `shape:RATE` (learned, its determinant kept), RATE in (0, 1];
/// `:rank` after either weighs the remembered rollouts by rank; or
/// `quadratic` (its shape from a quadratic model of the return).
pub fn covariance(s: &str) -> Result<Covariance, String> {
    s.parse()
        .map_err(|e: host_trainer::learn::UnknownCovariance| e.to_string())
}

/// What PoWER's success rule counts as good: `return` or `task`.
pub fn success_criterion(s: &str) -> Result<SuccessCriterion, String> {
    match s.trim() {
        "return" => Ok(SuccessCriterion::Return),
        "task" => Ok(SuccessCriterion::Task),
        other => Err(format!(
            "unknown success criterion `{other}` (return, task)"
        )),
    }
}

/// A fraction strictly between 0 and 1.
pub const FRACTION: Checked<f64> = Checked {
    accept: |x| *x > 0.0 && *x < 1.0,
    rule: "must be a number between 0 and 1 (exclusive)",
};

/// A ratio in (0, 1].
pub const RATIO: Checked<f64> = Checked {
    accept: |x| *x > 0.0 && *x <= 1.0,
    rule: "must be a number in (0, 1]",
};

/// Which parameters a learner adapts.
pub fn kinds(s: &str) -> Result<ParamKindSet, String> {
    ParamKindSet::parse(s)
}

/// The ball-in-cup plant: `realistic` (the WAM's controller and dynamics)
/// or `ideal` (the cup moves exactly as commanded).
pub fn tracking(s: &str) -> Result<Tracking, String> {
    s.parse()
        .map_err(|e: sim_harness::tasks::ball_in_cup::UnknownTracking| e.to_string())
}

/// Coupling kernels per dof of a coupled policy: 2 to the host capacity.
pub fn coupling_kernels(s: &str) -> Result<u16, String> {
    kernel_count(s, 2, "coupling kernel")
}

/// Learned gains per axis and kind of a joint-space coupling: 1 up to the
/// core's coupling kernels (the coupling kernels of the run are checked
/// when the gain map is made).
pub fn learned_kernels(s: &str) -> Result<u16, String> {
    kernel_count(s, 1, "learned kernel")
}

/// A count of `what` from `min` to the core's coupling kernels.
fn kernel_count(s: &str, min: u16, what: &str) -> Result<u16, String> {
    let max = firmware_core::HOST_COUPLING_KERNELS;
    match s.trim().parse::<u16>() {
        Ok(n) if n >= min && usize::from(n) <= max => Ok(n),
        _ => Err(format!("`{s}` is not a {what} count from {min} to {max}")),
    }
}

/// How a candidate's perturbations are averaged.
pub fn batch_mean(s: &str) -> Result<host_trainer::experiment::BatchMean, String> {
    s.parse()
        .map_err(|e: host_trainer::experiment::UnknownBatchMean| e.to_string())
}

/// A kernel count, or `auto`.
pub fn basis(s: &str) -> Result<BasisChoice, String> {
    if s.eq_ignore_ascii_case("auto") {
        return Ok(BasisChoice::Auto);
    }
    match s.parse::<u16>() {
        Ok(n) if host_trainer::imitation::KERNEL_COUNTS.contains(&n) => Ok(BasisChoice::Fixed(n)),
        _ => Err(format!(
            "`{s}` is neither `auto` nor a kernel count between {} and {}",
            host_trainer::imitation::KERNEL_COUNTS.start(),
            host_trainer::imitation::KERNEL_COUNTS.end()
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trackings_parse_or_say_what_is_allowed() {
        assert_eq!(tracking("realistic"), Ok(Tracking::Realistic));
        assert_eq!(tracking("ideal"), Ok(Tracking::Ideal));
        let e = tracking("perfect").unwrap_err();
        assert!(e.contains("realistic, ideal"), "{e}");
    }

    #[test]
    fn baselines_parse_or_say_what_is_allowed() {
        for b in Baseline::ALL {
            assert_eq!(baseline(b.name()), Ok(b));
        }
        let e = baseline("median").unwrap_err();
        assert!(e.contains("optimal, mean, none"), "{e}");
    }

    #[test]
    fn kernel_counts_parse_within_their_bounds_or_say_them() {
        let max = firmware_core::HOST_COUPLING_KERNELS;
        assert_eq!(coupling_kernels(" 2"), Ok(2));
        assert_eq!(coupling_kernels(&max.to_string()), Ok(max as u16));
        assert_eq!(learned_kernels("1"), Ok(1));
        assert_eq!(
            coupling_kernels("1"),
            Err(format!(
                "`1` is not a coupling kernel count from 2 to {max}"
            ))
        );
        let over = (max + 1).to_string();
        assert_eq!(
            learned_kernels(&over),
            Err(format!(
                "`{over}` is not a learned kernel count from 1 to {max}"
            ))
        );
        for bad in ["0", "-3", "two", ""] {
            assert!(learned_kernels(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn transports_parse_or_say_what_is_allowed() {
        assert_eq!("inprocess".parse(), Ok(Transport::InProcess));
        assert_eq!("loopback".parse(), Ok(Transport::Loopback));
        assert_eq!(
            "socketcan:vcan0".parse(),
            Ok(Transport::SocketCan("vcan0".into()))
        );
        for bad in ["socketcan:", "udp", ""] {
            let e = bad.parse::<Transport>().unwrap_err();
            assert!(e.contains("inprocess, loopback, socketcan:IFACE"), "{e}");
        }
    }
}
