//! Running a sweep: cases in parallel (rayon), each warm-started from its parent in
//! its cluster's tree when that one solved (and solved again cold when the warm start
//! does not succeed), every finished case written at once to `OUT/cases/ID.json`
//! (atomically), so that a run after a crash or Ctrl-C skips them. A failed case is
//! recorded with its status and message and never stops the batch.
//!
//! A case's warm start is its parent's motion as stored in the parent's record (q and
//! qd at 21 uniform times), whether the parent ran in this process or an earlier one,
//! so resumed, threaded and sharded runs give the same per-case results.

use super::plan::{clusters, Case, Cluster, Shard};
use super::sweep::Sweep;
use crate::subject::{subject_model, SubjectModel};
use crate::PopulationError;
use motus_ocp::strategy::guess::ik_posture;
use motus_ocp::task::build_task;
use motus_ocp::{solve_task, Samples};
use motus_report::ergonomics::Ergonomics;
use motus_report::result::{write_result_dir, Multipliers};
use motus_report::write_atomically;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

/// Samples of a parent's motion kept for its children's warm starts.
const START_SAMPLES: usize = 21;
/// A target farther than this from every posture the IK finds is out of reach, m.
pub const REACH_TOLERANCE: f64 = 1e-3;

/// What one case gave.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseRecord {
    pub case: String,
    pub task: String,
    pub subject: String,
    pub sex: String,
    pub stature: f64,
    pub mass: f64,
    #[serde(default)]
    pub ansur_id: Option<u64>,
    #[serde(default)]
    pub target: Option<[f64; 3]>,
    /// `solved`, `unreachable`, `error`, or the solver's status.
    pub status: String,
    pub message: String,
    pub iterations: usize,
    pub solve_seconds: f64,
    /// The case this one was warm-started from (absent: cold).
    #[serde(default)]
    pub warm_start_from: Option<String>,
    #[serde(default)]
    pub objective: Option<f64>,
    #[serde(default)]
    pub objective_terms: Vec<(String, f64)>,
    #[serde(default)]
    pub ergonomics: Option<Ergonomics>,
    /// The motion for children's warm starts (time, q, qd), when it solved.
    #[serde(default)]
    pub start: Option<StoredStart>,
    /// Its solution's multipliers, for children's warm starts (used when their
    /// transcription has the same shape).
    #[serde(default)]
    pub multipliers: Option<Multipliers>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StoredStart {
    pub time: Vec<f64>,
    pub q: Vec<Vec<f64>>,
    pub qd: Vec<Vec<f64>>,
}

impl StoredStart {
    fn of(s: &Samples) -> StoredStart {
        let m = s.time.len();
        let pick: Vec<usize> = (0..START_SAMPLES)
            .map(|k| ((k * (m - 1)) as f64 / (START_SAMPLES - 1) as f64).round() as usize)
            .collect();
        StoredStart {
            time: pick.iter().map(|&i| s.time[i]).collect(),
            q: pick.iter().map(|&i| s.q[i].clone()).collect(),
            qd: pick.iter().map(|&i| s.qd[i].clone()).collect(),
        }
    }

    fn samples(&self) -> Samples {
        Samples {
            time: self.time.clone(),
            q: self.q.clone(),
            qd: self.qd.clone(),
            qdd: Vec::new(),
            tau: Vec::new(),
            forces: Vec::new(),
        }
    }
}

/// How far a run is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress {
    /// Cases of this shard finished (including those found from an earlier run).
    pub done: usize,
    pub total: usize,
    /// Of those, found from an earlier run.
    pub skipped: usize,
}

/// What a run did.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    pub total: usize,
    pub done: usize,
    pub skipped: usize,
    /// Stopped before every case finished (Ctrl-C).
    pub stopped: bool,
}

pub fn cases_dir(out: &Path) -> PathBuf {
    out.join("cases")
}

fn record_path(out: &Path, id: &str) -> PathBuf {
    cases_dir(out).join(format!("{id}.json"))
}

/// Reads a finished case, if its file is there and whole.
pub fn read_record(path: &Path) -> Option<CaseRecord> {
    let text = std::fs::read_to_string(path).ok()?;
    serde_json::from_str(&text).ok()
}

fn io_error(path: &Path, e: impl std::fmt::Display) -> PopulationError {
    PopulationError::Data(format!("{}: {e}", path.display()))
}

/// Runs shard `shard` of `sweep` into `out`, with at most `threads` threads (0: all
/// cores). `progress` is called after every case; `stop` ends the run early (cases
/// under way are not recorded).
pub fn run_sweep(
    sweep: &Sweep,
    out: &Path,
    shard: Shard,
    threads: usize,
    stop: Arc<AtomicBool>,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<RunReport, PopulationError> {
    std::fs::create_dir_all(cases_dir(out)).map_err(|e| io_error(&cases_dir(out), e))?;
    let subjects_dir = out.join("subjects");
    std::fs::create_dir_all(&subjects_dir).map_err(|e| io_error(&subjects_dir, e))?;
    let mine: Vec<Cluster> = clusters(sweep)
        .into_iter()
        .enumerate()
        .filter(|(i, _)| shard.has(*i))
        .map(|(_, c)| c)
        .collect();
    let total: usize = mine.iter().map(|c| c.cases.len()).sum();
    let done = AtomicUsize::new(0);
    let skipped = AtomicUsize::new(0);
    let models: Vec<SubjectSlot> = (0..sweep.subjects.len()).map(|_| OnceLock::new()).collect();
    let ctx = Context {
        sweep,
        out,
        models: &models,
        subjects_dir: &subjects_dir,
        stop: &stop,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| PopulationError::Data(format!("cannot start the threads: {e}")))?;
    let first_error: Mutex<Option<PopulationError>> = Mutex::new(None);
    pool.install(|| {
        mine.par_iter().for_each(|cluster| {
            let records: Mutex<HashMap<usize, Arc<CaseRecord>>> = Mutex::new(HashMap::new());
            for level in &cluster.levels {
                level.par_iter().for_each(|&k| {
                    if stop.load(Ordering::SeqCst) {
                        return;
                    }
                    let case = &cluster.cases[k];
                    let parent = cluster.parent[k].and_then(|p| {
                        records
                            .lock()
                            .expect("no panics")
                            .get(&p)
                            .cloned()
                            .map(|r| (cluster.cases[p].id.clone(), r))
                    });
                    let path = record_path(out, &case.id);
                    let (record, fresh) = match read_record(&path) {
                        Some(r) if r.case == case.id => (Some(r), false),
                        _ => match ctx.run_case(
                            case,
                            parent.as_ref().map(|(id, r)| (id.as_str(), r.as_ref())),
                        ) {
                            Ok(r) => (r, true),
                            Err(e) => {
                                first_error.lock().expect("no panics").get_or_insert(e);
                                stop.store(true, Ordering::SeqCst);
                                (None, false)
                            }
                        },
                    };
                    if let Some(r) = record {
                        if !fresh {
                            skipped.fetch_add(1, Ordering::SeqCst);
                        }
                        records.lock().expect("no panics").insert(k, Arc::new(r));
                        let d = done.fetch_add(1, Ordering::SeqCst) + 1;
                        progress(Progress {
                            done: d,
                            total,
                            skipped: skipped.load(Ordering::SeqCst),
                        });
                    }
                });
            }
        });
    });
    if let Some(e) = first_error.into_inner().expect("no panics") {
        return Err(e);
    }
    let done = done.into_inner();
    Ok(RunReport {
        total,
        done,
        skipped: skipped.into_inner(),
        stopped: done < total,
    })
}

/// A subject's model and the file it was written to, made by the first case that needs it.
type SubjectSlot = OnceLock<Result<(Arc<SubjectModel>, PathBuf), PopulationError>>;

struct Context<'a> {
    sweep: &'a Sweep,
    out: &'a Path,
    models: &'a [SubjectSlot],
    subjects_dir: &'a Path,
    stop: &'a Arc<AtomicBool>,
}

impl Context<'_> {
    /// The subject's model, made once and written to `OUT/subjects/ID.toml`.
    fn model(&self, s: usize) -> Result<(Arc<SubjectModel>, PathBuf), PopulationError> {
        self.models[s]
            .get_or_init(|| {
                let subject = &self.sweep.subjects[s];
                let model = subject_model(&subject.person, self.sweep.body)?;
                let path = self.subjects_dir.join(format!("{}.toml", subject.id));
                write_atomically(&path, model.to_toml().as_bytes())
                    .map_err(|e| PopulationError::Data(e.to_string()))?;
                let path = std::fs::canonicalize(&path).map_err(|e| io_error(&path, e))?;
                Ok((Arc::new(model), path))
            })
            .clone()
    }

    /// Runs one case; `None` when stopped. Errors are the run's own (files); a case
    /// that cannot be solved is a record with its status.
    fn run_case(
        &self,
        case: &Case,
        parent: Option<(&str, &CaseRecord)>,
    ) -> Result<Option<CaseRecord>, PopulationError> {
        let subject = &self.sweep.subjects[case.subject];
        let st = &self.sweep.tasks[case.task];
        let target = case.grid_point.map(|g| {
            self.sweep
                .grid
                .as_ref()
                .expect("grid cases have a grid")
                .point(g)
        });
        let mut record = CaseRecord {
            case: case.id.clone(),
            task: st.name.clone(),
            subject: subject.id.clone(),
            sex: subject.person.sex.as_str().to_string(),
            stature: subject.person.stature,
            mass: subject.person.mass,
            ansur_id: subject.ansur_id,
            target,
            status: "error".into(),
            message: String::new(),
            iterations: 0,
            solve_seconds: 0.0,
            warm_start_from: None,
            objective: None,
            objective_terms: Vec::new(),
            ergonomics: None,
            start: None,
            multipliers: None,
        };
        let (_, model_path) = match self.model(case.subject) {
            Ok(m) => m,
            Err(e) => {
                record.message = format!("subject model: {e}");
                return self.finish(record).map(Some);
            }
        };
        let mut spec = st.task.spec.clone();
        spec.model = model_path.display().to_string();
        spec.stature = None;
        spec.body_mass = None;
        if let (Some(p), Some(x)) = (st.point, target) {
            spec.final_.points[p].position = x;
        }
        let task = match build_task(spec, &st.task.file, &st.task.base) {
            Ok(t) => t,
            Err(e) => {
                record.message = e.to_string();
                return self.finish(record).map(Some);
            }
        };
        let solver = task.solver.solver();
        // Out of reach: the IK cannot bring the point within REACH_TOLERANCE.
        if !task.problem.final_points.is_empty() {
            if let Err(motus_ocp::strategy::guess::GuessError::Ik { miss, .. }) =
                ik_posture(&task.problem, solver)
            {
                if miss > REACH_TOLERANCE {
                    record.status = "unreachable".into();
                    record.message = format!(
                        "the target is out of reach: the nearest posture misses it by {miss:.4} m"
                    );
                    return self.finish(record).map(Some);
                }
            }
        }
        let options = task.solver.options(Some(Arc::clone(self.stop)));
        let parent = parent.filter(|(_, r)| r.status == "solved");
        let warm = parent.and_then(|(id, r)| r.start.as_ref().map(|s| (id, s.samples())));
        let mut warm_options = options.clone();
        warm_options.warm_start = parent
            .and_then(|(_, r)| r.multipliers.as_ref())
            .map(Multipliers::warm_start);
        let attempt = |start: Option<&Samples>| {
            let o = if start.is_some() {
                &warm_options
            } else {
                &options
            };
            solve_task(&task, solver, o, start, &mut |_| {})
        };
        let mut seconds = 0.0;
        let mut iterations = 0;
        let mut outcome = None;
        if let Some((id, start)) = &warm {
            if let Ok((o, _)) = attempt(Some(start)) {
                seconds += o.total_seconds();
                iterations += o.total_iterations();
                if o.solution.status.is_success() {
                    record.warm_start_from = Some(id.to_string());
                    outcome = Some(o);
                }
            }
        }
        if self.stop.load(Ordering::SeqCst) {
            return Ok(None);
        }
        if outcome.is_none() {
            match attempt(None) {
                Ok((o, _)) => {
                    seconds += o.total_seconds();
                    iterations += o.total_iterations();
                    outcome = Some(o);
                }
                Err(e) => {
                    record.message = e.to_string();
                    return self.finish(record).map(Some);
                }
            }
        }
        if self.stop.load(Ordering::SeqCst) {
            return Ok(None);
        }
        let o = outcome.expect("set above");
        let result = motus_report::result_file(&st.task.file, &task, &o);
        record.status = result.status.clone();
        record.message = result.message.clone();
        record.iterations = iterations;
        record.solve_seconds = seconds;
        record.objective = Some(o.solution.objective);
        record.objective_terms = o
            .objective_terms
            .iter()
            .map(|(n, w, v)| (n.clone(), w * v))
            .collect();
        record.ergonomics = result.ergonomics.clone();
        if o.solution.status.is_success() {
            record.start = Some(StoredStart::of(&o.trajectory));
            record.multipliers = Multipliers::of(&o.solution);
        }
        if self.sweep.write_results {
            let dir = cases_dir(self.out).join(&case.id);
            write_result_dir(&dir, &result).map_err(|e| PopulationError::Data(e.to_string()))?;
        }
        self.finish(record).map(Some)
    }

    fn finish(&self, record: CaseRecord) -> Result<CaseRecord, PopulationError> {
        let path = record_path(self.out, &record.case);
        let text = serde_json::to_string(&record).map_err(|e| io_error(&path, e))?;
        write_atomically(&path, text.as_bytes())
            .map_err(|e| PopulationError::Data(e.to_string()))?;
        Ok(record)
    }
}
