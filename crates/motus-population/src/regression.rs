//! Linear regressions of the body measures on stature and body mass, per sex, fitted by
//! least squares to ANSUR II, and the survey's percentiles.
//!
//! measure = intercept + b_stature * stature + b_mass * mass (m, m/m, m/kg), with the
//! residual standard deviation sqrt(RSS / (n - 3)). Percentiles are linear between
//! closest ranks (numpy's default; Hyndman & Fan's type 7).
//!
//! The fitted table ships as `data/ansur2_regressions.toml` (the survey itself does
//! not ship); `cargo run -p motus-population --example refit_ansur2 -- DIR` writes it
//! again from the survey and `tests/ansur2_refit.rs` checks that it matches.

use crate::ansur::{MeasuredSubject, Sex, MEASURES};
use crate::PopulationError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The shipped fit.
const SHIPPED: &str = include_str!("../data/ansur2_regressions.toml");

/// The fitted table of both sexes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Regressions {
    pub source: String,
    pub male: SexTable,
    pub female: SexTable,
}

/// One sex: the survey's size, stature and mass percentiles, and one fit per measure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SexTable {
    pub subjects: usize,
    /// Percentiles 1, 2, ..., 99 of stature, m.
    pub stature_percentiles: Vec<f64>,
    /// Percentiles 1, 2, ..., 99 of body mass, kg.
    pub mass_percentiles: Vec<f64>,
    pub measures: BTreeMap<String, MeasureFit>,
}

/// The regression of one measure and its percentiles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasureFit {
    /// m
    pub intercept: f64,
    /// m per m of stature
    pub stature: f64,
    /// m per kg of body mass
    pub mass: f64,
    /// m
    pub residual_sd: f64,
    pub r_squared: f64,
    /// The survey's 5th, 50th and 95th percentiles of the measure, m.
    pub p5: f64,
    pub p50: f64,
    pub p95: f64,
}

impl MeasureFit {
    pub fn predict(&self, stature: f64, mass: f64) -> f64 {
        self.intercept + self.stature * stature + self.mass * mass
    }
}

impl Regressions {
    /// The table that ships with motus.
    pub fn shipped() -> &'static Regressions {
        static TABLE: std::sync::OnceLock<Regressions> = std::sync::OnceLock::new();
        TABLE.get_or_init(|| {
            toml::from_str(SHIPPED).expect("data/ansur2_regressions.toml is checked by its tests")
        })
    }

    pub fn sex(&self, sex: Sex) -> &SexTable {
        match sex {
            Sex::Male => &self.male,
            Sex::Female => &self.female,
        }
    }

    /// Fits both sexes' tables to the survey.
    pub fn fit(
        male: &[MeasuredSubject],
        female: &[MeasuredSubject],
    ) -> Result<Self, PopulationError> {
        Ok(Regressions {
            source: "ANSUR II public working databases (2012 US Army Anthropometric Survey, Gordon et al. 2014): least-squares fits of each measure on stature (m) and body mass (kg)".into(),
            male: SexTable::fit(male)?,
            female: SexTable::fit(female)?,
        })
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("plain numbers and strings serialize")
    }
}

impl SexTable {
    pub fn fit(subjects: &[MeasuredSubject]) -> Result<Self, PopulationError> {
        if subjects.len() < 10 {
            return Err(PopulationError::Data(format!(
                "{} subjects are too few for a regression",
                subjects.len()
            )));
        }
        let stature: Vec<f64> = subjects.iter().map(|s| s.stature).collect();
        let mass: Vec<f64> = subjects.iter().map(|s| s.mass).collect();
        let hundredths = |v: &[f64]| (1..100).map(|p| percentile(v, p as f64)).collect();
        let mut measures = BTreeMap::new();
        for (k, def) in MEASURES.iter().enumerate() {
            let y: Vec<f64> = subjects.iter().map(|s| s.measures[k]).collect();
            measures.insert(def.name.to_string(), fit_measure(&stature, &mass, &y)?);
        }
        Ok(SexTable {
            subjects: subjects.len(),
            stature_percentiles: hundredths(&stature),
            mass_percentiles: hundredths(&mass),
            measures,
        })
    }

    /// Stature (m) at percentile `p` in [1, 99], linear between the tabulated ones.
    pub fn stature_at(&self, p: f64) -> f64 {
        table_at(&self.stature_percentiles, p)
    }

    /// Body mass (kg) at percentile `p` in [1, 99].
    pub fn mass_at(&self, p: f64) -> f64 {
        table_at(&self.mass_percentiles, p)
    }

    pub fn measure(&self, name: &str) -> &MeasureFit {
        &self.measures[name]
    }
}

fn table_at(table: &[f64], p: f64) -> f64 {
    let x = (p.clamp(1.0, 99.0) - 1.0).min(table.len() as f64 - 1.0);
    let i = (x.floor() as usize).min(table.len() - 2);
    let f = x - i as f64;
    table[i] + f * (table[i + 1] - table[i])
}

/// Percentile `p` (0-100) of `values`, linear between closest ranks.
pub fn percentile(values: &[f64], p: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let h = (v.len() - 1) as f64 * p / 100.0;
    let i = h.floor() as usize;
    let j = (i + 1).min(v.len() - 1);
    v[i] + (h - i as f64) * (v[j] - v[i])
}

/// Least squares y = b0 + b1 x1 + b2 x2 through the normal equations on centred data
/// (well conditioned for these magnitudes).
fn fit_measure(x1: &[f64], x2: &[f64], y: &[f64]) -> Result<MeasureFit, PopulationError> {
    let n = y.len() as f64;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / n;
    let (m1, m2, my) = (mean(x1), mean(x2), mean(y));
    let (mut s11, mut s12, mut s22, mut s1y, mut s2y, mut syy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..y.len() {
        let (a, b, c) = (x1[i] - m1, x2[i] - m2, y[i] - my);
        s11 += a * a;
        s12 += a * b;
        s22 += b * b;
        s1y += a * c;
        s2y += b * c;
        syy += c * c;
    }
    let det = s11 * s22 - s12 * s12;
    if det.abs() <= 1e-12 * s11 * s22 {
        return Err(PopulationError::Data(
            "stature and mass are collinear in these data".into(),
        ));
    }
    let b1 = (s22 * s1y - s12 * s2y) / det;
    let b2 = (s11 * s2y - s12 * s1y) / det;
    let b0 = my - b1 * m1 - b2 * m2;
    let rss: f64 = (0..y.len())
        .map(|i| (y[i] - b0 - b1 * x1[i] - b2 * x2[i]).powi(2))
        .sum();
    Ok(MeasureFit {
        intercept: b0,
        stature: b1,
        mass: b2,
        residual_sd: (rss / (n - 3.0)).sqrt(),
        r_squared: 1.0 - rss / syy,
        p5: percentile(y, 5.0),
        p50: percentile(y, 50.0),
        p95: percentile(y, 95.0),
    })
}
