//! The result file of a solve, and the motion of a result file as the start of another
//! solve.

use crate::balance::add_balance;
use crate::result::{
    ContactInfo, Multipliers, ObjectiveTermValue, ResultFile, StageResult, Trajectory, RESULT_FILE,
};
use crate::ReportError;
use motus_model::file::model_to_spec;
use motus_ocp::task::Task;
use motus_ocp::{Outcome, Samples};
use std::path::Path;

/// The one-line account of a solve: its iterations and stages, or why it failed.
pub fn outcome_message(outcome: &Outcome) -> String {
    let status = outcome.solution.status;
    if !status.is_success() {
        return format!(
            "the solve did not succeed ({}): {}",
            status.as_str(),
            status.hint()
        );
    }
    let stages = if outcome.stages.is_empty() {
        String::new()
    } else {
        let each: Vec<String> = outcome
            .stages
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let without = if s.obstacles {
                    ""
                } else {
                    " without obstacles"
                };
                let cold = if i > 0 && !s.from_previous {
                    " from the guess"
                } else {
                    ""
                };
                format!("N = {}{without}{cold}: {}", s.intervals, s.iterations)
            })
            .collect();
        format!(" ({})", each.join(", "))
    };
    format!(
        "solved in {} iterations{stages}",
        outcome.total_iterations()
    )
}

/// The result file of `task` (named `task_name`, its file path) solved to `outcome`.
pub fn result_file(task_name: &str, task: &Task, outcome: &Outcome) -> ResultFile {
    let o = outcome;
    let model = &task.problem.model;
    let mut result = ResultFile {
        status: o.solution.status.as_str().to_string(),
        message: outcome_message(o),
        formulation: task.method.formulation().as_str().to_string(),
        discretization: task.method.discretization_name().to_string(),
        intervals: task.method.intervals(),
        control_points: task.method.control_points(),
        final_time: o.final_time,
        objective: o.solution.objective,
        iterations: o.total_iterations(),
        solve_seconds: o.total_seconds(),
        stages: o
            .stages
            .iter()
            .map(|s| StageResult {
                intervals: s.intervals,
                obstacles: s.obstacles,
                from_previous: s.from_previous,
                status: s.status.as_str().to_string(),
                iterations: s.iterations,
                solve_seconds: s.solve_seconds,
            })
            .collect(),
        variables: o.variables,
        constraints: o.constraints,
        jacobian_nonzeros: o.jacobian_nonzeros,
        jacobian_dense_nonzeros: o.variables * o.constraints,
        constraint_violation: o.solution.constraint_violation,
        objective_terms: o
            .objective_terms
            .iter()
            .map(|(name, weight, value)| ObjectiveTermValue {
                name: name.clone(),
                weight: *weight,
                value: *value,
            })
            .collect(),
        task: task_name.to_string(),
        trajectory_csv_checksum: None,
        model: model_to_spec(model),
        trajectory: Trajectory {
            joint_names: model.joints.iter().map(|j| j.name.clone()).collect(),
            time: o.trajectory.time.clone(),
            q: o.trajectory.q.clone(),
            qd: o.trajectory.qd.clone(),
            qdd: o.trajectory.qdd.clone(),
            tau: o.trajectory.tau.clone(),
            contact_points: (task.problem.contacts.iter())
                .flat_map(|c| c.points.iter().map(|&p| model.points[p].name.clone()))
                .collect(),
            forces: o.trajectory.forces.clone(),
            contacts: (task.problem.contacts.iter())
                .map(|c| ContactInfo {
                    name: c.name.clone(),
                    points: c
                        .points
                        .iter()
                        .map(|&p| model.points[p].name.clone())
                        .collect(),
                    phases: c.phases.iter().map(|&(a, b)| [a, b]).collect(),
                    friction: c.friction,
                })
                .collect(),
            ground_height: (!task.problem.contacts.is_empty())
                .then_some(task.problem.ground.height),
            ..Default::default()
        },
        ergonomics: None,
        accuracy: o.accuracy.clone(),
        multipliers: Multipliers::of(&o.solution),
    };
    // The trajectory is the model's own, so the balance quantities always compute; a
    // failed solve's non-finite samples give non-finite values, as its motion has.
    let computed = add_balance(&mut result.trajectory, model, &task.problem.loads);
    debug_assert!(computed.is_ok(), "{computed:?}");
    // Cannot fail: the trajectory is the model's and the lifting table was checked
    // with the task (`ergonomics::check_lifting`).
    result.ergonomics = crate::ergonomics::ergonomics(
        &result,
        model,
        &task.problem.loads,
        task.spec.lifting.as_ref(),
        Path::new(task_name),
    )
    .ok();
    result
}

impl ResultFile {
    /// The result's multipliers as a warm start for `task`, when it was solved with the
    /// same formulation, discretization and mesh for a model with the same joints (the
    /// NLP then has the same variables and rows in the same order; the solver checks
    /// the counts again).
    pub fn warm_start_for(&self, task: &Task) -> Option<motus_solve::WarmStart> {
        let m = &task.method;
        let joints = task.problem.model.joints.iter().map(|j| j.name.as_str());
        let same = self.formulation == m.formulation().as_str()
            && self.discretization == m.discretization_name()
            && self.intervals == m.intervals()
            && self.control_points == m.control_points()
            && self
                .trajectory
                .joint_names
                .iter()
                .map(String::as_str)
                .eq(joints);
        same.then(|| self.multipliers.as_ref().map(Multipliers::warm_start))
            .flatten()
    }

    /// The motion of the result as the start of a solve of `model`, checked like any
    /// result (its own model must be valid), with a note when the result was solved for
    /// another model than `model` (its motion is then used joint by joint, in order).
    pub fn guess_for(
        &self,
        dir: &Path,
        model: &motus_model::Model,
    ) -> Result<(Samples, Option<String>), ReportError> {
        let file = dir.join(RESULT_FILE);
        let own = self.build_model(&file)?;
        let own_names: Vec<&str> = own.joints.iter().map(|j| j.name.as_str()).collect();
        if self.trajectory.joint_names != own_names {
            return Err(ReportError::invalid(
                &file,
                "`trajectory.joint_names` are not the joints of the result's model, in order",
            ));
        }
        let samples = self.start_samples(dir, model.dof())?;
        let names: Vec<&str> = model.joints.iter().map(|j| j.name.as_str()).collect();
        let note = if own_names != names {
            Some(format!(
                "{} was solved for model `{}` with joints {}, not for the task's model `{}` \
                 with joints {}; its motion is used joint by joint, in order",
                file.display(),
                own.name,
                own_names.join(", "),
                model.name,
                names.join(", ")
            ))
        } else if self.model != model_to_spec(model) {
            Some(format!(
                "{} was solved for a model `{}` with the same joints as the task's but other \
                 parameters (lengths, masses or limits); its motion is used as it is",
                file.display(),
                own.name
            ))
        } else {
            None
        };
        Ok((samples, note))
    }

    /// The motion of the result as the start of a solve of a model with `dof` joints
    /// (any method and mesh); `dir` is the result directory, for errors.
    pub fn start_samples(&self, dir: &Path, dof: usize) -> Result<Samples, ReportError> {
        let file = dir.join(RESULT_FILE);
        let traj = &self.trajectory;
        if traj.joint_names.len() != dof {
            return Err(ReportError::invalid(
                &file,
                format!(
                    "the result has {} joints but the task's model has {dof}",
                    traj.joint_names.len()
                ),
            ));
        }
        let t = self.final_time;
        if !(t.is_finite() && t > 0.0) {
            return Err(ReportError::invalid(
                &file,
                format!("`final_time` is {t}; a guess needs a positive final time"),
            ));
        }
        let samples = Samples {
            time: traj.time.clone(),
            q: traj.q.clone(),
            qd: traj.qd.clone(),
            qdd: traj.qdd.clone(),
            tau: traj.tau.clone(),
            forces: traj.forces.clone(),
        };
        samples
            .check(dof)
            .map_err(|m| ReportError::invalid(&file, m))?;
        Ok(samples)
    }
}
