//! The command line under failure: usage errors, solves that do not succeed, iteration
//! and time limits, Ctrl-C, atomic and deterministic output, closed pipes.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn motus() -> Command {
    Command::new(env!("CARGO_BIN_EXE_motus"))
}

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
}

fn run(args: &[&str]) -> Output {
    motus().args(args).output().expect("run motus")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn result_json(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("result.json"))
        .unwrap_or_else(|e| panic!("no result.json in {}: {e}", dir.display()));
    serde_json::from_str(&text).expect("result.json parses")
}

fn assert_no_panic(o: &Output) {
    let e = stderr(o);
    assert!(!e.contains("panicked"), "a panic:\n{e}");
}

/// Solves an example quietly into `out`, returning the process output.
fn solve(task: &str, out: &Path, extra: &[&str]) -> Output {
    let task = repo(task);
    let mut args = vec!["solve", task.to_str().unwrap(), "--quiet", "--output"];
    args.push(out.to_str().unwrap());
    args.extend_from_slice(extra);
    let o = run(&args);
    assert_no_panic(&o);
    o
}

#[test]
fn usage_errors_exit_2_and_help_exits_0() {
    let case1 = repo("examples/arm/case1.toml");
    let case1 = case1.to_str().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let out = out.to_str().unwrap();
    let usage: &[&[&str]] = &[
        &[],
        &["frobnicate"],
        &["solve"],
        &["solve", case1, "--bogus"],
        &["solve", case1, "--intervals", "many"],
        &["solve", case1, "--intervals", "-3"],
        &["solve", case1, "--formulation", "shooting"],
        &["solve", case1, "--discretization", "spline"],
        &["solve", case1, "--hessian", "bfgs"],
        &["export", out, "--format", "fbx"],
    ];
    for args in usage {
        let o = run(args);
        assert_eq!(o.status.code(), Some(2), "motus {args:?}\n{}", stderr(&o));
        assert_no_panic(&o);
        assert!(!stderr(&o).is_empty(), "motus {args:?} printed nothing");
    }
    // Values clap accepts but the CLI rejects: exit 2 before anything is solved.
    let invalid: &[(&[&str], &str)] = &[
        (
            &["--time-limit=-1"],
            "`method.time_limit` (--time-limit -1 on the command line): must be a positive",
        ),
        (
            &["--time-limit", "nan"],
            "`method.time_limit` (--time-limit NaN on the command line): must be a positive",
        ),
        (
            &["--tolerance", "0"],
            "`method.tolerance` (--tolerance 0 on the command line): must be positive",
        ),
        (
            &["--tolerance", "inf"],
            "`method.tolerance` (--tolerance inf on the command line): must be positive",
        ),
        (
            &["--intervals", "200000"],
            "`method.intervals` (--intervals 200000 on the command line): 200000 is more than 100000",
        ),
        (
            &["--intervals", "1"],
            "`method.intervals` (--intervals 1 on the command line): must be at least 2",
        ),
        (
            &["--discretization", "bspline", "--control-points", "3"],
            "`method.control_points` (--control-points 3 on the command line): must be at least 4",
        ),
        (
            &["--formulation", "sve", "--intervals", "0"],
            "`method.intervals` (--intervals 0 on the command line): must be at least 1",
        ),
    ];
    for (flags, message) in invalid {
        let mut args = vec!["solve", case1, "-o", out];
        args.extend_from_slice(flags);
        let o = run(&args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "motus {args:?}\n{e}");
        assert_no_panic(&o);
        assert!(
            e.contains(message),
            "motus {args:?}: expected {message:?} in\n{e}"
        );
        assert!(!e.contains("iter"), "motus {args:?} started solving:\n{e}");
        assert!(!Path::new(out).exists(), "motus {args:?} created {out}");
    }
    for args in [
        &["--help"][..],
        &["-h"],
        &["--version"],
        &["-V"],
        &["help"],
        &["help", "solve"],
        &["solve", "--help"],
        &["model", "--help"],
    ] {
        let o = run(args);
        assert_eq!(o.status.code(), Some(0), "motus {args:?}\n{}", stderr(&o));
        assert!(!o.stdout.is_empty(), "motus {args:?} printed nothing");
    }
    let v = run(&["--version"]);
    assert!(String::from_utf8_lossy(&v.stdout).starts_with("motus "));
}

#[test]
fn unwritable_output_is_rejected_before_solving() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a-file");
    std::fs::write(&file, "not a directory").unwrap();
    for out in [file.clone(), file.join("sub")] {
        let o = solve("examples/arm/case1.toml", &out, &[]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(3), "{e}");
        assert!(e.contains("is not a directory"), "{e}");
        assert!(e.contains("a-file"), "{e}");
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "not a directory");
}

#[test]
fn unreachable_target_is_rejected_before_solving() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let task = repo("tests/bad-inputs/task-unreachable-target.toml");
    // Not quiet: no progress line may appear, the solve must not start.
    let o = run(&["solve", task.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("task-unreachable-target.toml: `final.points[0].position`"),
        "{e}"
    );
    assert!(e.contains("unreachable"), "{e}");
    assert!(!e.contains("iter"), "{e}");
    assert!(!out.exists());
}

#[test]
fn a_solve_that_cannot_succeed_exits_1_with_the_last_iterate() {
    let dir = tempfile::tempdir().unwrap();
    for task in [
        "tests/bad-inputs/task-weak-torques.toml",
        "tests/bad-inputs/task-point-bound-contradicts-target.toml",
    ] {
        let out = dir.path().join(Path::new(task).file_stem().unwrap());
        let o = solve(task, &out, &[]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{task}\n{e}");
        assert!(e.contains("hint: "), "{e}");
        let r = result_json(&out);
        let status = r["status"].as_str().unwrap();
        assert!(!status.starts_with("solved"), "{task}: {status}");
        assert!(r["message"].as_str().unwrap().contains(status));
        assert!(r["constraint_violation"].as_f64().unwrap() > 0.0, "{task}");
        let q = r["trajectory"]["q"].as_array().unwrap();
        assert!(q.len() > 1);
        // The trajectory starts at the task's initial posture.
        let q0: Vec<f64> = q[0]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert!(
            (q0[0] - 0.0).abs() < 1e-9 && (q0[1] + 2.0).abs() < 1e-9,
            "{q0:?}"
        );
    }
}

#[test]
fn iteration_and_time_limits_end_the_solve_with_exit_1() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("iterations");
    let o = solve("examples/arm/case2.toml", &out, &["--max-iterations", "3"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains("hint: ") && e.contains("--max-iterations"),
        "{e}"
    );
    let r = result_json(&out);
    assert_eq!(r["status"], "max_iterations");
    assert!(r["iterations"].as_u64().unwrap() <= 3);
    assert!(!r["trajectory"]["time"].as_array().unwrap().is_empty());

    let out = dir.path().join("time");
    let o = solve(
        "examples/arm/case2.toml",
        &out,
        &["--time-limit", "0.001", "--intervals", "400"],
    );
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("hint: "), "{e}");
    assert_eq!(result_json(&out)["status"], "max_time");
}

/// Reads the child's stderr lines into a channel (so a full pipe never blocks it).
fn stderr_lines(child: &mut std::process::Child) -> std::sync::mpsc::Receiver<String> {
    let (tx, rx) = std::sync::mpsc::channel();
    let err = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(err).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    rx
}

fn wait_with_timeout(child: &mut std::process::Child, limit: Duration) -> std::process::ExitStatus {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("motus did not exit within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[cfg(unix)]
#[test]
fn ctrl_c_stops_the_solve_and_writes_the_current_iterate() {
    stop_by_signal("-INT");
}

/// SIGTERM, what `timeout` and schedulers send, stops the solve as Ctrl-C does.
#[cfg(unix)]
#[test]
fn sigterm_stops_the_solve_and_writes_the_current_iterate() {
    stop_by_signal("-TERM");
}

#[cfg(unix)]
fn stop_by_signal(signal: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let task = repo("examples/arm/case2.toml");
    // About 1 s per iteration and 2.5 minutes in all.
    let mut child = motus()
        .args([
            "solve",
            task.to_str().unwrap(),
            "--formulation",
            "sve",
            "--intervals",
            "200",
        ])
        .arg("--output")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let lines = stderr_lines(&mut child);
    // The handler is installed before the solve starts: wait for the first progress line.
    let mut seen = Vec::new();
    loop {
        match lines.recv_timeout(Duration::from_secs(60)) {
            Ok(line) => {
                let first_iteration = line.trim_start().starts_with("0 ");
                seen.push(line);
                if first_iteration {
                    break;
                }
            }
            Err(_) => {
                let _ = child.kill();
                panic!("no progress line from motus:\n{}", seen.join("\n"));
            }
        }
    }
    std::thread::sleep(Duration::from_millis(1000));
    let pid = child.id().to_string();
    let kill = Command::new("kill").args([signal, &pid]).status().unwrap();
    assert!(kill.success());
    let status = wait_with_timeout(&mut child, Duration::from_secs(60));
    let rest: Vec<String> = lines.try_iter().collect();
    let e = format!("{}\n{}", seen.join("\n"), rest.join("\n"));
    assert_eq!(status.code(), Some(1), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(e.contains("hint: stopped on request"), "{e}");
    let r = result_json(&out);
    assert_eq!(r["status"], "user_stop", "{e}");
    assert_eq!(r["formulation"], "sve");
    assert!(r["trajectory"]["time"].as_array().unwrap().len() > 1);
    assert!(
        std::fs::read_dir(&out).unwrap().count() == 2,
        "only result.json and trajectory.csv"
    );
}

#[test]
fn a_second_solve_replaces_the_files_atomically() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = solve("examples/arm/case1.toml", &out, &["--intervals", "10"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(result_json(&out)["intervals"], 10);
    let csv_before = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let o = solve("examples/arm/case1.toml", &out, &["--intervals", "20"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(result_json(&out)["intervals"], 20);
    let csv_after = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    // 10 N + 1 samples, at least 101.
    assert_eq!(csv_before.lines().count(), 1 + 101);
    assert_eq!(csv_after.lines().count(), 1 + 201);
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["result.json", "trajectory.csv"],
        "no temporary files"
    );
}

/// result.json without its `solve_seconds` line, the only one that may differ.
fn without_solve_seconds(dir: &Path) -> String {
    let text = std::fs::read_to_string(dir.join("result.json")).unwrap();
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| !l.contains("\"solve_seconds\":"))
        .collect();
    assert_eq!(
        kept.len() + 1,
        text.lines().count(),
        "one solve_seconds line"
    );
    kept.join("\n")
}

#[test]
fn the_same_task_and_options_give_identical_results() {
    let dir = tempfile::tempdir().unwrap();
    for (i, flags) in [
        &["--intervals", "20"][..],
        &[
            "--formulation",
            "dc",
            "--discretization",
            "hermite",
            "--intervals",
            "10",
        ],
        // SVE (L-BFGS) on case 2 at N = 10 is fragile: 78 iterations to success, or
        // locally infeasible after rounding-level changes of the dynamics. N = 20 is not.
        &["--formulation", "sve", "--intervals", "20"],
        &[
            "--discretization",
            "bspline",
            "--intervals",
            "20",
            "--control-points",
            "10",
        ],
        &[
            "--discretization",
            "chebyshev",
            "--intervals",
            "12",
            "--max-iterations",
            "4",
        ],
    ]
    .into_iter()
    .enumerate()
    {
        let a = dir.path().join(format!("a{i}"));
        let b = dir.path().join(format!("b{i}"));
        let oa = solve("examples/arm/case2.toml", &a, flags);
        let ob = solve("examples/arm/case2.toml", &b, flags);
        assert_eq!(oa.status.code(), ob.status.code(), "{flags:?}");
        assert!(oa.status.code() == Some(0) || flags.contains(&"--max-iterations"));
        assert!(
            without_solve_seconds(&a) == without_solve_seconds(&b),
            "{flags:?}: result.json differs between two identical solves"
        );
        assert_eq!(
            std::fs::read(a.join("trajectory.csv")).unwrap(),
            std::fs::read(b.join("trajectory.csv")).unwrap(),
            "{flags:?}: trajectory.csv differs"
        );
    }
}

#[test]
fn a_closed_stdout_is_not_an_error() {
    // `motus model upper_body | head -3`: the reader goes away before motus writes.
    for args in [
        &["model", "upper_body"][..],
        &["model", "two_link_arm"],
        &["--help"],
    ] {
        let mut child = motus()
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(0), "motus {args:?}\n{}", stderr(&o));
        assert_no_panic(&o);
    }
    // Through a real `head`, as a user types it.
    if Command::new("sh")
        .arg("-c")
        .arg("true")
        .status()
        .is_ok_and(|s| s.success())
    {
        let exe = env!("CARGO_BIN_EXE_motus");
        let o = Command::new("sh")
            .arg("-c")
            .arg(format!("'{exe}' model upper_body | head -3"))
            .output()
            .unwrap();
        assert_eq!(String::from_utf8_lossy(&o.stdout).lines().count(), 3);
        assert_no_panic(&o);
    }
}

#[test]
fn a_closed_stderr_loses_nothing() {
    // `motus solve ... 2>&1 | head -1`: progress lines meet a closed pipe; the solve
    // goes on and the result is written.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let task = repo("examples/arm/case1.toml");
    let mut child = motus()
        .args([
            "solve",
            task.to_str().unwrap(),
            "--intervals",
            "20",
            "--output",
        ])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stderr.take());
    let status = wait_with_timeout(&mut child, Duration::from_secs(60));
    assert_eq!(status.code(), Some(0));
    assert_eq!(result_json(&out)["status"], "solved");
}

#[test]
fn compare_rejects_a_bad_method_before_solving_anything() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("table.csv");
    let task = repo("examples/arm/case1.toml");
    // N = 2 is too coarse for Chebyshev (at least 3); the check runs before any solve.
    // (The file's 28 B-spline control points fall back to the default for N = 2.)
    let o = run(&[
        "compare",
        task.to_str().unwrap(),
        "--intervals",
        "2",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert_no_panic(&o);
    assert!(
        e.contains("case1.toml: `method.intervals` (for dc chebyshev)"),
        "{e}"
    );
    assert!(e.contains("must be at least 3"), "{e}");
    assert!(!e.contains("solving"), "{e}");
    assert!(!csv.exists());
}

#[test]
fn compare_leaves_out_the_pairs_that_cannot_express_the_task_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let task = dir.path().join("accel.toml");
    // Case 1 with an acceleration limit: state variable elimination has no such rows.
    let text = std::fs::read_to_string(repo("examples/arm/case1.toml")).unwrap();
    let text = text.replacen(
        "[method]",
        "[constraints]\nacceleration_limit = 400.0\n\n[method]",
        1,
    );
    assert!(text.contains("acceleration_limit"));
    std::fs::write(&task, text).unwrap();
    let csv = dir.path().join("table.csv");
    let o = run(&[
        "compare",
        task.to_str().unwrap(),
        // At 10 intervals dc-hermite wanders (inf_pr ~ 40 for 30 iterations) and ends
        // on either side of pounce's infeasibility test depending on rounding.
        "--intervals",
        "12",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    let (out, e) = (String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert_no_panic(&o);
    assert_eq!(o.status.code(), Some(0), "{e}");
    assert!(e.contains("skipping sve grid"), "{e}");
    assert!(out.contains("Not run: sve grid"), "{out}");
    let table = std::fs::read_to_string(&csv).unwrap();
    // Header plus the eight dc/di pairs.
    assert_eq!(table.lines().count(), 9, "{table}");
}

#[test]
fn a_fine_mesh_that_fails_from_the_guess_suggests_the_continuation_that_solves_it() {
    let dir = tempfile::tempdir().unwrap();
    let flags = [
        "--formulation",
        "dc",
        "--intervals",
        "200",
        "--continuation",
        "none",
    ];
    let o = solve(
        "examples/arm/case2.toml",
        &dir.path().join("direct"),
        &flags,
    );
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    let hint = "--continuation 25,50,100";
    assert!(e.contains(hint), "{e}");
    let mut staged = flags[..4].to_vec();
    staged.extend(hint.split(' '));
    let o = solve(
        "examples/arm/case2.toml",
        &dir.path().join("staged"),
        &staged,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // The default continuation ("auto") solves it too: the cold fine solve fails, and
    // the fine mesh is solved again from the N = 50 optimum; result.json says so.
    let out = dir.path().join("auto");
    let o = solve("examples/arm/case2.toml", &out, &flags[..4]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(out.join("result.json")).unwrap();
    let r: serde_json::Value = serde_json::from_str(&text).unwrap();
    let stages: Vec<(u64, bool, &str)> = (r["stages"].as_array().unwrap().iter())
        .map(|s| {
            (
                s["intervals"].as_u64().unwrap(),
                s["from_previous"].as_bool().unwrap(),
                s["status"].as_str().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        stages,
        [
            (50, false, "solved"),
            (200, false, "locally_infeasible"),
            (200, true, "solved")
        ],
        "{text}"
    );
    assert!(
        r["message"]
            .as_str()
            .unwrap()
            .contains("N = 200 from the guess: "),
        "{}",
        r["message"]
    );
}

/// Solves the arm's case 1 at N = 20 with extra flags; (T, iterations).
fn solve_case1(dir: &std::path::Path, name: &str, flags: &[&str]) -> (f64, u64) {
    let task = repo("examples/arm/case1.toml");
    let out = dir.join(name);
    let mut args = vec![
        "solve",
        task.to_str().unwrap(),
        "--intervals",
        "20",
        "--quiet",
        "--output",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(flags);
    let o = run(&args);
    assert_no_panic(&o);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(out.join("result.json")).unwrap();
    let r: serde_json::Value = serde_json::from_str(&text).unwrap();
    (
        r["final_time"].as_f64().unwrap(),
        r["iterations"].as_u64().unwrap(),
    )
}

#[test]
fn the_linear_solver_flag_selects_the_kkt_factor_and_both_agree() {
    let dir = tempfile::tempdir().unwrap();
    // The factor is pounce's, so pounce must be the solver that runs.
    let solve = |factor: &str| {
        solve_case1(
            dir.path(),
            factor,
            &["--solver", "pounce", "--linear-solver", factor],
        )
    };
    let (auto, sparse) = (solve("auto"), solve("sparse"));
    assert_eq!(auto.1, sparse.1);
    assert!((auto.0 - sparse.0).abs() < 1e-9, "{auto:?} vs {sparse:?}");
    let task = repo("examples/arm/case1.toml");
    let o = run(&["solve", task.to_str().unwrap(), "--linear-solver", "dense"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--linear-solver"), "{}", stderr(&o));
}

#[test]
fn the_solver_flag_selects_the_nlp_solver_and_all_agree() {
    let dir = tempfile::tempdir().unwrap();
    let auto = solve_case1(dir.path(), "auto", &[]);
    let ipm = solve_case1(dir.path(), "ipm", &["--solver", "ipm"]);
    let pounce = solve_case1(dir.path(), "pounce", &["--solver", "pounce"]);
    // The default runs the compact method here, without a fallback.
    assert_eq!(auto, ipm);
    assert!((ipm.0 - pounce.0).abs() < 1e-7, "{ipm:?} vs {pounce:?}");
    let task = repo("examples/arm/case1.toml");
    let o = run(&["solve", task.to_str().unwrap(), "--solver", "snopt"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--solver"), "{}", stderr(&o));
}

/// `compare-motion` on a result made from the measured file itself: exit 0, the table
/// on stdout, a CSV row per mapped coordinate with RMSE 0 and r 1 (or none for a
/// constant curve), the SVG, into directories it creates.
#[test]
fn compare_motion_of_a_measurement_with_itself_writes_zero_rmse() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("new/compare.csv");
    let svg = dir.path().join("new/compare.svg");
    let o = run(&[
        "compare-motion",
        repo("tests/bad-inputs/compare-motion-result")
            .to_str()
            .unwrap(),
        repo("tests/bad-inputs/compare-motion-measured.mot")
            .to_str()
            .unwrap(),
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert_no_panic(&o);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.starts_with("| Joint | OpenSim coordinate | RMSE | r |"),
        "{table}"
    );
    assert!(
        table.contains("| r_knee_flexion | knee_angle_r | 0.00 deg | 1.000 |"),
        "{table}"
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("joint,opensim,unit,rmse,r,samples"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 33);
    for r in &rows {
        let rmse: f64 = r[3].parse().unwrap();
        assert!(rmse < 1e-9, "{r:?}");
        assert!(
            r[4].is_empty() || (r[4].parse::<f64>().unwrap() - 1.0).abs() < 1e-9,
            "{r:?}"
        );
        assert_eq!(r[5], "11");
    }
    assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));
}
