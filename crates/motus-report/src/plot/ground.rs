//! The figures of a result on the ground:
//!
//! * `ground_reaction_forces`: each contact's force (world x, y, z) against time, one
//!   panel per contact, and their sum with the body's weight dashed;
//! * `center_of_pressure`: a top view (x-y, one scale) of the support polygons (the
//!   convex hull of the contact points in touch, where each stance begins), the path of
//!   each contact's and the combined centre of pressure inside them, and the path of the
//!   centre of mass's ground projection.

use super::{draw_header, finite_runs, padded_range, padded_time, save, DrawResult, Figure, FONT};
use crate::balance::{contact_point_positions, in_touch, support_polygon};
use crate::result::Trajectory;
use crate::ReportError;
use motus_model::Model;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

const AXIS_COLOURS: [RGBColor; 3] = [
    RGBColor(200, 60, 40),
    RGBColor(40, 150, 60),
    RGBColor(31, 90, 170),
];
const CONTACT_COLOURS: [RGBColor; 6] = [
    RGBColor(31, 90, 170),
    RGBColor(200, 60, 40),
    RGBColor(40, 150, 60),
    RGBColor(150, 60, 170),
    RGBColor(230, 140, 20),
    RGBColor(20, 150, 160),
];
const COM_COLOUR: RGBColor = RGBColor(230, 120, 20);

/// Draws both figures into `dir` when the trajectory has contacts with their balance
/// arrays (`crate::balance::add_balance`); returns the files written (none otherwise).
pub(super) fn plot_ground(
    traj: &Trajectory,
    model: &Model,
    subtitle: &str,
    dir: &Path,
) -> Result<Vec<PathBuf>, ReportError> {
    if traj.contacts.is_empty() || traj.contact_forces.is_empty() {
        return Ok(Vec::new());
    }
    let mut written = Vec::new();
    let weight = model.total_mass() * norm(model.gravity);
    let mut panels: Vec<ForcePanel> = (traj.contacts.iter().enumerate())
        .map(|(c, contact)| ForcePanel {
            title: format!("{} (N)", contact.name),
            curves: (0..3)
                .map(|a| {
                    let points = (traj.time.iter().zip(&traj.contact_forces))
                        .map(|(&t, f)| (t, f[3 * c + a]))
                        .collect();
                    (
                        ["F_x", "F_y", "F_z"][a].to_string(),
                        AXIS_COLOURS[a],
                        points,
                    )
                })
                .collect(),
            reference: None,
        })
        .collect();
    if traj.contacts.len() > 1 {
        panels.push(ForcePanel {
            title: "all contacts (N)".into(),
            curves: (0..3)
                .map(|a| {
                    let points = (traj.time.iter().zip(&traj.contact_forces))
                        .map(|(&t, f)| (t, f.iter().skip(a).step_by(3).sum()))
                        .collect();
                    (
                        ["sum F_x", "sum F_y", "sum F_z"][a].to_string(),
                        AXIS_COLOURS[a],
                        points,
                    )
                })
                .collect(),
            reference: (weight > 0.0).then_some(("body weight", weight)),
        });
    }
    let fig = ForceFigure {
        title: format!("Ground reaction forces — {}", model.name),
        subtitle: subtitle.to_string(),
        panels,
    };
    written.extend(save(&fig, dir, "ground_reaction_forces")?);

    let positions =
        contact_point_positions(traj, model).map_err(|m| ReportError::invalid(dir, m))?;
    let fig = PressureFigure::new(traj, &positions, subtitle, &model.name);
    written.extend(save(&fig, dir, "center_of_pressure")?);
    Ok(written)
}

/// The series labels in a box at `position`.
fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    position: SeriesLabelPosition,
) -> DrawResult<DB::ErrorType> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .label_font((FONT, 12))
        .draw()
}

fn norm(v: [f64; 3]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// A labelled curve: (label, colour, (t, value) points).
type Curve = (String, RGBColor, Vec<(f64, f64)>);

struct ForcePanel {
    title: String,
    curves: Vec<Curve>,
    /// A dashed horizontal reference line (label, value).
    reference: Option<(&'static str, f64)>,
}

struct ForceFigure {
    title: String,
    subtitle: String,
    panels: Vec<ForcePanel>,
}

impl Figure for ForceFigure {
    fn size(&self) -> (u32, u32) {
        (900, 50 + 300 * self.panels.len() as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB::ErrorType> {
        root.fill(&WHITE)?;
        let (title, body) = root.split_vertically(50);
        draw_header(&title, &[&self.title, &self.subtitle])?;
        let cells = body.split_evenly((self.panels.len(), 1));
        for (panel, area) in self.panels.iter().zip(cells.iter()) {
            let all: Vec<(f64, f64)> = panel
                .curves
                .iter()
                .flat_map(|c| c.2.iter().copied())
                .collect();
            let (t0, t1) = padded_time(&panel.curves[0].2);
            let (y0, y1) = padded_range(
                all.iter()
                    .map(|p| p.1)
                    .chain(panel.reference.map(|r| r.1))
                    .chain([0.0]),
            );
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, (FONT, 16))
                .margin(8)
                .x_label_area_size(34)
                .y_label_area_size(64)
                .build_cartesian_2d(t0..t1, y0..y1)?;
            chart
                .configure_mesh()
                .x_desc("t (s)")
                .x_labels(8)
                .y_labels(6)
                .label_style((FONT, 12))
                .axis_desc_style((FONT, 13))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()?;
            if let Some((label, value)) = panel.reference {
                chart
                    .draw_series(DashedLineSeries::new(
                        vec![(t0, value), (t1, value)],
                        7,
                        5,
                        BLACK.stroke_width(1),
                    ))?
                    .label(label)
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK));
            }
            for (label, colour, points) in &panel.curves {
                let colour = *colour;
                for (k, run) in finite_runs(points).into_iter().enumerate() {
                    let series = chart.draw_series(LineSeries::new(
                        run.iter().copied(),
                        colour.stroke_width(2),
                    ))?;
                    if k == 0 {
                        series.label(label).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                        });
                    }
                }
            }
            draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
        Ok(())
    }
}

/// A path in the ground plane, with its label and colour.
struct PlanePath {
    label: String,
    colour: RGBColor,
    points: Vec<(f64, f64)>,
    dashed: bool,
}

struct PressureFigure {
    title: [String; 2],
    /// Distinct support polygons (x, y), counter-clockwise.
    polygons: Vec<Vec<(f64, f64)>>,
    /// Contact points in touch, over every stance.
    points: Vec<(f64, f64)>,
    paths: Vec<PlanePath>,
    center: (f64, f64),
    half: f64,
}

impl PressureFigure {
    fn new(traj: &Trajectory, positions: &[Vec<[f64; 3]>], subtitle: &str, model: &str) -> Self {
        // One polygon per stance, where it begins: the points are held during a phase
        // at the evaluation points, and the samples between them need not hold them.
        let mut polygons: Vec<Vec<(f64, f64)>> = Vec::new();
        let mut points = Vec::new();
        let mut offsets = vec![0];
        for c in &traj.contacts {
            offsets.push(offsets.last().unwrap() + c.points.len());
        }
        let mut stance: Option<Vec<usize>> = None;
        for (i, at) in positions.iter().enumerate() {
            let touching: Vec<usize> = (0..traj.contacts.len())
                .filter(|&c| in_touch(traj, c, i))
                .collect();
            if stance.as_ref() == Some(&touching) {
                continue;
            }
            let corners: Vec<[f64; 2]> = (touching.iter())
                .flat_map(|&c| (offsets[c]..offsets[c + 1]).map(|p| [at[p][0], at[p][1]]))
                .filter(|p| p.iter().all(|v| v.is_finite()))
                .collect();
            points.extend(corners.iter().map(|p| (p[0], p[1])));
            let hull = support_polygon(&corners);
            if !hull.is_empty() {
                polygons.push(hull.into_iter().map(|p| (p[0], p[1])).collect());
            }
            stance = Some(touching);
        }
        let xy = |rows: &[Vec<Option<f64>>], x: usize| -> Vec<(f64, f64)> {
            rows.iter()
                .map(|r| match (r[x], r[x + 1]) {
                    (Some(a), Some(b)) => (a, b),
                    _ => (f64::NAN, f64::NAN),
                })
                .collect()
        };
        let mut paths: Vec<PlanePath> = (traj.contacts.iter().enumerate())
            .filter(|_| traj.contacts.len() > 1)
            .map(|(c, contact)| PlanePath {
                label: format!("centre of pressure, {}", contact.name),
                colour: CONTACT_COLOURS[c % CONTACT_COLOURS.len()],
                points: xy(&traj.contact_centers_of_pressure, 2 * c),
                dashed: false,
            })
            .collect();
        paths.push(PlanePath {
            label: "centre of pressure".into(),
            colour: BLACK,
            points: xy(&traj.center_of_pressure, 0),
            dashed: false,
        });
        if !traj.center_of_mass.is_empty() {
            paths.push(PlanePath {
                label: "centre of mass (ground projection)".into(),
                colour: COM_COLOUR,
                points: traj.center_of_mass.iter().map(|c| (c[0], c[1])).collect(),
                dashed: true,
            });
        }
        let all = points
            .iter()
            .chain(paths.iter().flat_map(|p| p.points.iter()));
        let (x0, x1) = padded_range(all.clone().map(|p| p.0));
        let (y0, y1) = padded_range(all.map(|p| p.1));
        let half = (0.5 * (x1 - x0)).max(0.5 * (y1 - y0)) * 1.05;
        Self {
            title: [
                format!("Centre of pressure, top view — {model}"),
                subtitle.to_string(),
            ],
            polygons,
            points,
            paths,
            center: (0.5 * (x0 + x1), 0.5 * (y0 + y1)),
            half,
        }
    }
}

impl Figure for PressureFigure {
    fn size(&self) -> (u32, u32) {
        (760, 830)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB::ErrorType> {
        root.fill(&WHITE)?;
        let (title, body) = root.split_vertically(70);
        let legend =
            "grey: support polygon (hull of the contact points in touch); ● contact points";
        draw_header(&title, &[&self.title[0], &self.title[1], legend])?;
        let (cx, cy, h) = (self.center.0, self.center.1, self.half);
        let mut chart = ChartBuilder::on(&body)
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d((cx - h)..(cx + h), (cy - h)..(cy + h))?;
        let decimals = if h > 0.05 { 2 } else { 3 };
        let tick = |v: &f64| format!("{:.*}", decimals, if v.abs() < 1e-9 { 0.0 } else { *v });
        chart
            .configure_mesh()
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .x_desc("x (m, forward)")
            .y_desc("y (m, left)")
            .label_style((FONT, 12))
            .axis_desc_style((FONT, 13))
            .light_line_style(RGBColor(238, 238, 238))
            .draw()?;
        for polygon in &self.polygons {
            chart.draw_series(std::iter::once(Polygon::new(
                polygon.clone(),
                RGBColor(225, 225, 225).filled(),
            )))?;
            let mut outline = polygon.clone();
            outline.extend(polygon.first().copied());
            chart.draw_series(LineSeries::new(
                outline,
                RGBColor(150, 150, 150).stroke_width(1),
            ))?;
        }
        chart.draw_series(
            self.points
                .iter()
                .map(|&p| Circle::new(p, 4, RGBColor(110, 110, 110).filled())),
        )?;
        for path in &self.paths {
            let colour = path.colour;
            for (k, run) in finite_runs(&path.points).into_iter().enumerate() {
                let style = colour.stroke_width(2);
                let series = if path.dashed {
                    chart.draw_series(DashedLineSeries::new(run.iter().copied(), 6, 4, style))?
                } else {
                    chart.draw_series(LineSeries::new(run.iter().copied(), style))?
                };
                if k == 0 {
                    series.label(&path.label).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                    });
                }
            }
            // The start as an open circle, the end filled.
            let finite: Vec<&(f64, f64)> = path
                .points
                .iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .collect();
            if let (Some(&&first), Some(&&last)) = (finite.first(), finite.last()) {
                chart.draw_series([
                    Circle::new(first, 5, colour.stroke_width(2)),
                    Circle::new(last, 5, colour.filled()),
                ])?;
            }
        }
        draw_legend(&mut chart, SeriesLabelPosition::LowerLeft)?;
        Ok(())
    }
}
