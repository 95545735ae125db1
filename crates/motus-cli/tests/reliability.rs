//! The defects of issue 20 that are not a single bad input file: outputs that are
//! devices, FIFOs, links or private files; result directories written as one unit;
//! inputs that never end; names and tables that must read back; honest messages.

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
    let o = motus().args(args).output().expect("run motus");
    assert!(!stderr(&o).contains("panicked"), "a panic:\n{}", stderr(&o));
    o
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Case 1 of the paper on 10 intervals, solved into `out` (a few milliseconds).
fn solve_case1(out: &Path, extra: &[&str]) -> Output {
    let task = repo("examples/arm/case1.toml");
    let mut args = vec![
        "solve",
        s(&task),
        "--quiet",
        "--intervals",
        "10",
        "--output",
        s(out),
    ];
    args.extend_from_slice(extra);
    run(&args)
}

/// Runs motus with a deadline: a read that blocks or never ends fails the test, not CI.
fn run_within(args: &[&str], limit: Duration) -> Output {
    let mut child = motus()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("motus {args:?} did not exit within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    child.wait_with_output().unwrap()
}

#[cfg(unix)]
#[test]
fn single_file_outputs_keep_links_devices_fifos_and_permissions() {
    use std::os::unix::fs::{FileTypeExt, PermissionsExt};
    let dir = tempfile::tempdir().unwrap();
    let result = dir.path().join("result");
    assert_eq!(solve_case1(&result, &[]).status.code(), Some(0));
    let export = |out: &Path| run(&["export", s(&result), "--format", "csv", "--output", s(out)]);
    let expected = std::fs::read(result.join("trajectory.csv")).unwrap();

    // A symbolic link: its target is replaced, the link kept.
    let target = dir.path().join("target.csv");
    std::fs::write(&target, "old").unwrap();
    let link = dir.path().join("link.csv");
    std::os::unix::fs::symlink("target.csv", &link).unwrap();
    assert_eq!(export(&link).status.code(), Some(0));
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(std::fs::read(&target).unwrap(), expected);
    // The same through animate and inverse-dynamics.
    let page = dir.path().join("page.html");
    std::fs::write(&page, "old").unwrap();
    let page_link = dir.path().join("page-link.html");
    std::os::unix::fs::symlink("page.html", &page_link).unwrap();
    let o = run(&["animate", s(&result), "--output", s(&page_link)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(std::fs::read_to_string(&page).unwrap().contains("<html"));
    assert!(std::fs::symlink_metadata(&page_link)
        .unwrap()
        .file_type()
        .is_symlink());

    // A private file stays private.
    let private = dir.path().join("private.csv");
    std::fs::write(&private, "old").unwrap();
    std::fs::set_permissions(&private, std::fs::Permissions::from_mode(0o600)).unwrap();
    assert_eq!(export(&private).status.code(), Some(0));
    let mode = std::fs::metadata(&private).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o600);
    assert_eq!(std::fs::read(&private).unwrap(), expected);

    // A FIFO is written into, and stays a FIFO.
    let fifo = dir.path().join("fifo");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(&fifo).unwrap())
    };
    assert_eq!(export(&fifo).status.code(), Some(0));
    assert_eq!(reader.join().unwrap(), expected);
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());

    // /dev/null stays a device (as root the rename used to replace it).
    let null = Path::new("/dev/null");
    assert_eq!(export(null).status.code(), Some(0));
    assert!(std::fs::metadata(null)
        .unwrap()
        .file_type()
        .is_char_device());

    // A full device is an I/O error with its own exit code.
    let full = Path::new("/dev/full");
    if full.exists() {
        let o = export(full);
        assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
        assert!(
            stderr(&o).contains("No space left on device"),
            "{}",
            stderr(&o)
        );
        let o = run(&[
            "inverse-dynamics",
            "--model",
            "two_link_arm",
            "--states",
            s(&result.join("trajectory.csv")),
            "--output",
            "/dev/full",
        ]);
        assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    }
}

fn checksum_of(dir: &Path) -> String {
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
    r["trajectory_csv_checksum"].as_str().unwrap().to_string()
}

#[test]
fn a_result_directory_is_one_unit() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    // Temporaries a killed run left behind are removed by the next write.
    for stale in [".result.json.4242.0.tmp", ".trajectory.csv.4242.1.tmp"] {
        std::fs::write(out.join(stale), "half a file").unwrap();
    }
    assert_eq!(solve_case1(&out, &[]).status.code(), Some(0));
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["result.json", "trajectory.csv"]);
    let csv = std::fs::read(out.join("trajectory.csv")).unwrap();
    assert_eq!(checksum_of(&out), motus_report::result::checksum(&csv));

    // A trajectory.csv of another run (a run killed between its two renames) is refused.
    let other = dir.path().join("other");
    assert_eq!(
        solve_case1(&other, &["--formulation", "dc"]).status.code(),
        Some(0)
    );
    std::fs::copy(other.join("trajectory.csv"), out.join("trajectory.csv")).unwrap();
    let o = run(&["export", s(&out), "--format", "mot"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("from different runs"), "{}", stderr(&o));

    // Concurrent solves into one directory are serialised: every pair matches.
    let shared = dir.path().join("shared");
    for round in 0..6 {
        let task = repo("examples/arm/case1.toml");
        let children: Vec<_> = ["10", "11"]
            .iter()
            .map(|n| {
                motus()
                    .args(["solve", s(&task), "--quiet", "--intervals", n, "--output"])
                    .arg(&shared)
                    .stderr(Stdio::null())
                    .spawn()
                    .unwrap()
            })
            .collect();
        for mut c in children {
            assert!(c.wait().unwrap().success(), "round {round}");
        }
        let csv = std::fs::read(shared.join("trajectory.csv")).unwrap();
        assert_eq!(
            checksum_of(&shared),
            motus_report::result::checksum(&csv),
            "round {round}: result.json and trajectory.csv of two runs"
        );
    }
}

#[cfg(target_os = "linux")]
#[test]
fn an_unwritable_output_directory_is_reported_before_solving() {
    // Nobody, root included, can create files in /proc.
    let out = Path::new("/proc/self/motus-out");
    let o = solve_case1(out, &[]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{e}");
    assert!(e.contains("cannot write there"), "{e}");
    assert!(!e.contains("solved:"), "the solve ran first:\n{e}");
}

#[cfg(unix)]
#[test]
fn inputs_that_never_end_or_block_are_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("fifo.toml");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let limit = Duration::from_secs(20);
    let cases: Vec<Vec<&str>> = vec![
        vec!["model", s(&fifo)],
        vec!["model", "/dev/zero"],
        vec!["solve", s(&fifo), "--output", s(dir.path())],
        vec!["solve", "/dev/zero", "--output", s(dir.path())],
        vec![
            "inverse-dynamics",
            "--model",
            "two_link_arm",
            "--states",
            s(&fifo),
        ],
        vec![
            "inverse-dynamics",
            "--model",
            "two_link_arm",
            "--states",
            "/dev/zero",
        ],
    ];
    for args in cases {
        let o = run_within(&args, limit);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains("not a regular file"), "{args:?}: {e}");
    }
    // A result directory whose result.json is a FIFO.
    let result = dir.path().join("result");
    std::fs::create_dir(&result).unwrap();
    assert!(Command::new("mkfifo")
        .arg(result.join("result.json"))
        .status()
        .unwrap()
        .success());
    let o = run_within(&["plot", s(&result)], limit);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    // A task larger than the cap (a sparse file: no disk used).
    let big = dir.path().join("big.toml");
    std::fs::File::create(&big)
        .unwrap()
        .set_len((16 << 20) + 1)
        .unwrap();
    let o = run_within(&["solve", s(&big), "--output", s(dir.path())], limit);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("larger than the 16 MiB"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_syntax_error_on_a_long_line_quotes_a_short_excerpt() {
    let dir = tempfile::tempdir().unwrap();
    let task = dir.path().join("long.toml");
    std::fs::write(&task, format!("model = \"{}", "x".repeat(10 << 20))).unwrap();
    let o = run(&["solve", s(&task), "--output", s(dir.path())]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.len() < 4000, "{} bytes of stderr", e.len());
    assert!(e.contains("more bytes)"), "{e}");
}

#[test]
fn a_byte_order_mark_is_skipped_by_every_reader() {
    let dir = tempfile::tempdir().unwrap();
    let bom = "\u{feff}";
    let model = dir.path().join("arm.json");
    let spec = r#"{"name": "arm", "joints": [{"name": "a", "type": "revolute",
        "link": {"mass": 1.0, "inertia": [0.1, 0.1, 0.1, 0, 0, 0]}}]}"#;
    std::fs::write(&model, format!("{bom}{spec}")).unwrap();
    let o = run(&["model", s(&model)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let task = dir.path().join("case1.toml");
    let text = std::fs::read_to_string(repo("examples/arm/case1.toml")).unwrap();
    std::fs::write(&task, format!("{bom}{text}")).unwrap();
    let out = dir.path().join("out");
    let o = run(&[
        "solve",
        s(&task),
        "--quiet",
        "--intervals",
        "10",
        "-o",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let states = dir.path().join("states.csv");
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    std::fs::write(&states, format!("{bom}{csv}")).unwrap();
    let o = run(&[
        "inverse-dynamics",
        "--model",
        "two_link_arm",
        "--states",
        s(&states),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn motus_reads_back_the_table_it_writes_for_a_joint_with_a_comma() {
    let dir = tempfile::tempdir().unwrap();
    let model = std::fs::read_to_string(repo("models/two_link_arm.toml"))
        .unwrap()
        .replace("\"elbow\"", "\"el,bow\"");
    std::fs::write(dir.path().join("arm.toml"), model).unwrap();
    let task = std::fs::read_to_string(repo("examples/arm/case1.toml"))
        .unwrap()
        .replace("model = \"two_link_arm\"", "model = \"arm.toml\"");
    let task_path = dir.path().join("task.toml");
    std::fs::write(&task_path, task).unwrap();
    let out = dir.path().join("out");
    let o = run(&[
        "solve",
        s(&task_path),
        "--quiet",
        "--intervals",
        "10",
        "-o",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let model_path = dir.path().join("arm.toml");
    let o = run(&[
        "inverse-dynamics",
        "--model",
        s(&model_path),
        "--states",
        s(&out.join("trajectory.csv")),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.starts_with("time,tau_shoulder,\"tau_el,bow\"\n"),
        "{table}"
    );
}

#[test]
fn a_guess_from_another_model_is_noted() {
    let dir = tempfile::tempdir().unwrap();
    let first = dir.path().join("first");
    assert_eq!(solve_case1(&first, &[]).status.code(), Some(0));
    // The same run as a guess: no note.
    let o = solve_case1(&dir.path().join("a"), &["--guess", s(&first)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(!stderr(&o).contains("note:"), "{}", stderr(&o));
    // A heavier forearm: a note that the guess is for another model.
    let path = first.join("result.json");
    let mut r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    r["model"]["joints"][1]["link"]["mass"] = serde_json::json!(2.5);
    std::fs::write(&path, serde_json::to_string(&r).unwrap()).unwrap();
    let o = solve_case1(&dir.path().join("b"), &["--guess", s(&first)]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{e}");
    assert!(
        e.contains("note: ") && e.contains("other parameters"),
        "{e}"
    );
}

/// A result carries its multipliers, and a guess from it on the same transcription
/// starts from them too: the same task from its own solution converges in fewer
/// iterations than from the solution's motion alone.
#[test]
fn a_guess_on_the_same_transcription_starts_from_the_multipliers_too() {
    let dir = tempfile::tempdir().unwrap();
    let first = dir.path().join("first");
    assert_eq!(solve_case1(&first, &[]).status.code(), Some(0));
    let read = |d: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(d.join("result.json")).unwrap()).unwrap()
    };
    let r = read(&first);
    let m = &r["multipliers"];
    assert_eq!(m["constraints"].as_array().unwrap().len(), r["constraints"]);
    assert_eq!(m["lower"].as_array().unwrap().len(), r["variables"]);
    assert_eq!(m["upper"].as_array().unwrap().len(), r["variables"]);
    let warm = dir.path().join("warm");
    assert_eq!(
        solve_case1(&warm, &["--guess", s(&first)]).status.code(),
        Some(0)
    );
    let mut bare = r.clone();
    bare.as_object_mut().unwrap().remove("multipliers");
    std::fs::write(first.join("result.json"), bare.to_string()).unwrap();
    let primal = dir.path().join("primal");
    assert_eq!(
        solve_case1(&primal, &["--guess", s(&first)]).status.code(),
        Some(0)
    );
    let (w, p) = (read(&warm), read(&primal));
    assert!(
        (w["objective"].as_f64().unwrap() / p["objective"].as_f64().unwrap() - 1.0).abs() < 1e-9
    );
    let (wi, pi) = (
        w["iterations"].as_u64().unwrap(),
        p["iterations"].as_u64().unwrap(),
    );
    assert!(wi < pi, "with multipliers {wi} iterations, without {pi}");
}

/// The objective of the last progress line of `stderr` and of its summary line.
fn last_progress_and_summary(e: &str) -> (f64, f64) {
    let progress = e
        .lines()
        .rfind(|l| {
            let mut w = l.split_whitespace();
            w.next().is_some_and(|i| i.parse::<usize>().is_ok()) && w.count() == 3
        })
        .unwrap_or_else(|| panic!("no progress line:\n{e}"));
    let objective = progress.split_whitespace().nth(1).unwrap().parse().unwrap();
    let summary = e
        .split("objective = ")
        .nth(1)
        .and_then(|rest| rest.split(',').next())
        .unwrap_or_else(|| panic!("no summary:\n{e}"))
        .parse()
        .unwrap();
    (objective, summary)
}

#[test]
fn both_solvers_print_the_objective_of_the_summary() {
    let dir = tempfile::tempdir().unwrap();
    let task = repo("examples/arm/case3.toml");
    for solver in ["pounce", "ipm"] {
        let out = dir.path().join(solver);
        let o = run(&["solve", s(&task), "--solver", solver, "--output", s(&out)]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(0), "{e}");
        let (progress, summary) = last_progress_and_summary(&e);
        assert!(
            (progress - summary).abs() <= 1e-6 * summary.abs(),
            "{solver}: last progress line {progress}, summary {summary}"
        );
    }
}

#[test]
fn a_huge_duration_prints_a_short_number() {
    let dir = tempfile::tempdir().unwrap();
    let task = dir.path().join("long.toml");
    let text = std::fs::read_to_string(repo("tests/bad-inputs/task-ik-unreachable.toml"))
        .unwrap()
        .replace("model = \"arm-limited.toml\"", "model = \"two_link_arm\"")
        .replace("duration = 1.0", "duration = 1e300")
        .replace("guess = \"ik\"", "guess = \"linear\"");
    std::fs::write(&task, text).unwrap();
    let o = run(&[
        "solve",
        s(&task),
        "--quiet",
        "--max-iterations",
        "2",
        "--output",
        s(&dir.path().join("out")),
    ]);
    let e = stderr(&o);
    let longest_digits = e
        .split(|c: char| !c.is_ascii_digit())
        .map(str::len)
        .max()
        .unwrap_or(0);
    assert!(longest_digits < 20, "{e}");
    assert!(e.contains("T = 1.000000e300 s"), "{e}");
}

#[test]
fn models_beyond_the_size_limits_are_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let chain = |n: usize| {
        let mut text = String::from("name = \"chain\"\n");
        for i in 0..n {
            let parent = if i == 0 {
                "base".to_string()
            } else {
                format!("j{}", i - 1)
            };
            text.push_str(&format!(
                "[[joints]]\nname = \"j{i}\"\ntype = \"revolute\"\nparent = \"{parent}\"\na = 0.1\n\
                 link = {{ mass = 1.0, com = [-0.05, 0, 0], inertia = [0.001, 0.01, 0.01, 0, 0, 0] }}\n"
            ));
        }
        text
    };
    let big = dir.path().join("big.toml");
    std::fs::write(&big, chain(5000)).unwrap();
    let o = run_within(&["model", s(&big)], Duration::from_secs(20));
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("a model may have at most 1000"),
        "{}",
        stderr(&o)
    );
    std::fs::write(dir.path().join("chain.toml"), chain(500)).unwrap();
    let task = dir.path().join("task.toml");
    std::fs::write(
        &task,
        "model = \"chain.toml\"\n[time]\nduration = 1.0\n[[objective]]\nterm = \"effort\"\n\
         [method]\nintervals = 5\n",
    )
    .unwrap();
    let o = run_within(
        &["solve", s(&task), "--output", s(dir.path())],
        Duration::from_secs(20),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("at most 100 joints"), "{}", stderr(&o));
}
