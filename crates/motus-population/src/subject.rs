//! Subject models: a built-in body model with its segment lengths set to a person's
//! body measures (predicted by the ANSUR II regressions from sex, stature and mass, or
//! measured), segment masses from de Leva (1996) for the sex, and inertias, centres of
//! mass, collision shapes and torque limits scaled with them.
//!
//! * Lengths: each measure of [`crate::segments`] has a factor k; the DH lengths, link
//!   geometry and points assigned to it are multiplied by k, everything else by
//!   stature / reference stature. The factors are found by fixed-point iteration
//!   (k <- k * target / modelled, the measures are nearly independent) until every
//!   modelled measure equals its target to 1e-12 relative.
//! * Masses: every link's mass times body mass / reference mass; on `upper_body`
//!   (a male model) for a woman each segment's mass is de Leva's female fraction of
//!   the body mass instead (centres of mass and radii of gyration stay the male
//!   model's, scaled). The whole body uses `whole_body` or `whole_body_female`.
//! * Inertia about the COM: times (mass ratio) k^2; capsule and sphere radii times
//!   sqrt(mass ratio / k) (a segment's cross-section grows with mass per length).
//! * Torque limits times (mass ratio)(stature ratio), as `scale_model`; on
//!   `upper_body` for a woman also times the female/male strength ratio of the
//!   like-named joint of the two whole-body models (per unit of mass x stature).

use crate::ansur::{measure_index, MeasuredSubject, Sex, MEASURES};
use crate::regression::Regressions;
use crate::segments::{segment_map, Extent, Part, SegmentMap};
use crate::PopulationError;
use motus_model::builtin::builtin_spec;
use motus_model::dynamics::{forward_kinematics, point_position};
use motus_model::file::{build_model, InertiaSpec, ModelSpec, ShapeSpec};
use motus_model::{Data, JointKind, Model};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Which body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Body {
    /// `upper_body`: 30 DOF on a fixed pelvis.
    UpperBody,
    /// `whole_body` / `whole_body_female`: 49 DOF on a floating pelvis.
    WholeBody,
}

impl Body {
    pub fn as_str(self) -> &'static str {
        match self {
            Body::UpperBody => "upper_body",
            Body::WholeBody => "whole_body",
        }
    }

    /// The built-in model of this body for a sex.
    pub fn builtin(self, sex: Sex) -> &'static str {
        match (self, sex) {
            (Body::UpperBody, _) => "upper_body",
            (Body::WholeBody, Sex::Male) => "whole_body",
            (Body::WholeBody, Sex::Female) => "whole_body_female",
        }
    }
}

/// Who the model is for.
#[derive(Debug, Clone, PartialEq)]
pub struct Person {
    pub sex: Sex,
    /// m
    pub stature: f64,
    /// kg
    pub mass: f64,
    /// Measured values of [`MEASURES`] (m) in place of the regressions' predictions.
    pub measured: Option<Vec<f64>>,
    /// A label for the model's name and description.
    pub label: String,
}

impl Person {
    /// A person of given sex, stature and mass, with predicted measures.
    pub fn new(sex: Sex, stature: f64, mass: f64) -> Self {
        Person {
            sex,
            stature,
            mass,
            measured: None,
            label: format!("{} {stature:.3} m {mass:.1} kg", sex.as_str()),
        }
    }

    /// The person at percentiles of ANSUR II stature and mass of their sex.
    pub fn at_percentiles(
        sex: Sex,
        stature_pct: f64,
        mass_pct: f64,
    ) -> Result<Self, PopulationError> {
        for (key, p) in [
            ("stature_percentile", stature_pct),
            ("mass_percentile", mass_pct),
        ] {
            if !(p.is_finite() && (1.0..=99.0).contains(&p)) {
                return Err(PopulationError::Invalid {
                    key: key.into(),
                    message: format!("must be between 1 and 99, got {p}"),
                });
            }
        }
        let t = Regressions::shipped().sex(sex);
        let mut p = Person::new(sex, t.stature_at(stature_pct), t.mass_at(mass_pct));
        p.label = format!("{} P{stature_pct} stature, P{mass_pct} mass", sex.as_str());
        Ok(p)
    }

    /// A surveyed subject, with their own measures.
    pub fn measured(s: &MeasuredSubject) -> Self {
        Person {
            sex: s.sex,
            stature: s.stature,
            mass: s.mass,
            measured: Some(s.measures.clone()),
            label: format!("ANSUR II {} subject {}", s.sex.as_str(), s.id),
        }
    }

    /// The target of each measure: measured, else the regression at (stature, mass).
    pub fn targets(&self) -> Vec<f64> {
        match &self.measured {
            Some(m) => m.clone(),
            None => {
                let t = Regressions::shipped().sex(self.sex);
                MEASURES
                    .iter()
                    .map(|m| t.measure(m.name).predict(self.stature, self.mass))
                    .collect()
            }
        }
    }
}

/// One measure of a subject model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeasureReport {
    pub measure: String,
    /// m
    pub target: f64,
    /// m, read off the model at q = 0
    pub modelled: f64,
    /// The regression's residual SD, m.
    pub residual_sd: f64,
    /// The factor on the reference model's length.
    pub factor: f64,
}

/// A subject model and how it was made.
#[derive(Debug, Clone)]
pub struct SubjectModel {
    pub spec: ModelSpec,
    pub model: Model,
    pub person: Person,
    pub body: Body,
    pub measures: Vec<MeasureReport>,
}

impl SubjectModel {
    /// The model file (TOML) with a header that says who it is for.
    pub fn to_toml(&self) -> String {
        let mut head = format!(
            "# Subject model: {} ({}), stature {:.4} m, body mass {:.2} kg, made by `motus subject`\n# from the built-in `{}`: segment lengths {} ANSUR II (Gordon et al. 2014),\n# segment masses de Leva (1996). Measure, modelled length (m), factor on the reference:\n",
            self.person.label,
            self.person.sex.as_str(),
            self.person.stature,
            self.person.mass,
            self.body.builtin(self.person.sex),
            if self.person.measured.is_some() { "measured in" } else { "predicted by the regressions on" }
        );
        for m in &self.measures {
            head.push_str(&format!(
                "#   {:<17} {:.4}  {:.4}\n",
                m.measure, m.modelled, m.factor
            ));
        }
        head + &toml::to_string(&self.spec).expect("a model spec serializes")
    }
}

/// Builds the model of `person` on `body`.
pub fn subject_model(person: &Person, body: Body) -> Result<SubjectModel, PopulationError> {
    let invalid = |key: &str, message: String| PopulationError::Invalid {
        key: key.into(),
        message,
    };
    if !(person.stature.is_finite() && (1.0..=2.5).contains(&person.stature)) {
        return Err(invalid(
            "stature",
            format!("must be between 1.0 and 2.5 m, got {}", person.stature),
        ));
    }
    if !(person.mass.is_finite() && (20.0..=250.0).contains(&person.mass)) {
        return Err(invalid(
            "mass",
            format!("must be between 20 and 250 kg, got {}", person.mass),
        ));
    }
    let name = body.builtin(person.sex);
    let (base, file) = builtin_spec(name).map_err(PopulationError::Model)?;
    let map = segment_map(name).expect("every body's built-in has a segment map");
    let (h0, m0) = (
        base.reference_stature
            .expect("built-in bodies state their stature"),
        base.reference_mass
            .expect("built-in bodies state their mass"),
    );
    let s = person.stature / h0;
    let r = person.mass / m0;
    let targets = person.targets();
    if let Some((k, v)) = targets
        .iter()
        .enumerate()
        .find(|(_, v)| !(v.is_finite() && **v > 0.0))
    {
        return Err(invalid(
            MEASURES[k].name,
            format!("the target length must be positive, got {v} m"),
        ));
    }
    let used: Vec<usize> = map
        .measures
        .iter()
        .map(|g| measure_index(g.measure).expect("maps name known measures"))
        .collect();
    let mut factors: BTreeMap<&'static str, f64> =
        map.measures.iter().map(|g| (g.measure, s)).collect();
    let mut spec = base.clone();
    let mut modelled = vec![0.0; map.measures.len()];
    for _ in 0..100 {
        spec = geometry(&base, &map, &factors, s, file)?;
        let model = build_model(&spec, file).map_err(PopulationError::Model)?;
        modelled = read_measures(&model, &map)?;
        let mut worst: f64 = 0.0;
        for (i, g) in map.measures.iter().enumerate() {
            let ratio = targets[used[i]] / modelled[i];
            worst = worst.max((ratio - 1.0).abs());
            *factors.get_mut(g.measure).expect("initialized") *= ratio;
        }
        if worst < 1e-13 {
            break;
        }
    }
    let link_factor = link_factors(&spec, &map, &factors, s);
    let sex_mass = |link: &str| -> Option<f64> {
        if name != "upper_body" || person.sex == Sex::Male {
            return None;
        }
        map.segments
            .iter()
            .find(|(l, _)| l == link)
            .map(|(_, seg)| seg.mass_fraction(Sex::Female) / seg.mass_fraction(Sex::Male))
    };
    let strength = if name == "upper_body" && person.sex == Sex::Female {
        female_strength_ratios()?
    } else {
        BTreeMap::new()
    };
    let mean_strength = if strength.is_empty() {
        1.0
    } else {
        strength.values().sum::<f64>() / strength.len() as f64
    };
    for j in &mut spec.joints {
        j.stiffness *= r * s * s;
        if let Some(t) = &mut j.torque_limits {
            let f = r
                * s
                * if name == "upper_body" && person.sex == Sex::Female {
                    strength.get(&j.name).copied().unwrap_or(mean_strength)
                } else {
                    1.0
                };
            t[0] *= f;
            t[1] *= f;
        }
        let k = link_factor.get(&j.name).copied().unwrap_or(s);
        if let Some(l) = &mut j.link {
            let mass_ratio = r * sex_mass(&j.name).unwrap_or(1.0);
            l.mass *= mass_ratio;
            let f = mass_ratio * k * k;
            l.inertia = match l.inertia {
                InertiaSpec::Matrix(m) => InertiaSpec::Matrix(m.map(|row| row.map(|v| v * f))),
                InertiaSpec::Entries(e) => InertiaSpec::Entries(e.map(|v| v * f)),
            };
            let thick = (mass_ratio / k).sqrt();
            for sh in &mut l.shapes {
                match sh {
                    ShapeSpec::Sphere { radius, .. } | ShapeSpec::Capsule { radius, .. } => {
                        *radius *= thick
                    }
                }
            }
        }
    }
    spec.name = format!("{name}_subject");
    spec.description = format!(
        "{} for {}: stature {:.4} m, body mass {:.2} kg (motus subject; ANSUR II, de Leva 1996)",
        name, person.label, person.stature, person.mass
    );
    spec.reference_stature = Some(person.stature);
    spec.reference_mass = Some(person.mass);
    let model = build_model(&spec, file).map_err(PopulationError::Model)?;
    let table = Regressions::shipped().sex(person.sex);
    let measures = map
        .measures
        .iter()
        .enumerate()
        .map(|(i, g)| MeasureReport {
            measure: g.measure.to_string(),
            target: targets[used[i]],
            modelled: modelled[i],
            residual_sd: table.measure(g.measure).residual_sd,
            factor: factors[g.measure],
        })
        .collect();
    Ok(SubjectModel {
        spec,
        model,
        person: person.clone(),
        body,
        measures,
    })
}

/// The length factor of each joint's link (its COM, inertia, shapes and points).
fn link_factors(
    spec: &ModelSpec,
    map: &SegmentMap,
    factors: &BTreeMap<&'static str, f64>,
    s: f64,
) -> BTreeMap<String, f64> {
    spec.joints
        .iter()
        .map(|j| {
            let k = map
                .parts
                .iter()
                .find(|(n, p, _)| *n == j.name && *p == Part::Link)
                .map_or(s, |(_, _, m)| factors[m]);
            (j.name.clone(), k)
        })
        .collect()
}

/// The reference model with every length multiplied by its factor.
fn geometry(
    base: &ModelSpec,
    map: &SegmentMap,
    factors: &BTreeMap<&'static str, f64>,
    s: f64,
    file: &str,
) -> Result<ModelSpec, PopulationError> {
    let factor = |joint: &str, part: Part| {
        map.parts
            .iter()
            .find(|(n, p, _)| n == joint && *p == part)
            .map_or(s, |(_, _, m)| factors[m])
    };
    let mut out = base.clone();
    let links = link_factors(base, map, factors, s);
    for j in &mut out.joints {
        j.a *= factor(&j.name, Part::A);
        j.d0 *= factor(&j.name, Part::D0);
        if j.kind == JointKind::Prismatic {
            if let Some(l) = &mut j.limits {
                l[0] *= s;
                l[1] *= s;
            }
            j.q_natural *= s;
        }
        let k = links[&j.name];
        if let Some(l) = &mut j.link {
            l.com = l.com.map(|v| v * k);
            for sh in &mut l.shapes {
                match sh {
                    ShapeSpec::Sphere { center, .. } => *center = center.map(|v| v * k),
                    ShapeSpec::Capsule { a, b, .. } => {
                        *a = a.map(|v| v * k);
                        *b = b.map(|v| v * k);
                    }
                }
            }
        }
    }
    for p in &mut out.points {
        let k = links.get(&p.link).copied().unwrap_or(s);
        p.position = p.position.map(|v| v * k);
    }
    if let Some((floor, joint)) = &map.floor {
        let model = build_model(&out, file).map_err(PopulationError::Model)?;
        let lowest = floor
            .iter()
            .map(|p| landmark(&model, &world_placements(&model), p).map(|x| x[2]))
            .collect::<Result<Vec<f64>, _>>()?
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        let j = out
            .joints
            .iter_mut()
            .find(|j| j.name == *joint)
            .expect("the floor joint is in the model");
        j.d0 -= lowest;
    }
    Ok(out)
}

fn world_placements(model: &Model) -> Data<f64> {
    let mut data = Data::<f64>::new(model);
    forward_kinematics(model, &mut data, &vec![0.0; model.dof()]);
    data
}

fn landmark(model: &Model, data: &Data<f64>, name: &str) -> Result<[f64; 3], PopulationError> {
    let missing =
        || PopulationError::Data(format!("model `{}` has no landmark `{name}`", model.name));
    if let Some(joint) = name.strip_prefix("joint:") {
        if joint == "base" {
            return Ok([0.0; 3]);
        }
        let j = model.joint_index(joint).ok_or_else(missing)?;
        return Ok(data.world_translation[j].0);
    }
    let p = model.point_index(name).ok_or_else(missing)?;
    let pt = &model.points[p];
    Ok(point_position(data, pt.link, &pt.position).0)
}

/// The map's measures read off `model` at q = 0, m.
pub fn read_measures(model: &Model, map: &SegmentMap) -> Result<Vec<f64>, PopulationError> {
    let data = world_placements(model);
    map.measures
        .iter()
        .map(|g| {
            let a = landmark(model, &data, g.from)?;
            let b = landmark(model, &data, g.to)?;
            Ok(match g.extent {
                Extent::Distance => {
                    ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt()
                }
                Extent::Vertical => b[2] - a[2],
                Extent::Forward => b[0] - a[0],
            })
        })
        .collect()
}

/// Female/male strength per unit of (body mass x stature) of each joint the two
/// whole-body models share, from their torque limits (mean of both senses). Ordered,
/// so that their mean is summed in one order in every process.
fn female_strength_ratios() -> Result<BTreeMap<String, f64>, PopulationError> {
    let (m, _) = builtin_spec("whole_body").map_err(PopulationError::Model)?;
    let (f, _) = builtin_spec("whole_body_female").map_err(PopulationError::Model)?;
    let unit = |s: &ModelSpec| s.reference_mass.unwrap_or(1.0) * s.reference_stature.unwrap_or(1.0);
    let (um, uf) = (unit(&m), unit(&f));
    let mut out = BTreeMap::new();
    for jm in &m.joints {
        let Some(tm) = jm.torque_limits else { continue };
        let Some(tf) = f
            .joints
            .iter()
            .find(|j| j.name == jm.name)
            .and_then(|j| j.torque_limits)
        else {
            continue;
        };
        if tm[0] < 0.0 && tm[1] > 0.0 {
            let ratio = 0.5 * (tf[0] / tm[0] + tf[1] / tm[1]) * um / uf;
            out.insert(jm.name.clone(), ratio);
        }
    }
    Ok(out)
}
