//! Comparison tables of formulations and discretizations, like Tables 4 and 5 of
//! Wang et al. (2005), as Markdown (for reading) and CSV (for tools).

use crate::result::ResultFile;
use crate::{csv_field, fmt_f64};
use serde::{Deserialize, Serialize};

/// One solve in a comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComparisonRow {
    pub formulation: String,
    pub discretization: String,
    /// The NLP variables in words, e.g. `"T, q1, q2"`.
    pub variables_description: String,
    pub variables: usize,
    pub constraints: usize,
    /// Structural non-zeros of the constraint Jacobian.
    pub jacobian_nonzeros: usize,
    /// Entries of the dense constraint Jacobian.
    pub jacobian_dense_nonzeros: usize,
    pub iterations: usize,
    /// s
    pub final_time: f64,
    pub objective: f64,
    /// CPU (wall-clock) time of the solve, s.
    pub solve_seconds: f64,
    pub status: String,
}

impl ComparisonRow {
    /// The row of a result; `variables_description` names the NLP variables.
    pub fn from_result(result: &ResultFile, variables_description: impl Into<String>) -> Self {
        Self {
            formulation: result.formulation.clone(),
            discretization: result.discretization.clone(),
            variables_description: variables_description.into(),
            variables: result.variables,
            constraints: result.constraints,
            jacobian_nonzeros: result.jacobian_nonzeros,
            jacobian_dense_nonzeros: result.jacobian_dense_nonzeros,
            iterations: result.iterations,
            final_time: result.final_time,
            objective: result.objective,
            solve_seconds: result.solve_seconds,
            status: result.status.clone(),
        }
    }
}

const HEADER: [&str; 12] = [
    "Formulation",
    "Discretization",
    "Variables",
    "No. of variables",
    "No. of constraints",
    "Jacobian non-zeros (sparse)",
    "Jacobian non-zeros (dense)",
    "Iterations",
    "T (s)",
    "Objective",
    "CPU (s)",
    "Status",
];

/// A number with about `digits` significant digits, plain for moderate magnitudes.
fn significant(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".to_string();
    }
    let exp = x.abs().log10().floor() as i32;
    if !(-3..6).contains(&exp) {
        return format!("{:.*e}", digits.saturating_sub(1), x);
    }
    let decimals = (digits as i32 - 1 - exp).max(0) as usize;
    format!("{x:.decimals$}")
}

fn markdown_cell(s: &str) -> String {
    s.replace('|', "\\|").replace(['\n', '\r'], " ")
}

/// A Markdown table with the columns Formulation | Discretization | Variables | No. of
/// variables | No. of constraints | Jacobian non-zeros (sparse) | Jacobian non-zeros
/// (dense) | Iterations | T (s) | Objective | CPU (s) | Status, one line per row.
pub fn comparison_markdown(rows: &[ComparisonRow]) -> String {
    let mut out = format!("| {} |\n", HEADER.join(" | "));
    out.push('|');
    for (i, _) in HEADER.iter().enumerate() {
        out.push_str(if (3..11).contains(&i) {
            " ---: |"
        } else {
            " --- |"
        });
    }
    out.push('\n');
    for r in rows {
        let cells = [
            markdown_cell(&r.formulation),
            markdown_cell(&r.discretization),
            markdown_cell(&r.variables_description),
            r.variables.to_string(),
            r.constraints.to_string(),
            r.jacobian_nonzeros.to_string(),
            r.jacobian_dense_nonzeros.to_string(),
            r.iterations.to_string(),
            significant(r.final_time, 4),
            significant(r.objective, 6),
            format!("{:.3}", r.solve_seconds),
            markdown_cell(&r.status),
        ];
        out.push_str(&format!("| {} |\n", cells.join(" | ")));
    }
    out
}

/// The same table as CSV (RFC 4180), numbers at full precision.
pub fn comparison_csv(rows: &[ComparisonRow]) -> String {
    let mut out = HEADER.map(csv_field).join(",");
    out.push('\n');
    for r in rows {
        let cells = [
            csv_field(&r.formulation),
            csv_field(&r.discretization),
            csv_field(&r.variables_description),
            r.variables.to_string(),
            r.constraints.to_string(),
            r.jacobian_nonzeros.to_string(),
            r.jacobian_dense_nonzeros.to_string(),
            r.iterations.to_string(),
            fmt_f64(r.final_time),
            fmt_f64(r.objective),
            fmt_f64(r.solve_seconds),
            csv_field(&r.status),
        ];
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

/// What a pair's variables are, for the table's Variables column: T when the final
/// time is free, then the joint profiles' parameters (q, q and qd for Hermite, the
/// control points P_q for B-splines) and the torques (direct collocation, state
/// variable elimination).
pub fn variables_description(formulation: &str, discretization: &str, free_time: bool) -> String {
    let t = if free_time { "T, " } else { "" };
    let q = match discretization {
        "hermite" => "q, qd",
        "bspline" => "P_q",
        _ => "q",
    };
    match formulation {
        "sve" => format!("{t}tau"),
        "dc" => format!("{t}{q}, tau"),
        _ => format!("{t}{q}"),
    }
}

/// The summary `motus model` prints: name, size and mass, then a line per joint (type,
/// parent, link mass, limits, natural posture), the named points and the
/// self-collision pairs.
pub fn model_summary(model: &motus_model::Model) -> String {
    use std::fmt::Write as _;
    let n = model.dof();
    let mut out = String::new();
    let unactuated = model.joints.iter().filter(|j| !j.actuated).count();
    let _ = writeln!(
        out,
        "model {} ({} DOF, {} unactuated, {} links with mass, total mass {:.3} kg)",
        model.name,
        n,
        unactuated,
        model.links.iter().filter(|l| l.mass > 0.0).count(),
        model.total_mass()
    );
    if !model.description.is_empty() {
        let _ = writeln!(out, "{}", model.description);
    }
    let _ = writeln!(out, "gravity {:?} m/s^2", model.gravity);
    let _ = writeln!(
        out,
        "{:>3} {:<30} {:<9} {:<30} {:>8} {:>21} {:>9} {:>21} {:>8}",
        "#", "joint", "type", "parent", "mass", "q limits", "qd max", "tau limits", "q_N"
    );
    let pair = |a: f64, b: f64| {
        if a.is_finite() || b.is_finite() {
            format!("[{a:.3}, {b:.3}]")
        } else {
            "none".into()
        }
    };
    for (i, (j, l)) in model.joints.iter().zip(&model.links).enumerate() {
        let parent = j
            .parent
            .map_or("base".to_string(), |p| model.joints[p].name.clone());
        let kind = format!("{:?}", j.kind).to_lowercase();
        let vel = if j.velocity_limit.is_finite() {
            format!("{:.2}", j.velocity_limit)
        } else {
            "none".into()
        };
        let tau = if j.actuated {
            pair(j.tau_lower, j.tau_upper)
        } else {
            "unactuated".into()
        };
        let _ = writeln!(
            out,
            "{i:>3} {:<30} {:<9} {:<30} {:>8.3} {:>21} {:>9} {:>21} {:>8.3}",
            j.name,
            kind,
            parent,
            l.mass,
            pair(j.q_lower, j.q_upper),
            vel,
            tau,
            j.q_natural
        );
    }
    for p in &model.points {
        let _ = writeln!(
            out,
            "point {} on {} at {:?} m",
            p.name, model.joints[p.link].name, p.position
        );
    }
    if !model.self_collision.is_empty() {
        let _ = writeln!(out, "self-collision pairs: {}", model.self_collision.len());
    }
    out
}
