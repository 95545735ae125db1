//! The sweep file (`motus batch SWEEP.toml`): subjects x tasks x target grid, and its
//! validation into the list of cases. Unknown keys are errors; every error names the
//! file and the key.

use crate::ansur::{ansur2_dir, read_survey, Sex};
use crate::subject::{Body, Person};
use crate::PopulationError;
use motus_ocp::task::{load_task, MethodOverrides, Task};
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// The body model of every subject.
    #[serde(default = "default_body")]
    pub body: Body,
    #[serde(default)]
    pub subjects: Vec<SubjectSpec>,
    #[serde(default)]
    pub sample: Option<SampleSpec>,
    pub tasks: Vec<TaskSpecEntry>,
    #[serde(default)]
    pub grid: Option<GridSpec>,
    #[serde(default)]
    pub warm_start: WarmStartSpec,
    #[serde(default)]
    pub output: OutputSpec,
}

fn default_body() -> Body {
    Body::UpperBody
}

/// One subject: sex with stature and mass, or with their percentiles, or a surveyed
/// subject's id.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SubjectSpec {
    #[serde(default)]
    pub sex: Option<String>,
    #[serde(default)]
    pub stature: Option<f64>,
    #[serde(default)]
    pub mass: Option<f64>,
    #[serde(default)]
    pub stature_percentile: Option<f64>,
    #[serde(default)]
    pub mass_percentile: Option<f64>,
    #[serde(default)]
    pub ansur_id: Option<u64>,
}

/// N surveyed subjects drawn without replacement with a seed.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampleSpec {
    pub count: usize,
    #[serde(default)]
    pub seed: u64,
    /// `male`, `female` or `both` (the default).
    #[serde(default)]
    pub sex: Option<String>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskSpecEntry {
    /// Task file, relative to the sweep file.
    pub file: PathBuf,
    /// Name in the table; default the file's stem.
    #[serde(default)]
    pub name: Option<String>,
    /// The final-point target the grid moves; default the task's first.
    #[serde(default)]
    pub point: Option<String>,
}

/// Target grid (world, m): `x = [from, to]` etc. and `count = [nx, ny, nz]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridSpec {
    pub x: [f64; 2],
    pub y: [f64; 2],
    pub z: [f64; 2],
    pub count: [usize; 3],
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WarmStartSpec {
    #[serde(default = "yes")]
    pub enabled: bool,
    /// Grid points per axis of one warm-start cluster.
    #[serde(default = "default_block")]
    pub grid_block: usize,
    /// Subjects per warm-start cluster (same task, no grid).
    #[serde(default = "default_subject_block")]
    pub subject_block: usize,
}

impl Default for WarmStartSpec {
    fn default() -> Self {
        WarmStartSpec {
            enabled: true,
            grid_block: default_block(),
            subject_block: default_subject_block(),
        }
    }
}

fn yes() -> bool {
    true
}
fn default_block() -> usize {
    5
}
fn default_subject_block() -> usize {
    16
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Write each case's result directory (result.json, trajectory.csv).
    #[serde(default)]
    pub results: bool,
}

/// A subject of the sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSubject {
    /// Short id used in case ids and file names.
    pub id: String,
    pub person: Person,
    pub ansur_id: Option<u64>,
}

/// A task of the sweep, loaded and checked.
#[derive(Debug, Clone)]
pub struct SweepTask {
    pub name: String,
    pub task: Task,
    /// Index of the final point the grid moves (into `task.spec.final_.points`).
    pub point: Option<usize>,
}

/// A validated sweep.
#[derive(Debug, Clone)]
pub struct Sweep {
    pub file: String,
    pub body: Body,
    pub subjects: Vec<SweepSubject>,
    pub tasks: Vec<SweepTask>,
    /// Grid points (world, m) with their (i, j, k) index.
    pub grid: Option<Grid>,
    pub warm_start: WarmStartSpec,
    pub write_results: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub count: [usize; 3],
    pub from: [f64; 3],
    pub to: [f64; 3],
}

impl Grid {
    pub fn len(&self) -> usize {
        self.count.iter().product()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// (i, j, k) of linear index `g` (x fastest... z slowest).
    pub fn index(&self, g: usize) -> [usize; 3] {
        let [nx, ny, _] = self.count;
        [g % nx, (g / nx) % ny, g / (nx * ny)]
    }
    pub fn linear(&self, ijk: [usize; 3]) -> usize {
        let [nx, ny, _] = self.count;
        ijk[0] + nx * (ijk[1] + ny * ijk[2])
    }
    pub fn point(&self, g: usize) -> [f64; 3] {
        let ijk = self.index(g);
        [0, 1, 2].map(|a| {
            if self.count[a] == 1 {
                0.5 * (self.from[a] + self.to[a])
            } else {
                self.from[a]
                    + (self.to[a] - self.from[a]) * ijk[a] as f64 / (self.count[a] - 1) as f64
            }
        })
    }
}

fn invalid(file: &str, key: impl Into<String>, message: impl Into<String>) -> PopulationError {
    PopulationError::Invalid {
        key: format!("{file}: `{}`", key.into()),
        message: message.into(),
    }
}

/// Reads and validates a sweep file. `ansur2` is the survey's folder (for `ansur_id`
/// and `[sample]`), else `$MOTUS_ANSUR2_DIR`.
pub fn load_sweep(path: &Path, ansur2: Option<&Path>) -> Result<Sweep, PopulationError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| PopulationError::Data(format!("{file}: cannot read the file: {e}")))?;
    let spec: SweepSpec = toml::from_str(&text)
        .map_err(|e| PopulationError::Data(format!("{file}: {}", e.to_string().trim_end())))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let sex_of = |key: String, s: &Option<String>| -> Result<Option<Sex>, PopulationError> {
        match s {
            None => Ok(None),
            Some(t) if t == "both" => Ok(None),
            Some(t) => Sex::parse(t)
                .map(Some)
                .ok_or_else(|| invalid(&file, key, format!("`{t}` is not a sex (male, female)"))),
        }
    };
    let mut subjects = Vec::new();
    let mut survey_cache: Option<Vec<crate::ansur::MeasuredSubject>> = None;
    let mut survey =
        |ansur2: Option<&Path>| -> Result<Vec<crate::ansur::MeasuredSubject>, PopulationError> {
            if survey_cache.is_none() {
                let dir = ansur2_dir(ansur2)?;
                let mut all = read_survey(&dir, Sex::Male)?;
                all.extend(read_survey(&dir, Sex::Female)?);
                survey_cache = Some(all);
            }
            Ok(survey_cache.clone().expect("filled"))
        };
    for (i, s) in spec.subjects.iter().enumerate() {
        let key = |k: &str| format!("subjects[{i}].{k}");
        let sex = sex_of(key("sex"), &s.sex)?;
        let person_and_id = if let Some(id) = s.ansur_id {
            let all = survey(ansur2)?;
            let found: Vec<_> = all
                .iter()
                .filter(|m| m.id == id && sex.is_none_or(|x| x == m.sex))
                .collect();
            match found.as_slice() {
                [m] => (
                    Person::measured(m),
                    Some(id),
                    format!("ansur-{}-{id}", &m.sex.as_str()[..1]),
                ),
                [] => {
                    return Err(invalid(
                        &file,
                        key("ansur_id"),
                        format!("no ANSUR II subject has the id {id}"),
                    ))
                }
                _ => {
                    return Err(invalid(
                        &file,
                        key("ansur_id"),
                        format!("{id} is a man's and a woman's id; give the sex"),
                    ))
                }
            }
        } else {
            let sex = sex.ok_or_else(|| {
                invalid(
                    &file,
                    key("sex"),
                    "give the sex (male or female), or an ansur_id",
                )
            })?;
            match (s.stature, s.mass, s.stature_percentile, s.mass_percentile) {
                (Some(h), Some(m), None, None) => (
                    Person::new(sex, h, m),
                    None,
                    format!("{}-{:.3}m-{:.1}kg", sex.as_str(), h, m),
                ),
                (None, None, Some(ph), Some(pm)) => (
                    Person::at_percentiles(sex, ph, pm).map_err(|e| match e {
                        PopulationError::Invalid { key: k, message } => {
                            invalid(&file, key(&k), message)
                        }
                        e => e,
                    })?,
                    None,
                    format!("{}-p{ph}-p{pm}", sex.as_str()),
                ),
                _ => return Err(invalid(
                    &file,
                    format!("subjects[{i}]"),
                    "give stature and mass, or stature_percentile and mass_percentile, or ansur_id",
                )),
            }
        };
        let (person, ansur_id, id) = person_and_id;
        subjects.push(SweepSubject {
            id,
            person,
            ansur_id,
        });
    }
    if let Some(sample) = &spec.sample {
        let sex = sex_of("sample.sex".into(), &sample.sex)?;
        let pool: Vec<_> = survey(ansur2)?
            .into_iter()
            .filter(|m| sex.is_none_or(|s| s == m.sex))
            .collect();
        if sample.count == 0 || sample.count > pool.len() {
            return Err(invalid(
                &file,
                "sample.count",
                format!(
                    "must be between 1 and {} (the subjects to draw from), got {}",
                    pool.len(),
                    sample.count
                ),
            ));
        }
        for k in draw(pool.len(), sample.count, sample.seed) {
            let m = &pool[k];
            subjects.push(SweepSubject {
                id: format!("ansur-{}-{}", &m.sex.as_str()[..1], m.id),
                person: Person::measured(m),
                ansur_id: Some(m.id),
            });
        }
    }
    if subjects.is_empty() {
        return Err(invalid(
            &file,
            "subjects",
            "the sweep has no subjects: give [[subjects]] or [sample]",
        ));
    }
    let mut seen = std::collections::HashSet::new();
    for s in &subjects {
        if !seen.insert(s.id.clone()) {
            return Err(invalid(
                &file,
                "subjects",
                format!("subject `{}` is listed twice", s.id),
            ));
        }
    }
    if spec.tasks.is_empty() {
        return Err(invalid(&file, "tasks", "the sweep has no tasks"));
    }
    let mut tasks = Vec::new();
    for (i, t) in spec.tasks.iter().enumerate() {
        let path = base.join(&t.file);
        let task = load_task(&path, &MethodOverrides::default())
            .map_err(|e| invalid(&file, format!("tasks[{i}].file"), e.to_string()))?;
        let name = t.name.clone().unwrap_or_else(|| {
            t.file
                .file_stem()
                .map_or("task".into(), |s| s.to_string_lossy().into_owned())
        });
        let point = match (&t.point, &spec.grid) {
            (_, None) => None,
            (Some(p), Some(_)) => Some(
                task.spec
                    .final_
                    .points
                    .iter()
                    .position(|x| &x.point == p)
                    .ok_or_else(|| {
                        invalid(
                            &file,
                            format!("tasks[{i}].point"),
                            format!("the task has no final target for point `{p}`"),
                        )
                    })?,
            ),
            (None, Some(_)) => {
                if task.spec.final_.points.is_empty() {
                    return Err(invalid(
                        &file,
                        format!("tasks[{i}]"),
                        "a grid needs a task with a final point target",
                    ));
                }
                Some(0)
            }
        };
        if tasks.iter().any(|x: &SweepTask| x.name == name) {
            return Err(invalid(
                &file,
                format!("tasks[{i}].name"),
                format!("two tasks are named `{name}`"),
            ));
        }
        tasks.push(SweepTask { name, task, point });
    }
    let grid = match &spec.grid {
        None => None,
        Some(g) => {
            for (a, r) in [("x", g.x), ("y", g.y), ("z", g.z)] {
                if !(r[0].is_finite() && r[1].is_finite() && r[0] <= r[1]) {
                    return Err(invalid(
                        &file,
                        format!("grid.{a}"),
                        format!("must be [from, to] with from <= to, got {r:?}"),
                    ));
                }
            }
            if g.count.contains(&0) || g.count.iter().product::<usize>() > 1_000_000 {
                return Err(invalid(
                    &file,
                    "grid.count",
                    format!(
                        "each count must be at least 1 and the grid at most 1e6 points, got {:?}",
                        g.count
                    ),
                ));
            }
            Some(Grid {
                count: g.count,
                from: [g.x[0], g.y[0], g.z[0]],
                to: [g.x[1], g.y[1], g.z[1]],
            })
        }
    };
    if spec.warm_start.grid_block == 0 || spec.warm_start.subject_block == 0 {
        return Err(invalid(
            &file,
            "warm_start",
            "grid_block and subject_block must be at least 1",
        ));
    }
    Ok(Sweep {
        file,
        body: spec.body,
        subjects,
        tasks,
        grid,
        warm_start: spec.warm_start,
        write_results: spec.output.results,
    })
}

/// `count` distinct indices below `n`, drawn with SplitMix64 from `seed` (a partial
/// Fisher-Yates shuffle), in drawing order.
pub fn draw(n: usize, count: usize, seed: u64) -> Vec<usize> {
    let mut state = seed;
    let mut next = || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    let mut idx: Vec<usize> = (0..n).collect();
    for i in 0..count {
        let j = i + (next() % (n - i) as u64) as usize;
        idx.swap(i, j);
    }
    idx.truncate(count);
    idx
}
