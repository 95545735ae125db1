//! Zone differentiation (the Santos group's name for it): for each task and subject of
//! a grid sweep, reachability and effort at every grid point, as a table
//! (`zone/TASK-SUBJECT.csv`), a VTK volume (`.vtk`, legacy structured points, for
//! ParaView) and a picture (`.png`: one panel per height, reachable points coloured by
//! effort from light to dark, unreachable ones as grey crosses).
//!
//! Effort is the case's weighted `effort` objective term (the objective when the task
//! has none); a point counts as reachable when its case solved.

use super::run::CaseRecord;
use super::sweep::Sweep;
use crate::PopulationError;
use motus_report::write_atomically;
use plotters::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// One grid point's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct ZonePoint {
    pub point: [f64; 3],
    pub status: String,
    pub reachable: bool,
    pub effort: Option<f64>,
}

/// The zone of every (task, subject) of a grid sweep, from its records.
pub fn zones(sweep: &Sweep, records: &[CaseRecord]) -> Vec<(String, Vec<ZonePoint>)> {
    let Some(grid) = &sweep.grid else {
        return Vec::new();
    };
    let by_id: HashMap<&str, &CaseRecord> = records.iter().map(|r| (r.case.as_str(), r)).collect();
    let mut out = Vec::new();
    for (t, task) in sweep.tasks.iter().enumerate() {
        for (s, subject) in sweep.subjects.iter().enumerate() {
            let points = (0..grid.len())
                .map(|g| {
                    let r = by_id.get(super::plan::case_id(t, s, Some(g)).as_str());
                    let status = r.map_or("missing".to_string(), |r| r.status.clone());
                    let reachable = status == "solved";
                    let effort = r.filter(|_| reachable).and_then(|r| {
                        r.objective_terms
                            .iter()
                            .find(|(n, _)| n == "effort")
                            .map(|x| x.1)
                            .or(r.objective)
                    });
                    ZonePoint {
                        point: grid.point(g),
                        status,
                        reachable,
                        effort,
                    }
                })
                .collect();
            out.push((format!("{}-{}", task.name, subject.id), points));
        }
    }
    out
}

/// Writes the zones' tables, volumes and pictures under `OUT/zone/`.
pub fn write_zones(
    sweep: &Sweep,
    records: &[CaseRecord],
    out: &Path,
) -> Result<Vec<PathBuf>, PopulationError> {
    let Some(grid) = &sweep.grid else {
        return Ok(Vec::new());
    };
    let dir = out.join("zone");
    std::fs::create_dir_all(&dir)
        .map_err(|e| PopulationError::Data(format!("{}: {e}", dir.display())))?;
    let err = |e: motus_report::ReportError| PopulationError::Data(e.to_string());
    let mut files = Vec::new();
    for (name, points) in zones(sweep, records) {
        let mut csv = String::from("x,y,z,status,reachable,effort\n");
        for p in &points {
            csv.push_str(&format!(
                "{},{},{},{},{},{}\n",
                p.point[0],
                p.point[1],
                p.point[2],
                p.status,
                u8::from(p.reachable),
                p.effort.map_or(String::new(), |e| e.to_string())
            ));
        }
        let path = dir.join(format!("{name}.csv"));
        write_atomically(&path, csv.as_bytes()).map_err(err)?;
        files.push(path);
        let spacing = [0, 1, 2].map(|a| {
            if grid.count[a] > 1 {
                (grid.to[a] - grid.from[a]) / (grid.count[a] - 1) as f64
            } else {
                1.0
            }
        });
        let mut vtk = format!(
            "# vtk DataFile Version 3.0\nmotus zone {name}\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS {} {} {}\nORIGIN {} {} {}\nSPACING {} {} {}\nPOINT_DATA {}\nSCALARS reachable int 1\nLOOKUP_TABLE default\n",
            grid.count[0], grid.count[1], grid.count[2], grid.from[0], grid.from[1], grid.from[2], spacing[0], spacing[1], spacing[2], points.len()
        );
        for p in &points {
            vtk.push_str(if p.reachable { "1\n" } else { "0\n" });
        }
        vtk.push_str("SCALARS effort double 1\nLOOKUP_TABLE default\n");
        for p in &points {
            vtk.push_str(&format!("{}\n", p.effort.unwrap_or(-1.0)));
        }
        let path = dir.join(format!("{name}.vtk"));
        write_atomically(&path, vtk.as_bytes()).map_err(err)?;
        files.push(path);
        let path = dir.join(format!("{name}.png"));
        picture(grid, &points, &name, &path)?;
        files.push(path);
    }
    Ok(files)
}

fn picture(
    grid: &super::sweep::Grid,
    points: &[ZonePoint],
    name: &str,
    path: &Path,
) -> Result<(), PopulationError> {
    let bad =
        |e: String| PopulationError::Data(format!("{}: cannot draw the zone: {e}", path.display()));
    motus_report::plot::register_font().map_err(bad)?;
    let nz = grid.count[2];
    let cols = nz.min(5);
    let rows = nz.div_ceil(cols);
    let (w, h) = (260 * cols as u32, 260 * rows as u32 + 30);
    let mut pixels = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| bad(e.to_string()))?;
        let (title, body) = root.split_vertically(30);
        title
            .draw(&Text::new(
                format!("{name}: effort by target (dark = more), x = grey: out of reach"),
                (8, 8),
                ("sans-serif", 14),
            ))
            .map_err(|e| bad(e.to_string()))?;
        let panels = body.split_evenly((rows, cols));
        let efforts: Vec<f64> = points.iter().filter_map(|p| p.effort).collect();
        let (lo, hi) = efforts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &e| {
                (a.min(e), b.max(e))
            });
        let pad = |a: usize| {
            if grid.count[a] > 1 {
                0.5 * (grid.to[a] - grid.from[a]) / (grid.count[a] - 1) as f64
            } else {
                0.05
            }
        };
        for k in 0..nz {
            let z = grid.point(grid.linear([0, 0, k]))[2];
            let mut chart = ChartBuilder::on(&panels[k])
                .caption(format!("z = {z:.2} m"), ("sans-serif", 12))
                .margin(4)
                .x_label_area_size(18)
                .y_label_area_size(28)
                .build_cartesian_2d(
                    grid.from[0] - pad(0)..grid.to[0] + pad(0),
                    grid.from[1] - pad(1)..grid.to[1] + pad(1),
                )
                .map_err(|e| bad(e.to_string()))?;
            chart
                .configure_mesh()
                .x_labels(4)
                .y_labels(4)
                .label_style(("sans-serif", 9))
                .draw()
                .map_err(|e| bad(e.to_string()))?;
            for j in 0..grid.count[1] {
                for i in 0..grid.count[0] {
                    let p = &points[grid.linear([i, j, k])];
                    let (x, y) = (p.point[0], p.point[1]);
                    match p.effort {
                        Some(e) => {
                            let f = if hi > lo { (e - lo) / (hi - lo) } else { 0.5 };
                            let c = RGBColor(
                                (230.0 - 200.0 * f) as u8,
                                (240.0 - 170.0 * f) as u8,
                                (255.0 - 100.0 * f) as u8,
                            );
                            chart
                                .draw_series([Rectangle::new(
                                    [(x - pad(0), y - pad(1)), (x + pad(0), y + pad(1))],
                                    c.filled(),
                                )])
                                .map_err(|e| bad(e.to_string()))?;
                        }
                        None => {
                            chart
                                .draw_series([Cross::new((x, y), 4, RGBColor(150, 150, 150))])
                                .map_err(|e| bad(e.to_string()))?;
                        }
                    }
                }
            }
        }
        root.present().map_err(|e| bad(e.to_string()))?;
    }
    let mut png_bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png_bytes, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(|e| bad(e.to_string()))?;
        writer
            .write_image_data(&pixels)
            .map_err(|e| bad(e.to_string()))?;
    }
    write_atomically(path, &png_bytes).map_err(|e| PopulationError::Data(e.to_string()))
}
