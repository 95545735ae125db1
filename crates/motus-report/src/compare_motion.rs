//! A predicted motion against a measured one: an OpenSim storage file (`.mot`, e.g. the
//! inverse kinematics of a motion-capture trial) mapped onto the result's model with an
//! OpenSim mapping (`models/*.opensim.toml`, [`motus_model::mapping`]), both
//! time-normalized (the measured window [t0, t1] onto the prediction's [0, T]), and per
//! mapped joint the root-mean-square difference and Pearson's correlation, as a table, a
//! CSV file and overlaid curves.
//!
//! The measured motion is sampled at the prediction's sample times (linear interpolation
//! between the measured frames) and mapped frame by frame with
//! [`OpenSimMapping::to_motus`], so the pelvis translations are exact for any pelvis
//! rotation. Rotations are compared in degrees, translations in metres.

use crate::kinematics::joint_columns;
use crate::plot::{write_svg, JointGrid, OverlaidGrid, Panel};
use crate::result::ResultFile;
use crate::{csv_field, fmt_f64, ReportError};
use motus_model::builtin::builtin_spec;
use motus_model::mapping::{builtin_opensim_mapping, load_opensim_mapping, OpenSimMapping};
use motus_model::{JointKind, Model};
use std::fmt::Write as _;
use std::path::Path;

/// An OpenSim storage file as read: the time column and every other column by name, in
/// the file's units (rotations in degrees when `in_degrees`).
#[derive(Debug, Clone, PartialEq)]
pub struct StorageFile {
    /// The file, for messages.
    pub file: String,
    /// Whether rotations are in degrees (`inDegrees=yes`) or radians (`inDegrees=no`).
    pub in_degrees: bool,
    /// s, strictly increasing.
    pub time: Vec<f64>,
    /// Column names other than `time`, in the file's order.
    pub columns: Vec<String>,
    /// `values[i][c]`: frame i, column c.
    pub values: Vec<Vec<f64>>,
}

/// Reads an OpenSim storage file (`.mot`/`.sto`): header lines up to `endheader`, one of
/// them `inDegrees=yes|no`, then a tab-separated table whose first column is `time`.
pub fn read_storage(path: &Path) -> Result<StorageFile, ReportError> {
    let bytes = motus_model::input::read_bytes(path, motus_model::input::MAX_DATA_FILE_BYTES)
        .map_err(|m| ReportError::Io {
            file: path.display().to_string(),
            message: format!("cannot read the file: {m}"),
        })?;
    parse_storage(&bytes, &path.display().to_string()).map_err(|m| ReportError::invalid(path, m))
}

/// The parse of [`read_storage`] on the file's bytes; `file` names it in the result, the
/// error is the message (with its line).
pub fn parse_storage(bytes: &[u8], file: &str) -> Result<StorageFile, String> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    // The header is line-oriented text; the table after it goes to the CSV reader.
    let mut in_degrees = None;
    let mut offset = 0;
    let mut header_lines = 0;
    let mut ended = false;
    for line in bytes.split_inclusive(|&b| b == b'\n') {
        offset += line.len();
        header_lines += 1;
        let text = String::from_utf8_lossy(line);
        let text = text.trim();
        if text.eq_ignore_ascii_case("endheader") {
            ended = true;
            break;
        }
        if let Some((key, value)) = text.split_once('=') {
            if key.trim().eq_ignore_ascii_case("inDegrees") {
                in_degrees = match value.trim().to_ascii_lowercase().as_str() {
                    "yes" => Some(true),
                    "no" => Some(false),
                    v => {
                        return Err(format!(
                            "line {header_lines}: `inDegrees` must be `yes` or `no`, got `{v}`"
                        ))
                    }
                };
            }
        }
    }
    if !ended {
        return Err(
            "no `endheader` line: an OpenSim storage file has a header that ends with `endheader`"
                .into(),
        );
    }
    let in_degrees = in_degrees.ok_or(
        "the header has no `inDegrees=yes` or `inDegrees=no` line, so the units of the \
         rotations are unknown",
    )?;
    let mut reader = csv::ReaderBuilder::new()
        .delimiter(b'\t')
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(&bytes[offset..]);
    let line_of = |r: &csv::StringRecord| header_lines + r.position().map_or(0, |p| p.line());
    let not_blank = |r: &csv::StringRecord| !(r.len() == 1 && r[0].is_empty());
    let csv_err = |e: csv::Error| match e.position() {
        Some(p) => format!("line {}: {e}", header_lines + p.line()),
        None => e.to_string(),
    };
    let mut records = reader.records();
    let header = loop {
        match records.next() {
            None => return Err("no column names after `endheader`".into()),
            Some(Err(e)) => return Err(csv_err(e)),
            Some(Ok(r)) if not_blank(&r) => break r,
            Some(Ok(_)) => {}
        }
    };
    let line = line_of(&header);
    let names: Vec<String> = header.iter().map(str::to_string).collect();
    if names.first().map(String::as_str) != Some("time") {
        return Err(format!(
            "line {line}: the first column must be `time`, got `{}`",
            names.first().map_or("", String::as_str)
        ));
    }
    for (i, c) in names.iter().enumerate() {
        if names[..i].contains(c) {
            return Err(format!("line {line}: column `{c}` appears twice"));
        }
    }
    let mut time = Vec::new();
    let mut values = Vec::new();
    let mut previous_line = line;
    for record in records {
        let record = record.map_err(csv_err)?;
        if !not_blank(&record) {
            continue;
        }
        let ln = line_of(&record);
        if record.len() != names.len() {
            return Err(format!(
                "line {ln}: {} values, but the header has {} columns",
                record.len(),
                names.len()
            ));
        }
        let mut row = Vec::with_capacity(names.len() - 1);
        for (field, name) in record.iter().zip(&names) {
            let v: f64 = field
                .parse()
                .map_err(|_| format!("line {ln}: `{name}` is `{field}`, not a number"))?;
            if !v.is_finite() {
                return Err(format!("line {ln}: `{name}` is {v}; only finite values"));
            }
            row.push(v);
        }
        let t = row.remove(0);
        if let Some(&last) = time.last() {
            if t <= last {
                return Err(format!(
                    "line {ln}: time {t} s does not come after {last} s (line {previous_line}): \
                     the time column must increase"
                ));
            }
        }
        previous_line = ln;
        time.push(t);
        values.push(row);
    }
    if time.len() < 2 {
        return Err(format!(
            "the table has {} frame(s); a motion needs at least two",
            time.len()
        ));
    }
    Ok(StorageFile {
        file: file.to_string(),
        in_degrees,
        time,
        columns: names[1..].to_vec(),
        values,
    })
}

impl StorageFile {
    /// The motus posture of every frame: the mapping's coordinates, in rad and m, through
    /// [`OpenSimMapping::to_motus`]. A coordinate the file lacks is an error that names
    /// them all.
    pub fn postures(
        &self,
        mapping: &OpenSimMapping,
        model: &Model,
    ) -> Result<Vec<Vec<f64>>, String> {
        let missing: Vec<&str> = mapping
            .coordinates
            .iter()
            .map(|c| c.opensim.as_str())
            .filter(|name| !self.columns.iter().any(|c| c == name))
            .collect();
        if !missing.is_empty() {
            return Err(format!(
                "no column for the mapped OpenSim coordinate(s) {} (the file has: {})",
                missing.join(", "),
                self.columns.join(", ")
            ));
        }
        let cols: Vec<(usize, f64)> = mapping
            .coordinates
            .iter()
            .map(|c| {
                let col = self.columns.iter().position(|n| *n == c.opensim);
                let rotation = model.joints[c.joint].kind == JointKind::Revolute;
                let scale = if rotation && self.in_degrees {
                    1f64.to_radians()
                } else {
                    1.0
                };
                (col.expect("checked above"), scale)
            })
            .collect();
        Ok(self
            .values
            .iter()
            .map(|row| {
                let v: Vec<f64> = cols.iter().map(|&(c, k)| row[c] * k).collect();
                mapping.to_motus(model, &v)
            })
            .collect())
    }

    /// The frames' values at time `t` (linear interpolation; `t` inside the time range).
    fn row_at(&self, t: f64) -> Vec<f64> {
        let k = self.time.partition_point(|&s| s <= t);
        if k == 0 {
            return self.values[0].clone();
        }
        if k == self.time.len() {
            return self.values[k - 1].clone();
        }
        let (a, b) = (k - 1, k);
        let u = (t - self.time[a]) / (self.time[b] - self.time[a]);
        (self.values[a].iter().zip(&self.values[b]))
            .map(|(x, y)| x + u * (y - x))
            .collect()
    }

    /// This file resampled at `times` (linear interpolation, clamped at the ends).
    pub fn resampled(&self, times: &[f64]) -> StorageFile {
        StorageFile {
            file: self.file.clone(),
            in_degrees: self.in_degrees,
            time: times.to_vec(),
            columns: self.columns.clone(),
            values: times.iter().map(|&t| self.row_at(t)).collect(),
        }
    }
}

/// The OpenSim mapping of a result's model: the file given, or the one shipped with the
/// built-in model of that name. Lengths are scaled as the model is scaled from the
/// built-in of its name: stature / reference stature when the result states its stature,
/// else the ratio of the models' summed DH lengths (|a| + |d0|), since scaling multiplies
/// every length by the same factor; 1 for a model that is not built in. `result_file`
/// names the result in errors.
pub fn result_mapping(
    result: &ResultFile,
    model: &Model,
    mapping_file: Option<&Path>,
    result_file: &Path,
) -> Result<OpenSimMapping, ReportError> {
    let length_scale = match builtin_spec(&model.name) {
        Err(_) => 1.0,
        Ok((builtin, _)) => match (result.model.reference_stature, builtin.reference_stature) {
            (Some(h), Some(h0)) => h / h0,
            _ => {
                let lengths = |s: &motus_model::file::ModelSpec| -> f64 {
                    s.joints.iter().map(|j| j.a.abs() + j.d0.abs()).sum()
                };
                let reference = lengths(&builtin);
                if reference > 0.0 {
                    lengths(&result.model) / reference
                } else {
                    1.0
                }
            }
        },
    };
    let mapping = match mapping_file {
        Some(path) => load_opensim_mapping(path, model, length_scale).map_err(|e| {
            // The loader's message starts with the file already.
            let file = path.display().to_string();
            let text = e.to_string();
            let message = text.strip_prefix(&format!("{file}: ")).unwrap_or(&text);
            ReportError::invalid(path, message)
        })?,
        None => builtin_opensim_mapping(model, length_scale)
            .ok_or_else(|| {
                ReportError::invalid(
                    result_file,
                    format!(
                        "the result is of model `{}`, which has no shipped OpenSim mapping \
                         (whole_body and whole_body_female have one); give one with --mapping FILE",
                        model.name
                    ),
                )
            })?
            .map_err(|e| ReportError::invalid(result_file, e.to_string()))?,
    };
    Ok(mapping)
}

/// Which quantity a joint is compared in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unit {
    /// Rotations, deg.
    Degrees,
    /// Translations, m.
    Metres,
}

impl Unit {
    pub fn as_str(self) -> &'static str {
        match self {
            Unit::Degrees => "deg",
            Unit::Metres => "m",
        }
    }
}

/// One mapped joint of a comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct JointComparison {
    /// The motus joint.
    pub joint: String,
    /// The OpenSim coordinate it is mapped from.
    pub opensim: String,
    pub unit: Unit,
    /// Root-mean-square of predicted - measured over the samples, in `unit`.
    pub rmse: f64,
    /// Pearson's correlation; `None` when either curve is constant.
    pub r: Option<f64>,
    /// The prediction at the samples, in `unit`.
    pub predicted: Vec<f64>,
    /// The mapped measurement at the same samples, in `unit`.
    pub measured: Vec<f64>,
}

/// A predicted motion against a measured one, joint by joint.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionComparison {
    /// The prediction's sample times, s (0 to T).
    pub time: Vec<f64>,
    /// The measured window [t0, t1], s, mapped onto [0, T].
    pub window: (f64, f64),
    /// The mapped joints, in the mapping's order.
    pub joints: Vec<JointComparison>,
}

/// Compares `result` (of `model`) with `measured` through `mapping`, the measured window
/// `[from, to]` (default: the whole file) stretched onto the prediction's [0, T]. Errors
/// name the measured file for a window outside its data, the result for a trajectory
/// that cannot be compared.
pub fn compare_motion(
    result: &ResultFile,
    model: &Model,
    mapping: &OpenSimMapping,
    measured: &StorageFile,
    from: Option<f64>,
    to: Option<f64>,
    result_file: &Path,
) -> Result<MotionComparison, ReportError> {
    let mfile = Path::new(&measured.file);
    let traj = &result.trajectory;
    traj.validate()
        .map_err(|m| ReportError::invalid(result_file, m))?;
    let cols = joint_columns(traj, model).map_err(|m| ReportError::invalid(result_file, m))?;
    let m = traj.len();
    let t_end = traj.time.last().copied().unwrap_or(0.0);
    if m < 2 || t_end <= traj.time[0] {
        return Err(ReportError::invalid(
            result_file,
            format!("a comparison needs a trajectory of at least two samples over a positive time, this one has {m} sample(s)"),
        ));
    }
    if let Some((i, c)) = (0..m)
        .flat_map(|i| cols.iter().map(move |&c| (i, c)))
        .find(|&(i, c)| !traj.q[i][c].is_finite())
    {
        return Err(ReportError::invalid(
            result_file,
            format!(
                "trajectory.q[{i}] of joint `{}` is {}; only finite motions can be compared",
                traj.joint_names[c], traj.q[i][c]
            ),
        ));
    }
    let (first, last) = (measured.time[0], measured.time[measured.time.len() - 1]);
    let t0 = from.unwrap_or(first);
    let t1 = to.unwrap_or(last);
    let slack = 1e-9 * (1.0 + first.abs().max(last.abs()));
    for (flag, t) in [("--from", t0), ("--to", t1)] {
        if !t.is_finite() || t < first - slack || t > last + slack {
            return Err(ReportError::invalid(
                mfile,
                format!(
                    "{flag} {t} s is outside the measured motion's time range [{first}, {last}] s"
                ),
            ));
        }
    }
    if t1 <= t0 {
        return Err(ReportError::invalid(
            mfile,
            format!("the window --from {t0} s --to {t1} s is empty: --to must come after --from"),
        ));
    }
    let times: Vec<f64> = traj
        .time
        .iter()
        .map(|&t| t0 + (t - traj.time[0]) / (t_end - traj.time[0]) * (t1 - t0))
        .collect();
    let postures = measured
        .resampled(&times)
        .postures(mapping, model)
        .map_err(|m| ReportError::invalid(mfile, m))?;
    let joints = mapping
        .coordinates
        .iter()
        .map(|c| {
            let (unit, k) = match model.joints[c.joint].kind {
                JointKind::Revolute => (Unit::Degrees, 1f64.to_degrees()),
                JointKind::Prismatic => (Unit::Metres, 1.0),
            };
            let predicted: Vec<f64> = traj.q.iter().map(|row| row[cols[c.joint]] * k).collect();
            let measured: Vec<f64> = postures.iter().map(|q| q[c.joint] * k).collect();
            JointComparison {
                joint: model.joints[c.joint].name.clone(),
                opensim: c.opensim.clone(),
                unit,
                rmse: rmse(&predicted, &measured),
                r: pearson(&predicted, &measured),
                predicted,
                measured,
            }
        })
        .collect();
    Ok(MotionComparison {
        time: traj.time.clone(),
        window: (t0, t1),
        joints,
    })
}

/// Root-mean-square of `a - b`.
pub fn rmse(a: &[f64], b: &[f64]) -> f64 {
    let sum: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
    (sum / a.len() as f64).sqrt()
}

/// Pearson's correlation of `a` and `b`; `None` when either is constant (to rounding).
pub fn pearson(a: &[f64], b: &[f64]) -> Option<f64> {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        let (dx, dy) = (x - ma, y - mb);
        sab += dx * dy;
        saa += dx * dx;
        sbb += dy * dy;
    }
    let flat = |s: f64, m: f64, v: &[f64]| {
        let size = v.iter().fold(m.abs(), |acc, x| acc.max(x.abs()));
        s.sqrt() <= 1e-12 * size.max(1e-300) * n.sqrt()
    };
    if flat(saa, ma, a) || flat(sbb, mb, b) {
        return None;
    }
    Some((sab / (saa.sqrt() * sbb.sqrt())).clamp(-1.0, 1.0))
}

impl MotionComparison {
    /// The joint of this name, if it is mapped.
    pub fn joint(&self, name: &str) -> Option<&JointComparison> {
        self.joints.iter().find(|j| j.joint == name)
    }

    /// A Markdown table: joint, OpenSim coordinate, RMSE (with its unit), r.
    pub fn markdown(&self) -> String {
        let mut out =
            String::from("| Joint | OpenSim coordinate | RMSE | r |\n|---|---|---|---|\n");
        for j in &self.joints {
            let r = j.r.map_or("n/a".to_string(), |r| format!("{r:.3}"));
            let rmse = match j.unit {
                Unit::Degrees => format!("{:.2} deg", j.rmse),
                Unit::Metres => format!("{:.4} m", j.rmse),
            };
            let _ = writeln!(out, "| {} | {} | {rmse} | {r} |", j.joint, j.opensim);
        }
        out
    }

    /// CSV: `joint,opensim,unit,rmse,r,samples`, a row per mapped joint (r empty when
    /// undefined).
    pub fn csv(&self) -> String {
        let mut out = String::from("joint,opensim,unit,rmse,r,samples\n");
        for j in &self.joints {
            let _ = writeln!(
                out,
                "{},{},{},{},{},{}",
                csv_field(&j.joint),
                csv_field(&j.opensim),
                j.unit.as_str(),
                fmt_f64(j.rmse),
                j.r.map_or(String::new(), fmt_f64),
                j.predicted.len()
            );
        }
        out
    }

    /// An SVG figure: one panel per mapped joint, the prediction (blue) and the
    /// measurement (orange) against the prediction's time.
    pub fn write_svg(
        &self,
        path: &Path,
        result_name: &str,
        measured_name: &str,
    ) -> Result<(), ReportError> {
        let curve = |v: &[f64]| -> Vec<(f64, f64)> {
            self.time.iter().copied().zip(v.iter().copied()).collect()
        };
        let grid = JointGrid {
            title: format!("Predicted (blue) and measured (orange): {result_name}"),
            subtitle: format!(
                "measured {measured_name}, {} to {} s, stretched onto the prediction's time",
                self.window.0, self.window.1
            ),
            panels: self
                .joints
                .iter()
                .map(|j| Panel {
                    title: j.joint.clone(),
                    unit: j.unit.as_str(),
                    points: curve(&j.predicted),
                    limits: Vec::new(),
                })
                .collect(),
        };
        let fig = OverlaidGrid {
            grid,
            overlays: self.joints.iter().map(|j| curve(&j.measured)).collect(),
        };
        write_svg(&fig, path)
    }
}
