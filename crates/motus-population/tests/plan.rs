//! Batch plans without solving: the warm-start trees cover every case once, parents
//! are neighbours solved earlier in the same cluster, shards split the clusters, and
//! the scheduler's array index gives the shard.

use motus_population::batch::plan::{all_cases, clusters, Shard};
use motus_population::batch::sweep::{draw, load_sweep};
use std::collections::{HashMap, HashSet};
use std::path::PathBuf;

fn sweep_file(body: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let reach =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/upper-body/reach.toml");
    let text = format!(
        "[[tasks]]\nfile = {:?}\nname = \"reach\"\n{body}",
        reach.display().to_string()
    );
    let path = dir.path().join("sweep.toml");
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

const SUBJECTS: &str = "
[[subjects]]
sex = \"female\"
stature_percentile = 5
mass_percentile = 5
[[subjects]]
sex = \"male\"
stature = 1.80
mass = 82.0
";

#[test]
fn grid_trees_cover_every_case_once_with_neighbouring_parents() {
    let (_d, path) = sweep_file(&format!(
        "{SUBJECTS}\n[grid]\nx = [0.2, 0.6]\ny = [-0.5, 0.0]\nz = [0.0, 0.5]\ncount = [7, 4, 3]\n"
    ));
    let sweep = load_sweep(&path, None).unwrap();
    let grid = sweep.grid.clone().unwrap();
    let all = all_cases(&sweep);
    assert_eq!(all.len(), 2 * 7 * 4 * 3);
    let cl = clusters(&sweep);
    // 5-point blocks: 2 x 1 x 1 blocks per subject.
    assert_eq!(cl.len(), 2 * 2);
    let mut seen = HashSet::new();
    for c in &cl {
        assert_eq!(c.levels[0].len(), 1, "one cold root per cluster");
        let mut level_of = HashMap::new();
        for (l, level) in c.levels.iter().enumerate() {
            for &k in level {
                level_of.insert(k, l);
            }
        }
        assert_eq!(level_of.len(), c.cases.len());
        for (k, case) in c.cases.iter().enumerate() {
            assert!(seen.insert(case.id.clone()), "{} twice", case.id);
            match c.parent[k] {
                None => assert_eq!(level_of[&k], 0),
                Some(p) => {
                    assert!(level_of[&p] < level_of[&k]);
                    let (a, b) = (
                        grid.index(case.grid_point.unwrap()),
                        grid.index(c.cases[p].grid_point.unwrap()),
                    );
                    let steps: usize = (0..3).map(|i| a[i].abs_diff(b[i])).sum();
                    assert_eq!(steps, 1, "parent of {} is not a neighbour", case.id);
                    assert_eq!(
                        (case.task, case.subject),
                        (c.cases[p].task, c.cases[p].subject)
                    );
                }
            }
        }
    }
    let ids: HashSet<String> = all.iter().map(|c| c.id.clone()).collect();
    assert_eq!(seen, ids);
    // The same sweep always gives the same trees.
    assert_eq!(clusters(&load_sweep(&path, None).unwrap()), cl);
}

#[test]
fn subject_trees_are_balanced_over_similar_subjects() {
    let mut body = String::new();
    for k in 0..20 {
        body.push_str(&format!(
            "[[subjects]]\nsex = \"male\"\nstature = {}\nmass = 80.0\n",
            1.60 + 0.01 * k as f64
        ));
    }
    let (_d, path) = sweep_file(&body);
    let sweep = load_sweep(&path, None).unwrap();
    let cl = clusters(&sweep);
    assert_eq!(
        cl.iter().map(|c| c.cases.len()).collect::<Vec<_>>(),
        vec![16, 4]
    );
    for c in &cl {
        // A balanced binary tree: depth log2(n) + 1 levels, the median at the root.
        assert!(c.levels.len() <= (c.cases.len() as f64).log2().floor() as usize + 1);
        for (k, p) in c.parent.iter().enumerate() {
            if let Some(p) = p {
                let dh = (sweep.subjects[c.cases[k].subject].person.stature
                    - sweep.subjects[c.cases[*p].subject].person.stature)
                    .abs();
                assert!(dh <= 0.01 * c.cases.len() as f64 / 2.0 + 1e-9, "{dh}");
            }
        }
    }
    // Without warm starts every case is a root.
    let (_d2, cold) = sweep_file(&format!("{body}\n[warm_start]\nenabled = false\n"));
    let cl = clusters(&load_sweep(&cold, None).unwrap());
    assert!(cl
        .iter()
        .all(|c| c.parent.iter().all(Option::is_none) && c.levels.len() == 1));
}

#[test]
fn shards_split_the_clusters_and_come_from_the_scheduler() {
    for n in 1..5 {
        let mut owners = [0; 11];
        for i in 0..n {
            let s = Shard::parse(&format!("{i}/{n}")).unwrap();
            for (c, o) in owners.iter_mut().enumerate() {
                *o += usize::from(s.has(c));
            }
        }
        assert!(owners.iter().all(|&o| o == 1));
    }
    assert!(Shard::parse("3/3")
        .unwrap_err()
        .contains("between 0 and N - 1 = 2"));
    assert!(Shard::parse("x/3").is_err() && Shard::parse("2").is_err());
    let env = |pairs: &'static [(&'static str, &'static str)]| {
        move |k: &str| pairs.iter().find(|p| p.0 == k).map(|p| p.1.to_string())
    };
    let slurm = env(&[
        ("SLURM_ARRAY_TASK_ID", "5"),
        ("SLURM_ARRAY_TASK_MIN", "4"),
        ("SLURM_ARRAY_TASK_COUNT", "3"),
    ]);
    assert_eq!(
        Shard::from_env(&slurm).unwrap(),
        Some(Shard { index: 1, count: 3 })
    );
    let k8s = env(&[("JOB_COMPLETION_INDEX", "2"), ("JOB_COMPLETIONS", "3")]);
    assert_eq!(
        Shard::from_env(&k8s).unwrap(),
        Some(Shard { index: 2, count: 3 })
    );
    let half = env(&[("JOB_COMPLETION_INDEX", "2")]);
    assert!(Shard::from_env(&half)
        .unwrap_err()
        .contains("JOB_COMPLETIONS"));
    assert_eq!(Shard::from_env(&env(&[])).unwrap(), None);
}

#[test]
fn samples_are_distinct_and_follow_the_seed() {
    let a = draw(6068, 200, 7);
    assert_eq!(a.len(), 200);
    assert_eq!(a.iter().collect::<HashSet<_>>().len(), 200);
    assert!(a.iter().all(|&i| i < 6068));
    assert_eq!(a, draw(6068, 200, 7));
    assert_ne!(a, draw(6068, 200, 8));
}

#[test]
fn bad_sweeps_name_the_file_and_key() {
    for (body, key) in [
        (
            "[[subjects]]\nsex = \"other\"\nstature = 1.7\nmass = 70.0\n",
            "subjects[0].sex",
        ),
        (
            "[[subjects]]\nsex = \"male\"\nstature = 1.7\n",
            "subjects[0]",
        ),
        (
            &format!(
                "{SUBJECTS}[grid]\nx = [0.5, 0.2]\ny = [0, 1]\nz = [0, 1]\ncount = [2, 2, 2]\n"
            ),
            "grid.x",
        ),
        (
            &format!(
                "{SUBJECTS}[grid]\nx = [0.2, 0.5]\ny = [0, 1]\nz = [0, 1]\ncount = [2, 0, 2]\n"
            ),
            "grid.count",
        ),
        ("", "subjects"),
    ] {
        let (_d, path) = sweep_file(body);
        let e = load_sweep(&path, None).unwrap_err().to_string();
        assert!(
            e.contains("sweep.toml") && e.contains(&format!("`{key}`")),
            "{e}"
        );
    }
    let (_d, path) =
        sweep_file("[[subjects]]\nsex = \"male\"\nstature = 1.7\nmass = 70.0\ncolour = 1\n");
    assert!(load_sweep(&path, None)
        .unwrap_err()
        .to_string()
        .contains("unknown field `colour`"));
}
