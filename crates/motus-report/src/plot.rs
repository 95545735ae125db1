//! Figures of a result as SVG and PNG, like Figures 4-10 of Wang et al. (2005):
//!
//! * `joint_angles`, `joint_velocities`, `joint_torques`: one subplot per joint against
//!   time, in a grid for many joints, with the finite limits as dashed red lines;
//! * `motion`: stick-figure snapshots fading from light (start) to dark (end), links
//!   drawn from each parent frame origin (the world origin for the base) to the child
//!   frame origin, points of interest marked with their paths. Planar models (joint
//!   axes parallel to world z) get one x-y view, others front (y-z), side (x-z) and top
//!   (x-y) orthographic views at one common scale;
//! * with ground contacts, `ground_reaction_forces` and `center_of_pressure` ([`ground`]).
//!
//! Text is drawn with DejaVu Sans embedded in the program (crate `dejavu`), so no
//! system font is needed. DejaVu fonts are under the Bitstream Vera licence (DejaVu
//! changes in the public domain): free to use and redistribute, with its copyright
//! notice kept in copies of the font software.

use crate::files::write_atomically;
use crate::kinematics::{is_planar, joint_columns, sample_poses, Pose};
use crate::result::ResultFile;
use crate::ReportError;
use motus_model::spatial::V3;
use motus_model::{JointKind, Model};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

mod ground;

const FONT: &str = "sans-serif";
const LINE: RGBColor = RGBColor(31, 90, 170);
const LIMIT: RGBColor = RGBColor(200, 40, 40);
const POINT: RGBColor = RGBColor(230, 120, 20);

/// Writes the figures into `out_dir` (created if needed) and returns the files written:
/// `joint_angles`, `joint_velocities`, `joint_torques` and `motion`, and with contacts
/// `ground_reaction_forces` and `center_of_pressure`, each `.svg` and `.png`.
pub fn plot_result(
    result: &ResultFile,
    model: &Model,
    out_dir: impl AsRef<Path>,
) -> Result<Vec<PathBuf>, ReportError> {
    let dir = out_dir.as_ref();
    let traj = &result.trajectory;
    traj.validate().map_err(|m| ReportError::invalid(dir, m))?;
    let cols = joint_columns(traj, model).map_err(|m| ReportError::invalid(dir, m))?;
    if traj.is_empty() {
        return Err(ReportError::invalid(
            dir,
            "the trajectory has no samples to plot",
        ));
    }
    register_font().map_err(|m| ReportError::Plot {
        file: dir.display().to_string(),
        message: m,
    })?;
    std::fs::create_dir_all(dir)
        .map_err(|e| ReportError::io(dir, "create the output directory", &e))?;

    let subtitle = format!(
        "{} / {} · task {}",
        result.formulation, result.discretization, result.task
    );
    let mut written = Vec::new();
    let kinds: [(&str, &str, &Vec<Vec<f64>>); 3] = [
        ("joint_angles", "Joint angles", &traj.q),
        ("joint_velocities", "Joint velocities", &traj.qd),
        ("joint_torques", "Joint torques", &traj.tau),
    ];
    for (stem, title, rows) in kinds {
        let panels = model
            .joints
            .iter()
            .enumerate()
            .map(|(j, joint)| {
                let revolute = joint.kind == JointKind::Revolute;
                let (unit, limits) = match stem {
                    "joint_angles" => (
                        if revolute { "rad" } else { "m" },
                        vec![joint.q_lower, joint.q_upper],
                    ),
                    "joint_velocities" => (
                        if revolute { "rad/s" } else { "m/s" },
                        vec![-joint.velocity_limit, joint.velocity_limit],
                    ),
                    _ => (
                        if revolute { "N m" } else { "N" },
                        vec![joint.tau_lower, joint.tau_upper],
                    ),
                };
                let points = traj
                    .time
                    .iter()
                    .zip(rows)
                    .map(|(&t, row)| (t, row[cols[j]]))
                    .collect();
                Panel {
                    title: joint.name.clone(),
                    unit,
                    points,
                    limits: limits.into_iter().filter(|l| l.is_finite()).collect(),
                }
            })
            .collect();
        let fig = JointGrid {
            title: format!("{title} — {}", model.name),
            subtitle: subtitle.clone(),
            panels,
        };
        written.extend(save(&fig, dir, stem)?);
    }

    let poses = sample_poses(model, traj, &cols);
    let fig = MotionFigure::new(
        model,
        &poses,
        is_planar(model),
        [format!("Motion — {}", model.name), subtitle.clone()],
        traj.time[traj.len() - 1],
    );
    written.extend(save(&fig, dir, "motion")?);
    written.extend(ground::plot_ground(traj, model, &subtitle, dir)?);
    Ok(written)
}

/// Registers the embedded font as plotters' `sans-serif` family (once per process), for
/// every figure drawn with plotters.
pub fn register_font() -> Result<(), String> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
            && plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold()).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err("the embedded DejaVu Sans font cannot be loaded".to_string())
    }
}

type DrawResult<E> = Result<(), DrawingAreaErrorKind<E>>;

/// A figure that can be drawn on any backend.
pub(crate) trait Figure {
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB::ErrorType>;
}

fn plot_err(path: &Path, e: String) -> ReportError {
    ReportError::Plot {
        file: path.display().to_string(),
        message: e,
    }
}

/// Draws `fig` as an SVG file at `svg_path`.
pub(crate) fn write_svg<F: Figure>(fig: &F, svg_path: &Path) -> Result<(), ReportError> {
    register_font().map_err(|m| plot_err(svg_path, m))?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, fig.size()).into_drawing_area();
        fig.draw(&root)
            .and_then(|_| root.present())
            .map_err(|e| plot_err(svg_path, e.to_string()))?;
    }
    write_atomically(svg_path, svg.as_bytes())
}

/// Draws `fig` to `dir/stem.svg` and `dir/stem.png`.
fn save<F: Figure>(fig: &F, dir: &Path, stem: &str) -> Result<Vec<PathBuf>, ReportError> {
    let (w, h) = fig.size();
    let svg_path = dir.join(format!("{stem}.svg"));
    write_svg(fig, &svg_path)?;

    let png_path = dir.join(format!("{stem}.png"));
    let mut pixels = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        fig.draw(&root)
            .and_then(|_| root.present())
            .map_err(|e| plot_err(&png_path, e.to_string()))?;
    }
    let mut png_bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png_bytes, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc
            .write_header()
            .map_err(|e| plot_err(&png_path, e.to_string()))?;
        writer
            .write_image_data(&pixels)
            .map_err(|e| plot_err(&png_path, e.to_string()))?;
    }
    write_atomically(&png_path, &png_bytes)?;
    Ok(vec![svg_path, png_path])
}

/// One joint's curve against time.
pub(crate) struct Panel {
    pub title: String,
    pub unit: &'static str,
    pub points: Vec<(f64, f64)>,
    /// Finite limits, drawn dashed.
    pub limits: Vec<f64>,
}

pub(crate) struct JointGrid {
    pub title: String,
    pub subtitle: String,
    pub panels: Vec<Panel>,
}

/// A [`JointGrid`] with a second curve in every panel (a measured motion), in orange.
pub(crate) struct OverlaidGrid {
    pub grid: JointGrid,
    /// One curve per panel, in the panels' order.
    pub overlays: Vec<Vec<(f64, f64)>>,
}

impl Figure for OverlaidGrid {
    fn size(&self) -> (u32, u32) {
        self.grid.size()
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB::ErrorType> {
        self.grid.draw_with(root, &self.overlays)
    }
}

/// `s` shortened with an ellipsis to fit about `width` pixels at `font` pixels.
fn fit(s: &str, width: u32, font: u32) -> String {
    let max = (width.saturating_sub(24) as f64 / (0.6 * font as f64)).max(8.0) as usize;
    if s.chars().count() <= max {
        s.to_string()
    } else {
        let mut out: String = s.chars().take(max - 1).collect();
        out.push('…');
        out
    }
}

/// Draws a bold title line and smaller lines below it, left-aligned.
fn draw_header<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    lines: &[&str],
) -> DrawResult<DB::ErrorType> {
    let width = area.dim_in_pixel().0;
    for (i, line) in lines.iter().enumerate() {
        let (size, y) = if i == 0 {
            (18, 8)
        } else {
            (13, 14 + 18 * i as i32)
        };
        let style = if i == 0 {
            FontStyle::Bold
        } else {
            FontStyle::Normal
        };
        let font = (FONT, size).into_font().style(style);
        area.draw(&Text::new(fit(line, width, size as u32), (12, y), font))?;
    }
    Ok(())
}

impl JointGrid {
    fn grid(&self) -> (usize, usize) {
        let n = self.panels.len().max(1);
        let cols = if n <= 3 {
            1
        } else {
            (n as f64).sqrt().ceil() as usize
        };
        (cols, n.div_ceil(cols))
    }
}

/// A range that contains `values` with a small margin and is never empty.
fn padded_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 1e-12 * (lo.abs() + hi.abs()).max(1e-300) {
        0.06 * span
    } else {
        0.1 * lo.abs().max(1.0)
    };
    (lo - pad, hi + pad)
}

impl Figure for JointGrid {
    fn size(&self) -> (u32, u32) {
        let (cols, rows) = self.grid();
        let (cw, ch) = if cols == 1 { (900, 280) } else { (380, 250) };
        (cw * cols as u32, 50 + ch * rows as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB::ErrorType> {
        self.draw_with(root, &[])
    }
}

impl JointGrid {
    /// Draws the grid with `overlays[k]` (when there is one) as a second curve in panel k.
    fn draw_with<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        overlays: &[Vec<(f64, f64)>],
    ) -> DrawResult<DB::ErrorType> {
        root.fill(&WHITE)?;
        let (title, body) = root.split_vertically(50);
        draw_header(&title, &[&self.title, &self.subtitle])?;
        let (cols, rows) = self.grid();
        let cells = body.split_evenly((rows, cols));
        for (k, (panel, area)) in self.panels.iter().zip(cells.iter()).enumerate() {
            let overlay = overlays.get(k).map_or(&[][..], Vec::as_slice);
            let (t0, t1) = padded_time(&panel.points);
            let (y0, y1) = padded_range(
                panel
                    .points
                    .iter()
                    .chain(overlay)
                    .map(|p| p.1)
                    .chain(panel.limits.iter().copied()),
            );
            let mut chart = ChartBuilder::on(area)
                .caption(format!("{} ({})", panel.title, panel.unit), (FONT, 16))
                .margin(8)
                .x_label_area_size(34)
                .y_label_area_size(58)
                .build_cartesian_2d(t0..t1, y0..y1)?;
            chart
                .configure_mesh()
                .x_desc("t (s)")
                .x_labels(6)
                .y_labels(6)
                .label_style((FONT, 12))
                .axis_desc_style((FONT, 13))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()?;
            for &l in &panel.limits {
                chart.draw_series(DashedLineSeries::new(
                    vec![(t0, l), (t1, l)],
                    7,
                    5,
                    LIMIT.stroke_width(1),
                ))?;
            }
            for run in finite_runs(overlay) {
                chart.draw_series(LineSeries::new(run.iter().copied(), POINT.stroke_width(2)))?;
            }
            for run in finite_runs(&panel.points) {
                chart.draw_series(LineSeries::new(run.iter().copied(), LINE.stroke_width(2)))?;
            }
        }
        Ok(())
    }
}

fn padded_time(points: &[(f64, f64)]) -> (f64, f64) {
    let t0 = points.first().map_or(0.0, |p| p.0);
    let t1 = points.last().map_or(1.0, |p| p.0);
    if t1 > t0 {
        (t0, t1)
    } else {
        (t0 - 0.5, t0 + 0.5)
    }
}

/// The maximal runs of consecutive points with finite coordinates.
fn finite_runs(points: &[(f64, f64)]) -> Vec<&[(f64, f64)]> {
    points
        .split(|p| !(p.0.is_finite() && p.1.is_finite()))
        .filter(|r| !r.is_empty())
        .collect()
}

/// An orthographic view: which world axes go right and up.
struct View {
    name: &'static str,
    h: usize,
    v: usize,
}

const AXES: [&str; 3] = ["x", "y", "z"];

/// World positions of frame origins or points.
type Positions = Vec<V3<f64>>;

struct MotionFigure {
    title: [String; 2],
    views: Vec<View>,
    /// Links as (parent node, child node); node 0 is the world origin, node j + 1 frame j.
    links: Vec<(usize, usize)>,
    /// Per snapshot: node positions and point positions.
    snapshots: Vec<(Positions, Positions)>,
    /// Per point: its path over every sample.
    paths: Vec<Positions>,
    point_names: Vec<String>,
    center: V3<f64>,
    half: f64,
    final_time: f64,
}

impl MotionFigure {
    fn new(
        model: &Model,
        poses: &[Pose],
        planar: bool,
        title: [String; 2],
        final_time: f64,
    ) -> Self {
        let views = if planar {
            vec![View {
                name: "x-y plane",
                h: 0,
                v: 1,
            }]
        } else {
            vec![
                View {
                    name: "Front view (y-z)",
                    h: 1,
                    v: 2,
                },
                View {
                    name: "Side view (x-z)",
                    h: 0,
                    v: 2,
                },
                View {
                    name: "Top view (x-y)",
                    h: 0,
                    v: 1,
                },
            ]
        };
        let links = model
            .joints
            .iter()
            .enumerate()
            .map(|(j, joint)| (joint.parent.map_or(0, |p| p + 1), j + 1))
            .collect();
        let count = poses.len().min(10);
        let snapshots = (0..count)
            .map(|i| {
                let k = if count > 1 {
                    (i * (poses.len() - 1) + (count - 1) / 2) / (count - 1)
                } else {
                    0
                };
                let k = if i + 1 == count { poses.len() - 1 } else { k };
                let mut nodes = vec![V3::zero()];
                nodes.extend(poses[k].origins.iter().copied());
                (nodes, poses[k].points.clone())
            })
            .collect();
        let paths = (0..model.points.len())
            .map(|p| poses.iter().map(|pose| pose.points[p]).collect())
            .collect();
        let mut lo = [0.0f64; 3];
        let mut hi = [0.0f64; 3];
        for pose in poses {
            for v in pose
                .origins
                .iter()
                .chain(&pose.points)
                .filter(|v| v.is_finite())
            {
                for a in 0..3 {
                    lo[a] = lo[a].min(v.0[a]);
                    hi[a] = hi[a].max(v.0[a]);
                }
            }
        }
        let center = V3([0, 1, 2].map(|a| 0.5 * (lo[a] + hi[a])));
        let used: Vec<usize> = views.iter().flat_map(|v| [v.h, v.v]).collect();
        let half = used
            .iter()
            .map(|&a| 0.5 * (hi[a] - lo[a]))
            .fold(0.0, f64::max)
            .max(1e-3)
            * 1.12;
        Self {
            title,
            views,
            links,
            snapshots,
            paths,
            point_names: model.points.iter().map(|p| p.name.clone()).collect(),
            center,
            half,
            final_time,
        }
    }

    /// Snapshot colour: light grey-blue at the start to dark blue at the end.
    fn shade(&self, i: usize) -> RGBColor {
        let s = if self.snapshots.len() > 1 {
            i as f64 / (self.snapshots.len() - 1) as f64
        } else {
            1.0
        };
        let mix = |a: f64, b: f64| (a + (b - a) * s).round() as u8;
        RGBColor(mix(200.0, 10.0), mix(210.0, 30.0), mix(228.0, 100.0))
    }
}

impl Figure for MotionFigure {
    fn size(&self) -> (u32, u32) {
        let panel = if self.views.len() == 1 { 760 } else { 560 };
        (panel * self.views.len() as u32, panel + 70)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB::ErrorType> {
        root.fill(&WHITE)?;
        let (title, body) = root.split_vertically(70);
        let legend = format!(
            "{} snapshots, t = 0 (light) to {:.4} s (dark); ● points of interest",
            self.snapshots.len(),
            self.final_time
        );
        draw_header(&title, &[&self.title[0], &self.title[1], &legend])?;
        let panels = body.split_evenly((1, self.views.len()));
        let (margin, xl, yl) = (12u32, 40u32, 60u32);
        for (view, area) in self.views.iter().zip(panels.iter()) {
            let (w, h) = area.dim_in_pixel();
            let caption = 28u32;
            let pw = w.saturating_sub(2 * margin + yl).max(10) as f64;
            let ph = h.saturating_sub(2 * margin + xl + caption).max(10) as f64;
            let scale = (pw / (2.0 * self.half)).min(ph / (2.0 * self.half));
            let (ch, cv) = (self.center.0[view.h], self.center.0[view.v]);
            let (hh, hv) = (0.5 * pw / scale, 0.5 * ph / scale);
            let mut chart = ChartBuilder::on(area)
                .caption(view.name, (FONT, 17))
                .margin(margin)
                .x_label_area_size(xl)
                .y_label_area_size(yl)
                .build_cartesian_2d((ch - hh)..(ch + hh), (cv - hv)..(cv + hv))?;
            chart
                .configure_mesh()
                .x_desc(format!("{} (m)", AXES[view.h]))
                .y_desc(format!("{} (m)", AXES[view.v]))
                .label_style((FONT, 12))
                .axis_desc_style((FONT, 13))
                .light_line_style(RGBColor(238, 238, 238))
                .draw()?;
            let at = |p: &V3<f64>| (p.0[view.h], p.0[view.v]);
            for path in &self.paths {
                let pts: Vec<(f64, f64)> = path.iter().filter(|p| p.is_finite()).map(at).collect();
                chart.draw_series(LineSeries::new(
                    pts,
                    RGBColor(250, 200, 150).stroke_width(1),
                ))?;
            }
            for (i, (nodes, points)) in self.snapshots.iter().enumerate() {
                let color = self.shade(i);
                for &(a, b) in &self.links {
                    if nodes[a].is_finite() && nodes[b].is_finite() {
                        chart.draw_series(LineSeries::new(
                            [at(&nodes[a]), at(&nodes[b])],
                            color.stroke_width(3),
                        ))?;
                    }
                }
                chart.draw_series(
                    nodes
                        .iter()
                        .skip(1)
                        .filter(|p| p.is_finite())
                        .map(|p| Circle::new(at(p), 3, color.filled())),
                )?;
                chart.draw_series(
                    points
                        .iter()
                        .filter(|p| p.is_finite())
                        .map(|p| Circle::new(at(p), 4, POINT.filled())),
                )?;
            }
            chart.draw_series(std::iter::once(Rectangle::new(
                [
                    (-0.025 * self.half, -0.025 * self.half),
                    (0.025 * self.half, 0.025 * self.half),
                ],
                BLACK.filled(),
            )))?;
            if let Some((_, points)) = self.snapshots.last() {
                for (p, name) in points
                    .iter()
                    .zip(&self.point_names)
                    .filter(|(p, _)| p.is_finite())
                {
                    chart.draw_series(std::iter::once(Text::new(
                        format!(" {name}"),
                        at(p),
                        (FONT, 13),
                    )))?;
                }
            }
        }
        Ok(())
    }
}
