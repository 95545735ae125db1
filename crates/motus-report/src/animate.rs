//! A self-contained interactive animation: one HTML file with inline CSS and
//! JavaScript and no external resource, that opens offline in any browser.
//!
//! The page draws the stick figure (links from each parent frame origin to the child
//! frame origin, the world origin for the base; points of interest and their paths)
//! on a canvas with its own small 3-D renderer: orthographic or perspective
//! projection, mouse-drag rotation, wheel zoom, a ground grid, play/pause, a time
//! slider and a speed selector. A second canvas shows the torques of all joints with a
//! moving time cursor. The frame origins of every sample are computed here with motus
//! forward kinematics and embedded as JSON (rounded to 1 um and 1 uN m), so the page
//! computes no kinematics. With ground contacts the view draws the ground plane at its
//! height, the contact points, their force arrows (the longest half the scene's radius),
//! the centre of pressure and the centre of mass's ground projection. Once drawn, the page
//! sets `document.body.dataset.ready = "1"`.

use crate::files::write_atomically;
use crate::kinematics::{is_planar, joint_columns, reorder, sample_poses};
use crate::result::ResultFile;
use crate::ReportError;
use motus_model::spatial::V3;
use motus_model::{JointKind, Model};
use serde::Serialize;
use std::path::Path;

const TEMPLATE: &str = include_str!("animation.html");

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct PageData {
    title: String,
    info: String,
    joints: Vec<String>,
    tau_units: Vec<&'static str>,
    points: Vec<String>,
    /// (parent node, child node); node 0 is the world origin, node j + 1 frame j.
    links: Vec<[usize; 2]>,
    planar: bool,
    time: Vec<f64>,
    /// Per sample: x, y, z of node 0..=n, flattened; `null` where not finite.
    nodes: Vec<Vec<Option<f64>>>,
    /// Per sample: x, y, z of every point, flattened.
    point_pos: Vec<Vec<Option<f64>>>,
    /// Per sample: torque of every joint (model order).
    tau: Vec<Vec<Option<f64>>>,
    /// The ground and what acts there, with contacts.
    #[serde(skip_serializing_if = "Option::is_none")]
    ground: Option<GroundData>,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct GroundData {
    height: f64,
    points: Vec<String>,
    /// Per sample: x, y, z of every contact point, flattened.
    point_pos: Vec<Vec<Option<f64>>>,
    /// Per sample: the force on every contact point, N, flattened.
    forces: Vec<Vec<Option<f64>>>,
    /// Per sample: the combined centre of pressure (x, y), null where undefined.
    cop: Vec<Vec<Option<f64>>>,
    /// Per sample: the centre of mass (x, y, z).
    com: Vec<Vec<Option<f64>>>,
}

/// The ground data of a trajectory with contacts (and its balance arrays).
fn ground_data(
    traj: &crate::result::Trajectory,
    model: &Model,
) -> Result<Option<GroundData>, String> {
    if traj.contact_points.is_empty() {
        return Ok(None);
    }
    let positions = crate::balance::contact_point_positions(traj, model)?;
    let rounded = |rows: &[Vec<f64>]| -> Vec<Vec<Option<f64>>> {
        rows.iter()
            .map(|r| r.iter().copied().map(round).collect())
            .collect()
    };
    Ok(Some(GroundData {
        height: traj.ground_height.unwrap_or(0.0),
        points: traj.contact_points.clone(),
        point_pos: positions
            .iter()
            .map(|at| at.iter().flatten().copied().map(round).collect())
            .collect(),
        forces: rounded(&traj.forces),
        cop: (traj.center_of_pressure.iter())
            .map(|r| r.iter().map(|v| v.and_then(round)).collect())
            .collect(),
        com: rounded(&traj.center_of_mass),
    }))
}

fn round(x: f64) -> Option<f64> {
    x.is_finite().then(|| (x * 1e6).round() / 1e6)
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The HTML page for the result (see the [module documentation](self)).
pub fn animation_html(
    result: &ResultFile,
    model: &Model,
    file: &Path,
) -> Result<String, ReportError> {
    let traj = &result.trajectory;
    traj.validate().map_err(|m| ReportError::invalid(file, m))?;
    let cols = joint_columns(traj, model).map_err(|m| ReportError::invalid(file, m))?;
    if traj.is_empty() {
        return Err(ReportError::invalid(
            file,
            "the trajectory has no samples to animate",
        ));
    }
    let poses = sample_poses(model, traj, &cols);
    let flat = |vs: &mut dyn Iterator<Item = &V3<f64>>| -> Vec<Option<f64>> {
        vs.flat_map(|v| {
            let ok = v.is_finite();
            v.0.map(|x| if ok { round(x) } else { None })
        })
        .collect()
    };
    let title = format!(
        "{} — {} ({} / {})",
        model.name, result.task, result.formulation, result.discretization
    );
    let data = PageData {
        info: format!(
            "status: {} · T = {:.4} s · objective {} · {} samples · {} joints · {}",
            result.status,
            result.final_time,
            result.objective,
            traj.len(),
            model.dof(),
            result.message
        ),
        title: title.clone(),
        joints: model.joints.iter().map(|j| j.name.clone()).collect(),
        tau_units: model
            .joints
            .iter()
            .map(|j| {
                if j.kind == JointKind::Revolute {
                    "N m"
                } else {
                    "N"
                }
            })
            .collect(),
        points: model.points.iter().map(|p| p.name.clone()).collect(),
        links: model
            .joints
            .iter()
            .enumerate()
            .map(|(j, joint)| [joint.parent.map_or(0, |p| p + 1), j + 1])
            .collect(),
        planar: is_planar(model),
        time: traj.time.clone(),
        nodes: poses
            .iter()
            .map(|p| flat(&mut std::iter::once(&V3::zero()).chain(&p.origins)))
            .collect(),
        point_pos: poses.iter().map(|p| flat(&mut p.points.iter())).collect(),
        tau: traj
            .tau
            .iter()
            .map(|row| reorder(row, &cols).into_iter().map(round).collect())
            .collect(),
        ground: ground_data(traj, model).map_err(|m| ReportError::invalid(file, m))?,
    };
    let json = serde_json::to_string(&data)
        .map_err(|e| ReportError::invalid(file, format!("cannot serialize: {e}")))?;
    // Inside <script>, "</" could close the element; "<\/" is the same JSON string.
    let json = json.replace("</", "<\\/");
    let (head, tail) = TEMPLATE.split_once("{{DATA}}").unwrap_or((TEMPLATE, ""));
    let head = head.replacen("{{TITLE}}", &html_escape(&title), 1);
    Ok(format!("{head}{json}{tail}"))
}

/// Writes the animation page to `path`, atomically.
pub fn write_animation_html(
    result: &ResultFile,
    model: &Model,
    path: impl AsRef<Path>,
) -> Result<(), ReportError> {
    let path = path.as_ref();
    let html = animation_html(result, model, path)?;
    write_atomically(path, html.as_bytes())
}
