//! `Result`: what a solve produced, the content of a result directory (result.json
//! and trajectory.csv) with the motion as NumPy arrays; saved and loaded in the
//! command line's format, exported, plotted and animated by motus-report.

use crate::arrays::{array, matrix};
use crate::errors::{result_error, value_error, ResultError as PyResultError};
use crate::model::PyModel;
use motus_model::Model;
use motus_report::result::{read_result_dir, write_result_dir, ResultFile, RESULT_FILE};
use numpy::PyArrayDyn;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The outcome of a solve: status, objective and its terms, iterations and timings,
/// problem sizes, and the motion on a fine uniform grid (``time``, ``q``, ``qd``,
/// ``qdd``, ``tau``: arrays of shape (samples,) and (samples, dof), SI units). A solve
/// that did not succeed still returns one, with its honest ``status`` and the last
/// iterate as the motion. ``save(dir)`` writes the directory ``motus solve`` writes;
/// ``motus.load_result(dir)`` reads one.
#[pyclass(name = "Result", module = "motus", frozen)]
pub struct SolveResult {
    pub file: ResultFile,
    pub model: Arc<Model>,
}

impl SolveResult {
    fn of_file(file: ResultFile, source: &Path) -> PyResult<Self> {
        let model = file
            .build_model(&source.join(RESULT_FILE))
            .map_err(result_error)?;
        Ok(SolveResult {
            file,
            model: Arc::new(model),
        })
    }

    fn traj<'py>(
        &self,
        py: Python<'py>,
        name: &str,
        rows: &[Vec<f64>],
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        matrix(py, name, rows, self.file.trajectory.joint_names.len())
    }

    fn dicts<'py, T: serde::Serialize>(
        &self,
        py: Python<'py>,
        items: &[T],
    ) -> PyResult<Bound<'py, PyAny>> {
        pythonize::pythonize(py, items).map_err(|e| PyResultError::new_err(e.to_string()))
    }
}

/// Reads a result directory written by ``motus solve`` or ``Result.save`` (or its
/// result.json).
#[pyfunction]
pub fn load_result(path: PathBuf) -> PyResult<SolveResult> {
    let file = read_result_dir(&path).map_err(result_error)?;
    let dir = if path.is_file() {
        path.parent().map(Path::to_path_buf).unwrap_or_default()
    } else {
        path
    };
    SolveResult::of_file(file, &dir)
}

#[pymethods]
impl SolveResult {
    /// Reads a result directory (as ``motus.load_result``).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<SolveResult> {
        load_result(path)
    }

    /// Writes ``dir/result.json`` and ``dir/trajectory.csv``, as ``motus solve`` does
    /// (atomically, byte-identical for the same result); returns the paths written.
    fn save(&self, py: Python<'_>, dir: PathBuf) -> PyResult<Vec<PathBuf>> {
        py.detach(|| write_result_dir(&dir, &self.file))
            .map_err(result_error)
    }

    /// The content of result.json as a dict (non-finite numbers as the strings "NaN",
    /// "Infinity", "-Infinity", as in the file).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        // Through the file's own JSON, so that the dict is what json.load of
        // result.json gives (lists, the file's spelling of infinite limits).
        let text =
            serde_json::to_string(&self.file).map_err(|e| PyResultError::new_err(e.to_string()))?;
        py.import("json")?.call_method1("loads", (text,))
    }

    /// Exports the motion: format "bvh", "mot" (OpenSim) or "csv", by default from
    /// the file's extension; ``fps`` is the BVH's frame rate.
    #[pyo3(signature = (path, format=None, *, fps=60.0))]
    fn export(
        &self,
        py: Python<'_>,
        path: PathBuf,
        format: Option<String>,
        fps: f64,
    ) -> PyResult<PathBuf> {
        let format = match format {
            Some(f) => f,
            None => path
                .extension()
                .map(|e| e.to_string_lossy().to_lowercase())
                .ok_or_else(|| value_error("format", "not given, and the path has no extension"))?,
        };
        let (file, model) = (&self.file, &*self.model);
        let written = match format.as_str() {
            "bvh" => {
                if !(fps.is_finite() && fps > 0.0) {
                    return Err(value_error("fps", format!("must be positive, got {fps}")));
                }
                py.detach(|| motus_report::write_bvh(file, model, &path, fps))
            }
            "mot" => py.detach(|| motus_report::write_opensim_mot(file, model, &path)),
            "csv" => py.detach(|| motus_report::write_csv(file, &path)),
            other => {
                return Err(value_error(
                    "format",
                    format!("`{other}` is not one of bvh, mot, csv"),
                ))
            }
        };
        written.map_err(result_error)?;
        Ok(path)
    }

    /// SVG and PNG figures (joint angles, velocities, torques, stick figures) in
    /// ``dir``, as ``motus plot``; returns the files written.
    fn plot(&self, py: Python<'_>, dir: PathBuf) -> PyResult<Vec<PathBuf>> {
        let (file, model) = (&self.file, &*self.model);
        py.detach(|| motus_report::plot_result(file, model, &dir))
            .map_err(result_error)
    }

    /// A self-contained HTML page that plays the motion in 3-D, as ``motus animate``.
    fn animate(&self, py: Python<'_>, path: PathBuf) -> PyResult<PathBuf> {
        let (file, model) = (&self.file, &*self.model);
        py.detach(|| motus_report::write_animation_html(file, model, &path))
            .map_err(result_error)?;
        Ok(path)
    }

    #[staticmethod]
    fn _from_json(text: &str) -> PyResult<SolveResult> {
        let file: ResultFile = serde_json::from_str(text)
            .map_err(|e| PyResultError::new_err(format!("<pickle>: malformed result: {e}")))?;
        SolveResult::of_file(file, Path::new("<pickle>"))
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let restore = py.get_type::<SolveResult>().getattr("_from_json")?;
        let text =
            serde_json::to_string(&self.file).map_err(|e| PyResultError::new_err(e.to_string()))?;
        Ok((restore, (text,)))
    }

    fn __repr__(&self) -> String {
        let f = &self.file;
        format!(
            "Result(status='{}', objective={:e}, final_time={}, iterations={}, formulation='{}', discretization='{}', intervals={})",
            f.status, f.objective, f.final_time, f.iterations, f.formulation, f.discretization, f.intervals
        )
    }

    /// "solved" on success, else the solver's outcome (e.g. "maximum_iterations_exceeded",
    /// "user_stop").
    #[getter]
    fn status(&self) -> &str {
        &self.file.status
    }

    /// Whether the solve succeeded (status "solved").
    #[getter]
    fn success(&self) -> bool {
        self.file.status == "solved"
    }

    /// The outcome in words, with a hint on what to try when the solve failed.
    #[getter]
    fn message(&self) -> &str {
        &self.file.message
    }

    #[getter]
    fn formulation(&self) -> &str {
        &self.file.formulation
    }

    #[getter]
    fn discretization(&self) -> &str {
        &self.file.discretization
    }

    #[getter]
    fn intervals(&self) -> usize {
        self.file.intervals
    }

    #[getter]
    fn control_points(&self) -> Option<usize> {
        self.file.control_points
    }

    /// Final time T, s.
    #[getter]
    fn final_time(&self) -> f64 {
        self.file.final_time
    }

    /// Objective value (units of its terms).
    #[getter]
    fn objective(&self) -> f64 {
        self.file.objective
    }

    /// The terms of the objective: dicts with name, weight and (unweighted) value.
    #[getter]
    fn objective_terms<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.dicts(py, &self.file.objective_terms)
    }

    /// Solver iterations, of all stages of a continuation.
    #[getter]
    fn iterations(&self) -> usize {
        self.file.iterations
    }

    /// Wall-clock time of the solver, of all stages, s.
    #[getter]
    fn solve_seconds(&self) -> f64 {
        self.file.solve_seconds
    }

    /// The stages of a coarse-to-fine continuation (dicts: intervals, obstacles,
    /// from_previous, status, iterations, solve_seconds); empty for a single solve.
    #[getter]
    fn stages<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.dicts(py, &self.file.stages)
    }

    /// Sizes of the NLP: {"variables", "constraints", "jacobian_nonzeros",
    /// "jacobian_dense_nonzeros"}.
    #[getter]
    fn sizes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("variables", self.file.variables)?;
        d.set_item("constraints", self.file.constraints)?;
        d.set_item("jacobian_nonzeros", self.file.jacobian_nonzeros)?;
        d.set_item("jacobian_dense_nonzeros", self.file.jacobian_dense_nonzeros)?;
        Ok(d)
    }

    /// Largest constraint violation at the solution.
    #[getter]
    fn constraint_violation(&self) -> f64 {
        self.file.constraint_violation
    }

    /// The task's file name, as the result file records it.
    #[getter]
    fn task(&self) -> &str {
        &self.file.task
    }

    /// The model the motion was predicted for.
    #[getter]
    fn model(&self) -> PyModel {
        PyModel::new(Arc::clone(&self.model))
    }

    #[getter]
    fn joint_names<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(py, &self.file.trajectory.joint_names)
    }

    /// Sample times, s: (samples,).
    #[getter]
    fn time<'py>(&self, py: Python<'py>) -> Bound<'py, PyArrayDyn<f64>> {
        let t = &self.file.trajectory.time;
        array(py, t.clone(), &[t.len()])
    }

    /// Joint positions: (samples, dof), rad (m for prismatic joints).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.traj(py, "q", &self.file.trajectory.q)
    }

    /// Joint velocities: (samples, dof).
    #[getter]
    fn qd<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.traj(py, "qd", &self.file.trajectory.qd)
    }

    /// Joint accelerations: (samples, dof).
    #[getter]
    fn qdd<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.traj(py, "qdd", &self.file.trajectory.qdd)
    }

    /// Joint torques: (samples, dof), N m (N for prismatic joints).
    #[getter]
    fn tau<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        self.traj(py, "tau", &self.file.trajectory.tau)
    }

    /// Ground reaction forces at the contact points: (samples, points, 3), N, world x, y,
    /// z, the points in the task's order (`contact_points`); None without contacts.
    #[getter]
    fn ground_reaction_forces<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<Option<Bound<'py, PyArrayDyn<f64>>>> {
        let tr = &self.file.trajectory;
        if tr.contact_points.is_empty() {
            return Ok(None);
        }
        let flat: Vec<f64> = tr.forces.iter().flatten().copied().collect();
        Ok(Some(array(
            py,
            flat,
            &[tr.forces.len(), tr.contact_points.len(), 3],
        )))
    }

    /// The contact points of `ground_reaction_forces`, in its order.
    #[getter]
    fn contact_points(&self) -> Vec<String> {
        self.file.trajectory.contact_points.clone()
    }

    /// The task's contacts (feet), in the order of `contact_forces`.
    #[getter]
    fn contact_names(&self) -> Vec<String> {
        (self.file.trajectory.contacts.iter())
            .map(|c| c.name.clone())
            .collect()
    }

    /// Ground reaction force of each contact (the sum over its points): (samples,
    /// contacts, 3), N, world x, y, z; None without contacts.
    #[getter]
    fn contact_forces<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArrayDyn<f64>>> {
        let tr = &self.file.trajectory;
        per_sample(py, &tr.contact_forces, &[tr.contacts.len(), 3])
    }

    /// Each contact's centre of pressure on the ground: (samples, contacts, 2), m, world
    /// x, y; NaN where the contact carries at most 1e-3 of the body weight; None
    /// without contacts.
    #[getter]
    fn contact_centers_of_pressure<'py>(
        &self,
        py: Python<'py>,
    ) -> Option<Bound<'py, PyArrayDyn<f64>>> {
        let tr = &self.file.trajectory;
        per_sample(
            py,
            &nan_for_none(&tr.contact_centers_of_pressure),
            &[tr.contacts.len(), 2],
        )
    }

    /// The centre of pressure of all contacts: (samples, 2), m, world x, y; NaN where
    /// undefined; None without contacts.
    #[getter]
    fn center_of_pressure<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArrayDyn<f64>>> {
        per_sample(
            py,
            &nan_for_none(&self.file.trajectory.center_of_pressure),
            &[2],
        )
    }

    /// The whole-body centre of mass: (samples, 3), m; None for a massless model.
    #[getter]
    fn center_of_mass<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArrayDyn<f64>>> {
        per_sample(py, &self.file.trajectory.center_of_mass, &[3])
    }

    /// Its velocity: (samples, 3), m/s; None for a massless model.
    #[getter]
    fn center_of_mass_velocity<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArrayDyn<f64>>> {
        per_sample(py, &self.file.trajectory.center_of_mass_velocity, &[3])
    }

    /// The net moment about L5/S1 along the axes of `l5_s1_joints`: (samples, 3),
    /// N m; None for models without lumbar joints.
    #[getter]
    fn l5_s1_moment<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArrayDyn<f64>>> {
        let tr = &self.file.trajectory;
        per_sample(py, &tr.l5_s1_moment, &[tr.l5_s1_joints.len()])
    }

    /// The joints of `l5_s1_moment`, in its order.
    #[getter]
    fn l5_s1_joints(&self) -> Vec<String> {
        self.file.trajectory.l5_s1_joints.clone()
    }
}

/// Rows of one sample each as an array of shape (samples, *shape); None when empty.
fn per_sample<'py>(
    py: Python<'py>,
    rows: &[Vec<f64>],
    shape: &[usize],
) -> Option<Bound<'py, PyArrayDyn<f64>>> {
    if rows.is_empty() {
        return None;
    }
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    let mut dims = vec![rows.len()];
    dims.extend_from_slice(shape);
    Some(array(py, flat, &dims))
}

fn nan_for_none(rows: &[Vec<Option<f64>>]) -> Vec<Vec<f64>> {
    (rows.iter())
        .map(|r| r.iter().map(|v| v.unwrap_or(f64::NAN)).collect())
        .collect()
}
