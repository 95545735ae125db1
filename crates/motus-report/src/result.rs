//! The result file: one directory holding `result.json` (everything: solver outcome,
//! problem sizes, objective terms, the model and the trajectory) and `trajectory.csv`
//! (the same trajectory as a table, for spreadsheets and plotting tools).
//!
//! Numbers that are not finite (a failed solve may report a NaN objective or an
//! infinite constraint violation) cannot be JSON numbers; they are written as the
//! strings `"NaN"`, `"Infinity"` and `"-Infinity"` and read back as such, so every
//! result that can be written can be read. Finite numbers are written in their
//! shortest form that reads back to the same `f64` (and read back exactly), so writing
//! then reading gives an equal [`ResultFile`]; the same input gives byte-identical files.

use crate::files::write_file_set;
use crate::{csv_field, fmt_f64, ReportError};
use motus_model::file::{build_model, ModelSpec};
use motus_model::Model;
use serde::{Deserialize, Serialize};
use std::fs;
use std::path::{Path, PathBuf};

/// File name of the result inside a result directory.
pub const RESULT_FILE: &str = "result.json";
/// File name of the trajectory table inside a result directory.
pub const TRAJECTORY_FILE: &str = "trajectory.csv";

/// Everything a solve produced, self-contained (it carries the model).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResultFile {
    /// `"solved"` on success, else the solver's outcome in snake_case
    /// (e.g. `"maximum_iterations_exceeded"`, `"infeasible"`).
    pub status: String,
    /// Human-readable outcome, with a hint on what to try when the solve failed.
    pub message: String,
    /// Formulation name (e.g. `"differential_inclusion"`, `"direct_collocation"`).
    pub formulation: String,
    /// Discretization name (e.g. `"central_difference"`, `"hermite"`, `"b_spline"`).
    pub discretization: String,
    /// Number of time intervals N.
    pub intervals: usize,
    /// Number of B-spline control points per joint (nct), `None` for other discretizations.
    pub control_points: Option<usize>,
    /// Final time T, s.
    #[serde(with = "num")]
    pub final_time: f64,
    /// Objective value at the solution (units of the objective terms).
    #[serde(with = "num")]
    pub objective: f64,
    /// Solver iterations (of all stages of a continuation).
    pub iterations: usize,
    /// Wall-clock time of the solve (of all stages of a continuation), s.
    #[serde(with = "num")]
    pub solve_seconds: f64,
    /// The stages of a coarse-to-fine continuation, the final mesh last; omitted
    /// (empty) for a single solve.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub stages: Vec<StageResult>,
    /// Number of NLP variables.
    pub variables: usize,
    /// Number of NLP constraints (bounds on variables not counted).
    pub constraints: usize,
    /// Structural non-zeros of the constraint Jacobian.
    pub jacobian_nonzeros: usize,
    /// Entries of the dense constraint Jacobian (variables x constraints).
    pub jacobian_dense_nonzeros: usize,
    /// Largest constraint violation at the solution (units of the constraints).
    #[serde(with = "num")]
    pub constraint_violation: f64,
    /// The weighted terms that make up the objective.
    pub objective_terms: Vec<ObjectiveTermValue>,
    /// Task file path, or task name for a built-in task.
    pub task: String,
    /// [`checksum`] of the `trajectory.csv` written with this file: a reader that finds
    /// another in the directory holds files of two runs. Set by [`write_result_dir`];
    /// absent in results written before it existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trajectory_csv_checksum: Option<String>,
    /// The model the motion was predicted for. JSON has no infinity, so infinite joint
    /// limits are written as +-1.7976931348623157e308 (`f64::MAX`) and read back as
    /// infinite.
    #[serde(with = "model_json")]
    pub model: ModelSpec,
    /// The predicted motion.
    pub trajectory: Trajectory,
    /// Ergonomic measures of the motion (`motus solve` adds them; see
    /// [`crate::ergonomics`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ergonomics: Option<crate::measures::Ergonomics>,
    /// How well the evaluation points represent the motion: the objective and the
    /// path conditions on the fine trajectory between them (absent for state variable
    /// elimination; see docs/task-format.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accuracy: Option<motus_ocp::transcription::accuracy::Accuracy>,
    /// The solution's multipliers, for a warm start from this result (`motus solve
    /// --guess`) on the same transcription; absent when the solve did not succeed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub multipliers: Option<Multipliers>,
}

/// A solution's multipliers in the NLP's order: one per constraint row, and per
/// variable of its lower and upper bound.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Multipliers {
    pub constraints: Vec<f64>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
}

impl Multipliers {
    /// Those of a successful solution, else `None`.
    pub fn of(solution: &motus_solve::Solution) -> Option<Multipliers> {
        let all = (solution.constraint_multipliers.iter())
            .chain(&solution.bound_multipliers_lower)
            .chain(&solution.bound_multipliers_upper);
        (solution.status.is_success() && all.clone().all(|v| v.is_finite())).then(|| Multipliers {
            constraints: solution.constraint_multipliers.clone(),
            lower: solution.bound_multipliers_lower.clone(),
            upper: solution.bound_multipliers_upper.clone(),
        })
    }

    pub fn warm_start(&self) -> motus_solve::WarmStart {
        motus_solve::WarmStart {
            constraint_multipliers: self.constraints.clone(),
            bound_multipliers_lower: self.lower.clone(),
            bound_multipliers_upper: self.upper.clone(),
        }
    }
}

fn yes() -> bool {
    true
}

/// One stage of a continuation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageResult {
    /// Number of time intervals of the stage.
    pub intervals: usize,
    /// Whether the stage had the task's obstacles (`false`: the obstacle-free first
    /// stage of `method.obstacle_continuation`).
    #[serde(default = "yes")]
    pub obstacles: bool,
    /// Whether the stage started from the previous stage's solution (`false`: from the
    /// default guess, as the first stage does and `continuation = "auto"` may).
    #[serde(default)]
    pub from_previous: bool,
    /// Status of the stage, as `status`.
    pub status: String,
    pub iterations: usize,
    #[serde(with = "num")]
    pub solve_seconds: f64,
}

/// One term of the objective.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectiveTermValue {
    /// Term name (e.g. `"time"`, `"torque_squared"`).
    pub name: String,
    /// Weight the term enters the objective with.
    #[serde(with = "num")]
    pub weight: f64,
    /// Unweighted value of the term.
    #[serde(with = "num")]
    pub value: f64,
}

/// The motion, sampled. Arrays are indexed `[sample][joint]`, joints in the order of
/// `joint_names`. Units: s; rad, rad/s, rad/s^2 and N m for revolute joints; m, m/s,
/// m/s^2 and N for prismatic joints.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Trajectory {
    pub joint_names: Vec<String>,
    /// Sample times, s, non-decreasing.
    #[serde(with = "num_vec")]
    pub time: Vec<f64>,
    /// Joint positions q.
    #[serde(with = "num_matrix")]
    pub q: Vec<Vec<f64>>,
    /// Joint velocities qd.
    #[serde(with = "num_matrix")]
    pub qd: Vec<Vec<f64>>,
    /// Joint accelerations qdd.
    #[serde(with = "num_matrix")]
    pub qdd: Vec<Vec<f64>>,
    /// Joint torques tau (forces for prismatic joints).
    #[serde(with = "num_matrix")]
    pub tau: Vec<Vec<f64>>,
    /// The task's contact points, in its order (none without contacts).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub contact_points: Vec<String>,
    /// Ground reaction forces, N, world x, y, z per contact point (zero out of touch).
    #[serde(default, with = "num_matrix", skip_serializing_if = "Vec::is_empty")]
    pub forces: Vec<Vec<f64>>,
    /// The task's contacts (a foot each), their points in `contact_points`' order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub contacts: Vec<ContactInfo>,
    /// The ground is the plane z = `ground_height`, m (with contacts).
    #[serde(default, with = "num_opt", skip_serializing_if = "Option::is_none")]
    pub ground_height: Option<f64>,
    /// Ground reaction force of each contact (the sum over its points), N, world x, y, z
    /// per contact.
    #[serde(default, with = "num_matrix", skip_serializing_if = "Vec::is_empty")]
    pub contact_forces: Vec<Vec<f64>>,
    /// Centre of pressure of each contact on the ground plane, m, world x, y per contact;
    /// `null` while the contact's vertical force is at most [`crate::balance::COP_MIN_FORCE`]
    /// of the body's weight.
    #[serde(
        default,
        with = "num_opt_matrix",
        skip_serializing_if = "Vec::is_empty"
    )]
    pub contact_centers_of_pressure: Vec<Vec<Option<f64>>>,
    /// Centre of pressure of all contacts together, m, world x, y (`null` as above).
    #[serde(
        default,
        with = "num_opt_matrix",
        skip_serializing_if = "Vec::is_empty"
    )]
    pub center_of_pressure: Vec<Vec<Option<f64>>>,
    /// Whole-body centre of mass, m, world x, y, z.
    #[serde(default, with = "num_matrix", skip_serializing_if = "Vec::is_empty")]
    pub center_of_mass: Vec<Vec<f64>>,
    /// Its velocity, m/s, world x, y, z.
    #[serde(default, with = "num_matrix", skip_serializing_if = "Vec::is_empty")]
    pub center_of_mass_velocity: Vec<Vec<f64>>,
    /// The lumbar joints along whose axes `l5_s1_moment` is given.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub l5_s1_joints: Vec<String>,
    /// Net moment on the body above L5/S1 about the L5/S1 point, N m, along each joint
    /// of `l5_s1_joints` (its axis in the world at that sample).
    #[serde(default, with = "num_matrix", skip_serializing_if = "Vec::is_empty")]
    pub l5_s1_moment: Vec<Vec<f64>>,
}

/// One contact of the task: points that touch the ground together (a foot).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactInfo {
    pub name: String,
    /// Its points, names from `contact_points`.
    pub points: Vec<String>,
    /// When it touches: closed intervals of normalized time t / T.
    pub phases: Vec<[f64; 2]>,
    /// Coulomb friction coefficient.
    pub friction: f64,
}

impl Trajectory {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Checks that every array has one row per sample and one column per joint and
    /// that the sample times are finite and non-decreasing.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.joint_names.len();
        if let Some(i) = (0..self.time.len()).find(|&i| !self.time[i].is_finite()) {
            return Err(format!(
                "trajectory.time[{i}] is {}, expected a finite time in s",
                self.time[i]
            ));
        }
        if let Some(i) = (1..self.time.len()).find(|&i| self.time[i] < self.time[i - 1]) {
            return Err(format!(
                "trajectory.time must be non-decreasing, but time[{i}] = {} < time[{}] = {}",
                self.time[i],
                i - 1,
                self.time[i - 1]
            ));
        }
        for (name, rows) in [
            ("q", &self.q),
            ("qd", &self.qd),
            ("qdd", &self.qdd),
            ("tau", &self.tau),
        ] {
            if rows.len() != self.time.len() {
                return Err(format!(
                    "trajectory.{name} has {} samples but trajectory.time has {}",
                    rows.len(),
                    self.time.len()
                ));
            }
            if let Some((i, row)) = rows.iter().enumerate().find(|(_, r)| r.len() != n) {
                return Err(format!(
                    "trajectory.{name}[{i}] has {} values but there are {n} joints in trajectory.joint_names",
                    row.len()
                ));
            }
        }
        if self.contact_points.is_empty() != self.forces.is_empty() {
            return Err(
                "trajectory.forces and trajectory.contact_points must be given together".into(),
            );
        }
        if !self.forces.is_empty() {
            let width = 3 * self.contact_points.len();
            if self.forces.len() != self.time.len() {
                return Err(format!(
                    "trajectory.forces has {} samples but trajectory.time has {}",
                    self.forces.len(),
                    self.time.len()
                ));
            }
            if let Some((i, row)) = self
                .forces
                .iter()
                .enumerate()
                .find(|(_, r)| r.len() != width)
            {
                return Err(format!(
                    "trajectory.forces[{i}] has {} values but {width} are needed (x, y, z for each of \
                     the {} contact points)",
                    row.len(),
                    self.contact_points.len()
                ));
            }
        }
        self.validate_balance()
    }

    /// The shapes of the contact and balance arrays (each empty, or one row per sample
    /// of its width) and the contacts' points.
    fn validate_balance(&self) -> Result<(), String> {
        let listed: Vec<&String> = self.contacts.iter().flat_map(|c| &c.points).collect();
        if !self.contacts.is_empty() && listed != self.contact_points.iter().collect::<Vec<_>>() {
            return Err(
                "the points of trajectory.contacts, in order, must be trajectory.contact_points"
                    .into(),
            );
        }
        let c = self.contacts.len();
        let shapes: [(&str, Vec<usize>, usize); 4] = [
            (
                "contact_forces",
                self.contact_forces.iter().map(Vec::len).collect(),
                3 * c,
            ),
            (
                "contact_centers_of_pressure",
                self.contact_centers_of_pressure
                    .iter()
                    .map(Vec::len)
                    .collect(),
                2 * c,
            ),
            (
                "center_of_pressure",
                self.center_of_pressure.iter().map(Vec::len).collect(),
                2,
            ),
            (
                "l5_s1_moment",
                self.l5_s1_moment.iter().map(Vec::len).collect(),
                self.l5_s1_joints.len(),
            ),
        ];
        let com = [
            (
                "center_of_mass",
                self.center_of_mass.iter().map(Vec::len).collect(),
                3,
            ),
            (
                "center_of_mass_velocity",
                self.center_of_mass_velocity.iter().map(Vec::len).collect(),
                3,
            ),
        ];
        for (name, widths, width) in shapes.into_iter().chain(com) {
            if widths.is_empty() {
                continue;
            }
            if widths.len() != self.time.len() {
                return Err(format!(
                    "trajectory.{name} has {} samples but trajectory.time has {}",
                    widths.len(),
                    self.time.len()
                ));
            }
            if let Some(i) = widths.iter().position(|&w| w != width) {
                return Err(format!(
                    "trajectory.{name}[{i}] has {} values but {width} are needed",
                    widths[i]
                ));
            }
        }
        Ok(())
    }

    /// Joint positions at time `t` by cubic Hermite interpolation of (q, qd) between the
    /// samples around `t` (exactly the sample at a sample time; clamped to the first and
    /// last samples outside the time range). Empty for an empty trajectory.
    pub fn q_at(&self, t: f64) -> Vec<f64> {
        let m = self.time.len();
        if m == 0 {
            return Vec::new();
        }
        let k = self.time.partition_point(|&s| s <= t);
        if k == 0 {
            return self.q[0].clone();
        }
        if k == m {
            return self.q[m - 1].clone();
        }
        let (i, j) = (k - 1, k);
        let h = self.time[j] - self.time[i];
        if h <= 0.0 {
            return self.q[j].clone();
        }
        let s = (t - self.time[i]) / h;
        if s == 0.0 {
            return self.q[i].clone();
        }
        let (s2, s3) = (s * s, s * s * s);
        let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
        let h10 = s3 - 2.0 * s2 + s;
        let h01 = -2.0 * s3 + 3.0 * s2;
        let h11 = s3 - s2;
        (0..self.joint_names.len())
            .map(|c| {
                let (v0, v1) = (self.qd[i][c], self.qd[j][c]);
                if v0.is_finite() && v1.is_finite() {
                    h00 * self.q[i][c] + h10 * h * v0 + h01 * self.q[j][c] + h11 * h * v1
                } else {
                    (1.0 - s) * self.q[i][c] + s * self.q[j][c]
                }
            })
            .collect()
    }
}

impl ResultFile {
    /// Builds the [`Model`] the result carries; `file` names the result file in errors.
    pub fn build_model(&self, file: &Path) -> Result<Model, ReportError> {
        build_model(&self.model, &format!("{} (model)", file.display())).map_err(|e| {
            ReportError::invalid(file, format!("the model in the result is invalid: {e}"))
        })
    }
}

/// Reads `DIR/result.json` (or the file itself when `dir` is a `.json` file) and checks
/// that the trajectory arrays are consistent. Errors name the file and what is wrong.
pub fn read_result_dir(dir: impl AsRef<Path>) -> Result<ResultFile, ReportError> {
    let dir = dir.as_ref();
    let file: PathBuf = if dir.is_file()
        && dir
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"))
    {
        dir.to_path_buf()
    } else {
        dir.join(RESULT_FILE)
    };
    let text = motus_model::input::read_text(&file, motus_model::input::MAX_DATA_FILE_BYTES)
        .map_err(|m| ReportError::Io {
            file: file.display().to_string(),
            message: format!("cannot read the result file: {m}"),
        })?;
    let result: ResultFile = serde_json::from_str(&text).map_err(|e| ReportError::Parse {
        file: file.display().to_string(),
        message: motus_model::input::cut_long_lines(
            &e.to_string(),
            motus_model::file::MAX_QUOTED_LINE,
        ),
    })?;
    result
        .trajectory
        .validate()
        .map_err(|m| ReportError::invalid(&file, m))?;
    if file != dir {
        check_trajectory_csv(dir, &result)?;
    }
    Ok(result)
}

/// Checks that the directory's `trajectory.csv`, if any, is the one written with
/// `result` (a run killed between the two renames, or another run, leaves another).
fn check_trajectory_csv(dir: &Path, result: &ResultFile) -> Result<(), ReportError> {
    let Some(want) = &result.trajectory_csv_checksum else {
        return Ok(());
    };
    let csv_path = dir.join(TRAJECTORY_FILE);
    if fs::symlink_metadata(&csv_path).is_err() {
        return Ok(());
    }
    let bytes = motus_model::input::read_bytes(&csv_path, motus_model::input::MAX_DATA_FILE_BYTES)
        .map_err(|m| ReportError::Io {
            file: csv_path.display().to_string(),
            message: format!("cannot read the file: {m}"),
        })?;
    if checksum(&bytes) != *want {
        return Err(ReportError::invalid(
            &csv_path,
            format!(
                "is not the trajectory written with {RESULT_FILE} (checksum {} instead of \
                 {want}): the two files are from different runs; solve again",
                checksum(&bytes)
            ),
        ));
    }
    Ok(())
}

/// Writes `DIR/result.json` (pretty JSON, arrays of numbers on one line) and
/// `DIR/trajectory.csv` as one unit ([`write_file_set`]: trajectory.csv first,
/// result.json, which carries the checksum of the trajectory.csv it belongs with, last);
/// creates `dir` if needed. Returns the paths.
pub fn write_result_dir(
    dir: impl AsRef<Path>,
    result: &ResultFile,
) -> Result<Vec<PathBuf>, ReportError> {
    let dir = dir.as_ref();
    let json_path = dir.join(RESULT_FILE);
    result
        .trajectory
        .validate()
        .map_err(|m| ReportError::invalid(&json_path, m))?;
    let csv = trajectory_csv(&result.trajectory);
    let mut stamped = result.clone();
    stamped.trajectory_csv_checksum = Some(checksum(csv.as_bytes()));
    let mut json = to_json(&stamped).map_err(|m| ReportError::invalid(&json_path, m))?;
    json.push('\n');
    let mut paths = write_file_set(
        dir,
        &[
            (TRAJECTORY_FILE, csv.as_bytes()),
            (RESULT_FILE, json.as_bytes()),
        ],
    )?;
    paths.reverse();
    Ok(paths)
}

/// The checksum of `trajectory_csv_checksum`: FNV-1a (64 bits) of the bytes, as 16
/// lower-case hex digits. It tells files of two runs apart, it is no protection against
/// deliberate change.
pub fn checksum(bytes: &[u8]) -> String {
    let hash = bytes.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    });
    format!("{hash:016x}")
}

/// The trajectory as CSV: header `time,q_<joint>...,qd_<joint>...,qdd_<joint>...,
/// tau_<joint>...`, with contacts `fx_<point>,fy_<point>,fz_<point>...`, then the balance
/// columns the result has (`grf_x_<contact>,grf_y_<contact>,grf_z_<contact>...`,
/// `cop_x_<contact>,cop_y_<contact>...`, `cop_x,cop_y`, `com_x,com_y,com_z`,
/// `com_vx,com_vy,com_vz`, `l5s1_<joint>...`), then one row per sample; numbers read
/// back to the same `f64`, an undefined centre of pressure is an empty field.
pub fn trajectory_csv(traj: &Trajectory) -> String {
    let mut out = String::from("time");
    let mut column = |name: String| {
        out.push(',');
        out.push_str(&csv_field(&name));
    };
    for prefix in ["q", "qd", "qdd", "tau"] {
        for name in &traj.joint_names {
            column(format!("{prefix}_{name}"));
        }
    }
    for name in &traj.contact_points {
        for axis in ["fx", "fy", "fz"] {
            column(format!("{axis}_{name}"));
        }
    }
    let has = |rows: &[Vec<f64>]| !rows.is_empty();
    let contact_names = || traj.contacts.iter().map(|c| c.name.as_str());
    if has(&traj.contact_forces) {
        for name in contact_names() {
            for axis in ["x", "y", "z"] {
                column(format!("grf_{axis}_{name}"));
            }
        }
    }
    if !traj.contact_centers_of_pressure.is_empty() {
        for name in contact_names() {
            for axis in ["x", "y"] {
                column(format!("cop_{axis}_{name}"));
            }
        }
    }
    if !traj.center_of_pressure.is_empty() {
        column("cop_x".into());
        column("cop_y".into());
    }
    for (rows, prefix) in [
        (&traj.center_of_mass, "com_"),
        (&traj.center_of_mass_velocity, "com_v"),
    ] {
        if has(rows) {
            for axis in ["x", "y", "z"] {
                column(format!("{prefix}{axis}"));
            }
        }
    }
    if has(&traj.l5_s1_moment) {
        for name in &traj.l5_s1_joints {
            column(format!("l5s1_{name}"));
        }
    }
    out.push('\n');
    let none = Vec::new();
    let none_opt = Vec::new();
    for i in 0..traj.len() {
        out.push_str(&fmt_f64(traj.time[i]));
        fn at<'a>(rows: &'a [Vec<f64>], i: usize, none: &'a [f64]) -> &'a [f64] {
            rows.get(i).map_or(none, |r| &r[..])
        }
        let row = |rows| at(rows, i, &none);
        let numbers = [
            &traj.q[i][..],
            &traj.qd[i],
            &traj.qdd[i],
            &traj.tau[i],
            row(&traj.forces),
            row(&traj.contact_forces),
        ];
        for &v in numbers.into_iter().flatten() {
            out.push(',');
            out.push_str(&fmt_f64(v));
        }
        for rows in [&traj.contact_centers_of_pressure, &traj.center_of_pressure] {
            for v in rows.get(i).unwrap_or(&none_opt) {
                out.push(',');
                if let Some(v) = v {
                    out.push_str(&fmt_f64(*v));
                }
            }
        }
        let rest = [
            row(&traj.center_of_mass),
            row(&traj.center_of_mass_velocity),
            row(&traj.l5_s1_moment),
        ];
        for &v in rest.into_iter().flatten() {
            out.push(',');
            out.push_str(&fmt_f64(v));
        }
        out.push('\n');
    }
    out
}

/// Serializes with the result file's layout: indented objects, arrays of scalars on
/// one line.
pub(crate) fn to_json<T: Serialize>(value: &T) -> Result<String, String> {
    let mut out = Vec::new();
    let mut ser = serde_json::Serializer::with_formatter(&mut out, ResultFormatter::default());
    value
        .serialize(&mut ser)
        .map_err(|e| format!("cannot serialize: {e}"))?;
    String::from_utf8(out).map_err(|e| format!("cannot serialize: {e}"))
}

/// A JSON number that may be non-finite: `"NaN"`, `"Infinity"`, `"-Infinity"`.
#[derive(Clone, Copy)]
struct Num(f64);

impl Serialize for Num {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let x = self.0;
        if x.is_finite() {
            s.serialize_f64(x)
        } else if x.is_nan() {
            s.serialize_str("NaN")
        } else if x > 0.0 {
            s.serialize_str("Infinity")
        } else {
            s.serialize_str("-Infinity")
        }
    }
}

impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = Num;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or one of \"NaN\", \"Infinity\", \"-Infinity\"")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Num, E> {
                Ok(Num(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Num, E> {
                Ok(Num(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Num, E> {
                Ok(Num(v as f64))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Num, E> {
                match v {
                    "NaN" => Ok(Num(f64::NAN)),
                    "Infinity" => Ok(Num(f64::INFINITY)),
                    "-Infinity" => Ok(Num(f64::NEG_INFINITY)),
                    _ => Err(E::invalid_value(serde::de::Unexpected::Str(v), &self)),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// The model with its infinite limits (allowed by model files) kept through JSON.
mod model_json {
    use motus_model::file::ModelSpec;
    use serde::{Deserialize, Serialize};

    fn map_limits(spec: &mut ModelSpec, f: impl Fn(f64) -> f64) {
        for j in &mut spec.joints {
            for pair in [&mut j.limits, &mut j.torque_limits].into_iter().flatten() {
                *pair = pair.map(&f);
            }
            if let Some(v) = &mut j.velocity_limit {
                *v = f(*v);
            }
        }
    }

    pub fn serialize<S: serde::Serializer>(spec: &ModelSpec, s: S) -> Result<S::Ok, S::Error> {
        let mut spec = spec.clone();
        map_limits(&mut spec, |x| {
            if x.is_infinite() {
                f64::MAX.copysign(x)
            } else {
                x
            }
        });
        spec.serialize(s)
    }

    pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<ModelSpec, D::Error> {
        let mut spec = ModelSpec::deserialize(d)?;
        map_limits(&mut spec, |x| {
            if x.abs() == f64::MAX {
                f64::INFINITY.copysign(x)
            } else {
                x
            }
        });
        Ok(spec)
    }
}

mod num {
    use super::Num;
    use serde::{Deserialize, Serialize};
    pub fn serialize<S: serde::Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        Num(*x).serialize(s)
    }
    pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Num::deserialize(d).map(|n| n.0)
    }
}

mod num_vec {
    use super::Num;
    use serde::Deserialize;
    pub fn serialize<S: serde::Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|&x| Num(x)))
    }
    pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Ok(Vec::<Num>::deserialize(d)?
            .into_iter()
            .map(|n| n.0)
            .collect())
    }
}

mod num_opt {
    use super::Num;
    use serde::{Deserialize, Serialize};
    pub fn serialize<S: serde::Serializer>(x: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        x.map(Num).serialize(s)
    }
    pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
        Ok(Option::<Num>::deserialize(d)?.map(|n| n.0))
    }
}

/// Rows of numbers that may be `null` (an undefined value).
mod num_opt_matrix {
    use super::Num;
    use serde::{Deserialize, Serialize};
    struct Row<'a>(&'a [Option<f64>]);
    impl Serialize for Row<'_> {
        fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            s.collect_seq(self.0.iter().map(|x| x.map(Num)))
        }
    }
    pub fn serialize<S: serde::Serializer>(
        v: &[Vec<Option<f64>>],
        s: S,
    ) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|r| Row(r)))
    }
    pub fn deserialize<'de, D: serde::Deserializer<'de>>(
        d: D,
    ) -> Result<Vec<Vec<Option<f64>>>, D::Error> {
        let rows = Vec::<Vec<Option<Num>>>::deserialize(d)?;
        Ok(rows
            .into_iter()
            .map(|r| r.into_iter().map(|n| n.map(|n| n.0)).collect())
            .collect())
    }
}

mod num_matrix {
    use super::Num;
    use serde::{Deserialize, Serialize};
    struct Row<'a>(&'a [f64]);
    impl Serialize for Row<'_> {
        fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            s.collect_seq(self.0.iter().map(|&x| Num(x)))
        }
    }
    pub fn serialize<S: serde::Serializer>(v: &[Vec<f64>], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|r| Row(r)))
    }
    pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<Vec<f64>>, D::Error> {
        let rows = Vec::<Vec<Num>>::deserialize(d)?;
        Ok(rows
            .into_iter()
            .map(|r| r.into_iter().map(|n| n.0).collect())
            .collect())
    }
}

/// Pretty JSON with two-space indentation in which an array whose first element is a
/// scalar stays on one line (`[0.1, 0.2]`), so that a trajectory is one line a sample.
#[derive(Default)]
struct ResultFormatter {
    depth: usize,
    /// Per open array: `None` until its first element shows whether it is inline.
    arrays: Vec<Option<bool>>,
    /// An array element has begun (`Some(first)`) but nothing of it is written yet.
    pending: Option<bool>,
    /// Per open object: whether it has any key.
    objects: Vec<bool>,
}

impl ResultFormatter {
    fn indent<W: ?Sized + std::io::Write>(&self, w: &mut W, depth: usize) -> std::io::Result<()> {
        w.write_all(b"\n")?;
        for _ in 0..depth {
            w.write_all(b"  ")?;
        }
        Ok(())
    }

    /// Writes the separator before an array element once its kind is known.
    fn flush<W: ?Sized + std::io::Write>(
        &mut self,
        w: &mut W,
        scalar: bool,
    ) -> std::io::Result<()> {
        let Some(first) = self.pending.take() else {
            return Ok(());
        };
        let inline = match self.arrays.last_mut() {
            Some(slot @ None) => {
                *slot = Some(scalar);
                scalar
            }
            Some(Some(v)) => *v,
            None => true,
        };
        if !first {
            w.write_all(if inline { b", " } else { b"," })?;
        }
        if !inline {
            self.indent(w, self.depth)?;
        }
        Ok(())
    }
}

macro_rules! scalar_methods {
    ($($name:ident($($arg:ident: $ty:ty),*);)*) => {
        $(fn $name<W: ?Sized + std::io::Write>(&mut self, w: &mut W $(, $arg: $ty)*) -> std::io::Result<()> {
            self.flush(w, true)?;
            serde_json::ser::CompactFormatter.$name(w $(, $arg)*)
        })*
    };
}

impl serde_json::ser::Formatter for ResultFormatter {
    scalar_methods! {
        write_null();
        write_bool(v: bool);
        write_i8(v: i8);
        write_i16(v: i16);
        write_i32(v: i32);
        write_i64(v: i64);
        write_i128(v: i128);
        write_u8(v: u8);
        write_u16(v: u16);
        write_u32(v: u32);
        write_u64(v: u64);
        write_u128(v: u128);
        write_f32(v: f32);
        write_f64(v: f64);
        write_number_str(v: &str);
        begin_string();
        write_byte_array(v: &[u8]);
    }

    fn begin_array<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.flush(w, false)?;
        self.depth += 1;
        self.arrays.push(None);
        w.write_all(b"[")
    }

    fn end_array<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.depth -= 1;
        if let Some(Some(false)) = self.arrays.pop() {
            self.indent(w, self.depth)?;
        }
        w.write_all(b"]")
    }

    fn begin_array_value<W: ?Sized + std::io::Write>(
        &mut self,
        _w: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        self.pending = Some(first);
        Ok(())
    }

    fn end_array_value<W: ?Sized + std::io::Write>(&mut self, _w: &mut W) -> std::io::Result<()> {
        Ok(())
    }

    fn begin_object<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.flush(w, false)?;
        self.depth += 1;
        self.objects.push(false);
        w.write_all(b"{")
    }

    fn end_object<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.depth -= 1;
        if self.objects.pop() == Some(true) {
            self.indent(w, self.depth)?;
        }
        w.write_all(b"}")
    }

    fn begin_object_key<W: ?Sized + std::io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        if let Some(has) = self.objects.last_mut() {
            *has = true;
        }
        if !first {
            w.write_all(b",")?;
        }
        self.indent(w, self.depth)
    }

    fn begin_object_value<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        w.write_all(b": ")
    }
}
