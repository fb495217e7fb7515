//! The `host-trainer` binary as a user runs it.

use std::path::PathBuf;
use std::process::{Command, Output};

fn host_trainer(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_host-trainer"))
        .args(args)
        .output()
        .expect("host-trainer runs")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("host-trainer-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn demo(name: &str) -> String {
    format!("{}/../sim-harness/demos/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn imitate_then_rollout_writes_a_policy_and_a_trajectory() {
    let dir = scratch("pipeline");
    let policy = dir.join("policy.json");
    let trajectory = dir.join("trajectory.csv");
    let out = host_trainer(&[
        "imitate",
        "--demo",
        &demo("multi-hump.csv"),
        "--basis",
        "31",
        "-o",
        policy.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("fitted 3 dof(s) [shoulder, elbow, wrist] x 31 kernels"),
        "{stdout}"
    );

    let out = host_trainer(&[
        "rollout",
        "--policy",
        policy.to_str().unwrap(),
        "-o",
        trajectory.to_str().unwrap(),
        "--with-derivatives",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&trajectory).unwrap();
    let header = text.lines().next().unwrap();
    assert_eq!(
        header,
        "t,shoulder,shoulder.vel,shoulder.acc,elbow,elbow.vel,elbow.acc,wrist,wrist.vel,wrist.acc"
    );
    let parsed = sim_harness::Demonstration::parse_csv(&text).unwrap();
    assert_eq!(parsed.len(), 1001);
    assert_eq!(parsed.time[1000], 2.0);
    // The reproduction reads back as a demonstration and can be imitated again.
    let again = dir.join("again.json");
    let out = host_trainer(&[
        "imitate",
        "--demo",
        trajectory.to_str().unwrap(),
        "-o",
        again.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn auto_basis_reports_the_cross_validated_count() {
    let dir = scratch("auto");
    let policy = dir.join("p.json");
    let out = host_trainer(&[
        "imitate",
        "--demo",
        &demo("minimum-jerk.csv"),
        "--basis",
        "auto",
        "-o",
        policy.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("cross-validation: "));
}

#[test]
fn a_bad_demonstration_is_rejected_with_its_line_and_column() {
    let dir = scratch("bad");
    let file = dir.join("bad.csv");
    std::fs::write(&file, "t,a\n0,0\n0.1,0.2\n0.2,oops\n0.3,1\n0.4,1\n").unwrap();
    let out = host_trainer(&[
        "imitate",
        "--demo",
        file.to_str().unwrap(),
        "-o",
        "unused.json",
    ]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("line 4, column 2 (`a`): not a number: `oops`"),
        "{stderr}"
    );
    assert!(!std::path::Path::new("unused.json").exists());
}

#[test]
fn a_bad_policy_and_bad_arguments_are_rejected() {
    let dir = scratch("badpolicy");
    let file = dir.join("p.json");
    std::fs::write(&file, "{\"format\": \"motor-primitive-policy\"}").unwrap();
    let out = host_trainer(&["rollout", "--policy", file.to_str().unwrap(), "-o", "x.csv"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("is not a valid policy"));
    let out = host_trainer(&[
        "imitate", "--demo", "x.csv", "--basis", "500", "-o", "y.json",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("neither `auto` nor a kernel count"));
}

#[test]
fn the_fit_is_chosen_by_flag_or_cross_validation_and_bad_choices_are_named() {
    let dir = scratch("fit");
    let policy = dir.join("p.json");
    let out = host_trainer(&[
        "imitate",
        "--demo",
        &demo("multi-hump.csv"),
        "--fit",
        "auto",
        "--derivative-window",
        "auto",
        "-o",
        policy.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("held-out error at 31 kernels: lwr "),
        "{stdout}"
    );
    assert!(stdout.contains(", global "), "{stdout}");
    for (flag, value, message) in [
        ("--fit", "ridge", "`ridge`: choose lwr, global or auto"),
        ("--derivative-window", "0", "half-width between 1 and 25"),
        (
            "--derivative-window",
            "wide",
            "neither `auto` nor a half-width",
        ),
    ] {
        let out = host_trainer(&[
            "imitate",
            "--demo",
            &demo("multi-hump.csv"),
            flag,
            value,
            "-o",
            policy.to_str().unwrap(),
        ]);
        assert!(!out.status.success());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(message), "{flag} {value}: {stderr}");
    }
}

#[test]
fn several_demonstrations_are_fitted_together_or_refused_when_they_differ() {
    let dir = scratch("pooled");
    let policy = dir.join("p.json");
    let out = host_trainer(&[
        "imitate",
        "--demo",
        &demo("multi-hump.csv"),
        "--demo",
        &demo("minimum-jerk.csv"),
        "--fit",
        "global",
        "-o",
        policy.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("mean over the 2 demonstrations: shoulder "),
        "{stdout}"
    );
    assert!(
        stdout.contains("spread between the demonstrations (RMS from their mean): shoulder "),
        "{stdout}"
    );
    let out = host_trainer(&[
        "imitate",
        "--demo",
        &demo("multi-hump.csv"),
        "--demo",
        &demo("reach.csv"),
        "-o",
        policy.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(
            "demonstration 2 has the columns [q], the first has [shoulder, elbow, wrist]"
        ),
        "{stderr}"
    );
}

#[test]
fn every_subcommand_help_shows_an_example() {
    for sub in [
        "imitate", "rollout", "tasks", "learn", "compare", "decode", "evaluate", "demo",
    ] {
        let out = host_trainer(&[sub, "--help"]);
        assert!(out.status.success());
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            text.contains("Example") && text.contains(&format!("host-trainer {sub}")),
            "{text}"
        );
    }
}

#[test]
fn closed_loop_rollout_of_the_imitated_swing_reports_the_miss_and_draws_it() {
    let dir = scratch("task");
    let policy = dir.join("cup.json");
    let out = host_trainer(&[
        "imitate",
        "--demo",
        &demo("ball-in-cup.csv"),
        "-o",
        policy.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for plot in ["r.svg", "r.png"] {
        let csv = dir.join("r.csv");
        let picture = dir.join(plot);
        let out = host_trainer(&[
            "rollout",
            "--task",
            "ball-in-cup",
            "--policy",
            policy.to_str().unwrap(),
            "-o",
            csv.to_str().unwrap(),
            "--seed",
            "2",
            "--perturbation-scale",
            "0",
            "--plot",
            picture.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(stdout.contains("success: no"), "{stdout}");
        assert!(
            // On the default, realistic plant (93.5 mm with `--tracking ideal`).
            stdout.contains("miss distance at the rim plane: 92.2 mm"),
            "{stdout}"
        );
        let header = std::fs::read_to_string(&csv)
            .unwrap()
            .lines()
            .next()
            .unwrap()
            .to_string();
        assert!(
            header.starts_with("t,cup_x.cmd,cup_x.cmd_vel,cup_x.cmd_acc,"),
            "{header}"
        );
        assert!(
            header.ends_with("cup_x,cup_y,cup_z,ball_x,ball_y,ball_z,ext0,ext1,ext2,ext0.vel,ext1.vel,ext2.vel,reward"),
            "{header}"
        );
        let bytes = std::fs::read(&picture).unwrap();
        if plot.ends_with(".png") {
            assert_eq!(&bytes[1..4], b"PNG");
        } else {
            assert!(String::from_utf8_lossy(&bytes).contains("side view"));
        }
    }
}

#[test]
fn tasks_lists_every_task_with_its_parameters() {
    let out = host_trainer(&["tasks"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for name in [
        "reach (§4.2)",
        "via-point (§4.2)",
        "swing-up (§4.3)",
        "ball-in-cup (§4.1.2, §4.5)",
        "ball-in-cup-joint",
    ] {
        assert!(text.contains(name), "{name} missing from:\n{text}");
    }
    assert!(text.contains("c3") && text.contains("20000") && text.contains("u_max"));
}

#[test]
fn a_task_rollout_with_a_mismatched_policy_or_bad_options_fails_clearly() {
    let dir = scratch("mismatch");
    let policy = dir.join("p.json");
    let out = host_trainer(&[
        "imitate",
        "--demo",
        &demo("minimum-jerk.csv"),
        "-o",
        policy.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let p = policy.to_str().unwrap();
    let out = host_trainer(&[
        "rollout", "--task", "swing-up", "--policy", p, "-o", "x.csv",
    ]);
    assert!(String::from_utf8_lossy(&out.stderr)
        .contains("the policy has 3 degrees of freedom, task `swing-up` needs 1"));
    let out = host_trainer(&[
        "rollout", "--task", "juggling", "--policy", p, "-o", "x.csv",
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown task `juggling`"));
    let out = host_trainer(&[
        "rollout", "--task", "reach", "--policy", p, "-o", "x.csv", "--alpha", "100",
    ]);
    assert!(String::from_utf8_lossy(&out.stderr)
        .contains("--alpha applies to the ball-in-cup tasks only"));
    let out = host_trainer(&[
        "rollout",
        "--task",
        "reach",
        "--policy",
        p,
        "-o",
        "x.csv",
        "--perturbation-scale",
        "-1",
    ]);
    assert!(!out.status.success());
}

#[test]
fn learn_writes_a_policy_and_a_curve_and_compare_writes_tables_and_plots() {
    let dir = scratch("learn");
    let out = dir.join("reach").join("learned.json");
    let o = host_trainer(&[
        "learn",
        "--task",
        "reach",
        "--algo",
        "power",
        "--rollouts",
        "40",
        "--seed",
        "3",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(host_trainer::PolicyFile::from_json(&std::fs::read_to_string(&out).unwrap()).is_ok());
    let curve = std::fs::read_to_string(dir.join("reach").join("curve.csv")).unwrap();
    let lines: Vec<&str> = curve.lines().collect();
    assert_eq!(lines[0], "rollout,return,success,success_rate");
    // One row per update of a batch-1 learner; PoWER's first update also
    // runs its unexplored start, so 39 updates of 40 rollouts.
    assert_eq!(lines.len(), 40, "one row per update of a batch-1 learner");
    assert!(
        lines[1].starts_with("2,-") && lines[1].ends_with(','),
        "{}",
        lines[1]
    );
    let rollouts = std::fs::read_to_string(dir.join("reach").join("rollouts.csv")).unwrap();
    let rows: Vec<&str> = rollouts.lines().collect();
    assert_eq!(rows[0], "rollout,return,success");
    assert_eq!(rows.len(), 41, "one row per exploratory rollout");
    for (k, row) in rows.iter().enumerate().skip(1) {
        let fields: Vec<&str> = row.split(',').collect();
        assert_eq!(fields[0], k.to_string(), "{row}");
        assert!(
            fields[1].parse::<f64>().unwrap() < 0.0,
            "reach costs: {row}"
        );
        assert_eq!(fields[2], "", "reach does not tell success: {row}");
    }

    let cmp = dir.join("cmp");
    let o = host_trainer(&[
        "compare",
        "--task",
        "reach",
        "--algos",
        "power,fdg",
        "--runs",
        "2",
        "--rollouts",
        "60",
        "--seed",
        "1",
        "-o",
        cmp.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let returns = std::fs::read_to_string(cmp.join("returns.csv")).unwrap();
    // PoWER's first update runs its unexplored start and one candidate.
    assert!(returns.starts_with("algorithm,run,rollout,return\npower,0,2,"));
    assert!(returns.contains("\nfdg,1,"));
    let summary = std::fs::read_to_string(cmp.join("summary.csv")).unwrap();
    assert!(
        summary.starts_with("algorithm,final_return_mean,final_return_std,rollouts_to_99pct_mean")
    );
    assert_eq!(summary.lines().count(), 3);
    assert!(std::fs::read(cmp.join("returns.png"))
        .unwrap()
        .starts_with(b"\x89PNG"));
    assert!(std::fs::read_to_string(cmp.join("returns.svg"))
        .unwrap()
        .contains("PoWER"));
}

/// `learn --keep-best` writes the mean at the curve's best point: its
/// return, rolled out again from the curve's nominal test state, is the
/// curve's best, and the curve is the plain run's.
#[test]
fn learn_keep_best_writes_the_curves_best_mean() {
    let dir = scratch("learn-keep-best");
    let run = |name: &str, extra: &[&str]| {
        let out = dir.join(name).join("learned.json");
        let mut args = vec![
            "learn",
            "--task",
            "reach",
            "--algo",
            "power",
            "--rollouts",
            "300",
            "--seed",
            "5",
            "-o",
        ];
        let path = out.to_str().unwrap().to_string();
        args.push(&path);
        args.extend_from_slice(extra);
        let o = host_trainer(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let curve = std::fs::read_to_string(dir.join(name).join("curve.csv")).unwrap();
        (out, curve, String::from_utf8_lossy(&o.stdout).into_owned())
    };
    let (last, plain_curve, _) = run("last", &[]);
    let (best, curve, said) = run("best", &["--keep-best"]);
    assert_eq!(curve, plain_curve, "the learning does not change");
    let returns: Vec<f64> = curve
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    let top = returns.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    assert!(said.contains("the best-scored mean: after"), "{said}");
    let score = |policy: &std::path::Path| -> f64 {
        let p = host_trainer::PolicyFile::from_json(&std::fs::read_to_string(policy).unwrap())
            .unwrap()
            .to_params()
            .unwrap();
        let mut policy = firmware_core::HostPolicy::new(p).unwrap();
        let task = sim_harness::tasks::reach::Benchmark::reach();
        sim_harness::rollout(&task, &mut policy, &Default::default())
            .unwrap()
            .raw_return()
    };
    assert_eq!(score(&best).to_bits(), top.to_bits());
    assert!(score(&best) >= score(&last));
}

#[test]
fn learn_refuses_bad_requests_clearly() {
    let o = host_trainer(&[
        "learn",
        "--task",
        "reach",
        "--algo",
        "sgd",
        "--rollouts",
        "5",
        "-o",
        "x.json",
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown learner `sgd`"));
    let o = host_trainer(&[
        "learn",
        "--task",
        "reach",
        "--algo",
        "enac",
        "--params",
        "goals",
        "--rollouts",
        "5",
        "-o",
        "x.json",
    ]);
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("adapts shape weights only"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = host_trainer(&[
        "learn",
        "--task",
        "reach",
        "--algo",
        "power",
        "--sigma=-1",
        "--rollouts",
        "5",
        "-o",
        "x.json",
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("sigma = -1 is out of range"));
}

#[test]
fn decode_reads_a_candump_log_from_a_file_and_from_standard_input() {
    let dir = scratch("decode");
    let log = dir.join("bus.log");
    // Stop to core 1 (id 0x021: one single frame), and a line that is not a frame.
    let stop_crc = protocol::crc::crc32(&[8]).to_le_bytes();
    let line = format!(
        "(0.000000) vcan0 021#05{:02X}{:02X}{:02X}{:02X}{:02X}\nnot a frame\n",
        8, stop_crc[0], stop_crc[1], stop_crc[2], stop_crc[3]
    );
    std::fs::write(&log, &line).unwrap();
    let out = host_trainer(&["decode", log.to_str().unwrap()]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("021 core 1: Stop"), "{text}");
    assert!(text.contains("line 2: error"), "{text}");
    assert!(text.contains("1 messages, 1 errors"), "{text}");
    let mut child = Command::new(env!("CARGO_BIN_EXE_host-trainer"))
        .args(["decode", "-"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    use std::io::Write as _;
    child
        .stdin
        .take()
        .unwrap()
        .write_all(line.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).contains("core 1: Stop"));
}

#[test]
fn evaluate_reports_a_success_rate_with_its_interval_and_the_misses() {
    let dir = scratch("evaluate");
    let policy = dir.join("cup.json");
    let o = host_trainer(&[
        "imitate",
        "--demo",
        &demo("ball-in-cup.csv"),
        "--coupling-kernels",
        "0",
        "-o",
        policy.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let o = host_trainer(&[
        "evaluate",
        "--task",
        "ball-in-cup",
        "--policy",
        policy.to_str().unwrap(),
        "--trials",
        "20",
        "--perturbation-scale",
        "1",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("20 trials at 1x the perturbation"), "{text}");
    assert!(
        text.contains("success ") && text.contains("95 % interval"),
        "{text}"
    );
    assert!(
        text.contains("miss distance at the rim plane (mm)"),
        "{text}"
    );
    let o = host_trainer(&[
        "evaluate",
        "--task",
        "ball-in-cup",
        "--policy",
        policy.to_str().unwrap(),
        "--trials",
        "0",
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("--trials must be at least 1"));
}

#[test]
fn demo_runs_the_pipeline_and_writes_policies_curves_plots_replay_and_table() {
    let dir = scratch("demo");
    let out = host_trainer(&["demo", "--runs", "1", "-o", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("| result | thesis | ours |"), "{stdout}");
    assert!(
        stdout.contains("joint-space (7 DOF), no perturbation: rollouts to first success"),
        "{stdout}"
    );
    for file in [
        "summary.md",
        "ball-in-cup/imitated.json",
        "ball-in-cup/learned.json",
        "ball-in-cup/coupled-hand-tuned.json",
        "ball-in-cup/coupled-learned.json",
        "ball-in-cup/coupling-curve.csv",
        "ball-in-cup/coupling-curve.svg",
        "ball-in-cup/coupling-curve.png",
        "ball-in-cup/shape-curve.png",
        "ball-in-cup/trajectories.png",
        "ball-in-cup/replay.html",
        "ball-in-cup-joint/learned.json",
        "ball-in-cup-joint/shape-curve.svg",
        "swing-up/learned.json",
        "swing-up/learned-rollout.png",
        "swing-up/shape-curve.png",
    ] {
        let path = dir.join(file);
        let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        assert!(size > 100, "{} is missing or empty", path.display());
    }
    // The learned policy is a valid policy file, coupled with the
    // pipeline's coupling kernels.
    let learned = std::fs::read_to_string(dir.join("ball-in-cup/coupled-learned.json")).unwrap();
    let policy = host_trainer::PolicyFile::from_json(&learned).unwrap();
    assert_eq!(
        policy.coupling_kernels,
        host_trainer::learn::tuning::COUPLING_KERNELS
    );
    let replay = std::fs::read_to_string(dir.join("ball-in-cup/replay.html")).unwrap();
    assert!(replay.contains("learned coupling") && replay.contains("no coupling"));
    // One row of figures per run behind the table, each held-out rate a
    // percentage.
    let runs = std::fs::read_to_string(dir.join("ball-in-cup/runs.csv")).unwrap();
    let lines: Vec<&str> = runs.lines().collect();
    assert_eq!(lines.len(), 2, "{runs}");
    let header: Vec<&str> = lines[0].split(',').collect();
    let row: Vec<&str> = lines[1].split(',').collect();
    assert_eq!(header.len(), row.len());
    assert_eq!((header[0], row[0]), ("run", "0"));
    for (name, value) in header
        .iter()
        .zip(&row)
        .filter(|(n, _)| n.starts_with("success_"))
    {
        let rate: f64 = value
            .parse()
            .unwrap_or_else(|_| panic!("{name} = `{value}`"));
        assert!((0.0..=100.0).contains(&rate), "{name} = {rate}");
    }
    assert!(dir.join("ball-in-cup-joint/runs.csv").exists());

    let bad = host_trainer(&["demo", "--runs", "0", "-o", dir.to_str().unwrap()]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--runs must be at least 1"));
}

#[test]
fn compare_sets_powers_covariance_and_refuses_an_unknown_one() {
    let dir = scratch("compare-covariance");
    let out = |name: &str| dir.join(name).to_str().unwrap().to_string();
    // Past the quadratic model's first fit (76 rollouts), so it matters.
    let args = |covariance: &[&'static str], to: &str| -> Vec<String> {
        let mut a: Vec<String> = [
            "compare",
            "--task",
            "reach",
            "--algos",
            "power",
            "--runs",
            "2",
            "--rollouts",
            "200",
        ]
        .map(String::from)
        .to_vec();
        a.extend(covariance.iter().map(|s| s.to_string()));
        a.extend(["-o".to_string(), to.to_string()]);
        a
    };
    let run = |a: &[String]| run_ok(&a.iter().map(String::as_str).collect::<Vec<_>>());
    run(&args(&["--power-covariance", "off"], &out("fixed")));
    run(&args(&[], &out("tuned")));
    let returns = |name: &str| std::fs::read_to_string(dir.join(name).join("returns.csv")).unwrap();
    assert_ne!(
        returns("fixed"),
        returns("tuned"),
        "reach's default is not the fixed σ"
    );
    let bad = args(&["--power-covariance", "diagonal"], &out("bad"));
    let err = run_err(&bad.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(err.contains("--power-covariance"), "{err}");
}

fn run_ok(args: &[&str]) -> String {
    let out = host_trainer(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn run_err(args: &[&str]) -> String {
    let out = host_trainer(args);
    assert!(!out.status.success(), "{args:?} should fail");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn a_bag_lists_its_topics_and_its_joint_states_become_a_policy_and_a_bag_again() {
    let dir = scratch("bag");
    let bag = demo("teach.mcap");
    let listed = run_ok(&["imitate", "--demo", &bag, "-o", "unused.json"]);
    assert!(
        listed.contains("/joint_states  sensor_msgs/msg/JointState (cdr, 801 messages)"),
        "{listed}"
    );
    assert!(
        listed.contains("/cup_pose  geometry_msgs/msg/PoseStamped"),
        "{listed}"
    );

    let policy = dir.join("policy.json");
    let p = policy.to_str().unwrap();
    let out = run_ok(&[
        "imitate",
        "--demo",
        &bag,
        "--topic",
        "/joint_states",
        "--joints",
        "j2,j4,j6",
        "-o",
        p,
    ]);
    assert!(out.contains("fitted 3 dof(s) [j2, j4, j6]"), "{out}");

    let csv = dir.join("trajectory.csv");
    let mcap = dir.join("trajectory.mcap");
    run_ok(&["rollout", "--policy", p, "-o", csv.to_str().unwrap()]);
    run_ok(&[
        "rollout",
        "--policy",
        p,
        "--format",
        "mcap",
        "-o",
        mcap.to_str().unwrap(),
    ]);
    let from_csv =
        sim_harness::Demonstration::parse_csv(&std::fs::read_to_string(&csv).unwrap()).unwrap();
    let bytes = std::fs::read(&mcap).unwrap();
    let from_bag = recordings::bag::read_topic(&bytes, "/joint_states", None).unwrap();
    assert_eq!(from_bag.len(), from_csv.len());
    for (series, dof) in from_bag.channels.iter().zip(&from_csv.dofs) {
        assert_eq!(series.name, dof.name);
        for (a, b) in series.values.iter().zip(&dof.position) {
            // The CSV prints the core's f32 values as shortest f32 decimals.
            assert_eq!(*a as f32, *b as f32);
        }
    }

    let err = run_err(&["imitate", "--demo", &bag, "--topic", "/tf", "-o", p]);
    assert!(
        err.contains("no messages on topic `/tf`; the file has: `/joint_states`"),
        "{err}"
    );
    let err = run_err(&["imitate", "--demo", &bag, "--markers", "a", "-o", p]);
    assert!(err.contains("--markers applies to C3D files"), "{err}");
}

#[test]
fn a_c3d_capture_reports_its_dropout_and_its_cup_becomes_a_pose_bag() {
    let dir = scratch("c3d");
    let capture = demo("cup.c3d");
    let policy = dir.join("cup.json");
    let p = policy.to_str().unwrap();
    let rim = "cup_rim_1,cup_rim_2,cup_rim_3,cup_rim_4";
    let out = run_ok(&["imitate", "--demo", &capture, "--markers", rim, "-o", p]);
    assert!(
        out.contains("401 frames at 250 Hz (mm), mean of 4 marker(s)"),
        "{out}"
    );
    assert!(
        out.contains("interpolated: `cup_rim_2` missing for 10 frame(s) from frame 101 (40.0 ms)"),
        "{out}"
    );
    assert!(out.contains("fitted 3 dof(s) [x, y, z]"), "{out}");

    let mcap = dir.join("cup.mcap");
    run_ok(&[
        "rollout",
        "--policy",
        p,
        "--format",
        "mcap",
        "-o",
        mcap.to_str().unwrap(),
    ]);
    let bytes = std::fs::read(&mcap).unwrap();
    let topics = recordings::bag::topics(&bytes).unwrap();
    assert_eq!(topics[0].topic, "/pose");
    assert_eq!(topics[0].schema, "geometry_msgs/msg/PoseStamped");

    let err = run_err(&["imitate", "--demo", &capture, "-o", p]);
    assert!(
        err.contains("has: cup_rim_1, cup_rim_2, cup_rim_3, cup_rim_4, ball"),
        "{err}"
    );
    let err = run_err(&["imitate", "--demo", &capture, "--markers", "rim", "-o", p]);
    assert!(err.contains("no marker `rim`"), "{err}");
}

#[test]
fn imitate_final_velocity_fits_a_moving_goal_that_the_image_carries() {
    let dir = scratch("final-velocity");
    let (policy, image) = (dir.join("strike.json"), dir.join("strike.bin"));
    let out = host_trainer(&[
        "imitate",
        "--demo",
        &demo("strike.csv"),
        "--final-velocity",
        "-o",
        policy.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("ends moving: final velocity shoulder 2.13"),
        "{stdout}"
    );
    let text = std::fs::read_to_string(&policy).unwrap();
    assert!(text.contains("\"final_velocity\": 2.13"), "{text}");
    let out = host_trainer(&[
        "image",
        "--policy",
        policy.to_str().unwrap(),
        "-o",
        image.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&image).unwrap();
    assert_eq!(
        bytes[0], 2,
        "format 2: boundary velocities after the parameters"
    );
    // Without the flag the same strike gets a fixed goal.
    let out = host_trainer(&[
        "imitate",
        "--demo",
        &demo("strike.csv"),
        "-o",
        policy.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    assert!(!String::from_utf8_lossy(&out.stdout).contains("ends moving"));
    assert!(!std::fs::read_to_string(&policy)
        .unwrap()
        .contains("final_velocity"));
}
