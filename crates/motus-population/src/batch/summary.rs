//! The summary table of a sweep, one row per case in case order, as CSV and as
//! Parquet, and `merge`, which joins the cases of shard runs into the table a single
//! run writes.
//!
//! Columns: case, task, subject, sex, stature_m, mass_kg, ansur_id, target_x/y/z (m),
//! status, message, iterations, solve_seconds, warm_start_from, objective, then
//! `term_NAME` (each objective term, weighted), `peak_JOINT`, `rms_JOINT` (N m),
//! `peak_pct_JOINT` (% of the torque limit), `l5s1_peak`, `l5s1_rms` (N m),
//! `niosh_rwl` (kg), `niosh_li`. Absent values are empty (CSV) or null (Parquet).
//! `solve_seconds` is the only column that varies from run to run.

use super::plan::{all_cases, Shard};
use super::run::{cases_dir, read_record, CaseRecord};
use super::sweep::Sweep;
use crate::PopulationError;
use arrow_array::{ArrayRef, Float64Array, RecordBatch, StringArray, UInt64Array};
use arrow_schema::{DataType, Field, Schema};
use motus_report::write_atomically;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A column's values.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    Text(Vec<Option<String>>),
    Number(Vec<Option<f64>>),
    Count(Vec<Option<u64>>),
}

/// The summary as named columns.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    pub names: Vec<String>,
    pub columns: Vec<Column>,
    pub rows: usize,
}

/// The table of `records` (sorted by case id here).
pub fn summary(records: &[CaseRecord]) -> Summary {
    let mut recs: Vec<&CaseRecord> = records.iter().collect();
    recs.sort_by(|a, b| a.case.cmp(&b.case));
    let mut out_names: Vec<String> = Vec::new();
    let mut out_cols: Vec<Column> = Vec::new();
    let text =
        |f: &dyn Fn(&CaseRecord) -> String| Column::Text(recs.iter().map(|r| Some(f(r))).collect());
    for (name, col) in [
        ("case", text(&|r| r.case.clone())),
        ("task", text(&|r| r.task.clone())),
        ("subject", text(&|r| r.subject.clone())),
        ("sex", text(&|r| r.sex.clone())),
        (
            "stature_m",
            Column::Number(recs.iter().map(|r| Some(r.stature)).collect()),
        ),
        (
            "mass_kg",
            Column::Number(recs.iter().map(|r| Some(r.mass)).collect()),
        ),
    ] {
        out_names.push(name.into());
        out_cols.push(col);
    }
    out_names.push("ansur_id".into());
    out_cols.push(Column::Count(recs.iter().map(|r| r.ansur_id).collect()));
    for (a, axis) in ["target_x", "target_y", "target_z"].iter().enumerate() {
        out_names.push(axis.to_string());
        out_cols.push(Column::Number(
            recs.iter().map(|r| r.target.map(|t| t[a])).collect(),
        ));
    }
    out_names.push("status".into());
    out_cols.push(Column::Text(
        recs.iter().map(|r| Some(r.status.clone())).collect(),
    ));
    out_names.push("message".into());
    out_cols.push(Column::Text(
        recs.iter().map(|r| Some(r.message.clone())).collect(),
    ));
    out_names.push("iterations".into());
    out_cols.push(Column::Count(
        recs.iter().map(|r| Some(r.iterations as u64)).collect(),
    ));
    out_names.push("solve_seconds".into());
    out_cols.push(Column::Number(
        recs.iter().map(|r| Some(r.solve_seconds)).collect(),
    ));
    out_names.push("warm_start_from".into());
    out_cols.push(Column::Text(
        recs.iter().map(|r| r.warm_start_from.clone()).collect(),
    ));
    out_names.push("objective".into());
    out_cols.push(Column::Number(recs.iter().map(|r| r.objective).collect()));
    // Dynamic columns: names in order of first appearance over the sorted cases.
    let mut terms: Vec<String> = Vec::new();
    let mut joints: Vec<String> = Vec::new();
    for r in &recs {
        for (t, _) in &r.objective_terms {
            if !terms.contains(t) {
                terms.push(t.clone());
            }
        }
        if let Some(e) = &r.ergonomics {
            for j in &e.joints {
                if !joints.contains(&j.joint) {
                    joints.push(j.joint.clone());
                }
            }
        }
    }
    for t in &terms {
        out_names.push(format!("term_{t}"));
        out_cols.push(Column::Number(
            recs.iter()
                .map(|r| r.objective_terms.iter().find(|(n, _)| n == t).map(|x| x.1))
                .collect(),
        ));
    }
    let joint = |r: &CaseRecord, j: &str| {
        r.ergonomics
            .as_ref()
            .and_then(|e| e.joints.iter().find(|x| x.joint == j).cloned())
    };
    for j in &joints {
        out_names.push(format!("peak_{j}"));
        out_cols.push(Column::Number(
            recs.iter().map(|r| joint(r, j).map(|x| x.peak)).collect(),
        ));
        out_names.push(format!("rms_{j}"));
        out_cols.push(Column::Number(
            recs.iter().map(|r| joint(r, j).map(|x| x.rms)).collect(),
        ));
        out_names.push(format!("peak_pct_{j}"));
        out_cols.push(Column::Number(
            recs.iter()
                .map(|r| joint(r, j).and_then(|x| x.peak_percent_of_limit))
                .collect(),
        ));
    }
    let l5 = |r: &CaseRecord| r.ergonomics.as_ref().and_then(|e| e.l5s1.clone());
    out_names.push("l5s1_peak".into());
    out_cols.push(Column::Number(
        recs.iter().map(|r| l5(r).map(|x| x.peak)).collect(),
    ));
    out_names.push("l5s1_rms".into());
    out_cols.push(Column::Number(
        recs.iter().map(|r| l5(r).map(|x| x.rms)).collect(),
    ));
    let ni = |r: &CaseRecord| r.ergonomics.as_ref().and_then(|e| e.niosh.clone());
    out_names.push("niosh_rwl".into());
    out_cols.push(Column::Number(
        recs.iter().map(|r| ni(r).map(|x| x.rwl)).collect(),
    ));
    out_names.push("niosh_li".into());
    out_cols.push(Column::Number(
        recs.iter()
            .map(|r| ni(r).map(|x| x.lifting_index))
            .collect(),
    ));
    Summary {
        names: out_names,
        columns: out_cols,
        rows: recs.len(),
    }
}

impl Summary {
    pub fn column(&self, name: &str) -> Option<&Column> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| &self.columns[i])
    }

    pub fn to_csv(&self) -> String {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(&self.names).expect("writes to memory");
        for k in 0..self.rows {
            let row: Vec<String> = self
                .columns
                .iter()
                .map(|c| match c {
                    Column::Text(v) => v[k].clone().unwrap_or_default(),
                    Column::Number(v) => v[k].map_or(String::new(), |x| format!("{x}")),
                    Column::Count(v) => v[k].map_or(String::new(), |x| x.to_string()),
                })
                .collect();
            w.write_record(&row).expect("writes to memory");
        }
        String::from_utf8(w.into_inner().expect("flushes to memory")).expect("text in, text out")
    }

    pub fn to_parquet(&self) -> Result<Vec<u8>, PopulationError> {
        let fields: Vec<Field> = self
            .names
            .iter()
            .zip(&self.columns)
            .map(|(n, c)| {
                let t = match c {
                    Column::Text(_) => DataType::Utf8,
                    Column::Number(_) => DataType::Float64,
                    Column::Count(_) => DataType::UInt64,
                };
                Field::new(n, t, true)
            })
            .collect();
        let arrays: Vec<ArrayRef> = self
            .columns
            .iter()
            .map(|c| -> ArrayRef {
                match c {
                    Column::Text(v) => Arc::new(StringArray::from(v.clone())),
                    Column::Number(v) => Arc::new(Float64Array::from(v.clone())),
                    Column::Count(v) => Arc::new(UInt64Array::from(v.clone())),
                }
            })
            .collect();
        let schema = Arc::new(Schema::new(fields));
        let bad = |e: String| PopulationError::Data(format!("cannot write the Parquet table: {e}"));
        let batch =
            RecordBatch::try_new(Arc::clone(&schema), arrays).map_err(|e| bad(e.to_string()))?;
        let mut bytes = Vec::new();
        let mut writer = parquet::arrow::ArrowWriter::try_new(&mut bytes, schema, None)
            .map_err(|e| bad(e.to_string()))?;
        writer.write(&batch).map_err(|e| bad(e.to_string()))?;
        writer.close().map_err(|e| bad(e.to_string()))?;
        Ok(bytes)
    }
}

/// Reads a Parquet summary back (for checks and tools).
pub fn read_parquet(path: &Path) -> Result<Summary, PopulationError> {
    use arrow_array::Array;
    let bad = |e: String| PopulationError::Data(format!("{}: {e}", path.display()));
    let file = std::fs::File::open(path).map_err(|e| bad(e.to_string()))?;
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
        .map_err(|e| bad(e.to_string()))?
        .build()
        .map_err(|e| bad(e.to_string()))?;
    let mut names: Vec<String> = Vec::new();
    let mut columns: Vec<Column> = Vec::new();
    let mut rows = 0;
    for batch in reader {
        let batch = batch.map_err(|e| bad(e.to_string()))?;
        if names.is_empty() {
            names = batch
                .schema()
                .fields()
                .iter()
                .map(|f| f.name().clone())
                .collect();
            columns = batch
                .schema()
                .fields()
                .iter()
                .map(|f| match f.data_type() {
                    DataType::Utf8 => Column::Text(Vec::new()),
                    DataType::UInt64 => Column::Count(Vec::new()),
                    _ => Column::Number(Vec::new()),
                })
                .collect();
        }
        rows += batch.num_rows();
        for (c, a) in columns.iter_mut().zip(batch.columns()) {
            match c {
                Column::Text(v) => {
                    let a = a
                        .as_any()
                        .downcast_ref::<StringArray>()
                        .ok_or_else(|| bad("a text column is not text".into()))?;
                    v.extend((0..a.len()).map(|i| a.is_valid(i).then(|| a.value(i).to_string())));
                }
                Column::Number(v) => {
                    let a = a
                        .as_any()
                        .downcast_ref::<Float64Array>()
                        .ok_or_else(|| bad("a number column is not f64".into()))?;
                    v.extend((0..a.len()).map(|i| a.is_valid(i).then(|| a.value(i))));
                }
                Column::Count(v) => {
                    let a = a
                        .as_any()
                        .downcast_ref::<UInt64Array>()
                        .ok_or_else(|| bad("a count column is not u64".into()))?;
                    v.extend((0..a.len()).map(|i| a.is_valid(i).then(|| a.value(i))));
                }
            }
        }
    }
    Ok(Summary {
        names,
        columns,
        rows,
    })
}

/// The file stem of a run's summary: `summary`, or `summary.shard-I-of-N`.
pub fn summary_stem(shard: Shard) -> String {
    if shard.is_whole() {
        "summary".into()
    } else {
        format!("summary.shard-{}-of-{}", shard.index, shard.count)
    }
}

/// Writes `OUT/STEM.csv` and `OUT/STEM.parquet`; returns their paths.
pub fn write_summary(
    records: &[CaseRecord],
    out: &Path,
    stem: &str,
) -> Result<Vec<PathBuf>, PopulationError> {
    let s = summary(records);
    let csv = out.join(format!("{stem}.csv"));
    let pq = out.join(format!("{stem}.parquet"));
    let err = |e: motus_report::ReportError| PopulationError::Data(e.to_string());
    write_atomically(&csv, s.to_csv().as_bytes()).map_err(err)?;
    write_atomically(&pq, &s.to_parquet()?).map_err(err)?;
    Ok(vec![csv, pq])
}

/// The records of the given case ids found in `dirs`' `cases/` folders (the first
/// copy found), and the ids found nowhere.
pub fn gather(ids: &[String], dirs: &[PathBuf]) -> (Vec<CaseRecord>, Vec<String>) {
    let mut found = Vec::new();
    let mut missing = Vec::new();
    for id in ids {
        match dirs.iter().find_map(|d| {
            read_record(&cases_dir(d).join(format!("{id}.json"))).filter(|r| &r.case == id)
        }) {
            Some(r) => found.push(r),
            None => missing.push(id.clone()),
        }
    }
    (found, missing)
}

/// Joins the shard runs in `dirs` (each a run's output folder; shards that shared one
/// folder give it once) into `out`: its `cases/` gets every record, and
/// `summary.csv` / `summary.parquet` the table of the whole sweep. Fails, naming the
/// first missing cases, when a case is in none of them.
pub fn merge(
    sweep: &Sweep,
    dirs: &[PathBuf],
    out: &Path,
) -> Result<Vec<CaseRecord>, PopulationError> {
    let ids: Vec<String> = all_cases(sweep).into_iter().map(|c| c.id).collect();
    let (records, missing) = gather(&ids, dirs);
    if !missing.is_empty() {
        return Err(PopulationError::Data(format!(
            "{} of {} cases are in none of the shard outputs (first: {}); run the missing shards again",
            missing.len(),
            ids.len(),
            missing.iter().take(5).cloned().collect::<Vec<_>>().join(", ")
        )));
    }
    let cases = cases_dir(out);
    std::fs::create_dir_all(&cases)
        .map_err(|e| PopulationError::Data(format!("{}: {e}", cases.display())))?;
    for r in &records {
        let path = cases.join(format!("{}.json", r.case));
        if read_record(&path).as_ref() != Some(r) {
            let text =
                serde_json::to_string(r).map_err(|e| PopulationError::Data(e.to_string()))?;
            write_atomically(&path, text.as_bytes())
                .map_err(|e| PopulationError::Data(e.to_string()))?;
        }
    }
    Ok(records)
}
