//! `motus batch` end to end: the same sweep as one process and as 3 shards in
//! separate processes, merged, gives the same table; a shard killed midway and run
//! again completes; `motus subject` and
//! `motus ergonomics` on their own.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn motus() -> Command {
    Command::new(env!("CARGO_BIN_EXE_motus"))
}

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "motus failed ({:?}):\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
}

/// `motus batch SWEEP -o OUT --quiet` with `extra` arguments.
fn batch(sweep: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut c = motus();
    c.args([
        "batch",
        sweep.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    c.args(extra);
    c
}

/// 2 subjects x a 3-point line of targets (the last out of reach) in 2-point blocks:
/// 4 warm-start clusters, 6 cases.
fn sweep(dir: &Path) -> PathBuf {
    let text = format!(
        "[[subjects]]\nsex = \"female\"\nstature_percentile = 5\nmass_percentile = 5\n\
         [[subjects]]\nsex = \"male\"\nstature_percentile = 95\nmass_percentile = 95\n\
         [[tasks]]\nfile = {:?}\nname = \"reach\"\n\
         [grid]\nx = [0.40, 1.40]\ny = [-0.20, -0.20]\nz = [0.35, 0.35]\ncount = [3, 1, 1]\n\
         [warm_start]\ngrid_block = 2\n",
        repo("examples/upper-body/reach.toml").display().to_string()
    );
    let path = dir.join("sweep.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// The summary without its one run-dependent column, solve_seconds.
fn table(dir: &Path) -> Vec<Vec<String>> {
    let mut r = csv::Reader::from_path(dir.join("summary.csv")).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let skip = header.iter().position(|h| h == "solve_seconds").unwrap();
    let mut rows = vec![header];
    for rec in r.records() {
        rows.push(rec.unwrap().iter().map(String::from).collect());
    }
    rows.iter()
        .map(|row| {
            row.iter()
                .enumerate()
                .filter(|(i, _)| *i != skip)
                .map(|(_, v)| v.clone())
                .collect()
        })
        .collect()
}

#[test]
fn one_process_and_three_merged_shards_give_the_same_table() {
    let tmp = tempfile::tempdir().unwrap();
    let sw = sweep(tmp.path());
    let single = tmp.path().join("single");
    // Two cases at once, against shards of one thread each below.
    ok(&batch(&sw, &single, &["--threads", "2"]).output().unwrap());
    let t1 = table(&single);
    assert_eq!(t1.len(), 1 + 6);
    let status = t1[0].iter().position(|h| h == "status").unwrap();
    let warm = t1[0].iter().position(|h| h == "warm_start_from").unwrap();
    let statuses: Vec<&str> = t1[1..].iter().map(|r| r[status].as_str()).collect();
    assert_eq!(
        statuses.iter().filter(|s| **s == "unreachable").count(),
        2,
        "{statuses:?}"
    );
    assert_eq!(
        statuses.iter().filter(|s| **s == "solved").count(),
        4,
        "{statuses:?}"
    );
    assert!(
        t1[1..].iter().any(|r| !r[warm].is_empty()),
        "some case starts warm"
    );
    assert!(single.join("summary.parquet").is_file());
    for z in ["reach-female-p5-p5", "reach-male-p95-p95"] {
        for ext in ["csv", "vtk", "png"] {
            assert!(
                single.join("zone").join(format!("{z}.{ext}")).is_file(),
                "{z}.{ext}"
            );
        }
    }

    // Three shards in separate processes, each into its own folder; shard 1 is killed
    // once it has finished a case, then run again.
    let shard_dir = |i: usize| tmp.path().join(format!("shard{i}"));
    let shard_cmd = |i: usize| {
        let mut c = batch(&sw, &shard_dir(i), &["--threads", "1"]);
        c.env("SLURM_ARRAY_TASK_ID", i.to_string())
            .env("SLURM_ARRAY_TASK_COUNT", "3");
        c
    };
    ok(&shard_cmd(0).output().unwrap());
    let mut child = shard_cmd(1).spawn().unwrap();
    let started = Instant::now();
    let cases = shard_dir(1).join("cases");
    let finished = |d: &Path| {
        std::fs::read_dir(d).map_or(0, |r| {
            r.filter(|e| {
                e.as_ref()
                    .unwrap()
                    .path()
                    .extension()
                    .is_some_and(|x| x == "json")
            })
            .count()
        })
    };
    while finished(&cases) == 0 && started.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let after_kill = finished(&cases);
    assert!(after_kill >= 1);
    let again = shard_cmd(1).output().unwrap();
    ok(&again);
    ok(&shard_cmd(2).output().unwrap());
    // The shard's summaries together hold every case once.
    let rows: usize = (0..3)
        .map(|i| {
            csv::Reader::from_path(shard_dir(i).join(format!("summary.shard-{i}-of-3.csv")))
                .unwrap()
                .records()
                .count()
        })
        .sum();
    assert_eq!(rows, 6);
    let merged = tmp.path().join("merged");
    let mut m = motus();
    m.args([
        "batch",
        "merge",
        sw.to_str().unwrap(),
        "-o",
        merged.to_str().unwrap(),
    ]);
    for i in 0..3 {
        m.arg(shard_dir(i));
    }
    ok(&m.output().unwrap());
    assert_eq!(table(&merged), t1);

    // Resuming a finished run solves nothing and changes nothing.
    let o = batch(&sw, &single, &[]).output().unwrap();
    ok(&o);
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("6 of 6 cases done (6 from an earlier run)")
    );
    assert_eq!(table(&single), t1);
    // A merge with a shard missing says which cases are missing.
    let o = motus()
        .args([
            "batch",
            "merge",
            sw.to_str().unwrap(),
            "-o",
            tmp.path().join("m2").to_str().unwrap(),
        ])
        .arg(shard_dir(0))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cases are in none of the shard outputs"));
}

#[test]
fn subject_writes_a_model_that_solves_and_ergonomics_rates_it() {
    let tmp = tempfile::tempdir().unwrap();
    let model = tmp.path().join("p5f.toml");
    let o = motus()
        .args([
            "subject",
            "--sex",
            "female",
            "--stature-percentile",
            "5",
            "--mass-percentile",
            "5",
            "-o",
            model.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    ok(&o);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("upper_arm") && text.contains("residual SD"),
        "{text}"
    );
    let m = motus()
        .args(["model", model.to_str().unwrap()])
        .output()
        .unwrap();
    ok(&m);
    // Bad input: exit code 2 and the flag named.
    let bad = motus()
        .args([
            "subject",
            "--sex",
            "female",
            "--stature",
            "0.4",
            "--mass",
            "60",
        ])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("`stature`: must be between"));
    let bad = motus()
        .args(["subject", "--sex", "x", "--stature", "1.6", "--mass", "60"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    // ergonomics of the lift: table, JSON, and the same measures solve wrote.
    let out = tmp.path().join("lift");
    ok(&motus()
        .args([
            "solve",
            repo("examples/upper-body/lift-and-place.toml")
                .to_str()
                .unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap());
    let o = motus()
        .args(["ergonomics", out.to_str().unwrap()])
        .output()
        .unwrap();
    ok(&o);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("r_shoulder_flexion")
            && text.contains("lifting index")
            && text.contains("L5/S1"),
        "{text}"
    );
    let e: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("ergonomics.json")).unwrap())
            .unwrap();
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap();
    assert_eq!(e, r["ergonomics"]);
    let li = e["niosh"]["lifting_index"].as_f64().unwrap();
    assert!(li > 0.0 && li.is_finite());
}
