//! The ANSUR II survey (Gordon et al. 2014, 2012 US Army Anthropometric Survey, the
//! public working databases): reading its two CSV files and the body measures a model
//! needs, each a measured dimension or a difference of two.
//!
//! The files are `ansur2_male.csv` and `ansur2_female.csv` in one folder, found from
//! an explicit path, else the `MOTUS_ANSUR2_DIR` environment variable. Dimensions are
//! in mm (`weightkg` in tenths of kg); everything here is in m and kg.

use crate::PopulationError;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The environment variable that names the folder of the survey's files.
pub const ANSUR2_DIR_VAR: &str = "MOTUS_ANSUR2_DIR";

/// Sex of a subject; de Leva (1996) and ANSUR II have separate tables for each.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "lowercase")]
pub enum Sex {
    Male,
    Female,
}

impl Sex {
    pub const BOTH: [Sex; 2] = [Sex::Male, Sex::Female];

    pub fn as_str(self) -> &'static str {
        match self {
            Sex::Male => "male",
            Sex::Female => "female",
        }
    }

    pub fn parse(s: &str) -> Option<Sex> {
        match s.trim().to_ascii_lowercase().as_str() {
            "male" | "m" | "man" => Some(Sex::Male),
            "female" | "f" | "woman" => Some(Sex::Female),
            _ => None,
        }
    }

    /// The survey's file of this sex.
    pub fn file_name(self) -> &'static str {
        match self {
            Sex::Male => "ansur2_male.csv",
            Sex::Female => "ansur2_female.csv",
        }
    }
}

/// A body measure a model needs: a survey dimension, or the difference of two
/// (`plus` - `minus`), in m.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MeasureDef {
    pub name: &'static str,
    pub plus: &'static str,
    pub minus: Option<&'static str>,
    /// What it is, in anatomical terms.
    pub meaning: &'static str,
}

/// The measures, in the order of [`MeasuredSubject::measures`].
pub const MEASURES: &[MeasureDef] = &[
    MeasureDef {
        name: "trunk",
        plus: "acromialheight",
        minus: Some("trochanterionheight"),
        meaning: "acromion above the greater trochanter (the hip joint level)",
    },
    MeasureDef {
        name: "head_neck",
        plus: "stature",
        minus: Some("cervicaleheight"),
        meaning: "vertex above cervicale (C7)",
    },
    MeasureDef {
        name: "shoulder_breadth",
        plus: "biacromialbreadth",
        minus: None,
        meaning: "acromion to acromion",
    },
    MeasureDef {
        name: "upper_arm",
        plus: "acromionradialelength",
        minus: None,
        meaning: "acromion to radiale (shoulder to elbow)",
    },
    MeasureDef {
        name: "forearm",
        plus: "radialestylionlength",
        minus: None,
        meaning: "radiale to stylion (elbow to wrist)",
    },
    MeasureDef {
        name: "hand",
        plus: "handlength",
        minus: None,
        meaning: "wrist crease to the tip of the middle finger",
    },
    MeasureDef {
        name: "thigh",
        plus: "trochanterionheight",
        minus: Some("kneeheightmidpatella"),
        meaning: "greater trochanter above mid-patella (hip to knee)",
    },
    MeasureDef {
        name: "shank",
        plus: "kneeheightmidpatella",
        minus: Some("lateralmalleolusheight"),
        meaning: "mid-patella above the lateral malleolus (knee to ankle)",
    },
    MeasureDef {
        name: "foot",
        plus: "footlength",
        minus: None,
        meaning: "heel to the tip of the longest toe",
    },
];

/// Index of a measure by name.
pub fn measure_index(name: &str) -> Option<usize> {
    MEASURES.iter().position(|m| m.name == name)
}

/// One surveyed person: id, stature (m), mass (kg), and the [`MEASURES`] (m).
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredSubject {
    pub id: u64,
    pub sex: Sex,
    pub stature: f64,
    pub mass: f64,
    pub measures: Vec<f64>,
}

/// The folder of the survey's files: `explicit`, else `$MOTUS_ANSUR2_DIR`.
pub fn ansur2_dir(explicit: Option<&Path>) -> Result<PathBuf, PopulationError> {
    let dir = match explicit {
        Some(p) => p.to_path_buf(),
        None => match std::env::var_os(ANSUR2_DIR_VAR) {
            Some(v) if !v.is_empty() => PathBuf::from(v),
            _ => {
                return Err(PopulationError::Data(format!(
                    "this needs the ANSUR II files (ansur2_male.csv, ansur2_female.csv): give their folder with --ansur2 DIR or {ANSUR2_DIR_VAR}=DIR"
                )))
            }
        },
    };
    if !dir.is_dir() {
        return Err(PopulationError::Data(format!(
            "{}: not a folder (the ANSUR II folder with ansur2_male.csv and ansur2_female.csv)",
            dir.display()
        )));
    }
    Ok(dir)
}

/// Reads every subject of one sex from `dir`.
pub fn read_survey(dir: &Path, sex: Sex) -> Result<Vec<MeasuredSubject>, PopulationError> {
    let path = dir.join(sex.file_name());
    let file = path.display().to_string();
    let bad = |message: String| PopulationError::Data(format!("{file}: {message}"));
    let mut reader = csv::ReaderBuilder::new()
        .from_path(&path)
        .map_err(|e| bad(format!("cannot read the file: {e}")))?;
    // Latin-1 text fields: read bytes, parse only the numeric columns.
    let header = reader
        .byte_headers()
        .map_err(|e| bad(format!("cannot read the header: {e}")))?
        .clone();
    let column = |name: &str| -> Result<usize, PopulationError> {
        header
            .iter()
            .position(|h| h.eq_ignore_ascii_case(name.as_bytes()))
            .ok_or_else(|| bad(format!("no column `{name}`")))
    };
    let id_col = header
        .iter()
        .position(|h| h.eq_ignore_ascii_case(b"subjectid"))
        .ok_or_else(|| bad("no column `subjectid`".into()))?;
    let stature_col = column("stature")?;
    let mass_col = column("weightkg")?;
    let cols: Vec<(usize, Option<usize>)> = MEASURES
        .iter()
        .map(|m| Ok((column(m.plus)?, m.minus.map(column).transpose()?)))
        .collect::<Result<_, PopulationError>>()?;
    let mut out = Vec::new();
    for (i, record) in reader.byte_records().enumerate() {
        let line = i + 2;
        let record = record.map_err(|e| bad(format!("line {line}: {e}")))?;
        let number = |c: usize| -> Result<f64, PopulationError> {
            let text = record.get(c).unwrap_or(b"");
            std::str::from_utf8(text)
                .ok()
                .and_then(|t| t.trim().parse::<f64>().ok())
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    bad(format!(
                        "line {line}, column `{}`: not a number: {:?}",
                        String::from_utf8_lossy(&header[c]),
                        String::from_utf8_lossy(text)
                    ))
                })
        };
        let id = number(id_col)? as u64;
        let measures = cols
            .iter()
            .map(|&(p, m)| Ok((number(p)? - m.map(number).transpose()?.unwrap_or(0.0)) / 1000.0))
            .collect::<Result<Vec<f64>, PopulationError>>()?;
        out.push(MeasuredSubject {
            id,
            sex,
            stature: number(stature_col)? / 1000.0,
            mass: number(mass_col)? / 10.0,
            measures,
        });
    }
    if out.is_empty() {
        return Err(bad("no subjects".into()));
    }
    Ok(out)
}

/// A surveyed subject by id; `sex` narrows the search to one file.
pub fn find_subject(
    dir: &Path,
    id: u64,
    sex: Option<Sex>,
) -> Result<MeasuredSubject, PopulationError> {
    let sexes: Vec<Sex> = sex.map_or(Sex::BOTH.to_vec(), |s| vec![s]);
    let mut found = Vec::new();
    for s in sexes {
        found.extend(read_survey(dir, s)?.into_iter().filter(|m| m.id == id));
    }
    match found.len() {
        0 => Err(PopulationError::Invalid {
            key: "ansur_id".into(),
            message: format!("no ANSUR II subject has the id {id}"),
        }),
        1 => Ok(found.remove(0)),
        _ => Err(PopulationError::Invalid {
            key: "ansur_id".into(),
            message: format!("{id} is the id of a man and of a woman; give the sex too"),
        }),
    }
}
